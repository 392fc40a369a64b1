//! Training from a flat start (the MFA 1.x / Kaldi `train_mono` recipe):
//! global mean and variance everywhere, an equal split of each utterance's
//! frames over its state string, then `iterations` rounds of re-estimation,
//! realigning with exact Viterbi on the `realign` iterations and growing the
//! mixtures towards `max_gaussians` over the first `max_iter_inc` rounds.
//!
//! Utterances run in parallel (rayon) in fixed chunks whose statistics are
//! summed in order, so the model is bit-identical whatever the thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::features::DIMS;
use super::gmm::{DiagGmm, GmmStats, reestimate, split_to};
use super::graph::{Graph, build};
use super::model::{AcousticModel, TrainingInfo, sil_phone};
use super::viterbi::{Path, viterbi};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainParams {
    /// Rounds of re-estimation after the flat start.
    pub iterations: usize,
    /// Gaussians in the whole model at the end of mixture growth.
    pub max_gaussians: usize,
    /// Last round that adds Gaussians.
    pub max_iter_inc: usize,
    /// Rounds that realign before re-estimating (1-based).
    pub realign: Vec<usize>,
    /// Share of Gaussians per state goes as occupancy^power.
    pub power: f64,
    /// A state gets at most one Gaussian per this many frames.
    pub min_frames_per_gaussian: f64,
    /// Variance floor, as a fraction of the corpus variance of each dimension.
    pub var_floor: f64,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            iterations: 40,
            max_gaussians: 1000,
            max_iter_inc: 30,
            realign: vec![
                1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14, 16, 18, 20, 23, 26, 29, 32, 35, 38,
            ],
            power: 0.25,
            min_frames_per_gaussian: 20.0,
            var_floor: 0.01,
        }
    }
}

/// One utterance to train on: its frames and its words' pronunciations.
#[derive(Debug, Clone)]
pub struct Utterance<'a> {
    /// `frames x DIMS`.
    pub features: &'a [f32],
    /// Per word, its pronunciations as phone indices.
    pub words: Vec<Vec<Vec<usize>>>,
    /// Per word, whether the transcript marks a pause after it (punctuation):
    /// the flat start puts an `sp` there, so the silence model meets the
    /// short pauses of running speech from the first round on.
    pub pause_after: Vec<bool>,
}

impl Utterance<'_> {
    pub fn frames(&self) -> usize {
        self.features.len() / DIMS
    }
}

/// Per-frame state, and whether the frame stayed in the previous frame's node.
type StateAlignment = Vec<(usize, bool)>;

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

/// Viterbi path of `utt` through its own graph.
pub fn align_one(model: &AcousticModel, utt: &Utterance<'_>) -> Option<(Graph, Path)> {
    let g = build(model, &utt.words);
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
}

/// Train a monophone model from a flat start on `utts`.
pub fn train(utts: &[Utterance<'_>], p: &TrainParams) -> Result<AcousticModel, TrainError> {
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
    let mut model = AcousticModel::flat(&global);

    let mut alis: Vec<Option<StateAlignment>> = utts
        .par_iter()
        .map(|u| equal_alignment(&model, u))
        .collect();
    if alis.iter().all(Option::is_none) {
        return Err(TrainError::NoData);
    }
    let start_gauss = model.num_states();
    let step = p.max_gaussians.saturating_sub(start_gauss) as f64 / p.max_iter_inc.max(1) as f64;
    let mut target_total = start_gauss as f64;
    for it in 0..=p.iterations {
        if it > 0 && p.realign.contains(&it) {
            let fresh: Vec<Option<StateAlignment>> = utts
                .par_iter()
                .map(|u| align_one(&model, u).map(|(g, path)| state_alignment(&g, &path)))
                .collect();
            // An utterance the model cannot fit keeps its previous alignment.
            for (old, new) in alis.iter_mut().zip(fresh) {
                if new.is_some() {
                    *old = new;
                }
            }
        }
        let acc = accumulate(&model, utts, &alis);
        for s in 0..model.num_states() {
            if let Some(g) = reestimate(&model.states[s], &acc.gmm[s], 10.0, &floor) {
                model.states[s] = g;
            }
            let (stay, leave) = (acc.stay[s], acc.leave[s]);
            if stay + leave > 0.0 {
                model.self_loop[s] = ((stay + 0.5) / (stay + leave + 1.0)).clamp(0.05, 0.95) as f32;
            }
        }
        if it > 0 && it <= p.max_iter_inc {
            target_total += step;
            let occ: Vec<f64> = acc.gmm.iter().map(GmmStats::total).collect();
            let targets = split_targets(
                &occ,
                target_total.round() as usize,
                p.power,
                p.min_frames_per_gaussian,
            );
            for (s, &t) in targets.iter().enumerate() {
                if t > model.states[s].components() {
                    model.states[s] = split_to(&model.states[s], t);
                }
            }
        }
    }
    model.training = TrainingInfo {
        key: String::new(),
        utterances: alis.iter().filter(|a| a.is_some()).count(),
        frames: utts.iter().map(Utterance::frames).sum(),
        iterations: p.iterations,
        gaussians: model.gaussians(),
    };
    Ok(model)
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
