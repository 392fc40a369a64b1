//! Canonical correlation of two sets of variables. The GENEA 2020 CCA
//! measure is scikit-learn's `CCA(n_components=1, max_iter=1500)` fitted on a
//! pair of sequences, then the Pearson correlation of the two projections:
//! [`genea_cca`] repeats that algorithm step for step (scaling, pseudo-
//! inverses, the power iteration and its stopping rule), because on motion
//! the leading canonical correlations lie close together and the iteration
//! often stops before it converges, below the closed-form value
//! ([`first_canonical_correlation`], kept as the bound it approaches).
//! Columns with population std <= 1e-8 are dropped first, as the scripts do.

use nalgebra::{DMatrix, SymmetricEigen};

/// Eigenvalues below this fraction of the largest are treated as zero when
/// inverting a covariance (a pseudo-inverse, as scikit-learn's `pinv`).
const RCOND: f64 = 1e-12;

/// Row-major `rows` x `width` values, centred, without near-constant columns.
fn centred(values: &[f64], width: usize) -> DMatrix<f64> {
    let rows = values.len() / width.max(1);
    let m = DMatrix::from_row_slice(rows, width, &values[..rows * width]);
    let keep: Vec<usize> = (0..width)
        .filter(|&c| {
            let col = m.column(c);
            let mean = col.mean();
            (col.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / rows as f64).sqrt() > 1e-8
        })
        .collect();
    let mut out = m.select_columns(&keep);
    for mut col in out.column_iter_mut() {
        let mean = col.mean();
        col.add_scalar_mut(-mean);
    }
    out
}

/// C^-1/2 of a symmetric positive semi-definite matrix (pseudo-inverse).
fn inv_sqrt(c: DMatrix<f64>) -> DMatrix<f64> {
    let e = SymmetricEigen::new(c);
    let top = e.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let d = e
        .eigenvalues
        .map(|l| if l > top * RCOND { 1.0 / l.sqrt() } else { 0.0 });
    &e.eigenvectors * DMatrix::from_diagonal(&d) * e.eigenvectors.transpose()
}

/// First canonical correlation of `x` and `y` (row-major, same number of
/// rows); None when either has no varying column or too few rows.
pub fn first_canonical_correlation(
    x: &[f64],
    x_width: usize,
    y: &[f64],
    y_width: usize,
) -> Option<f64> {
    let (a, b) = (centred(x, x_width), centred(y, y_width));
    if a.ncols() == 0 || b.ncols() == 0 || a.nrows() < 2 || a.nrows() != b.nrows() {
        return None;
    }
    let (caa, cbb, cab) = (a.transpose() * &a, b.transpose() * &b, a.transpose() * &b);
    let m = inv_sqrt(caa) * cab * inv_sqrt(cbb);
    let s = m.singular_values();
    Some(s.iter().cloned().fold(0.0, f64::max).min(1.0))
}

/// Each column divided by its sample std (ddof 1): scikit-learn's `scale=True`.
fn scaled(mut m: DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows() as f64;
    for mut col in m.column_iter_mut() {
        let sd = (col.iter().map(|x| x * x).sum::<f64>() / (n - 1.0)).sqrt();
        col /= if sd == 0.0 { 1.0 } else { sd };
    }
    m
}

/// The pseudo-inverse through the SVD, singular values below rcond x the largest
/// dropped. The thin SVD is faer's: on these tall matrices (frames x 42)
/// several times faster than nalgebra's.
fn pinv(m: &DMatrix<f64>, rcond: f64) -> DMatrix<f64> {
    let f = faer::Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)]);
    let Ok(svd) = f.thin_svd() else {
        return DMatrix::from_element(m.ncols(), m.nrows(), f64::NAN);
    };
    let (u, v, s) = (svd.U(), svd.V(), svd.S().column_vector());
    let top = s.iter().fold(0.0_f64, |t, &x| t.max(x));
    let inv: Vec<f64> = s
        .iter()
        .map(|&x| if x > rcond * top { 1.0 / x } else { 0.0 })
        .collect();
    // V diag(inv) U^T, p x n.
    let scaled = faer::Mat::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)] * inv[j]);
    let p = &scaled * u.transpose();
    DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)])
}

fn pearson(a: &nalgebra::DVector<f64>, b: &nalgebra::DVector<f64>) -> f64 {
    let (ma, mb) = (a.mean(), b.mean());
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b.iter()) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

/// The GENEA 2020 CCA value of a sequence pair: scikit-learn's CCA (mode B
/// power iteration, `max_iter` steps at most, stopping when the squared
/// change of the x weights is below `tol`), then the Pearson correlation of
/// the two 1-D projections. None when either side has no varying column.
pub fn genea_cca(
    x: &[f64],
    x_width: usize,
    y: &[f64],
    y_width: usize,
    max_iter: usize,
    tol: f64,
) -> Option<f64> {
    let (a, b) = (centred(x, x_width), centred(y, y_width));
    if a.ncols() == 0 || b.ncols() == 0 || a.nrows() < 2 || a.nrows() != b.nrows() {
        return None;
    }
    let (a, b) = (scaled(a), scaled(b));
    let eps = f64::EPSILON;
    // scikit-learn's `_pinv2_old`: singular values below 1e6 eps x the largest
    // are dropped (the old scipy pinv2 cut-off for float64).
    let (a_pinv, b_pinv) = (pinv(&a, 1e6 * eps), pinv(&b, 1e6 * eps));
    // The first column of y with a value above eps starts the iteration.
    // The steps run on the n-long scores as scikit-learn's do, not on the
    // weights through pinv(X) Y: the kept singular values reach 1e-8 of the
    // largest on motion, pinv's norm 1e7, and the other order of the same
    // products then wanders off (0.875 against scikit-learn's 0.921 on a
    // demo pair).
    let mut y_score = b
        .column_iter()
        .find(|c| c.iter().any(|v| v.abs() > eps))?
        .into_owned();
    let mut old = nalgebra::DVector::<f64>::zeros(a.ncols());
    let (mut x_weights, mut y_weights) = (old.clone(), nalgebra::DVector::zeros(b.ncols()));
    for _ in 0..max_iter {
        x_weights = &a_pinv * &y_score;
        x_weights /= x_weights.dot(&x_weights).sqrt() + eps;
        let x_score = &a * &x_weights;
        y_weights = &b_pinv * &x_score;
        y_weights /= y_weights.dot(&y_weights).sqrt() + eps;
        y_score = (&b * &y_weights) / (y_weights.dot(&y_weights) + eps);
        let diff = &x_weights - &old;
        if diff.dot(&diff) < tol || b.ncols() == 1 {
            break;
        }
        old = x_weights.clone();
    }
    Some(pearson(&(&a * &x_weights), &(&b * &y_weights)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_core::rng::Rng;

    #[test]
    fn a_linear_copy_correlates_fully_and_noise_does_not() {
        let mut rng = Rng::new(5);
        let x: Vec<f64> = (0..600).map(|_| rng.normal()).collect();
        // y = a linear map of x (3 columns -> 2), plus a constant column.
        let y: Vec<f64> = x
            .chunks(3)
            .flat_map(|r| [2.0 * r[0] - r[1], r[2] + 0.5 * r[0], 7.0])
            .collect();
        let r = first_canonical_correlation(&x, 3, &y, 3).unwrap();
        assert!((r - 1.0).abs() < 1e-9, "{r}");
        let z: Vec<f64> = (0..600).map(|_| rng.normal()).collect();
        let r = first_canonical_correlation(&x, 3, &z, 3).unwrap();
        assert!(r < 0.3, "{r}");
        // The power iteration reaches the closed form when the leading
        // correlation stands apart, and never exceeds it.
        let g = genea_cca(&x, 3, &z, 3, 1500, 1e-6).unwrap();
        assert!((g - r).abs() < 1e-6, "{g} vs {r}");
        let g = genea_cca(&x, 3, &y, 3, 1500, 1e-6).unwrap();
        assert!((g - 1.0).abs() < 1e-9, "{g}");
        assert_eq!(first_canonical_correlation(&x, 3, &[1.0; 600], 3), None);
    }
}
