//! The denoising autoencoder of paper 2.3 (45-325-40-325-45, tanh in every
//! layer): its config, burn module and forward passes. No file I/O and no
//! randomness of its own: initial weights, input noise and dropout masks
//! come from the caller's seeded [`gesture_core::rng::Rng`], so a run repeats
//! bit for bit and a resumed run continues the same random stream.

use burn::module::{Module, Param, ParamId};
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};

use super::floats;
use serde::{Deserialize, Serialize};

use super::activation::tanh;
use super::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

/// The network's shape and regularisation (paper 2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaeConfig {
    /// Input and output width: 3 exp-map values per joint (45 for 15 joints).
    pub input: usize,
    /// Width of the outer hidden layers (325).
    pub hidden: usize,
    /// Width of the bottleneck, the code the BiLSTM predicts (40).
    pub code: usize,
    /// Dropout rate while training (0.1).
    pub dropout: f64,
    /// Which layer inputs dropout applies to.
    pub dropout_at: DropoutAt,
}

/// Where dropout applies. The paper says only "a dropout rate at 0.1";
/// dropping the (already noised) network input and the 40-D code costs
/// reconstruction quality on held-out motion (README, "DAE"), so the
/// default drops the two wide hidden activations only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DropoutAt {
    /// The inputs of every layer: the network input, both hidden layers and the code.
    All,
    /// The outputs of the two 325-wide hidden layers (inputs of `enc2` and `dec1`).
    #[default]
    Hidden,
    None,
}

impl Default for DaeConfig {
    fn default() -> Self {
        Self {
            input: 45,
            hidden: 325,
            code: 40,
            dropout: 0.1,
            dropout_at: DropoutAt::Hidden,
        }
    }
}

/// The four dense layers, named by their role: `enc1` 45->325, `enc2`
/// 325->40 (the code), `dec2` 40->325, `dec1` 325->45.
#[derive(Module, Debug)]
pub struct Dae {
    pub enc1: Linear,
    pub enc2: Linear,
    pub dec2: Linear,
    pub dec1: Linear,
}

/// Layer names in weight files, in forward order, with their fixed param ids
/// (two per layer: weight, bias). Fixed ids keep the optimizer's state,
/// which burn keys by id, valid across processes (a resumed fit).
const LAYERS: [&str; 4] = ["enc1", "enc2", "dec2", "dec1"];

/// What a training step feeds one layer: its input, and the dropout mask to
/// multiply it by (None: no dropout).
pub type Mask = Option<Tensor<2>>;

impl DaeConfig {
    /// (inputs, outputs) of each layer in [`LAYERS`] order.
    fn layer_shapes(&self) -> [(usize, usize); 4] {
        [
            (self.input, self.hidden),
            (self.hidden, self.code),
            (self.code, self.hidden),
            (self.hidden, self.input),
        ]
    }

    /// A fresh network: Glorot-uniform weights (the Keras default of the
    /// reference code) and zero biases, drawn from `rng`.
    pub fn init(&self, rng: &mut Rng, device: &Device) -> Dae {
        let mut w = Weights::default();
        for (name, (i, o)) in LAYERS.iter().zip(self.layer_shapes()) {
            let limit = (6.0 / (i + o) as f64).sqrt();
            let values = (0..i * o)
                .map(|_| ((rng.uniform() * 2.0 - 1.0) * limit) as f32)
                .collect();
            w.insert(format!("{name}.weight"), vec![i, o], values);
            w.insert(format!("{name}.bias"), vec![o], vec![0.0; o]);
        }
        self.build(&w, device)
            .expect("fresh weights have the config's shapes")
    }

    /// The network holding `w`, checked against this config's shapes.
    pub fn build(&self, w: &Weights, device: &Device) -> Result<Dae, WeightsError> {
        let mut layers = Vec::with_capacity(4);
        for (k, (name, (i, o))) in LAYERS.iter().zip(self.layer_shapes()).enumerate() {
            let weight = w.get(&format!("{name}.weight"), &[i, o])?;
            let bias = w.get(&format!("{name}.bias"), &[o])?;
            let id = 2 * k as u64 + 1;
            layers.push(Linear {
                weight: param(id, TensorData::new(weight.to_vec(), [i, o]), device),
                bias: Some(param(id + 1, TensorData::new(bias.to_vec(), [o]), device)),
            });
        }
        let [enc1, enc2, dec2, dec1] = <[Linear; 4]>::try_from(layers).expect("four layers");
        Ok(Dae {
            enc1,
            enc2,
            dec2,
            dec1,
        })
    }
}

/// A parameter with a fixed id (so that Adam's state survives a restart),
/// tracked for gradients on an autodiff device. Shared by the models here.
pub(crate) fn param<const D: usize>(
    id: u64,
    data: TensorData,
    device: &Device,
) -> Param<Tensor<D>> {
    let t = Tensor::<D>::from_data(data, device);
    let t = if device.is_autodiff() {
        t.require_grad()
    } else {
        t
    };
    Param::initialized(ParamId::from(id), t)
}

/// `tanh(layer(x * mask))`: one layer with dropout on its input.
fn dense(layer: &Linear, x: Tensor<2>, mask: Mask) -> Tensor<2> {
    let x = match mask {
        Some(m) => x * m,
        None => x,
    };
    tanh(layer.forward(x))
}

impl Dae {
    /// Inputs (scaled exp maps, `[frames, input]`) -> codes `[frames, code]`.
    pub fn encode(&self, x: Tensor<2>) -> Tensor<2> {
        dense(&self.enc2, dense(&self.enc1, x, None), None)
    }

    /// Codes `[frames, code]` -> scaled exp maps `[frames, input]`.
    pub fn decode(&self, c: Tensor<2>) -> Tensor<2> {
        dense(&self.dec1, dense(&self.dec2, c, None), None)
    }

    /// The whole network with one dropout mask per layer input (fine-tuning).
    pub fn forward(&self, x: Tensor<2>, masks: [Mask; 4]) -> Tensor<2> {
        let [m1, m2, m3, m4] = masks;
        let h = dense(&self.enc1, x, m1);
        let c = dense(&self.enc2, h, m2);
        let h = dense(&self.dec2, c, m3);
        dense(&self.dec1, h, m4)
    }

    /// Greedy pretraining of the outer pair: 45 -> 325 -> 45.
    pub fn forward_outer(&self, x: Tensor<2>, masks: [Mask; 2]) -> Tensor<2> {
        let [m1, m2] = masks;
        dense(&self.dec1, dense(&self.enc1, x, m1), m2)
    }

    /// The outer encoder's activation: the input and target of the inner
    /// pair's pretraining (run on a `valid()` copy, so no graph is kept).
    pub fn outer_code(&self, x: Tensor<2>) -> Tensor<2> {
        dense(&self.enc1, x, None)
    }

    /// Greedy pretraining of the inner pair: 325 -> 40 -> 325.
    pub fn forward_inner(&self, h: Tensor<2>, masks: [Mask; 2]) -> Tensor<2> {
        let [m1, m2] = masks;
        dense(&self.dec2, dense(&self.enc2, h, m1), m2)
    }

    /// The weights as named flat arrays (row-major `[inputs, outputs]`).
    pub fn weights(&self) -> Weights {
        let mut w = Weights::default();
        for (name, layer) in LAYERS
            .iter()
            .zip([&self.enc1, &self.enc2, &self.dec2, &self.dec1])
        {
            let weight = layer.weight.val();
            w.insert(
                format!("{name}.weight"),
                weight.dims().to_vec(),
                floats(weight.into_data()),
            );
            let bias = layer.bias.as_ref().expect("every layer has a bias").val();
            w.insert(
                format!("{name}.bias"),
                bias.dims().to_vec(),
                floats(bias.into_data()),
            );
        }
        w
    }
}
