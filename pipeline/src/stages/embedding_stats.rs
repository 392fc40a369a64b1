//! Stage `embedding_stats`: the train split's word embeddings ->
//! per-dimension mean and std (the vectoriser's normalisation).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::EMBEDDING_STATS;
use gesture_stages::tables::word_embeddings;

use super::ingest::Ingest;
use super::plan::train_split;
use super::word_embeddings::WordEmbeddings;
use super::{Ctx, Family, Output, Plan, PlannedShard, StageDef, StageRef};

/// The train split's shards, one per recording.
const WORD_EMBEDDINGS: Family = Family::named("word_embeddings");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct EmbeddingStats;

impl StageDef for EmbeddingStats {
    /// None: the statistics follow from the embeddings alone.
    type Params = ();
    const NAME: &'static str = "embedding_stats";
    const VERSION: u32 = word_embeddings::VERSION;
    const OUTPUT: Output = Output::Table(&EMBEDDING_STATS);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] =
        &[StageRef::of::<WordEmbeddings>(), StageRef::of::<Ingest>()];

    fn params(_config: &Config) {}
    fn plan(&self, ctx: &Ctx<'_>, _: &()) -> Result<Plan, PipelineError> {
        train_split(
            ctx,
            Self::NAME,
            (Self::UPSTREAM[0], Self::UPSTREAM[1]),
            &WORD_EMBEDDINGS,
        )
    }
    fn run(&self, _ctx: &Ctx<'_>, _: &(), shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        word_embeddings::embedding_stats(&shard.inputs.read_all(&WORD_EMBEDDINGS)?)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        format!(
            "embedding statistics over {} train words",
            stats.get("words").copied().unwrap_or(0.0)
        )
    }
}
