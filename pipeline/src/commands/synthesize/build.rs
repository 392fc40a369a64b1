//! Reading a trained build for synthesis: the params each stage ran with
//! (its manifest), artifact folders and corpus-wide tables, each missing
//! piece an error naming the file and the `gesture run` that makes it.

use std::path::{Path, PathBuf};

use gesture_core::InputError;
use serde::de::DeserializeOwned;

use crate::error::PipelineError;
use crate::stages::{StageDef, StageRef};

pub(super) fn other(m: impl Into<String>) -> PipelineError {
    PipelineError::Other(m.into())
}

/// How to make what is missing from `build`.
fn make_hint(build: &Path, stage: &str) -> String {
    format!(
        "run `gesture run --until {stage} --build {}` (with the --data and --config it was built from) first",
        build.display()
    )
}

/// The error for `path`, which stage `stage` of `build` should have written.
pub(super) fn missing(build: &Path, stage: &str, what: &str, path: &Path) -> PipelineError {
    other(format!(
        "{}: the build has no {what} ({} missing); {}",
        build.display(),
        path.display(),
        make_hint(build, stage)
    ))
}

/// The params stage `stage` of `build` ran with, as its manifest stores them.
pub(super) fn built_params_json(
    build: &Path,
    stage: StageRef,
) -> Result<serde_json::Value, PipelineError> {
    let path = stage.manifest_in(build);
    let text = std::fs::read(&path)
        .map_err(|_| missing(build, stage.name, &format!("{} stage", stage.name), &path))?;
    let mut manifest: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| PipelineError::Manifest {
            path: path.clone(),
            message: e.to_string(),
        })?;
    Ok(manifest["params"].take())
}

/// The params stage `S` of `build` ran with, from its manifest.
pub(super) fn built_params<S: StageDef>(build: &Path) -> Result<S::Params, PipelineError>
where
    S::Params: DeserializeOwned,
{
    let stage = StageRef::of::<S>();
    serde_json::from_value(built_params_json(build, stage)?).map_err(|e| PipelineError::Manifest {
        path: stage.manifest_in(build),
        message: format!("params: {e} (built by another version of gesture?)"),
    })
}

/// Where stage `stage` of `build` keeps its output (artifact or table folder).
pub(super) fn output_dir(build: &Path, stage: StageRef) -> PathBuf {
    build.join(stage.name).join(stage.output.name())
}

/// A stage's artifact folder in `build`, which must exist.
pub(super) fn artifact(build: &Path, stage: StageRef) -> Result<PathBuf, PipelineError> {
    let dir = output_dir(build, stage);
    if !dir.is_dir() {
        return Err(missing(build, stage.name, stage.name, &dir));
    }
    Ok(dir)
}

pub(super) fn in_build(build: &Path, e: InputError) -> PipelineError {
    other(format!("{}: {e}", build.display()))
}
