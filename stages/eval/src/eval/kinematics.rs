//! Average jerk and acceleration, speeds, speed histograms and the
//! Hellinger distance, as the GENEA 2020 numerical-evaluation scripts
//! compute them (numpy's `diff`, `linalg.norm`, `histogram`).

use super::positions::Positions;

/// numpy's `diff(x, n)` along time, per value: row-major frames x width.
fn diff(values: &[f64], width: usize, n: usize) -> Vec<f64> {
    let mut v = values.to_vec();
    for _ in 0..n {
        if v.len() <= width {
            return Vec::new();
        }
        // Value i + width is the same value one frame later.
        v = v.windows(width + 1).map(|w| w[width] - w[0]).collect();
    }
    v
}

/// Per joint, per frame, the norm of the `order`-th difference of its
/// position times fps^order: speeds (1), accelerations (2), jerks (3).
fn derivative_norms(p: &Positions, order: usize) -> Vec<Vec<f64>> {
    let w = p.width();
    let d = diff(&p.values, w, order);
    let rows = d.len() / w.max(1);
    let scale = p.fps.powi(order as i32);
    (0..p.joints.len())
        .map(|j| {
            (0..rows)
                .map(|r| norm(&d[r * w + 3 * j..r * w + 3 * j + 3]) * scale)
                .collect()
        })
        .collect()
}

/// Mean over frames, per joint, of `derivative_norms`: the 2020 scripts'
/// average acceleration (order 2) and jerk (order 3) of each joint.
pub fn mean_derivative_norm(p: &Positions, order: usize) -> Vec<f64> {
    derivative_norms(p, order)
        .iter()
        .map(|v| v.iter().sum::<f64>() / v.len() as f64)
        .collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Speed of each joint between consecutive frames (cm/s): `speeds[j][frame]`.
pub fn speeds(p: &Positions) -> Vec<Vec<f64>> {
    derivative_norms(p, 1)
}

/// numpy's `histogram(x, bins=edges)`: bin i counts `edges[i] <= x < edges[i+1]`,
/// the last bin also x == its right edge; values outside are dropped.
pub fn histogram(values: &[f64], edges: &[f64]) -> Vec<u64> {
    let mut h = vec![0u64; edges.len().saturating_sub(1)];
    let (Some(&lo), Some(&hi)) = (edges.first(), edges.last()) else {
        return h;
    };
    for &x in values {
        if !(lo..=hi).contains(&x) {
            continue;
        }
        let last = h.len() - 1;
        let i = edges.partition_point(|&e| e <= x);
        h[(i.max(1) - 1).min(last)] += 1;
    }
    h
}

/// Bin edges 0, width, ..., max (numpy's `arange(0, max + width, width)`).
pub fn edges(max: f64, width: f64) -> Vec<f64> {
    let n = (max / width).round() as usize;
    (0..=n).map(|i| i as f64 * width).collect()
}

/// Hellinger distance of two histograms, each normalised to sum 1:
/// sqrt(1 - sum sqrt(p q)); None when either is empty.
pub fn hellinger(a: &[f64], b: &[f64]) -> Option<f64> {
    let (sa, sb) = (a.iter().sum::<f64>(), b.iter().sum::<f64>());
    if sa <= 0.0 || sb <= 0.0 || a.len() != b.len() {
        return None;
    }
    // Identical histograms are at distance 0 exactly (the sum below may round
    // to just under 1, and the square root makes that 1e-8).
    if a.iter().zip(b).all(|(x, y)| x / sa == y / sb) {
        return Some(0.0);
    }
    let bc: f64 = a.iter().zip(b).map(|(x, y)| (x / sa * y / sb).sqrt()).sum();
    Some((1.0 - bc).max(0.0).sqrt())
}

/// The GENEA 2020 script's own wrist histogram: per bin, the wrists' count
/// over the count of every joint it histograms ((LeftHand + RightHand) / all).
/// Err: the bins where that is 0 / 0, undefined.
pub fn wrist_share(
    per_joint: &[Vec<f64>],
    wrists: &[usize],
    all: &[usize],
) -> Result<Vec<f64>, Vec<usize>> {
    let bins = per_joint.first().map_or(0, Vec::len);
    let mut empty = Vec::new();
    let share = (0..bins)
        .map(|b| {
            let total: f64 = all.iter().map(|&j| per_joint[j][b]).sum();
            if total == 0.0 {
                empty.push(b);
            }
            wrists.iter().map(|&j| per_joint[j][b]).sum::<f64>() / total
        })
        .collect();
    if empty.is_empty() {
        Ok(share)
    } else {
        Err(empty)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diff_matches_numpy() {
        // Two values per frame: x = t^3, y = 2t.
        let v: Vec<f64> = (0..6)
            .flat_map(|t| [f64::from(t).powi(3), 2.0 * f64::from(t)])
            .collect();
        assert_eq!(diff(&v, 2, 1)[..4], [1.0, 2.0, 7.0, 2.0]);
        // Third differences of t^3 are 6 everywhere; of 2t, 0.
        assert_eq!(diff(&v, 2, 3), [6.0, 0.0, 6.0, 0.0, 6.0, 0.0]);
    }

    #[test]
    fn histogram_follows_numpys_edges() {
        let e = edges(3.0, 1.0);
        assert_eq!(e, [0.0, 1.0, 2.0, 3.0]);
        // 3.0 falls in the last (closed) bin; 3.5 and -1 are dropped.
        assert_eq!(
            histogram(&[0.0, 0.5, 1.0, 2.9, 3.0, 3.5, -1.0], &e),
            [2, 1, 2]
        );
    }

    #[test]
    fn wrist_share_says_which_bins_are_empty() {
        let h = vec![
            vec![1.0, 0.0, 2.0],
            vec![1.0, 0.0, 0.0],
            vec![2.0, 0.0, 2.0],
        ];
        assert_eq!(wrist_share(&h, &[1], &[0, 1, 2]), Err(vec![1]));
        let h = vec![vec![1.0, 3.0], vec![1.0, 1.0]];
        assert_eq!(wrist_share(&h, &[1], &[0, 1]), Ok(vec![0.5, 0.25]));
    }

    #[test]
    fn hellinger_of_same_and_disjoint() {
        assert_eq!(hellinger(&[1.0, 2.0], &[2.0, 4.0]), Some(0.0));
        assert!((hellinger(&[1.0, 0.0], &[0.0, 3.0]).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(hellinger(&[0.0, 0.0], &[1.0, 1.0]), None);
    }
}
