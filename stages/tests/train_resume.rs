//! Resumable acoustic-model training: a fit resumed from the checkpoint of
//! any round (first, mid-growth, realigning, the monophone/triphone boundary,
//! triphone rounds) ends with the same model bytes as a fit never stopped,
//! and goes on from that round rather than from scratch; a checkpoint of
//! other data or params is refused. Synthetic features keep it fast.

use gesture_align::checkpoint::{Phase, TrainCheckpoint};
use gesture_align::features::DIMS;
use gesture_align::train::{TrainError, TrainParams, Utterance, train, train_resumable};
use gesture_core::rng::Rng;
use gesture_lexicon::{ARPABET_COUNT, PHONES};

/// Owned frames and pronunciations of a few utterances.
struct Corpus {
    features: Vec<Vec<f32>>,
    words: Vec<Vec<Vec<Vec<usize>>>>,
    pauses: Vec<Vec<bool>>,
}

impl Corpus {
    fn utterances(&self) -> Vec<Utterance<'_>> {
        (0..self.features.len())
            .map(|i| Utterance {
                features: &self.features[i],
                words: self.words[i].clone(),
                pause_after: self.pauses[i].clone(),
            })
            .collect()
    }
}

/// Utterances of a small vocabulary that has every speech phone (so each
/// gets a triphone tree), every phone state a Gaussian blob of its own
/// (silence near zero), 2-6 frames a state, pauses after some words.
fn corpus(n: usize, seed: u64) -> Corpus {
    let mut rng = Rng::new(seed);
    let pick = |rng: &mut Rng, n: usize| (rng.next_u64() % n as u64) as usize;
    // Words 0-12 cover the phones in order, two with a second pronunciation;
    // words 13-19 are random triples.
    let vocab: Vec<Vec<Vec<usize>>> = (0..20)
        .map(|w| match w {
            0 | 5 => vec![
                vec![3 * w, 3 * w + 1, 3 * w + 2],
                vec![3 * w + 1, 3 * w + 2],
            ],
            0..13 => vec![vec![3 * w, 3 * w + 1, 3 * w + 2]],
            _ => vec![(0..3).map(|_| pick(&mut rng, ARPABET_COUNT)).collect()],
        })
        .collect();
    let mut means = vec![0f32; PHONES.len() * 3 * DIMS];
    for m in &mut means {
        *m = (rng.normal() * 3.0) as f32;
    }
    let mut c = Corpus {
        features: Vec::new(),
        words: Vec::new(),
        pauses: Vec::new(),
    };
    for u in 0..n {
        let mut f = Vec::new();
        let mut push = |rng: &mut Rng, mean: Option<&[f32]>, frames: u64| {
            for _ in 0..frames {
                for d in 0..DIMS {
                    let m = mean.map_or(0.0, |m| m[d]);
                    f.push(m + rng.normal() as f32 * if mean.is_some() { 1.0 } else { 0.3 });
                }
            }
        };
        let (mut words, mut pauses) = (Vec::new(), Vec::new());
        let sil = 10 + rng.next_u64() % 10;
        push(&mut rng, None, sil);
        let count = 3 + pick(&mut rng, 3);
        for i in 0..count {
            let w = &vocab[if i == 0 && u < 13 {
                u
            } else {
                pick(&mut rng, vocab.len())
            }];
            let pron = &w[pick(&mut rng, w.len())];
            for &ph in pron {
                for k in 0..3 {
                    let at = (ph * 3 + k) * DIMS;
                    let frames = 2 + rng.next_u64() % 5;
                    push(&mut rng, Some(&means[at..at + DIMS]), frames);
                }
            }
            let pause = i + 1 < count && pick(&mut rng, 3) == 0;
            if pause {
                let frames = 5 + rng.next_u64() % 6;
                push(&mut rng, None, frames);
            }
            words.push(w.clone());
            pauses.push(pause);
        }
        let sil = 10 + rng.next_u64() % 10;
        push(&mut rng, None, sil);
        c.features.push(f);
        c.words.push(words);
        c.pauses.push(pauses);
    }
    c
}

/// Small schedules that still grow mixtures, realign on some rounds only
/// and build a triphone tree.
fn params() -> TrainParams {
    TrainParams {
        iterations: 8,
        max_gaussians: 400,
        corpus_frames_per_gaussian: 8.0,
        max_iter_inc: 6,
        realign: vec![2, 4, 6, 8],
        power: 0.25,
        min_frames_per_gaussian: 8.0,
        var_floor: 0.01,
        triphone_leaves: 150,
        triphone_min_leaf_frames: 8.0,
        triphone_iterations: 4,
        triphone_gaussians: 400,
        triphone_realign: vec![2],
    }
}

/// [`params`] without the triphone phase.
fn monophone_params() -> TrainParams {
    TrainParams {
        triphone_leaves: 0,
        ..params()
    }
}

/// `n` utterances and their fit never stopped: the model's JSON and every
/// checkpoint's JSON, in order.
fn fitted(n: usize, seed: u64, p: &TrainParams) -> (Corpus, String, Vec<String>) {
    let c = corpus(n, seed);
    let mut all = Vec::new();
    let model = train_resumable(&c.utterances(), p, None, &mut |ck| all.push(ck.to_json()));
    let full = model.unwrap().to_json();
    (c, full, all)
}

fn resume(
    utts: &[Utterance<'_>],
    p: &TrainParams,
    ck: TrainCheckpoint,
) -> Result<(String, Vec<String>), TrainError> {
    let mut rest = Vec::new();
    let model = train_resumable(utts, p, Some(ck), &mut |c| rest.push(c.to_json()))?;
    Ok((model.to_json(), rest))
}

#[test]
fn resumed_from_any_round_gives_the_same_bytes() {
    let p = params();
    let (c, full, all) = fitted(20, 7, &p);
    let utts = c.utterances();
    assert!(full == train(&utts, &p).unwrap().to_json());

    // A checkpoint after every round of both phases, in order.
    let cks: Vec<TrainCheckpoint> = all
        .iter()
        .map(|j| TrainCheckpoint::from_json(j).unwrap())
        .collect();
    let rounds: Vec<(Phase, usize)> = cks.iter().map(|c| (c.phase, c.rounds_done)).collect();
    let expected: Vec<(Phase, usize)> = (1..=p.iterations + 1)
        .map(|r| (Phase::Monophone, r))
        .chain((1..=p.triphone_iterations + 1).map(|r| (Phase::Triphone, r)))
        .collect();
    assert_eq!(rounds, expected);
    for (ck, json) in cks.iter().zip(&all) {
        assert!(ck.to_json() == *json, "JSON round trip is exact");
        assert_eq!(ck.model.tree.is_some(), ck.phase == Phase::Triphone);
    }
    // Mixtures grew (so the growth target matters) and every round changed the model.
    let mono_last = &cks[p.iterations];
    assert!(mono_last.model.gaussians() > mono_last.model.num_states() + 50);
    // The tree split beyond one leaf per speech phone state.
    assert!(cks[cks.len() - 1].model.num_states() > 5 + ARPABET_COUNT * 3);
    assert!(mono_last.target_total > mono_last.start_gaussians as f64);
    for w in cks.windows(2) {
        assert!(w[0].model != w[1].model);
    }

    // After round 0, after realigning round 4, after the last monophone
    // round, after triphone round 0, after realigning triphone round 2, after round 3.
    let last_mono = p.iterations;
    for k in [0, 4, last_mono, last_mono + 1, last_mono + 3, last_mono + 4] {
        let ck = TrainCheckpoint::from_json(&all[k]).unwrap();
        let (model, rest) = resume(&utts, &p, ck).unwrap();
        assert_eq!(
            rest.len(),
            all.len() - k - 1,
            "resumed after checkpoint {k}"
        );
        assert!(rest == all[k + 1..], "checkpoints after {k} differ");
        assert!(model == full, "model resumed after checkpoint {k} differs");
    }
    // Resuming after the very last round only finishes.
    let (model, rest) = resume(&utts, &p, cks[cks.len() - 1].clone()).unwrap();
    assert!(rest.is_empty() && model == full);
}

#[test]
fn resume_continues_the_checkpoint_not_a_fresh_fit() {
    let p = monophone_params();
    let (c, full, all) = fitted(12, 3, &p);
    let utts = c.utterances();
    assert_eq!(all.len(), p.iterations + 1);
    let mut ck = TrainCheckpoint::from_json(&all[3]).unwrap();
    ck.target_total += 40.0;
    assert!(
        resume(&utts, &p, ck).unwrap().0 != full,
        "growth target ignored"
    );
    // Means steer the next round's component posteriors and realignment.
    let mut ck = TrainCheckpoint::from_json(&all[2]).unwrap();
    let mixed = ck.model.states.iter_mut().filter(|g| g.components() > 1);
    assert!(mixed.map(|g| g.means[0] += 0.5).count() > 0);
    assert!(resume(&utts, &p, ck).unwrap().0 != full, "model ignored");
}

#[test]
fn a_checkpoint_of_other_data_or_params_is_refused() {
    let p = monophone_params();
    let (c, _, all) = fitted(12, 5, &p);
    let utts = c.utterances();
    let ck = || TrainCheckpoint::from_json(&all[3]).unwrap();
    let refused = |utts: &[Utterance<'_>], p: &TrainParams, what: &str| match resume(utts, p, ck())
    {
        Err(TrainError::Checkpoint(why)) => assert!(why.contains(what), "{why}"),
        other => panic!("accepted: {:?}", other.map(|r| r.1.len())),
    };
    refused(&utts[1..], &p, "other data");
    let mut nudged = corpus(12, 5);
    nudged.features[4][100] += 1e-3;
    refused(&nudged.utterances(), &p, "other data");
    let mut relabelled = c.utterances();
    relabelled[2].pause_after[0] = !relabelled[2].pause_after[0];
    refused(&relabelled, &p, "other data");
    let longer = TrainParams {
        iterations: p.iterations + 1,
        ..p.clone()
    };
    refused(&utts, &longer, "params");

    let old = all[3].replacen("\"format\":1", "\"format\":0", 1);
    assert!(
        TrainCheckpoint::from_json(&old)
            .unwrap_err()
            .contains("format")
    );
    assert!(TrainCheckpoint::from_json(&all[3][..all[3].len() / 2]).is_err());
}
