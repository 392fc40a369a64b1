//! Stage `predict`: each recording's text and audio features through every
//! trained gesture model (the full one and the ablations), decoded by the
//! DAE -> table `predictions` (one shard per recording, every split, and
//! recordings without motion too).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_nn::gesture::GestureModel;
use gesture_nn::gesture::predict::{self, Predictor, SmoothingParams};
use gesture_schemas::PREDICTIONS;

use super::audio_features::AudioFeatures;
use super::audio_stats::AudioStats;
use super::dae_model::DaeModelStage;
use super::embedding_stats::EmbeddingStats;
use super::gesture_model::{MODELS, vectoriser_of};
use super::plan::{add_artifact_to_all, add_corpus_shard, per_shard_of_all};
use super::text_features::TextFeatures;
use super::{Ctx, Inputs, Output, Plan, PlannedShard, StageDef, StageRef};
use crate::engine::config::Config;
use crate::engine::fit::Loaded;
use crate::error::PipelineError;
use gesture_nn::dae::model::DaeModel;

/// The stage, holding the models once loaded (see [`Loaded`]).
#[derive(Default)]
pub struct Predict {
    dae: Loaded<DaeModel>,
    models: Loaded<GestureModel>,
}

const TEXT: StageRef = StageRef::of::<TextFeatures>();
const AUDIO: StageRef = StageRef::of::<AudioFeatures>();
const DAE: StageRef = StageRef::of::<DaeModelStage>();

impl StageDef for Predict {
    type Params = SmoothingParams;
    const NAME: &'static str = "predict";
    const VERSION: u32 = predict::VERSION;
    const OUTPUT: Output = Output::Table(&PREDICTIONS);
    const UPSTREAM: &'static [StageRef] = &[
        TEXT,
        AUDIO,
        StageRef::of::<AudioStats>(),
        StageRef::of::<EmbeddingStats>(),
        DAE,
        MODELS[0].1,
        MODELS[1].1,
        MODELS[2].1,
        MODELS[3].1,
    ];

    fn params(config: &Config) -> SmoothingParams {
        config.smoothing.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &SmoothingParams) -> Result<Plan, PipelineError> {
        let mut plan = per_shard_of_all(ctx, Self::NAME, &[(TEXT, "text"), (AUDIO, "audio")])?;
        let mut shared = Inputs::default();
        for (stage, name) in [
            (StageRef::of::<AudioStats>(), "audio_stats"),
            (StageRef::of::<EmbeddingStats>(), "embedding_stats"),
        ] {
            add_corpus_shard(ctx, Self::NAME, stage, name, &mut shared)?;
        }
        for s in &mut plan.shards {
            s.inputs.absorb(&shared, |n| n.to_string());
        }
        add_artifact_to_all(ctx, Self::NAME, &mut plan, DAE, "dae")?;
        for (name, stage) in MODELS {
            add_artifact_to_all(ctx, Self::NAME, &mut plan, stage, name)?;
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
        if !inputs.contains("dae") {
            return Err(InputError::new(
                "no DAE model: run `gesture run --until dae_model` first",
            ));
        }
        let dae = self.dae.get(inputs, "dae")?;
        let mut models = Vec::new();
        for (name, _) in MODELS {
            if inputs.contains(name) {
                let m = self.models.get(inputs, name)?;
                let v = vectoriser_of(inputs, &m.inputs)?;
                models.push((name, m, v));
            }
        }
        if !models.iter().any(|(n, _, _)| *n == MODELS[0].0) {
            return Err(InputError::new(
                "no gesture model (stage `model` not built, or its fit failed): run `gesture run --until model`",
            ));
        }
        let predictors: Vec<Predictor<'_>> = models
            .iter()
            .map(|(name, model, vectoriser)| Predictor {
                name,
                model,
                vectoriser,
            })
            .collect();
        let file = format!("text_features/{}.parquet", shard.id);
        predict::predictions_table(
            &inputs.read("text")?,
            &inputs.read("audio")?,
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
