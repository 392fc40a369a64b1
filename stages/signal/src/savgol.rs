//! Savitzky-Golay smoothing with scipy's `mode='interp'` edges: inside the
//! signal each sample is replaced by the value at the window's centre of the
//! least-squares polynomial of degree `order` through the `window` samples
//! around it; the first and last `window / 2` samples take their values from
//! the polynomial fitted to the first (last) `window` samples.
//!
//! Written here rather than taken from sci-rs 0.4, whose `savgol_filter_dyn`
//! pads edges with the nearest value (not a polynomial fit) and panics on an
//! even window.

/// Why a smoothing request cannot be met.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SavgolError {
    #[error("Savitzky-Golay window must be odd and at least 1, got {0}")]
    Window(usize),
    #[error("Savitzky-Golay order {order} must be below the window {window}")]
    Order { window: usize, order: usize },
}

/// Weights that give the fitted polynomial's value at offset `at` (from the
/// window's first sample) from the window's samples.
fn weights(window: usize, order: usize, at: f64) -> Vec<f64> {
    // Normal equations of the least-squares fit on x = 0..window, solved for
    // e(at)^T (A^T A)^-1 A^T. x is centred for conditioning.
    let c = (window as f64 - 1.0) / 2.0;
    let n = order + 1;
    let xs: Vec<f64> = (0..window).map(|i| i as f64 - c).collect();
    let mut ata = vec![vec![0.0; n]; n];
    for x in &xs {
        for (r, row) in ata.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v += x.powi((r + k) as i32);
            }
        }
    }
    // Solve (A^T A) z = e(at) for z; then weight_i = sum_k z_k x_i^k.
    let mut rhs: Vec<f64> = (0..n).map(|k| (at - c).powi(k as i32)).collect();
    // Gauss-Jordan with partial pivoting; n is at most a handful.
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&a, &b| ata[a][col].abs().total_cmp(&ata[b][col].abs()))
            .unwrap_or(col);
        ata.swap(col, pivot);
        rhs.swap(col, pivot);
        let p = ata[col][col];
        for v in ata[col].iter_mut() {
            *v /= p;
        }
        rhs[col] /= p;
        let pivot_row = ata[col].clone();
        for r in (0..n).filter(|&r| r != col) {
            let f = ata[r][col];
            for (v, pv) in ata[r].iter_mut().zip(&pivot_row) {
                *v -= f * pv;
            }
            rhs[r] -= f * rhs[col];
        }
    }
    xs.iter()
        .map(|x| (0..n).map(|k| rhs[k] * x.powi(k as i32)).sum())
        .collect()
}

/// Smooth `signal` (one dimension over time). A signal shorter than the
/// window is smoothed with the largest odd window it holds that still
/// exceeds `order`, and returned as it is when there is none.
pub fn savgol(signal: &[f64], window: usize, order: usize) -> Result<Vec<f64>, SavgolError> {
    if window.is_multiple_of(2) {
        return Err(SavgolError::Window(window));
    }
    if order >= window {
        return Err(SavgolError::Order { window, order });
    }
    let n = signal.len();
    let mut w = window.min(if n % 2 == 1 { n } else { n.saturating_sub(1) });
    if w <= order {
        return Ok(signal.to_vec());
    }
    if w % 2 == 0 {
        w -= 1;
    }
    let half = w / 2;
    let centre = weights(w, order, half as f64);
    let mut out = vec![0.0; n];
    for i in half..n - half {
        out[i] = centre
            .iter()
            .zip(&signal[i - half..=i + half])
            .map(|(a, b)| a * b)
            .sum();
    }
    for i in 0..half {
        let head = weights(w, order, i as f64);
        out[i] = head.iter().zip(&signal[..w]).map(|(a, b)| a * b).sum();
        let tail = weights(w, order, (w - half + i) as f64);
        out[n - half + i] = tail.iter().zip(&signal[n - w..]).map(|(a, b)| a * b).sum();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_five_point_quadratic_weights() {
        // Savitzky & Golay's table: (-3, 12, 17, 12, -3) / 35.
        let w = weights(5, 2, 2.0);
        for (a, b) in w.iter().zip([-3.0, 12.0, 17.0, 12.0, -3.0]) {
            assert!((a - b / 35.0).abs() < 1e-12, "{w:?}");
        }
    }

    #[test]
    fn hand_computed_small_signal() {
        // Window 5, order 2 on [0, 1, 0, 1, 0, 1, 0]: interior by the classic
        // weights; edges from the quadratic fit to the first / last 5 samples.
        let x = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
        let y = savgol(&x, 5, 2).unwrap();
        // Interior: (-3*0 + 12*1 + 17*0 + 12*1 - 3*0) / 35 and (-3 + 17 - 3) / 35.
        assert!((y[2] - 24.0 / 35.0).abs() < 1e-12, "{y:?}");
        assert!((y[3] - (-3.0 + 17.0 - 3.0) / 35.0).abs() < 1e-12, "{y:?}");
        // Edges: the least-squares quadratic through the first five points
        // (x = 0..4), from its normal equations solved by Cramer's rule:
        // n = 5, sum x = 10, sum x^2 = 30, sum x^3 = 100, sum x^4 = 354,
        // sum y = 2, sum xy = 4, sum x^2 y = 10.
        let fit = |t: f64| {
            let m = [[5.0, 10.0, 30.0], [10.0, 30.0, 100.0], [30.0, 100.0, 354.0]];
            let r = [2.0, 4.0, 10.0];
            let det = |m: [[f64; 3]; 3]| {
                m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                    - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                    + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
            };
            let coef = |k: usize| {
                let mut mk = m;
                for i in 0..3 {
                    mk[i][k] = r[i];
                }
                det(mk) / det(m)
            };
            coef(0) + coef(1) * t + coef(2) * t * t
        };
        assert!((y[0] - fit(0.0)).abs() < 1e-12, "{y:?} vs {}", fit(0.0));
        assert!((y[1] - fit(1.0)).abs() < 1e-12, "{y:?} vs {}", fit(1.0));
        // Symmetric signal, symmetric result.
        assert!((y[6] - y[0]).abs() < 1e-12 && (y[5] - y[1]).abs() < 1e-12);
    }

    #[test]
    fn polynomials_up_to_the_order_pass_through_unchanged_including_edges() {
        for order in 0..=3 {
            let p = |t: f64| {
                0.5 - 0.3 * t
                    + if order >= 2 { 0.02 * t * t } else { 0.0 }
                    + if order >= 3 { -0.001 * t * t * t } else { 0.0 }
            };
            let x: Vec<f64> = (0..40).map(|i| p(i as f64)).collect();
            let y = savgol(&x, 9, order.max(1)).unwrap();
            for (a, b) in x.iter().zip(&y) {
                assert!((a - b).abs() < 1e-9, "order {order}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn bad_params_and_short_signals() {
        assert_eq!(savgol(&[1.0; 20], 8, 3), Err(SavgolError::Window(8)));
        assert_eq!(
            savgol(&[1.0; 20], 3, 3),
            Err(SavgolError::Order {
                window: 3,
                order: 3
            })
        );
        assert_eq!(savgol(&[1.0, 2.0, 4.0], 9, 3).unwrap(), vec![1.0, 2.0, 4.0]);
        let short: Vec<f64> = (0..6).map(|i| (i * i) as f64).collect();
        let y = savgol(&short, 9, 2).unwrap();
        assert!(
            short.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-9),
            "{y:?}"
        );
        assert!(savgol(&[], 9, 3).unwrap().is_empty());
    }
}
