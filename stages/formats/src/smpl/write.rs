//! Writing SMPL motion back as `.npz`: in the keys, shapes and dtypes of a
//! reference take of the same body (its other keys kept), or in the body's
//! usual keys; and a take's mean as a one-frame take, the pose that a
//! render holds the joints a model does not drive in.
//!
//! Owns [`motion_npz`] and [`mean_take`]. Must not touch rotations' math
//! (the mean pose is the caller's, from `gesture_motion::smpl::grid`).

use super::{
    Body, SEAMLESS_FPS, SEAMLESS_POSE, SEAMLESS_TRANSLATION, SEAMLESS_VALID, SmplMotion,
    averaged_frames, is_seamless, per_frame,
};
use crate::npz::{NpyArray, NpyData, Npz};
use gesture_core::error::InputError;

/// AMASS SMPL-X (stage II) and SMPL-H files repeat parts of `poses` under
/// their own keys: (key, first joint, joints) in `poses` order, for SMPL-X
/// and for SMPL-H. [`motion_npz`] rewrites those a reference holds, so that
/// a reader of `pose_body` sees the same motion as one of `poses`.
/// (first joint, joints) of a part of `poses`.
type Span = (usize, usize);

const POSE_ALIASES: [(&str, Span, Span); 5] = [
    ("root_orient", (0, 1), (0, 1)),
    ("pose_body", (1, 21), (1, 21)),
    ("pose_hand", (25, 30), (22, 30)),
    ("pose_jaw", (22, 1), (0, 0)),
    ("pose_eye", (23, 2), (0, 0)),
];

/// The archive of `frames` poses (`frames x joints x 3`, rad) and `trans`
/// (m) at `fps`: `reference`'s keys and dtypes (its frame-rate key set to
/// `fps`, `mocap_time_length` to the new length, its pose aliases rewritten,
/// its other per-frame keys cut or held at their last frame to `frames`; in
/// the Seamless form the pose parts in their own shapes and every frame
/// valid), or the body's usual keys (BEAT2's for SMPL-X, AMASS's for SMPL-H).
/// The Seamless form carries no rate, so it is written at 30 Hz only.
pub fn motion_npz(
    reference: Option<&SmplMotion>,
    body: Body,
    frames: usize,
    fps: f64,
    poses: Vec<f64>,
    trans: Vec<f64>,
) -> Result<Npz, InputError> {
    let width = poses.len() / frames.max(1);
    let like = |old: Option<&NpyArray>, shape: Vec<usize>, v: Vec<f64>| NpyArray {
        shape,
        data: match old.map(|a| &a.data) {
            Some(NpyData::F32(_)) => NpyData::F32(v.iter().map(|&x| x as f32).collect()),
            _ => NpyData::F64(v),
        },
    };
    // The old array's shape with `frames` rows, when its values per row are `w`.
    let shaped = |old: Option<&NpyArray>, w: usize| match old {
        Some(a) if a.shape.len() >= 2 && a.shape[1..].iter().product::<usize>() == w => {
            let mut s = a.shape.clone();
            s[0] = frames;
            s
        }
        _ => vec![frames, w],
    };
    let Some(r) = reference else {
        let mut n = Npz::default();
        n.set("poses", like(None, vec![frames, width], poses));
        n.set("trans", like(None, vec![frames, 3], trans));
        match body {
            Body::SmplX => n.set(
                "mocap_frame_rate",
                NpyArray {
                    shape: vec![],
                    data: NpyData::I32(vec![fps.round() as i32]),
                },
            ),
            Body::SmplH => n.set("mocap_framerate", like(None, vec![], vec![fps])),
        }
        return Ok(n);
    };
    let seamless = is_seamless(&r.npz);
    if seamless && (fps - SEAMLESS_FPS).abs() > 1e-9 {
        return Err(InputError::new(format!(
            "the Seamless Interaction form carries no frame rate (its files are {SEAMLESS_FPS} \
             Hz): writing it at {fps} Hz would be read back at {SEAMLESS_FPS}"
        )));
    }
    let mut n = r.npz.clone();
    // The new frame rate, in the reference's key and dtype.
    for key in ["mocap_frame_rate", "mocap_framerate"] {
        if let Some(old) = n.get(key) {
            let data = match old.data {
                NpyData::I32(_) => NpyData::I32(vec![fps.round() as i32]),
                NpyData::I64(_) => NpyData::I64(vec![fps.round() as i64]),
                NpyData::F32(_) => NpyData::F32(vec![fps as f32]),
                _ => NpyData::F64(vec![fps]),
            };
            let shape = old.shape.clone();
            n.set(key, NpyArray { shape, data });
        }
    }
    if let Some(old) = n.get("mocap_time_length").filter(|a| a.len() == 1) {
        let shape = old.shape.clone();
        let seconds = frames as f64 / fps;
        n.set(
            "mocap_time_length",
            like(Some(old).cloned().as_ref(), shape, vec![seconds]),
        );
    }
    let part = |first: usize, joints: usize| -> Vec<f64> {
        (0..frames)
            .flat_map(|f| poses[f * width + first * 3..f * width + (first + joints) * 3].to_vec())
            .collect()
    };
    let mut written: Vec<&str> = Vec::new();
    if seamless {
        // The Seamless form's parts, each in its own dtype and shape.
        let mut first = 0;
        for (key, w) in SEAMLESS_POSE {
            let old = n.get(key).cloned();
            let shape = shaped(old.as_ref(), w);
            n.set(key, like(old.as_ref(), shape, part(first, w / 3)));
            first += w / 3;
            written.push(key);
        }
        let old = n.get(SEAMLESS_TRANSLATION).cloned();
        let shape = shaped(old.as_ref(), 3);
        n.set(SEAMLESS_TRANSLATION, like(old.as_ref(), shape, trans));
        written.push(SEAMLESS_TRANSLATION);
        // Every written frame is a pose: valid, in the flags' own dtype.
        if let Some(old) = n.get(SEAMLESS_VALID).cloned() {
            let data = match old.data {
                NpyData::Bool(_) => NpyData::Bool(vec![true; frames]),
                NpyData::U8(_) => NpyData::U8(vec![1; frames]),
                _ => like(Some(&old), vec![frames], vec![1.0; frames]).data,
            };
            n.set(
                SEAMLESS_VALID,
                NpyArray {
                    shape: vec![frames],
                    data,
                },
            );
            written.push(SEAMLESS_VALID);
        }
    } else {
        let old_poses = n.get("poses").cloned();
        let old_trans = n.get("trans").cloned();
        for (key, x, h) in POSE_ALIASES {
            let (first, joints) = if body == Body::SmplX { x } else { h };
            let old = n.get(key).cloned();
            if joints > 0
                && old
                    .as_ref()
                    .is_some_and(|a| a.shape.first() == Some(&r.frames))
            {
                let shape = shaped(old.as_ref(), joints * 3);
                n.set(key, like(old.as_ref(), shape, part(first, joints)));
                written.push(key);
            }
        }
        n.set(
            "poses",
            like(old_poses.as_ref(), vec![frames, width], poses),
        );
        n.set("trans", like(old_trans.as_ref(), vec![frames, 3], trans));
        written.extend(["poses", "trans"]);
    }
    // The reference's other per-frame keys (expressions, ..., see
    // [`per_frame`]) cut, or held at their last row, to the new length;
    // keys such as betas are not per frame and stay as they are.
    if r.frames > 0 {
        let rows: Vec<usize> = (0..frames).map(|f| f.min(r.frames - 1)).collect();
        for (key, a) in n.arrays.iter_mut() {
            if written.contains(&key.as_str()) || !per_frame(seamless, key, a, r.frames) {
                continue;
            }
            if let Some(picked) = take_rows(a, &rows) {
                *a = picked;
            }
        }
    }
    Ok(n)
}

/// The rows `rows` of `a` (its first axis), in its own dtype; None for a raw
/// member, which is left as it is.
fn take_rows(a: &NpyArray, rows: &[usize]) -> Option<NpyArray> {
    let width: usize = a.shape[1..].iter().product();
    fn pick<T: Clone>(v: &[T], width: usize, rows: &[usize]) -> Vec<T> {
        rows.iter()
            .flat_map(|&r| v[r * width..(r + 1) * width].iter().cloned())
            .collect()
    }
    let data = match &a.data {
        NpyData::F32(v) => NpyData::F32(pick(v, width, rows)),
        NpyData::F64(v) => NpyData::F64(pick(v, width, rows)),
        NpyData::I32(v) => NpyData::I32(pick(v, width, rows)),
        NpyData::I64(v) => NpyData::I64(pick(v, width, rows)),
        NpyData::U8(v) => NpyData::U8(pick(v, width, rows)),
        NpyData::Bool(v) => NpyData::Bool(pick(v, width, rows)),
        NpyData::Int { values, descr } => NpyData::Int {
            values: pick(values, width, rows),
            descr: descr.clone(),
        },
        NpyData::Str {
            values,
            width: w,
            unicode,
        } => NpyData::Str {
            values: pick(values, width, rows),
            width: *w,
            unicode: *unicode,
        },
        NpyData::Raw { .. } => return None,
    };
    let mut shape = a.shape.clone();
    shape[0] = rows.len();
    Some(NpyArray { shape, data })
}

/// `m` as a one-frame take: `pose` (`joints x 3`, e.g. the mean pose), the
/// mean `trans`, and of every other per-frame key ([`per_frame`]) the mean
/// row when it holds floats, else its first valid row; the other keys as
/// they are. Means are over the valid frames ([`valid_frames`]), all of
/// them when none is.
pub fn mean_take(m: &SmplMotion, pose: Vec<f64>) -> Result<SmplMotion, InputError> {
    let used = averaged_frames(m);
    let n = used.len().max(1) as f64;
    let trans: Vec<f64> = (0..3)
        .map(|a| used.iter().map(|&f| m.trans[f * 3 + a]).sum::<f64>() / n)
        .collect();
    let mut npz = m.npz.clone();
    let seamless = is_seamless(&npz);
    for (key, a) in npz.arrays.iter_mut() {
        if m.frames == 0 || !per_frame(seamless, key, a, m.frames) {
            continue;
        }
        let width: usize = a.shape[1..].iter().product();
        let mean = |v: &[f64]| -> Vec<f64> {
            (0..width)
                .map(|c| used.iter().map(|&f| v[f * width + c]).sum::<f64>() / n)
                .collect()
        };
        let data = match &a.data {
            NpyData::F32(v) => {
                let v: Vec<f64> = v.iter().map(|&x| f64::from(x)).collect();
                Some(NpyData::F32(mean(&v).iter().map(|&x| x as f32).collect()))
            }
            NpyData::F64(v) => Some(NpyData::F64(mean(v))),
            _ => None,
        };
        match data {
            Some(data) => {
                a.data = data;
                a.shape[0] = 1;
            }
            None => {
                if let Some(first) = take_rows(a, &used[..1.min(used.len())]) {
                    *a = first;
                }
            }
        }
    }
    // The reduced keys now have one row: a one-frame reference.
    let npz = motion_npz(
        Some(&SmplMotion {
            npz,
            frames: 1,
            ..m.clone()
        }),
        m.body,
        1,
        m.fps,
        pose.clone(),
        trans.clone(),
    )?;
    Ok(SmplMotion {
        body: m.body,
        fps: m.fps,
        frames: 1,
        poses: pose,
        trans,
        betas: m.betas.clone(),
        npz,
    })
}
