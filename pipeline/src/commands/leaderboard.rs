//! `gesture evaluate`'s inputs to the GENEA Leaderboard table
//! (`stages::evaluate_report::leaderboard_table`: FD_g, FD_k and var_k of
//! every system against natural motion, on rotations, and L1-div on
//! positions), read from motion files. An `.npz` sequence
//! gives its axis-angles of every joint at the file's rate, as the
//! Leaderboard reads BEAT2 (165 values per SMPL-X frame); a BVH sequence
//! gives the exponential maps of the evaluated joints at the evaluation's
//! rate (the same continuity rule as the motion features). L1-div is on
//! the evaluation's positions in metres (the Leaderboard's smplx unit), so
//! it needs positions (a BVH, or an npz with `--body-model`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_motion::source::SourceMotion;
use rayon::prelude::*;

use crate::commands::tools::input_error;
use crate::error::PipelineError;
pub use crate::stages::evaluate_report::{Rotations, leaderboard_table as table};

/// The rotations of the motion file `path` ([the module's rule](self)).
pub fn rotations(
    path: &Path,
    joints: &[String],
    fps: f64,
) -> Result<(Vec<f64>, usize), PipelineError> {
    let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
    let m = SourceMotion::parse(&path.display().to_string(), &bytes)
        .map_err(|e| PipelineError::Other(e.to_string()))?;
    rotations_of(&m, path, joints, fps)
}

/// The rotations of motion `m`, read from `path` (named in errors).
pub fn rotations_of(
    m: &SourceMotion,
    path: &Path,
    joints: &[String],
    fps: f64,
) -> Result<(Vec<f64>, usize), PipelineError> {
    Ok(match m {
        SourceMotion::Smpl(s) => (s.poses.clone(), s.body.joints().len() * 3),
        SourceMotion::Bvh(_) => {
            let ids = m.select_joints(joints).map_err(|e| input_error(path, e))?;
            let g = m.sample_on_grid(&ids, fps, m.grid_frames(fps));
            (g.expmap, ids.len() * 3)
        }
    })
}

/// Every system's rotations for `stems` from `files` (stem -> path); the
/// files that could not be read go to `problems`.
pub fn load_rotations(
    files: &BTreeMap<String, PathBuf>,
    stems: &[String],
    joints: &[String],
    fps: f64,
    problems: &mut Vec<String>,
) -> Rotations {
    // Parsing dominates: one file per task, collected in stem order.
    type Read = Option<Result<(Vec<f64>, usize), PipelineError>>;
    let read: Vec<(&String, Read)> = stems
        .par_iter()
        .map(|stem| (stem, files.get(stem).map(|p| rotations(p, joints, fps))))
        .collect();
    let mut out = BTreeMap::new();
    for (stem, r) in read {
        match r {
            None => problems.push(format!(
                "leaderboard measures: no {stem}.bvh or .npz in the system's folder"
            )),
            Some(Ok(r)) => {
                out.insert(stem.clone(), r);
            }
            Some(Err(e)) => problems.push(format!("leaderboard measures: {e}")),
        }
    }
    out
}
