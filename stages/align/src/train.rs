//! Training from a flat start (the MFA 1.x / Kaldi `train_mono` recipe):
//! global mean and variance everywhere, an equal split of each utterance's
//! frames over its state string, then `iterations` rounds of re-estimation,
//! realigning with exact Viterbi on the `realign` iterations and growing the
//! mixtures towards `max_gaussians` over the first `max_iter_inc` rounds.
//!
//! Utterances run in parallel (rayon) in fixed chunks whose statistics are
//! summed in order, so the model is bit-identical whatever the thread count.
//!
//! The rounds carry all their state in a [`TrainCheckpoint`], handed out
//! after each round ([`train_resumable`]): a fit resumed from one ends with
//! the same bytes as a fit never stopped.

use rayon::prelude::*;

use super::checkpoint::{DataPrint, Phase, StateAlignment, TrainCheckpoint};
use super::features::DIMS;
use super::gmm::{DiagGmm, GmmStats, reestimate, split_to};
use super::graph::{Graph, build};
use super::model::{AcousticModel, TrainingInfo, sil_phone};
use super::tree::{self, BOUNDARY, ContextStats};
use super::viterbi::{Path, viterbi};

pub use super::recipe::{TrainParams, Utterance};

const CHUNK: usize = 8;

/// Statistics of one pass: per state GMM stats, self-loop and exit counts.
struct Acc {
    gmm: Vec<GmmStats>,
    stay: Vec<f64>,
    leave: Vec<f64>,
}

impl Acc {
    fn new(model: &AcousticModel) -> Self {
        Self {
            gmm: model
                .states
                .iter()
                .map(|g| GmmStats::new(g.components()))
                .collect(),
            stay: vec![0.0; model.num_states()],
            leave: vec![0.0; model.num_states()],
        }
    }

    fn add(&mut self, model: &AcousticModel, utt: &Utterance<'_>, ali: &StateAlignment) {
        let mut scratch = Vec::new();
        for (t, &(s, stayed)) in ali.iter().enumerate() {
            let x = &utt.features[t * DIMS..(t + 1) * DIMS];
            self.gmm[s].add(&model.states[s], x, &mut scratch);
            if t > 0 {
                let prev = ali[t - 1].0;
                if stayed {
                    self.stay[prev] += 1.0;
                } else {
                    self.leave[prev] += 1.0;
                }
            }
        }
    }

    fn merge(&mut self, other: Acc) {
        for (a, b) in self.gmm.iter_mut().zip(&other.gmm) {
            a.merge(b);
        }
        for (a, b) in self.stay.iter_mut().zip(&other.stay) {
            *a += b;
        }
        for (a, b) in self.leave.iter_mut().zip(&other.leave) {
            *a += b;
        }
    }
}

/// The state string of the first pronunciations, with silence around it.
fn flat_states(model: &AcousticModel, utt: &Utterance<'_>) -> Vec<usize> {
    let sil = &model.phone_states[sil_phone()];
    let sp = &model.phone_states[super::model::sp_phone()];
    let mut seq = sil.clone();
    for (i, w) in utt.words.iter().enumerate() {
        if let Some(p) = w.first() {
            for &ph in p {
                seq.extend(&model.phone_states[ph]);
            }
        }
        if i + 1 < utt.words.len() && utt.pause_after.get(i).copied().unwrap_or(false) {
            seq.extend(sp);
        }
    }
    seq.extend(sil);
    seq
}

fn equal_alignment(model: &AcousticModel, utt: &Utterance<'_>) -> Option<StateAlignment> {
    let seq = flat_states(model, utt);
    let t = utt.frames();
    if t < seq.len() {
        return None;
    }
    Some(
        (0..t)
            .map(|i| {
                let k = i * seq.len() / t;
                (seq[k], i > 0 && (i - 1) * seq.len() / t == k)
            })
            .collect(),
    )
}

/// Viterbi path of `utt` through its own graph (with fillers between words
/// when `fillers`; training aligns without).
pub fn align_one(
    model: &AcousticModel,
    utt: &Utterance<'_>,
    fillers: bool,
) -> Option<(Graph, Path)> {
    let g = build(model, &utt.words, fillers);
    let p = viterbi(&g, model, utt.features)?;
    Some((g, p))
}

fn state_alignment(g: &Graph, p: &Path) -> StateAlignment {
    p.nodes
        .iter()
        .enumerate()
        .map(|(t, &n)| (g.nodes[n].state, t > 0 && p.nodes[t - 1] == n))
        .collect()
}

fn accumulate(
    model: &AcousticModel,
    utts: &[Utterance<'_>],
    alis: &[Option<StateAlignment>],
) -> Acc {
    let parts: Vec<Acc> = utts
        .par_chunks(CHUNK)
        .zip(alis.par_chunks(CHUNK))
        .map(|(us, als)| {
            let mut acc = Acc::new(model);
            for (u, a) in us.iter().zip(als) {
                if let Some(a) = a {
                    acc.add(model, u, a);
                }
            }
            acc
        })
        .collect();
    let mut total = Acc::new(model);
    for p in parts {
        total.merge(p);
    }
    total
}

/// Per-state Gaussian counts for `total` Gaussians (Kaldi's split targets):
/// proportional to occupancy^power, at least 1, at most occ / min_frames.
fn split_targets(occ: &[f64], total: usize, power: f64, min_frames: f64) -> Vec<usize> {
    let weights: Vec<f64> = occ.iter().map(|&o| o.max(0.0).powf(power)).collect();
    let sum: f64 = weights.iter().sum();
    weights
        .iter()
        .zip(occ)
        .map(|(&w, &o)| {
            let share = if sum > 0.0 {
                w / sum * total as f64
            } else {
                1.0
            };
            let cap = (o / min_frames).floor().max(1.0);
            share.round().clamp(1.0, cap) as usize
        })
        .collect()
}

/// Why training could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error("no utterance is long enough for its phone string; nothing to train on")]
    NoData,
    #[error("cannot resume from the checkpoint: {0}")]
    Checkpoint(String),
}

/// One schedule of re-estimation rounds.
struct Rounds<'a> {
    iterations: usize,
    realign: &'a [usize],
    max_gaussians: usize,
    max_iter_inc: usize,
}

/// Run the rounds of `r` that `ck` has not done (round 0 re-estimates on
/// the phase's starting alignments, then `r.iterations` rounds), realigning
/// and growing mixtures as scheduled; `on_round` gets `ck` after each.
fn estimate(
    ck: &mut TrainCheckpoint,
    utts: &[Utterance<'_>],
    r: &Rounds<'_>,
    p: &TrainParams,
    floor: &[f64],
    on_round: &mut dyn FnMut(&TrainCheckpoint),
) {
    let step =
        r.max_gaussians.saturating_sub(ck.start_gaussians) as f64 / r.max_iter_inc.max(1) as f64;
    for it in ck.rounds_done..=r.iterations {
        let (model, alis) = (&mut ck.model, &mut ck.alignments);
        if it > 0 && r.realign.contains(&it) {
            let fresh: Vec<Option<StateAlignment>> = utts
                .par_iter()
                .map(|u| align_one(model, u, false).map(|(g, path)| state_alignment(&g, &path)))
                .collect();
            // An utterance the model cannot fit keeps its previous alignment.
            for (old, new) in alis.iter_mut().zip(fresh) {
                if new.is_some() {
                    *old = new;
                }
            }
        }
        let acc = accumulate(model, utts, alis);
        for s in 0..model.num_states() {
            if let Some(g) = reestimate(&model.states[s], &acc.gmm[s], 10.0, floor) {
                model.states[s] = g;
            }
            let (stay, leave) = (acc.stay[s], acc.leave[s]);
            if stay + leave > 0.0 {
                model.self_loop[s] = ((stay + 0.5) / (stay + leave + 1.0)).clamp(0.05, 0.95) as f32;
            }
        }
        if it > 0 && it <= r.max_iter_inc {
            ck.target_total += step;
            let occ: Vec<f64> = acc.gmm.iter().map(GmmStats::total).collect();
            let targets = split_targets(
                &occ,
                ck.target_total.round() as usize,
                p.power,
                p.min_frames_per_gaussian,
            );
            for (s, &t) in targets.iter().enumerate() {
                if t > model.states[s].components() {
                    model.states[s] = split_to(&model.states[s], t);
                }
            }
        }
        ck.rounds_done = it + 1;
        on_round(ck);
    }
}

/// Train a model from a flat start on `utts`: monophones, then (unless
/// `triphone_leaves` is 0) tree-tied word-internal triphones.
pub fn train(utts: &[Utterance<'_>], p: &TrainParams) -> Result<AcousticModel, TrainError> {
    train_resumable(utts, p, None, &mut |_| {})
}

/// [`train`], handing its state to `on_round` after every round of every
/// phase (for the caller to save) and, given `resume` (such a checkpoint of
/// the same data and params), going on from it to the same model.
pub fn train_resumable(
    utts: &[Utterance<'_>],
    p: &TrainParams,
    resume: Option<TrainCheckpoint>,
    on_round: &mut dyn FnMut(&TrainCheckpoint),
) -> Result<AcousticModel, TrainError> {
    // Global mean and variance, for the flat start and the variance floor.
    let mut stats = GmmStats::new(1);
    let unit = DiagGmm::new(vec![1.0], vec![0.0; DIMS], vec![1.0; DIMS]);
    let mut scratch = Vec::new();
    for u in utts {
        for x in u.features.chunks_exact(DIMS) {
            stats.add(&unit, x, &mut scratch);
        }
    }
    let global = reestimate(&unit, &stats, 0.0, &[1e-6; DIMS]).ok_or(TrainError::NoData)?;
    let floor: Vec<f64> = global
        .vars
        .iter()
        .map(|&v| f64::from(v) * p.var_floor)
        .collect();
    let mut ck = match resume {
        Some(ck) => {
            ck.check(utts, p).map_err(TrainError::Checkpoint)?;
            ck
        }
        None => {
            let model = AcousticModel::flat(&global);
            let alis: Vec<Option<StateAlignment>> = utts
                .par_iter()
                .map(|u| equal_alignment(&model, u))
                .collect();
            if alis.iter().all(Option::is_none) {
                return Err(TrainError::NoData);
            }
            TrainCheckpoint::start(DataPrint::of(utts), p, Phase::Monophone, model, alis)
        }
    };
    let frames: usize = utts.iter().map(Utterance::frames).sum();
    let by_corpus = |n: usize, per: f64| n.min((frames as f64 / per.max(1.0)) as usize);
    let mut iterations = p.iterations;
    if ck.phase == Phase::Monophone {
        let mono = Rounds {
            iterations: p.iterations,
            realign: &p.realign,
            max_gaussians: by_corpus(p.max_gaussians, p.corpus_frames_per_gaussian),
            max_iter_inc: p.max_iter_inc,
        };
        estimate(&mut ck, utts, &mono, p, &floor, on_round);
        if p.triphone_leaves > 0 {
            let (tri, alis) = triphone_start(&ck.model, utts, p, &floor);
            ck = TrainCheckpoint::start(ck.data, p, Phase::Triphone, tri, alis);
        }
    }
    if ck.phase == Phase::Triphone {
        let rounds = Rounds {
            iterations: p.triphone_iterations,
            realign: &p.triphone_realign,
            max_gaussians: by_corpus(p.triphone_gaussians, p.corpus_frames_per_gaussian),
            max_iter_inc: p.triphone_iterations * 5 / 7,
        };
        estimate(&mut ck, utts, &rounds, p, &floor, on_round);
        iterations += p.triphone_iterations;
    }
    let mut model = ck.model.with_filler();
    model.training = TrainingInfo {
        key: String::new(),
        utterances: ck.alignments.iter().filter(|a| a.is_some()).count(),
        frames,
        iterations,
        gaussians: model.gaussians(),
    };
    Ok(model)
}

/// The triphone model's first form: the monophone alignment's frames pooled
/// by (phone, state, left, right), trees grown on them, one Gaussian per
/// tied state; and that alignment in the tied states.
fn triphone_start(
    mono: &AcousticModel,
    utts: &[Utterance<'_>],
    p: &TrainParams,
    floor: &[f64],
) -> (AcousticModel, Vec<Option<StateAlignment>>) {
    let paths: Vec<Option<(Graph, Path)>> =
        utts.par_iter().map(|u| align_one(mono, u, false)).collect();
    // (phone, k, left, right) of every frame; None for silences.
    let key = |g: &Graph, n: usize| {
        let node = &g.nodes[n];
        let slot = &g.slots[node.slot];
        slot.word?;
        let k = mono.phone_states[slot.phone]
            .iter()
            .position(|&s| s == node.state)?;
        Some((slot.phone, k, slot.left, slot.right))
    };
    let mut stats = ContextStats::new();
    for (u, gp) in utts.iter().zip(&paths) {
        let Some((g, path)) = gp else { continue };
        for (t, &n) in path.nodes.iter().enumerate() {
            if let Some(k) = key(g, n) {
                stats
                    .entry(k)
                    .or_default()
                    .add_frame(&u.features[t * DIMS..(t + 1) * DIMS]);
            }
        }
    }
    // Silence states keep their monophone models and come first.
    let sil = mono.phone_states[sil_phone()].clone();
    let (tree, leaves) = tree::build(
        &stats,
        p.triphone_leaves,
        p.triphone_min_leaf_frames,
        floor,
        sil.len(),
    );
    let mut model = mono.clone();
    model.states = sil.iter().map(|&s| mono.states[s].clone()).collect();
    model.self_loop = sil.iter().map(|&s| mono.self_loop[s]).collect();
    for g in &leaves {
        let (m, v) = g.mean_var(floor);
        model.states.push(DiagGmm::new(vec![1.0], m, v));
        model.self_loop.push(0.75);
    }
    let sil_new: Vec<usize> = (0..sil.len()).collect();
    let remap_sil = |s: usize| sil.iter().position(|&x| x == s);
    model.tree = Some(tree);
    for ph in 0..model.phone_states.len() {
        model.phone_states[ph] = if ph == sil_phone() {
            sil_new.clone()
        } else if ph == super::model::sp_phone() {
            vec![sil_new[sil_new.len() / 2]]
        } else {
            model.states_for(ph, BOUNDARY, BOUNDARY)
        };
    }
    let alis = paths
        .iter()
        .map(|gp| {
            let (g, path) = gp.as_ref()?;
            path.nodes
                .iter()
                .enumerate()
                .map(|(t, &n)| {
                    let state = match key(g, n) {
                        Some((ph, k, l, r)) => model.states_for(ph, l, r)[k],
                        None => remap_sil(g.nodes[n].state)?,
                    };
                    Some((state, t > 0 && path.nodes[t - 1] == n))
                })
                .collect()
        })
        .collect();
    (model, alis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_targets_follow_occupancy() {
        let t = split_targets(&[1000.0, 100.0, 10.0, 0.0], 20, 0.25, 20.0);
        assert_eq!(t.len(), 4);
        assert!(t[0] > t[1] && t[1] >= 1);
        assert_eq!(t[2], 1);
        assert_eq!(t[3], 1);
        assert!(t[1] <= 5, "capped by frames: {t:?}");
    }
}
