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

use arrow_array::{Array, Float64Array};
use gesture_core::InputError;
use gesture_core::columns::float_list;
use gesture_nn::dae::{self, DaeModel, DaeParams, FitData};
use serde::{Deserialize, Serialize};

use super::ingest::Ingest;
use super::motion::Motion;
use super::motion_stats::MotionStats;
use super::plan::{add_corpus_shard, add_split};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, Family, FitWork, Inputs, Output, Plan, PlannedShard,
    StageDef, StageRef, TableIn,
};

const STATS_IN: TableIn = TableIn("motion_stats");
/// The train split's motion shards; `dev_motion` the dev split's.
const MOTION_OF: Family = Family::named("motion");
use crate::engine::config::Config;
use crate::engine::fit::{ModelArtifact, Trainer, model_artifact, train_resumable};
use crate::error::PipelineError;

#[derive(Default)]
pub struct DaeModelStage;

pub const DAE_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "dae",
    version: 1,
    doc: "The motion DAE: config.json (layer sizes, joints, scaling constants, params, the \
          motion_stats fingerprint), weights.json (named tensors) and training_log.parquet \
          (the training_log table)",
};

const TRAINER: Trainer = Trainer {
    stage: DaeModelStage::NAME,
    model: "dae",
    what: "the DAE",
};

const MOTION: StageRef = StageRef::of::<Motion>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();
const STATS: StageRef = StageRef::of::<MotionStats>();

/// The stage's params: the `[dae]` table and the joints it encodes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DaeStageParams {
    pub dae: DaeParams,
    pub joints: Vec<String>,
}

/// Where `gesture run` puts the DAE of build folder `build`.
pub fn model_dir(build: &Path) -> PathBuf {
    build.join(DaeModelStage::NAME).join(DAE_ARTIFACT.name)
}

impl ModelArtifact for DaeModel {
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        DaeModel::from_files(config, weights)
    }
}

/// Every motion shard of `family`: their exp maps, concatenated.
fn frames(inputs: &Inputs, family: &Family) -> Result<Vec<f32>, InputError> {
    let mut out = Vec::new();
    for (id, shard) in inputs.tables(family) {
        let b = shard.read()?;
        let (values, _) = float_list(&b, "expmap", "motion.expmap")
            .map_err(|e| e.in_file(&format!("motion/{id}.parquet")))?;
        out.extend(values);
    }
    Ok(out)
}

pub(crate) fn f64_column(b: &arrow_array::RecordBatch, name: &str) -> Result<Vec<f64>, InputError> {
    let c = b
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| InputError::at(format!("motion_stats.{name}"), "missing or not Float64"))?;
    Ok((0..c.len()).map(|i| c.value(i)).collect())
}

impl StageDef for DaeModelStage {
    type Params = DaeStageParams;
    const NAME: &'static str = "dae_model";
    const VERSION: u32 = dae::VERSION;
    const OUTPUT: Output = Output::Artifact(&DAE_ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = &[MOTION, STATS, RECORDINGS];

    fn params(config: &Config) -> DaeStageParams {
        DaeStageParams {
            dae: config.dae.clone(),
            joints: config.motion.joints.clone(),
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &DaeStageParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_corpus_shard(ctx, Self::NAME, STATS, STATS_IN, &mut inputs)?;
        let pair = (MOTION, RECORDINGS);
        add_split(ctx, Self::NAME, pair, "train", &MOTION_OF, &mut inputs)?;
        add_split(
            ctx,
            Self::NAME,
            pair,
            "dev",
            &MOTION_OF.split("dev"),
            &mut inputs,
        )?;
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
        let stats = shard.inputs.read(STATS_IN)?;
        let (mean, std) = (f64_column(&stats, "mean")?, f64_column(&stats, "std")?);
        let train = frames(&shard.inputs, &MOTION_OF)?;
        let dev = frames(&shard.inputs, &MOTION_OF.split("dev"))?;
        let data = FitData {
            joints: &params.joints,
            train: &train,
            dev: &dev,
            mean: &mean,
            std: &std,
        };
        let width = params.joints.len() * 3;
        (work.log)(&format!(
            "[{}] training on {} frames ({} dev)",
            Self::NAME,
            train.len() / width.max(1),
            dev.len() / width.max(1)
        ));
        let phases = params.dae.train_params().phases;
        let phase_name = |i: usize| {
            phases
                .get(i)
                .map_or("the end".to_string(), |p| p.name.clone())
        };
        let (model, log) = train_resumable(work, TRAINER, Some(&phase_name), |resume, hooks| {
            dae::fit(&data, &params.dae, resume, hooks)
        })?;
        let stats_fp = shard.inputs.fingerprint(STATS_IN).unwrap_or_default();
        let config = serde_json::json!({
            "model": model,
            "params": params.dae,
            "motion_stats": stats_fp,
            "train_frames": train.len() / width,
            "dev_frames": dev.len() / width,
        });
        let last = |phase: &str| log.iter().rev().find(|r| r.phase == phase && r.best);
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), (train.len() / width) as f64),
            ("epochs".to_string(), log.len() as f64),
        ]);
        if let Some(v) = last("finetune").and_then(|r| r.val_loss) {
            stats.insert("dev_loss".to_string(), v);
        }
        model_artifact(&config, &model.weights, TRAINER.model, &log, stats, started)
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
