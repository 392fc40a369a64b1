//! The Frechet distance between two sets of feature vectors, as the FGD
//! (Yoon et al. 2020; GENEA's `calculate_frechet_distance`) computes it:
//! |mu1 - mu2|^2 + Tr(S1) + Tr(S2) - 2 Tr(sqrtm(S1 S2)), covariances with
//! ddof 1; when that is not finite, 1e-6 is added to both diagonals.
//!
//! Tr(sqrtm(S1 S2)) is the sum of the square roots of the eigenvalues of the
//! symmetric S1^1/2 S2 S1^1/2 (the same eigenvalues as S1 S2), which avoids
//! the complex round-off of a general matrix square root. With fewer rows
//! than dimensions (the raw-space distance: 60 x 42 values per window) it is
//! the sum of the singular values of M = A B^T / sqrt((n1 - 1)(n2 - 1)), A
//! and B the centred rows: S1 S2 = A^T (A B^T) B / c has the nonzero
//! eigenvalues of M M^T, so the cost is cubic in the rows, not the
//! dimensions. Those singular values come as the square roots of M M^T's
//! eigenvalues, as precise as the covariance route's.
//!
//! The linear algebra is faer's (sequential: the same bytes at any thread
//! count): its blocked symmetric eigensolver takes 1.5 s on a 2400 x 2400
//! matrix where nalgebra's takes 5 s, and the raw-space distance of an
//! hour of motion is one such problem per system.

use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::{Accum, Mat, MatRef, Par, Side};

/// Mean and centred rows of row-major `rows` x `dim` values.
fn centre(values: &[f64], dim: usize) -> (Vec<f64>, Mat<f64>) {
    let rows = values.len() / dim;
    let mut mean = vec![0.0; dim];
    for row in values[..rows * dim].chunks_exact(dim) {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v;
        }
    }
    for m in &mut mean {
        *m /= rows as f64;
    }
    let centred = Mat::from_fn(rows, dim, |i, j| values[i * dim + j] - mean[j]);
    (mean, centred)
}

/// Covariance (ddof 1) from centred rows.
fn covariance(centred: &Mat<f64>) -> Mat<f64> {
    let c = centred.transpose() * centred;
    let k = 1.0 / (centred.nrows() as f64 - 1.0);
    Mat::from_fn(c.nrows(), c.ncols(), |i, j| c[(i, j)] * k)
}

/// Sum of the square roots of a symmetric positive semi-definite matrix's
/// eigenvalues; NaN when the solver fails. Eigenvalues within the solver's
/// round-off of 0 (n eps lambda_max) count as 0: a rank-deficient matrix
/// (constant dimensions, fewer windows than values) would otherwise add
/// sqrt(eps) lambda_max^1/2 of noise per null direction.
fn trace_sqrt(s: MatRef<'_, f64>) -> f64 {
    s.self_adjoint_eigenvalues(Side::Lower)
        .map_or(f64::NAN, |l| {
            let top = l.iter().fold(0.0_f64, |m, &x| m.max(x));
            let floor = l.len() as f64 * f64::EPSILON * top;
            l.iter()
                .filter(|&&x| x > floor)
                .fold(0.0, |t, &x| t + x.sqrt())
        })
}

/// Square root of a symmetric positive semi-definite matrix (negative
/// round-off eigenvalues taken as 0); NaN entries when the solver fails.
fn sqrt_psd(s: &Mat<f64>) -> Mat<f64> {
    let Ok(e) = s.self_adjoint_eigen(Side::Lower) else {
        return Mat::from_fn(s.nrows(), s.ncols(), |_, _| f64::NAN);
    };
    let (u, d) = (e.U(), e.S().column_vector());
    let scaled = Mat::from_fn(u.nrows(), u.ncols(), |i, j| {
        u[(i, j)] * d[j].max(0.0).sqrt()
    });
    &scaled * u.transpose()
}

fn trace_sqrt_with_root(r: &Mat<f64>, s2: &Mat<f64>) -> f64 {
    let m = r * s2 * r;
    let sym = Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    trace_sqrt(sym.as_ref())
}

/// The Gram matrix M M^T of M = A B^T, or of M^T = B A^T (the same singular
/// values) when B has fewer rows: the smaller of the two. Its lower
/// triangle, all the eigensolver reads. M in two row blocks in parallel (a
/// fixed split: the same bytes at any thread count), then half of the
/// symmetric product.
fn gram_of_product(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let (a, b) = if a.nrows() <= b.nrows() {
        (a, b)
    } else {
        (b, a)
    };
    let half = a.nrows() / 2;
    let (top, bottom) = rayon::join(
        || a.as_ref().subrows(0, half) * b.transpose(),
        || a.as_ref().subrows(half, a.nrows() - half) * b.transpose(),
    );
    let mut m = Mat::<f64>::zeros(a.nrows(), b.nrows());
    m.as_mut().subrows_mut(0, half).copy_from(&top);
    m.as_mut()
        .subrows_mut(half, a.nrows() - half)
        .copy_from(&bottom);
    let mut g = Mat::<f64>::zeros(a.nrows(), a.nrows());
    triangular::matmul(
        g.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        m.as_ref(),
        BlockStructure::Rectangular,
        m.transpose(),
        BlockStructure::Rectangular,
        1.0,
        Par::Seq,
    );
    g
}

/// One side of many distances (the reference motion against each system):
/// its mean, centred rows and, once needed, covariance and its square root,
/// computed once.
pub struct FrechetReference {
    dim: usize,
    mean: Vec<f64>,
    centred: Mat<f64>,
    cov: std::sync::OnceLock<(Mat<f64>, Mat<f64>)>,
}

impl FrechetReference {
    /// None with fewer than two rows.
    pub fn new(values: &[f64], dim: usize) -> Option<Self> {
        if dim == 0 || values.len() / dim < 2 {
            return None;
        }
        let (mean, centred) = centre(values, dim);
        Some(Self {
            dim,
            mean,
            centred,
            cov: std::sync::OnceLock::new(),
        })
    }

    /// The covariance and its square root.
    fn cov(&self) -> &(Mat<f64>, Mat<f64>) {
        self.cov.get_or_init(|| {
            let s = covariance(&self.centred);
            let r = sqrt_psd(&s);
            (s, r)
        })
    }

    /// The Frechet distance from this set to `b` (row-major, `dim` wide);
    /// None with fewer than two rows in `b`.
    pub fn distance(&self, b: &[f64]) -> Option<f64> {
        let dim = self.dim;
        if b.len() / dim < 2 {
            return None;
        }
        let a = &self.centred;
        let (mu2, b) = centre(b, dim);
        if mu2 == self.mean && b == *a {
            // The set itself (natural motion scored against itself): 0 by
            // definition, where the formula leaves round-off.
            return Some(0.0);
        }
        let diff: f64 = self
            .mean
            .iter()
            .zip(&mu2)
            .map(|(x, y)| (x - y).powi(2))
            .sum();
        let (c1, c2) = (a.nrows() as f64 - 1.0, b.nrows() as f64 - 1.0);
        let traces = a.squared_norm_l2() / c1 + b.squared_norm_l2() / c2;
        if a.nrows().min(b.nrows()) < dim {
            let tr = trace_sqrt(gram_of_product(a, &b).as_ref()) / (c1 * c2).sqrt();
            return Some(nonnegative(diff + traces - 2.0 * tr));
        }
        let (s1, r) = self.cov();
        let s2 = covariance(&b);
        let mut tr = trace_sqrt_with_root(r, &s2);
        if !tr.is_finite() {
            let offset = |s: &Mat<f64>| {
                Mat::from_fn(dim, dim, |i, j| s[(i, j)] + if i == j { 1e-6 } else { 0.0 })
            };
            tr = trace_sqrt_with_root(&sqrt_psd(&offset(s1)), &offset(&s2));
        }
        Some(nonnegative(diff + traces - 2.0 * tr))
    }
}

/// The Frechet distance between feature sets `a` and `b` (row-major, `dim`
/// wide); None with fewer than two rows on a side.
pub fn frechet_distance(a: &[f64], b: &[f64], dim: usize) -> Option<f64> {
    FrechetReference::new(a, dim)?.distance(b)
}

/// The distance is never negative; a negative value is round-off of a
/// distance near 0, reported as 0 (NaN, a failed eigensolver, stays NaN).
fn nonnegative(d: f64) -> f64 {
    if d < 0.0 { 0.0 } else { d }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_core::rng::Rng;

    #[test]
    fn same_set_is_at_zero_and_a_shift_adds_its_square() {
        let mut rng = Rng::new(9);
        let a: Vec<f64> = (0..400 * 4).map(|_| rng.normal()).collect();
        assert!(frechet_distance(&a, &a, 4).unwrap().abs() < 1e-9);
        let b: Vec<f64> = a.iter().map(|x| x + 0.5).collect();
        let d = frechet_distance(&a, &b, 4).unwrap();
        assert!((d - 4.0 * 0.25).abs() < 1e-9, "{d}");
        assert_eq!(frechet_distance(&a[..4], &a, 4), None);
    }

    #[test]
    fn few_rows_take_the_gram_path_with_the_same_value() {
        let mut rng = Rng::new(3);
        let dim = 12;
        let a: Vec<f64> = (0..30 * dim).map(|_| rng.normal()).collect();
        let b: Vec<f64> = (0..20 * dim).map(|_| 0.5 * rng.normal() + 0.2).collect();
        let full = frechet_distance(&a, &b, dim).unwrap();
        // The same sets padded with 30 constant dimensions: more dimensions
        // than rows, the same distance.
        let pad = |v: &[f64]| -> Vec<f64> {
            v.chunks(dim)
                .flat_map(|r| r.iter().copied().chain(std::iter::repeat_n(1.0, 30)))
                .collect()
        };
        let gram = frechet_distance(&pad(&a), &pad(&b), dim + 30).unwrap();
        assert!((full - gram).abs() < 1e-9 * full, "{full} vs {gram}");
    }
}
