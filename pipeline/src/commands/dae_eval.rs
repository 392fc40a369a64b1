//! `gesture dae-eval`: how well a DAE reconstructs the built motion of one
//! split (R^2 of the exp-map values, geodesic angle error per joint).

use std::path::Path;

use gesture_nn::dae::eval::{Reconstruction, reconstruction};
use gesture_stages::tables::motion_table;

use crate::engine::fit::Artifact;
use crate::engine::manifest::Manifest;
use crate::engine::parquet_io;
use crate::error::PipelineError;
use crate::stages::StageRef;
use crate::stages::ingest::Ingest;
use crate::stages::motion::Motion;
use crate::stages::plan::SPLIT_LABEL;
use gesture_nn::dae::model::DaeModel;

/// One split's reconstruction, with the joints it is reported by.
pub struct Report {
    pub split: String,
    pub recordings: Vec<String>,
    pub joints: Vec<String>,
    pub result: Reconstruction,
}

/// Evaluate the DAE in `model_dir` on the `split` recordings of `build`.
pub fn evaluate(build: &Path, model_dir: &Path, split: &str) -> Result<Report, PipelineError> {
    let model = DaeModel::load(model_dir)
        .map_err(|e| PipelineError::Other(format!("loading the DAE: {e}")))?;
    let load = |stage: StageRef| {
        Manifest::load(&stage.manifest_in(build))?.ok_or_else(|| {
            PipelineError::Other(format!(
                "{} has no {} stage; run `gesture run --until {}` first",
                build.display(),
                stage.name,
                stage.name
            ))
        })
    };
    let motion_stage = StageRef::of::<Motion>();
    let ingest = load(StageRef::of::<Ingest>())?;
    let motion = load(motion_stage)?;
    let (mut truth, mut recordings) = (Vec::new(), Vec::new());
    for (id, e) in &motion.shards {
        let in_split = ingest
            .shards
            .get(id)
            .and_then(|r| r.labels.get(SPLIT_LABEL))
            .is_some_and(|s| s == split);
        let Some(file) = e.file.as_ref().filter(|_| in_split) else {
            continue;
        };
        let path = build
            .join(motion_stage.name)
            .join(motion_stage.output.name())
            .join(file);
        let batch = parquet_io::read(&path)?;
        let (rows, _) = motion_table::expmap_rows(&batch)
            .map_err(|e| PipelineError::Other(format!("{}: {e}", path.display())))?;
        truth.extend(rows.into_iter().map(|v| v as f32));
        recordings.push(id.clone());
    }
    if truth.is_empty() {
        return Err(PipelineError::Other(format!(
            "no motion of split '{split}' in {}",
            build.display()
        )));
    }
    let decoded = model
        .reconstruct(&truth)
        .map_err(|e| PipelineError::Other(format!("reconstructing: {e}")))?;
    Ok(Report {
        split: split.to_string(),
        recordings,
        joints: model.joints.clone(),
        result: reconstruction(&truth, &decoded, model.config.input),
    })
}

impl Report {
    pub fn to_text(&self) -> String {
        let r = &self.result;
        let mut out = format!(
            "split {} ({} recordings, {} frames)\nR^2 (pooled over the {} exp-map values): {:.4}\nR^2 (mean over dimensions): {:.4}\nmean geodesic error: {:.4} rad ({:.2} deg)\n\njoint            error (rad)   (deg)\n",
            self.split,
            self.recordings.len(),
            r.frames,
            self.joints.len() * 3,
            r.r2,
            r.r2_mean_dim,
            r.mean_error_rad,
            r.mean_error_rad.to_degrees()
        );
        for (j, e) in self.joints.iter().zip(&r.joint_error_rad) {
            out.push_str(&format!("{j:<16} {e:>11.4} {:>7.2}\n", e.to_degrees()));
        }
        out
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&serde_json::json!({
            "split": self.split,
            "recordings": self.recordings,
            "joints": self.joints,
            "frames": self.result.frames,
            "r2": self.result.r2,
            "r2_mean_dim": self.result.r2_mean_dim,
            "mean_error_rad": self.result.mean_error_rad,
            "joint_error_rad": self.result.joint_error_rad,
        }))
        .expect("report serialises")
    }
}
