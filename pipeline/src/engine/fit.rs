//! The fitting-stage kit: what every stage that trains a model repeats,
//! written once. A fitting stage reads its inputs, calls
//! [`train_resumable`] with its model's fit, and hands the result to
//! [`model_artifact`]; readers of the artifact go through [`ModelArtifact`].
//!
//! - Checkpoints: the training loop's state after each epoch, in the fit's
//!   work folder ([`CHECKPOINT`]); a rerun of the same key resumes from it,
//!   and a checkpoint that does not fit the run (or cannot be read) is
//!   logged and the fit starts again from the first epoch.
//! - Hooks: a bar per epoch, the epoch's log line, a crash point per step.
//! - Files: `config.json`, `weights.json`, `training_log.parquet`.
//! - Timings: the fit's wall-clock seconds, for the `_timings.json` sidecar.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use gesture_core::InputError;
use gesture_nn::models::log_table::log_table;
use gesture_nn::models::train::{Checkpoint, FitError, Hooks, LogRow, PhaseSpec, TrainError};
use gesture_nn::models::weights::Weights;

use crate::engine::faults::crash_point;
use crate::engine::inputs::{ArtifactIn, Inputs};
use crate::engine::parquet_io;
use crate::engine::progress::EpochProgress;
use crate::engine::stage::{ArtifactOutput, FitWork};

pub const CONFIG_FILE: &str = "config.json";
pub const WEIGHTS_FILE: &str = "weights.json";
pub const LOG_FILE: &str = "training_log.parquet";
/// The training loop's checkpoint in a fit's work folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// What a fitted artifact folder holds, read back: every reader of an
/// artifact (the stages downstream, synthesize, evaluate, the tools) loads
/// it through [`Artifact::load`], and stages that read one per shard hold a
/// [`Loaded`] so that it is read once per run.
pub trait Artifact: Sized {
    /// The artifact in folder `dir`; errors name the file.
    fn load(dir: &Path) -> Result<Self, InputError>;
}

/// A model stored as `config.json` + `weights.json` in an artifact folder.
pub trait ModelArtifact: Sized {
    /// The model from the two files' bytes.
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError>;
}

impl<T: ModelArtifact> Artifact for T {
    fn load(dir: &Path) -> Result<Self, InputError> {
        let (config, weights) = (read_file(dir, CONFIG_FILE)?, read_file(dir, WEIGHTS_FILE)?);
        Self::from_files(&config, &weights).map_err(|e| e.in_file(&dir.display().to_string()))
    }
}

/// File `name` of artifact folder `dir`; the error names the file.
pub fn read_file(dir: &Path, name: &str) -> Result<Vec<u8>, InputError> {
    let p = dir.join(name);
    std::fs::read(&p)
        .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(&p.display().to_string()))
}

/// Artifacts loaded once per run: every shard of a stage that reads an
/// artifact asks here, by the artifact's fingerprint, so a stage over a
/// thousand recordings reads each model once (the registry builds a new
/// graph, and so an empty cache, for every run).
pub struct Loaded<T: ?Sized> {
    by_fingerprint: Mutex<BTreeMap<String, Arc<T>>>,
}

impl<T: ?Sized> Loaded<T> {
    pub const fn new() -> Self {
        Self {
            by_fingerprint: Mutex::new(BTreeMap::new()),
        }
    }

    /// The artifact of input `name`, read by `load` on first use (for
    /// artifacts known by a trait: the registry's models).
    pub fn get_with(
        &self,
        inputs: &Inputs,
        name: ArtifactIn,
        load: impl FnOnce(&Path) -> Result<Arc<T>, InputError>,
    ) -> Result<Arc<T>, InputError> {
        let input = inputs.artifact_input(name)?;
        // A panic while loading poisons nothing we rely on: the map is only inserted into.
        let mut cache = self
            .by_fingerprint
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(model) = cache.get(&input.fingerprint) {
            return Ok(Arc::clone(model));
        }
        let model = load(&input.path)?;
        cache.insert(input.fingerprint.clone(), Arc::clone(&model));
        Ok(model)
    }
}

impl<T: ?Sized> Default for Loaded<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Artifact> Loaded<T> {
    /// The artifact of input `name`, loaded on first use.
    pub fn get(&self, inputs: &Inputs, name: ArtifactIn) -> Result<Arc<T>, InputError> {
        self.get_with(inputs, name, |dir| Ok(Arc::new(T::load(dir)?)))
    }
}

/// Who is training, for log lines and bars.
#[derive(Debug, Clone, Copy)]
pub struct Trainer {
    /// The stage's name (`[dae_model] ...`).
    pub stage: &'static str,
    /// The model's short name, on the bars and in the training log.
    pub model: &'static str,
    /// What the model is, in error messages ("the DAE").
    pub what: &'static str,
}

/// Run `fit` with the loop's checkpoints in `work`: resume from the last
/// one, and when it does not fit this run, log why and train from the start.
/// `phase_name` names a checkpoint's phase for the resume line (None: the
/// line names the epoch alone). Bad input and training errors come back as
/// an [`InputError`] naming the model.
pub fn train_resumable<T>(
    work: &FitWork<'_>,
    who: Trainer,
    phase_name: Option<&dyn Fn(usize) -> String>,
    mut fit: impl FnMut(Option<Checkpoint>, &mut FitHooks<'_, '_>) -> Result<T, FitError>,
) -> Result<T, InputError> {
    let resume = work
        .load(CHECKPOINT)
        .and_then(|b| Checkpoint::from_bytes(&b).ok());
    if let Some(ck) = &resume {
        let after = match phase_name {
            Some(name) => format!("{} epoch {}", name(ck.phase), ck.epochs_done),
            None => format!("epoch {}", ck.epochs_done),
        };
        (work.log)(&format!(
            "[{}] resuming from the checkpoint after {after}",
            who.stage
        ));
    }
    let mut hooks = FitHooks::new(work, who.stage, who.model);
    let fitted = match fit(resume, &mut hooks) {
        Err(FitError::Train(e @ TrainError::Checkpoint(_))) => {
            (work.log)(&format!("[{}] {e}; training from the start", who.stage));
            fit(None, &mut hooks)
        }
        other => other,
    };
    fitted.map_err(|e| match e {
        FitError::Input(e) => e,
        FitError::Train(e) => InputError::new(format!("training {}: {e}", who.what)),
    })
}

/// A trained model's artifact: `config` as config.json (pretty), `weights`
/// as weights.json, `log` as training_log.parquet (the training_log table,
/// naming `model`), the stats the summary line reads, and the fit's wall
/// time since `started` as `training_s` (the `_timings.json` sidecar).
pub fn model_artifact(
    config: &serde_json::Value,
    weights: &Weights,
    model: &str,
    log: &[LogRow],
    stats: BTreeMap<String, f64>,
    started: Instant,
) -> Result<ArtifactOutput, InputError> {
    let mut config = serde_json::to_vec_pretty(config).expect("config serialises");
    config.push(b'\n');
    let log_bytes = parquet_io::encode(&log_table(model, log), &[])
        .map_err(|e| InputError::new(format!("writing the training log: {e}")))?;
    let files = BTreeMap::from([
        (CONFIG_FILE.to_string(), config),
        (WEIGHTS_FILE.to_string(), weights.to_json()),
        (LOG_FILE.to_string(), log_bytes),
    ]);
    Ok(ArtifactOutput::timed(files, stats, "training_s", started))
}

/// The loop's hooks: a bar per epoch, the log line, checkpoints in the work
/// folder ([`CHECKPOINT`]).
pub struct FitHooks<'a, 'w> {
    work: &'a FitWork<'w>,
    stage: &'static str,
    model: &'static str,
    bar: Option<EpochProgress>,
}

impl<'a, 'w> FitHooks<'a, 'w> {
    fn new(work: &'a FitWork<'w>, stage: &'static str, model: &'static str) -> Self {
        Self {
            work,
            stage,
            model,
            bar: None,
        }
    }
}

impl Hooks for FitHooks<'_, '_> {
    fn batch(&mut self, phase: &PhaseSpec, epoch: usize, batch: usize, of: usize, loss: f64) {
        if batch == 0 {
            let label = format!("{} {} {epoch}/{}", self.model, phase.name, phase.epochs);
            self.bar = Some(self.work.progress.epoch(&label, of));
        }
        if let Some(b) = &self.bar {
            b.batch(loss);
        }
        crash_point("fit-step");
    }
    fn epoch(&mut self, row: &LogRow) {
        let dev = row.val_loss.map_or("-".into(), |v| format!("{v:.6}"));
        let line = format!(
            "[{}] {} epoch {}: train {:.6}, dev {dev}{}",
            self.stage,
            row.phase,
            row.epoch,
            row.train_loss,
            if row.best { " (best)" } else { "" }
        );
        match self.bar.take() {
            Some(b) => b.finish(&line),
            None => (self.work.log)(&line),
        }
    }
    fn checkpoint(&mut self, ck: &Checkpoint) -> Result<(), String> {
        self.work
            .save(CHECKPOINT, &ck.to_bytes())
            .map_err(|e| e.to_string())
    }
}
