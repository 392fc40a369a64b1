//! The model registry: every model the pipeline fits and predicts with, in
//! one list. `predict` plans and loads each entry's artifact, `render`
//! renders [`RENDERED`], `gesture synthesize` picks from the entries
//! (the first that reads words, or the first that reads none for speech
//! without words), the evaluation and its report score every model in the
//! predictions, `gesture models` (the Makefile's `train`) lists the stages.
//!
//! Adding a model family: its module in a building-block crate (the model:
//! fit, predict through [`CodePredictor`], its files), its fitting stage
//! beside this file (params from its config section, the plan and fit; the
//! shared train/dev rows are [`super::model_data`]'s), the config section,
//! and one entry here (see the README's "Adding a model").

use std::path::Path;
use std::sync::Arc;

use gesture_core::InputError;
use gesture_nn::flow_model::FlowModel;
use gesture_nn::gesture::GestureModel;
use gesture_nn::gesture::predict::CodePredictor;
use gesture_nn::ridge::RidgeModel;

use super::flow_model::FlowStage;
use super::gesture_model::{AudioOnly, Full, GestureModelStage, NoEmbedding, TextOnly};
use super::ridge_model::RidgeStage;
use super::{ArtifactIn, Stage, StageDef, StageRef, bind};
use crate::engine::config::Config;
use crate::engine::fit::Artifact;

/// One model: its fitting stage and how its artifact is read.
pub struct ModelEntry {
    /// The system's name: its stage's, the `model` column of predictions,
    /// the evaluation's rows.
    pub system: &'static str,
    pub stage: StageRef,
    /// The fitting stage with its params from the config.
    pub bind: fn(&Config) -> Box<dyn Stage>,
    /// The fitted model in an artifact folder.
    pub load: fn(&Path) -> Result<Arc<dyn CodePredictor>, InputError>,
}

fn bind_stage<S: StageDef + Default>(config: &Config) -> Box<dyn Stage>
where
    S::Params: serde::de::DeserializeOwned,
{
    bind(S::default(), config)
}

fn load_model<M: Artifact + CodePredictor + 'static>(
    dir: &Path,
) -> Result<Arc<dyn CodePredictor>, InputError> {
    Ok(Arc::new(M::load(dir)?))
}

/// The entry of model stage `S`, whose artifact is an `M`.
const fn entry<S: StageDef + Default, M: Artifact + CodePredictor + 'static>() -> ModelEntry
where
    S::Params: serde::de::DeserializeOwned,
{
    ModelEntry {
        system: S::NAME,
        stage: StageRef::of::<S>(),
        bind: bind_stage::<S>,
        load: load_model::<M>,
    }
}

/// Every model, the paper's first. The order is the stage graph's and the
/// predictions table's.
pub const MODELS: [ModelEntry; 6] = [
    entry::<GestureModelStage<Full>, GestureModel>(),
    entry::<GestureModelStage<AudioOnly>, GestureModel>(),
    entry::<GestureModelStage<TextOnly>, GestureModel>(),
    entry::<GestureModelStage<NoEmbedding>, GestureModel>(),
    entry::<RidgeStage, RidgeModel>(),
    entry::<FlowStage, FlowModel>(),
];

/// The model `render` renders and `evaluate` previews first: the paper's.
pub const RENDERED: &ModelEntry = &MODELS[0];

/// `base` followed by every model's stage: the upstreams of a stage that
/// reads every model (`N` is `K + MODELS.len()`, checked at compile time).
pub const fn with_models<const K: usize, const N: usize>(base: [StageRef; K]) -> [StageRef; N] {
    assert!(N == K + MODELS.len(), "N must be K + MODELS.len()");
    let mut out = [base[0]; N];
    let mut i = 0;
    while i < K {
        out[i] = base[i];
        i += 1;
    }
    while i < N {
        out[i] = MODELS[i - K].stage;
        i += 1;
    }
    out
}

impl ModelEntry {
    /// The input its artifact is to a stage that reads every model.
    pub const fn input(&self) -> ArtifactIn {
        ArtifactIn(self.system)
    }
}

/// Every model, for iterating at run time.
pub fn models() -> &'static [ModelEntry] {
    &MODELS
}
