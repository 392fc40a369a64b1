//! The gesture model's training task for [`crate::models::train`]: MSE
//! between the predicted and the standardised DAE code of each target
//! frame, windows gathered on the fly ([`super::windows`]), dropout masks
//! drawn from the epoch's generator. The dev loss runs the network in
//! inference mode, its BatchNorm normalising by statistics measured on the
//! training frames with the current weights.

use std::ops::Range;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};

use super::windows::Sequences;
use crate::models::bilstm::{GestureNet, GestureNetConfig, NormStats, Pass};
use crate::models::floats;
use crate::models::train::Task;
use crate::models::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

/// Windows per forward pass when scoring.
const EVAL_BATCH: usize = 512;
/// Training frames the BatchNorm statistics are measured on, at most (evenly spaced).
pub const STATS_FRAMES: usize = 16384;

/// The training and dev windows' inputs and targets.
pub struct GestureTask {
    pub config: GestureNetConfig,
    pub train_x: Sequences,
    /// Standardised codes, one row per train_x row.
    pub train_y: Sequences,
    /// The target rows a training epoch visits (every `stride`-th frame).
    pub targets: Vec<usize>,
    pub dev_x: Sequences,
    pub dev_y: Sequences,
    /// Std of the Gaussian noise added to every (standardised) training input.
    pub input_noise: f64,
    train_spans: Vec<Range<usize>>,
}

impl GestureTask {
    pub fn new(
        config: GestureNetConfig,
        train: (Sequences, Sequences),
        dev: (Sequences, Sequences),
        stride: usize,
        input_noise: f64,
    ) -> Self {
        let targets = (0..train.0.rows()).step_by(stride.max(1)).collect();
        Self {
            config,
            input_noise,
            train_spans: train.0.spans(),
            train_x: train.0,
            train_y: train.1,
            targets,
            dev_x: dev.0,
            dev_y: dev.1,
        }
    }
}

/// The BatchNorm's input statistics (per channel mean and biased variance)
/// over up to [`STATS_FRAMES`] rows of `x`, evenly spaced.
pub fn norm_stats(model: &GestureNet, x: &Sequences) -> NormStats {
    let device = crate::models::cpu();
    let model = model.valid();
    let n = x.rows();
    let step = n.div_ceil(STATS_FRAMES).max(1);
    let rows: Vec<usize> = (0..n).step_by(step).collect();
    let mut sum: Vec<f64> = Vec::new();
    let mut sq: Vec<f64> = Vec::new();
    for chunk in rows.chunks(4096) {
        let f = floats(model.front(x.gather(chunk, &device)).into_data());
        let c = f.len() / chunk.len();
        sum.resize(c, 0.0);
        sq.resize(c, 0.0);
        for row in f.chunks_exact(c) {
            for (k, v) in row.iter().enumerate() {
                sum[k] += f64::from(*v);
                sq[k] += f64::from(*v) * f64::from(*v);
            }
        }
    }
    let count = rows.len().max(1) as f64;
    let mean: Vec<f64> = sum.iter().map(|s| s / count).collect();
    NormStats {
        mean: mean.iter().map(|&m| m as f32).collect(),
        var: sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| (q / count - m * m).max(0.0) as f32)
            .collect(),
    }
}

/// Predicted (standardised) codes of every row of `x`, in inference mode.
pub fn predict_rows(
    model: &GestureNet,
    config: &GestureNetConfig,
    stats: &NormStats,
    x: &Sequences,
) -> Vec<f32> {
    let rows: Vec<usize> = (0..x.rows()).collect();
    predict_targets(model, config, stats, x, &rows)
}

/// Predicted (standardised) codes of rows `targets` of `x`, in inference mode.
pub fn predict_targets(
    model: &GestureNet,
    config: &GestureNetConfig,
    stats: &NormStats,
    x: &Sequences,
    targets: &[usize],
) -> Vec<f32> {
    let device = crate::models::cpu();
    let model = model.valid();
    let spans = x.spans();
    let mut out = Vec::with_capacity(targets.len() * config.output);
    for chunk in targets.chunks(EVAL_BATCH) {
        let steps = x.steps(chunk, &spans, config.window, &device);
        out.extend(floats(model.forward(steps, Pass::Infer(stats)).into_data()));
    }
    out
}

impl Task for GestureTask {
    type Model = GestureNet;

    fn train_rows(&self) -> usize {
        self.targets.len()
    }

    fn batch_loss(
        &self,
        model: &GestureNet,
        _phase: usize,
        batch: &[usize],
        rng: &mut Rng,
        device: &Device,
    ) -> Tensor<1> {
        let rows: Vec<usize> = batch.iter().map(|&b| self.targets[b]).collect();
        let mut steps = self
            .train_x
            .steps(&rows, &self.train_spans, self.config.window, device);
        if self.input_noise > 0.0 {
            let width = self.train_x.width;
            for s in &mut steps {
                let noise: Vec<f32> = (0..rows.len() * width)
                    .map(|_| (rng.normal() * self.input_noise) as f32)
                    .collect();
                *s = s.clone()
                    + Tensor::from_data(TensorData::new(noise, [rows.len(), width]), device);
            }
        }
        let p = self.config.dropout;
        let masks = (0..self.config.window)
            .map(|_| {
                let mut m = vec![1.0f32; rows.len() * self.config.dense];
                if p > 0.0 {
                    rng.fill_mask(&mut m, p, (1.0 / (1.0 - p)) as f32);
                }
                Tensor::from_data(TensorData::new(m, [rows.len(), self.config.dense]), device)
            })
            .collect();
        let out = model.forward(steps, Pass::Train(masks));
        let target = self.train_y.gather(&rows, device);
        (out - target).powi_scalar(2).mean()
    }

    fn dev_loss(&self, model: &GestureNet, _phase: usize) -> Option<f64> {
        if self.dev_x.rows() == 0 {
            return None;
        }
        let stats = norm_stats(model, &self.train_x);
        let pred = predict_rows(model, &self.config, &stats, &self.dev_x);
        let sum: f64 = pred
            .iter()
            .zip(&self.dev_y.values)
            .map(|(p, y)| f64::from(p - y).powi(2))
            .sum();
        Some(sum / pred.len().max(1) as f64)
    }

    fn weights(&self, model: &GestureNet) -> Weights {
        model.weights()
    }

    fn model_of(&self, w: &Weights, device: &Device) -> Result<GestureNet, WeightsError> {
        self.config.build(w, device)
    }
}
