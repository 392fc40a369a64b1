//! Writing SMPL motion back as `.npz`: in the keys, shapes and dtypes of a
//! reference take of the same body (its other keys kept), or in the body's
//! usual keys; and a take's mean as a one-frame take, the pose that a
//! render holds the joints a model does not drive in.
//!
//! Owns [`motion_npz`] and [`mean_take`]. Must not touch rotations' math
//! (the mean pose is the caller's, from `gesture_motion::smpl::grid`).

use super::{Body, SEAMLESS_POSE, SEAMLESS_TRANSLATION, SmplMotion, is_seamless, per_frame};
use crate::npz::{NpyArray, NpyData, Npz};

/// The archive of `frames` poses (`frames x joints x 3`, rad) and `trans`
/// (m) at `fps`: `reference`'s keys and dtypes (its frame-rate key set to
/// `fps`, its other per-frame keys cut or held at their last frame to
/// `frames`), or the body's usual keys (BEAT2's for SMPL-X, AMASS's for
/// SMPL-H).
pub fn motion_npz(
    reference: Option<&SmplMotion>,
    body: Body,
    frames: usize,
    fps: f64,
    poses: Vec<f64>,
    trans: Vec<f64>,
) -> Npz {
    let width = poses.len() / frames.max(1);
    let like = |old: Option<&NpyArray>, shape: Vec<usize>, v: Vec<f64>| NpyArray {
        shape,
        data: match old.map(|a| &a.data) {
            Some(NpyData::F32(_)) => NpyData::F32(v.iter().map(|&x| x as f32).collect()),
            _ => NpyData::F64(v),
        },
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
        return n;
    };
    let mut n = r.npz.clone();
    // The BVH's frame rate, in the reference's key and dtype.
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
    let seamless = is_seamless(&r.npz);
    let written: Vec<&str> = if seamless {
        // The Seamless form's parts, each in its own dtype.
        let mut offset = 0;
        for (key, w) in SEAMLESS_POSE {
            let part: Vec<f64> = (0..frames)
                .flat_map(|f| poses[f * width + offset..f * width + offset + w].to_vec())
                .collect();
            let old = n.get(key).cloned();
            n.set(key, like(old.as_ref(), vec![frames, w], part));
            offset += w;
        }
        let old = n.get(SEAMLESS_TRANSLATION).cloned();
        n.set(
            SEAMLESS_TRANSLATION,
            like(old.as_ref(), vec![frames, 3], trans),
        );
        SEAMLESS_POSE
            .iter()
            .map(|p| p.0)
            .chain([SEAMLESS_TRANSLATION])
            .collect()
    } else {
        let old_poses = n.get("poses").cloned();
        let old_trans = n.get("trans").cloned();
        n.set(
            "poses",
            like(old_poses.as_ref(), vec![frames, width], poses),
        );
        n.set("trans", like(old_trans.as_ref(), vec![frames, 3], trans));
        vec!["poses", "trans"]
    };
    // The reference's other per-frame keys (expressions, ..., see
    // [`per_frame`]) cut, or held at their last row, to the new length;
    // keys such as betas are not per frame and stay as they are.
    if r.frames > 0 {
        let rows: Vec<usize> = (0..frames).map(|f| f.min(r.frames - 1)).collect();
        for (key, a) in n.arrays.iter_mut() {
            if written.contains(&key.as_str()) || !per_frame(seamless, a, r.frames) {
                continue;
            }
            if let Some(picked) = take_rows(a, &rows) {
                *a = picked;
            }
        }
    }
    n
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
/// mean `trans`, and of every other per-frame key (2-D or more, one row per
/// frame) the mean row when it holds floats, else its first row; the other
/// keys as they are.
pub fn mean_take(m: &SmplMotion, pose: Vec<f64>) -> SmplMotion {
    let n = m.frames.max(1) as f64;
    let trans: Vec<f64> = (0..3)
        .map(|a| (0..m.frames).map(|f| m.trans[f * 3 + a]).sum::<f64>() / n)
        .collect();
    let mut npz = m.npz.clone();
    let seamless = is_seamless(&npz);
    for (_, a) in npz.arrays.iter_mut() {
        if m.frames == 0 || !per_frame(seamless, a, m.frames) {
            continue;
        }
        let width: usize = a.shape[1..].iter().product();
        let mean = |v: &[f64]| -> Vec<f64> {
            (0..width)
                .map(|c| (0..m.frames).map(|f| v[f * width + c]).sum::<f64>() / n)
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
                if let Some(first) = take_rows(a, &[0]) {
                    *a = first;
                }
            }
        }
    }
    let npz = motion_npz(
        Some(&SmplMotion { npz, ..m.clone() }),
        m.body,
        1,
        m.fps,
        pose.clone(),
        trans.clone(),
    );
    SmplMotion {
        body: m.body,
        fps: m.fps,
        frames: 1,
        poses: pose,
        trans,
        betas: m.betas.clone(),
        npz,
    }
}
