//! Stage `audio_features`: sentences + recordings + the WAV file -> table
//! `audio_features` (one shard per recording).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_schemas::AUDIO_FEATURES;
use gesture_signal::audio::AudioParams;
use gesture_stages::tables::audio_features;

use super::ingest::Ingest;
use super::plan::{RECORDINGS, SENTENCES, per_recording, recording_audio};
use super::segment::Segment;
use super::{Ctx, Output, Plan, PlannedShard, StageDef, StageRef};
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct AudioFeatures;

impl StageDef for AudioFeatures {
    type Params = AudioParams;
    const NAME: &'static str = "audio_features";
    const VERSION: u32 = audio_features::VERSION;
    const OUTPUT: Output = Output::Table(&AUDIO_FEATURES);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Segment>(), StageRef::of::<Ingest>()];

    fn params(config: &Config) -> AudioParams {
        config.audio_features.clone()
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &AudioParams) -> Result<Plan, PipelineError> {
        per_recording(ctx, Self::NAME, Self::UPSTREAM[0], Self::UPSTREAM[1])
    }
    fn run(
        &self,
        ctx: &Ctx<'_>,
        params: &AudioParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let sentences = shard.inputs.read(SENTENCES)?;
        let (file, samples, rate) = recording_audio(ctx, &shard.inputs.read(RECORDINGS)?)?;
        audio_features::audio_table(&sentences, &samples, rate, params)
            .map_err(|e| e.in_file(&file))
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        audio_features::summary(stats)
    }
}
