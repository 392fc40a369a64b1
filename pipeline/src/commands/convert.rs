//! `gesture convert`: SMPL-X / SMPL-H motion (`.npz`) to BVH on the body's
//! own skeleton, so that it opens in Blender or any BVH viewer without an
//! add-on, and BVH back to `.npz` where the joint names are the body's.
//!
//! npz -> BVH needs the body's rest joints, from the body model the user
//! points to (`--body-model`, the smplx package's npz form; licence-gated,
//! never shipped here), shaped by the take's `betas`. BVH -> npz keeps the
//! keys, dtypes and frame rate of `--like` (a motion file of the same body)
//! and replaces `poses` and `trans`; without it, it writes `poses`, `trans`
//! and the frame rate key of the body's usual source (BEAT2's
//! `mocap_frame_rate` for SMPL-X, AMASS's `mocap_framerate` for SMPL-H).

use std::path::Path;

use gesture_formats::bvh;
use gesture_formats::npz::{self, NpyArray, NpyData, Npz};
use gesture_formats::smpl::{self, Body, BodyModel, SmplMotion};
use gesture_motion::smpl as geometry;

use crate::commands::tools::{input_error, read_bvh};
use crate::engine::fsutil::write_atomic;
use crate::error::PipelineError;

fn read_npz(path: &Path) -> Result<Npz, PipelineError> {
    let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
    npz::read(&bytes).map_err(|e| input_error(path, e))
}

fn read_motion(path: &Path) -> Result<SmplMotion, PipelineError> {
    smpl::parse_motion(read_npz(path)?).map_err(|e| input_error(path, e))
}

fn read_body_model(path: &Path, body: Body) -> Result<BodyModel, PipelineError> {
    let model = smpl::parse_body_model(&read_npz(path)?).map_err(|e| input_error(path, e))?;
    let want = body.joints().len();
    if model.joints != want || model.parents != body.parents() {
        return Err(PipelineError::Other(format!(
            "{}: a body model of {} joints, not the {} model the motion needs ({want} joints in \
             the smplx package's tree)",
            path.display(),
            model.joints,
            body.name()
        )));
    }
    Ok(model)
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Convert `input` to `output` by their extensions (`.npz` <-> `.bvh`).
pub fn convert(
    input: &Path,
    output: &Path,
    body_model: Option<&Path>,
    like: Option<&Path>,
) -> Result<String, PipelineError> {
    match (extension(input).as_str(), extension(output).as_str()) {
        ("npz", "bvh") => {
            let motion = read_motion(input)?;
            let model_path = body_model.ok_or_else(|| {
                PipelineError::Other(format!(
                    "{}: an .npz -> .bvh conversion needs the body's rest joints: pass \
                     --body-model with the smplx package's {} body model (.npz with v_template, \
                     shapedirs, J_regressor, kintree_table; licence-gated, not shipped)",
                    input.display(),
                    motion.body.name()
                ))
            })?;
            let model = read_body_model(model_path, motion.body)?;
            let rest = geometry::rest_joints(&model, &motion.betas);
            let b = geometry::to_bvh(&motion, &rest);
            write_atomic(output, bvh::write(&b).as_bytes())?;
            Ok(format!(
                "{} ({}, {} frames at {} fps) -> {}: {} joints",
                input.display(),
                motion.body.name(),
                motion.frames,
                motion.fps,
                output.display(),
                b.joints.len()
            ))
        }
        ("bvh", "npz") => {
            let b = read_bvh(input)?;
            let reference = like.map(read_motion).transpose()?;
            let body = match &reference {
                Some(r) => r.body,
                None if b.joint_index("jaw").is_some() => Body::SmplX,
                None => Body::SmplH,
            };
            let names = body.joints();
            let (poses, trans) = geometry::from_bvh(&b, &names).ok_or_else(|| {
                PipelineError::Other(format!(
                    "{}: no joint has an {} name (pelvis, spine1, ...): nothing to convert",
                    input.display(),
                    body.name()
                ))
            })?;
            let frames = b.num_frames();
            let out = to_npz(reference, body, frames, b.fps(), poses, trans);
            let bytes = npz::write(&out).map_err(|e| input_error(output, e))?;
            write_atomic(output, &bytes)?;
            let found = names.iter().filter(|n| b.joint_index(n).is_some()).count();
            Ok(format!(
                "{} ({frames} frames at {} fps) -> {}: {} ({found} of {} joints from the BVH, the \
                 rest at rest)",
                input.display(),
                b.fps(),
                output.display(),
                body.name(),
                names.len()
            ))
        }
        (i, o) => Err(PipelineError::Other(format!(
            "gesture convert reads .npz and writes .bvh, or reads .bvh and writes .npz; got \
             '.{i}' -> '.{o}'"
        ))),
    }
}

/// The archive to write: `reference`'s keys and dtypes (its other per-frame
/// keys cut or held at their last frame to `frames`), or the body's usual
/// keys.
fn to_npz(
    reference: Option<SmplMotion>,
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
    let mut n = r.npz;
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
    let old_poses = n.get("poses").cloned();
    let old_trans = n.get("trans").cloned();
    n.set(
        "poses",
        like(old_poses.as_ref(), vec![frames, width], poses),
    );
    n.set("trans", like(old_trans.as_ref(), vec![frames, 3], trans));
    // The reference's other per-frame keys (2-D or more, one row per frame:
    // expressions, ...) cut, or held at their last row, to the BVH's length;
    // 1-D keys such as betas are not per frame and stay as they are.
    if r.frames > 0 {
        let rows: Vec<usize> = (0..frames).map(|f| f.min(r.frames - 1)).collect();
        for (key, a) in n.arrays.iter_mut() {
            let per_frame = a.shape.len() >= 2 && a.shape[0] == r.frames;
            if key == "poses" || key == "trans" || !per_frame {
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
