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
use gesture_formats::npz::{self, Npz};
use gesture_formats::smpl::{self, Body, BodyModel, SmplMotion};
use gesture_motion::smpl as geometry;
use gesture_motion::source::check_body_model;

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

/// A body model file (the smplx package's npz form).
pub fn load_body_model(path: &Path) -> Result<BodyModel, PipelineError> {
    smpl::parse_body_model(&read_npz(path)?).map_err(|e| input_error(path, e))
}

fn read_body_model(path: &Path, body: Body) -> Result<BodyModel, PipelineError> {
    let model = load_body_model(path)?;
    check_body_model(&model, body).map_err(|e| input_error(path, e))?;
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
            let out = smpl::motion_npz(reference.as_ref(), body, frames, b.fps(), poses, trans)
                .map_err(|e| input_error(output, e))?;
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
