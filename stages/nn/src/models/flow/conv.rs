//! The velocity network's convolutions over `[batch, frames, channels]`
//! tensors, as one matrix product over the kernel's shifted copies.

use burn::nn::PaddingConfig1d;
use burn::nn::conv::Conv1d;
use burn::tensor::{Device, Tensor};

/// `layer` over `x` (`[batch, frames, inputs]`, frames-major unlike
/// burn's `Conv1d::forward`, the same function): the kernel's taps as
/// shifted copies of `x` side by side (zeros past the edges, the layer's
/// padding), one matrix product with the taps' weights. burn-ndarray's
/// own convolution is two orders of magnitude slower than its matrix
/// product at these sizes (a 5-block network took 5 s a batch).
pub(super) fn conv(layer: &Conv1d, x: Tensor<3>) -> Tensor<3> {
    let [batch, frames, inputs] = x.dims();
    let weight = layer.weight.val();
    let [outputs, _, kernel] = weight.dims();
    let left = match layer.padding {
        PaddingConfig1d::Explicit(left, _) => left,
        _ => 0,
    };
    let device = x.device();
    let taps: Vec<Tensor<3>> = (0..kernel)
        .map(|j| {
            let offset = (j * layer.dilation) as isize - left as isize;
            shifted(x.clone(), offset, (batch, frames, inputs), &device)
        })
        .collect();
    let columns = if kernel == 1 {
        taps.into_iter().next().expect("one tap")
    } else {
        Tensor::cat(taps, 2)
    };
    let w = weight
        .permute([2, 1, 0])
        .reshape([kernel * inputs, outputs]);
    let mut y = columns.reshape([batch * frames, kernel * inputs]).matmul(w);
    if let Some(b) = &layer.bias {
        y = y + b.val().reshape([1, outputs]);
    }
    y.reshape([batch, frames, outputs])
}

/// `x` with frame `f` holding input frame `f + offset` (zeros outside).
fn shifted(
    x: Tensor<3>,
    offset: isize,
    (batch, frames, width): (usize, usize, usize),
    device: &Device,
) -> Tensor<3> {
    let n = offset.unsigned_abs().min(frames);
    if n == 0 {
        return x;
    }
    let zeros = Tensor::<3>::zeros([batch, n, width], device);
    if n == frames {
        return zeros;
    }
    if offset > 0 {
        Tensor::cat(vec![x.narrow(1, n, frames - n), zeros], 1)
    } else {
        Tensor::cat(vec![zeros, x.narrow(1, 0, frames - n)], 1)
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::{cpu, floats};
    use super::super::{FlowConfig, Prediction};
    use super::*;
    use burn::tensor::TensorData;
    use gesture_core::rng::Rng;

    #[test]
    fn the_convolution_as_a_matrix_product_is_burns_convolution() {
        let c = FlowConfig {
            code: 2,
            condition: 3,
            hidden: 32,
            blocks: 3,
            kernel: 4,
            time_frequencies: 8,
            condition_dropout: 0.0,
            predicts: Prediction::Clean,
            seed_frames: 4,
        };
        let f = c.init(&mut Rng::new(2), &cpu());
        let mut values = vec![0f32; 2 * 9 * 32];
        Rng::new(4).fill_normal(&mut values);
        let x = Tensor::<3>::from_data(TensorData::new(values, [2, 9, 32]), &cpu());
        for block in &f.blocks {
            let ours = floats(conv(block, x.clone()).into_data());
            let burns = floats(
                block
                    .forward(x.clone().swap_dims(1, 2))
                    .swap_dims(1, 2)
                    .into_data(),
            );
            assert_eq!(ours.len(), burns.len());
            for (a, b) in ours.iter().zip(&burns) {
                assert!((a - b).abs() < 1e-4, "{a} against {b}");
            }
        }
    }
}
