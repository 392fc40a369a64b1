//! The registry: every stage of the pipeline, bound to its params, in one
//! place. The order is a topological order of the DAG (checked by
//! [`Graph::new`]); it is the order runs and `gesture status` follow.

use super::align::Align;
use super::align_model::AlignModel;
use super::audio_features::AudioFeatures;
use super::audio_stats::AudioStats;
use super::bind;
use super::dae_codes::DaeCodes;
use super::dae_model::DaeModelStage;
use super::embedder::EmbedderStage;
use super::embedding_stats::EmbeddingStats;
use super::evaluate::Evaluate;
use super::fgd_model::FgdModelStage;
use super::gesture_model::{AudioOnly, Full, GestureModelStage, NoEmbedding, TextOnly};
use super::ingest::Ingest;
use super::lexicon::LexiconStage;
use super::motion::Motion;
use super::motion_stats::MotionStats;
use super::predict::Predict;
use super::render::Render;
use super::segment::Segment;
use super::text_features::TextFeatures;
use super::word_embeddings::WordEmbeddings;
use crate::engine::config::Config;
use crate::engine::graph::Graph;

/// The pipeline's stage graph with the params `config` gives each stage.
pub fn pipeline(config: &Config) -> Graph {
    Graph::new(vec![
        bind(Ingest, config),
        bind(Segment, config),
        bind(Motion, config),
        bind(MotionStats, config),
        bind(DaeModelStage, config),
        bind(DaeCodes::default(), config),
        bind(AudioFeatures, config),
        bind(AudioStats, config),
        bind(LexiconStage, config),
        bind(AlignModel, config),
        bind(Align::default(), config),
        bind(EmbedderStage, config),
        bind(WordEmbeddings::default(), config),
        bind(EmbeddingStats, config),
        bind(TextFeatures, config),
        bind(GestureModelStage::<Full>::new(), config),
        bind(GestureModelStage::<AudioOnly>::new(), config),
        bind(GestureModelStage::<TextOnly>::new(), config),
        bind(GestureModelStage::<NoEmbedding>::new(), config),
        bind(Predict::default(), config),
        bind(Render, config),
        bind(FgdModelStage, config),
        bind(Evaluate, config),
    ])
    .expect("the built-in stage graph is a DAG")
}
