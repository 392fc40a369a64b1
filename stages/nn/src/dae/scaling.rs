//! The DAE's input scaling (the reference code's): each exp-map value minus
//! the training mean pose, divided by the dimension's largest absolute
//! deviation over the training frames (floored at [`SCALE_FLOOR_RAD`]), so
//! that training inputs lie in [-1, 1], the range of the tanh output layer.

use serde::{Deserialize, Serialize};

use gesture_core::error::InputError;

/// The smallest scale, rad (about 1.1 degrees).
pub const SCALE_FLOOR_RAD: f64 = 0.02;

/// Per-dimension constants, fitted on the training frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Training mean pose (motion_stats.mean), rad.
    pub mean: Vec<f64>,
    /// Largest |x - mean| over the training frames, rad, at least [`SCALE_FLOOR_RAD`].
    pub scale: Vec<f64>,
    /// Standard deviation of the input noise in scaled units:
    /// noise factor x motion_stats.std / scale.
    pub noise_std: Vec<f64>,
}

impl Scaling {
    /// Fit on row-major `rows` of width `mean.len()`; `std` from motion_stats,
    /// `noise` the paper's factor (0.01).
    pub fn fit(rows: &[f32], mean: &[f64], std: &[f64], noise: f64) -> Result<Self, InputError> {
        let width = mean.len();
        if width == 0 || std.len() != width {
            return Err(InputError::at(
                "motion_stats",
                format!("{} means and {} stds", mean.len(), std.len()),
            ));
        }
        let mut scale = vec![0.0f64; width];
        for row in rows.chunks_exact(width) {
            for ((s, &x), m) in scale.iter_mut().zip(row).zip(mean) {
                *s = s.max((f64::from(x) - m).abs());
            }
        }
        // A dimension that barely moves (a joint's axis that only picks up
        // round-off, or 0.1 deg of sway) would otherwise be blown up to the
        // full [-1, 1] range, and its noise would weigh in the codes like a
        // gesture: scale it as if it moved SCALE_FLOOR_RAD.
        for s in &mut scale {
            *s = s.max(SCALE_FLOOR_RAD);
        }
        let noise_std = std.iter().zip(&scale).map(|(d, s)| noise * d / s).collect();
        Ok(Self {
            mean: mean.to_vec(),
            scale,
            noise_std,
        })
    }

    pub fn width(&self) -> usize {
        self.mean.len()
    }

    /// Exp maps (rad) -> network inputs.
    pub fn apply(&self, rows: &[f32]) -> Vec<f32> {
        let w = self.width();
        rows.iter()
            .enumerate()
            .map(|(i, &x)| ((f64::from(x) - self.mean[i % w]) / self.scale[i % w]) as f32)
            .collect()
    }

    /// Network outputs -> exp maps (rad).
    pub fn invert(&self, scaled: &[f32]) -> Vec<f32> {
        let w = self.width();
        scaled
            .iter()
            .enumerate()
            .map(|(i, &y)| (f64::from(y) * self.scale[i % w] + self.mean[i % w]) as f32)
            .collect()
    }
}
