//! Stage `segment`: recordings -> table `sentences` (one shard per recording).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::SENTENCES;
use gesture_stages::tables::segment::{self, SegmentParams};

use super::ingest::Ingest;
use super::plan::{RECORDINGS as RECORDINGS_IN, per_upstream_shard};
use super::{Ctx, Output, Plan, PlannedShard, StageDef, StageRef};
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct Segment;

const RECORDINGS: StageRef = StageRef::of::<Ingest>();

impl StageDef for Segment {
    type Params = SegmentParams;
    const NAME: &'static str = "segment";
    const VERSION: u32 = segment::VERSION;
    const OUTPUT: Output = Output::Table(&SENTENCES);
    const UPSTREAM: &'static [StageRef] = &[RECORDINGS];

    fn params(config: &Config) -> SegmentParams {
        config.segment.clone()
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &SegmentParams) -> Result<Plan, PipelineError> {
        per_upstream_shard(ctx, Self::NAME, RECORDINGS, RECORDINGS_IN)
    }
    fn run(
        &self,
        _ctx: &Ctx<'_>,
        params: &SegmentParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        segment::segment(&shard.inputs.read(RECORDINGS_IN)?, params)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        segment::summary(stats)
    }
}
