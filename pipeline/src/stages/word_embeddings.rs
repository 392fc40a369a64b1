//! Stage `word_embeddings`: each recording's sentences through the
//! `embedder` artifact's provider -> table `word_embeddings`.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::WORD_EMBEDDINGS;
use gesture_stages::tables::word_embeddings::{self, Provider};

use super::embedder::EmbedderStage;
use super::plan::{add_artifact_to_all, per_upstream_shard};
use super::segment::Segment;
use super::{ArtifactIn, Ctx, Output, Plan, PlannedShard, StageDef, StageRef, TableIn};
use crate::engine::config::Config;
use crate::engine::fit::Loaded;
use crate::error::PipelineError;
use gesture_embed::Embedder;

/// The stage, holding the embedding provider once loaded (see [`Loaded`]).
#[derive(Default)]
pub struct WordEmbeddings {
    embedder: Loaded<Embedder>,
}

const SENTENCES: StageRef = StageRef::of::<Segment>();
const EMBEDDER: StageRef = StageRef::of::<EmbedderStage>();
const EMBEDDER_INPUT: ArtifactIn = ArtifactIn("embedder");
const SENTENCES_IN: TableIn = TableIn("sentences");

impl StageDef for WordEmbeddings {
    /// The provider (its files are the embedder artifact's inputs).
    type Params = Provider;
    const NAME: &'static str = "word_embeddings";
    const VERSION: u32 = word_embeddings::VERSION;
    const OUTPUT: Output = Output::Table(&WORD_EMBEDDINGS);
    const UPSTREAM: &'static [StageRef] = &[SENTENCES, EMBEDDER];

    fn params(config: &Config) -> Provider {
        config.embeddings.provider
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &Provider) -> Result<Plan, PipelineError> {
        let mut plan = per_upstream_shard(ctx, Self::NAME, SENTENCES, SENTENCES_IN)?;
        add_artifact_to_all(ctx, Self::NAME, &mut plan, EMBEDDER, EMBEDDER_INPUT)?;
        Ok(plan)
    }

    fn run(
        &self,
        _ctx: &Ctx<'_>,
        _: &Provider,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        if !shard.inputs.has_artifact(EMBEDDER_INPUT) {
            return Err(InputError::new(
                "no embedding provider: stage embedder failed; see `gesture status`",
            ));
        }
        let embedder = self.embedder.get(&shard.inputs, EMBEDDER_INPUT)?;
        let file = format!("sentences/{}.parquet", shard.id);
        word_embeddings::word_embeddings(&shard.inputs.read(SENTENCES_IN)?, &embedder)
            .map_err(|e| e.in_file(&file))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        word_embeddings::summary(stats)
    }
}
