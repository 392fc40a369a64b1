//! Conditional flow matching (rectified flow) over windows of motion codes:
//! the config, the velocity network and its forward pass, the training loss
//! and (in `sample.rs`) the seeded Euler sampler. No file I/O and no randomness of its own:
//! noise, time draws and conditioning dropout come from the caller's
//! [`Rng`], so training and sampling repeat bit for bit.
//!
//! Rectified flow (Liu et al. 2022; the flow matching of GestureLSM): a
//! straight path from noise `x0 ~ N(0, I)` to data `x1`,
//! `x_t = (1 - t) x0 + t x1`, and a network trained to predict its velocity `x1 - x0` at
//! `(x_t, t, condition)`; sampling integrates that velocity from noise at
//! t = 0 to t = 1 in a fixed number of Euler steps. Unlike the BiLSTM's
//! squared error on the codes, which regresses to the mean of what could
//! have been done, the samples spread over the data's modes.
//!
//! The network: the noisy codes, the per-frame condition and the known
//! codes with their mask (a window's first frames, held to the window
//! before it: how long sequences are made without seams), concatenated,
//! through a pointwise convolution; a time embedding (sines and cosines of
//! t at geometric frequencies through two dense layers) added to every
//! frame; residual blocks of dilated 1-D convolutions over the window
//! (dilations 1, 2, 4, ...); a pointwise convolution back to the codes,
//! initialised at zero (the untrained flow predicts no motion).

use burn::module::Module;
use burn::nn::conv::Conv1d;
use burn::nn::{Linear, PaddingConfig1d};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::activation::sigmoid;
use super::dae::param;
use super::floats;
use super::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

mod conv;
mod sample;
use conv::conv;
pub use sample::SampleParams;

/// The network's shape and training regularisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlowConfig {
    /// Width of a frame's code (the DAE's bottleneck, 40).
    pub code: usize,
    /// Width of a frame's condition (audio, text features, word embeddings).
    pub condition: usize,
    /// Channels inside the network.
    pub hidden: usize,
    /// Residual blocks; block `i` has dilation `2^i`.
    pub blocks: usize,
    /// Kernel width of the blocks' convolutions (odd).
    pub kernel: usize,
    /// Frequencies of the time embedding (a sine and a cosine each).
    pub time_frequencies: usize,
    /// Share of training windows whose condition is zeroed (the
    /// unconditional flow classifier-free guidance needs).
    pub condition_dropout: f64,
    /// What the network's output is: the velocity `x1 - x0`, or the clean
    /// codes `x1` (the velocity then `(x1' - x_t) / (1 - t)`).
    pub predicts: Prediction,
    /// Frames at the start of a window the network may be given as known
    /// (the overlap with the window before: GestureLSM's seed frames);
    /// half the training windows get their own first frames so.
    pub seed_frames: usize,
}

impl Default for FlowConfig {
    fn default() -> Self {
        Self {
            code: 40,
            condition: 0,
            hidden: 128,
            blocks: 4,
            kernel: 5,
            time_frequencies: 16,
            condition_dropout: 0.1,
            predicts: Prediction::Clean,
            seed_frames: 8,
        }
    }
}

/// The network's target (see [`FlowConfig::predicts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// Rectified flow's own: the velocity of the straight path.
    Velocity,
    /// The clean codes (as MDM predicts the clean motion): the last Euler
    /// step lands on the network's estimate, so noise the network leaves
    /// uncancelled cannot remain as jitter.
    Clean,
}

/// The velocity network (see the module doc).
#[derive(Module, Debug)]
pub struct Flow {
    pub time1: Linear,
    pub time2: Linear,
    pub input: Conv1d,
    pub blocks: Vec<Conv1d>,
    pub output: Conv1d,
    /// Frequencies of the time embedding.
    frequencies: Vec<f32>,
    /// What `output` gives.
    #[module(skip)]
    predicts: Prediction,
}

/// `x * sigmoid(x)`.
fn silu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.clone() * sigmoid(x)
}

impl FlowConfig {
    /// (name, inputs, outputs, kernel, dilation) of every convolution, in
    /// forward order; the time layers are `time1`, `time2` before them.
    fn convolutions(&self) -> Vec<(String, usize, usize, usize, usize)> {
        let mut out = vec![(
            "input".to_string(),
            // Noisy codes, the condition, the known codes and where they are known.
            2 * self.code + self.condition + 1,
            self.hidden,
            1,
            1,
        )];
        for i in 0..self.blocks {
            out.push((
                format!("block{i}"),
                self.hidden,
                self.hidden,
                self.kernel,
                1 << i,
            ));
        }
        out.push(("output".into(), self.hidden, self.code, 1, 1));
        out
    }

    /// A fresh network: Glorot-uniform weights, zero biases, the output
    /// layer zero, drawn from `rng`.
    pub fn init(&self, rng: &mut Rng, device: &Device) -> Flow {
        let mut w = Weights::default();
        let mut glorot = |name: &str, shape: Vec<usize>, fan_in: usize, fan_out: usize| {
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt();
            let n = shape.iter().product();
            let values = (0..n)
                .map(|_| ((rng.uniform() * 2.0 - 1.0) * limit) as f32)
                .collect();
            w.insert(format!("{name}.weight"), shape, values);
        };
        let t = 2 * self.time_frequencies;
        glorot("time1", vec![t, self.hidden], t, self.hidden);
        glorot(
            "time2",
            vec![self.hidden, self.hidden],
            self.hidden,
            self.hidden,
        );
        for (name, i, o, k, _) in self.convolutions() {
            glorot(&name, vec![o, i, k], i * k, o * k);
        }
        let out = self.convolutions().pop().expect("the output layer");
        w.insert(
            "output.weight".into(),
            vec![out.2, out.1, 1],
            vec![0.0; out.1 * out.2],
        );
        for (name, width) in [("time1", self.hidden), ("time2", self.hidden)]
            .into_iter()
            .map(|(n, o)| (n.to_string(), o))
            .chain(self.convolutions().into_iter().map(|c| (c.0, c.2)))
        {
            w.insert(format!("{name}.bias"), vec![width], vec![0.0; width]);
        }
        self.build(&w, device)
            .expect("fresh weights have the config's shapes")
    }

    /// The network holding `w`, checked against this config's shapes.
    /// Param ids are fixed (two per layer, in forward order), so the
    /// optimizer's state stays valid across processes (a resumed fit).
    pub fn build(&self, w: &Weights, device: &Device) -> Result<Flow, WeightsError> {
        let mut id = 0u64;
        let mut next = || {
            id += 1;
            id
        };
        let t = 2 * self.time_frequencies;
        let mut dense = |name: &str, i: usize, o: usize| -> Result<Linear, WeightsError> {
            let weight = w.get(&format!("{name}.weight"), &[i, o])?;
            let bias = w.get(&format!("{name}.bias"), &[o])?;
            Ok(Linear {
                weight: param(next(), TensorData::new(weight.to_vec(), [i, o]), device),
                bias: Some(param(next(), TensorData::new(bias.to_vec(), [o]), device)),
            })
        };
        let time1 = dense("time1", t, self.hidden)?;
        let time2 = dense("time2", self.hidden, self.hidden)?;
        let mut convolutions = Vec::new();
        for (name, i, o, k, dilation) in self.convolutions() {
            let weight = w.get(&format!("{name}.weight"), &[o, i, k])?;
            let bias = w.get(&format!("{name}.bias"), &[o])?;
            // The window's length kept for any kernel (burn's `Same`
            // ignores the dilation): the extra frame of an even kernel on the right.
            let span = dilation * k.saturating_sub(1);
            convolutions.push(Conv1d {
                weight: param(next(), TensorData::new(weight.to_vec(), [o, i, k]), device),
                bias: Some(param(next(), TensorData::new(bias.to_vec(), [o]), device)),
                stride: 1,
                kernel_size: k,
                dilation,
                groups: 1,
                padding: PaddingConfig1d::Explicit(span / 2, span - span / 2),
            });
        }
        let output = convolutions.pop().expect("the output layer");
        let input = convolutions.remove(0);
        let frequencies = (0..self.time_frequencies)
            .map(|k| 1000f32.powf(k as f32 / (self.time_frequencies.max(2) - 1) as f32))
            .collect();
        Ok(Flow {
            time1,
            time2,
            input,
            blocks: convolutions,
            output,
            frequencies,
            predicts: self.predicts,
        })
    }
}

/// One value per window (`[batch]`) as `[batch, frames, width]`.
fn per_window(v: Tensor<1>, frames: usize, width: usize) -> Tensor<3> {
    let batch = v.dims()[0];
    v.reshape([batch, 1, 1])
        .repeat_dim(1, frames)
        .repeat_dim(2, width)
}

impl Flow {
    /// The velocity at noisy codes `x` (`[batch, frames, code]`), condition
    /// `condition` (`[batch, frames, condition]`), known codes `seed`
    /// (`[batch, frames, code + 1]`: the codes where known, else 0, and 1
    /// where known) and times `t` (`[batch]`, 0 = noise, 1 = data):
    /// `[batch, frames, code]`.
    pub fn velocity(
        &self,
        x: Tensor<3>,
        condition: Tensor<3>,
        seed: Tensor<3>,
        t: Tensor<1>,
    ) -> Tensor<3> {
        let out = self.network(x.clone(), condition, seed, t.clone());
        match self.predicts {
            Prediction::Velocity => out,
            Prediction::Clean => {
                let [_, frames, code] = x.dims();
                let t = per_window(t, frames, code);
                (out - x) / t.neg().add_scalar(1.0).clamp_min(1e-3)
            }
        }
    }

    /// The network's output at `(x, condition, seed, t)` (see
    /// [`FlowConfig::predicts`]).
    fn network(
        &self,
        x: Tensor<3>,
        condition: Tensor<3>,
        seed: Tensor<3>,
        t: Tensor<1>,
    ) -> Tensor<3> {
        let [batch, frames, _] = x.dims();
        let device = x.device();
        let k = self.frequencies.len();
        let f = Tensor::<2>::from_data(TensorData::new(self.frequencies.clone(), [1, k]), &device);
        let angles = t.reshape([batch, 1]).matmul(f);
        let embedding = Tensor::cat(vec![angles.clone().sin(), angles.cos()], 1);
        let e = silu(self.time2.forward(silu(self.time1.forward(embedding))));
        let hidden = e.dims()[1];
        let mut h = conv(&self.input, Tensor::cat(vec![x, condition, seed], 2))
            + e.reshape([batch, 1, hidden]).repeat_dim(1, frames);
        for block in &self.blocks {
            h = h.clone() + conv(block, silu(h));
        }
        conv(&self.output, silu(h))
    }

    /// The flow-matching loss of data codes `x1` under `condition` (both
    /// `[batch, frames, _]`): noise, times, the windows whose condition is
    /// dropped (`dropout`) and those given their first `seed_frames` codes
    /// (half) drawn from `rng`; the mean squared error of the predicted
    /// velocity against `x1 - x0` over each window's first `valid[b]`
    /// frames (the rest pad a short sentence; empty: every frame counts).
    pub fn loss(
        &self,
        x1: Tensor<3>,
        condition: Tensor<3>,
        valid: &[usize],
        (dropout, seed_frames): (f64, usize),
        rng: &mut Rng,
    ) -> Tensor<1> {
        let [batch, frames, code] = x1.dims();
        let width = condition.dims()[2];
        let device = x1.device();
        let mut noise = vec![0f32; batch * frames * code];
        rng.fill_normal(&mut noise);
        let x0 = Tensor::<3>::from_data(TensorData::new(noise, [batch, frames, code]), &device);
        // t ~ U(0, 1). GestureLSM draws Beta(2, 1.2), more of the training
        // near the data; Beta(2, 1) measured worse here (README).
        let times: Vec<f32> = (0..batch).map(|_| rng.uniform() as f32).collect();
        let keep: Vec<f32> = (0..batch)
            .map(|_| if rng.uniform() < dropout { 0.0 } else { 1.0 })
            .collect();
        let t = Tensor::<1>::from_data(TensorData::new(times, [batch]), &device);
        let t3 = per_window(t.clone(), frames, code);
        let keep = Tensor::<1>::from_data(TensorData::new(keep, [batch]), &device);
        let keep = per_window(keep, frames, width);
        let mut known = vec![0f32; batch * frames];
        for b in 0..batch {
            if rng.uniform() < 0.5 {
                known[b * frames..b * frames + seed_frames.min(frames)].fill(1.0);
            }
        }
        let known = Tensor::<3>::from_data(TensorData::new(known, [batch, frames, 1]), &device);
        let seed = Tensor::cat(
            vec![x1.clone() * known.clone().repeat_dim(2, code), known],
            2,
        );
        let xt = x0.clone() * (t3.clone().neg().add_scalar(1.0)) + x1.clone() * t3;
        let target = match self.predicts {
            Prediction::Velocity => x1 - x0,
            Prediction::Clean => x1,
        };
        let out = self.network(xt, condition * keep, seed, t);
        let squared = (out - target).powf_scalar(2.0);
        if valid.is_empty() {
            return squared.mean();
        }
        let mut counted = vec![0f32; batch * frames];
        for (b, &n) in valid.iter().enumerate().take(batch) {
            counted[b * frames..b * frames + n.min(frames)].fill(1.0);
        }
        let total = counted.iter().sum::<f32>().max(1.0) * code as f32;
        let counted = Tensor::<3>::from_data(TensorData::new(counted, [batch, frames, 1]), &device)
            .repeat_dim(2, code);
        (squared * counted).sum().div_scalar(total)
    }

    /// The weights as named flat arrays (dense `[inputs, outputs]`,
    /// convolutions `[outputs, inputs, kernel]`).
    pub fn weights(&self) -> Weights {
        let mut w = Weights::default();
        for (name, layer) in [("time1", &self.time1), ("time2", &self.time2)] {
            insert(&mut w, format!("{name}.weight"), layer.weight.val());
            let bias = layer.bias.as_ref().expect("every layer has a bias");
            insert(&mut w, format!("{name}.bias"), bias.val());
        }
        let convolutions = std::iter::once(&self.input)
            .chain(&self.blocks)
            .chain(std::iter::once(&self.output));
        let names = std::iter::once("input".to_string())
            .chain((0..self.blocks.len()).map(|i| format!("block{i}")))
            .chain(std::iter::once("output".to_string()));
        for (name, layer) in names.zip(convolutions) {
            insert(&mut w, format!("{name}.weight"), layer.weight.val());
            let bias = layer.bias.as_ref().expect("every layer has a bias");
            insert(&mut w, format!("{name}.bias"), bias.val());
        }
        w
    }
}

/// `t` into `w` as `name`, with its shape.
fn insert<const D: usize>(w: &mut Weights, name: String, t: Tensor<D>) {
    let dims = t.dims().to_vec();
    w.insert(name, dims, floats(t.into_data()));
}

#[cfg(test)]
mod tests {
    use super::super::cpu;
    use super::super::train::{self, Checkpoint, Hooks, PhaseSpec, Task, TrainParams};
    use super::*;

    fn small(condition: usize) -> FlowConfig {
        FlowConfig {
            code: 2,
            condition,
            hidden: 32,
            blocks: 2,
            kernel: 3,
            time_frequencies: 8,
            condition_dropout: 0.0,
            predicts: Prediction::Clean,
            seed_frames: 4,
        }
    }

    fn tensor3(values: Vec<f32>, shape: [usize; 3]) -> Tensor<3> {
        Tensor::<3>::from_data(TensorData::new(values, shape), &cpu())
    }

    #[test]
    fn a_fresh_flow_predicts_no_motion_and_its_weights_round_trip() {
        let c = small(1);
        let f = c.init(&mut Rng::new(1), &cpu());
        let x = tensor3(vec![0.5; 3 * 8 * 2], [3, 8, 2]);
        let cond = tensor3(vec![1.0; 3 * 8], [3, 8, 1]);
        let t = Tensor::<1>::from_data(TensorData::new(vec![0.2, 0.5, 0.9], [3]), &cpu());
        let v = f.network(x, cond, tensor3(vec![0.0; 3 * 8 * 3], [3, 8, 3]), t);
        assert_eq!(v.dims(), [3, 8, 2]);
        assert!(floats(v.into_data()).iter().all(|&x| x == 0.0));
        let w = f.weights();
        let again = c.build(&w, &cpu()).unwrap().weights();
        assert_eq!(w, again);
        assert!(c.build(&w, &cpu()).is_ok());
        assert!(small(2).build(&w, &cpu()).is_err());
        // No condition, and an even kernel: the window keeps its length.
        let c = FlowConfig {
            kernel: 4,
            ..small(0)
        };
        let f = c.init(&mut Rng::new(1), &cpu());
        let x = tensor3(vec![0.5; 2 * 7 * 2], [2, 7, 2]);
        let t = Tensor::<1>::from_data(TensorData::new(vec![0.1, 0.7], [2]), &cpu());
        let seed = tensor3(vec![0.0; 2 * 7 * 3], [2, 7, 3]);
        let v = f.network(x, tensor3(Vec::new(), [2, 7, 0]), seed, t);
        assert_eq!(v.dims(), [2, 7, 2]);
    }

    /// Windows of 8 frames whose condition is +1 or -1 and whose codes sit
    /// at the condition plus or minus 1 (a coin per window): two modes per
    /// condition, and their mean (the condition) is no sample at all.
    struct TwoModes {
        codes: Vec<f32>,
        conditions: Vec<f32>,
    }

    const FRAMES: usize = 8;

    impl TwoModes {
        fn new(rows: usize, rng: &mut Rng) -> Self {
            let (mut codes, mut conditions) = (Vec::new(), Vec::new());
            for _ in 0..rows {
                let c = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                let mode = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                for _ in 0..FRAMES {
                    conditions.push(c);
                    for _ in 0..2 {
                        codes.push(c + mode + 0.05 * (rng.uniform() as f32 - 0.5));
                    }
                }
            }
            Self { codes, conditions }
        }
    }

    struct FlowTask(TwoModes, FlowConfig);

    impl Task for FlowTask {
        type Model = Flow;
        fn train_rows(&self) -> usize {
            self.0.conditions.len() / FRAMES
        }
        fn batch_loss(
            &self,
            model: &Flow,
            _phase: usize,
            batch: &[usize],
            rng: &mut Rng,
            device: &Device,
        ) -> Tensor<1> {
            let (mut x, mut c) = (Vec::new(), Vec::new());
            for &r in batch {
                x.extend_from_slice(&self.0.codes[r * FRAMES * 2..(r + 1) * FRAMES * 2]);
                c.extend_from_slice(&self.0.conditions[r * FRAMES..(r + 1) * FRAMES]);
            }
            let n = batch.len();
            let x = Tensor::<3>::from_data(TensorData::new(x, [n, FRAMES, 2]), device);
            let c = Tensor::<3>::from_data(TensorData::new(c, [n, FRAMES, 1]), device);
            model.loss(
                x,
                c,
                &[],
                (self.1.condition_dropout, self.1.seed_frames),
                rng,
            )
        }
        fn dev_loss(&self, _: &Flow, _: usize) -> Option<f64> {
            None
        }
        fn weights(&self, model: &Flow) -> Weights {
            model.weights()
        }
        fn model_of(&self, w: &Weights, device: &Device) -> Result<Flow, WeightsError> {
            self.1.build(w, device)
        }
    }

    struct Quiet;
    impl Hooks for Quiet {
        fn checkpoint(&mut self, _: &Checkpoint) -> Result<(), String> {
            Ok(())
        }
    }

    #[test]
    fn samples_land_on_both_modes_not_on_their_mean_and_repeat_by_seed() {
        let config = small(1);
        let task = FlowTask(TwoModes::new(256, &mut Rng::new(7)), config.clone());
        let params = TrainParams {
            batch_size: 32,
            seed: 3,
            phases: vec![PhaseSpec {
                name: "flow".into(),
                epochs: 150,
                learning_rate: 3e-3,
                patience: 0,
            }],
            beta1: 0.9,
            weight_decay: 0.0,
        };
        let device = cpu().autodiff();
        let initial = config.init(&mut Rng::new(5), &device).weights();
        let trained = train::train(&task, &params, &initial, None, &device, &mut Quiet).unwrap();
        let flow = config.build(&trained.model.weights(), &cpu()).unwrap();
        let windows = 64;
        let cond = tensor3(vec![1.0; windows * FRAMES], [windows, FRAMES, 1]);
        let p = SampleParams::default();
        let draw = |seed: u64| {
            floats(
                flow.sample(cond.clone(), &p, &mut Rng::new(seed))
                    .into_data(),
            )
        };
        let (a, b) = (draw(11), draw(11));
        assert_eq!(a, b, "the same seed gives the same samples");
        assert_ne!(a, draw(12), "another seed gives others");
        // Each window's mean code against the modes at 0 and 2 (condition +1).
        let means: Vec<f32> = a
            .chunks(FRAMES * 2)
            .map(|w| w.iter().sum::<f32>() / w.len() as f32)
            .collect();
        let near = |m: f32| means.iter().filter(|&&x| (x - m).abs() < 0.4).count();
        let (low, high, middle) = (near(0.0), near(2.0), near(1.0));
        println!("windows near 0: {low}, near 2: {high}, near the mean 1: {middle} of {windows}");
        assert!(low >= windows / 5 && high >= windows / 5, "{means:?}");
        // A squared-error regression puts every window at the mean.
        assert!(middle <= windows / 4, "{means:?}");

        // 41 frames in windows of 8: overlaps of 4 known frames continue
        // each window's mode, independent windows (no overlap) jump
        // between modes where they meet.
        let long = |overlap: usize| -> Vec<f32> {
            let codes = flow.sample_long(&[1.0; 41], 1, (FRAMES, overlap), &p, &mut Rng::new(21));
            codes.chunks(2).map(|f| (f[0] + f[1]) / 2.0).collect()
        };
        let biggest_step = |x: &[f32]| {
            x.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f32::max)
        };
        let (held, independent) = (long(4), long(0));
        assert_eq!(held.len(), 41);
        println!(
            "largest frame-to-frame step: held overlaps {:.2}, independent windows {:.2}",
            biggest_step(&held),
            biggest_step(&independent)
        );
        assert!(biggest_step(&held) < 0.5, "{held:?}");
        assert!(biggest_step(&independent) > 1.0, "{independent:?}");
    }
}
