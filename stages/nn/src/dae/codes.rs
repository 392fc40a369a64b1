//! The `dae_codes` table: one motion shard through a fitted DAE, each frame's
//! code and how far its reconstruction is from the original.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float32Array, RecordBatch};
use gesture_schemas::DAE_CODES;

use super::eval::joint_angles;
use super::model::DaeModel;
use gesture_core::columns::{float_list, float_list_column};
use gesture_core::error::InputError;
use gesture_core::output::ShardOutput;
use gesture_motion::motion::JOINTS_KEY;

/// File metadata key of the code width.
pub const CODE_WIDTH_KEY: &str = "gesture.code_width";

/// Encode every frame of `motion` (a motion shard) with `model`.
pub fn codes_table(motion: &RecordBatch, model: &DaeModel) -> Result<ShardOutput, InputError> {
    let (expmap, width) = float_list(motion, "expmap", "motion.expmap")?;
    if motion.num_rows() > 0 && width != model.config.input {
        return Err(InputError::at(
            "motion.expmap",
            format!(
                "{width} values per frame, the DAE model was trained on {} ({} joints)",
                model.config.input,
                model.joints.len()
            ),
        ));
    }
    if let Some(i) = expmap.iter().position(|v| !v.is_finite()) {
        return Err(InputError::at(
            format!("motion.expmap row {}", i / width),
            format!("{} is not a finite angle", expmap[i]),
        ));
    }
    let codes = model.encode(&expmap)?;
    let decoded = model.decode(&codes, model.config.code)?;
    let joints = model.joints.len().max(1) as f64;
    let error: Vec<f32> = expmap
        .chunks_exact(width.max(1))
        .zip(decoded.chunks_exact(width.max(1)))
        .map(|(a, b)| (joint_angles(a, b).sum::<f64>() / joints) as f32)
        .collect();
    let mean_error = error.iter().map(|&e| f64::from(e)).sum::<f64>() / error.len().max(1) as f64;
    let schema = DAE_CODES.schema();
    let column = |name: &str| -> Result<ArrayRef, InputError> {
        motion
            .column_by_name(name)
            .cloned()
            .ok_or_else(|| InputError::at(format!("motion.{name}"), "missing column"))
    };
    let columns: Vec<ArrayRef> = vec![
        column("recording_id")?,
        column("sentence_id")?,
        column("frame")?,
        column("time_s")?,
        Arc::new(float_list_column(&schema, "code", codes, model.config.code)),
        Arc::new(Float32Array::from(error)),
    ];
    let batch = RecordBatch::try_new(schema, columns)
        .map_err(|e| InputError::new(format!("internal: dae_codes batch: {e}")))?;
    let frames = batch.num_rows() as f64;
    let stats = BTreeMap::from([
        ("frames".to_string(), frames),
        ("error_rad_sum".to_string(), mean_error * frames),
    ]);
    let mut out = ShardOutput::new(batch, Vec::new(), stats);
    out.metadata
        .insert(CODE_WIDTH_KEY.to_string(), model.config.code.to_string());
    out.metadata
        .insert(JOINTS_KEY.to_string(), model.joints.join(","));
    Ok(out)
}
