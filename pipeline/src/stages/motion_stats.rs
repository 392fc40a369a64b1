//! Stage `motion_stats`: the train split's motion -> per-dimension mean and std.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::MOTION_STATS;
use gesture_stages::tables::motion_table;

use super::ingest::Ingest;
use super::motion::Motion;
use super::plan::train_split;
use super::{Ctx, Family, Output, Plan, PlannedShard, StageDef, StageRef};

/// The train split's shards, one per recording.
const MOTION: Family = Family::named("motion");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct MotionStats;

impl StageDef for MotionStats {
    /// The joints, in order: they name the rows.
    type Params = Vec<String>;
    const NAME: &'static str = "motion_stats";
    const VERSION: u32 = motion_table::VERSION;
    const OUTPUT: Output = Output::Table(&MOTION_STATS);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Motion>(), StageRef::of::<Ingest>()];

    fn params(config: &Config) -> Vec<String> {
        config.motion.joints.clone()
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &Vec<String>) -> Result<Plan, PipelineError> {
        train_split(
            ctx,
            Self::NAME,
            (Self::UPSTREAM[0], Self::UPSTREAM[1]),
            &MOTION,
        )
    }
    fn run(
        &self,
        _ctx: &Ctx<'_>,
        joints: &Vec<String>,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        motion_table::motion_stats(&shard.inputs.read_all(&MOTION)?, joints)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        stats_summary(stats)
    }
}

/// The stats stages' summary line.
pub fn stats_summary(stats: &BTreeMap<String, f64>) -> String {
    format!(
        "normalisation statistics over {} train frames",
        stats.get("frames").copied().unwrap_or(0.0)
    )
}
