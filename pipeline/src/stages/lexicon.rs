//! Stage `lexicon`: every sentences shard (+ an optional user lexicon file)
//! -> table `lexicon`, one shard `all`.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_lexicon::Lexicon;
use gesture_schemas::LEXICON;
use gesture_stages::tables::lexicon_table::{self, LexiconParams};

use super::plan::all_shards;
use super::segment::Segment;
use super::{Ctx, Family, Inputs, Output, Plan, PlannedShard, StageDef, StageRef};

/// Every recording's sentences.
const SENTENCES: Family = Family::named("sentences");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct LexiconStage;

impl StageDef for LexiconStage {
    type Params = LexiconParams;
    const NAME: &'static str = "lexicon";
    const VERSION: u32 = lexicon_table::VERSION;
    const OUTPUT: Output = Output::Table(&LEXICON);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Segment>()];

    fn params(config: &Config) -> LexiconParams {
        config.lexicon.clone()
    }
    fn plan(&self, ctx: &Ctx<'_>, params: &LexiconParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        all_shards(ctx, Self::NAME, Self::UPSTREAM[0], &SENTENCES, &mut inputs)?;
        let user = &params.user_lexicon;
        if !user.is_empty() {
            let h = ctx
                .corpus_hash(user)
                .unwrap_or_else(|e| format!("unreadable:{e}"));
            inputs.corpus(format!("user_lexicon/{user}"), user, h);
        }
        Ok(Plan::one(inputs))
    }
    fn run(
        &self,
        ctx: &Ctx<'_>,
        params: &LexiconParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let user = &params.user_lexicon;
        let text = if user.is_empty() {
            None
        } else {
            Some(ctx.read_corpus_text(user)?)
        };
        let lexicon = Lexicon::new(text.as_deref().map(|t| (t, user.as_str())))
            .map_err(|e| InputError::new(e.to_string()).in_file(user))?;
        lexicon_table::lexicon_table(&shard.inputs.read_all(&SENTENCES)?, &lexicon)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        lexicon_table::summary(stats)
    }
}
