//! Motion features (paper 2.3): which joints become features, and the two
//! directions between a BVH and exponential maps on the frame grid.
//!
//! - [`forward`]: BVH -> exponential maps on the shared frame grid.
//! - [`inverse`]: exponential maps -> Savitzky-Golay -> BVH, and the mean
//!   pose that fills the channels the features do not drive.
//! - [`render`]: a recording's sentences on its full frame grid, the gaps
//!   filled, to a BVH of the audio's length.
//!
//! Owns: the joint selection ([`MotionParams`], [`PAPER_JOINTS`],
//! [`select_joints`]) and the resampling between frame rates. Built on
//! `formats::bvh`, `geometry` and `signal::savgol`. Must not touch tables:
//! the `motion` and `motion_stats` stages that put these numbers into Arrow
//! are in `tables::motion_table`.

pub mod forward;
pub mod inverse;
pub mod render;

use serde::{Deserialize, Serialize};

use crate::geometry::fk::rotation_channels;
use gesture_core::error::InputError;
use gesture_formats::bvh::Bvh;

/// Parquet metadata key listing the joints of `expmap`, comma-separated
/// (set by the `motion` stage, read by the DAE and the predictions).
pub const JOINTS_KEY: &str = "gesture.joints";

/// The paper's 15 upper-body joints (section 2.3), in feature order.
pub const PAPER_JOINTS: [&str; 15] = [
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionParams {
    /// Joints whose rotations become features, in feature order.
    pub joints: Vec<String>,
    /// How far a sentence may run past the end of the motion before it is
    /// dropped rather than padded with the last frame, s.
    pub end_tolerance_s: f64,
    /// SMPL-X / SMPL-H corpora: the body model file (the smplx package's
    /// `.npz`; licence-gated, never shipped) whose rest joints, shaped by
    /// each take's betas, give the joint positions of the evaluation and
    /// the previews. Empty: no positions for SMPL motion (those stages say
    /// so). Not read by the `motion` stage, and left out of the params
    /// when empty so that builds keep their keys.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub body_model: String,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            joints: PAPER_JOINTS.map(String::from).to_vec(),
            end_tolerance_s: 0.1,
            body_model: String::new(),
        }
    }
}

/// Indices of `names` in the skeleton; each must have three rotation channels.
pub fn select_joints(b: &Bvh, names: &[String]) -> Result<Vec<usize>, InputError> {
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let Some(i) = b.joint_index(n) else {
            let all: Vec<&str> = b.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(InputError::new(format!(
                "joint '{n}' is not in the skeleton; its joints are: {}",
                all.join(", ")
            )));
        };
        let r = rotation_channels(&b.joints[i]).len();
        if r != 3 {
            return Err(InputError::new(format!(
                "joint '{n}' has {r} rotation channels; exponential maps need 3"
            )));
        }
        out.push(i);
    }
    Ok(out)
}

/// Where grid frame time `t` falls between source frames: (index, weight of the next).
pub(crate) fn source_position(t: f64, src_fps: f64, src_frames: usize) -> (usize, f64) {
    let pos = t * src_fps;
    // Snap times that are on a source frame up to float noise (20 fps from 60).
    let pos = if (pos - pos.round()).abs() < 1e-6 {
        pos.round()
    } else {
        pos
    };
    let last = src_frames.saturating_sub(1);
    if pos >= last as f64 {
        return (last, 0.0);
    }
    let i = pos.floor().max(0.0) as usize;
    (i, (pos - i as f64).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_formats::bvh::parse;

    /// A Trinity-named chain at 60 fps with smooth motion (<= 1 Hz).
    pub(super) fn smooth_bvh(frames: usize) -> Bvh {
        let names = [
            "Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
        ];
        let mut s = String::from(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
        );
        for n in &names[1..] {
            s.push_str(&format!(
                "JOINT {n}\n{{\nOFFSET 0 8 1\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
            ));
        }
        s.push_str("End Site\n{\nOFFSET 0 5 0\n}\n");
        for _ in &names {
            s.push_str("}\n");
        }
        s.push_str(&format!(
            "MOTION\nFrames: {frames}\nFrame Time: {}\n",
            1.0 / 60.0
        ));
        for i in 0..frames {
            let t = i as f64 / 60.0;
            let mut v = vec![
                5.0 * (0.3 * t).sin(),
                90.0,
                0.0,
                10.0 * (0.5 * t).sin(),
                0.0,
                20.0 * t.sin(),
            ];
            for j in 1..names.len() {
                let w = 2.0 * std::f64::consts::PI * (0.2 + 0.1 * j as f64);
                v.extend([
                    30.0 * (w * t).sin(),
                    20.0 * (w * t + 1.0).cos(),
                    40.0 * (0.7 * w * t).sin(),
                ]);
            }
            let line: Vec<String> = v.iter().map(|x| format!("{x:.5}")).collect();
            s.push_str(&line.join(" "));
            s.push('\n');
        }
        parse(&s).unwrap()
    }

    pub(super) fn chain() -> Vec<String> {
        [
            "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn missing_joints_are_named_with_the_skeleton() {
        let b = smooth_bvh(2);
        let e = select_joints(&b, &["Spine".into(), "LeftHand".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "joint 'LeftHand' is not in the skeleton; its joints are: Hips, Spine, Spine1"
            ),
            "{e}"
        );
    }
}
