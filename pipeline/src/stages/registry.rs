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
use super::ingest::Ingest;
use super::lexicon::LexiconStage;
use super::models::models;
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
    let mut stages = vec![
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
    ];
    // Every model of the registry, between the features and predict.
    stages.extend(models().iter().map(|m| (m.bind)(config)));
    stages.extend([
        bind(Predict::default(), config),
        bind(Render, config),
        bind(FgdModelStage, config),
        bind(Evaluate, config),
    ]);
    Graph::new(stages).expect("the built-in stage graph is a DAG")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::StageDef;
    use crate::stages::models::{RENDERED, models};

    #[test]
    fn every_model_is_a_stage_of_the_graph_read_by_predict_under_its_own_name() {
        let graph = pipeline(&Config::default());
        let predict = graph.get(Predict::NAME).expect("predict is registered");
        let mut seen = std::collections::BTreeSet::new();
        for m in models() {
            assert!(seen.insert(m.system), "{} is registered twice", m.system);
            assert_eq!(m.system, m.stage.name);
            let stage = graph
                .get(m.stage.name)
                .expect("each model's stage is in the graph");
            assert_eq!(stage.as_ref(), m.stage, "{}", m.system);
            assert!(
                predict.upstream().contains(&m.stage),
                "predict does not read {}",
                m.system
            );
            assert!(
                graph.ancestors(Predict::NAME).unwrap().contains(m.system),
                "{}",
                m.system
            );
        }
        assert_eq!(RENDERED.system, "model");
    }

    #[test]
    fn synthesis_runs_the_stages_a_new_recording_passes_through() {
        let graph = pipeline(&Config::default());
        let stages = crate::engine::memory::subgraph(&graph, "render", &Default::default())
            .expect("render is registered");
        let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
        assert_eq!(
            names,
            [
                "ingest",
                "segment",
                "audio_features",
                "lexicon",
                "align",
                "word_embeddings",
                "text_features",
                "predict",
                "render"
            ]
        );
    }

    #[test]
    fn every_stage_rebinds_to_the_params_its_manifest_stores() {
        let graph = pipeline(&Config::default());
        for s in graph.stages() {
            let again = s
                .rebind(s.params())
                .unwrap_or_else(|e| panic!("{}: {e}", s.name()));
            assert_eq!(again.name(), s.name());
            assert_eq!(again.params(), s.params(), "{}", s.name());
        }
    }
}
