//! Stage `motion`: sentences + recordings + the motion file (BVH or SMPL
//! `.npz`) -> table `motion`
//! (one shard per recording).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_motion::motion::MotionParams;
use gesture_motion::source::SourceMotion;
use gesture_schemas::MOTION;
use gesture_stages::tables::motion_table;

use super::ingest::Ingest;
use super::plan::{RECORDINGS, SENTENCES, corpus_file, per_recording};
use super::segment::Segment;
use super::{Ctx, Output, Plan, PlannedShard, StageDef, StageRef};
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct Motion;

impl StageDef for Motion {
    type Params = MotionParams;
    const NAME: &'static str = "motion";
    const VERSION: u32 = motion_table::VERSION;
    const OUTPUT: Output = Output::Table(&MOTION);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Segment>(), StageRef::of::<Ingest>()];

    fn params(config: &Config) -> MotionParams {
        // The body model is for positions (evaluation, previews), not features.
        MotionParams {
            body_model: String::new(),
            ..config.motion.clone()
        }
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &MotionParams) -> Result<Plan, PipelineError> {
        per_recording(ctx, Self::NAME, Self::UPSTREAM[0], Self::UPSTREAM[1])
    }
    fn run(
        &self,
        ctx: &Ctx<'_>,
        params: &MotionParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let sentences = shard.inputs.read(SENTENCES)?;
        let recordings = shard.inputs.read(RECORDINGS)?;
        let Some((file, bytes)) = corpus_file(ctx, &recordings, "motion")? else {
            return motion_table::motion_table(&sentences, None, params);
        };
        let m = SourceMotion::parse(&file, &bytes)?;
        motion_table::motion_table(&sentences, Some(&m), params).map_err(|e| e.in_file(&file))
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        motion_table::summary(stats)
    }
}
