//! The gesture model of paper 2.4 (Figure 1): an encoder-decoder BiLSTM from
//! a window of input frames (text + audio features) to the motion code of
//! the window's centre frame. Config, burn module and forward passes; no
//! file I/O and no randomness of its own (weights and dropout masks come
//! from the caller's seeded [`Rng`]).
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
use super::dae::{floats, param};
use super::fgd::Norm;
use super::fused;
use super::weights::{Weights, WeightsError};
use crate::rng::Rng;

const EPS: f64 = 1e-5;

/// The network's shape (paper 2.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GestureNetConfig {
    /// Input values per frame (412: 382 text + 30 audio).
    pub input: usize,
    /// Frames per window, odd (31: the centre frame and 15 on each side).
    pub window: usize,
    /// Width of the per-step dense layer (512).
    pub dense: usize,
    /// Units of each LSTM direction (128).
    pub hidden: usize,
    /// Width of the context vector (128).
    pub context: usize,
    /// Output width: the DAE code (40).
    pub output: usize,
    /// Dropout rate after the per-step BatchNorm (0.5).
    pub dropout: f64,
    /// Which LSTM layer the network runs (not part of its shape, so never
    /// stored with it).
    #[serde(skip)]
    pub lstm: LstmImpl,
}

/// The LSTM layer a network runs: the same function, computed two ways.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LstmImpl {
    /// The fused layer where the device supports it
    /// ([`fused::supported`]: the ndarray backend), else per step.
    #[default]
    Auto,
    /// Per-step tensor ops under burn's autodiff, on any backend.
    Unfused,
}

impl LstmImpl {
    /// auto | unfused, as the command line spells it.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Self::Auto),
            "unfused" => Some(Self::Unfused),
            _ => None,
        }
    }
}

impl Default for GestureNetConfig {
    fn default() -> Self {
        Self {
            input: 412,
            window: 31,
            dense: 512,
            hidden: 128,
            context: 128,
            output: 40,
            dropout: 0.5,
            lstm: LstmImpl::Auto,
        }
    }
}

/// One LSTM direction: input projection (with the bias) and recurrent
/// projection, gates in PyTorch's order i, f, g, o.
#[derive(Module, Debug)]
pub struct Lstm {
    pub ih: Linear,
    pub hh: Linear,
}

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

/// What a layer's weights are, for shapes and initialisation.
#[derive(Clone, Copy)]
enum Kind {
    /// Dense (in, out), with bias.
    Dense(usize, usize),
    /// BatchNorm (channels).
    Norm(usize),
    /// One LSTM direction (in, hidden).
    Lstm(usize, usize),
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

impl GestureNetConfig {
    fn layers(&self) -> Vec<(&'static str, Kind)> {
        let (h, c) = (self.hidden, self.context);
        vec![
            ("front", Kind::Dense(self.input, self.dense)),
            ("norm", Kind::Norm(self.dense)),
            ("enc1_fw", Kind::Lstm(self.dense, h)),
            ("enc1_bw", Kind::Lstm(self.dense, h)),
            ("enc2_fw", Kind::Lstm(2 * h, h)),
            ("enc2_bw", Kind::Lstm(2 * h, h)),
            ("ctx", Kind::Dense(2 * h, c)),
            ("dec_fw", Kind::Lstm(c, h)),
            ("dec_bw", Kind::Lstm(c, h)),
            ("out", Kind::Dense(2 * h, self.output)),
        ]
    }

    /// Fresh weights, close to Keras's defaults for these layers: Glorot-
    /// uniform kernels and zero biases, forget-gate biases 1 (Keras's
    /// `unit_forget_bias`); the recurrent kernels Glorot-uniform too, where
    /// Keras draws them orthogonal (one uniform generator keeps the draw
    /// simple and seeded); BatchNorm scale 1, shift 0. Drawn from `rng`.
    pub fn init(&self, rng: &mut Rng) -> Weights {
        let mut w = Weights::default();
        let mut glorot = |i: usize, o: usize| -> Vec<f32> {
            let limit = (6.0 / (i + o) as f64).sqrt();
            (0..i * o)
                .map(|_| ((rng.uniform() * 2.0 - 1.0) * limit) as f32)
                .collect()
        };
        for (name, kind) in self.layers() {
            match kind {
                // The output layer starts at zero: the untrained model predicts
                // the training mean (0 in standardised codes), the baseline
                // training has to improve on, instead of random codes.
                Kind::Dense(i, o) if name == "out" => {
                    w.insert(format!("{name}.weight"), vec![i, o], vec![0.0; i * o]);
                    w.insert(format!("{name}.bias"), vec![o], vec![0.0; o]);
                }
                Kind::Dense(i, o) => {
                    w.insert(format!("{name}.weight"), vec![i, o], glorot(i, o));
                    w.insert(format!("{name}.bias"), vec![o], vec![0.0; o]);
                }
                Kind::Norm(c) => {
                    w.insert(format!("{name}.gamma"), vec![c], vec![1.0; c]);
                    w.insert(format!("{name}.beta"), vec![c], vec![0.0; c]);
                }
                Kind::Lstm(i, h) => {
                    w.insert(
                        format!("{name}.ih.weight"),
                        vec![i, 4 * h],
                        glorot(i, 4 * h),
                    );
                    w.insert(
                        format!("{name}.hh.weight"),
                        vec![h, 4 * h],
                        glorot(h, 4 * h),
                    );
                    let bias = (0..4 * h)
                        .map(|k| if (h..2 * h).contains(&k) { 1.0 } else { 0.0 })
                        .collect();
                    w.insert(format!("{name}.ih.bias"), vec![4 * h], bias);
                }
            }
        }
        w
    }

    /// The network holding `w`, checked against this config's shapes.
    /// Parameters get fixed ids in layer order (Adam's state survives a restart).
    pub fn build(&self, w: &Weights, device: &Device) -> Result<GestureNet, WeightsError> {
        let mut id = 0u64;
        let mut next = || {
            id += 1;
            id
        };
        let mut dense =
            |name: String, i: usize, o: usize, bias: bool| -> Result<Linear, WeightsError> {
                let weight = w.get(&format!("{name}.weight"), &[i, o])?;
                let weight = param(next(), TensorData::new(weight.to_vec(), [i, o]), device);
                let bias = if bias {
                    let b = w.get(&format!("{name}.bias"), &[o])?;
                    Some(param(next(), TensorData::new(b.to_vec(), [o]), device))
                } else {
                    None
                };
                Ok(Linear { weight, bias })
            };
        let mut dense_layers = Vec::new();
        let mut lstms = Vec::new();
        let mut norm = None;
        for (name, kind) in self.layers() {
            match kind {
                Kind::Dense(i, o) => dense_layers.push(dense(name.to_string(), i, o, true)?),
                Kind::Lstm(i, h) => lstms.push(Lstm {
                    ih: dense(format!("{name}.ih"), i, 4 * h, true)?,
                    hh: dense(format!("{name}.hh"), h, 4 * h, false)?,
                }),
                Kind::Norm(c) => {
                    let g = w.get(&format!("{name}.gamma"), &[c])?.to_vec();
                    let b = w.get(&format!("{name}.beta"), &[c])?.to_vec();
                    norm = Some((g, b, c));
                }
            }
        }
        let (g, b, c) = norm.expect("the config has a BatchNorm");
        // The norm's ids follow the front layer's, as in forward order.
        let norm = Norm {
            gamma: param(101, TensorData::new(g, [c]), device),
            beta: param(102, TensorData::new(b, [c]), device),
        };
        let [front, ctx, out] = <[Linear; 3]>::try_from(dense_layers).expect("three dense layers");
        let [enc1_fw, enc1_bw, enc2_fw, enc2_bw, dec_fw, dec_bw] =
            <[Lstm; 6]>::try_from(lstms).expect("six LSTM directions");
        Ok(GestureNet {
            front,
            norm,
            enc1_fw,
            enc1_bw,
            enc2_fw,
            enc2_bw,
            ctx,
            dec_fw,
            dec_bw,
            out,
            fused: self.lstm == LstmImpl::Auto && fused::supported(device),
        })
    }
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
mod tests {
    use super::*;
    use crate::models::gradient_check::along_random_direction;

    fn small() -> GestureNetConfig {
        GestureNetConfig {
            input: 6,
            window: 5,
            dense: 8,
            hidden: 4,
            context: 3,
            output: 2,
            dropout: 0.5,
            lstm: LstmImpl::Auto,
        }
    }

    fn window(c: &GestureNetConfig, n: usize, rng: &mut Rng, device: &Device) -> Vec<Tensor<2>> {
        (0..c.window)
            .map(|_| {
                let v: Vec<f32> = (0..n * c.input).map(|_| rng.normal() as f32).collect();
                Tensor::from_data(TensorData::new(v, [n, c.input]), device)
            })
            .collect()
    }

    #[test]
    fn weights_round_trip_and_the_output_has_the_codes_shape() {
        let c = GestureNetConfig::default();
        let device = crate::models::cpu();
        let w = c.init(&mut Rng::new(1));
        let net = c.build(&w, &device).unwrap();
        assert_eq!(net.weights(), w);
        let n_params: usize = w.0.values().map(|a| a.values.len()).sum();
        // 412x512 + 512 dense, 2 x 512 norm, the LSTMs, context and output.
        let lstm = |i: usize| i * 512 + 512 + 128 * 512;
        let want = 412 * 512
            + 512
            + 1024
            + 2 * lstm(512)
            + 2 * lstm(256)
            + 256 * 128
            + 128
            + 2 * lstm(128)
            + 256 * 40
            + 40;
        assert_eq!(n_params, want);
        let stats = NormStats {
            mean: vec![0.0; 512],
            var: vec![1.0; 512],
        };
        let y = net.forward(
            window(&c, 3, &mut Rng::new(2), &device),
            Pass::Infer(&stats),
        );
        assert_eq!(y.dims(), [3, 40]);
        // A wrong shape is refused, naming the tensor.
        let mut bad = w.clone();
        bad.insert("out.bias".into(), vec![41], vec![0.0; 41]);
        let e = c.build(&bad, &device).unwrap_err().to_string();
        assert!(e.contains("out.bias"), "{e}");
    }

    /// Every parameter's gradient of the network's L2 loss, and the output.
    fn grads_of(
        net: &GestureNet,
        c: &GestureNetConfig,
        x: &[Tensor<2>],
        masks: &[Vec<f32>],
    ) -> (Vec<f32>, Vec<(String, Vec<f32>)>) {
        let ad = crate::models::cpu().autodiff();
        let n = x[0].dims()[0];
        let steps = x
            .iter()
            .map(|t| Tensor::from_data(t.to_data(), &ad))
            .collect();
        let masks = masks
            .iter()
            .map(|m| Tensor::from_data(TensorData::new(m.clone(), [n, c.dense]), &ad))
            .collect();
        let y = net.forward(steps, Pass::Train(masks));
        let out = floats(y.clone().into_data());
        let grads = y.powi_scalar(2).sum().backward();
        let mut all = Vec::new();
        let mut put = |name: &str, p: &burn::module::Param<Tensor<2>>| {
            all.push((
                name.to_string(),
                floats(p.val().grad(&grads).expect("a gradient").into_data()),
            ));
        };
        put("front", &net.front.weight);
        for (name, l) in [
            ("enc1_fw", &net.enc1_fw),
            ("enc1_bw", &net.enc1_bw),
            ("enc2_fw", &net.enc2_fw),
            ("enc2_bw", &net.enc2_bw),
            ("dec_fw", &net.dec_fw),
            ("dec_bw", &net.dec_bw),
        ] {
            put(&format!("{name}.ih"), &l.ih.weight);
            put(&format!("{name}.hh"), &l.hh.weight);
        }
        put("ctx", &net.ctx.weight);
        put("out", &net.out.weight);
        let bias = net
            .enc2_bw
            .ih
            .bias
            .as_ref()
            .unwrap()
            .val()
            .grad(&grads)
            .unwrap();
        all.push(("enc2_bw.bias".into(), floats(bias.into_data())));
        let gamma = net.norm.gamma.val().grad(&grads).unwrap();
        all.push(("norm.gamma".into(), floats(gamma.into_data())));
        (out, all)
    }

    /// The fused layers compute the per-step network's function and
    /// gradients: every parameter's gradient within 1e-4 relative (L2).
    #[test]
    fn the_fused_layers_match_the_per_step_ones() {
        let mut c = small();
        c.window = 7;
        let ad = crate::models::cpu().autodiff();
        let mut w = c.init(&mut Rng::new(3));
        let (i, o) = (2 * c.hidden, c.output);
        let mut r = Rng::new(5);
        w.insert(
            "out.weight".into(),
            vec![i, o],
            (0..i * o).map(|_| (r.uniform() - 0.5) as f32).collect(),
        );
        let n = 5;
        let x = window(&c, n, &mut Rng::new(4), &crate::models::cpu());
        let masks: Vec<Vec<f32>> = (0..c.window)
            .map(|_| {
                let mut m = vec![1.0f32; n * c.dense];
                r.fill_mask(&mut m, 0.3, 1.0 / 0.7);
                m
            })
            .collect();
        let fused = c.build(&w, &ad).unwrap();
        assert!(fused.fused, "the ndarray backend runs the fused layer");
        let unfused = GestureNetConfig {
            lstm: LstmImpl::Unfused,
            ..c.clone()
        }
        .build(&w, &ad)
        .unwrap();
        assert!(!unfused.fused);
        let (yf, gf) = grads_of(&fused, &c, &x, &masks);
        let (yu, gu) = grads_of(&unfused, &c, &x, &masks);
        let rel = |a: &[f32], b: &[f32]| {
            let d: f64 = a.iter().zip(b).map(|(a, b)| f64::from(a - b).powi(2)).sum();
            let n: f64 = b.iter().map(|b| f64::from(*b).powi(2)).sum();
            (d / n.max(1e-30)).sqrt()
        };
        assert!(rel(&yf, &yu) < 1e-5, "outputs differ by {}", rel(&yf, &yu));
        for ((name, a), (_, b)) in gf.iter().zip(&gu) {
            assert!(b.iter().any(|v| *v != 0.0), "{name}: no gradient");
            assert!(
                rel(a, b) < 1e-4,
                "{name}: fused and per-step gradients differ by {}",
                rel(a, b)
            );
        }
        // Inference, batch statistics fixed.
        let stats = NormStats {
            mean: vec![0.1; c.dense],
            var: vec![0.8; c.dense],
        };
        let infer = |net: &GestureNet| {
            floats(
                net.valid()
                    .forward(x.clone(), Pass::Infer(&stats))
                    .into_data(),
            )
        };
        assert!(rel(&infer(&fused), &infer(&unfused)) < 1e-5);
    }

    /// Backpropagation through the whole network agrees with central finite
    /// differences on a small one (f32: a relative 2e-2 on the larger gradients).
    #[test]
    fn gradients_match_finite_differences() {
        let c = small();
        let cpu = crate::models::cpu();
        let ad = cpu.clone().autodiff();
        let mut w = c.init(&mut Rng::new(3));
        // The output layer starts at zero; give it values so that every
        // layer below it has a gradient to check.
        let (i, o) = (2 * c.hidden, c.output);
        let mut r = Rng::new(5);
        let out: Vec<f32> = (0..i * o).map(|_| (r.uniform() - 0.5) as f32).collect();
        w.insert("out.weight".into(), vec![i, o], out);
        let x = window(&c, 4, &mut Rng::new(4), &cpu);
        let target: Vec<f32> = (0..8).map(|k| k as f32 * 0.1).collect();
        let loss_of = |w: &Weights, device: &Device| -> Tensor<1> {
            let net = c.build(w, device).unwrap();
            let steps = x
                .iter()
                .map(|t| Tensor::from_data(t.to_data(), device))
                .collect();
            // Training pass (batch statistics), masks of ones: deterministic.
            let masks = (0..c.window)
                .map(|_| Tensor::ones([4, c.dense], device))
                .collect();
            let y = net.forward(steps, Pass::Train(masks));
            let t = Tensor::<2>::from_data(TensorData::new(target.clone(), [4, 2]), device);
            (y - t).powi_scalar(2).mean()
        };
        let net = c.build(&w, &ad).unwrap();
        let loss = {
            let steps = x
                .iter()
                .map(|t| Tensor::from_data(t.to_data(), &ad))
                .collect();
            let masks = (0..c.window)
                .map(|_| Tensor::ones([4, c.dense], &ad))
                .collect();
            let y = net.forward(steps, Pass::Train(masks));
            let t = Tensor::<2>::from_data(TensorData::new(target.clone(), [4, 2]), &ad);
            (y - t).powi_scalar(2).mean()
        };
        let grads = loss.backward();
        let grad_of = |p: &burn::module::Param<Tensor<2>>| -> Vec<f32> {
            floats(p.val().grad(&grads).expect("a gradient").into_data())
        };
        let checks = [
            ("front.weight", grad_of(&net.front.weight)),
            ("enc1_fw.hh.weight", grad_of(&net.enc1_fw.hh.weight)),
            ("enc2_bw.ih.weight", grad_of(&net.enc2_bw.ih.weight)),
            ("dec_fw.hh.weight", grad_of(&net.dec_fw.hh.weight)),
            ("out.weight", grad_of(&net.out.weight)),
        ];
        let value = |w: &Weights| f64::from(loss_of(w, &cpu).into_scalar::<f32>());
        // Directional derivatives along a random +-1 direction per tensor.
        let mut bad = Vec::new();
        let mut rng = Rng::new(5);
        for (name, analytic) in checks {
            let (along, numeric) = along_random_direction(&analytic, &mut rng, 1e-2, |step, d| {
                let mut w = w.clone();
                for (v, d) in w.0.get_mut(name).unwrap().values.iter_mut().zip(d) {
                    *v += step * d;
                }
                value(&w)
            });
            let rel = (numeric - along).abs() / along.abs().max(1e-9);
            if rel >= 2e-2 {
                bad.push(format!(
                    "{name}: backprop {along}, finite differences {numeric}"
                ));
            }
        }
        assert!(bad.is_empty(), "{}", bad.join("\n"));
    }
}
