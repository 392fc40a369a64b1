//! The Frechet distance between two sets of feature vectors, as the FGD
//! (Yoon et al. 2020; GENEA's `calculate_frechet_distance`) computes it:
//! |mu1 - mu2|^2 + Tr(S1) + Tr(S2) - 2 Tr(sqrtm(S1 S2)), covariances with
//! ddof 1; when that is not finite, 1e-6 is added to both diagonals.
//!
//! Tr(sqrtm(S1 S2)) is the sum of the square roots of the eigenvalues of the
//! symmetric S1^1/2 S2 S1^1/2 (the same eigenvalues as S1 S2), which avoids
//! the complex round-off of a general matrix square root.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Mean and covariance (ddof 1) of row-major `rows` x `dim` values.
fn moments(values: &[f64], dim: usize) -> (DVector<f64>, DMatrix<f64>) {
    let rows = values.len() / dim;
    let m = DMatrix::from_row_slice(rows, dim, &values[..rows * dim]);
    let mean = DVector::from_iterator(dim, m.column_iter().map(|c| c.mean()));
    let mut centred = m;
    for (mut col, mu) in centred.column_iter_mut().zip(mean.iter()) {
        col.add_scalar_mut(-mu);
    }
    let cov = centred.transpose() * &centred / (rows as f64 - 1.0);
    (mean, cov)
}

/// Square root of a symmetric positive semi-definite matrix (negative
/// round-off eigenvalues taken as 0).
fn sqrt_psd(s: &DMatrix<f64>) -> DMatrix<f64> {
    let e = SymmetricEigen::new(s.clone());
    let d = e.eigenvalues.map(|l| l.max(0.0).sqrt());
    &e.eigenvectors * DMatrix::from_diagonal(&d) * e.eigenvectors.transpose()
}

fn trace_sqrt_product(s1: &DMatrix<f64>, s2: &DMatrix<f64>) -> f64 {
    let r = sqrt_psd(s1);
    let m = &r * s2 * &r;
    let sym = (&m + m.transpose()) * 0.5;
    SymmetricEigen::new(sym)
        .eigenvalues
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .sum()
}

/// The Frechet distance between feature sets `a` and `b` (row-major, `dim`
/// wide); None with fewer than two rows on a side.
pub fn frechet_distance(a: &[f64], b: &[f64], dim: usize) -> Option<f64> {
    if dim == 0 || a.len() / dim < 2 || b.len() / dim < 2 {
        return None;
    }
    let (mu1, s1) = moments(a, dim);
    let (mu2, s2) = moments(b, dim);
    let diff = (&mu1 - &mu2).norm_squared();
    let mut tr = trace_sqrt_product(&s1, &s2);
    if !tr.is_finite() {
        let offset = DMatrix::<f64>::identity(dim, dim) * 1e-6;
        tr = trace_sqrt_product(&(&s1 + &offset), &(&s2 + &offset));
    }
    Some(diff + s1.trace() + s2.trace() - 2.0 * tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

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
}
