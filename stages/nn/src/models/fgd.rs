//! The FGD's convolutional autoencoder (Yoon et al. 2020, as GENEA's
//! numerical evaluations use it): windows of `window` frames of joint
//! positions -> a `feature`-wide embedding -> the window again. The encoder's
//! output is the feature space of the Frechet Gesture Distance.
//!
//! Encoder: Conv1d dim->32 k3, BN, LeakyReLU(0.2); Conv1d 32->64 k3, BN,
//! LeakyReLU(0.2); Conv1d 64->64 k4 stride 2, BN, LeakyReLU(0.2); Conv1d
//! 64->32 k3; flatten; Linear 256, BN; Linear 128, BN; Linear `feature`.
//! Decoder: Linear 64, BN; Linear 4 x window; as [4, window]: ConvTranspose1d
//! 4->32 k3, BN, LeakyReLU(0.2); ConvTranspose1d 32->32 k3, BN,
//! LeakyReLU(0.2); Conv1d 32->32 k3; Conv1d 32->dim k3. The reference's
//! `LeakyReLU(True)` after the linear layers' BNs has slope 1.0, a no-op, so
//! it is left out.
//!
//! BatchNorm normalises by the batch's statistics while training; at
//! inference by fixed statistics ([`NormStats`]) measured once after
//! training on the training windows, so that no forward pass mutates state.
//! No file I/O, no randomness of its own.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::leaky_relu;
use burn::tensor::module::{batch_norm, batch_norm_train};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::dae::param;
use super::floats;
use super::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

/// The network's shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FgdConfig {
    /// Values per frame: 3 per joint (42 for GENEA's 14 joints).
    pub dim: usize,
    /// Frames per window (GENEA: 60; 30 and 90 also work).
    pub window: usize,
    /// Width of the embedding (32).
    pub feature: usize,
}

const EPS: f64 = 1e-5;
const SLOPE: f64 = 0.2;

/// A 1-D convolution (or transposed convolution) with bias.
#[derive(Module, Debug)]
pub struct Conv {
    /// `[out, in, k]` (transposed: `[in, out, k]`).
    pub weight: Param<Tensor<3>>,
    pub bias: Param<Tensor<1>>,
}

/// A BatchNorm's learned scale and shift.
#[derive(Module, Debug)]
pub struct Norm {
    pub gamma: Param<Tensor<1>>,
    pub beta: Param<Tensor<1>>,
}

/// Every layer, by name (`c*`: encoder convolutions, `l*`: encoder linear,
/// `m*`: decoder linear, `t*`: decoder transposed convolutions, `d*`:
/// decoder convolutions, `n*`: BatchNorms in forward order).
#[derive(Module, Debug)]
pub struct FgdNet {
    pub c1: Conv,
    pub n1: Norm,
    pub c2: Conv,
    pub n2: Norm,
    pub c3: Conv,
    pub n3: Norm,
    pub c4: Conv,
    pub l1: Linear,
    pub n4: Norm,
    pub l2: Linear,
    pub n5: Norm,
    pub l3: Linear,
    pub m1: Linear,
    pub n6: Norm,
    pub m2: Linear,
    pub t1: Conv,
    pub n7: Norm,
    pub t2: Conv,
    pub n8: Norm,
    pub d1: Conv,
    pub d2: Conv,
}

/// Kinds of layer, for shapes and initialisation.
#[derive(Clone, Copy)]
enum Kind {
    /// Conv1d (in, out, kernel).
    Conv(usize, usize, usize),
    /// ConvTranspose1d (in, out, kernel).
    ConvT(usize, usize, usize),
    /// Linear (in, out).
    Dense(usize, usize),
    /// BatchNorm (channels).
    Norm(usize),
}

/// Per-channel mean and (biased) variance of each BatchNorm's input, n1..n8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormStats(pub Vec<(Vec<f32>, Vec<f32>)>);

/// How the BatchNorms normalise in a forward pass.
pub enum NormMode<'a> {
    /// By the batch's statistics (training), recording them.
    Batch(Vec<(Tensor<1>, Tensor<1>)>),
    /// By fixed statistics (inference).
    Fixed(&'a [(Tensor<1>, Tensor<1>)]),
}

impl FgdConfig {
    /// Time steps after the encoder's convolutions (k3, k3, k4/2, k3).
    pub fn encoded_length(&self) -> Option<usize> {
        let after = self.window.checked_sub(4)?;
        let down = after.checked_sub(4)? / 2 + 1;
        down.checked_sub(2).filter(|&n| n > 0)
    }

    fn layers(&self) -> Result<Vec<(&'static str, Kind)>, WeightsError> {
        let flat = self
            .encoded_length()
            .ok_or_else(|| WeightsError::Parse(format!("window {} is too short", self.window)))?
            * 32;
        let (d, f, n) = (self.dim, self.feature, self.window);
        use Kind::*;
        Ok(vec![
            ("c1", Conv(d, 32, 3)),
            ("n1", Norm(32)),
            ("c2", Conv(32, 64, 3)),
            ("n2", Norm(64)),
            ("c3", Conv(64, 64, 4)),
            ("n3", Norm(64)),
            ("c4", Conv(64, 32, 3)),
            ("l1", Dense(flat, 256)),
            ("n4", Norm(256)),
            ("l2", Dense(256, 128)),
            ("n5", Norm(128)),
            ("l3", Dense(128, f)),
            ("m1", Dense(f, 64)),
            ("n6", Norm(64)),
            ("m2", Dense(64, 4 * n)),
            ("t1", ConvT(4, 32, 3)),
            ("n7", Norm(32)),
            ("t2", ConvT(32, 32, 3)),
            ("n8", Norm(32)),
            ("d1", Conv(32, 32, 3)),
            ("d2", Conv(32, d, 3)),
        ])
    }

    /// A fresh network, PyTorch's default initialisation (weights and biases
    /// uniform in +-1/sqrt(fan_in); BatchNorm scale 1, shift 0), from `rng`.
    pub fn init(&self, rng: &mut Rng) -> Result<Weights, WeightsError> {
        let mut w = Weights::default();
        for (name, kind) in self.layers()? {
            let (shape, fan_in, out) = match kind {
                Kind::Conv(i, o, k) => (vec![o, i, k], i * k, o),
                // PyTorch's fan_in of a transposed conv weight [in, out, k] is out * k.
                Kind::ConvT(i, o, k) => (vec![i, o, k], o * k, o),
                Kind::Dense(i, o) => (vec![i, o], i, o),
                Kind::Norm(c) => {
                    w.insert(format!("{name}.gamma"), vec![c], vec![1.0; c]);
                    w.insert(format!("{name}.beta"), vec![c], vec![0.0; c]);
                    continue;
                }
            };
            let bound = 1.0 / (fan_in as f64).sqrt();
            let mut uniform = |len: usize| -> Vec<f32> {
                (0..len)
                    .map(|_| ((rng.uniform() * 2.0 - 1.0) * bound) as f32)
                    .collect()
            };
            let values = uniform(shape.iter().product());
            w.insert(format!("{name}.weight"), shape, values);
            w.insert(format!("{name}.bias"), vec![out], uniform(out));
        }
        Ok(w)
    }

    /// The network holding `w`, checked against this config's shapes. Param
    /// ids are fixed (layer order), so Adam's state survives a restart.
    pub fn build(&self, w: &Weights, device: &Device) -> Result<FgdNet, WeightsError> {
        let mut id = 0u64;
        let mut next = || {
            id += 1;
            id
        };
        let mut convs = Vec::new();
        let mut norms = Vec::new();
        let mut denses = Vec::new();
        for (name, kind) in self.layers()? {
            match kind {
                Kind::Conv(i, o, k) | Kind::ConvT(i, o, k) => {
                    let shape = match kind {
                        Kind::Conv(..) => [o, i, k],
                        _ => [i, o, k],
                    };
                    let weight = w.get(&format!("{name}.weight"), &shape)?;
                    let bias = w.get(&format!("{name}.bias"), &[o])?;
                    convs.push(Conv {
                        weight: param(next(), TensorData::new(weight.to_vec(), shape), device),
                        bias: param(next(), TensorData::new(bias.to_vec(), [o]), device),
                    });
                }
                Kind::Dense(i, o) => {
                    let weight = w.get(&format!("{name}.weight"), &[i, o])?;
                    let bias = w.get(&format!("{name}.bias"), &[o])?;
                    denses.push(Linear {
                        weight: param(next(), TensorData::new(weight.to_vec(), [i, o]), device),
                        bias: Some(param(next(), TensorData::new(bias.to_vec(), [o]), device)),
                    });
                }
                Kind::Norm(c) => {
                    let gamma = w.get(&format!("{name}.gamma"), &[c])?;
                    let beta = w.get(&format!("{name}.beta"), &[c])?;
                    norms.push(Norm {
                        gamma: param(next(), TensorData::new(gamma.to_vec(), [c]), device),
                        beta: param(next(), TensorData::new(beta.to_vec(), [c]), device),
                    });
                }
            }
        }
        let mut c = convs.into_iter();
        let mut n = norms.into_iter();
        let mut l = denses.into_iter();
        let mut take = || c.next().expect("conv layers");
        let (c1, c2, c3, c4, t1, t2, d1, d2) = (
            take(),
            take(),
            take(),
            take(),
            take(),
            take(),
            take(),
            take(),
        );
        let mut norm = || n.next().expect("norm layers");
        let (n1, n2, n3, n4, n5, n6, n7, n8) = (
            norm(),
            norm(),
            norm(),
            norm(),
            norm(),
            norm(),
            norm(),
            norm(),
        );
        let mut dense = || l.next().expect("linear layers");
        let (l1, l2, l3, m1, m2) = (dense(), dense(), dense(), dense(), dense());
        Ok(FgdNet {
            c1,
            n1,
            c2,
            n2,
            c3,
            n3,
            c4,
            l1,
            n4,
            l2,
            n5,
            l3,
            m1,
            n6,
            m2,
            t1,
            n7,
            t2,
            n8,
            d1,
            d2,
        })
    }
}

impl Conv {
    /// Conv1d, valid padding, on channels-last `x` [n, l, c].
    fn forward(&self, x: Tensor<3>, stride: usize) -> Tensor<3> {
        im2col_conv(x, self.weight.val(), self.bias.val(), stride)
    }

    /// ConvTranspose1d, stride 1, no padding, on channels-last `x`: the
    /// input padded with k - 1 zeros on each side in time, convolved with
    /// the kernel flipped in time and its channel axes swapped.
    fn forward_transposed(&self, x: Tensor<3>) -> Tensor<3> {
        let w = self.weight.val();
        let [_, _, k] = w.dims();
        let [n, _, c] = x.dims();
        let zeros = Tensor::<3>::zeros([n, k - 1, c], &x.device());
        let padded = Tensor::cat(vec![zeros.clone(), x, zeros], 1);
        im2col_conv(padded, w.swap_dims(0, 1).flip([2]), self.bias.val(), 1)
    }
}

/// A 1-D convolution of channels-last `x` [n, l, c] by `w` [o, c, k]
/// (PyTorch's layout) + `b`, valid padding: [n, (l - k) / stride + 1, o],
/// channels-last, as matrix products over the unfolded input (im2col).
/// burn-ndarray's own conv1d runs direct loops without a GEMM, forward and
/// backward; channels-last keeps every tap a block of whole rows, so the
/// unfolding is one outer concatenation and no activation is transposed
/// (strided copies had been half of the time of inference). Together
/// these made the autoencoder's training step several times faster and its
/// inference 4x (README, "Evaluation"); the unit tests check it against
/// burn's conv1d and conv_transpose1d.
pub fn im2col_conv(x: Tensor<3>, w: Tensor<3>, b: Tensor<1>, stride: usize) -> Tensor<3> {
    let [n, l, c] = x.dims();
    let [o, _, k] = w.dims();
    let full = l + 1 - k;
    // The taps stacked on a new outer axis, [k, n, full, c]: concatenation
    // along the outermost axis is a plain copy in burn-ndarray, where along
    // an inner one it copies twice, element by element.
    let taps: Vec<Tensor<4>> = (0..k)
        .map(|j| x.clone().slice([0..n, j..j + full, 0..c]).unsqueeze_dim(0))
        .collect();
    let mut cols = Tensor::cat(taps, 0);
    if stride > 1 {
        let keep: Vec<i64> = (0..full).step_by(stride).map(|t| t as i64).collect();
        let idx = Tensor::<1, burn::tensor::Int>::from_data(
            TensorData::new(keep.clone(), [keep.len()]),
            &cols.device(),
        );
        cols = cols.select(2, idx);
    }
    let out = cols.dims()[2];
    let cols: Tensor<3> = cols.reshape([k, n * out, c]);
    // One product per tap, [n out, c] x [c, o], summed over the taps.
    let w = w.permute([2, 1, 0]);
    let y: Tensor<2> = cols.matmul(w).sum_dim(0).reshape([n * out, o]);
    (y + b.unsqueeze_dim(0)).reshape([n, out, o])
}

impl Norm {
    /// BatchNorm over the last axis of channels-last `x` ([n, c] or
    /// [n, l, c]): per channel, over every other axis.
    fn forward<const D: usize>(&self, x: Tensor<D>, mode: &mut NormMode<'_>) -> Tensor<D> {
        let shape = x.dims();
        let c = shape[D - 1];
        let rows: Tensor<2> = x.reshape([shape.iter().product::<usize>() / c, c]);
        self.rows(rows, mode).reshape(shape)
    }

    fn rows(&self, x: Tensor<2>, mode: &mut NormMode<'_>) -> Tensor<2> {
        match mode {
            NormMode::Batch(seen) => {
                let r = batch_norm_train(x, self.gamma.val(), self.beta.val(), EPS);
                seen.push((r.mean.detach(), r.variance.detach()));
                r.output
            }
            NormMode::Fixed(stats) => {
                let (mean, var) = &stats[0];
                *stats = &stats[1..];
                batch_norm(
                    x,
                    self.gamma.val(),
                    self.beta.val(),
                    mean.clone(),
                    var.clone(),
                    EPS,
                )
            }
        }
    }
}

fn lrelu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    leaky_relu(x, SLOPE)
}

impl FgdNet {
    /// Windows `[batch, window, dim]` (normalised positions) -> features `[batch, feature]`.
    pub fn encode(&self, x: Tensor<3>, mode: &mut NormMode<'_>) -> Tensor<2> {
        let x = lrelu(self.n1.forward(self.c1.forward(x, 1), mode));
        let x = lrelu(self.n2.forward(self.c2.forward(x, 1), mode));
        let x = lrelu(self.n3.forward(self.c3.forward(x, 2), mode));
        // Flattened channel-major, as PyTorch's [n, c, l].flatten(1).
        let x: Tensor<2> = self.c4.forward(x, 1).swap_dims(1, 2).flatten(1, 2);
        let x = self.n4.forward(self.l1.forward(x), mode);
        let x = self.n5.forward(self.l2.forward(x), mode);
        self.l3.forward(x)
    }

    /// Features `[batch, feature]` -> windows `[batch, window, dim]`.
    pub fn decode(&self, z: Tensor<2>, mode: &mut NormMode<'_>) -> Tensor<3> {
        let batch = z.dims()[0];
        let x = self.n6.forward(self.m1.forward(z), mode);
        let x = self.m2.forward(x);
        let window = x.dims()[1] / 4;
        // Viewed as [4, window], PyTorch's view(-1, 4, length).
        let x: Tensor<3> = x.reshape([batch, 4, window]).swap_dims(1, 2);
        let x = lrelu(self.n7.forward(self.t1.forward_transposed(x), mode));
        let x = lrelu(self.n8.forward(self.t2.forward_transposed(x), mode));
        self.d2.forward(self.d1.forward(x, 1), 1)
    }

    fn named(&self) -> Vec<(&'static str, Layer<'_>)> {
        vec![
            ("c1", Layer::Conv(&self.c1)),
            ("n1", Layer::Norm(&self.n1)),
            ("c2", Layer::Conv(&self.c2)),
            ("n2", Layer::Norm(&self.n2)),
            ("c3", Layer::Conv(&self.c3)),
            ("n3", Layer::Norm(&self.n3)),
            ("c4", Layer::Conv(&self.c4)),
            ("l1", Layer::Dense(&self.l1)),
            ("n4", Layer::Norm(&self.n4)),
            ("l2", Layer::Dense(&self.l2)),
            ("n5", Layer::Norm(&self.n5)),
            ("l3", Layer::Dense(&self.l3)),
            ("m1", Layer::Dense(&self.m1)),
            ("n6", Layer::Norm(&self.n6)),
            ("m2", Layer::Dense(&self.m2)),
            ("t1", Layer::Conv(&self.t1)),
            ("n7", Layer::Norm(&self.n7)),
            ("t2", Layer::Conv(&self.t2)),
            ("n8", Layer::Norm(&self.n8)),
            ("d1", Layer::Conv(&self.d1)),
            ("d2", Layer::Conv(&self.d2)),
        ]
    }

    /// The weights as named arrays.
    pub fn weights(&self) -> Weights {
        let mut w = Weights::default();
        for (name, layer) in self.named() {
            match layer {
                Layer::Conv(c) => {
                    put(&mut w, format!("{name}.weight"), c.weight.val());
                    put(&mut w, format!("{name}.bias"), c.bias.val());
                }
                Layer::Dense(l) => {
                    put(&mut w, format!("{name}.weight"), l.weight.val());
                    let bias = l.bias.as_ref().expect("every layer has a bias");
                    put(&mut w, format!("{name}.bias"), bias.val());
                }
                Layer::Norm(n) => {
                    put(&mut w, format!("{name}.gamma"), n.gamma.val());
                    put(&mut w, format!("{name}.beta"), n.beta.val());
                }
            }
        }
        w
    }
}

fn put<const D: usize>(w: &mut Weights, name: String, t: Tensor<D>) {
    w.insert(name, t.dims().to_vec(), floats(t.into_data()));
}

enum Layer<'a> {
    Conv(&'a Conv),
    Dense(&'a Linear),
    Norm(&'a Norm),
}

#[cfg(test)]
mod tests;
