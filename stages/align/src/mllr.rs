//! Speaker adaptation of the model's means by MLLR (Leggetter & Woodland
//! 1995), after [`super::fmllr`]: one affine transform `mu' = W [mu; 1]` of
//! the Gaussian means per regression class, estimated from an alignment.
//!
//! Statistics, for every output dimension `i` and class: `G_i = sum_t sum_m
//! post_m / var_mi xi_m xi_m^T` and `k_i = sum_t sum_m post_m x_i / var_mi
//! xi_m`, with `xi_m = [mu_m; 1]` over the row's stream; row `i` of `W` is
//! `G_i^-1 k_i` (diagonal covariances make the rows independent).
//!
//! `W` is block-diagonal over the three streams, like the fMLLR transform.
//! fMLLR moves every Gaussian the same way; these transforms let silence
//! and speech move apart (HTK's and Kaldi's usual first regression split).
//! Measured with the demo-trained model on `data/unseen` after the four
//! fMLLR rounds (15.6 ms phone MAE, 72.8% within 20 ms): one class for
//! every state 14.6 ms / 74.4%, silence and speech 14.4 ms / 74.7%
//! (chosen), silence, sonorants and obstruents 15.8 ms / 72.1%; a second
//! round changes nothing; the demo itself stays at 8.4 ms.

// Index loops over rows and columns of small matrices read clearer here.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};

use super::features::{DIMS, NUM_CEPS};
use super::fmllr::{LOCAL, row_columns};
use super::gmm::DiagGmm;
use super::model::AcousticModel;

/// Frames a class needs for a block transform; below, only an offset.
pub const BLOCK_MIN_FRAMES: f64 = 1000.0;
/// Frames a class needs for an offset.
pub const BIAS_MIN_FRAMES: f64 = 100.0;

/// One regression class's mean transform, row-major `DIMS x LOCAL` over
/// the row's stream and the offset (the fMLLR transform's layout,
/// `fmllr::row_columns`).
#[derive(Debug, Clone, PartialEq)]
pub struct MeanTransform {
    w: Vec<f64>,
}

impl MeanTransform {
    pub fn identity() -> Self {
        let mut w = vec![0.0; DIMS * LOCAL];
        for i in 0..DIMS {
            w[i * LOCAL + i % NUM_CEPS] = 1.0;
        }
        Self { w }
    }

    fn apply(&self, mean: &mut [f32]) {
        let old = mean.to_vec();
        for i in 0..DIMS {
            let row = &self.w[i * LOCAL..(i + 1) * LOCAL];
            let xi = extended(&old, i);
            // The offset first, then the stream's columns in order.
            let acc = (0..NUM_CEPS).fold(row[NUM_CEPS], |acc, k| acc + row[k] * xi[k]);
            mean[i] = acc as f32;
        }
    }
}

/// `[mu; 1]` over row `i`'s columns ([`row_columns`]).
fn extended(mu: &[f32], i: usize) -> [f64; LOCAL] {
    row_columns(i).map(|col| if col < DIMS { f64::from(mu[col]) } else { 1.0 })
}

/// The statistics of one regression class, kept per Gaussian (its
/// occupancy and the sum of its posterior-weighted frames) so that `G_i`
/// and `k_i` are built once per Gaussian in [`Stats::estimate`], not once
/// per frame.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    pub frames: f64,
    /// State -> (occupancy per component, posterior-weighted frame sums,
    /// `components x DIMS`). Ordered, so sums run in the same order at any
    /// thread count.
    per_state: BTreeMap<usize, (Vec<f64>, Vec<f64>)>,
    scratch: Vec<f32>,
}

impl Stats {
    /// Add frame `x` (the features the model scores) aligned to `state`;
    /// `now` is that state as last adapted (for the posteriors).
    pub fn add(&mut self, state: usize, now: &DiagGmm, x: &[f32]) {
        self.frames += 1.0;
        let post = now.posteriors(x, &mut self.scratch);
        let (occ, sums) = self
            .per_state
            .entry(state)
            .or_insert_with(|| (vec![0.0; post.len()], vec![0.0; post.len() * DIMS]));
        for (m, &p) in post.iter().enumerate() {
            if p < 1e-5 {
                continue;
            }
            let p = f64::from(p);
            occ[m] += p;
            for (s, &v) in sums[m * DIMS..(m + 1) * DIMS].iter_mut().zip(x) {
                *s += p * f64::from(v);
            }
        }
    }

    /// `G_i` (upper triangle) and `k_i` of every row, from the unadapted
    /// `states`' means and variances.
    fn rows(&self, states: &[DiagGmm]) -> (Vec<f64>, Vec<f64>) {
        let mut g = vec![0.0; DIMS * LOCAL * LOCAL];
        let mut k = vec![0.0; DIMS * LOCAL];
        for (&state, (occ, sums)) in &self.per_state {
            let gmm = &states[state];
            for (m, &gamma) in occ.iter().enumerate() {
                if gamma == 0.0 {
                    continue;
                }
                let mu = &gmm.means[m * DIMS..(m + 1) * DIMS];
                for i in 0..DIMS {
                    let inv_var = 1.0 / f64::from(gmm.vars[m * DIMS + i]);
                    let xi = extended(mu, i);
                    let gi = &mut g[i * LOCAL * LOCAL..(i + 1) * LOCAL * LOCAL];
                    for r in 0..LOCAL {
                        let s = gamma * inv_var * xi[r];
                        for c in r..LOCAL {
                            gi[r * LOCAL + c] += s * xi[c];
                        }
                    }
                    let xo = inv_var * sums[m * DIMS + i];
                    for r in 0..LOCAL {
                        k[i * LOCAL + r] += xo * xi[r];
                    }
                }
            }
        }
        (g, k)
    }

    /// The class's transform of the unadapted `states` (indexed as in
    /// [`Stats::add`]): a block one with enough frames, an offset with
    /// fewer, identity with almost none.
    pub fn estimate(&self, states: &[DiagGmm]) -> MeanTransform {
        let mut t = MeanTransform::identity();
        if self.frames < BIAS_MIN_FRAMES {
            return t;
        }
        let blocks = self.frames >= BLOCK_MIN_FRAMES;
        let (g_all, k_all) = self.rows(states);
        for i in 0..DIMS {
            let g = &g_all[i * LOCAL * LOCAL..(i + 1) * LOCAL * LOCAL];
            let sym = |r: usize, c: usize| g[r.min(c) * LOCAL + r.max(c)];
            let k = |r: usize| k_all[i * LOCAL + r];
            // A block needs means that span the stream (G positive
            // definite); else the offset alone.
            let block = blocks
                .then(|| DMatrix::from_fn(LOCAL, LOCAL, sym).cholesky())
                .flatten()
                .map(|c| c.solve(&DVector::from_fn(LOCAL, |r, _| k(r))));
            match block {
                Some(w) => t.w[i * LOCAL..(i + 1) * LOCAL].copy_from_slice(w.as_slice()),
                None => {
                    // Unit scale, offset b = (k_b - g_mb) / g_bb.
                    let gbb = sym(NUM_CEPS, NUM_CEPS);
                    if gbb > 0.0 {
                        let own = i % NUM_CEPS;
                        t.w[i * LOCAL + NUM_CEPS] = (k(NUM_CEPS) - sym(own, NUM_CEPS)) / gbb;
                    }
                }
            }
        }
        t
    }
}

/// `model` with the means of every state in class `c` transformed by
/// `transforms[c]` (`class_of[state]`), ready to score.
pub fn adapt(
    model: &AcousticModel,
    class_of: &[usize],
    transforms: &[MeanTransform],
) -> AcousticModel {
    let mut m = model.clone();
    for (s, g) in m.states.iter_mut().enumerate() {
        let t = &transforms[class_of[s]];
        for mean in g.means.chunks_exact_mut(DIMS) {
            t.apply(mean);
        }
        g.refresh();
    }
    m.with_filler()
}

/// Regression classes: silence (0) and speech (1).
pub const CLASSES: usize = 2;

/// The regression class of every state of `model`: silence (`sil`'s
/// states, `sp`'s among them) or speech (every other state, tied triphone
/// states included).
pub fn state_classes(model: &AcousticModel) -> Vec<usize> {
    let sil = &model.phone_states[super::model::sil_phone()];
    (0..model.num_states())
        .map(|s| usize::from(!sil.contains(&s)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_core::rng::Rng;

    /// Frames from a GMM of 20 well-separated components whose means are
    /// `distort`ed, and that GMM with the clean means.
    fn distorted_frames(distort: impl Fn(usize, &[f32]) -> f32, n: usize) -> (DiagGmm, Vec<f32>) {
        const K: usize = 20;
        let mut rng = Rng::new(11);
        let means: Vec<f32> = (0..K * DIMS).map(|_| 4.0 * rng.normal() as f32).collect();
        let gmm = DiagGmm::new(vec![1.0 / K as f32; K], means.clone(), vec![1.0; K * DIMS]);
        let shifted: Vec<f32> = means
            .chunks_exact(DIMS)
            .flat_map(|m| (0..DIMS).map(|d| distort(d, m)).collect::<Vec<_>>())
            .collect();
        let mut frames = Vec::new();
        for t in 0..n {
            let m = t % K;
            for d in 0..DIMS {
                frames.push(shifted[m * DIMS + d] + 0.3 * rng.normal() as f32);
            }
        }
        (gmm, frames)
    }

    fn adapted_error(gmm: &DiagGmm, frames: &[f32], truth: impl Fn(usize, &[f32]) -> f32) -> f64 {
        let mut stats = Stats::default();
        for x in frames.chunks_exact(DIMS) {
            stats.add(0, gmm, x);
        }
        let t = stats.estimate(std::slice::from_ref(gmm));
        let mut err = 0.0;
        for m in gmm.means.chunks_exact(DIMS) {
            let mut adapted = m.to_vec();
            t.apply(&mut adapted);
            for d in 0..DIMS {
                err += f64::from((adapted[d] - truth(d, m)).abs());
            }
        }
        err / gmm.means.len() as f64
    }

    #[test]
    fn moves_the_means_to_the_speaker() {
        // A scale, an offset and a little mixing within each stream.
        let distort = |d: usize, m: &[f32]| {
            let next = d / NUM_CEPS * NUM_CEPS + (d + 1) % NUM_CEPS;
            1.3 * m[d] + 0.2 * m[next] + 0.5
        };
        let (gmm, frames) = distorted_frames(distort, 3000);
        let before: f64 = gmm
            .means
            .chunks_exact(DIMS)
            .flat_map(|m| (0..DIMS).map(move |d| f64::from((m[d] - distort(d, m)).abs())))
            .sum::<f64>()
            / gmm.means.len() as f64;
        let after = adapted_error(&gmm, &frames, distort);
        println!("mean abs error of the means {before:.3} -> {after:.3}");
        // Measured: 1.164 -> 0.016.
        assert!(after < 0.05 && after < before / 20.0, "{before} -> {after}");
    }

    #[test]
    fn little_audio_moves_the_means_by_an_offset_or_not_at_all() {
        let shift = |d: usize, m: &[f32]| m[d] + 0.8;
        // 500 frames: too few for blocks, enough for an offset.
        let (gmm, frames) = distorted_frames(shift, 500);
        let after = adapted_error(&gmm, &frames, shift);
        assert!(after < 0.05, "{after}");
        // 50 frames: nothing.
        let mut few = Stats::default();
        for x in frames.chunks_exact(DIMS).take(50) {
            few.add(0, &gmm, x);
        }
        assert_eq!(few.estimate(&[gmm]), MeanTransform::identity());
    }
}
