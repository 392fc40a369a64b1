//! Diagonal-covariance Gaussian mixtures: log-likelihoods, sufficient
//! statistics from soft component posteriors, re-estimation with a variance
//! floor, and growth by splitting the heaviest components (Kaldi's mix-up).

// Index loops over parallel arrays (components x dimensions) read clearer here.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use super::features::DIMS;

const LOG_2PI: f64 = 1.837_877_066_409_345_3;

/// One state's output distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagGmm {
    pub weights: Vec<f32>,
    /// Component-major, `DIMS` per component.
    pub means: Vec<f32>,
    /// Variances, laid out like `means`.
    pub vars: Vec<f32>,
    #[serde(skip)]
    cache: Option<Cache>,
}

/// What the log-likelihood needs, derived from the parameters.
#[derive(Debug, Clone, PartialEq)]
struct Cache {
    gconst: Vec<f32>,
    half_inv_var: Vec<f32>,
}

impl DiagGmm {
    pub fn new(weights: Vec<f32>, means: Vec<f32>, vars: Vec<f32>) -> Self {
        let mut g = Self {
            weights,
            means,
            vars,
            cache: None,
        };
        g.refresh();
        g
    }

    pub fn components(&self) -> usize {
        self.weights.len()
    }

    /// Recompute the cached constants (after deserialising or editing).
    pub fn refresh(&mut self) {
        let mut gconst = Vec::with_capacity(self.components());
        let mut half_inv_var = Vec::with_capacity(self.vars.len());
        for k in 0..self.components() {
            let v = &self.vars[k * DIMS..(k + 1) * DIMS];
            let log_det: f64 = v.iter().map(|&x| f64::from(x).ln()).sum();
            gconst.push(
                (f64::from(self.weights[k]).ln() - 0.5 * (DIMS as f64 * LOG_2PI + log_det)) as f32,
            );
            half_inv_var.extend(v.iter().map(|&x| 0.5 / x));
        }
        self.cache = Some(Cache {
            gconst,
            half_inv_var,
        });
    }

    fn cache(&self) -> &Cache {
        self.cache.as_ref().expect("DiagGmm::refresh after loading")
    }

    /// Per-component log(weight * density) of `x`, written to `out`.
    fn component_logliks(&self, x: &[f32], out: &mut Vec<f32>) {
        let c = self.cache();
        out.clear();
        for k in 0..self.components() {
            let m = &self.means[k * DIMS..(k + 1) * DIMS];
            let h = &c.half_inv_var[k * DIMS..(k + 1) * DIMS];
            let mut acc = 0.0f32;
            for d in 0..DIMS {
                let diff = x[d] - m[d];
                acc += diff * diff * h[d];
            }
            out.push(c.gconst[k] - acc);
        }
    }

    /// The components' posteriors given `x`, in `scratch`.
    pub fn posteriors<'a>(&self, x: &[f32], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        self.component_logliks(x, scratch);
        let total = log_sum_exp(scratch);
        scratch.iter_mut().for_each(|l| *l = (*l - total).exp());
        scratch
    }

    /// log p(x).
    pub fn loglik(&self, x: &[f32], scratch: &mut Vec<f32>) -> f32 {
        self.component_logliks(x, scratch);
        log_sum_exp(scratch)
    }
}

fn log_sum_exp(v: &[f32]) -> f32 {
    let max = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !max.is_finite() {
        return max;
    }
    max + v.iter().map(|&x| (x - max).exp()).sum::<f32>().ln()
}

/// Sufficient statistics of one state's GMM.
#[derive(Debug, Clone, PartialEq)]
pub struct GmmStats {
    pub occ: Vec<f64>,
    pub sum: Vec<f64>,
    pub sum_sq: Vec<f64>,
}

impl GmmStats {
    pub fn new(components: usize) -> Self {
        Self {
            occ: vec![0.0; components],
            sum: vec![0.0; components * DIMS],
            sum_sq: vec![0.0; components * DIMS],
        }
    }

    pub fn total(&self) -> f64 {
        self.occ.iter().sum()
    }

    /// Add frame `x`, shared among `gmm`'s components by their posteriors.
    pub fn add(&mut self, gmm: &DiagGmm, x: &[f32], scratch: &mut Vec<f32>) {
        gmm.component_logliks(x, scratch);
        let total = log_sum_exp(scratch);
        for k in 0..gmm.components() {
            let post = f64::from((scratch[k] - total).exp());
            if post < 1e-5 {
                continue;
            }
            self.occ[k] += post;
            for d in 0..DIMS {
                let v = f64::from(x[d]);
                self.sum[k * DIMS + d] += post * v;
                self.sum_sq[k * DIMS + d] += post * v * v;
            }
        }
    }

    pub fn merge(&mut self, other: &GmmStats) {
        for (a, b) in self.occ.iter_mut().zip(&other.occ) {
            *a += b;
        }
        for (a, b) in self.sum.iter_mut().zip(&other.sum) {
            *a += b;
        }
        for (a, b) in self.sum_sq.iter_mut().zip(&other.sum_sq) {
            *a += b;
        }
    }
}

/// Maximum-likelihood update of `gmm` from `stats`: components with less
/// than `min_occ` frames are dropped (one always stays), variances floored
/// at `var_floor` (per dimension). None when the state saw no frames.
pub fn reestimate(
    gmm: &DiagGmm,
    stats: &GmmStats,
    min_occ: f64,
    var_floor: &[f64],
) -> Option<DiagGmm> {
    let total = stats.total();
    if total <= 0.0 {
        return None;
    }
    let best = (0..gmm.components())
        .max_by(|&a, &b| stats.occ[a].total_cmp(&stats.occ[b]))
        .unwrap_or(0);
    let keep: Vec<usize> = (0..gmm.components())
        .filter(|&k| stats.occ[k] >= min_occ || k == best)
        .filter(|&k| stats.occ[k] > 0.0)
        .collect();
    let kept: f64 = keep.iter().map(|&k| stats.occ[k]).sum();
    let (mut w, mut m, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for &k in &keep {
        let occ = stats.occ[k];
        w.push((occ / kept) as f32);
        for d in 0..DIMS {
            let mean = stats.sum[k * DIMS + d] / occ;
            let var = (stats.sum_sq[k * DIMS + d] / occ - mean * mean).max(var_floor[d]);
            m.push(mean as f32);
            v.push(var as f32);
        }
    }
    Some(DiagGmm::new(w, m, v))
}

/// Split the heaviest components until `gmm` has `target` of them: each
/// split halves the weight and moves the two means 0.2 standard deviations
/// apart along every dimension.
pub fn split_to(gmm: &DiagGmm, target: usize) -> DiagGmm {
    let (mut w, mut m, mut v) = (gmm.weights.clone(), gmm.means.clone(), gmm.vars.clone());
    while w.len() < target {
        let k = (0..w.len())
            .max_by(|&a, &b| w[a].total_cmp(&w[b]))
            .unwrap_or(0);
        w[k] /= 2.0;
        w.push(w[k]);
        for d in 0..DIMS {
            let sd = v[k * DIMS + d].sqrt() * 0.2;
            let mean = m[k * DIMS + d];
            m[k * DIMS + d] = mean + sd;
            m.push(mean - sd);
        }
        let var = v[k * DIMS..(k + 1) * DIMS].to_vec();
        v.extend(var);
    }
    DiagGmm::new(w, m, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(mean: f32) -> DiagGmm {
        DiagGmm::new(vec![1.0], vec![mean; DIMS], vec![1.0; DIMS])
    }

    #[test]
    fn loglik_of_a_standard_normal() {
        let g = unit(0.0);
        let mut s = Vec::new();
        let expect = -0.5 * DIMS as f64 * LOG_2PI;
        assert!((f64::from(g.loglik(&[0.0; DIMS], &mut s)) - expect).abs() < 1e-4);
        let one = expect - 0.5 * DIMS as f64;
        assert!((f64::from(g.loglik(&[1.0; DIMS], &mut s)) - one).abs() < 1e-3);
    }

    #[test]
    fn em_separates_two_clusters_after_a_split() {
        // Frames from N(-2, 0.25) and N(+3, 0.25), 1:3.
        let mut frames = Vec::new();
        for i in 0..400 {
            let jitter = ((i * 37 % 17) as f32 / 17.0 - 0.5) * 0.5;
            let c = if i % 4 == 0 { -2.0 } else { 3.0 };
            frames.push([c + jitter; DIMS]);
        }
        let floor = vec![1e-3; DIMS];
        let mut g = unit(0.0);
        let mut s = Vec::new();
        for it in 0..12 {
            if it == 1 {
                g = split_to(&g, 2);
            }
            let mut st = GmmStats::new(g.components());
            for f in &frames {
                st.add(&g, f, &mut s);
            }
            g = reestimate(&g, &st, 1.0, &floor).unwrap();
        }
        let mut means: Vec<(f32, f32)> =
            (0..2).map(|k| (g.means[k * DIMS], g.weights[k])).collect();
        means.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(
            (means[0].0 + 2.0).abs() < 0.05 && (means[1].0 - 3.0).abs() < 0.05,
            "{means:?}"
        );
        assert!((means[0].1 - 0.25).abs() < 0.01, "{means:?}");
    }

    #[test]
    fn variance_floor_and_empty_states() {
        let g = unit(1.0);
        let mut st = GmmStats::new(1);
        let mut s = Vec::new();
        for _ in 0..10 {
            st.add(&g, &[1.0; DIMS], &mut s);
        }
        let r = reestimate(&g, &st, 1.0, &[0.5; DIMS]).unwrap();
        assert!(r.vars.iter().all(|&v| (v - 0.5).abs() < 1e-6));
        assert!(reestimate(&g, &GmmStats::new(1), 1.0, &[0.5; DIMS]).is_none());
    }
}
