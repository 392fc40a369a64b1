//! Fitting the FGD encoder: the autoencoder's training task on normalised
//! windows of natural motion, the phase, the normalisation statistics.

use burn::module::Module;
use burn::tensor::{Device, Tensor};

use super::{FgdModel, FgdParams, tensor3, windows};
use crate::eval::positions::Positions;
use gesture_core::error::InputError;
use gesture_core::rng::{Rng, seed_of};
use gesture_nn::models::fgd::{FgdConfig, FgdNet, NormMode, NormStats};
use gesture_nn::models::floats;
use gesture_nn::models::train::{self, Checkpoint, FitError, Hooks, LogRow, PhaseSpec, Task};
use gesture_nn::models::weights::{Weights, WeightsError};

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
) -> Result<(FgdModel, Vec<LogRow>), FitError> {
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
    let device = gesture_nn::models::cpu().autodiff();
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
    let device = gesture_nn::models::cpu();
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
