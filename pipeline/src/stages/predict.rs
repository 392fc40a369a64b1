//! Stage `predict`: each recording's text and audio features through every
//! trained gesture model (the full one and the ablations), decoded by the
//! DAE -> table `predictions` (one shard per recording, every split, and
//! recordings without motion too).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_nn::gesture::predict::{self, CodePredictor, Draw, Predictor, SmoothingParams};
use gesture_schemas::PREDICTIONS;
use serde::{Deserialize, Serialize};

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

/// The stage's params: the smoothing of `[smoothing]`, and the sample a
/// generative model gives (the pipeline's: sample 1 under each model's
/// own seed; `gesture synthesize --samples --seed` binds others).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictParams {
    pub smoothing: SmoothingParams,
    pub draw: Draw,
    /// Samples of each generative model (`[model] samples`): sample 1 is
    /// the model's system, samples 2.. are systems `<model>_s2`, ...
    pub samples: u64,
}

impl StageDef for Predict {
    type Params = PredictParams;
    const NAME: &'static str = "predict";
    const VERSION: u32 = predict::VERSION;
    const OUTPUT: Output = Output::Table(&PREDICTIONS);
    const UPSTREAM: &'static [StageRef] = &UPSTREAM;

    fn params(config: &Config) -> PredictParams {
        PredictParams {
            smoothing: config.smoothing.clone(),
            draw: Draw {
                steps: config.flow.steps,
                guidance: config.flow.guidance,
                ..Draw::default()
            },
            samples: config.model.samples,
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &PredictParams) -> Result<Plan, PipelineError> {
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
        params: &PredictParams,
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
        // Each model once, and a generative one's further samples.
        let mut draws: Vec<(String, usize, Draw)> = Vec::new();
        for (i, (name, model, _)) in loaded.iter().enumerate() {
            draws.push((name.to_string(), i, params.draw.clone()));
            if model.is_sampled() {
                for k in 2..=params.samples {
                    let draw = Draw {
                        sample: k,
                        ..params.draw.clone()
                    };
                    draws.push((predict::sample_system(name, k), i, draw));
                }
            }
        }
        let predictors: Vec<Predictor<'_>> = draws
            .iter()
            .map(|(name, i, draw)| Predictor {
                name,
                model: loaded[*i].1.as_ref(),
                vectoriser: &loaded[*i].2,
                draw: draw.clone(),
            })
            .collect();
        let file = format!("text_features/{}.parquet", shard.id);
        predict::predictions_table(
            &inputs.read(TEXT_IN)?,
            &inputs.read(AUDIO_IN)?,
            &predictors,
            &dae,
            &params.smoothing,
        )
        .map_err(|e| e.in_file(&file))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        predict::summary(stats)
    }
}
