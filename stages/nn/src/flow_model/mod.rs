//! The flow generator as a fitted model (`[flow]`, beyond the paper): the
//! rectified flow of [`crate::models::flow`] over windows of standardised
//! DAE codes, conditioned on the vectoriser's per-frame input rows (the
//! BiLSTM's inputs), trained by [`crate::models::train`] (checkpoint per
//! epoch, the best dev epoch kept) and sampled with a seed.
//!
//! Owns [`FlowParams`], [`fit`] and [`FlowModel`]; the network and the
//! sampler are `models::flow`'s, the windows `task.rs`'s. A sentence's
//! noise is drawn from the hash of its own input rows and the sample's
//! seed, so the same speech gives the same motion in the predict stage
//! and in `gesture synthesize`, whatever else is in the batch, and sample
//! `k` of seed `s` is the same bytes on every run and thread count.

pub mod task;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::gesture::predict::{CodePredictor, Draw};
use crate::gesture::windows::Sequences;
use crate::gesture::{standardisation, standardise};
use crate::models::flow::{FlowConfig, Prediction, SampleParams};
use crate::models::train::{self, Checkpoint, FitError, Hooks, LogRow, PhaseSpec, TrainParams};
use crate::models::weights::Weights;
use gesture_core::error::InputError;
use gesture_core::rng::{Rng, seed_of, seed_of_bytes};
use gesture_text::layout::Group;
use task::{FlowTask, windows};

/// Code version of the flow stage; bump when its output changes.
pub const VERSION: u32 = 1;

/// The `[flow]` params. The defaults are for a real corpus; the demo's
/// preset is in `data/demo/corpus.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlowParams {
    /// Whether the pipeline fits it (stage `flow`, system `flow`).
    pub train: bool,
    /// Feature groups of the condition; empty: the `[model]` inputs.
    pub inputs: Vec<Group>,
    /// Frames per window, in training and sampling.
    pub window: usize,
    /// Frames a window shares with the one before when sampling a long
    /// sentence (the network's seed frames).
    pub overlap: usize,
    /// Frames between the starts of training windows.
    pub hop: usize,
    /// The network (see [`FlowConfig`]).
    pub hidden: usize,
    pub blocks: usize,
    pub kernel: usize,
    pub time_frequencies: usize,
    pub condition_dropout: f64,
    /// The network's target: `clean` codes or the `velocity`.
    pub predicts: Prediction,
    pub batch_size: usize,
    pub epochs: usize,
    /// Stop after this many epochs without a better dev loss (0: never).
    pub patience: usize,
    pub learning_rate: f64,
    pub seed: u64,
    /// Euler steps from noise to codes. Sampling settings, not the fit's:
    /// left out of the stage's key (the predict stage's [`Draw`] carries
    /// them), so changing them resamples without retraining.
    #[serde(skip_serializing)]
    pub steps: usize,
    /// Classifier-free guidance weight (1: none, one pass per step).
    #[serde(skip_serializing)]
    pub guidance: f64,
    /// Fewest training frames a fit accepts.
    pub min_train_frames: usize,
}

impl Default for FlowParams {
    fn default() -> Self {
        Self {
            train: false,
            inputs: Vec::new(),
            window: 64,
            overlap: 8,
            hop: 16,
            hidden: 128,
            blocks: 5,
            kernel: 5,
            time_frequencies: 16,
            condition_dropout: 0.1,
            predicts: Prediction::Clean,
            batch_size: 32,
            epochs: 200,
            patience: 20,
            learning_rate: 1e-3,
            seed: 1,
            steps: 20,
            guidance: 1.0,
            min_train_frames: 256,
        }
    }
}

impl FlowParams {
    /// The network for `code` values per frame under `condition` inputs.
    pub fn network(&self, code: usize, condition: usize) -> FlowConfig {
        FlowConfig {
            code,
            condition,
            hidden: self.hidden,
            blocks: self.blocks,
            kernel: self.kernel,
            time_frequencies: self.time_frequencies,
            condition_dropout: self.condition_dropout,
            predicts: self.predicts,
            seed_frames: self.overlap,
        }
    }

    fn train_params(&self) -> TrainParams {
        TrainParams {
            batch_size: self.batch_size,
            seed: self.seed,
            phases: vec![PhaseSpec {
                name: "flow".into(),
                epochs: self.epochs,
                learning_rate: self.learning_rate,
                patience: self.patience,
            }],
            beta1: 0.9,
            weight_decay: 0.0,
        }
    }

    /// Refuse settings the windows cannot work with, naming the key.
    fn check(&self) -> Result<(), InputError> {
        let bad = |key: &str, why: String| Err(InputError::at(format!("flow.{key}"), why));
        if self.window < 2 {
            return bad(
                "window",
                format!("must be at least 2 frames, got {}", self.window),
            );
        }
        if self.overlap >= self.window {
            return bad(
                "overlap",
                format!(
                    "must be below the window ({} frames), got {}",
                    self.window, self.overlap
                ),
            );
        }
        if self.hop == 0 || self.batch_size == 0 {
            return bad("hop / batch_size", "must be at least 1".into());
        }
        if self.kernel.is_multiple_of(2) {
            return bad("kernel", format!("must be odd, got {}", self.kernel));
        }
        Ok(())
    }
}

/// A fitted flow generator: everything sampling needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlowModel {
    pub config: FlowConfig,
    pub inputs: Vec<Group>,
    /// Per-dimension mean and std of the train codes.
    pub code_mean: Vec<f32>,
    pub code_std: Vec<f32>,
    pub window: usize,
    pub overlap: usize,
    /// The seed of sample 1 (`gesture synthesize --seed` picks another).
    pub seed: u64,
    /// Windows trained on, and the dev loss of the kept epoch.
    pub train_windows: usize,
    pub dev_loss: Option<f64>,
    #[serde(skip)]
    pub weights: Weights,
}

/// Train on per-sentence input rows `x` and DAE codes `codes` of the train
/// and dev splits (resuming from `resume`), reporting to `hooks`.
pub fn fit(
    (train_x, train_codes): (Sequences, Sequences),
    (dev_x, dev_codes): (Sequences, Sequences),
    params: &FlowParams,
    resume: Option<Checkpoint>,
    hooks: &mut dyn Hooks,
) -> Result<(FlowModel, Vec<LogRow>), FitError> {
    params.check()?;
    if train_x.rows() < params.min_train_frames {
        return Err(InputError::at(
            "train split",
            format!(
                "{} training frames, the flow needs at least {} (flow.min_train_frames)",
                train_x.rows(),
                params.min_train_frames
            ),
        )
        .into());
    }
    let config = params.network(train_codes.width, train_x.width);
    let (code_mean, code_std) = standardisation(&train_codes);
    let train_y = standardise(&train_codes, &code_mean, &code_std);
    let dev_y = standardise(&dev_codes, &code_mean, &code_std);
    let train_windows = windows(&train_x, params.window, params.hop);
    let dev_windows = windows(&dev_x, params.window, params.window);
    let task = FlowTask {
        config: config.clone(),
        window: params.window,
        train: (train_x, train_y, train_windows),
        dev: (dev_x, dev_y, dev_windows),
        dev_seed: params.seed,
    };
    let device = crate::models::cpu().autodiff();
    let mut rng = Rng::new(seed_of("flow/init", params.seed));
    let initial = config.init(&mut rng, &device).weights();
    let trained = train::train(
        &task,
        &params.train_params(),
        &initial,
        resume,
        &device,
        hooks,
    )?;
    let dev_loss = trained
        .log
        .iter()
        .rev()
        .find(|r| r.best)
        .and_then(|r| r.val_loss);
    let model = FlowModel {
        config,
        inputs: params.inputs.clone(),
        code_mean,
        code_std,
        window: params.window,
        overlap: params.overlap,
        seed: params.seed,
        train_windows: task.train.2.len(),
        dev_loss,
        weights: trained.model.weights(),
    };
    Ok((model, trained.log))
}

impl FlowModel {
    /// The model from an artifact's config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (FlowModel, _) = crate::models::weights::model_from_files(config, weights)?;
        m.config
            .build(&w, &crate::models::cpu())
            .map_err(|e| InputError::new(e.to_string()).in_file("weights.json"))?;
        m.weights = w;
        Ok(m)
    }

    /// Codes (`config.code` per row of `x`) of sample `draw` under `seed`
    /// with `sampling`'s steps: each sentence sampled on its own, its noise
    /// from its input rows.
    pub fn sample(
        &self,
        x: &Sequences,
        (seed, draw): (u64, u64),
        sampling: &SampleParams,
    ) -> Result<Vec<f32>, InputError> {
        if sampling.steps == 0 {
            return Err(InputError::at("flow.steps", "must be at least 1"));
        }
        if x.width != self.config.condition {
            return Err(InputError::new(format!(
                "inputs of {} values per frame, the flow was trained on {}",
                x.width, self.config.condition
            )));
        }
        let net = self
            .config
            .build(&self.weights, &crate::models::cpu())
            .map_err(|e| InputError::new(e.to_string()))?;
        let sample_seed = seed_of(&format!("sample/{draw}"), seed);
        let code = self.config.code;
        let sentences: Vec<Vec<f32>> = x
            .sentences
            .par_iter()
            .map(|s| {
                let rows = &x.values[s.start * x.width..s.end * x.width];
                let bytes: Vec<u8> = rows.iter().flat_map(|v| v.to_le_bytes()).collect();
                let mut rng = Rng::new(seed_of_bytes(&bytes, sample_seed));
                let window = (self.window, self.overlap);
                net.sample_long(rows, x.width, window, sampling, &mut rng)
            })
            .collect();
        let mut out = Vec::with_capacity(x.rows() * code);
        for s in sentences {
            for row in s.chunks_exact(code) {
                out.extend(
                    row.iter()
                        .enumerate()
                        .map(|(k, v)| v * self.code_std[k] + self.code_mean[k]),
                );
            }
        }
        Ok(out)
    }
}

impl CodePredictor for FlowModel {
    fn inputs(&self) -> &[Group] {
        &self.inputs
    }

    fn code_width(&self) -> usize {
        self.config.code
    }

    /// Sample 1 under the model's own seed, at the default steps.
    fn predict_codes(&self, x: &Sequences) -> Result<Vec<f32>, InputError> {
        self.sample_codes(x, &Draw::default())
    }

    fn sample_codes(&self, x: &Sequences, draw: &Draw) -> Result<Vec<f32>, InputError> {
        let sampling = SampleParams {
            steps: draw.steps,
            guidance: draw.guidance,
        };
        let seed = draw.seed.unwrap_or(self.seed);
        self.sample(x, (seed, draw.sample), &sampling)
    }

    fn is_sampled(&self) -> bool {
        true
    }
}
