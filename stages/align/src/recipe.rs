//! What a training run reads: its params and its utterances. Both the
//! training rounds ([`super::train`]) and their checkpoints
//! ([`super::checkpoint`], which fingerprint them) use these, so they live
//! below both.

use serde::{Deserialize, Serialize};

use super::features::DIMS;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainParams {
    /// Rounds of re-estimation after the flat start.
    pub iterations: usize,
    /// Gaussians in the whole model at the end of mixture growth...
    pub max_gaussians: usize,
    /// ...but at most one per this many frames of training audio, so a small
    /// corpus gets a small model (measured on the demo corpus: 200 Gaussians
    /// for 5.7 min place boundaries better than 1000).
    pub corpus_frames_per_gaussian: f64,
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
    /// Tied triphone states at most (0: stop after the monophones).
    pub triphone_leaves: usize,
    /// A tied state needs at least this many frames of its contexts.
    pub triphone_min_leaf_frames: f64,
    /// Rounds of triphone re-estimation.
    pub triphone_iterations: usize,
    /// Gaussians in the triphone model once mixture growth ends.
    pub triphone_gaussians: usize,
    /// Triphone rounds that realign first (1-based).
    pub triphone_realign: Vec<usize>,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            iterations: 40,
            max_gaussians: 1000,
            corpus_frames_per_gaussian: 170.0,
            max_iter_inc: 30,
            realign: (1..=40).collect(),
            power: 0.25,
            min_frames_per_gaussian: 20.0,
            var_floor: 0.01,
            triphone_leaves: 0,
            triphone_min_leaf_frames: 100.0,
            triphone_iterations: 35,
            triphone_gaussians: 10000,
            triphone_realign: vec![10, 20, 30],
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
