//! Stage `fgd_model`: train the FGD's autoencoder on the train split's
//! natural motion (positions of the evaluated joints, drawn from the motion
//! table's exp maps on each recording's skeleton) -> artifact `fgd`
//! (`<build>/fgd_model/fgd/`: config.json, weights.json, training_log.parquet).
//!
//! One shard over the train recordings: inputs `motion/<id>` and
//! `recordings/<id>`. Checkpointed each epoch like `dae_model`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_core::InputError;
use gesture_eval::eval::fgd::{self, FgdModel, FgdParams};
use serde::{Deserialize, Serialize};

use super::eval_data::{
    MOTION_OF, RECORDINGS_OF, RecordingMotion, Render, add_body_model, ids, load_body_model,
};
use super::ingest::Ingest;
use super::motion::Motion;
use super::plan::add_split;
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Inputs, Output, Plan, PlannedShard, StageDef,
    StageRef,
};
use crate::engine::config::Config;
use crate::engine::fit::{ModelArtifact, Trainer, model_artifact, train_resumable};
use crate::error::PipelineError;

#[derive(Default)]
pub struct FgdModelStage;

pub const FGD_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "fgd",
    version: 1,
    doc: "The FGD encoder: config.json (layer sizes, joints, fps, normalising mean/std in cm, \
          BatchNorm statistics, params), weights.json (named tensors) and \
          training_log.parquet (the training_log table)",
};

const MOTION: StageRef = StageRef::of::<Motion>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();

/// The stage's params.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FgdStageParams {
    pub fgd: FgdParams,
    /// The evaluated joints.
    pub joints: Vec<String>,
    /// The motion table's joints.
    pub motion_joints: Vec<String>,
    /// The frame grid's rate, Hz.
    pub fps: f64,
    /// `[motion] body_model` (SMPL builds); left out when empty.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub body_model: String,
}

/// Where `gesture run` puts the FGD encoder of build folder `build`.
pub fn model_dir(build: &Path) -> PathBuf {
    build.join(FgdModelStage::NAME).join(FGD_ARTIFACT.name)
}

impl ModelArtifact for FgdModel {
    fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        FgdModel::from_files(config, weights)
    }
}

impl StageDef for FgdModelStage {
    type Params = FgdStageParams;
    const NAME: &'static str = "fgd_model";
    const VERSION: u32 = fgd::VERSION;
    const OUTPUT: Output = Output::Artifact(&FGD_ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = &[MOTION, RECORDINGS];

    fn params(config: &Config) -> FgdStageParams {
        FgdStageParams {
            fgd: config.evaluate.fgd.clone(),
            joints: config.evaluate.joints.clone(),
            motion_joints: config.motion.joints.clone(),
            fps: config.segment.fps,
            body_model: config.motion.body_model.clone(),
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &FgdStageParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_body_model(ctx, &p.body_model, &mut inputs);
        add_split(
            ctx,
            Self::NAME,
            (MOTION, RECORDINGS),
            "train",
            &MOTION_OF,
            &mut inputs,
        )?;
        add_split(
            ctx,
            Self::NAME,
            (RECORDINGS, RECORDINGS),
            "train",
            &RECORDINGS_OF,
            &mut inputs,
        )?;
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        ctx: &Ctx<'_>,
        params: &FgdStageParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = std::time::Instant::now();
        let render = Render {
            model_joints: &params.motion_joints,
            joints: &params.joints,
            fps: params.fps,
        };
        let body = load_body_model(ctx, &shard.inputs)?;
        let mut train = Vec::new();
        for id in ids(&shard.inputs, &MOTION_OF) {
            let Some(rec) = RecordingMotion::load(
                ctx,
                &shard.inputs,
                &id,
                (&MOTION_OF, &RECORDINGS_OF),
                body.as_ref(),
            )?
            else {
                continue;
            };
            for (_, expmap) in &rec.sentences {
                train.push(rec.positions(expmap, &render)?);
            }
        }
        let frames: usize = train.iter().map(|p| p.frames()).sum();
        let (n, stride) = (params.fgd.window, params.fgd.stride());
        let windows: usize = train
            .iter()
            .map(|p| fgd::window_count(p.frames(), n, stride))
            .sum();
        (work.log)(&format!(
            "[{}] training on {windows} windows of {n} frames from {} sentences ({frames} frames)",
            Self::NAME,
            train.len()
        ));
        let list: Vec<_> = train.iter().collect();
        let who = Trainer {
            stage: Self::NAME,
            model: "fgd",
            what: "the FGD encoder",
        };
        let (model, log) = train_resumable(work, who, None, |resume, hooks| {
            fgd::fit(&list, &params.fgd, resume, hooks)
        })?;
        let config = serde_json::json!({
            "model": model,
            "params": params.fgd,
            "train_sentences": train.len(),
            "train_frames": frames,
            "train_windows": windows,
        });
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), frames as f64),
            ("train_windows".to_string(), windows as f64),
            ("epochs".to_string(), log.len() as f64),
        ]);
        if let Some(last) = log.last() {
            stats.insert("train_loss".to_string(), last.train_loss);
        }
        model_artifact(&config, &model.weights, "fgd", &log, stats, started)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        format!(
            "FGD encoder trained on {} windows ({} frames) over {} epochs, last loss {:.4}",
            get("train_windows"),
            get("train_frames"),
            get("epochs"),
            get("train_loss")
        )
    }
}
