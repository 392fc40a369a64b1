//! The network's shape ([`GestureNetConfig`]), which LSTM layer it runs,
//! its fresh weights (Keras's initialisers) and building the burn module
//! from stored weights.

use burn::nn::Linear;
use burn::tensor::{Device, TensorData};
use serde::{Deserialize, Serialize};

use super::{GestureNet, Lstm};
use crate::models::dae::param;
use crate::models::fgd::Norm;
use crate::models::fused;
use crate::models::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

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
