//! The Frechet Gesture Distance (Yoon et al. 2020, GENEA 2021-): windows of
//! joint positions, z-normalised by the training split's statistics, embedded
//! by the encoder of a convolutional autoencoder trained on natural motion
//! ([`crate::models::fgd`]); the FGD is the Frechet distance between the
//! embeddings of the reference's windows and a system's. Also the distance
//! in the raw space of the flattened normalised windows.
//!
//! Owns: [`FgdParams`], the window cutting, the training task, [`fit`] and
//! the fitted [`FgdModel`]. No file I/O.

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::frechet::FrechetReference;
use super::positions::Positions;
use crate::error::InputError;
use crate::models::dae::floats;
use crate::models::fgd::{FgdConfig, FgdNet, NormMode, NormStats};
use crate::models::train::{self, Checkpoint, Hooks, LogRow, PhaseSpec, Task, TrainError};
use crate::models::weights::{Weights, WeightsError};
use crate::rng::{Rng, seed_of};

/// Code version of the FGD encoder; bump when a fit's output changes.
pub const VERSION: u32 = 2;

/// How the FGD's autoencoder is trained (the `[evaluate.fgd]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FgdParams {
    /// Frames per window (GENEA: 60; the reference code also has 30 and 90).
    pub window: usize,
    /// Width of the embedding.
    pub feature: usize,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Adam's beta1 (the reference: 0.5).
    pub beta1: f64,
    pub seed: u64,
    /// Floor of the normalising std per value, cm (the hip-centred Hips are
    /// constant; see data/gesture.toml).
    pub std_floor: f64,
    /// Training windows the BatchNorm statistics are measured on after training
    /// (evenly spaced over all of them).
    pub stats_windows: usize,
    /// Fewest training windows a fit accepts.
    pub min_train_windows: usize,
}

impl Default for FgdParams {
    fn default() -> Self {
        Self {
            window: 60,
            feature: 32,
            epochs: 10,
            batch_size: 64,
            learning_rate: 5e-4,
            beta1: 0.5,
            seed: 1,
            std_floor: 1.0,
            stats_windows: 4096,
            min_train_windows: 16,
        }
    }
}

impl FgdParams {
    /// Frames between window starts: half a window, as the reference.
    pub fn stride(&self) -> usize {
        (self.window / 2).max(1)
    }
}

/// How many windows [`windows`] cuts from a sequence of `frames` frames.
pub fn window_count(frames: usize, window: usize, stride: usize) -> usize {
    if frames < window || window == 0 {
        0
    } else {
        (frames - window) / stride.max(1) + 1
    }
}

/// Windows of `window` frames every `stride` frames of each sequence
/// (`width` values per frame), concatenated row-major.
pub fn windows<'a>(
    sequences: impl IntoIterator<Item = &'a Positions>,
    window: usize,
    stride: usize,
) -> Vec<f64> {
    let mut out = Vec::new();
    for p in sequences {
        let w = p.width();
        let frames = p.frames();
        let mut start = 0;
        while start + window <= frames {
            out.extend_from_slice(&p.values[start * w..(start + window) * w]);
            start += stride;
        }
    }
    out
}

/// A fitted FGD encoder: what an `fgd_model` artifact holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FgdModel {
    pub config: FgdConfig,
    /// The joints of the positions, in order.
    pub joints: Vec<String>,
    /// Frame rate of the positions, Hz.
    pub fps: f64,
    /// Per value of a frame (3 per joint): the training frames' mean and
    /// (floored) std, cm.
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    /// The BatchNorms' inference statistics.
    pub norm: NormStats,
    #[serde(skip)]
    pub weights: Weights,
}

/// Windows per forward pass when embedding.
const CHUNK: usize = 256;

fn tensor3(values: Vec<f32>, shape: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

impl FgdModel {
    fn network(&self, device: &Device) -> Result<FgdNet, InputError> {
        self.config
            .build(&self.weights, device)
            .map_err(|e| InputError::at("weights.json", e.to_string()))
    }

    /// `raw` windows (cm, row-major) z-normalised, as f32.
    pub fn normalise(&self, raw: &[f64]) -> Vec<f32> {
        let d = self.config.dim;
        raw.iter()
            .enumerate()
            .map(|(i, v)| ((v - self.mean[i % d]) / self.std[i % d]) as f32)
            .collect()
    }

    /// Check that positions are of this model's joints and rate.
    pub fn check(&self, p: &Positions, what: &str) -> Result<(), InputError> {
        if p.joints != self.joints || (p.fps - self.fps).abs() > 1e-9 {
            return Err(InputError::at(
                what,
                format!(
                    "positions of [{}] at {} fps; the FGD encoder was trained on [{}] at {} fps",
                    p.joints.join(","),
                    p.fps,
                    self.joints.join(","),
                    self.fps
                ),
            ));
        }
        Ok(())
    }

    /// The embeddings (`feature` wide, row-major) of normalised windows.
    pub fn embed(&self, normalised: &[f32]) -> Result<Vec<f64>, InputError> {
        let device = crate::models::cpu();
        let net = self.network(&device)?;
        let stats = stats_tensors(&self.norm, &device);
        let (n, d) = (self.config.window, self.config.dim);
        // Chunks in parallel (inference with fixed statistics: each window's
        // embedding is independent of the others in its chunk), in order.
        let chunks: Vec<Vec<f64>> = normalised
            .par_chunks(CHUNK * n * d)
            .map(|chunk| {
                let rows = chunk.len() / (n * d);
                let x = tensor3(chunk.to_vec(), [rows, n, d], &device);
                let z = net.encode(x, &mut NormMode::Fixed(&stats));
                floats(z.into_data()).into_iter().map(f64::from).collect()
            })
            .collect();
        Ok(chunks.concat())
    }

    pub fn config_json(&self) -> Vec<u8> {
        crate::models::weights::config_json(self)
    }

    /// The model from an artifact's config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (FgdModel, _) = crate::models::weights::model_from_files(config, weights)?;
        m.weights = w;
        m.network(&crate::models::cpu())
            .map_err(|e| e.in_file("weights.json"))?;
        let widths = [m.mean.len(), m.std.len()];
        if widths != [m.config.dim; 2] || m.joints.len() * 3 != m.config.dim {
            return Err(InputError::at(
                "config.json",
                format!(
                    "mean/std of {widths:?} values for {} joints",
                    m.joints.len()
                ),
            ));
        }
        Ok(m)
    }
}

fn stats_tensors(s: &NormStats, device: &Device) -> Vec<(Tensor<1>, Tensor<1>)> {
    s.0.iter()
        .map(|(m, v)| {
            let t = |x: &Vec<f32>| Tensor::from_data(TensorData::new(x.clone(), [x.len()]), device);
            (t(m), t(v))
        })
        .collect()
}

/// Frames between scored windows' starts: `stride`, or half a window when 0
/// (the reference's system table; its per-sequence table uses 1).
pub fn scoring_stride(window: usize, stride: usize) -> usize {
    if stride == 0 {
        (window / 2).max(1)
    } else {
        stride
    }
}

/// The Frechet distances of a system's windows to the reference's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fgd {
    /// In the encoder's feature space (the FGD).
    pub feature: f64,
    /// In the space of the flattened normalised windows.
    pub raw: f64,
    /// Windows on each side (reference, system).
    pub windows: (usize, usize),
}

/// The reference side of FGDs, computed once for every system: the
/// embeddings' and the raw windows' moments.
pub struct FgdReference {
    feature: FrechetReference,
    raw: FrechetReference,
    windows: usize,
    /// Frames between window starts, on both sides.
    stride: usize,
}

impl FgdReference {
    /// Windows every `stride` frames (0: half a window, [`scoring_stride`]);
    /// None with fewer than two windows.
    pub fn new(
        model: &FgdModel,
        reference: &[&Positions],
        stride: usize,
    ) -> Result<Option<Self>, InputError> {
        let (n, d) = (model.config.window, model.config.dim);
        let stride = scoring_stride(n, stride);
        let r = model.normalise(&windows(reference.iter().copied(), n, stride));
        let count = r.len() / (n * d);
        if count < 2 {
            return Ok(None);
        }
        let e = model.embed(&r)?;
        let wide: Vec<f64> = r.iter().map(|&x| f64::from(x)).collect();
        let (Some(feature), Some(raw)) = (
            FrechetReference::new(&e, model.config.feature),
            FrechetReference::new(&wide, n * d),
        ) else {
            return Ok(None);
        };
        Ok(Some(Self {
            feature,
            raw,
            windows: count,
            stride,
        }))
    }

    /// The FGD of `system`'s sequences; None with fewer than two windows.
    pub fn distance(
        &self,
        model: &FgdModel,
        system: &[&Positions],
    ) -> Result<Option<Fgd>, InputError> {
        let (n, d) = (model.config.window, model.config.dim);
        let s = model.normalise(&windows(system.iter().copied(), n, self.stride));
        let count = s.len() / (n * d);
        if count < 2 {
            return Ok(None);
        }
        let e = model.embed(&s)?;
        let wide: Vec<f64> = s.iter().map(|&x| f64::from(x)).collect();
        let feature = self.feature.distance(&e);
        let raw = self.raw.distance(&wide);
        Ok(feature.zip(raw).map(|(feature, raw)| Fgd {
            feature,
            raw,
            windows: (self.windows, count),
        }))
    }
}

/// The FGD of `system`'s sequences against `reference`'s, windows every
/// `stride` frames (0: half a window); None with fewer than two windows on a side.
pub fn fgd(
    model: &FgdModel,
    reference: &[&Positions],
    system: &[&Positions],
    stride: usize,
) -> Result<Option<Fgd>, InputError> {
    match FgdReference::new(model, reference, stride)? {
        Some(r) => r.distance(model, system),
        None => Ok(None),
    }
}

/// The autoencoder's training task: normalised windows in, the same out;
/// loss = mean |recon - x| + mean |diff(recon) - diff(x)| along time.
pub struct FgdTask {
    pub config: FgdConfig,
    /// Normalised windows, row-major `[windows, window, dim]`.
    pub train: Vec<f32>,
}

impl FgdTask {
    pub fn rows(&self) -> usize {
        self.train.len() / (self.config.window * self.config.dim)
    }
}

/// Mean |a - b| + mean |diff(a) - diff(b)| over the time axis (1).
fn recon_loss(out: Tensor<3>, target: Tensor<3>) -> Tensor<1> {
    let [b, n, d] = out.dims();
    let diff = |x: Tensor<3>| x.clone().slice([0..b, 1..n, 0..d]) - x.slice([0..b, 0..n - 1, 0..d]);
    let pose = (out.clone() - target.clone()).abs().mean();
    let motion = (diff(out) - diff(target)).abs().mean();
    pose + motion
}

impl Task for FgdTask {
    type Model = FgdNet;

    fn train_rows(&self) -> usize {
        self.rows()
    }

    fn batch_loss(
        &self,
        model: &FgdNet,
        _phase: usize,
        batch: &[usize],
        _rng: &mut Rng,
        device: &Device,
    ) -> Tensor<1> {
        let (n, d) = (self.config.window, self.config.dim);
        let mut x = Vec::with_capacity(batch.len() * n * d);
        for &r in batch {
            x.extend_from_slice(&self.train[r * n * d..(r + 1) * n * d]);
        }
        let x = tensor3(x, [batch.len(), n, d], device);
        let mut mode = NormMode::Batch(Vec::new());
        let z = model.encode(x.clone(), &mut mode);
        let out = model.decode(z, &mut mode);
        recon_loss(out, x)
    }

    fn dev_loss(&self, _: &FgdNet, _: usize) -> Option<f64> {
        None
    }

    fn weights(&self, model: &FgdNet) -> Weights {
        model.weights()
    }

    fn model_of(&self, w: &Weights, device: &Device) -> Result<FgdNet, WeightsError> {
        self.config.build(w, device)
    }
}

/// Why a fit failed.
#[derive(Debug, thiserror::Error)]
pub enum FgdFitError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// The phase of a fit (one: the reference trains the autoencoder end to end).
pub fn train_params(p: &FgdParams) -> train::TrainParams {
    train::TrainParams {
        batch_size: p.batch_size,
        seed: p.seed,
        phases: vec![PhaseSpec {
            name: "autoencoder".to_string(),
            epochs: p.epochs,
            learning_rate: p.learning_rate,
            patience: 0,
        }],
        beta1: p.beta1,
        weight_decay: 0.0,
    }
}

/// Per-value mean and floored std of every frame of `sequences`.
fn moments(sequences: &[&Positions], dim: usize, floor: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut sum, mut sq, mut n) = (vec![0.0; dim], vec![0.0; dim], 0usize);
    for p in sequences {
        for f in p.values.chunks(dim) {
            for (k, v) in f.iter().enumerate() {
                sum[k] += v;
                sq[k] += v * v;
            }
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
    let std = sq
        .iter()
        .zip(&mean)
        .map(|(q, m)| (q / n - m * m).max(0.0).sqrt().max(floor))
        .collect();
    (mean, std)
}

/// Train the FGD autoencoder on the natural motion `train` (positions of one
/// joint set and rate), resuming from `resume` when given.
pub fn fit(
    train: &[&Positions],
    params: &FgdParams,
    resume: Option<Checkpoint>,
    hooks: &mut dyn Hooks,
) -> Result<(FgdModel, Vec<LogRow>), FgdFitError> {
    let first = train
        .first()
        .ok_or_else(|| InputError::new("no training sequences for the FGD encoder"))?;
    for (i, p) in train.iter().enumerate() {
        if p.joints != first.joints || p.fps != first.fps {
            return Err(InputError::at(
                format!("training sequence {i}"),
                "positions of other joints or another frame rate than the first",
            )
            .into());
        }
        if let Some(k) = p.values.iter().position(|v| !v.is_finite()) {
            return Err(InputError::at(
                format!("training sequence {i} value {k}"),
                "not a finite position",
            )
            .into());
        }
    }
    let config = FgdConfig {
        dim: first.width(),
        window: params.window,
        feature: params.feature,
    };
    if config.encoded_length().is_none() {
        return Err(InputError::at(
            "evaluate.fgd.window",
            format!(
                "{} frames is too short a window (at least 11)",
                params.window
            ),
        )
        .into());
    }
    let (mean, std) = moments(train, config.dim, params.std_floor);
    let mut model = FgdModel {
        config: config.clone(),
        joints: first.joints.clone(),
        fps: first.fps,
        mean,
        std,
        norm: NormStats(Vec::new()),
        weights: Weights::default(),
    };
    let data = model.normalise(&windows(
        train.iter().copied(),
        params.window,
        params.stride(),
    ));
    let task = FgdTask {
        config: config.clone(),
        train: data,
    };
    if task.rows() < params.min_train_windows.max(2) {
        return Err(InputError::at(
            "motion (train)",
            format!(
                "{} windows of {} frames, the FGD encoder needs at least {} \
                 (evaluate.fgd.min_train_windows; a shorter evaluate.fgd.window gives more)",
                task.rows(),
                params.window,
                params.min_train_windows
            ),
        )
        .into());
    }
    let device = crate::models::cpu().autodiff();
    let mut rng = Rng::new(seed_of("fgd/init", params.seed));
    let initial = config
        .init(&mut rng)
        .map_err(|e| InputError::new(e.to_string()))?;
    let trained = train::train(
        &task,
        &train_params(params),
        &initial,
        resume,
        &device,
        hooks,
    )?;
    model.weights = trained.model.weights();
    model.norm = norm_stats(&model, &task.train, params.stats_windows)?;
    Ok((model, trained.log))
}

/// The BatchNorms' population statistics over up to `limit` evenly spaced
/// training windows, each layer seeing the previous layers' outputs.
fn norm_stats(model: &FgdModel, train: &[f32], limit: usize) -> Result<NormStats, InputError> {
    let (n, d) = (model.config.window, model.config.dim);
    let rows = train.len() / (n * d);
    let take = rows.min(limit.max(2));
    let mut x = Vec::with_capacity(take * n * d);
    for k in 0..take {
        let r = k * rows / take;
        x.extend_from_slice(&train[r * n * d..(r + 1) * n * d]);
    }
    let device = crate::models::cpu();
    let net = model.network(&device)?.valid();
    let mut mode = NormMode::Batch(Vec::new());
    let z = net.encode(tensor3(x, [take, n, d], &device), &mut mode);
    let _ = net.decode(z, &mut mode);
    let NormMode::Batch(seen) = mode else {
        unreachable!("the mode stays Batch")
    };
    Ok(NormStats(
        seen.into_iter()
            .map(|(m, v)| (floats(m.into_data()), floats(v.into_data())))
            .collect(),
    ))
}
