//! The flow generator's training task for [`crate::models::train`]:
//! windows of `window` frames cut from each sentence every `hop` frames
//! (the last one ending at the sentence's end; a sentence shorter than a
//! window is one window, padded by repeating its last frame and left out
//! of the loss there), the flow-matching loss of
//! [`crate::models::flow::Flow::loss`] on the standardised codes under the
//! vectoriser's input rows. The dev loss is the same loss, without
//! condition dropout, with noise drawn from one fixed seed every epoch, so
//! that epochs are compared on the same draws.

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};

use crate::gesture::windows::Sequences;
use crate::models::flow::{Flow, FlowConfig};
use crate::models::train::Task;
use crate::models::weights::{Weights, WeightsError};
use gesture_core::rng::{Rng, seed_of};

/// Windows per forward pass when scoring dev.
const EVAL_BATCH: usize = 256;

/// One window: the rows of a sentence it covers (at most the window's length).
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub rows: Range<usize>,
}

/// The windows of every sentence of `x`: `window` frames every `hop`, the
/// last ending at the sentence's end.
pub fn windows(x: &Sequences, window: usize, hop: usize) -> Vec<Window> {
    let (window, hop) = (window.max(1), hop.max(1));
    let mut out = Vec::new();
    for s in &x.sentences {
        if s.is_empty() {
            continue;
        }
        if s.len() <= window {
            out.push(Window { rows: s.clone() });
            continue;
        }
        let mut start = s.start;
        loop {
            let end = (start + window).min(s.end);
            out.push(Window {
                rows: end - window..end,
            });
            if end == s.end {
                break;
            }
            start += hop;
        }
    }
    out
}

/// The inputs and standardised codes the flow learns from.
pub struct FlowTask {
    pub config: FlowConfig,
    pub window: usize,
    pub train: (Sequences, Sequences, Vec<Window>),
    pub dev: (Sequences, Sequences, Vec<Window>),
    /// The dev loss's fixed noise.
    pub dev_seed: u64,
}

/// Windows `which` of `(x, y)` as `[n, window, _]` tensors (short ones
/// padded with their last frame) and each one's real frame count.
fn batch(
    (x, y): (&Sequences, &Sequences),
    which: &[&Window],
    window: usize,
    device: &Device,
) -> (Tensor<3>, Tensor<3>, Vec<usize>) {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut valid = Vec::with_capacity(which.len());
    for w in which {
        for k in 0..window {
            let r = (w.rows.start + k).min(w.rows.end - 1);
            xs.extend_from_slice(x.row(r));
            ys.extend_from_slice(y.row(r));
        }
        valid.push(w.rows.len());
    }
    let n = which.len();
    let xs = Tensor::<3>::from_data(TensorData::new(xs, [n, window, x.width]), device);
    let ys = Tensor::<3>::from_data(TensorData::new(ys, [n, window, y.width]), device);
    (xs, ys, valid)
}

impl Task for FlowTask {
    type Model = Flow;

    fn train_rows(&self) -> usize {
        self.train.2.len()
    }

    fn batch_loss(
        &self,
        model: &Flow,
        _phase: usize,
        rows: &[usize],
        rng: &mut Rng,
        device: &Device,
    ) -> Tensor<1> {
        let which: Vec<&Window> = rows.iter().map(|&r| &self.train.2[r]).collect();
        let (x, y) = (&self.train.0, &self.train.1);
        let (condition, codes, valid) = batch((x, y), &which, self.window, device);
        let c = &self.config;
        model.loss(
            codes,
            condition,
            &valid,
            (c.condition_dropout, c.seed_frames),
            rng,
        )
    }

    fn dev_loss(&self, model: &Flow, _phase: usize) -> Option<f64> {
        let (x, y, windows) = &self.dev;
        if windows.is_empty() {
            return None;
        }
        let device = crate::models::cpu();
        let model = self.config.build(&model.weights(), &device).ok()?;
        let mut rng = Rng::new(seed_of("flow/dev", self.dev_seed));
        let (mut sum, mut frames) = (0.0, 0usize);
        for chunk in windows.chunks(EVAL_BATCH) {
            let which: Vec<&Window> = chunk.iter().collect();
            let (condition, codes, valid) = batch((x, y), &which, self.window, &device);
            let n: usize = valid.iter().sum();
            let loss = model.loss(
                codes,
                condition,
                &valid,
                (0.0, self.config.seed_frames),
                &mut rng,
            );
            sum += f64::from(loss.into_scalar::<f32>()) * n as f64;
            frames += n;
        }
        Some(sum / frames.max(1) as f64)
    }

    fn weights(&self, model: &Flow) -> Weights {
        model.weights()
    }

    fn model_of(&self, w: &Weights, device: &Device) -> Result<Flow, WeightsError> {
        self.config.build(w, device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_every_frame_and_end_at_the_sentence_end() {
        let mut x = Sequences::new(1);
        x.push(&[0.0; 5]);
        x.push(&[0.0; 23]);
        x.push(&[0.0; 10]);
        let w = windows(&x, 10, 4);
        let rows: Vec<_> = w.iter().map(|w| w.rows.clone()).collect();
        assert_eq!(
            rows,
            vec![0..5, 5..15, 9..19, 13..23, 17..27, 18..28, 28..38]
        );
    }
}
