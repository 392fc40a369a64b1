//! Speaker adaptation by feature-space MLLR (constrained MLLR; Gales 1998,
//! the transform Kaldi's `gmm-est-fmllr` estimates and MFA 1.x applies
//! between its first and second alignment passes): one affine transform
//! `x' = A x + b` of a speaker's 39-D features that makes them likelier
//! under the acoustic model, estimated from a first alignment.
//!
//! Statistics (per speech frame, with the aligned state's component
//! posteriors): for every output dimension `i`, `G_i = sum g_i xi xi^T` and
//! `k_i = sum h_i xi`, where `xi = [x; 1]`, `g_i = sum_m post_m / var_mi` and
//! `h_i = sum_m post_m mean_mi / var_mi`. The rows of `W = [A b]` are then
//! updated in turn, each in closed form (the root of a quadratic in the
//! cofactor direction), which never lowers the auxiliary function.
//!
//! `A` is block-diagonal over the three streams (the cepstra, their deltas,
//! their delta-deltas: 13 x 13 each, HTK's block CMLLR), 546 parameters
//! where a full 39 x 40 transform has 1,560. Measured with the demo-trained
//! model on `data/unseen` (two 17 s files), phone boundary MAE after four
//! rounds: block 15.6 ms, full 17.2 ms, diagonal 26.4 ms, none 30.4 ms. With
//! little audio even the blocks overfit, so below [`BLOCK_MIN_FRAMES`] only
//! a scale and an offset per dimension are estimated (Kaldi's
//! `--fmllr-update-type=diag`), and below [`DIAG_MIN_FRAMES`] nothing.

// Index loops over rows and columns of small matrices read clearer here.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use super::features::{DIMS, NUM_CEPS};
use super::gmm::DiagGmm;

/// Extended feature size (`[x; 1]`).
const EXT: usize = DIMS + 1;
/// Entries a row may have: its stream's 13 columns and the offset.
pub(super) const LOCAL: usize = NUM_CEPS + 1;

/// The columns (of `[A b]`) row `i` may use: its stream's, then the offset.
pub(super) fn row_columns(i: usize) -> [usize; LOCAL] {
    let first = i / NUM_CEPS * NUM_CEPS;
    std::array::from_fn(|k| if k < NUM_CEPS { first + k } else { DIMS })
}
/// Frames a block-diagonal transform needs (10 s).
pub const BLOCK_MIN_FRAMES: f64 = 1000.0;
/// Frames a diagonal transform needs (1 s).
pub const DIAG_MIN_FRAMES: f64 = 100.0;

/// An affine feature transform, row-major `DIMS x (DIMS + 1)`: `[A b]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    pub w: Vec<f64>,
}

impl Transform {
    pub fn identity() -> Self {
        let mut w = vec![0.0; DIMS * EXT];
        for i in 0..DIMS {
            w[i * EXT + i] = 1.0;
        }
        Self { w }
    }

    pub fn is_identity(&self) -> bool {
        *self == Self::identity()
    }

    /// `feats` (`frames x DIMS`) transformed.
    pub fn apply(&self, feats: &[f32]) -> Vec<f32> {
        let mut out = Vec::with_capacity(feats.len());
        for x in feats.chunks_exact(DIMS) {
            for i in 0..DIMS {
                let row = &self.w[i * EXT..(i + 1) * EXT];
                let mut acc = row[DIMS];
                for j in 0..DIMS {
                    acc += row[j] * f64::from(x[j]);
                }
                out.push(acc as f32);
            }
        }
        out
    }

    fn a(&self) -> DMatrix<f64> {
        DMatrix::from_fn(DIMS, DIMS, |i, j| self.w[i * EXT + j])
    }
}

/// The sufficient statistics of one speaker.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    /// Frames counted.
    pub beta: f64,
    /// `k_i` over [`row_columns`], row-major `DIMS x LOCAL`.
    k: Vec<f64>,
    /// `G_i` over [`row_columns`], `DIMS` blocks of `LOCAL x LOCAL` (the
    /// upper triangle; the transform never uses the other entries).
    g: Vec<f64>,
    scratch: Vec<f32>,
}

impl Default for Stats {
    fn default() -> Self {
        Self {
            beta: 0.0,
            k: vec![0.0; DIMS * LOCAL],
            g: vec![0.0; DIMS * LOCAL * LOCAL],
            scratch: Vec::new(),
        }
    }
}

impl Stats {
    /// Add frame `x` (untransformed) aligned to `gmm`; the component
    /// posteriors come from `x_now`, the frame under the current transform.
    pub fn add(&mut self, gmm: &DiagGmm, x: &[f32], x_now: &[f32]) {
        let post = gmm.posteriors(x_now, &mut self.scratch);
        let mut gi = [0.0f64; DIMS];
        let mut hi = [0.0f64; DIMS];
        for (m, &p) in post.iter().enumerate() {
            if p < 1e-5 {
                continue;
            }
            let p = f64::from(p);
            for d in 0..DIMS {
                let inv = 1.0 / f64::from(gmm.vars[m * DIMS + d]);
                gi[d] += p * inv;
                hi[d] += p * inv * f64::from(gmm.means[m * DIMS + d]);
            }
        }
        self.beta += 1.0;
        for i in 0..DIMS {
            let cols = row_columns(i);
            let xi: [f64; LOCAL] = std::array::from_fn(|k| match cols[k] {
                DIMS => 1.0,
                col => f64::from(x[col]),
            });
            let k = &mut self.k[i * LOCAL..(i + 1) * LOCAL];
            for (kj, &xj) in k.iter_mut().zip(&xi) {
                *kj += hi[i] * xj;
            }
            let g = &mut self.g[i * LOCAL * LOCAL..(i + 1) * LOCAL * LOCAL];
            for r in 0..LOCAL {
                let s = gi[i] * xi[r];
                let row = &mut g[r * LOCAL..(r + 1) * LOCAL];
                for c in r..LOCAL {
                    row[c] += s * xi[c];
                }
            }
        }
    }

    /// The transform that maximises the auxiliary function, from `start`
    /// (the transform the posteriors were computed under) by `iterations`
    /// sweeps of row updates; `start` itself when there is too little data.
    pub fn estimate(&self, start: &Transform, iterations: usize) -> Transform {
        if self.beta < DIAG_MIN_FRAMES {
            return start.clone();
        }
        let blocks = self.beta >= BLOCK_MIN_FRAMES;
        let mut t = start.clone();
        for _ in 0..iterations {
            for i in 0..DIMS {
                // Cofactor row i of A, up to a scale (which cancels): row i
                // of inv(A)^T, i.e. column i of inv(A).
                let Some(inv) = t.a().try_inverse() else {
                    return start.clone();
                };
                // The row's free entries (indices into `row_columns`): its
                // stream's columns and the offset, or its own scale and the
                // offset.
                let cols = row_columns(i);
                let coords: Vec<usize> = if blocks {
                    (0..LOCAL).collect()
                } else {
                    vec![i % NUM_CEPS, NUM_CEPS]
                };
                let n = coords.len();
                let g = &self.g[i * LOCAL * LOCAL..(i + 1) * LOCAL * LOCAL];
                let sym = |r: usize, c: usize| g[r.min(c) * LOCAL + r.max(c)];
                let gm = DMatrix::from_fn(n, n, |r, c| sym(coords[r], coords[c]));
                let k = DVector::from_fn(n, |r, _| self.k[i * LOCAL + coords[r]]);
                let c = DVector::from_fn(n, |r, _| {
                    let col = cols[coords[r]];
                    if col < DIMS { inv[(col, i)] } else { 0.0 }
                });
                let Some(ginv) = gm.try_inverse() else {
                    continue;
                };
                let gc = &ginv * &c;
                let gk = &ginv * &k;
                let a = c.dot(&gc);
                let b = c.dot(&gk);
                if a <= 0.0 {
                    continue;
                }
                let disc = (b * b + 4.0 * a * self.beta).sqrt();
                let objective =
                    |alpha: f64| self.beta * (alpha * a + b).abs().ln() - 0.5 * alpha * alpha * a;
                let (r1, r2) = ((-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a));
                let alpha = if objective(r1) >= objective(r2) {
                    r1
                } else {
                    r2
                };
                let row = gc * alpha + gk;
                for (r, &local) in coords.iter().enumerate() {
                    t.w[i * EXT + cols[local]] = row[r];
                }
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_core::rng::Rng;

    #[test]
    fn undoes_an_affine_distortion() {
        // Frames drawn from a 2-component GMM, then scaled and shifted per
        // dimension and mixed a little within each stream: the estimate
        // should map them back (x' close to the clean frames).
        let mut rng = Rng::new(7);
        let means: Vec<f32> = (0..2 * DIMS).map(|i| (i % 5) as f32 - 2.0).collect();
        let gmm = DiagGmm::new(vec![0.5, 0.5], means.clone(), vec![1.0; 2 * DIMS]);
        let mut clean = Vec::new();
        for t in 0..3000 {
            let m = t % 2;
            for d in 0..DIMS {
                clean.push(means[m * DIMS + d] + rng.normal() as f32);
            }
        }
        let distorted: Vec<f32> = clean
            .chunks_exact(DIMS)
            .flat_map(|x| {
                (0..DIMS)
                    .map(|d| {
                        let next = d / NUM_CEPS * NUM_CEPS + (d + 1) % NUM_CEPS;
                        1.5 * x[d] + 0.1 * x[next] + 0.7
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut t = Transform::identity();
        for _ in 0..4 {
            let now = t.apply(&distorted);
            let mut stats = Stats::default();
            for (x, xn) in distorted.chunks_exact(DIMS).zip(now.chunks_exact(DIMS)) {
                stats.add(&gmm, x, xn);
            }
            t = stats.estimate(&t, 3);
        }
        let err = |x: &[f32]| {
            x.iter()
                .zip(&clean)
                .map(|(a, b)| f64::from((a - b).abs()))
                .sum::<f64>()
                / clean.len() as f64
        };
        let (before, after) = (err(&distorted), err(&t.apply(&distorted)));
        println!("mean abs error {before:.3} -> {after:.3}");
        // Measured: 0.918 before, 0.044 after (what is left is estimation
        // noise: 546 parameters from 3,000 frames).
        assert!(after < 0.1 && after < before / 10.0, "{before} -> {after}");
        // Too few frames: no change.
        let mut few = Stats::default();
        for x in distorted.chunks_exact(DIMS).take(50) {
            few.add(&gmm, x, x);
        }
        assert!(few.estimate(&Transform::identity(), 3).is_identity());
    }
}
