//! Stage `dae_model`: fit the denoising autoencoder on the train split's
//! motion (model selection on dev) -> artifact `dae` (`<build>/dae_model/dae/`:
//! config.json, weights.json, training_log.parquet).
//!
//! One shard over the whole corpus: inputs `motion/<id>` (train),
//! `dev_motion/<id>` and `motion_stats`. Each epoch checkpoints into the
//! fit's work folder; a killed fit resumes from its last epoch and ends
//! with the same bytes as an uninterrupted one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow::array::{Array, Float64Array};
use gesture_stages::InputError;
use gesture_stages::columns::float_list;
use gesture_stages::dae::{self, DaeModel, DaeParams, FitData, FitError};
use gesture_stages::models::log_table::log_table;
use gesture_stages::models::train::{Checkpoint, Hooks, LogRow, PhaseSpec, TrainError};
use serde::Serialize;

use super::ingest::Ingest;
use super::motion::Motion;
use super::motion_stats::MotionStats;
use super::plan::{add_corpus_shard, add_split};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Inputs, Output, Plan, PlannedShard, StageDef,
    StageRef,
};
use crate::config::Config;
use crate::error::PipelineError;
use crate::parquet_io;
use crate::progress::EpochProgress;

pub struct DaeModelStage;

pub const DAE_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "dae",
    version: 1,
    doc: "The motion DAE: config.json (layer sizes, joints, scaling constants, params, the \
          motion_stats fingerprint), weights.json (named tensors) and training_log.parquet \
          (the training_log table)",
};

pub const CONFIG_FILE: &str = "config.json";
pub const WEIGHTS_FILE: &str = "weights.json";
pub const LOG_FILE: &str = "training_log.parquet";
pub(crate) const CHECKPOINT: &str = "checkpoint.bin";

const MOTION: StageRef = StageRef::of::<Motion>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();
const STATS: StageRef = StageRef::of::<MotionStats>();

/// The stage's params: the `[dae]` table and the joints it encodes.
#[derive(Debug, Clone, Serialize)]
pub struct DaeStageParams {
    pub dae: DaeParams,
    pub joints: Vec<String>,
}

/// Where `gesture run` puts the DAE of build folder `build`.
pub fn model_dir(build: &Path) -> PathBuf {
    build.join(DaeModelStage::NAME).join(DAE_ARTIFACT.name)
}

/// A model artifact's config.json and weights.json, read; errors name the file.
pub(crate) fn model_bytes(dir: &Path) -> Result<(Vec<u8>, Vec<u8>), InputError> {
    let read = |name: &str| {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|e| {
            InputError::new(format!("cannot read: {e}")).in_file(&p.display().to_string())
        })
    };
    Ok((read(CONFIG_FILE)?, read(WEIGHTS_FILE)?))
}

/// Load a DAE artifact folder.
pub fn load_model(dir: &Path) -> Result<DaeModel, InputError> {
    let (config, weights) = model_bytes(dir)?;
    DaeModel::from_files(&config, &weights).map_err(|e| e.in_file(&dir.display().to_string()))
}

/// Every `{prefix}/<id>` motion shard's exp maps, concatenated.
fn frames(inputs: &Inputs, prefix: &str) -> Result<Vec<f32>, InputError> {
    let mut out = Vec::new();
    for (id, path) in inputs.tables(prefix) {
        let b = super::inputs::read_shard(path)?;
        let (values, _) = float_list(&b, "expmap", "motion.expmap")
            .map_err(|e| e.in_file(&format!("motion/{id}.parquet")))?;
        out.extend(values);
    }
    Ok(out)
}

pub(crate) fn f64_column(
    b: &arrow::array::RecordBatch,
    name: &str,
) -> Result<Vec<f64>, InputError> {
    let c = b
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| InputError::at(format!("motion_stats.{name}"), "missing or not Float64"))?;
    Ok((0..c.len()).map(|i| c.value(i)).collect())
}

/// A trained model's artifact files: `config` as config.json (pretty),
/// `weights` as weights.json, `log` as training_log.parquet (the
/// training_log table, `model` naming the model). Shared by the fitting stages.
pub(crate) fn model_files(
    config: &serde_json::Value,
    weights: &gesture_stages::models::weights::Weights,
    model: &str,
    log: &[LogRow],
) -> Result<BTreeMap<String, Vec<u8>>, InputError> {
    let mut config = serde_json::to_vec_pretty(config).expect("config serialises");
    config.push(b'\n');
    let log_bytes = parquet_io::encode(&log_table(model, log), &[])
        .map_err(|e| InputError::new(format!("writing the training log: {e}")))?;
    Ok(BTreeMap::from([
        (CONFIG_FILE.to_string(), config),
        (WEIGHTS_FILE.to_string(), weights.to_json()),
        (LOG_FILE.to_string(), log_bytes),
    ]))
}

/// The loop's hooks: a bar per epoch, the log line, checkpoints in the work
/// folder (`checkpoint.bin`). Shared by every stage that trains a model.
pub(crate) struct FitHooks<'a, 'w> {
    pub work: &'a FitWork<'w>,
    /// The stage's name, for log lines.
    pub stage: &'static str,
    /// The model's short name, for the bars.
    pub model: &'static str,
    pub bar: Option<EpochProgress>,
}

impl<'a, 'w> FitHooks<'a, 'w> {
    pub fn new(work: &'a FitWork<'w>, stage: &'static str, model: &'static str) -> Self {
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
        crate::faults::crash_point("fit-step");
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

impl StageDef for DaeModelStage {
    type Params = DaeStageParams;
    const NAME: &'static str = "dae_model";
    const VERSION: u32 = dae::VERSION;
    const OUTPUT: Output = Output::Artifact(&DAE_ARTIFACT);
    const UPSTREAM: &'static [StageRef] = &[MOTION, STATS, RECORDINGS];

    fn params(config: &Config) -> DaeStageParams {
        DaeStageParams {
            dae: config.dae.clone(),
            joints: config.motion.joints.clone(),
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &DaeStageParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_corpus_shard(ctx, Self::NAME, STATS, "motion_stats", &mut inputs)?;
        let pair = (MOTION, RECORDINGS);
        add_split(ctx, Self::NAME, pair, "train", "motion", &mut inputs)?;
        add_split(ctx, Self::NAME, pair, "dev", "dev_motion", &mut inputs)?;
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        params: &DaeStageParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = std::time::Instant::now();
        let stats = shard.inputs.read("motion_stats")?;
        let (mean, std) = (f64_column(&stats, "mean")?, f64_column(&stats, "std")?);
        let train = frames(&shard.inputs, "motion")?;
        let dev = frames(&shard.inputs, "dev_motion")?;
        let data = FitData {
            joints: &params.joints,
            train: &train,
            dev: &dev,
            mean: &mean,
            std: &std,
        };
        let width = params.joints.len() * 3;
        let resume = work
            .load(CHECKPOINT)
            .and_then(|b| Checkpoint::from_bytes(&b).ok());
        if let Some(ck) = &resume {
            (work.log)(&format!(
                "[{}] resuming from the checkpoint after {} epoch {}",
                Self::NAME,
                params
                    .dae
                    .train_params()
                    .phases
                    .get(ck.phase)
                    .map_or("the end", |p| &p.name),
                ck.epochs_done
            ));
        }
        (work.log)(&format!(
            "[{}] training on {} frames ({} dev)",
            Self::NAME,
            train.len() / width.max(1),
            dev.len() / width.max(1)
        ));
        let mut hooks = FitHooks::new(work, Self::NAME, "dae");
        let fitted = match dae::fit(&data, &params.dae, resume, &mut hooks) {
            Err(FitError::Train(e @ TrainError::Checkpoint(_))) => {
                (work.log)(&format!("[{}] {e}; training from the start", Self::NAME));
                dae::fit(&data, &params.dae, None, &mut hooks)
            }
            other => other,
        };
        let (model, log) = fitted.map_err(|e| match e {
            FitError::Input(e) => e,
            FitError::Train(e) => InputError::new(format!("training the DAE: {e}")),
        })?;
        let stats_fp = shard
            .inputs
            .fingerprints()
            .get("motion_stats")
            .cloned()
            .unwrap_or_default();
        let config = serde_json::json!({
            "model": model,
            "params": params.dae,
            "motion_stats": stats_fp,
            "train_frames": train.len() / width,
            "dev_frames": dev.len() / width,
        });
        let files = model_files(&config, &model.weights, "dae", &log)?;
        let last = |phase: &str| log.iter().rev().find(|r| r.phase == phase && r.best);
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), (train.len() / width) as f64),
            ("epochs".to_string(), log.len() as f64),
        ]);
        if let Some(v) = last("finetune").and_then(|r| r.val_loss) {
            stats.insert("dev_loss".to_string(), v);
        }
        let timings = BTreeMap::from([("training_s".to_string(), started.elapsed().as_secs_f64())]);
        Ok(ArtifactOutput {
            files,
            issues: Vec::new(),
            stats,
            timings,
        })
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        format!(
            "DAE trained on {} frames over {} epochs, dev MSE {:.6}",
            get("train_frames"),
            get("epochs"),
            get("dev_loss")
        )
    }
}
