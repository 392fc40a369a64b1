//! The motion DAE: reconstruction of real mocap (ZEGGS), the denoising,
//! bit-identical refits at any thread count, resumption from any epoch's
//! checkpoint, and clear errors on bad input.

use gesture_core::columns::MeanStd;
use gesture_core::rng::Rng;
use gesture_formats::bvh;
use gesture_motion::motion::forward::{grid_frames, sample_on_grid};
use gesture_motion::motion::{PAPER_JOINTS, select_joints};
use gesture_nn::dae::eval::reconstruction;
use gesture_nn::dae::{DaeModel, DaeParams, FitData, FitError, fit};
use gesture_nn::models::train::{Checkpoint, Hooks};
use gesture_test_support as support;

/// Exp maps of the paper's joints on the 20 fps grid.
fn motion(text: &str) -> Vec<f32> {
    let b = bvh::parse(text).unwrap();
    let joints = select_joints(&b, &joints()).unwrap();
    let g = sample_on_grid(&b, &joints, 20.0, grid_frames(&b, 20.0));
    g.expmap.iter().map(|&v| v as f32).collect()
}

fn joints() -> Vec<String> {
    PAPER_JOINTS.map(String::from).to_vec()
}

/// Mean and std per dimension (what motion_stats holds).
fn stats(rows: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let mut acc = MeanStd::new(45);
    for r in rows.chunks_exact(45) {
        acc.add(r.iter().map(|&v| f64::from(v)));
    }
    let (mean, std, _) = acc.finish();
    (mean, std)
}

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

fn small() -> DaeParams {
    DaeParams {
        pretrain_epochs: 3,
        finetune_epochs: 3,
        min_train_frames: 64,
        ..DaeParams::default()
    }
}

struct Split {
    train: Vec<f32>,
    dev: Vec<f32>,
    mean: Vec<f64>,
    std: Vec<f64>,
    joints: Vec<String>,
}

impl Split {
    /// The first `train_fraction` of the frames train, the rest dev.
    fn of(rows: Vec<f32>, train_fraction: f64) -> Self {
        let frames = rows.len() / 45;
        let cut = (frames as f64 * train_fraction) as usize * 45;
        let (train, dev) = (rows[..cut].to_vec(), rows[cut..].to_vec());
        let (mean, std) = stats(&train);
        Self {
            train,
            dev,
            mean,
            std,
            joints: joints(),
        }
    }
    fn data(&self) -> FitData<'_> {
        FitData {
            joints: &self.joints,
            train: &self.train,
            dev: &self.dev,
            mean: &self.mean,
            std: &self.std,
        }
    }
}

/// Synthetic motion with the low-dimensional structure of real gesture:
/// 60 s at 20 fps of 6 smooth latent oscillations mixed into 45 exp-map values.
fn synthetic() -> Split {
    let mut rng = Rng::new(3);
    let latent: Vec<(f64, f64)> = (0..6)
        .map(|_| (0.5 + 2.5 * rng.uniform(), 6.3 * rng.uniform()))
        .collect();
    let mix: Vec<f64> = (0..45 * 6).map(|_| 0.15 * rng.normal()).collect();
    let offset: Vec<f64> = (0..45).map(|_| 0.3 * rng.normal()).collect();
    let mut rows = Vec::new();
    for f in 0..1200 {
        let t = f as f64 / 20.0;
        let z: Vec<f64> = latent.iter().map(|(w, p)| (w * t + p).sin()).collect();
        for d in 0..45 {
            let v: f64 = (0..6).map(|k| mix[d * 6 + k] * z[k]).sum();
            rows.push((offset[d] + v) as f32);
        }
    }
    Split::of(rows, 0.8)
}

fn fit_with(split: &Split, params: &DaeParams, hooks: &mut Keep) -> DaeModel {
    fit(&split.data(), params, None, hooks).unwrap().0
}

#[test]
fn zeggs_last_fifth_reconstructs_with_r2_above_090() {
    let t = "zeggs_last_fifth_reconstructs_with_r2_above_090";
    let Some(path) = support::fixture(t, "zeggs-067/067_Speech_2_x_1_0.bvh") else {
        return;
    };
    let split = Split::of(motion(&std::fs::read_to_string(path).unwrap()), 0.8);
    // The paper's schedule (50 + 50 pretraining, 20 fine-tuning epochs).
    let model = fit_with(&split, &DaeParams::default(), &mut Keep::default());
    let decoded = model.reconstruct(&split.dev).unwrap();
    let r = reconstruction(&split.dev, &decoded, 45);
    eprintln!(
        "zeggs last 20%: {} frames, R^2 {:.4} (mean over dims {:.4}), mean geodesic error {:.4} rad",
        r.frames, r.r2, r.r2_mean_dim, r.mean_error_rad
    );
    assert!(r.r2 >= 0.90, "R^2 {:.4}", r.r2);
}

#[test]
fn the_dae_denoises_its_training_noise() {
    let split = synthetic();
    let model = fit_with(&split, &DaeParams::default(), &mut Keep::default());
    let clean = model.reconstruct(&split.dev).unwrap();
    // The training noise, added in radians: factor x std of each dimension.
    let mut rng = Rng::new(7);
    let noisy_input: Vec<f32> = split
        .dev
        .iter()
        .enumerate()
        .map(|(i, &x)| x + (rng.normal() * 0.01 * split.std[i % 45]) as f32)
        .collect();
    let noisy = model.reconstruct(&noisy_input).unwrap();
    let mse = |a: &[f32]| {
        a.iter()
            .zip(&split.dev)
            .map(|(x, y)| f64::from(x - y).powi(2))
            .sum::<f64>()
            / a.len() as f64
    };
    let (e_clean, e_noisy) = (mse(&clean), mse(&noisy));
    eprintln!("reconstruction MSE: clean input {e_clean:.3e}, noisy input {e_noisy:.3e}");
    assert!(e_noisy <= 1.10 * e_clean, "{e_noisy} vs {e_clean}");
    assert!(reconstruction(&split.dev, &clean, 45).r2 > 0.9);
}

#[test]
fn fits_repeat_bit_for_bit_at_any_thread_count_and_resume_from_any_epoch() {
    let split = synthetic();
    let params = small();
    let mut full = Keep::default();
    let reference = fit_with(&split, &params, &mut full);
    let bytes = reference.weights.to_json();
    assert_eq!(full.checkpoints.len(), 9, "3 phases x 3 epochs");
    for threads in [1, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let again = pool.install(|| fit_with(&split, &params, &mut Keep::default()));
        assert!(again.weights.to_json() == bytes, "{threads} threads");
        assert_eq!(again.config_json(), reference.config_json());
    }
    // Killed after epochs 1 (pretraining), 3 (a phase's last), 5 and 8: the
    // resumed fit ends with the same bytes.
    for stop in [1, 3, 5, 8] {
        let mut killed = Keep {
            stop_at: Some(stop),
            ..Keep::default()
        };
        assert!(fit(&split.data(), &params, None, &mut killed).is_err());
        let ck = Checkpoint::from_bytes(killed.checkpoints.last().unwrap()).unwrap();
        assert_eq!(ck.log.len(), stop);
        let mut rest = Keep::default();
        let (resumed, log) = fit(&split.data(), &params, Some(ck), &mut rest).unwrap();
        assert_eq!(
            rest.checkpoints.len(),
            9 - stop,
            "went on from epoch {stop}"
        );
        assert_eq!(log.len(), 9);
        assert!(
            resumed.weights.to_json() == bytes,
            "resumed after epoch {stop}"
        );
    }
}

#[test]
fn bad_motion_gets_a_clear_error() {
    let split = synthetic();
    let params = small();
    let err = |data: FitData<'_>| match fit(&data, &params, None, &mut Keep::default()) {
        Err(FitError::Input(e)) => e.to_string(),
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("accepted"),
    };
    let mut nan = split.train.clone();
    nan[45 * 7 + 4] = f32::NAN;
    let e = err(FitData {
        train: &nan,
        ..split.data()
    });
    assert!(
        e.contains("motion (train).expmap row 7 value 4") && e.contains("NaN"),
        "{e}"
    );
    let mut inf = split.dev.clone();
    inf[3] = f32::INFINITY;
    let e = err(FitData {
        dev: &inf,
        ..split.data()
    });
    assert!(e.contains("motion (dev).expmap row 0"), "{e}");
    let e = err(FitData {
        train: &split.train[..45 * 10],
        ..split.data()
    });
    assert!(
        e.contains("10 training frames") && e.contains("min_train_frames"),
        "{e}"
    );
    let fewer = joints()[..14].to_vec();
    let e = err(FitData {
        joints: &fewer,
        ..split.data()
    });
    assert!(e.contains("motion_stats") && e.contains("14 joints"), "{e}");
    // A model applied to motion of other joints, or codes of another width.
    let model = fit_with(&split, &params, &mut Keep::default());
    let e = model
        .check_joints(&fewer, "motion")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("motion gesture.joints") && e.contains("differ"),
        "{e}"
    );
    let e = model.decode(&[0.0; 30], 30).unwrap_err().to_string();
    assert!(e.contains("30 values per row") && e.contains("40"), "{e}");
}
