//! SMPL-family files as numpy `.npz` ([`crate::npz`]): motion (BEAT2's
//! SMPL-X takes, AMASS-style SMPL-H) and body models (the smplx package's
//! `SMPLX_NEUTRAL_2020.npz`, `SMPLH_*.npz`). The keys, shapes and joint
//! names only: the geometry (rest joints from the betas, forward
//! kinematics) is `gesture_motion::smpl`'s.
//!
//! Motion keys read: `poses` (frames x 165 for SMPL-X, x 156 for SMPL-H:
//! axis-angle per joint in the smplx package's joint order, rad), `trans`
//! (frames x 3, m), `betas`, `expressions` (SMPL-X, frames x n, optional) and
//! the frame rate, `mocap_frame_rate` (BEAT2) or `mocap_framerate` (AMASS).
//! Every other key (`model`, `gender`, ...) is kept in [`SmplMotion::npz`] so
//! that a file written back has the input's keys.

mod write;

pub use write::{mean_take, motion_npz};

use gesture_core::error::InputError;

use crate::npz::{NpyArray, NpyData, Npz};

/// The smplx package's SMPL-X joints (`smplx/joint_names.py`, the first 55
/// of `JOINT_NAMES`), in `poses` order.
pub const SMPLX_JOINTS: [&str; 55] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "jaw",
    "left_eye_smplhf",
    "right_eye_smplhf",
    "left_index1",
    "left_index2",
    "left_index3",
    "left_middle1",
    "left_middle2",
    "left_middle3",
    "left_pinky1",
    "left_pinky2",
    "left_pinky3",
    "left_ring1",
    "left_ring2",
    "left_ring3",
    "left_thumb1",
    "left_thumb2",
    "left_thumb3",
    "right_index1",
    "right_index2",
    "right_index3",
    "right_middle1",
    "right_middle2",
    "right_middle3",
    "right_pinky1",
    "right_pinky2",
    "right_pinky3",
    "right_ring1",
    "right_ring2",
    "right_ring3",
    "right_thumb1",
    "right_thumb2",
    "right_thumb3",
];

/// The smplx package's SMPL-H joints (the first 52 of `SMPLH_JOINT_NAMES`):
/// SMPL-X's without the jaw and the eyes.
pub fn smplh_joints() -> Vec<&'static str> {
    SMPLX_JOINTS
        .iter()
        .copied()
        .filter(|j| !matches!(*j, "jaw" | "left_eye_smplhf" | "right_eye_smplhf"))
        .collect()
}

/// The smplx package's kinematic tree for SMPL-X (`kintree_table[0]` of the
/// body models), parent of each joint of [`SMPLX_JOINTS`]; the root's is None.
pub fn smplx_parents() -> Vec<Option<usize>> {
    const P: [i8; 55] = [
        -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15, 20,
        25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47,
        21, 49, 50, 21, 52, 53,
    ];
    P.iter().map(|&p| usize::try_from(p).ok()).collect()
}

/// Which body a motion file poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    SmplX,
    SmplH,
}

impl Body {
    pub fn name(self) -> &'static str {
        match self {
            Self::SmplX => "smplx",
            Self::SmplH => "smplh",
        }
    }

    /// The joints of `poses`, in order.
    pub fn joints(self) -> Vec<&'static str> {
        match self {
            Self::SmplX => SMPLX_JOINTS.to_vec(),
            Self::SmplH => smplh_joints(),
        }
    }

    /// Each joint's parent, in the order of [`Body::joints`].
    pub fn parents(self) -> Vec<Option<usize>> {
        let all = smplx_parents();
        let names = self.joints();
        let index = |n: &str| names.iter().position(|m| *m == n);
        names
            .iter()
            .map(|n| {
                let i = SMPLX_JOINTS
                    .iter()
                    .position(|m| m == n)
                    .expect("an SMPL-X joint");
                all[i].and_then(|p| index(SMPLX_JOINTS[p]))
            })
            .collect()
    }
}

/// One SMPL-X or SMPL-H motion file.
#[derive(Debug, Clone, PartialEq)]
pub struct SmplMotion {
    pub body: Body,
    /// Frames per second of the file.
    pub fps: f64,
    pub frames: usize,
    /// Axis-angle of every joint (rad), `[frame][joint][axis]` flat.
    pub poses: Vec<f64>,
    /// Root translation per frame, m, `[frame][axis]` flat.
    pub trans: Vec<f64>,
    /// Shape coefficients (`betas`).
    pub betas: Vec<f64>,
    /// The archive as read, with every key, for writing back.
    pub npz: Npz,
}

/// Seamless Interaction's SMPL-H (the GENEA 2026 challenge's data, as
/// `facebookresearch/seamless_interaction` loads a take into one npz): the
/// pose in parts, each `(frames, values)`, in `poses` order.
pub const SEAMLESS_POSE: [(&str, usize); 4] = [
    ("smplh:global_orient", 3),
    ("smplh:body_pose", 63),
    ("smplh:left_hand_pose", 45),
    ("smplh:right_hand_pose", 45),
];
/// Its root translation key, m.
pub const SEAMLESS_TRANSLATION: &str = "smplh:translation";
/// Its frame rate: the dataset's README gives SMPL-H at 30 Hz; the files
/// carry no rate key.
pub const SEAMLESS_FPS: f64 = 30.0;

/// Whether `npz` holds Seamless Interaction's SMPL-H parts rather than `poses`.
pub fn is_seamless(npz: &Npz) -> bool {
    npz.get("poses").is_none() && npz.get(SEAMLESS_POSE[1].0).is_some()
}

/// Keys that never hold one row per frame, whatever their shape (a fitter's
/// `betas` of shape (1, 10) in a one-frame take, AMASS's scalars).
pub const NOT_PER_FRAME: [&str; 8] = [
    "betas",
    "gender",
    "model",
    "mocap_frame_rate",
    "mocap_framerate",
    "mocap_time_length",
    "surface_model_type",
    "num_betas",
];

/// Whether `key`'s array `a` holds one row per frame of a take of `frames`
/// frames: not one of [`NOT_PER_FRAME`], and 2-D or more with `frames` rows
/// (BEAT2's `expressions`; its 1-D `betas` is not, even with 300 values in a
/// 300-frame take), or in the Seamless form any key of `frames` rows (its
/// 1-D `smplh:is_valid`).
pub fn per_frame(seamless: bool, key: &str, a: &NpyArray, frames: usize) -> bool {
    !NOT_PER_FRAME.contains(&key)
        && a.shape.first() == Some(&frames)
        && (a.shape.len() >= 2 || seamless)
}

/// The Seamless form's per-frame validity flags.
pub const SEAMLESS_VALID: &str = "smplh:is_valid";

/// Which frames of `m` are valid: the Seamless form's [`SEAMLESS_VALID`]
/// (nonzero: valid); None when the take has no such key (every frame is).
pub fn valid_frames(m: &SmplMotion) -> Option<Vec<bool>> {
    let a = m.npz.get(SEAMLESS_VALID)?;
    if a.shape != [m.frames] {
        return None;
    }
    match &a.data {
        NpyData::Bool(v) => Some(v.clone()),
        _ => a.to_f64().map(|v| v.iter().map(|&x| x != 0.0).collect()),
    }
}

/// The frames a take's means are taken over: the valid ones
/// ([`valid_frames`]), every frame when none is marked or none is valid.
pub fn averaged_frames(m: &SmplMotion) -> Vec<usize> {
    let valid = valid_frames(m).unwrap_or_default();
    let used: Vec<usize> = (0..m.frames)
        .filter(|&f| valid.get(f).copied().unwrap_or(true))
        .collect();
    if used.is_empty() {
        (0..m.frames).collect()
    } else {
        used
    }
}

/// The Seamless form's `poses` (`frames x 156`) and `trans`, from its parts,
/// each `(frames, values)` or `(frames, joints, 3)`.
fn seamless_parts(npz: &Npz) -> Result<(usize, Vec<f64>, Vec<f64>), InputError> {
    let key = SEAMLESS_POSE[1].0;
    let frames = match npz.require(key)?.shape[..] {
        [f, ..] => f,
        [] => return Err(InputError::at(key, "a scalar: expected one row per frame")),
    };
    let mut parts = Vec::new();
    for (key, width) in SEAMLESS_POSE
        .iter()
        .copied()
        .chain([(SEAMLESS_TRANSLATION, 3)])
    {
        let a = npz.require(key)?;
        let fits = a.shape == [frames, width] || a.shape == [frames, width / 3, 3];
        if !fits {
            return Err(InputError::at(
                key,
                format!(
                    "shape {:?}: expected ({frames}, {width}) or ({frames}, {}, 3)",
                    a.shape,
                    width / 3
                ),
            ));
        }
        parts.push(numbers(a, key)?);
    }
    if let Some(v) = npz.get(SEAMLESS_VALID)
        && v.shape != [frames]
    {
        return Err(InputError::at(
            SEAMLESS_VALID,
            format!(
                "shape {:?}: expected ({frames},), one flag per frame",
                v.shape
            ),
        ));
    }
    let trans = parts.pop().expect("translation");
    let mut poses = Vec::with_capacity(frames * 156);
    for f in 0..frames {
        for (p, (_, width)) in parts.iter().zip(SEAMLESS_POSE) {
            poses.extend_from_slice(&p[f * width..(f + 1) * width]);
        }
    }
    Ok((frames, poses, trans))
}

/// The motion of an `.npz` (keys above, or the Seamless form's). Errors
/// name the key and, for a bad value, the frame; the caller adds the file.
pub fn parse_motion(npz: Npz) -> Result<SmplMotion, InputError> {
    if is_seamless(&npz) {
        let (frames, poses, trans) = seamless_parts(&npz)?;
        if frames == 0 {
            return Err(InputError::at(SEAMLESS_POSE[1].0, "no frames"));
        }
        return Ok(SmplMotion {
            body: Body::SmplH,
            fps: SEAMLESS_FPS,
            frames,
            poses,
            trans,
            betas: Vec::new(),
            npz,
        });
    }
    let poses = npz.require("poses")?;
    let (frames, width) = match poses.shape[..] {
        [0, _] => return Err(InputError::at("poses", "no frames")),
        [f, w] => (f, w),
        _ => {
            return Err(InputError::at(
                "poses",
                format!("shape {:?}: expected (frames, joints x 3)", poses.shape),
            ));
        }
    };
    let body = match width {
        165 => Body::SmplX,
        156 => Body::SmplH,
        w => {
            return Err(InputError::at(
                "poses",
                format!(
                    "{w} values per frame: expected 165 (SMPL-X, 55 joints) or 156 (SMPL-H, 52)"
                ),
            ));
        }
    };
    let values = numbers(poses, "poses")?;
    let trans = npz.require("trans")?;
    if trans.shape != [frames, 3] {
        return Err(InputError::at(
            "trans",
            format!(
                "shape {:?}: expected ({frames}, 3), one row per pose",
                trans.shape
            ),
        ));
    }
    let trans_values = numbers(trans, "trans")?;
    let betas = match npz.get("betas") {
        Some(b) => numbers(b, "betas")?,
        None => Vec::new(),
    };
    let rate = ["mocap_frame_rate", "mocap_framerate"]
        .iter()
        .find_map(|k| npz.get(k).map(|a| (*k, a)));
    let (key, rate) = rate.ok_or_else(|| {
        InputError::at(
            "mocap_frame_rate",
            "missing frame rate (mocap_frame_rate or mocap_framerate)",
        )
    })?;
    let fps = match numbers(rate, key)?[..] {
        [f] if f > 0.0 => f,
        _ => {
            return Err(InputError::at(key, "expected one positive frame rate"));
        }
    };
    Ok(SmplMotion {
        body,
        fps,
        frames,
        poses: values,
        trans: trans_values,
        betas,
        npz,
    })
}

/// The finite numbers of `a`, or an error naming `key` and the value's row.
pub fn numbers(a: &NpyArray, key: &str) -> Result<Vec<f64>, InputError> {
    let v = a.to_f64().ok_or_else(|| {
        InputError::at(
            key,
            format!(
                "`{}` values are not read as numbers (little-endian floats and integers in C \
                     order are)",
                a.descr()
            ),
        )
    })?;
    let row = a
        .shape
        .get(1..)
        .map_or(1, |s| s.iter().product::<usize>().max(1));
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(InputError::at(
            format!("{key}[{}]", i / row),
            format!("value {} is not finite", v[i]),
        ));
    }
    Ok(v)
}

/// A body model (the smplx package's npz form): what forward kinematics
/// needs of it.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    pub vertices: usize,
    pub joints: usize,
    /// Rest-pose vertices, `[vertex][axis]`, m.
    pub v_template: Vec<f64>,
    /// Shape (and, in SMPL-X 2020, expression) directions,
    /// `[vertex][axis][component]`.
    pub shapedirs: Vec<f64>,
    pub components: usize,
    /// Joint regressor, `[joint][vertex]`.
    pub j_regressor: Vec<f64>,
    /// `kintree_table[0]`: each joint's parent, the root's None.
    pub parents: Vec<Option<usize>>,
}

/// The body model of an `.npz` with `v_template` (V, 3), `shapedirs` (V, 3,
/// K), `J_regressor` (J, V) and `kintree_table` (2, J).
pub fn parse_body_model(npz: &Npz) -> Result<BodyModel, InputError> {
    let v = npz.require("v_template")?;
    let vertices = match v.shape[..] {
        [n, 3] if n > 0 => n,
        _ => return Err(shape_error("v_template", &v.shape, "(vertices, 3)")),
    };
    let s = npz.require("shapedirs")?;
    let components = match s.shape[..] {
        [n, 3, k] if n == vertices => k,
        _ => {
            return Err(shape_error(
                "shapedirs",
                &s.shape,
                "(vertices, 3, components)",
            ));
        }
    };
    let j = npz.require("J_regressor")?;
    let joints = match j.shape[..] {
        [n, m] if m == vertices && n > 0 => n,
        _ => return Err(shape_error("J_regressor", &j.shape, "(joints, vertices)")),
    };
    let k = npz.require("kintree_table")?;
    if k.shape != [2, joints] {
        return Err(shape_error("kintree_table", &k.shape, "(2, joints)"));
    }
    let tree = numbers(k, "kintree_table")?;
    let parents: Vec<Option<usize>> = tree[..joints]
        .iter()
        .map(|&p| (p >= 0.0 && (p as usize) < joints).then_some(p as usize))
        .collect();
    if parents[0].is_some()
        || parents
            .iter()
            .enumerate()
            .skip(1)
            .any(|(i, p)| p.is_none_or(|p| p >= i))
    {
        return Err(InputError::at(
            "kintree_table",
            "expected the root first and every other joint after its parent",
        ));
    }
    Ok(BodyModel {
        vertices,
        joints,
        v_template: numbers(v, "v_template")?,
        shapedirs: numbers(s, "shapedirs")?,
        components,
        j_regressor: numbers(j, "J_regressor")?,
        parents,
    })
}

fn shape_error(key: &str, shape: &[usize], want: &str) -> InputError {
    InputError::at(key, format!("shape {shape:?}: expected {want}"))
}

#[cfg(test)]
mod tests;
