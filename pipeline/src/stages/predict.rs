//! Stage `predict`: each recording's text and audio features through every
//! trained gesture model (the full one and the ablations), decoded by the
//! DAE -> table `predictions` (one shard per recording, every split, and
//! recordings without motion too).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_nn::gesture::predict::{self, CodePredictor, Predictor, SmoothingParams};
use gesture_schemas::PREDICTIONS;

use super::audio_features::AudioFeatures;
use super::audio_stats::AudioStats;
use super::dae_model::DaeModelStage;
use super::embedding_stats::EmbeddingStats;
use super::model_data::{AUDIO_STATS, EMBEDDING_STATS, vectoriser_of};
use super::models::{RENDERED, models, with_models};
use super::plan::{add_artifact_to_all, add_corpus_shard, per_shard_of_all};
use super::text_features::TextFeatures;
use super::{ArtifactIn, Ctx, Inputs, Output, Plan, PlannedShard, StageDef, StageRef, TableIn};
use crate::engine::config::Config;
use crate::engine::fit::Loaded;
use crate::error::PipelineError;
use gesture_nn::dae::model::DaeModel;

/// The stage, holding the models once loaded (see [`Loaded`]).
#[derive(Default)]
pub struct Predict {
    dae: Loaded<DaeModel>,
    models: Loaded<dyn CodePredictor>,
}

const TEXT: StageRef = StageRef::of::<TextFeatures>();
const AUDIO: StageRef = StageRef::of::<AudioFeatures>();
const DAE: StageRef = StageRef::of::<DaeModelStage>();
const TEXT_IN: TableIn = TableIn("text");
const AUDIO_IN: TableIn = TableIn("audio");
const DAE_IN: ArtifactIn = ArtifactIn("dae");

/// The features, their statistics, the DAE, and every model of the registry.
const UPSTREAM: [StageRef; 5 + super::models::MODELS.len()] = with_models([
    TEXT,
    AUDIO,
    StageRef::of::<AudioStats>(),
    StageRef::of::<EmbeddingStats>(),
    DAE,
]);

impl StageDef for Predict {
    type Params = SmoothingParams;
    const NAME: &'static str = "predict";
    const VERSION: u32 = predict::VERSION;
    const OUTPUT: Output = Output::Table(&PREDICTIONS);
    const UPSTREAM: &'static [StageRef] = &UPSTREAM;

    fn params(config: &Config) -> SmoothingParams {
        config.smoothing.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &SmoothingParams) -> Result<Plan, PipelineError> {
        let mut plan = per_shard_of_all(ctx, Self::NAME, &[(TEXT, TEXT_IN), (AUDIO, AUDIO_IN)])?;
        let mut shared = Inputs::default();
        for (stage, name) in [
            (StageRef::of::<AudioStats>(), AUDIO_STATS),
            (StageRef::of::<EmbeddingStats>(), EMBEDDING_STATS),
        ] {
            add_corpus_shard(ctx, Self::NAME, stage, name, &mut shared)?;
        }
        for s in &mut plan.shards {
            s.inputs.absorb(&shared, |n| n.to_string());
        }
        add_artifact_to_all(ctx, Self::NAME, &mut plan, DAE, DAE_IN)?;
        for m in models() {
            add_artifact_to_all(ctx, Self::NAME, &mut plan, m.stage, m.input())?;
        }
        Ok(plan)
    }

    fn run(
        &self,
        _ctx: &Ctx<'_>,
        params: &SmoothingParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let inputs = &shard.inputs;
        if !inputs.has_artifact(DAE_IN) {
            return Err(InputError::new(
                "no DAE model: run `gesture run --until dae_model` first",
            ));
        }
        let dae = self.dae.get(inputs, DAE_IN)?;
        let mut loaded = Vec::new();
        for entry in models() {
            if inputs.has_artifact(entry.input()) {
                let m = self.models.get_with(inputs, entry.input(), entry.load)?;
                let v = vectoriser_of(inputs, m.inputs())?;
                loaded.push((entry.system, m, v));
            }
        }
        if !loaded.iter().any(|(n, _, _)| *n == RENDERED.system) {
            return Err(InputError::new(
                "no gesture model (stage `model` not built, or its fit failed): run `gesture run --until model`",
            ));
        }
        let predictors: Vec<Predictor<'_>> = loaded
            .iter()
            .map(|(name, model, vectoriser)| Predictor {
                name,
                model: model.as_ref(),
                vectoriser,
            })
            .collect();
        let file = format!("text_features/{}.parquet", shard.id);
        predict::predictions_table(
            &inputs.read(TEXT_IN)?,
            &inputs.read(AUDIO_IN)?,
            &predictors,
            &dae,
            params,
        )
        .map_err(|e| e.in_file(&file))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        predict::summary(stats)
    }
}
