//! Seeded bootstrap intervals over sequences, and verdicts on differences.
//!
//! A measure is a function of per-unit weights (how many times each
//! sequence, or each recording for the per-recording measures, was drawn;
//! all 1 for the measure itself). Every system and control is evaluated on
//! the same draws, so differences are paired: the difference's replicates
//! are the replicates' differences. Draws come from
//! [`gesture_core::rng::Rng`] seeded by the evaluation's seed: the same
//! bytes on every run and thread count (replicates are collected in draw
//! order). Intervals are the 2.5th and 97.5th percentiles of the
//! replicates (numpy's default linear interpolation), the percentile
//! bootstrap; a replicate where the measure is undefined (too few windows
//! drawn, say) is left out, and the interval is undefined when more than
//! 5% are, or with fewer than [`MIN_UNITS`] units.
//!
//! The Frechet-type measures ([`Moments`]) never resample frames or windows
//! alone: each sequence's frames (or windows) enter with its weight, so a
//! drawn sequence brings all of them.
//!
//! Owns the draws, the percentiles, the verdicts and the weighted moments.

use faer::{Mat, Side};
use gesture_core::rng::Rng;
use rayon::prelude::*;

/// Replicates by default.
pub const DEFAULT_REPLICATES: usize = 1000;
/// Fewer units than this get no interval: resampling one or two
/// recordings says nothing about the next one.
pub const MIN_UNITS: usize = 5;

/// `replicates` draws of `units` weights, each a multinomial count of
/// `units` draws with replacement.
#[derive(Debug, Clone, PartialEq)]
pub struct Draws {
    pub units: usize,
    pub weights: Vec<Vec<f64>>,
}

impl Draws {
    pub fn new(units: usize, replicates: usize, seed: u64) -> Self {
        let mut rng = Rng::new(seed ^ 0xB007_5724_u64);
        let weights = (0..replicates)
            .map(|_| {
                let mut w = vec![0.0; units];
                for _ in 0..units {
                    w[(rng.uniform() * units as f64) as usize % units.max(1)] += 1.0;
                }
                w
            })
            .collect();
        Self { units, weights }
    }

    /// Each draw's values of `f` (NaN where undefined), in draw order.
    pub fn replicate<F>(&self, f: F) -> Vec<f64>
    where
        F: Fn(&[f64]) -> Option<f64> + Sync,
    {
        if self.units < MIN_UNITS {
            return vec![f64::NAN; self.weights.len()];
        }
        self.weights
            .par_iter()
            .map(|w| f(w).unwrap_or(f64::NAN))
            .collect()
    }

    /// Each draw's values of `f` for several systems at once (`[draw][system]`),
    /// for measures whose draws share work across systems.
    pub fn replicate_many<F>(&self, f: F) -> Vec<Vec<f64>>
    where
        F: Fn(&[f64]) -> Vec<Option<f64>> + Sync,
    {
        if self.units < MIN_UNITS {
            let systems = self.weights.first().map_or(0, |w| f(w).len());
            return vec![vec![f64::NAN; systems]; self.weights.len()];
        }
        self.weights
            .par_iter()
            .map(|w| f(w).into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
            .collect()
    }
}

/// numpy's `percentile(x, q)` (linear) of sorted `x`.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let at = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64)
}

/// A 95% percentile interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub low: f64,
    pub high: f64,
}

impl Interval {
    pub fn contains(&self, x: f64) -> bool {
        self.low <= x && x <= self.high
    }
}

/// The 95% interval of `replicates`; None when more than 5% are undefined.
pub fn interval(replicates: &[f64]) -> Option<Interval> {
    let mut v: Vec<f64> = replicates
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() || (replicates.len() - v.len()) * 20 > replicates.len() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(Interval {
        low: percentile(&v, 2.5),
        high: percentile(&v, 97.5),
    })
}

/// Which way a measure is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    Lower,
    Higher,
    /// Closer to natural motion's value (AJ, AA, var_k, L1-div).
    CloserToNatural,
}

/// A system against another on one measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Better,
    Worse,
    Undecided,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::Worse => "worse",
            Verdict::Undecided => "undecided",
        }
    }
}

/// The paired difference's replicates `a - b` (or, for
/// [`Better::CloserToNatural`], `|a - natural| - |b - natural|`) and the
/// verdict on `a` at 95%: better when the whole interval lies on the better
/// side of 0, worse on the other, undecided when it holds 0.
pub fn compare(
    a: &[f64],
    b: &[f64],
    natural: Option<&[f64]>,
    better: Better,
) -> Option<(Vec<f64>, Interval, Verdict)> {
    let diffs: Vec<f64> = match (better, natural) {
        (Better::CloserToNatural, Some(n)) => a
            .iter()
            .zip(b)
            .zip(n)
            .map(|((x, y), z)| (x - z).abs() - (y - z).abs())
            .collect(),
        (Better::CloserToNatural, None) => return None,
        _ => a.iter().zip(b).map(|(x, y)| x - y).collect(),
    };
    let i = interval(&diffs)?;
    let lower_better = better != Better::Higher;
    let verdict = if i.high < 0.0 {
        if lower_better {
            Verdict::Better
        } else {
            Verdict::Worse
        }
    } else if i.low > 0.0 {
        if lower_better {
            Verdict::Worse
        } else {
            Verdict::Better
        }
    } else {
        Verdict::Undecided
    };
    Some((diffs, i, verdict))
}

/// A ratio of weighted sums `sum w num / sum w den` (a weighted mean when
/// `num` holds value times weight): most measures' form.
pub fn ratio(num: &[f64], den: &[f64], w: &[f64]) -> Option<f64> {
    let d: f64 = den.iter().zip(w).map(|(x, c)| x * c).sum();
    (d > 0.0).then(|| num.iter().zip(w).map(|(x, c)| x * c).sum::<f64>() / d)
}

/// Each unit's row count, sum and scatter `sum x x^T` of `dim`-wide rows:
/// the weighted mean and covariance of any draw without the rows. Stored
/// as matrices with a row per unit, so that a block of draws is two
/// matrix products (a draw's weights times every unit's sums and scatters).
pub struct Moments {
    dim: usize,
    count: Mat<f64>,
    sum: Mat<f64>,
    scatter: Mat<f64>,
}

/// A weighted mean and covariance, or None with under two rows.
pub type Weighted = Option<(Vec<f64>, Mat<f64>)>;

impl Moments {
    /// `units[i]`: unit i's rows, row-major.
    pub fn new(units: &[Vec<f64>], dim: usize) -> Self {
        let per: Vec<(f64, Vec<f64>, Mat<f64>)> = units
            .par_iter()
            .map(|rows| {
                let n = rows.len() / dim.max(1);
                let m = Mat::from_fn(n, dim, |i, j| rows[i * dim + j]);
                let mut sum = vec![0.0; dim];
                for r in rows.chunks_exact(dim.max(1)) {
                    for (s, v) in sum.iter_mut().zip(r) {
                        *s += v;
                    }
                }
                // The scatter is symmetric: its lower triangle, mirrored.
                use faer::linalg::matmul::triangular::{BlockStructure, matmul};
                let mut q = Mat::<f64>::zeros(dim, dim);
                matmul(
                    q.as_mut(),
                    BlockStructure::TriangularLower,
                    faer::Accum::Replace,
                    m.transpose(),
                    BlockStructure::Rectangular,
                    m.as_ref(),
                    BlockStructure::Rectangular,
                    1.0,
                    faer::Par::Seq,
                );
                let q = Mat::from_fn(dim, dim, |i, j| if i >= j { q[(i, j)] } else { q[(j, i)] });
                (n as f64, sum, q)
            })
            .collect();
        let u = per.len();
        Self {
            dim,
            count: Mat::from_fn(u, 1, |i, _| per[i].0),
            sum: Mat::from_fn(u, dim, |i, j| per[i].1[j]),
            scatter: Mat::from_fn(u, dim * dim, |i, k| per[i].2[(k / dim, k % dim)]),
        }
    }

    /// The weighted mean and covariance (ddof 1) of each row of weights `w`
    /// (draws x units); products in sequence, so the same bytes anywhere.
    pub fn weighted_block(&self, w: faer::MatRef<'_, f64>) -> Vec<Weighted> {
        use faer::linalg::matmul::matmul;
        let (b, d) = (w.nrows(), self.dim);
        let mut q = Mat::<f64>::zeros(b, d * d);
        let mut s = Mat::<f64>::zeros(b, d);
        let mut n = Mat::<f64>::zeros(b, 1);
        for (out, m) in [
            (&mut q, &self.scatter),
            (&mut s, &self.sum),
            (&mut n, &self.count),
        ] {
            matmul(
                out.as_mut(),
                faer::Accum::Replace,
                w,
                m.as_ref(),
                1.0,
                faer::Par::Seq,
            );
        }
        (0..b)
            .map(|r| {
                let count = n[(r, 0)];
                if count < 2.0 {
                    return None;
                }
                let mean: Vec<f64> = (0..d).map(|j| s[(r, j)] / count).collect();
                let cov = Mat::from_fn(d, d, |i, j| {
                    (q[(r, i * d + j)] - count * mean[i] * mean[j]) / (count - 1.0)
                });
                Some((mean, cov))
            })
            .collect()
    }

    /// [`Self::weighted_block`] of one draw.
    pub fn weighted(&self, w: &[f64]) -> Weighted {
        let m = Mat::from_fn(1, w.len(), |_, j| w[j]);
        self.weighted_block(m.as_ref()).pop().flatten()
    }
}

/// One side's mean, covariance and the covariance's square root.
pub struct Side1 {
    mean: Vec<f64>,
    cov: Mat<f64>,
    root: Mat<f64>,
}

impl Side1 {
    pub fn new(mean: Vec<f64>, cov: Mat<f64>) -> Option<Self> {
        let e = cov.self_adjoint_eigen(Side::Lower).ok()?;
        let (u, d) = (e.U(), e.S().column_vector());
        let scaled = Mat::from_fn(u.nrows(), u.ncols(), |i, j| {
            u[(i, j)] * d[j].max(0.0).sqrt()
        });
        let root = &scaled * u.transpose();
        Some(Self { mean, cov, root })
    }

    /// The Frechet distance to (`mean`, `cov`), as [`super::frechet`]
    /// computes it (eigenvalues within round-off of 0 left out).
    pub fn distance(&self, mean: &[f64], cov: &Mat<f64>) -> Option<f64> {
        let diff: f64 = self
            .mean
            .iter()
            .zip(mean)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        // root cov root, symmetric: only its lower triangle (what the
        // eigensolver reads) of the second product, sequentially.
        use faer::linalg::matmul::triangular::{BlockStructure, matmul};
        let mut left = Mat::<f64>::zeros(cov.nrows(), cov.ncols());
        faer::linalg::matmul::matmul(
            left.as_mut(),
            faer::Accum::Replace,
            self.root.as_ref(),
            cov.as_ref(),
            1.0,
            faer::Par::Seq,
        );
        let mut m = Mat::<f64>::zeros(cov.nrows(), cov.ncols());
        matmul(
            m.as_mut(),
            BlockStructure::TriangularLower,
            faer::Accum::Replace,
            left.as_ref(),
            BlockStructure::Rectangular,
            self.root.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            faer::Par::Seq,
        );
        let l = m.self_adjoint_eigenvalues(Side::Lower).ok()?;
        let top = l.iter().fold(0.0_f64, |a, &x| a.max(x));
        let floor = l.len() as f64 * f64::EPSILON * top;
        let tr: f64 = l.iter().filter(|&&x| x > floor).map(|x| x.sqrt()).sum();
        let traces = (0..cov.nrows())
            .map(|i| self.cov[(i, i)] + cov[(i, i)])
            .sum::<f64>();
        Some((diff + traces - 2.0 * tr).max(0.0))
    }
}

/// Draws per block of [`frechet_replicates`]'s matrix products.
const BLOCK: usize = 25;

/// For each draw, the Frechet distance of every system's weighted moments
/// to the natural side's (`[draw][system]`): the natural side's square root
/// once per draw; blocks of draws in parallel, collected in draw order.
pub fn frechet_replicates(draws: &Draws, natural: &Moments, systems: &[&Moments]) -> Vec<Vec<f64>> {
    if draws.units < MIN_UNITS {
        return vec![vec![f64::NAN; systems.len()]; draws.weights.len()];
    }
    let blocks: Vec<&[Vec<f64>]> = draws.weights.chunks(BLOCK).collect();
    let per_block: Vec<Vec<Vec<f64>>> = blocks
        .par_iter()
        .map(|block| {
            let w = Mat::from_fn(block.len(), draws.units, |i, j| block[i][j]);
            let nat = natural.weighted_block(w.as_ref());
            let own: Vec<Vec<Weighted>> = systems
                .iter()
                .map(|s| s.weighted_block(w.as_ref()))
                .collect();
            nat.into_iter()
                .enumerate()
                .map(|(i, n)| {
                    let side = n.and_then(|(m, c)| Side1::new(m, c));
                    own.iter()
                        .map(|o| {
                            let (Some(side), Some((m, c))) = (&side, &o[i]) else {
                                return f64::NAN;
                            };
                            side.distance(m, c).unwrap_or(f64::NAN)
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    per_block.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_seeded_counts_and_intervals_are_numpys() {
        let d = Draws::new(5, 200, 7);
        assert_eq!(d, Draws::new(5, 200, 7));
        assert_ne!(d, Draws::new(5, 200, 8));
        assert!(d.weights.iter().all(|w| w.iter().sum::<f64>() == 5.0));
        // numpy.percentile([0..=10], [2.5, 97.5]) = [0.25, 9.75].
        let v: Vec<f64> = (0..=10).map(f64::from).collect();
        let i = interval(&v).unwrap();
        assert!((i.low - 0.25).abs() < 1e-12 && (i.high - 9.75).abs() < 1e-12);
        let mut holes = v.clone();
        holes[0] = f64::NAN;
        assert_eq!(interval(&holes), None);
        assert_eq!(ratio(&[2.0, 6.0], &[1.0, 3.0], &[1.0, 1.0]), Some(2.0));
    }

    #[test]
    fn weighted_moments_are_the_pooled_rows_moments_and_give_frechets_distance() {
        let a: Vec<f64> = (0..40).map(|i| (i as f64 * 0.7).sin()).collect();
        let b: Vec<f64> = (0..60).map(|i| (i as f64 * 0.3).cos() + 0.2).collect();
        let units = vec![a[..20].to_vec(), a[20..].to_vec()];
        let m = Moments::new(&units, 2);
        // Unit 0 twice, unit 1 not: the rows of unit 0 twice.
        let twice: Vec<f64> = [&a[..20], &a[..20]].concat();
        let (mean, cov) = m.weighted(&[2.0, 0.0]).unwrap();
        let side = Side1::new(mean, cov).unwrap();
        let mb = Moments::new(&[b.clone(), Vec::new()], 2);
        let (mb_mean, mb_cov) = mb.weighted(&[1.0, 1.0]).unwrap();
        let direct = super::super::frechet::frechet_distance(&twice, &b, 2).unwrap();
        assert!((side.distance(&mb_mean, &mb_cov).unwrap() - direct).abs() < 1e-9);
    }

    #[test]
    fn verdicts_read_the_interval() {
        let low = vec![1.0; 100];
        let high = vec![2.0; 100];
        assert_eq!(
            compare(&low, &high, None, Better::Lower).unwrap().2,
            Verdict::Better
        );
        assert_eq!(
            compare(&low, &high, None, Better::Higher).unwrap().2,
            Verdict::Worse
        );
        let n = vec![1.9; 100];
        let closer = compare(&high, &low, Some(&n), Better::CloserToNatural).unwrap();
        assert_eq!(closer.2, Verdict::Better);
        let mixed: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 1.5 } else { 2.5 })
            .collect();
        assert_eq!(
            compare(&mixed, &high, None, Better::Lower).unwrap().2,
            Verdict::Undecided
        );
    }
}
