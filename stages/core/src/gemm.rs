//! Single-precision matrix products on row-major slices: the one wrapper
//! around matrixmultiply's SGEMM (AVX-512 / AVX2 / SSE kernels picked at run
//! time). [`gemm`] runs on one thread; [`par_gemm`] splits a large product
//! into two fixed halves of rows, so neither's bytes depend on the thread
//! count.

/// A row-major matrix operand, read as stored or transposed.
#[derive(Clone, Copy)]
pub struct Operand<'a> {
    /// The values, row-major.
    pub data: &'a [f32],
    /// Columns of the matrix as stored (its row stride).
    pub stride: usize,
    /// Use the transpose of the stored matrix.
    pub transposed: bool,
}

impl<'a> Operand<'a> {
    /// The stored matrix (`stride` columns).
    pub fn plain(data: &'a [f32], stride: usize) -> Self {
        Self {
            data,
            stride,
            transposed: false,
        }
    }

    /// The transpose of the stored matrix (`stride` columns as stored).
    pub fn transposed(data: &'a [f32], stride: usize) -> Self {
        Self {
            data,
            stride,
            transposed: true,
        }
    }

    /// (row stride, column stride) of the operand as used.
    fn strides(&self) -> (isize, isize) {
        let s = self.stride as isize;
        if self.transposed { (1, s) } else { (s, 1) }
    }

    /// Panics unless the operand, as used, holds a `rows` x `cols` matrix.
    fn check(&self, rows: usize, cols: usize, name: &str) {
        let (stored_rows, stored_cols) = if self.transposed {
            (cols, rows)
        } else {
            (rows, cols)
        };
        assert!(
            stored_cols <= self.stride
                && (stored_rows == 0
                    || self.data.len() >= (stored_rows - 1) * self.stride + stored_cols),
            "gemm: operand {name} is too small for {rows} x {cols}"
        );
    }
}

/// `c` (m x n, row-major, `m * n` values) = `a` (m x k) `b` (k x n) + `beta` `c`.
/// `beta` 0 ignores what `c` held (NaN included).
pub fn gemm(m: usize, k: usize, n: usize, a: Operand, b: Operand, beta: f32, c: &mut [f32]) {
    a.check(m, k, "a");
    b.check(k, n, "b");
    assert!(c.len() >= m * n, "gemm: c is too small for {m} x {n}");
    if m == 0 || n == 0 {
        return;
    }
    let (rsa, csa) = a.strides();
    let (rsb, csb) = b.strides();
    // SAFETY: `check` and the assert above bound every index the strides
    // reach: a is m x k, b is k x n, c is m x n with row stride n.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.data.as_ptr(),
            rsa,
            csa,
            b.data.as_ptr(),
            rsb,
            csb,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

impl<'a> Operand<'a> {
    /// Rows `from..` of the operand as used.
    fn rows_from(self, from: usize) -> Self {
        let offset = if self.transposed {
            from
        } else {
            from * self.stride
        };
        Self {
            data: &self.data[offset.min(self.data.len())..],
            ..self
        }
    }
}

/// Products at least this large (multiply-adds) are split in two.
const SPLIT_ABOVE: usize = 1 << 21;

/// [`gemm`] split into two halves of `c`'s rows run at once (`rayon::join`)
/// when the product is large. The split depends only on the sizes, and a
/// row's values do not depend on which half computes it, so the bytes are
/// the same at any thread count.
pub fn par_gemm(m: usize, k: usize, n: usize, a: Operand, b: Operand, beta: f32, c: &mut [f32]) {
    if m < 16 || m * k * n < SPLIT_ABOVE {
        return gemm(m, k, n, a, b, beta, c);
    }
    let top = m / 2;
    let (c_top, c_bottom) = c[..m * n].split_at_mut(top * n);
    rayon::join(
        || gemm(top, k, n, a, b, beta, c_top),
        || gemm(m - top, k, n, a.rows_from(top), b, beta, c_bottom),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        m: usize,
        k: usize,
        n: usize,
        a: &dyn Fn(usize, usize) -> f32,
        b: &dyn Fn(usize, usize) -> f32,
    ) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a(i, p) * b(p, j)).sum();
            }
        }
        c
    }

    #[test]
    fn every_transpose_matches_the_naive_product() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|v| (v as f32 * 0.37).sin()).collect();
        let at: Vec<f32> = (0..k * m).map(|v| (v as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|v| (v as f32 * 0.11).cos()).collect();
        let bt: Vec<f32> = (0..n * k).map(|v| (v as f32 * 0.11).cos()).collect();
        let cases = [
            (
                Operand::plain(&a, k),
                Operand::plain(&b, n),
                naive(m, k, n, &|i, p| a[i * k + p], &|p, j| b[p * n + j]),
            ),
            (
                Operand::transposed(&at, m),
                Operand::plain(&b, n),
                naive(m, k, n, &|i, p| at[p * m + i], &|p, j| b[p * n + j]),
            ),
            (
                Operand::plain(&a, k),
                Operand::transposed(&bt, k),
                naive(m, k, n, &|i, p| a[i * k + p], &|p, j| bt[j * k + p]),
            ),
        ];
        for (a, b, want) in cases {
            // beta 1 adds to what c holds.
            let mut c = vec![1.0; m * n];
            gemm(m, k, n, a, b, 1.0, &mut c);
            for (got, want) in c.iter().zip(&want) {
                assert!((got - want - 1.0).abs() < 1e-5, "{got} vs {want} + 1");
            }
            let mut c = vec![f32::NAN; m * n];
            gemm(m, k, n, a, b, 0.0, &mut c);
            for (got, want) in c.iter().zip(&want) {
                assert!((got - want).abs() < 1e-5, "{got} vs {want}");
            }
        }
    }

    /// Split or not, every row gets the same bytes, plain or transposed.
    #[test]
    fn the_split_product_equals_the_whole_one() {
        let (m, k, n) = (300, 90, 80);
        let a: Vec<f32> = (0..m * k).map(|v| (v as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|v| (v as f32 * 0.11).cos()).collect();
        for a_op in [Operand::plain(&a, k), Operand::transposed(&a, m)] {
            let mut whole = vec![0.5; m * n];
            gemm(m, k, n, a_op, Operand::plain(&b, n), 1.0, &mut whole);
            let mut split = vec![0.5; m * n];
            par_gemm(m, k, n, a_op, Operand::plain(&b, n), 1.0, &mut split);
            assert_eq!(whole, split);
        }
    }

    #[test]
    #[should_panic(expected = "operand b is too small")]
    fn a_short_operand_is_refused() {
        let mut c = vec![0.0; 4];
        gemm(
            2,
            3,
            2,
            Operand::plain(&[0.0; 6], 3),
            Operand::plain(&[0.0; 5], 2),
            0.0,
            &mut c,
        );
    }
}
