//! The GENEA Leaderboard's weight-free measures (`GENEALeaderboard/
//! objective_metric`, `exp_eval_metrics.py`), exact: FD_g and FD_k, the
//! Frechet distance between natural and generated motion of the per-frame
//! pose vectors and of their frame-to-frame differences, and var_k, the mean
//! over sequences and dimensions of each sequence's per-dimension variance
//! over time (its `evaluation_a2p`, from audio2photoreal); and L1-div, the
//! mean absolute deviation of positions from their sequence's mean per
//! frame (EMAGE's `L1div`).
//!
//! The Leaderboard runs them on BEAT2's SMPL-X axis-angles, all 55 joints
//! (165 values per frame), and L1-div on the smplx joint positions in
//! metres. As there: every sequence's frames are pooled (not truncated to
//! the natural sequence's length), the differences are taken within each
//! sequence, covariances have ddof 1 and variances ddof 0; the Frechet
//! distance is [`super::frechet`]'s, equal to scipy's `sqrtm` route.
//!
//! Owns these four formulas. Must not touch files or pick joints: callers
//! hand in row-major sequences (frames x `dim` values).

use super::frechet::frechet_distance;

/// One sequence: row-major frames of `dim` values.
pub type Sequence<'a> = &'a [f64];

/// The frames of every sequence, pooled.
fn pooled(seqs: &[Sequence<'_>]) -> Vec<f64> {
    seqs.iter().flat_map(|s| s.iter().copied()).collect()
}

/// Each sequence's frame-to-frame differences, pooled.
pub fn differences(seqs: &[Sequence<'_>], dim: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for s in seqs {
        let frames = s.len() / dim;
        for f in 1..frames {
            out.extend((0..dim).map(|d| s[f * dim + d] - s[(f - 1) * dim + d]));
        }
    }
    out
}

/// FD_g: the Frechet distance between the pooled pose vectors of `natural`
/// and of `system`; None with fewer than two frames on a side.
pub fn fd_g(natural: &[Sequence<'_>], system: &[Sequence<'_>], dim: usize) -> Option<f64> {
    frechet_distance(&pooled(natural), &pooled(system), dim)
}

/// FD_k: the Frechet distance between the pooled frame differences.
pub fn fd_k(natural: &[Sequence<'_>], system: &[Sequence<'_>], dim: usize) -> Option<f64> {
    frechet_distance(&differences(natural, dim), &differences(system, dim), dim)
}

/// var_k: each sequence's per-dimension variance over its frames (ddof 0),
/// averaged over the dimensions of every sequence (each sequence weighs
/// the same). None without a frame.
pub fn var_k(system: &[Sequence<'_>], dim: usize) -> Option<f64> {
    let mut sum = 0.0;
    let mut count = 0usize;
    for s in system {
        let frames = s.len() / dim;
        if frames == 0 {
            continue;
        }
        for d in 0..dim {
            let column = (0..frames).map(|f| s[f * dim + d]);
            let mean = column.clone().sum::<f64>() / frames as f64;
            sum += column.map(|x| (x - mean).powi(2)).sum::<f64>() / frames as f64;
            count += 1;
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// L1-div: over every sequence, the sum of |value - the sequence's mean of
/// that value| over frames and values, divided by the total frame count.
/// None without a frame.
pub fn l1_div(positions: &[Sequence<'_>], dim: usize) -> Option<f64> {
    let (mut sum, mut frames_total) = (0.0, 0usize);
    for s in positions {
        let frames = s.len() / dim;
        if frames == 0 {
            continue;
        }
        for d in 0..dim {
            let mean = (0..frames).map(|f| s[f * dim + d]).sum::<f64>() / frames as f64;
            sum += (0..frames)
                .map(|f| (s[f * dim + d] - mean).abs())
                .sum::<f64>();
        }
        frames_total += frames;
    }
    (frames_total > 0).then(|| sum / frames_total as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_cases_by_hand() {
        // One 1-D sequence 0, 2, 4: variance 8/3, differences 2, 2.
        let a = [0.0, 2.0, 4.0];
        assert!((var_k(&[&a], 1).unwrap() - 8.0 / 3.0).abs() < 1e-12);
        // Mean 2: |0-2| + 0 + |4-2| = 4 over 3 frames.
        assert!((l1_div(&[&a], 1).unwrap() - 4.0 / 3.0).abs() < 1e-12);
        // Two sequences weigh the same in var_k whatever their lengths.
        let b = [1.0, 1.0, 1.0, 1.0, 1.0];
        assert!((var_k(&[&a, &b], 1).unwrap() - 4.0 / 3.0).abs() < 1e-12);
        // Differences stay within a sequence: a then a shifted by 100 has
        // the differences 2, 2, 2, 2 only.
        let shifted = [100.0, 102.0, 104.0];
        assert_eq!(differences(&[&a, &shifted], 1), [2.0, 2.0, 2.0, 2.0]);
        // A system equal to natural motion is at 0; a constant shift moves FD_g only.
        let x: Vec<f64> = (0..50).map(|i| (i as f64 * 0.37).sin()).collect();
        let y: Vec<f64> = x.iter().map(|v| v + 0.5).collect();
        assert_eq!(fd_g(&[&x], &[&x], 1), Some(0.0));
        assert!((fd_g(&[&x], &[&y], 1).unwrap() - 0.25).abs() < 1e-9);
        assert!(fd_k(&[&x], &[&y], 1).unwrap().abs() < 1e-9);
        assert_eq!(var_k(&[], 3), None);
    }
}
