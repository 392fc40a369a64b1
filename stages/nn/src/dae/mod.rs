//! The motion representation (paper 2.3): the denoising autoencoder's
//! scaling, training task, fitted model (encode, decode), the `dae_codes`
//! table and the reconstruction metrics.
//!
//! The network itself is [`crate::models::dae`]; the loop is
//! [`crate::models::train`]. Choices the paper leaves open, with the
//! reasons, are in the README's "DAE" section.

pub mod codes;
pub mod eval;
pub mod model;
pub mod scaling;
pub mod task;

use serde::{Deserialize, Serialize};

use crate::models::dae::{DaeConfig, DropoutAt};
use crate::models::train::{self, Checkpoint, Hooks, PhaseSpec, TrainParams};
use gesture_core::error::InputError;
use gesture_core::rng::{Rng, seed_of};
pub use model::DaeModel;
use scaling::Scaling;
use task::{DaeTask, PHASES};

/// Code version of the DAE stages; bump when their output changes.
pub const VERSION: u32 = 2;

/// The `[dae]` params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaeParams {
    /// Width of the outer hidden layers (paper: 325).
    pub hidden: usize,
    /// Width of the code, the BiLSTM's target (paper: 40).
    pub code: usize,
    /// Dropout rate (paper: 0.1).
    pub dropout: f64,
    /// Where dropout applies: hidden (the 325-wide activations) | all (every layer's input) | none.
    pub dropout_at: DropoutAt,
    /// Input noise: this factor x each dimension's std (paper: 0.01).
    pub noise: f64,
    pub batch_size: usize,
    /// Epochs of each greedy pretraining phase (paper: 50).
    pub pretrain_epochs: usize,
    pub pretrain_learning_rate: f64,
    /// Epochs of fine-tuning the whole network (paper: 20).
    pub finetune_epochs: usize,
    pub finetune_learning_rate: f64,
    /// Stop a phase after this many epochs without a better dev loss (0: run every epoch).
    pub patience: usize,
    pub seed: u64,
    /// Fewest training frames a fit accepts.
    pub min_train_frames: usize,
}

impl Default for DaeParams {
    fn default() -> Self {
        Self {
            hidden: 325,
            code: 40,
            dropout: 0.1,
            dropout_at: DropoutAt::Hidden,
            noise: 0.01,
            batch_size: 128,
            pretrain_epochs: 50,
            pretrain_learning_rate: 1e-3,
            finetune_epochs: 20,
            finetune_learning_rate: 1e-4,
            patience: 0,
            seed: 1,
            min_train_frames: 256,
        }
    }
}

impl DaeParams {
    pub fn network(&self, joints: usize) -> DaeConfig {
        DaeConfig {
            input: joints * 3,
            hidden: self.hidden,
            code: self.code,
            dropout: self.dropout,
            dropout_at: self.dropout_at,
        }
    }

    pub fn train_params(&self) -> TrainParams {
        let phase = |name: &str, epochs, learning_rate| PhaseSpec {
            name: name.to_string(),
            epochs,
            learning_rate,
            patience: self.patience,
        };
        TrainParams {
            batch_size: self.batch_size,
            seed: self.seed,
            phases: vec![
                phase(PHASES[0], self.pretrain_epochs, self.pretrain_learning_rate),
                phase(PHASES[1], self.pretrain_epochs, self.pretrain_learning_rate),
                phase(PHASES[2], self.finetune_epochs, self.finetune_learning_rate),
            ],
            beta1: 0.9,
            weight_decay: 0.0,
        }
    }
}

/// The frames a fit learns from: row-major exp maps (rad), `joints.len() * 3` wide.
pub struct FitData<'a> {
    pub joints: &'a [String],
    pub train: &'a [f32],
    pub dev: &'a [f32],
    /// motion_stats: per-dimension mean and std over the train frames (rad).
    pub mean: &'a [f64],
    pub std: &'a [f64],
}

pub use crate::models::train::FitError;

/// Check the frames: finite values, the joints' width, enough of them.
fn check(data: &FitData<'_>, params: &DaeParams) -> Result<usize, InputError> {
    let width = data.joints.len() * 3;
    if width == 0 {
        return Err(InputError::at("motion.joints", "no joints selected"));
    }
    if data.mean.len() != width || data.std.len() != width {
        return Err(InputError::at(
            "motion_stats",
            format!(
                "{} dimensions, the {} joints of the motion params have {width}",
                data.mean.len(),
                data.joints.len()
            ),
        ));
    }
    for (name, rows) in [("motion (train)", data.train), ("motion (dev)", data.dev)] {
        if rows.len() % width != 0 {
            return Err(InputError::at(
                format!("{name}.expmap"),
                format!("{} values are not rows of {width}", rows.len()),
            ));
        }
        if let Some(i) = rows.iter().position(|v| !v.is_finite()) {
            return Err(InputError::at(
                format!("{name}.expmap row {} value {}", i / width, i % width),
                format!("{} is not a finite angle", rows[i]),
            ));
        }
    }
    let frames = data.train.len() / width;
    if frames < params.min_train_frames {
        return Err(InputError::at(
            "motion (train)",
            format!(
                "{frames} training frames, the DAE needs at least {} (dae.min_train_frames)",
                params.min_train_frames
            ),
        ));
    }
    Ok(width)
}

/// Train the DAE on `data` (resuming from `resume` when given), reporting
/// to `hooks`; returns the fitted model and the training log.
pub fn fit(
    data: &FitData<'_>,
    params: &DaeParams,
    resume: Option<Checkpoint>,
    hooks: &mut dyn Hooks,
) -> Result<(DaeModel, Vec<train::LogRow>), FitError> {
    check(data, params)?;
    let config = params.network(data.joints.len());
    let scaling = Scaling::fit(data.train, data.mean, data.std, params.noise)?;
    let task = DaeTask::new(config.clone(), &scaling, data.train, data.dev);
    let device = crate::models::cpu().autodiff();
    let mut rng = Rng::new(seed_of("dae/init", params.seed));
    let initial = config.init(&mut rng, &device).weights();
    let trained = train::train(
        &task,
        &params.train_params(),
        &initial,
        resume,
        &device,
        hooks,
    )?;
    let model = DaeModel {
        config,
        joints: data.joints.to_vec(),
        scaling,
        weights: trained.model.weights(),
    };
    Ok((model, trained.log))
}
