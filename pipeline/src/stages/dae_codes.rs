//! Stage `dae_codes`: every recording's motion (all splits) through the
//! fitted DAE -> `dae_codes` (the BiLSTM's target), with each frame's
//! reconstruction error.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_nn::dae::{self, codes};
use gesture_schemas::DAE_CODES;

use super::dae_model::DaeModelStage;
use super::motion::Motion;
use super::plan::{add_artifact_to_all, per_upstream_shard};
use super::{ArtifactIn, Ctx, Output, Plan, PlannedShard, StageDef, StageRef, TableIn};
use crate::engine::config::Config;
use crate::engine::fit::Loaded;
use crate::error::PipelineError;
use gesture_nn::dae::model::DaeModel;

/// The stage, holding the DAE once loaded (see [`Loaded`]).
#[derive(Default)]
pub struct DaeCodes {
    dae: Loaded<DaeModel>,
}

const MOTION: StageRef = StageRef::of::<Motion>();
const MODEL: StageRef = StageRef::of::<DaeModelStage>();
const MODEL_INPUT: ArtifactIn = ArtifactIn("dae");
const MOTION_IN: TableIn = TableIn("motion");

impl StageDef for DaeCodes {
    /// The joints the motion table holds (checked against the model's).
    type Params = Vec<String>;
    const NAME: &'static str = "dae_codes";
    const VERSION: u32 = dae::VERSION;
    const OUTPUT: Output = Output::Table(&DAE_CODES);
    const UPSTREAM: &'static [StageRef] = &[MOTION, MODEL];

    fn params(config: &Config) -> Vec<String> {
        config.motion.joints.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &Vec<String>) -> Result<Plan, PipelineError> {
        let mut plan = per_upstream_shard(ctx, Self::NAME, MOTION, MOTION_IN)?;
        add_artifact_to_all(ctx, Self::NAME, &mut plan, MODEL, MODEL_INPUT)?;
        Ok(plan)
    }

    fn run(
        &self,
        _ctx: &Ctx<'_>,
        joints: &Vec<String>,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        if !shard.inputs.has_artifact(MODEL_INPUT) {
            return Err(InputError::new(
                "no DAE model: dae_model failed; see `gesture status`",
            ));
        }
        let model = self.dae.get(&shard.inputs, MODEL_INPUT)?;
        model.check_joints(joints, "motion")?;
        let file = format!("motion/{}.parquet", shard.id);
        codes::codes_table(&shard.inputs.read(MOTION_IN)?, &model).map_err(|e| e.in_file(&file))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
        format!(
            "{} frames encoded, mean reconstruction error {:.4} rad",
            get("frames"),
            get("error_rad_sum") / get("frames").max(1.0)
        )
    }
}
