//! Stage `ridge`: the linear baseline (`gesture_nn::ridge`) on the same
//! train and dev rows as the gesture model, per frame without its window
//! -> artifact `ridge` (`<build>/ridge/ridge/`: config.json, weights.json,
//! training_log.parquet with one row per penalty tried). Planned only when
//! `[ridge] train = true`; a closed-form fit, so no checkpoints.

use std::collections::BTreeMap;
use std::time::Instant;

use gesture_core::InputError;
use gesture_nn::models::train::LogRow;
use gesture_nn::ridge::{self, RidgeModel, RidgeParams};

use super::model_data::{
    AUDIO_STATS, EMBEDDING_STATS, MODEL_UPSTREAM, ModelData, plan_model_data_if,
};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Output, Plan, PlannedShard, StageDef, StageRef,
};
use crate::engine::config::Config;
use crate::engine::fit::{ModelArtifact, model_artifact};
use crate::error::PipelineError;

pub const RIDGE_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "ridge",
    version: 1,
    doc: "The ridge baseline: config.json (input groups and widths, the penalty picked, \
          each penalty's dev MSE, params), weights.json (x_mean, x_std, y_mean, w) and \
          training_log.parquet (one row per penalty tried: phase `penalty P`, epoch the \
          try, dev MSE as val_loss, train_loss NaN: a closed-form fit has no training loss)",
};

#[derive(Default)]
pub struct RidgeStage;

impl ModelArtifact for RidgeModel {
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        RidgeModel::from_files(config, weights)
    }
}

impl StageDef for RidgeStage {
    type Params = RidgeParams;
    const NAME: &'static str = "ridge";
    const VERSION: u32 = ridge::VERSION;
    const OUTPUT: Output = Output::Artifact(&RIDGE_ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = MODEL_UPSTREAM;

    fn params(config: &Config) -> RidgeParams {
        let mut p = config.ridge.clone();
        if p.inputs.is_empty() {
            p.inputs = config.model.inputs.clone();
        }
        p
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &RidgeParams) -> Result<Plan, PipelineError> {
        plan_model_data_if(ctx, Self::NAME, p.train)
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        p: &RidgeParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = Instant::now();
        let data = ModelData::read(&shard.inputs, &p.inputs)?;
        (work.log)(&format!(
            "[{}] fitting on {} frames ({} dev), {} inputs per frame",
            Self::NAME,
            data.train.x.rows(),
            data.dev.x.rows(),
            data.vectoriser.width()
        ));
        let (train, dev) = (&data.train, &data.dev);
        let model = ridge::fit(&train.x, &train.codes, &dev.x, &dev.codes, p)?;
        let log: Vec<LogRow> = p
            .penalties
            .iter()
            .zip(&model.dev_mse)
            .enumerate()
            .map(|(k, (&penalty, &mse))| LogRow {
                phase: format!("penalty {penalty}"),
                epoch: k + 1,
                train_loss: f64::NAN,
                val_loss: Some(mse),
                learning_rate: 0.0,
                best: penalty == model.penalty,
            })
            .collect();
        let config = serde_json::json!({
            "model": model,
            "params": p,
            AUDIO_STATS.0: shard.inputs.fingerprint(AUDIO_STATS),
            EMBEDDING_STATS.0: shard.inputs.fingerprint(EMBEDDING_STATS),
        });
        let best = model.dev_mse.iter().copied().fold(f64::INFINITY, f64::min);
        let stats = BTreeMap::from([
            ("train_frames".to_string(), model.train_frames as f64),
            ("penalty".to_string(), model.penalty),
            ("dev_mse".to_string(), best),
            (
                "sentences_without_codes".to_string(),
                train.without_codes as f64,
            ),
        ]);
        model_artifact(&config, &model.weights, "ridge", &log, stats, started)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        if stats.is_empty() {
            return "ridge: not fitted (`[ridge] train = false`)".to_string();
        }
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        format!(
            "ridge fitted on {} frames, penalty {} x frames, dev MSE {:.4} (code units)",
            get("train_frames"),
            get("penalty"),
            get("dev_mse")
        )
    }
}
