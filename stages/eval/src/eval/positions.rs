//! Joint positions for the objective metrics: forward kinematics of a BVH,
//! hip-centred, on a frame grid (the GENEA 2020 scripts' 20 fps).

use gesture_core::error::InputError;
use gesture_formats::bvh::Bvh;
use gesture_motion::geometry::fk::{chain_mask, masked_positions};
use gesture_motion::motion::forward::grid_frames;
use gesture_motion::motion::select_joints;

/// The GENEA 2020 evaluation's joints, in its order.
pub const GENEA2020_JOINTS: [&str; 14] = [
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

/// Positions of a joint set over frames: `values[(frame * joints + j) * 3 + axis]`, cm.
#[derive(Debug, Clone, PartialEq)]
pub struct Positions {
    pub joints: Vec<String>,
    pub fps: f64,
    pub values: Vec<f64>,
}

impl Positions {
    pub fn frames(&self) -> usize {
        self.values.len() / (3 * self.joints.len().max(1))
    }

    /// Values per frame (3 per joint).
    pub fn width(&self) -> usize {
        3 * self.joints.len()
    }

    /// Index of joint `name`, if in the set.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j == name)
    }
}

/// Positions of `joints` (cm), minus the root joint's position in each frame,
/// at `k / fps` (linear interpolation between source frames; at 60 -> 20 fps
/// the instants fall on every third source frame).
pub fn positions(b: &Bvh, joints: &[String], fps: f64) -> Result<Positions, InputError> {
    let ids = select_joints(b, joints)?;
    let n = b.num_frames();
    if n == 0 {
        return Err(InputError::new("the BVH has no frames"));
    }
    let src_fps = b.fps();
    let mask = chain_mask(b, &ids);
    let hip_centred = |i: usize| {
        let all = masked_positions(b, i, &mask);
        let root = all[0];
        ids.iter()
            .map(|&j| [0, 1, 2].map(|a| all[j][a] - root[a]))
            .collect::<Vec<[f64; 3]>>()
    };
    let frames = grid_frames(b, fps);
    let mut values = Vec::with_capacity(frames * ids.len() * 3);
    for k in 0..frames {
        let s = k as f64 / fps * src_fps;
        let i = (s + 1e-9).floor() as usize;
        let u = (s - i as f64).max(0.0);
        let a = hip_centred(i.min(n - 1));
        if u < 1e-9 || i + 1 >= n {
            values.extend(a.iter().flatten());
        } else {
            let c = hip_centred(i + 1);
            for (p, q) in a.iter().zip(&c) {
                values.extend((0..3).map(|x| p[x] + u * (q[x] - p[x])));
            }
        }
    }
    Ok(Positions {
        joints: joints.to_vec(),
        fps,
        values,
    })
}

/// Positions of `joints` for exp maps of `model_joints` (row-major, 3 per
/// joint, at `fps`) on `skeleton`, every other channel from `reference` (one
/// frame of channel values, e.g. the recording's mean pose): the exp maps
/// rendered as a BVH at their own rate, then [`positions`]. How the
/// pipeline scores motion held as tables (natural, reconstructed, predicted)
/// the same way as BVH files.
pub fn expmap_positions(
    skeleton: &Bvh,
    model_joints: &[String],
    expmap: &[f64],
    reference: &[f32],
    fps: f64,
    joints: &[String],
) -> Result<Positions, InputError> {
    use gesture_motion::motion::inverse::{InverseParams, expmaps_to_bvh};
    let ids = select_joints(skeleton, model_joints)?;
    let p = InverseParams {
        fps_in: fps,
        fps_out: fps,
        smooth: None,
    };
    let b = expmaps_to_bvh(skeleton, &ids, expmap, reference, &p)?;
    positions(&b, joints, fps)
}
