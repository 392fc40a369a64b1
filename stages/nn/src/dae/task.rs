//! The DAE's training task for [`crate::models::train`]: three phases over
//! the scaled training frames (paper 2.3, after the reference code):
//!
//! 1. `pretrain1`: the outer pair as a shallow denoising autoencoder,
//!    noisy input -> 325 -> clean input;
//! 2. `pretrain2`: the inner pair on the outer encoder's activations (frozen),
//!    those of the noisy input -> 40 -> those of the clean input;
//! 3. `finetune`: the whole network, noisy input -> clean input.
//!
//! Every phase adds Gaussian noise (`Scaling::noise_std`) to the input and
//! applies dropout where the config says (by default to the wide hidden
//! activations only: see [`DropoutAt`]); the loss is the MSE.
//! Dev losses use clean input and no dropout.

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};

use super::scaling::Scaling;
use crate::models::dae::{Dae, DaeConfig, DropoutAt, Mask};
use crate::models::train::Task;
use crate::models::weights::{Weights, WeightsError};
use gesture_core::rng::Rng;

pub const PHASES: [&str; 3] = ["pretrain1", "pretrain2", "finetune"];

/// Scaled training and dev frames, row-major, `config.input` wide.
pub struct DaeTask {
    pub config: DaeConfig,
    pub train: Vec<f32>,
    pub dev: Vec<f32>,
    pub noise_std: Vec<f32>,
}

/// Rows per forward pass when scoring the dev set.
const EVAL_ROWS: usize = 4096;

impl DaeTask {
    pub fn new(config: DaeConfig, scaling: &Scaling, train: &[f32], dev: &[f32]) -> Self {
        Self {
            config,
            train: scaling.apply(train),
            dev: scaling.apply(dev),
            noise_std: scaling.noise_std.iter().map(|&s| s as f32).collect(),
        }
    }

    fn width(&self) -> usize {
        self.config.input
    }

    /// A dropout mask for `rows` x `width` inputs: 0, or 1 / (1 - rate).
    fn mask(&self, rows: usize, width: usize, rng: &mut Rng, device: &Device) -> Mask {
        let p = self.config.dropout;
        if p <= 0.0 {
            return None;
        }
        let mut m = vec![0.0f32; rows * width];
        rng.fill_mask(&mut m, p, (1.0 / (1.0 - p)) as f32);
        Some(tensor(m, rows, width, device))
    }

    /// Phase `phase`'s (output, target) on `x` (scaled inputs), with
    /// `noisy` the input the network sees and masks drawn from `rng` (None: evaluation).
    fn outputs(
        &self,
        model: &Dae,
        phase: usize,
        clean: Tensor<2>,
        noisy: Tensor<2>,
        mut rng: Option<&mut Rng>,
    ) -> (Tensor<2>, Tensor<2>) {
        let rows = clean.dims()[0];
        let c = &self.config;
        let device = clean.device();
        let at = self.config.dropout_at;
        let mut mask = |pos: usize, width: usize| {
            // Layer inputs 1 and 3 are the 325-wide hidden activations.
            let on = at == DropoutAt::All || (at == DropoutAt::Hidden && pos % 2 == 1);
            match rng.as_deref_mut() {
                Some(r) if on => self.mask(rows, width, r, &device),
                _ => None,
            }
        };
        match phase {
            0 => {
                let masks = [mask(0, c.input), mask(3, c.hidden)];
                (model.forward_outer(noisy, masks), clean)
            }
            1 => {
                // The frozen outer encoder runs without autodiff: a detached
                // autodiff result would leave its graph behind every step.
                let frozen = model.valid();
                let outer = |x: Tensor<2>| {
                    let plain = Tensor::from_data(x.into_data(), &crate::models::cpu());
                    Tensor::<2>::from_data(frozen.outer_code(plain).into_data(), &device)
                };
                let target = outer(clean);
                let h = outer(noisy);
                let masks = [mask(1, c.hidden), mask(2, c.code)];
                (model.forward_inner(h, masks), target)
            }
            _ => {
                let masks = [
                    mask(0, c.input),
                    mask(1, c.hidden),
                    mask(2, c.code),
                    mask(3, c.hidden),
                ];
                (model.forward(noisy, masks), clean)
            }
        }
    }
}

fn tensor(values: Vec<f32>, rows: usize, width: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, width]), device)
}

/// Mean squared error over every value.
pub fn mse(out: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    (out - target).powi_scalar(2).mean()
}

impl Task for DaeTask {
    type Model = Dae;

    fn train_rows(&self) -> usize {
        self.train.len() / self.width()
    }

    fn batch_loss(
        &self,
        model: &Dae,
        phase: usize,
        batch: &[usize],
        rng: &mut Rng,
        device: &Device,
    ) -> Tensor<1> {
        let w = self.width();
        let mut clean = Vec::with_capacity(batch.len() * w);
        for &r in batch {
            clean.extend_from_slice(&self.train[r * w..(r + 1) * w]);
        }
        let mut noisy = vec![0.0f32; clean.len()];
        rng.fill_normal(&mut noisy);
        for (i, (n, &x)) in noisy.iter_mut().zip(&clean).enumerate() {
            *n = x + *n * self.noise_std[i % w];
        }
        let (out, target) = self.outputs(
            model,
            phase,
            tensor(clean, batch.len(), w, device),
            tensor(noisy, batch.len(), w, device),
            Some(rng),
        );
        mse(out, target)
    }

    fn dev_loss(&self, model: &Dae, phase: usize) -> Option<f64> {
        let w = self.width();
        if self.dev.is_empty() {
            return None;
        }
        let model = model.valid();
        let device = crate::models::cpu();
        let (mut sum, mut n) = (0.0, 0usize);
        for chunk in self.dev.chunks(EVAL_ROWS * w) {
            let rows = chunk.len() / w;
            let x = tensor(chunk.to_vec(), rows, w, &device);
            let (out, target) = self.outputs(&model, phase, x.clone(), x, None);
            let width = out.dims()[1];
            sum += f64::from(mse(out, target).into_scalar::<f32>()) * (rows * width) as f64;
            n += rows * width;
        }
        Some(sum / n as f64)
    }

    fn weights(&self, model: &Dae) -> Weights {
        model.weights()
    }

    fn model_of(&self, w: &Weights, device: &Device) -> Result<Dae, WeightsError> {
        self.config.build(w, device)
    }
}
