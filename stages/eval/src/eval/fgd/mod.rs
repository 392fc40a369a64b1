//! The Frechet Gesture Distance (Yoon et al. 2020, GENEA 2021-): windows of
//! joint positions, z-normalised by the training split's statistics, embedded
//! by the encoder of a convolutional autoencoder trained on natural motion
//! ([`gesture_nn::models::fgd`]); the FGD is the Frechet distance between the
//! embeddings of the reference's windows and a system's. Also the distance
//! in the raw space of the flattened normalised windows.
//!
//! Owns: [`FgdParams`], the window cutting, the training task, [`fit`] and
//! the fitted [`FgdModel`]. No file I/O.

use burn::tensor::{Device, Tensor, TensorData};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::frechet::FrechetReference;
use super::positions::Positions;
use gesture_core::error::InputError;
use gesture_nn::models::fgd::{FgdConfig, FgdNet, NormMode, NormStats};
use gesture_nn::models::floats;
use gesture_nn::models::weights::Weights;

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
        let device = gesture_nn::models::cpu();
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
        gesture_nn::models::weights::config_json(self)
    }

    /// The model from an artifact's config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (FgdModel, _) =
            gesture_nn::models::weights::model_from_files(config, weights)?;
        m.weights = w;
        m.network(&gesture_nn::models::cpu())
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

mod fit;
pub use fit::{FgdTask, fit, train_params};
pub use gesture_nn::models::train::FitError;
