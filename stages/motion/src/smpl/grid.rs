//! SMPL-X / SMPL-H motion on the frame grid and back: the features' joints
//! by their smplx names, exponential maps straight from the files'
//! axis-angle values (no Euler angles in between), and grid exp maps back
//! to axis-angle poses at the file's own rate for an `.npz` of the input's
//! form.
//!
//! Owns: [`UPPER_BODY`], joint selection by name on a [`Body`], the
//! sampling of an [`SmplMotion`] on the grid, its mean pose, and
//! [`poses_from_grid`]. Must not touch tables or files.

use gesture_core::error::InputError;
use gesture_formats::smpl::{Body, SmplMotion, averaged_frames};

use super::CM_PER_M;
use crate::geometry::rotation::{self, Quat};
use crate::motion::forward::{GridMotion, Source, sample};
use crate::motion::source_position;

/// The default feature joints of an SMPL-X or SMPL-H corpus: the paper's
/// upper body (section 2.3: spine, neck, head, both arms from the collar to
/// the wrist) under the smplx names. The Trinity skeleton has four spine and
/// two neck joints where SMPL has three and one, so it is 13 joints, not 15;
/// `*_collar` is Trinity's `*Shoulder`, `*_shoulder` its `*Arm`, `*_elbow`
/// its `*ForeArm`, `*_wrist` its `*Hand`.
pub const UPPER_BODY: [&str; 13] = [
    "spine1",
    "spine2",
    "spine3",
    "neck",
    "head",
    "right_collar",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_collar",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
];

/// Indices (in `poses` order) of `names` in `body`.
pub fn select_joints(body: Body, names: &[String]) -> Result<Vec<usize>, InputError> {
    let all = body.joints();
    names
        .iter()
        .map(|n| {
            all.iter().position(|j| j == n).ok_or_else(|| {
                InputError::new(format!(
                    "joint '{n}' is not an {} joint; its joints are: {}",
                    body.name(),
                    all.join(", ")
                ))
            })
        })
        .collect()
}

fn quat_of(m: &SmplMotion, joint: usize, frame: usize) -> Quat {
    let r = &m.poses[(frame * m.body.joints().len() + joint) * 3..][..3];
    rotation::expmap_to_quat([r[0], r[1], r[2]])
}

/// Grid frames whose instants fall within the motion (up to its last frame).
pub fn grid_frames(m: &SmplMotion, fps: f64) -> usize {
    if m.frames == 0 {
        return 0;
    }
    let last_t = (m.frames - 1) as f64 / m.fps;
    (last_t * fps + 1e-6).floor() as usize + 1
}

/// The selected joints (and the root, `pelvis`) on the grid `k / fps`:
/// exp maps from the axis-angle values, slerp between source frames, made
/// continuous as for BVH motion; the root position is `trans` in cm.
pub fn sample_on_grid(m: &SmplMotion, joints: &[usize], fps: f64, frames: usize) -> GridMotion {
    let width = m.body.joints().len();
    debug_assert_eq!(m.poses.len(), m.frames * width * 3);
    let source = Source {
        fps: m.fps,
        frames: m.frames,
        rotation: |slot: usize, f: usize| quat_of(m, joints.get(slot).copied().unwrap_or(0), f),
        root_position: |f: usize| [0, 1, 2].map(|a| m.trans[f * 3 + a] * CM_PER_M),
    };
    sample(&source, joints.len(), fps, frames)
}

/// Each joint's mean rotation over the valid frames (all when none is
/// marked; the normalised sum of its quaternions, signs aligned to the
/// first's), as canonical axis-angle: `[joint][axis]`, rad. The pose of
/// the joints a model does not drive.
pub fn mean_pose(m: &SmplMotion) -> Vec<f64> {
    let joints = m.body.joints().len();
    let used = averaged_frames(m);
    let mut out = Vec::with_capacity(joints * 3);
    for j in 0..joints {
        let Some(&first) = used.first() else {
            out.extend([0.0; 3]);
            continue;
        };
        let first = quat_of(m, j, first);
        let mut sum = [0.0; 4];
        for &f in &used {
            let q = quat_of(m, j, f);
            let dot: f64 = q.iter().zip(first).map(|(a, b)| a * b).sum();
            let sign = if dot < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                sum[k] += sign * q[k];
            }
        }
        out.extend(rotation::quat_to_expmap(rotation::normalize(sum)));
    }
    out
}

/// Axis-angle poses (`frames_out x joints x 3`, rad, canonical: angle in
/// [0, pi], as SMPL files hold them) at `fps_out` from grid exp maps of
/// `joints` (`grid_fps`, 3 values per joint per frame), every other joint
/// from `rest_pose` (`joints x 3`, e.g. [`mean_pose`]). Between grid frames
/// the rotations are slerped; past the grid's end the last frame holds.
pub fn poses_from_grid(
    rest_pose: &[f64],
    joints: &[usize],
    grid: &[f64],
    grid_fps: f64,
    fps_out: f64,
    frames_out: usize,
) -> Result<Vec<f64>, InputError> {
    let dims = joints.len() * 3;
    if dims == 0 || !grid.len().is_multiple_of(dims) || grid.is_empty() {
        return Err(InputError::new(format!(
            "{} exp-map values are not whole frames of {dims}",
            grid.len()
        )));
    }
    if let Some(&j) = joints.iter().find(|&&j| (j + 1) * 3 > rest_pose.len()) {
        return Err(InputError::new(format!(
            "joint {j} is not in a pose of {} joints",
            rest_pose.len() / 3
        )));
    }
    if !(grid_fps > 0.0 && fps_out > 0.0) {
        return Err(InputError::new("frame rates must be positive"));
    }
    let n_in = grid.len() / dims;
    let quats: Vec<Quat> = grid
        .chunks(3)
        .map(|r| rotation::expmap_to_quat([r[0], r[1], r[2]]))
        .collect();
    let mut out = Vec::with_capacity(frames_out * rest_pose.len());
    for m in 0..frames_out {
        let (i, u) = source_position(m as f64 / fps_out, grid_fps, n_in);
        let mut frame = rest_pose.to_vec();
        for (s, &j) in joints.iter().enumerate() {
            let qa = quats[i * joints.len() + s];
            let q = if u == 0.0 {
                qa
            } else {
                rotation::slerp(qa, quats[(i + 1).min(n_in - 1) * joints.len() + s], u)
            };
            frame[j * 3..j * 3 + 3].copy_from_slice(&rotation::quat_to_expmap(q));
        }
        out.extend(frame);
    }
    Ok(out)
}
