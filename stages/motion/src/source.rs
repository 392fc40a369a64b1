//! A recording's motion file as the stages read it: a BVH, or SMPL-X /
//! SMPL-H parameters in an `.npz` (BEAT2's `smplxflame_30/NAME.npz`,
//! AMASS-style SMPL-H). Both give the features' exponential maps on the
//! frame grid ([`SourceMotion::sample_on_grid`]: an npz's straight from its
//! axis-angle values) and a BVH skeleton for forward kinematics
//! ([`SourceMotion::skeleton`]: an npz's is the body's own, from a body
//! model, as `gesture convert` writes it).
//!
//! Owns the choice of format by the file's extension. Must not read files:
//! the caller hands in the bytes.

use gesture_core::error::InputError;
use gesture_formats::bvh::{self, Bvh};
use gesture_formats::npz;
use gesture_formats::smpl::{self, BodyModel, SmplMotion};

use crate::motion::forward::{self, GridMotion};
use crate::motion::select_joints;
use crate::smpl::{grid, rest_joints, to_bvh};

/// The config key of the body model, named in errors.
pub const BODY_MODEL_KEY: &str = "[motion] body_model";

/// One recording's motion, parsed.
#[derive(Debug, Clone)]
pub enum SourceMotion {
    Bvh(Bvh),
    Smpl(SmplMotion),
}

/// Whether `path` names an SMPL-family `.npz` (by its extension, any case).
pub fn is_npz(path: &str) -> bool {
    path.rsplit_once('.')
        .is_some_and(|(_, e)| e.eq_ignore_ascii_case("npz"))
}

impl SourceMotion {
    /// Parse `bytes` of the file `path` (`.npz`: SMPL-X / SMPL-H; anything
    /// else: BVH). Errors name the file.
    pub fn parse(path: &str, bytes: &[u8]) -> Result<Self, InputError> {
        let parsed = if is_npz(path) {
            npz::read(bytes)
                .and_then(smpl::parse_motion)
                .map(Self::Smpl)
        } else {
            bvh::parse(&String::from_utf8_lossy(bytes)).map(Self::Bvh)
        };
        parsed.map_err(|e| e.in_file(path))
    }

    pub fn fps(&self) -> f64 {
        match self {
            Self::Bvh(b) => b.fps(),
            Self::Smpl(m) => m.fps,
        }
    }

    pub fn frames(&self) -> usize {
        match self {
            Self::Bvh(b) => b.num_frames(),
            Self::Smpl(m) => m.frames,
        }
    }

    /// Joints of the skeleton (a BVH's End Sites not counted).
    pub fn joints(&self) -> usize {
        match self {
            Self::Bvh(b) => b.joints.len(),
            Self::Smpl(m) => m.body.joints().len(),
        }
    }

    /// Values per frame: a BVH's channels, an npz's `poses` (3 per joint).
    pub fn values_per_frame(&self) -> usize {
        match self {
            Self::Bvh(b) => b.channels_per_frame(),
            Self::Smpl(m) => m.body.joints().len() * 3,
        }
    }

    /// Whether every source frame from `t0` to `t1` s is valid (the Seamless
    /// form's `smplh:is_valid`; a BVH's frames always are).
    pub fn valid_between(&self, t0: f64, t1: f64) -> bool {
        let Self::Smpl(m) = self else {
            return true;
        };
        let Some(valid) = smpl::valid_frames(m) else {
            return true;
        };
        let first = (t0 * m.fps).floor().max(0.0) as usize;
        let last = ((t1 * m.fps).ceil().max(0.0) as usize).min(m.frames.saturating_sub(1));
        (first..=last).all(|f| valid.get(f).copied().unwrap_or(true))
    }

    /// Indices of `names` (BVH joints, or the body's joints in `poses` order).
    pub fn select_joints(&self, names: &[String]) -> Result<Vec<usize>, InputError> {
        match self {
            Self::Bvh(b) => select_joints(b, names),
            Self::Smpl(m) => grid::select_joints(m.body, names),
        }
    }

    /// Grid frames whose instants fall within the motion.
    pub fn grid_frames(&self, fps: f64) -> usize {
        match self {
            Self::Bvh(b) => forward::grid_frames(b, fps),
            Self::Smpl(m) => grid::grid_frames(m, fps),
        }
    }

    /// The selected joints' exp maps (and the root's) on the grid `k / fps`.
    pub fn sample_on_grid(&self, joints: &[usize], fps: f64, frames: usize) -> GridMotion {
        match self {
            Self::Bvh(b) => forward::sample_on_grid(b, joints, fps, frames),
            Self::Smpl(m) => grid::sample_on_grid(m, joints, fps, frames),
        }
    }

    /// The motion as a BVH for forward kinematics: a BVH as it is; SMPL
    /// motion on the body's own skeleton ([`to_bvh`]), its rest joints from
    /// `body_model` shaped by the take's betas. SMPL positions need the body
    /// model, which is licence-gated and never shipped: without it, an error
    /// naming [`BODY_MODEL_KEY`].
    pub fn skeleton(&self, body_model: Option<&BodyModel>) -> Result<Bvh, InputError> {
        match self {
            Self::Bvh(b) => Ok(b.clone()),
            Self::Smpl(m) => {
                let model = body_model.ok_or_else(|| {
                    InputError::at(
                        BODY_MODEL_KEY,
                        format!(
                            "joint positions of {} motion need its body model: set \
                             {BODY_MODEL_KEY} to the smplx package's {} model file (.npz with \
                             v_template, shapedirs, J_regressor, kintree_table; licence-gated, \
                             not shipped)",
                            m.body.name(),
                            m.body.name()
                        ),
                    )
                })?;
                check_body_model(model, m.body)?;
                Ok(to_bvh(m, &rest_joints(model, &m.betas)))
            }
        }
    }
}

/// That `model` is a body model of `body`'s joints and tree.
pub fn check_body_model(model: &BodyModel, body: smpl::Body) -> Result<(), InputError> {
    let want = body.joints().len();
    if model.joints != want || model.parents != body.parents() {
        return Err(InputError::at(
            BODY_MODEL_KEY,
            format!(
                "a body model of {} joints, not the {} model the motion needs ({want} joints in \
                 the smplx package's tree)",
                model.joints,
                body.name()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_formats::npz::{NpyArray, NpyData, Npz};

    #[test]
    fn invalid_frames_are_found_between_two_times() {
        // A Seamless-form take of 30 frames at 30 Hz, frames 10-12 invalid.
        let mut n = Npz::default();
        for (key, width) in smpl::SEAMLESS_POSE
            .iter()
            .chain(&[(smpl::SEAMLESS_TRANSLATION, 3)])
        {
            n.set(
                key,
                NpyArray {
                    shape: vec![30, *width],
                    data: NpyData::F32(vec![0.0; 30 * width]),
                },
            );
        }
        n.set(
            smpl::SEAMLESS_VALID,
            NpyArray {
                shape: vec![30],
                data: NpyData::Bool((0..30).map(|f| !(10..=12).contains(&f)).collect()),
            },
        );
        let m = SourceMotion::Smpl(smpl::parse_motion(n).unwrap());
        assert!(m.valid_between(0.0, 0.3));
        assert!(!m.valid_between(0.3, 0.34));
        assert!(
            !m.valid_between(0.41, 0.5),
            "frame 12 (0.40 s) is the one at 0.41 s"
        );
        assert!(m.valid_between(0.45, 0.9));
        assert!(m.valid_between(0.45, 5.0), "past the end: the last frame");
    }
}
