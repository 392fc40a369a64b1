//! Stage `render`: the full model's predictions of every recording -> one
//! BVH per recording, the audio's full length at the corpus's motion rate
//! -> artifact `bvh` (`<build>/render/bvh/<recording>.bvh`).
//!
//! Skeleton and the channels the model does not drive (the root, the legs)
//! come from the reference BVH (`[render] reference`, default the first
//! training recording's), its mean pose; the root therefore stays at the
//! reference's mean pose. Frames between sentences follow the fill rule of
//! `gesture_motion::motion::render` (a blend to the training mean pose).
//! The artifact also holds that skeleton with its mean pose as one frame
//! ([`SKELETON_FILE`]), which `gesture synthesize` renders on.
//!
//! An SMPL-X / SMPL-H build (the reference is an `.npz`) writes
//! `<recording>.npz` instead, in the reference's keys, shapes and dtypes at
//! the recording's own motion rate: the model's joints as predicted, every
//! other joint at the reference's mean rotation, `trans` at its mean, its
//! other per-frame keys (`expressions`, ...) at their mean row, `betas` and
//! the rest as they are ([`render_smpl`]); and that one-frame mean take as
//! [`REFERENCE_NPZ`].

use std::collections::BTreeMap;

use arrow_array::{Array, StringArray};
use gesture_core::InputError;
use gesture_formats::bvh::{self, Bvh};
use gesture_formats::npz;
use gesture_formats::smpl::{self, SmplMotion};
use gesture_motion::motion::inverse::mean_pose;
use gesture_motion::motion::render::{Placed, RenderParams, fill, grid_frames_for, render};
use gesture_motion::motion::select_joints;
use gesture_motion::smpl::grid::{mean_pose as smpl_mean_pose, poses_from_grid};
use gesture_motion::source::SourceMotion;
use gesture_nn::gesture::predict::{PredictedSentence, model_sentences};
use serde::{Deserialize, Serialize};

use super::dae_model::f64_column;
use super::ingest::Ingest;
use super::models::RENDERED;
use super::motion_stats::MotionStats;
use super::plan::{add_corpus_shard, all_shards, corpus_file};
use super::predict::Predict;
use super::{
    ArtifactDef, ArtifactOutput, CorpusIn, Ctx, Family, FitWork, Inputs, Output, Plan,
    PlannedShard, StageDef, StageRef, TableIn, corpus_fingerprint,
};

/// Every recording's predictions and recordings shards.
const PREDICTIONS_OF: Family = Family::named("predictions");
const RECORDINGS_OF: Family = Family::named("recordings");
const STATS_IN: TableIn = TableIn("motion_stats");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct Render;

pub const BVH_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "bvh",
    version: 2,
    doc: "One BVH per recording (<recording>.bvh): the full model's motion for the whole \
          audio at the corpus's motion rate, on the reference skeleton; and _skeleton.bvh, \
          that skeleton in its mean pose (one frame)",
};

/// The reference skeleton in its mean pose, one frame at the motion rate.
pub const SKELETON_FILE: &str = "_skeleton.bvh";
/// An SMPL build's reference: its mean as a one-frame take.
pub const REFERENCE_NPZ: &str = "_reference.npz";

const PREDICTIONS: StageRef = StageRef::of::<Predict>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();
const STATS: StageRef = StageRef::of::<MotionStats>();
/// Input name of a configured reference BVH.
const REFERENCE: CorpusIn = CorpusIn("reference_bvh");

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RenderStageParams {
    pub render: RenderParams,
    pub motion_joints: Vec<String>,
    /// The frame grid's rate, Hz.
    pub fps: f64,
    /// The model rendered: None (every `gesture run`) renders the registry's
    /// [`RENDERED`]; `gesture synthesize` names the audio-only model for
    /// speech without words. Left out of the params when None, so builds
    /// keep their keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<String>,
}

/// A recordings shard's float column `name` (one row), if set.
fn number(b: &arrow_array::RecordBatch, name: &str) -> Option<f64> {
    use arrow_array::{Float64Array, Int64Array};
    let c = b.column_by_name(name)?;
    if c.is_empty() || c.is_null(0) {
        return None;
    }
    if let Some(f) = c.as_any().downcast_ref::<Float64Array>() {
        return Some(f.value(0));
    }
    c.as_any()
        .downcast_ref::<Int64Array>()
        .map(|i| i.value(0) as f64)
}

impl StageDef for Render {
    type Params = RenderStageParams;
    const NAME: &'static str = "render";
    /// 2: the artifact holds the skeleton too.
    const VERSION: u32 = 2;
    const OUTPUT: Output = Output::Artifact(&BVH_ARTIFACT);
    const UPSTREAM: &'static [StageRef] = &[PREDICTIONS, RECORDINGS, STATS];

    fn params(config: &Config) -> RenderStageParams {
        RenderStageParams {
            render: config.render.clone(),
            motion_joints: config.motion.joints.clone(),
            fps: config.segment.fps,
            system: None,
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &RenderStageParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        all_shards(ctx, Self::NAME, PREDICTIONS, &PREDICTIONS_OF, &mut inputs)?;
        all_shards(ctx, Self::NAME, RECORDINGS, &RECORDINGS_OF, &mut inputs)?;
        add_corpus_shard(ctx, Self::NAME, STATS, STATS_IN, &mut inputs)?;
        if !p.render.reference.is_empty() {
            let rel = &p.render.reference;
            inputs.corpus(REFERENCE.0, rel, corpus_fingerprint(ctx, rel));
        }
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        ctx: &Ctx<'_>,
        p: &RenderStageParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = std::time::Instant::now();
        let inputs = &shard.inputs;
        let (file, reference) = reference(ctx, inputs, &p.render)?;
        let mean = f64_column(&inputs.read(STATS_IN)?, "mean")?;
        let posed = Posed::new(reference, &p.motion_joints, mean).map_err(|e| e.in_file(&file))?;
        let mut files = BTreeMap::new();
        let (name, bytes) = posed.reference_file().map_err(|e| e.in_file(&file))?;
        files.insert(name.to_string(), bytes);
        let mut stats = BTreeMap::new();
        let (mut seconds, mut frames_out) = (0.0, 0.0);
        let system = p.system.as_deref().unwrap_or(RENDERED.system);
        for (id, shard) in inputs.tables(&PREDICTIONS_OF) {
            let table = format!("predictions/{id}.parquet");
            let predictions = shard.read().map_err(|e| e.in_file(&table))?;
            let sentences = model_sentences(&predictions, system).map_err(|e| e.in_file(&table))?;
            let recordings = inputs.read_member(&RECORDINGS_OF, id)?;
            let duration = number(&recordings, "audio_duration_s").ok_or_else(|| {
                InputError::at("recordings.audio_duration_s", "missing").in_file(&table)
            })?;
            let fps_out = number(&recordings, "motion_fps").unwrap_or(posed.fps());
            let (ext, bytes, frames) = match &posed {
                Posed::Bvh(posed) => {
                    let b = render_sentences(posed, &sentences, p, duration, fps_out)
                        .map_err(|e| e.in_file(&table))?;
                    ("bvh", bvh::write(&b).into_bytes(), b.num_frames())
                }
                Posed::Smpl(posed) => {
                    let m = render_smpl(posed, &sentences, p, duration, fps_out)
                        .map_err(|e| e.in_file(&table))?;
                    let bytes = npz::write(&m.npz).map_err(|e| e.in_file(&table))?;
                    ("npz", bytes, m.frames)
                }
            };
            seconds += duration;
            frames_out += frames as f64;
            files.insert(format!("{id}.{ext}"), bytes);
        }
        stats.insert("recordings".to_string(), (files.len() - 1) as f64);
        stats.insert("duration_s".to_string(), seconds);
        stats.insert("frames".to_string(), frames_out);
        (work.log)(&format!(
            "[{}] {} {} files, {seconds:.1} s of motion, skeleton from {file}",
            Self::NAME,
            files.len() - 1,
            posed.format()
        ));
        Ok(ArtifactOutput::timed(files, stats, "render_s", started))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
        format!(
            "{} motion files rendered, {:.1} min of motion ({} frames)",
            get("recordings"),
            get("duration_s") / 60.0,
            get("frames")
        )
    }
}

/// The reference skeleton: the configured BVH, or the planned training recording's.
fn reference(
    ctx: &Ctx<'_>,
    inputs: &Inputs,
    p: &RenderParams,
) -> Result<(String, SourceMotion), InputError> {
    let (file, bytes) = if !p.reference.is_empty() {
        let bytes = ctx.read_corpus(&p.reference).map_err(|e| {
            InputError::new(format!("the reference motion ([render] reference): {e}"))
        })?;
        (p.reference.clone(), bytes)
    } else {
        // Every recordings shard is an input (they name and hash the BVH files).
        let mut found = None;
        for (_, shard) in inputs.tables(&RECORDINGS_OF) {
            let recordings = shard.read()?;
            let split = recordings
                .column_by_name("split")
                .and_then(|c| c.as_any().downcast_ref::<StringArray>())
                .filter(|c| c.len() == 1 && !c.is_null(0))
                .map(|c| c.value(0).to_string());
            if split.as_deref() == Some("train")
                && let Some(f) = corpus_file(ctx, &recordings, "motion")?
            {
                found = Some(f);
                break;
            }
        }
        found.ok_or_else(|| {
            InputError::new(
                "no training recording with motion to take the skeleton from; set [render] reference",
            )
        })?
    };
    let m = SourceMotion::parse(&file, &bytes)?;
    Ok((file, m))
}

/// What a build renders on, by the reference's format.
pub enum Posed {
    Bvh(PosedSkeleton),
    Smpl(PosedSmpl),
}

impl Posed {
    pub fn new(
        reference: SourceMotion,
        joints: &[String],
        mean: Vec<f64>,
    ) -> Result<Self, InputError> {
        match reference {
            SourceMotion::Bvh(b) => PosedSkeleton::new(b, joints, mean).map(Self::Bvh),
            SourceMotion::Smpl(m) => PosedSmpl::new(&m, joints, mean).map(Self::Smpl),
        }
    }

    /// The reference's rate, Hz.
    pub fn fps(&self) -> f64 {
        match self {
            Self::Bvh(p) => p.skeleton.fps(),
            Self::Smpl(p) => p.reference.fps,
        }
    }

    /// "BVH" or "npz".
    pub fn format(&self) -> &'static str {
        match self {
            Self::Bvh(_) => "BVH",
            Self::Smpl(_) => "npz",
        }
    }

    /// The artifact's reference file: its name and bytes.
    pub fn reference_file(&self) -> Result<(&'static str, Vec<u8>), InputError> {
        Ok(match self {
            Self::Bvh(p) => (SKELETON_FILE, bvh::write(&p.skeleton).into_bytes()),
            Self::Smpl(p) => (REFERENCE_NPZ, npz::write(&p.reference.npz)?),
        })
    }
}

/// That the motion_stats mean has 3 values for each of `joints` joints.
fn check_mean(mean: &[f64], joints: usize) -> Result<(), InputError> {
    if mean.len() != joints * 3 {
        return Err(InputError::at(
            "motion_stats.mean",
            format!(
                "{} values, the motion's joints have {}",
                mean.len(),
                joints * 3
            ),
        ));
    }
    Ok(())
}

/// An SMPL build's reference: the reference take's mean as one frame (the
/// joints the model does not drive, `trans` and the other per-frame keys),
/// the motion's joints in `poses` order, and the training mean of their exp
/// maps (the fill between sentences).
pub struct PosedSmpl {
    pub reference: SmplMotion,
    pub joints: Vec<usize>,
    pub mean: Vec<f64>,
}

impl PosedSmpl {
    pub fn new(
        reference: &SmplMotion,
        joints: &[String],
        mean: Vec<f64>,
    ) -> Result<Self, InputError> {
        let indices = gesture_motion::smpl::grid::select_joints(reference.body, joints)?;
        check_mean(&mean, indices.len())?;
        let pose = smpl_mean_pose(reference);
        Ok(Self {
            reference: smpl::mean_take(reference, pose)?,
            joints: indices,
            mean,
        })
    }
}

/// One recording's SMPL motion: `sentences` placed on the frame grid of
/// `duration` s and the gaps filled as for BVH, then axis-angle poses at
/// `fps_out` (`duration * fps_out` frames, rounded) in the reference's form.
pub fn render_smpl(
    posed: &PosedSmpl,
    sentences: &[PredictedSentence],
    p: &RenderStageParams,
    duration: f64,
    fps_out: f64,
) -> Result<SmplMotion, InputError> {
    let grid = grid_of(&posed.mean, sentences, p, duration);
    let frames = (duration * fps_out).round().max(1.0) as usize;
    let r = &posed.reference;
    let poses = poses_from_grid(&r.poses, &posed.joints, &grid, p.fps, fps_out, frames)?;
    let trans: Vec<f64> = (0..frames).flat_map(|_| r.trans.iter().copied()).collect();
    let npz = smpl::motion_npz(
        Some(r),
        r.body,
        frames,
        fps_out,
        poses.clone(),
        trans.clone(),
    )?;
    Ok(SmplMotion {
        body: r.body,
        fps: fps_out,
        frames,
        poses,
        trans,
        betas: r.betas.clone(),
        npz,
    })
}

/// `sentences` placed on the grid of `duration` s, the gaps filled by the
/// fill rule towards `mean`.
fn grid_of(
    mean: &[f64],
    sentences: &[PredictedSentence],
    p: &RenderStageParams,
    duration: f64,
) -> Vec<f64> {
    let placed: Vec<Placed<'_>> = sentences
        .iter()
        .map(|s| Placed {
            first: (s.start_s * p.fps).round().max(0.0) as usize,
            expmap: &s.expmap,
        })
        .collect();
    fill(
        &placed,
        grid_frames_for(duration, p.fps),
        mean,
        p.render.blend_s * p.fps,
    )
}

/// What a recording is rendered on: the reference skeleton holding its mean
/// pose as its one frame (the channels the model does not drive), the
/// motion's joints in it, and the training mean of their exp maps (the fill
/// between sentences).
pub struct PosedSkeleton {
    pub skeleton: Bvh,
    pub joints: Vec<usize>,
    pub mean: Vec<f64>,
}

impl PosedSkeleton {
    /// From a reference BVH (its mean over frames becomes the pose), the
    /// motion's joint names and the motion_stats mean.
    pub fn new(reference: Bvh, joints: &[String], mean: Vec<f64>) -> Result<Self, InputError> {
        let indices = select_joints(&reference, joints)?;
        check_mean(&mean, indices.len())?;
        let motion = mean_pose(&reference);
        let skeleton = Bvh {
            motion,
            ..reference
        };
        Ok(Self {
            skeleton,
            joints: indices,
            mean,
        })
    }
}

/// One recording's BVH: `sentences` (predicted) placed on the frame grid of
/// `duration` s, the gaps filled by the fill rule, at `fps_out`.
pub fn render_sentences(
    posed: &PosedSkeleton,
    sentences: &[PredictedSentence],
    p: &RenderStageParams,
    duration: f64,
    fps_out: f64,
) -> Result<Bvh, InputError> {
    let grid = grid_of(&posed.mean, sentences, p, duration);
    let pose = posed.skeleton.frame(0).to_vec();
    render(
        &posed.skeleton,
        &posed.joints,
        &grid,
        p.fps,
        &pose,
        fps_out,
        duration,
    )
}
