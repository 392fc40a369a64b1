//! Sampling the flow: seeded noise integrated to codes in a fixed number of
//! Euler steps, one window or a sequence of any length in overlapping
//! windows that each continue the frames already made.

use burn::tensor::{Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::super::floats;
use super::Flow;
use gesture_core::rng::Rng;

/// How sampling runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleParams {
    /// Euler steps from noise to codes.
    pub steps: usize,
    /// Classifier-free guidance: the velocity `u + w (c - u)` of the
    /// unconditional `u` and conditional `c` ones; 1 is the conditional
    /// flow alone (one network pass per step).
    pub guidance: f64,
}

impl Default for SampleParams {
    fn default() -> Self {
        Self {
            steps: 20,
            guidance: 1.0,
        }
    }
}

impl Flow {
    /// Codes for `condition` (`[batch, frames, condition]`): noise from
    /// `rng` integrated to t = 1 in `p.steps` Euler steps.
    pub fn sample(&self, condition: Tensor<3>, p: &SampleParams, rng: &mut Rng) -> Tensor<3> {
        self.sample_held(condition, &[], p, rng)
    }

    /// [`Self::sample`] with the first frames of every window given as
    /// `known` (`held frames x code`, at most the config's `seed_frames`):
    /// the network continues them, and they are the output's first frames.
    fn sample_held(
        &self,
        condition: Tensor<3>,
        known: &[f32],
        p: &SampleParams,
        rng: &mut Rng,
    ) -> Tensor<3> {
        let [batch, frames, _] = condition.dims();
        let code = self.output.weight.dims()[0];
        let device = condition.device();
        let mut noise = vec![0f32; batch * frames * code];
        rng.fill_normal(&mut noise);
        let held = (known.len() / code.max(1)).min(frames);
        let mut seed = vec![0f32; batch * frames * (code + 1)];
        for b in 0..batch {
            for f in 0..held {
                let at = (b * frames + f) * (code + 1);
                seed[at..at + code].copy_from_slice(&known[f * code..(f + 1) * code]);
                seed[at + code] = 1.0;
            }
        }
        let seed =
            Tensor::<3>::from_data(TensorData::new(seed, [batch, frames, code + 1]), &device);
        let steps = p.steps.max(1);
        let unconditional = condition.zeros_like();
        let mut x = Tensor::<3>::from_data(TensorData::new(noise, [batch, frames, code]), &device);
        for i in 0..steps {
            let now = i as f32 / steps as f32;
            let t = Tensor::<1>::from_data(TensorData::new(vec![now; batch], [batch]), &device);
            let mut v = self.velocity(x.clone(), condition.clone(), seed.clone(), t.clone());
            if p.guidance != 1.0 {
                let u = self.velocity(x.clone(), unconditional.clone(), seed.clone(), t);
                v = u.clone() + (v - u).mul_scalar(p.guidance as f32);
            }
            x = x + v.div_scalar(steps as f32);
        }
        if held == 0 {
            return x;
        }
        // The known frames exactly as given.
        let mask = seed.clone().narrow(2, code, 1).repeat_dim(2, code);
        x * mask.clone().neg().add_scalar(1.0) + seed.narrow(2, 0, code)
    }

    /// Codes (`frames x code`, row-major) for a sequence of any length,
    /// its condition `frames x width`: windows of `window` frames (the last
    /// one cut short; sampled at the full length over its last frame's
    /// condition repeated), each starting `window - overlap` frames after the one
    /// before and sampled with the `overlap` frames it shares with what is
    /// already made given as known (`sample_held`; the overlap at
    /// most the config's `seed_frames`, which the network learnt to
    /// continue): no seam where two windows meet.
    pub fn sample_long(
        &self,
        condition: &[f32],
        width: usize,
        (window, overlap): (usize, usize),
        p: &SampleParams,
        rng: &mut Rng,
    ) -> Vec<f32> {
        let code = self.output.weight.dims()[0];
        let frames = condition.len() / width.max(1);
        let window = window.max(1);
        let hop = window - overlap.min(window - 1);
        let device = self.output.weight.device();
        let mut out: Vec<f32> = Vec::with_capacity(frames * code);
        let mut start = 0;
        while out.len() < frames * code {
            let begin = start;
            let len = window.min(frames - begin);
            let held = out.len() / code - begin;
            // A short window padded to the full one by repeating its last
            // frame, as training pads a short sentence.
            let mut c = condition[begin * width..(begin + len) * width].to_vec();
            for _ in len..window {
                c.extend_from_within((len - 1) * width..len * width);
            }
            let c = Tensor::<3>::from_data(TensorData::new(c, [1, window, width]), &device);
            let known = out[begin * code..].to_vec();
            let x = floats(self.sample_held(c, &known, p, rng).into_data());
            out.extend_from_slice(&x[held * code..len * code]);
            start = begin + hop;
        }
        out
    }
}
