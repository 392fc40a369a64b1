//! Stage `audio_stats`: the train split's audio features -> per-dimension mean and std.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::AUDIO_STATS;
use gesture_stages::tables::audio_features;

use super::audio_features::AudioFeatures;
use super::ingest::Ingest;
use super::motion_stats::stats_summary;
use super::plan::train_split;
use super::{Ctx, Family, Output, Plan, PlannedShard, StageDef, StageRef};

/// The train split's shards, one per recording.
const AUDIO_FEATURES: Family = Family::named("audio_features");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct AudioStats;

impl StageDef for AudioStats {
    /// None: the statistics follow from the features alone.
    type Params = ();
    const NAME: &'static str = "audio_stats";
    const VERSION: u32 = audio_features::VERSION;
    const OUTPUT: Output = Output::Table(&AUDIO_STATS);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] =
        &[StageRef::of::<AudioFeatures>(), StageRef::of::<Ingest>()];

    fn params(_config: &Config) {}
    fn plan(&self, ctx: &Ctx<'_>, _: &()) -> Result<Plan, PipelineError> {
        train_split(
            ctx,
            Self::NAME,
            (Self::UPSTREAM[0], Self::UPSTREAM[1]),
            &AUDIO_FEATURES,
        )
    }
    fn run(&self, _ctx: &Ctx<'_>, _: &(), shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        audio_features::audio_stats(&shard.inputs.read_all(&AUDIO_FEATURES)?)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        stats_summary(stats)
    }
}
