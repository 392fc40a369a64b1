//! How well decoded motion matches the original: per-joint geodesic angle
//! error and R^2 of the exp-map values.

use serde::Serialize;

use gesture_motion::geometry::rotation::{angle_between, expmap_to_quat};

/// Reconstruction quality over a set of frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reconstruction {
    pub frames: usize,
    /// 1 - sum of squared residuals / sum of squares about each dimension's
    /// mean, pooled over every dimension (variance-weighted R^2).
    pub r2: f64,
    /// The unweighted mean of the per-dimension R^2 (constant dimensions skipped).
    pub r2_mean_dim: f64,
    /// Mean over frames of the geodesic angle between original and decoded
    /// rotation, per joint (rad).
    pub joint_error_rad: Vec<f64>,
    /// Mean of `joint_error_rad` (rad).
    pub mean_error_rad: f64,
}

/// Geodesic angle between two rows of exp maps (3 per joint), per joint (rad).
pub fn joint_angles<'a>(a: &'a [f32], b: &'a [f32]) -> impl Iterator<Item = f64> + 'a {
    let v = |r: &[f32]| [f64::from(r[0]), f64::from(r[1]), f64::from(r[2])];
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(move |(x, y)| angle_between(expmap_to_quat(v(x)), expmap_to_quat(v(y))))
}

/// Compare `truth` and `decoded` (row-major, `width` = 3 x joints).
pub fn reconstruction(truth: &[f32], decoded: &[f32], width: usize) -> Reconstruction {
    let frames = truth.len() / width.max(1);
    let mut mean = vec![0.0f64; width];
    for row in truth.chunks_exact(width) {
        for (m, &x) in mean.iter_mut().zip(row) {
            *m += f64::from(x) / frames as f64;
        }
    }
    let (mut res, mut tot) = (vec![0.0f64; width], vec![0.0f64; width]);
    let mut joint = vec![0.0f64; width / 3];
    for (t, d) in truth.chunks_exact(width).zip(decoded.chunks_exact(width)) {
        for k in 0..width {
            res[k] += (f64::from(t[k]) - f64::from(d[k])).powi(2);
            tot[k] += (f64::from(t[k]) - mean[k]).powi(2);
        }
        for (e, a) in joint.iter_mut().zip(joint_angles(t, d)) {
            *e += a / frames as f64;
        }
    }
    let r2 = 1.0 - res.iter().sum::<f64>() / tot.iter().sum::<f64>();
    let dims: Vec<f64> = res
        .iter()
        .zip(&tot)
        .filter(|(_, t)| **t > 1e-12)
        .map(|(r, t)| 1.0 - r / t)
        .collect();
    Reconstruction {
        frames,
        r2,
        r2_mean_dim: dims.iter().sum::<f64>() / dims.len().max(1) as f64,
        mean_error_rad: joint.iter().sum::<f64>() / joint.len().max(1) as f64,
        joint_error_rad: joint,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_and_mean_predictions() {
        let truth: Vec<f32> = (0..60).map(|i| (i as f32 * 0.37).sin() * 0.5).collect();
        let same = reconstruction(&truth, &truth, 6);
        assert!((same.r2 - 1.0).abs() < 1e-12 && same.mean_error_rad < 1e-6);
        // Predicting each dimension's mean scores R^2 = 0.
        let frames = 10;
        let mut mean = vec![0.0f32; 6];
        for r in truth.chunks(6) {
            for (m, x) in mean.iter_mut().zip(r) {
                *m += x / frames as f32;
            }
        }
        let flat: Vec<f32> = (0..frames).flat_map(|_| mean.clone()).collect();
        assert!(reconstruction(&truth, &flat, 6).r2.abs() < 1e-6);
    }

    #[test]
    fn angle_of_a_known_rotation() {
        let a = [0.0f32, 0.0, 0.3];
        let b = [0.0f32, 0.0, 0.5];
        let e: Vec<f64> = joint_angles(&a, &b).collect();
        assert!((e[0] - 0.2).abs() < 1e-6, "{e:?}");
    }
}
