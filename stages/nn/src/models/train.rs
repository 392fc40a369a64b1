//! The training loop every model uses: phases of epochs over a seeded batch
//! order, Adam, best-model selection and early stopping on dev, and a
//! checkpoint after every epoch from which a killed run resumes exactly.
//!
//! Ours rather than burn's `Learner` so that every source of randomness is
//! explicit: epoch `e` of phase `p` draws its batch order, noise and dropout
//! from `Rng::new(seed_of("p/e", seed))`, so a resumed run needs no saved
//! generator state and repeats an uninterrupted one bit for bit. No file
//! I/O: checkpoints go to the caller as bytes.

use burn::module::Module;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::weights::{Weights, WeightsError};
use gesture_core::error::InputError;
use gesture_core::rng::{Rng, seed_of};

/// One phase of a run: its epochs, learning rate and early stopping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseSpec {
    /// Name in the training log (`pretrain1`, `finetune`, ...).
    pub name: String,
    pub epochs: usize,
    pub learning_rate: f64,
    /// Stop the phase after this many epochs without a better dev loss (0: never).
    pub patience: usize,
}

/// One row of the training log (the `training_log` table, less the model name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogRow {
    pub phase: String,
    /// 1-based within the phase.
    pub epoch: usize,
    /// Mean training loss over the epoch's batches (with noise and dropout).
    pub train_loss: f64,
    /// Loss on the dev set (clean input, no dropout), when there is one.
    pub val_loss: Option<f64>,
    pub learning_rate: f64,
    /// Whether this epoch's weights are the phase's best so far.
    pub best: bool,
}

/// The model-specific part of a run.
pub trait Task {
    type Model: Module;
    /// Rows of the training set; batches are sets of row indices.
    fn train_rows(&self) -> usize;
    /// Mean loss of `phase` over training rows `batch`, drawing noise and
    /// dropout from `rng`, on `device` (autodiff enabled).
    fn batch_loss(
        &self,
        model: &Self::Model,
        phase: usize,
        batch: &[usize],
        rng: &mut Rng,
        device: &Device,
    ) -> Tensor<1>;
    /// Loss of `phase` on the dev set, or None without a dev set.
    fn dev_loss(&self, model: &Self::Model, phase: usize) -> Option<f64>;
    fn weights(&self, model: &Self::Model) -> Weights;
    fn model_of(&self, w: &Weights, device: &Device) -> Result<Self::Model, WeightsError>;
}

/// The loop's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainParams {
    pub batch_size: usize,
    pub seed: u64,
    pub phases: Vec<PhaseSpec>,
    /// Adam's first-moment decay (0.9; the FGD autoencoder's reference uses 0.5).
    pub beta1: f64,
    /// L2 penalty added to every gradient (Adam's `weight_decay`, as in
    /// PyTorch's Adam and Keras's kernel regulariser); 0: none.
    #[serde(default)]
    pub weight_decay: f64,
}

/// The best weights of the current phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    pub epoch: usize,
    pub val_loss: Option<f64>,
    pub weights: Weights,
}

/// Everything needed to continue a run after its last finished epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The phase the next epoch belongs to (== phases.len() when done).
    pub phase: usize,
    /// Epochs of that phase already done.
    pub epochs_done: usize,
    /// Epochs since the phase's best dev loss.
    pub stale: usize,
    pub model: Weights,
    pub best: Option<Best>,
    pub log: Vec<LogRow>,
    /// Adam's state (burn's bytes; valid because models use fixed param ids).
    #[serde(skip)]
    pub optimizer: Vec<u8>,
}

impl Checkpoint {
    /// One buffer: JSON length (8 bytes LE), the JSON, the optimizer state.
    pub fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::to_vec(self).expect("checkpoint serialises");
        let mut out = (json.len() as u64).to_le_bytes().to_vec();
        out.extend(json);
        out.extend(&self.optimizer);
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let head = bytes.get(..8).ok_or("checkpoint too short")?;
        let n = u64::from_le_bytes(head.try_into().expect("8 bytes")) as usize;
        let json = bytes.get(8..8 + n).ok_or("checkpoint truncated")?;
        let mut ck: Checkpoint = serde_json::from_slice(json).map_err(|e| e.to_string())?;
        ck.optimizer = bytes[8 + n..].to_vec();
        Ok(ck)
    }
}

/// What the loop tells its caller as it goes.
pub trait Hooks {
    /// After each batch: (batch index, batches in the epoch, the batch's loss).
    fn batch(&mut self, _phase: &PhaseSpec, _epoch: usize, _batch: usize, _of: usize, _loss: f64) {}
    /// After each epoch's log row, before its checkpoint.
    fn epoch(&mut self, _row: &LogRow) {}
    /// Persist the checkpoint; an Err stops the run.
    fn checkpoint(&mut self, ck: &Checkpoint) -> Result<(), String>;
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("the checkpoint does not fit this run: {0}")]
    Checkpoint(String),
    #[error("saving a checkpoint: {0}")]
    Save(String),
    #[error("the training loss became {0} in phase {1}, epoch {2}")]
    Diverged(f64, String, usize),
    #[error("no training rows")]
    Empty,
}

/// Why a fit failed: its input, or the training loop (every model's fit
/// reports this one type, so the pipeline handles them alike).
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// A finished run: the final weights and the whole log.
pub struct Trained<M> {
    pub model: M,
    pub log: Vec<LogRow>,
}

/// The row order of epoch `epoch` of `phase`, and the generator the epoch
/// continues with for noise and dropout.
fn epoch_order(rows: usize, phase: &str, epoch: usize, seed: u64) -> (Vec<usize>, Rng) {
    let mut rng = Rng::new(seed_of(&format!("{phase}/{epoch}"), seed));
    let mut order: Vec<usize> = (0..rows).collect();
    for i in (1..rows).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    (order, rng)
}

/// One optimizer step of phase `phase` on training rows `batch`: the
/// updated model and the batch's loss (before the update).
pub fn step<T: Task>(
    task: &T,
    model: T::Model,
    optim: &mut ModuleOptimizer,
    (phase, spec): (usize, &PhaseSpec),
    batch: &[usize],
    rng: &mut Rng,
    device: &Device,
) -> (T::Model, f64) {
    let loss = task.batch_loss(&model, phase, batch, rng, device);
    let value = f64::from(loss.clone().into_scalar::<f32>());
    let grads = GradientsParams::from_grads(loss.backward(), &model);
    (optim.step(spec.learning_rate, model, grads), value)
}

/// A fresh Adam: betas `beta1`, 0.999 and epsilon 1e-8, as in the Adam
/// paper, TensorFlow's AdamOptimizer (the reference code) and PyTorch
/// (burn's default epsilon is 1e-5); an L2 penalty of `weight_decay` when positive.
pub fn adam(beta1: f64, weight_decay: f64) -> ModuleOptimizer {
    AdamConfig::new()
        .with_beta_1(beta1 as f32)
        .with_epsilon(1e-8)
        .with_weight_decay(
            (weight_decay > 0.0).then(|| WeightDecayConfig::new(weight_decay as f32)),
        )
        .init()
}

/// Run (or continue, from `resume`) every phase of `params` on `task`,
/// starting from `initial` weights.
pub fn train<T: Task>(
    task: &T,
    params: &TrainParams,
    initial: &Weights,
    resume: Option<Checkpoint>,
    device: &Device,
    hooks: &mut dyn Hooks,
) -> Result<Trained<T::Model>, TrainError> {
    let rows = task.train_rows();
    if rows == 0 {
        return Err(TrainError::Empty);
    }
    let mut ck = resume.unwrap_or_else(|| Checkpoint {
        phase: 0,
        epochs_done: 0,
        stale: 0,
        model: initial.clone(),
        best: None,
        log: Vec::new(),
        optimizer: Vec::new(),
    });
    if ck.phase > params.phases.len() {
        return Err(TrainError::Checkpoint(format!(
            "phase {} of {}",
            ck.phase,
            params.phases.len()
        )));
    }
    let load = |w: &Weights| {
        task.model_of(w, device)
            .map_err(|e| TrainError::Checkpoint(e.to_string()))
    };
    let mut model = load(&ck.model)?;
    let mut optim = adam(params.beta1, params.weight_decay);
    if !ck.optimizer.is_empty() {
        optim = optim
            .from_bytes(burn::tensor::Bytes::from_bytes_vec(ck.optimizer.clone()))
            .map_err(|e| TrainError::Checkpoint(format!("optimizer state: {e}")))?;
    }
    while ck.phase < params.phases.len() {
        let spec = &params.phases[ck.phase];
        let stopped = spec.patience > 0 && ck.stale >= spec.patience;
        if ck.epochs_done >= spec.epochs || stopped {
            // Best-model selection: the next phase starts from the phase's best.
            if let Some(best) = ck.best.take() {
                model = load(&best.weights)?;
            }
            ck.phase += 1;
            ck.epochs_done = 0;
            ck.stale = 0;
            optim = adam(params.beta1, params.weight_decay);
            continue;
        }
        let epoch = ck.epochs_done + 1;
        let (order, mut rng) = epoch_order(rows, &spec.name, epoch, params.seed);
        let batches: Vec<&[usize]> = order.chunks(params.batch_size.max(1)).collect();
        let mut sum = 0.0;
        for (b, batch) in batches.iter().enumerate() {
            let (next, value) = step(
                task,
                model,
                &mut optim,
                (ck.phase, spec),
                batch,
                &mut rng,
                device,
            );
            model = next;
            if !value.is_finite() {
                return Err(TrainError::Diverged(value, spec.name.clone(), epoch));
            }
            sum += value * batch.len() as f64;
            hooks.batch(spec, epoch, b, batches.len(), value);
        }
        let val_loss = task.dev_loss(&model, ck.phase);
        // Without a dev set the last epoch is the best.
        let best = match (val_loss, &ck.best) {
            (
                Some(v),
                Some(Best {
                    val_loss: Some(b), ..
                }),
            ) => v < *b,
            _ => true,
        };
        ck.stale = if best { 0 } else { ck.stale + 1 };
        let weights = task.weights(&model);
        if best {
            ck.best = Some(Best {
                epoch,
                val_loss,
                weights: weights.clone(),
            });
        }
        let row = LogRow {
            phase: spec.name.clone(),
            epoch,
            train_loss: sum / rows as f64,
            val_loss,
            learning_rate: spec.learning_rate,
            best,
        };
        hooks.epoch(&row);
        ck.log.push(row);
        ck.epochs_done = epoch;
        ck.model = weights;
        ck.optimizer = optim
            .into_bytes()
            .map_err(|e| TrainError::Save(format!("optimizer state: {e}")))?
            .to_vec();
        hooks.checkpoint(&ck).map_err(TrainError::Save)?;
    }
    Ok(Trained { model, log: ck.log })
}
