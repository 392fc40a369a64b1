//! Stage `text_features`: each recording's sentences, alignments and word
//! embeddings -> table `text_features` (paper Table 1, per frame).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::TEXT_FEATURES;
use gesture_stages::tables::text_features::{self, TextFeaturesParams};
use gesture_text::questions::QuestionSet;

use super::align::Align;
use super::plan::per_shard_of_all;
use super::segment::Segment;
use super::word_embeddings::WordEmbeddings;
use super::{Ctx, Output, Plan, PlannedShard, StageDef, StageRef, TableIn};

const SENTENCES_IN: TableIn = TableIn("sentences");
const ALIGNMENTS_IN: TableIn = TableIn("alignments");
const EMBEDDINGS_IN: TableIn = TableIn("word_embeddings");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct TextFeatures;

const SENTENCES: StageRef = StageRef::of::<Segment>();
const ALIGNMENTS: StageRef = StageRef::of::<Align>();
const EMBEDDINGS: StageRef = StageRef::of::<WordEmbeddings>();

impl StageDef for TextFeatures {
    type Params = TextFeaturesParams;
    const NAME: &'static str = "text_features";
    /// The question set is compiled in: its file's changes bump this too.
    const VERSION: u32 = text_features::VERSION;
    const OUTPUT: Output = Output::Table(&TEXT_FEATURES);
    const UPSTREAM: &'static [StageRef] = &[SENTENCES, ALIGNMENTS, EMBEDDINGS];

    fn params(config: &Config) -> TextFeaturesParams {
        config.text_features.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &TextFeaturesParams) -> Result<Plan, PipelineError> {
        per_shard_of_all(
            ctx,
            Self::NAME,
            &[
                (SENTENCES, SENTENCES_IN),
                (ALIGNMENTS, ALIGNMENTS_IN),
                (EMBEDDINGS, EMBEDDINGS_IN),
            ],
        )
    }

    fn run(
        &self,
        _ctx: &Ctx<'_>,
        params: &TextFeaturesParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let file = format!("alignments/{}.parquet", shard.id);
        text_features::text_features(
            &shard.inputs.read(SENTENCES_IN)?,
            &shard.inputs.read(ALIGNMENTS_IN)?,
            &shard.inputs.read(EMBEDDINGS_IN)?,
            &QuestionSet::builtin(),
            params,
        )
        .map_err(|e| e.in_file(&file))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        text_features::summary(stats)
    }
}
