//! Stage `model`: fit the gesture model (paper 2.4) on the train split's
//! text and audio features and DAE codes, model selection on dev ->
//! artifact `gesture` (`<build>/model/gesture/`: config.json, weights.json,
//! training_log.parquet). The ablations are the same stage over fewer input
//! groups: `model_audio_only` -> `gesture_audio_only`, and so on; each is
//! planned (one shard) only when `[model] ablations` names it, else it has
//! nothing to build.
//!
//! One shard over the corpus: inputs `<table>/<id>` and `dev_<table>/<id>`
//! for text_features, audio_features and dae_codes, plus audio_stats and
//! embedding_stats (the vectoriser's normalisation). Each epoch
//! checkpoints into the fit's work folder; a killed fit resumes from its
//! last epoch and ends with the same bytes as an uninterrupted one.

use std::collections::BTreeMap;
use std::marker::PhantomData;

use gesture_core::InputError;
use gesture_nn::gesture::{self, Ablation, FitData, GestureModel, GestureParams};

use super::model_data::{
    AUDIO_STATS, EMBEDDING_STATS, MODEL_UPSTREAM, ModelData, plan_model_data_if,
};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Output, Plan, PlannedShard, StageDef, StageRef,
};
use crate::engine::config::Config;
use crate::engine::fit::{ModelArtifact, Trainer, model_artifact, train_resumable};
use crate::error::PipelineError;
use serde::{Deserialize, Serialize};

/// Which model a [`GestureModelStage`] fits: the full one or an ablation.
pub trait Variant: Send + Sync + 'static {
    const STAGE: &'static str;
    const ARTIFACT: &'static ArtifactDef;
    const ABLATION: Option<Ablation>;
}

/// The fitting stage of the model `V`.
pub struct GestureModelStage<V: Variant>(PhantomData<V>);

impl<V: Variant> GestureModelStage<V> {
    pub const fn new() -> Self {
        Self(PhantomData)
    }
}

impl<V: Variant> Default for GestureModelStage<V> {
    fn default() -> Self {
        Self::new()
    }
}

/// The params of one model's stage: its own settings, and whether the
/// config asks for it (an ablation not named in `[model] ablations` plans nothing).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelStageParams {
    pub trained: bool,
    pub model: GestureParams,
}

macro_rules! variant {
    ($ty:ident, $stage:literal, $artifact:ident, $name:literal, $ablation:expr, $what:literal) => {
        pub struct $ty;
        pub const $artifact: ArtifactDef = ArtifactDef {
            name: $name,
            version: 1,
            doc: concat!(
                $what,
                ": config.json (network shape, input groups, the codes' standardisation, \
                 the BatchNorm's inference statistics, params), weights.json (named tensors) and \
                 training_log.parquet (the training_log table)"
            ),
        };
        impl Variant for $ty {
            const STAGE: &'static str = $stage;
            const ARTIFACT: &'static ArtifactDef = &$artifact;
            const ABLATION: Option<Ablation> = $ablation;
        }
    };
}

variant!(
    Full,
    "model",
    GESTURE_ARTIFACT,
    "gesture",
    None,
    "The gesture model"
);
variant!(
    AudioOnly,
    "model_audio_only",
    AUDIO_ONLY_ARTIFACT,
    "gesture_audio_only",
    Some(Ablation::AudioOnly),
    "The gesture model's audio-only ablation"
);
variant!(
    TextOnly,
    "model_text_only",
    TEXT_ONLY_ARTIFACT,
    "gesture_text_only",
    Some(Ablation::TextOnly),
    "The gesture model's text-only ablation"
);
variant!(
    NoEmbedding,
    "model_no_embedding",
    NO_EMBEDDING_ARTIFACT,
    "gesture_no_embedding",
    Some(Ablation::NoEmbedding),
    "The gesture model's ablation without the word embedding"
);

impl ModelArtifact for GestureModel {
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        GestureModel::from_files(config, weights)
    }
}

impl<V: Variant> StageDef for GestureModelStage<V> {
    type Params = ModelStageParams;
    const NAME: &'static str = V::STAGE;
    const VERSION: u32 = gesture::VERSION;
    const OUTPUT: Output = Output::Artifact(V::ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = MODEL_UPSTREAM;

    fn params(config: &Config) -> ModelStageParams {
        ModelStageParams {
            trained: V::ABLATION.is_none_or(|a| config.model.ablations.contains(&a)),
            model: config.model.of(V::ABLATION),
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &ModelStageParams) -> Result<Plan, PipelineError> {
        plan_model_data_if(ctx, Self::NAME, p.trained)
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        p: &ModelStageParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let params = &p.model;
        let started = std::time::Instant::now();
        let ModelData {
            vectoriser: v,
            train,
            dev,
        } = ModelData::read(&shard.inputs, &params.inputs)?;
        let (train_x, train_codes, dropped) = (train.x, train.codes, train.without_codes);
        let (dev_x, dev_codes) = (dev.x, dev.codes);
        let (train_frames, dev_frames) = (train_x.rows(), dev_x.rows());
        (work.log)(&format!(
            "[{}] training on {train_frames} frames ({dev_frames} dev), {} inputs per frame",
            Self::NAME,
            v.width()
        ));
        let data = || FitData {
            train_x: train_x.clone(),
            train_codes: train_codes.clone(),
            dev_x: dev_x.clone(),
            dev_codes: dev_codes.clone(),
        };
        let who = Trainer {
            stage: Self::NAME,
            model: "model",
            what: "the gesture model",
        };
        let (model, log) = train_resumable(work, who, None, |resume, hooks| {
            gesture::fit(data(), params, resume, hooks)
        })?;
        let config = serde_json::json!({
            "model": model,
            "params": params,
            AUDIO_STATS.0: shard.inputs.fingerprint(AUDIO_STATS),
            EMBEDDING_STATS.0: shard.inputs.fingerprint(EMBEDDING_STATS),
            "layout": v.layout().iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
            "train_frames": train_frames,
            "dev_frames": dev_frames,
        });
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), train_frames as f64),
            ("epochs".to_string(), log.len() as f64),
            ("sentences_without_codes".to_string(), dropped as f64),
        ]);
        if let Some(v) = log.iter().rev().find(|r| r.best).and_then(|r| r.val_loss) {
            stats.insert("dev_loss".to_string(), v);
        }
        stats.insert("train_mse".to_string(), model.train_mse);
        if let Some(v) = model.dev_mean_baseline {
            stats.insert("dev_mean_baseline".to_string(), v);
        }
        model_artifact(&config, &model.weights, "gesture", &log, stats, started)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        if stats.is_empty() {
            return format!(
                "{}: not trained (`[model] ablations` does not name it)",
                V::ARTIFACT.name
            );
        }
        format!(
            "{} trained on {} frames over {} epochs, dev MSE {:.4} (standardised codes; \
             the train mean scores {:.4}; on training frames the model scores {:.4})",
            V::ARTIFACT.name,
            get("train_frames"),
            get("epochs"),
            get("dev_loss"),
            get("dev_mean_baseline"),
            get("train_mse")
        )
    }
}
