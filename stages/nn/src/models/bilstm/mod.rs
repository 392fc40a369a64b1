//! The gesture model of paper 2.4 (Figure 1): an encoder-decoder BiLSTM from
//! a window of input frames (text + audio features) to the motion code of
//! the window's centre frame. Config, burn module and forward passes; no
//! file I/O and no randomness of its own (weights and dropout masks come
//! from the caller's seeded [`Rng`](gesture_core::rng::Rng)).
//!
//! Per time step: Dense `dense` + ReLU, BatchNorm, Dropout. Encoder: two
//! BiLSTM layers of `hidden` units. Context: the last forward and the first
//! backward hidden state of the second layer, through Dense `context` +
//! tanh. Decoder: a BiLSTM of `hidden` units reading the context at every
//! step; its two directions' states at the centre step through Dense
//! `output`, linear. (The paper leaves this wiring open; the README says
//! why this reading.)
//!
//! A window arrives as one `[batch, input]` tensor per time step, and every
//! step stays its own tensor through the network: slicing a time-stacked
//! tensor under autodiff zero-fills a whole copy per slice in the backward
//! pass, which grows with the square of the window (issue 16's profile).
//! BatchNorm's statistics are therefore summed over the steps rather than
//! taken from one stacked tensor.

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::activation::{sigmoid, tanh};
use super::fgd::Norm;
use super::floats;
use super::fused;
pub use super::lstm::Lstm;
use super::weights::Weights;

mod config;
pub use config::{GestureNetConfig, LstmImpl};

const EPS: f64 = 1e-5;

/// Every layer, in forward order.
#[derive(Module, Debug)]
pub struct GestureNet {
    pub front: Linear,
    pub norm: Norm,
    pub enc1_fw: Lstm,
    pub enc1_bw: Lstm,
    pub enc2_fw: Lstm,
    pub enc2_bw: Lstm,
    pub ctx: Linear,
    pub dec_fw: Lstm,
    pub dec_bw: Lstm,
    pub out: Linear,
    /// Whether the LSTM layers run fused ([`fused`]).
    pub fused: bool,
}

/// Per-channel mean and (biased) variance of the BatchNorm's input, for
/// inference (measured on training frames after training).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormStats {
    pub mean: Vec<f32>,
    pub var: Vec<f32>,
}

/// How a forward pass runs.
pub enum Pass<'a> {
    /// Training: BatchNorm by the batch's statistics; one dropout mask
    /// (`[batch, dense]`, 0 or 1/(1-p)) per time step.
    Train(Vec<Tensor<2>>),
    /// Inference: BatchNorm by fixed statistics, no dropout.
    Infer(&'a NormStats),
}

impl Lstm {
    /// Run over `xs` (their input projections `ih(x)` already applied) in
    /// `order`, returning every step's hidden state, indexed like `xs`.
    fn run(&self, xs: &[Tensor<2>], order: impl Iterator<Item = usize>) -> Vec<Option<Tensor<2>>> {
        let n = xs[0].dims()[0];
        let hidden = self.hh.weight.dims()[0];
        let device = xs[0].device();
        let mut h = Tensor::<2>::zeros([n, hidden], &device);
        let mut c = Tensor::<2>::zeros([n, hidden], &device);
        let mut out = vec![None; xs.len()];
        for t in order {
            let g = xs[t].clone() + self.hh.forward(h);
            let [i, f, gg, o] = <[Tensor<2>; 4]>::try_from(g.chunk(4, 1)).expect("four gates");
            c = sigmoid(f) * c + sigmoid(i) * tanh(gg);
            h = sigmoid(o) * tanh(c.clone());
            out[t] = Some(h.clone());
        }
        out
    }
}

/// The inference statistics as `[1, channels]` mean and variance.
fn infer_stats(s: &NormStats, device: &Device) -> (Tensor<2>, Tensor<2>) {
    let c = s.mean.len();
    (
        Tensor::<2>::from_data(TensorData::new(s.mean.clone(), [1, c]), device),
        Tensor::<2>::from_data(TensorData::new(s.var.clone(), [1, c]), device),
    )
}

/// Both directions of a BiLSTM layer over every step: `[fw_t, bw_t]` per step.
fn bidirectional(fw: &Lstm, bw: &Lstm, xs: &[Tensor<2>]) -> Vec<Tensor<2>> {
    let pf: Vec<Tensor<2>> = xs.iter().map(|x| fw.ih.forward(x.clone())).collect();
    let pb: Vec<Tensor<2>> = xs.iter().map(|x| bw.ih.forward(x.clone())).collect();
    let f = fw.run(&pf, 0..xs.len());
    let b = bw.run(&pb, (0..xs.len()).rev());
    f.into_iter()
        .zip(b)
        .map(|(f, b)| Tensor::cat(vec![f.expect("every step"), b.expect("every step")], 1))
        .collect()
}

impl GestureNet {
    /// The per-step front (Dense + ReLU), before its BatchNorm.
    pub fn front(&self, x: Tensor<2>) -> Tensor<2> {
        let y = if self.fused {
            fused::dense(x, &self.front)
        } else {
            self.front.forward(x)
        };
        burn::tensor::activation::relu(y)
    }

    /// One window (`steps[t]`: `[batch, input]`) -> the centre frame's code
    /// `[batch, output]`.
    pub fn forward(&self, steps: Vec<Tensor<2>>, pass: Pass<'_>) -> Tensor<2> {
        // The fused decoder runs both directions the same number of steps,
        // which an odd window (every window the model is built for) gives.
        if self.fused && steps.len() % 2 == 1 {
            self.forward_fused(steps, pass)
        } else {
            self.forward_per_step(steps, pass)
        }
    }

    /// [`Self::forward`] with the fused layers: the window stacked into one
    /// `[steps * batch, _]` tensor from the front to the decoder.
    fn forward_fused(&self, steps: Vec<Tensor<2>>, pass: Pass<'_>) -> Tensor<2> {
        let t_len = steps.len();
        let n = steps[0].dims()[0];
        let x = Tensor::cat(steps, 0);
        let normed = match pass {
            Pass::Train(masks) => {
                fused::front_train(x, &self.front, &self.norm, Tensor::cat(masks, 0))
            }
            Pass::Infer(s) => {
                let front = self.front(x);
                let (mean, var) = infer_stats(s, &front.device());
                let (scale, shift) = self.norm_affine(var);
                (front - mean) * scale + shift
            }
        };
        let h1 = fused::bilstm(normed, &self.enc1_fw, &self.enc1_bw, t_len);
        let h2 = fused::bilstm(h1, &self.enc2_fw, &self.enc2_bw, t_len);
        let hidden = self.enc2_fw.hh.weight.dims()[0];
        let last_fw = h2.clone().slice([(t_len - 1) * n..t_len * n, 0..hidden]);
        let first_bw = h2.slice([0..n, hidden..2 * hidden]);
        let context = tanh(self.ctx.forward(Tensor::cat(vec![last_fw, first_bw], 1)));
        // Both decoder directions run from a window end to the centre over
        // the same context: centre + 1 steps each (the window is odd), the
        // forward one ending at its last step, the backward one at its first.
        let reach = t_len / 2 + 1;
        let d = fused::bilstm(
            context.repeat_dim(0, reach),
            &self.dec_fw,
            &self.dec_bw,
            reach,
        );
        let at_centre = Tensor::cat(
            vec![
                d.clone().slice([(reach - 1) * n..reach * n, 0..hidden]),
                d.slice([0..n, hidden..2 * hidden]),
            ],
            1,
        );
        self.out.forward(at_centre)
    }

    /// The BatchNorm as `x * scale + shift` (after subtracting the mean),
    /// `[1, channels]` each, for the variance `var`.
    fn norm_affine(&self, var: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let scale = var.add_scalar(EPS).sqrt().recip() * self.norm.gamma.val().unsqueeze_dim(0);
        (scale, self.norm.beta.val().unsqueeze_dim(0))
    }

    /// [`Self::forward`] with per-step tensor ops (any backend).
    fn forward_per_step(&self, steps: Vec<Tensor<2>>, pass: Pass<'_>) -> Tensor<2> {
        let t_len = steps.len();
        let centre = t_len / 2;
        let fronts: Vec<Tensor<2>> = steps.into_iter().map(|x| self.front(x)).collect();
        let (mean, var) = match &pass {
            Pass::Train(_) => {
                // Statistics over batch x steps, summed step by step.
                let rows = (fronts[0].dims()[0] * t_len) as f64;
                let sum = fronts
                    .iter()
                    .map(|f| f.clone().sum_dim(0))
                    .reduce(|a, b| a + b)
                    .expect("a window has steps");
                let mean = sum.div_scalar(rows);
                let sq = fronts
                    .iter()
                    .map(|f| (f.clone() - mean.clone()).powi_scalar(2).sum_dim(0))
                    .reduce(|a, b| a + b)
                    .expect("a window has steps");
                (mean, sq.div_scalar(rows))
            }
            Pass::Infer(s) => infer_stats(s, &fronts[0].device()),
        };
        let (scale, shift) = self.norm_affine(var);
        let masks = match pass {
            Pass::Train(m) => m.into_iter().map(Some).collect(),
            Pass::Infer(_) => vec![None; t_len],
        };
        let normed: Vec<Tensor<2>> = fronts
            .into_iter()
            .zip(masks)
            .map(|(f, m)| {
                let y = (f - mean.clone()) * scale.clone() + shift.clone();
                match m {
                    Some(m) => y * m,
                    None => y,
                }
            })
            .collect();
        let h1 = bidirectional(&self.enc1_fw, &self.enc1_bw, &normed);
        let h2 = bidirectional(&self.enc2_fw, &self.enc2_bw, &h1);
        // Context: the second layer's last forward and first backward states.
        let hidden = self.enc2_fw.hh.weight.dims()[0];
        let last_fw = h2[t_len - 1].clone().narrow(1, 0, hidden);
        let first_bw = h2[0].clone().narrow(1, hidden, hidden);
        let context = tanh(self.ctx.forward(Tensor::cat(vec![last_fw, first_bw], 1)));
        // The decoder reads the same context at every step: project it once,
        // and run each direction only as far as the centre.
        let pf = self.dec_fw.ih.forward(context.clone());
        let pb = self.dec_bw.ih.forward(context);
        let f = self.dec_fw.run(&vec![pf; t_len], 0..=centre);
        let b = self.dec_bw.run(&vec![pb; t_len], (centre..t_len).rev());
        let at_centre = Tensor::cat(
            vec![
                f[centre].clone().expect("forward reached the centre"),
                b[centre].clone().expect("backward reached the centre"),
            ],
            1,
        );
        self.out.forward(at_centre)
    }

    /// The weights as named arrays (the names of [`GestureNetConfig::init`]).
    pub fn weights(&self) -> Weights {
        let mut w = Weights::default();
        let put_linear = |w: &mut Weights, name: String, l: &Linear| {
            let weight = l.weight.val();
            w.insert(
                format!("{name}.weight"),
                weight.dims().to_vec(),
                floats(weight.into_data()),
            );
            if let Some(b) = &l.bias {
                let b = b.val();
                w.insert(
                    format!("{name}.bias"),
                    b.dims().to_vec(),
                    floats(b.into_data()),
                );
            }
        };
        put_linear(&mut w, "front".into(), &self.front);
        put_linear(&mut w, "ctx".into(), &self.ctx);
        put_linear(&mut w, "out".into(), &self.out);
        for (name, l) in [
            ("enc1_fw", &self.enc1_fw),
            ("enc1_bw", &self.enc1_bw),
            ("enc2_fw", &self.enc2_fw),
            ("enc2_bw", &self.enc2_bw),
            ("dec_fw", &self.dec_fw),
            ("dec_bw", &self.dec_bw),
        ] {
            put_linear(&mut w, format!("{name}.ih"), &l.ih);
            put_linear(&mut w, format!("{name}.hh"), &l.hh);
        }
        let g = self.norm.gamma.val();
        w.insert(
            "norm.gamma".into(),
            g.dims().to_vec(),
            floats(g.into_data()),
        );
        let b = self.norm.beta.val();
        w.insert("norm.beta".into(), b.dims().to_vec(), floats(b.into_data()));
        w
    }
}

#[cfg(test)]
mod tests;
