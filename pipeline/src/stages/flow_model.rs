//! Stage `flow`: the flow generator (`gesture_nn::flow_model`, beyond the
//! paper) on the same train and dev rows as the gesture model -> artifact
//! `flow` (`<build>/flow/flow/`: config.json, weights.json,
//! training_log.parquet). Planned only when `[flow] train = true`. Each
//! epoch checkpoints into the fit's work folder; a killed fit resumes from
//! its last epoch and ends with the same bytes as an uninterrupted one.

use std::collections::BTreeMap;
use std::time::Instant;

use gesture_core::InputError;
use gesture_nn::flow_model::{self, FlowModel, FlowParams};

use super::model_data::{
    AUDIO_STATS, EMBEDDING_STATS, MODEL_UPSTREAM, ModelData, plan_model_data_if,
};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Output, Plan, PlannedShard, StageDef, StageRef,
};
use crate::engine::config::Config;
use crate::engine::fit::{ModelArtifact, Trainer, model_artifact, train_resumable};
use crate::error::PipelineError;

pub const FLOW_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "flow",
    version: 1,
    doc: "The flow generator: config.json (network shape, input groups, the codes' \
          standardisation, windows, sampling steps and seed, params), weights.json (named \
          tensors) and training_log.parquet (the training_log table; losses are the \
          flow-matching MSE on standardised codes: of the clean codes, or of the velocity \
          with `predicts = \"velocity\"`)",
};

#[derive(Default)]
pub struct FlowStage;

impl ModelArtifact for FlowModel {
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        FlowModel::from_files(config, weights)
    }
}

impl StageDef for FlowStage {
    type Params = FlowParams;
    const NAME: &'static str = "flow";
    const VERSION: u32 = flow_model::VERSION;
    const OUTPUT: Output = Output::Artifact(&FLOW_ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = MODEL_UPSTREAM;

    fn params(config: &Config) -> FlowParams {
        let mut p = config.flow.clone();
        if p.inputs.is_empty() {
            p.inputs = config.model.inputs.clone();
        }
        p
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &FlowParams) -> Result<Plan, PipelineError> {
        plan_model_data_if(ctx, Self::NAME, p.train)
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        p: &FlowParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = Instant::now();
        let ModelData {
            vectoriser: v,
            train,
            dev,
        } = ModelData::read(&shard.inputs, &p.inputs)?;
        let (train_frames, dev_frames) = (train.x.rows(), dev.x.rows());
        (work.log)(&format!(
            "[{}] training on {train_frames} frames ({dev_frames} dev), {} inputs per frame",
            Self::NAME,
            v.width()
        ));
        let dropped = train.without_codes;
        let who = Trainer {
            stage: Self::NAME,
            model: "flow",
            what: "the flow generator",
        };
        let (model, log) = train_resumable(work, who, None, |resume, hooks| {
            let data = (train.x.clone(), train.codes.clone());
            let dev_data = (dev.x.clone(), dev.codes.clone());
            flow_model::fit(data, dev_data, p, resume, hooks)
        })?;
        let config = serde_json::json!({
            "model": model,
            "params": p,
            AUDIO_STATS.0: shard.inputs.fingerprint(AUDIO_STATS),
            EMBEDDING_STATS.0: shard.inputs.fingerprint(EMBEDDING_STATS),
            "layout": v.layout().iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
            "train_frames": train_frames,
            "dev_frames": dev_frames,
        });
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), train_frames as f64),
            ("train_windows".to_string(), model.train_windows as f64),
            ("epochs".to_string(), log.len() as f64),
            ("sentences_without_codes".to_string(), dropped as f64),
        ]);
        if let Some(v) = model.dev_loss {
            stats.insert("dev_loss".to_string(), v);
        }
        model_artifact(&config, &model.weights, "flow", &log, stats, started)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        if stats.is_empty() {
            return "flow: not trained (`[flow] train = false`)".to_string();
        }
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        format!(
            "flow trained on {} windows ({} frames) over {} epochs, dev loss {:.4} \
             (flow-matching MSE, standardised codes)",
            get("train_windows"),
            get("train_frames"),
            get("epochs"),
            get("dev_loss")
        )
    }
}
