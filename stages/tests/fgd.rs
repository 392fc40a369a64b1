//! The FGD encoder on real mocap (ZEGGS): the same seed gives the same
//! encoder, a killed fit resumes to the same bytes, natural motion is at
//! distance 0 from itself and farther from a still pose than from a lightly
//! perturbed copy; bad input gets clear errors.

use gesture_core::rng::Rng;
use gesture_eval::eval::fgd::{FgdModel, FgdParams, FitError, fgd, fit};
use gesture_eval::eval::positions::{GENEA2020_JOINTS, Positions, positions};
use gesture_formats::bvh;
use gesture_nn::models::train::{Checkpoint, Hooks};
use gesture_test_support as support;

/// Keeps every checkpoint; refuses the one after epoch `stop_at` (a kill).
#[derive(Default)]
struct Keep {
    checkpoints: Vec<Vec<u8>>,
    stop_at: Option<usize>,
}

impl Hooks for Keep {
    fn checkpoint(&mut self, ck: &Checkpoint) -> Result<(), String> {
        self.checkpoints.push(ck.to_bytes());
        if self.stop_at == Some(self.checkpoints.len()) {
            return Err("stopped".into());
        }
        Ok(())
    }
}

/// The fixture's positions at 20 fps cut into sequences of `len` frames.
fn sequences(len: usize) -> Option<Vec<Positions>> {
    let path = support::fixture("fgd", "zeggs-067/067_Speech_2_x_1_0.bvh")?;
    let b = bvh::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    let joints: Vec<String> = GENEA2020_JOINTS.map(String::from).to_vec();
    let p = positions(&b, &joints, 20.0).unwrap();
    let w = p.width();
    Some(
        p.values
            .chunks(len * w)
            .filter(|c| c.len() == len * w)
            .map(|c| Positions {
                joints: joints.clone(),
                fps: 20.0,
                values: c.to_vec(),
            })
            .collect(),
    )
}

fn small() -> FgdParams {
    FgdParams {
        window: 30,
        epochs: 3,
        ..FgdParams::default()
    }
}

fn json(m: &FgdModel) -> (Vec<u8>, Vec<u8>) {
    (m.config_json(), m.weights.to_json())
}

#[test]
fn the_encoder_is_deterministic_resumable_and_ranks_perturbations() {
    let Some(seqs) = sequences(200) else { return };
    let (train, held) = seqs.split_at(seqs.len() * 3 / 4);
    let train: Vec<&Positions> = train.iter().collect();
    let (model, log) = fit(&train, &small(), None, &mut Keep::default()).unwrap();
    assert_eq!(log.len(), 3);
    assert!(
        log[2].train_loss < log[0].train_loss,
        "the loss falls: {log:?}"
    );
    // Same seed, same encoder, byte for byte.
    let (again, _) = fit(&train, &small(), None, &mut Keep::default()).unwrap();
    assert_eq!(json(&model), json(&again));
    // Killed after epoch 1, resumed from its checkpoint: the same bytes.
    let mut killed = Keep {
        stop_at: Some(1),
        ..Keep::default()
    };
    assert!(matches!(
        fit(&train, &small(), None, &mut killed),
        Err(FitError::Train(_))
    ));
    let ck = Checkpoint::from_bytes(&killed.checkpoints[0]).unwrap();
    let (resumed, _) = fit(&train, &small(), Some(ck), &mut Keep::default()).unwrap();
    assert_eq!(json(&model), json(&resumed));
    // A saved model loads back to the same embeddings.
    let loaded = FgdModel::from_files(&model.config_json(), &model.weights.to_json()).unwrap();
    let held: Vec<&Positions> = held.iter().collect();
    let at = |sys: &[&Positions]| fgd(&loaded, &held, sys, 0).unwrap().unwrap();
    let itself = at(&held);
    assert!(
        itself.feature.abs() < 1e-9 && itself.raw.abs() < 1e-6,
        "{itself:?}"
    );
    // Small noise (0.5 cm) vs a still pose (each sequence's first frame held).
    let mut rng = Rng::new(4);
    let noisy: Vec<Positions> = held
        .iter()
        .map(|p| Positions {
            values: p.values.iter().map(|v| v + 0.5 * rng.normal()).collect(),
            ..(*p).clone()
        })
        .collect();
    let still: Vec<Positions> = held
        .iter()
        .map(|p| {
            let w = p.width();
            Positions {
                values: p.values[..w].repeat(p.frames()),
                ..(*p).clone()
            }
        })
        .collect();
    let noisy = at(&noisy.iter().collect::<Vec<_>>());
    let still = at(&still.iter().collect::<Vec<_>>());
    eprintln!("FGD held-out: itself {itself:?}, noisy {noisy:?}, still {still:?}");
    assert!(
        noisy.feature > 0.0 && still.feature > noisy.feature,
        "{noisy:?} {still:?}"
    );
    assert!(still.raw > noisy.raw, "{noisy:?} {still:?}");
}

#[test]
fn bad_input_is_refused_clearly() {
    let Some(seqs) = sequences(200) else { return };
    let few: Vec<&Positions> = seqs.iter().take(1).collect();
    let err = fit(&few, &small(), None, &mut Keep::default()).unwrap_err();
    assert!(err.to_string().contains("min_train_windows"), "{err}");
    let mut broken = seqs[0].clone();
    broken.values[7] = f64::NAN;
    let err = fit(&[&broken], &small(), None, &mut Keep::default()).unwrap_err();
    assert!(err.to_string().contains("value 7"), "{err}");
    let short = FgdParams {
        window: 8,
        ..small()
    };
    let all: Vec<&Positions> = seqs.iter().collect();
    let err = fit(&all, &short, None, &mut Keep::default()).unwrap_err();
    assert!(err.to_string().contains("evaluate.fgd.window"), "{err}");
    // A model refuses positions of other joints.
    let (model, _) = fit(&all, &small(), None, &mut Keep::default()).unwrap();
    let other = Positions {
        joints: vec!["Hips".into()],
        fps: 20.0,
        values: vec![0.0; 3 * 100],
    };
    let err = model.check(&other, "system/seq").unwrap_err();
    assert!(err.to_string().contains("system/seq"), "{err}");
}
