//! The fused layers of the gesture network on the ndarray backend, each one
//! burn operation with a hand-written `Backward` (burn's backend-extension
//! mechanism):
//!
//! - [`bilstm`]: both directions of one BiLSTM layer, forward and backward
//!   through time, computed by [`super::lstm_kernel`]. burn's autodiff
//!   records a per-step LSTM as a few hundred small nodes per layer, each
//!   allocating its output and its gradients; here a layer is one node.
//!   Input `[steps * batch, input]` step-major; output `[steps * batch,
//!   2H]`, row `t * batch + n` holding `[forward_t, backward_t]`.
//! - [`dense`]: `x W + b` whose products (forward and backward) use both
//!   cores ([`gesture_core::gemm::par_gemm`]), where burn-ndarray's run on one.
//! - [`front_train`]: the network's training front, Dense + ReLU +
//!   BatchNorm (batch statistics) + dropout, in a few passes over the rows
//!   instead of a dozen tensor ops and their gradients.
//!
//! Other backends keep the per-step layers of [`super::bilstm`];
//! [`supported`] says which a device gets.

// burn 0.22 marks its ndarray backend deprecated (in favour of flex); it is
// this project's default CPU backend (pure Rust, nothing fetched at build
// time), so the operations are written for it. Moving to flex means porting
// this file's glue; the arithmetic (lstm_kernel, gemm) has no burn types.
#![allow(deprecated)]

use std::borrow::Cow;

use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, Dispatch, DispatchDevice, ExtensionType, NdArray, TensorMetadata, backend_extension,
};
use burn::tensor::{Device, Tensor, TensorData};

use super::lstm::Lstm;
use burn::nn::Linear;

mod dense;
mod lstm;

/// One direction's parameters: input kernel `[input, 4H]`, bias `[4H]`,
/// recurrent kernel `[H, 4H]`.
#[derive(ExtensionType)]
pub struct DirParams<B: burn::backend::Backend> {
    pub ih: FloatTensor<B>,
    pub bias: FloatTensor<B>,
    pub hh: FloatTensor<B>,
}

/// The fused layers as backend operations.
#[backend_extension(Autodiff, NdArray)]
pub trait FusedBackend: burn::backend::Backend {
    /// Both directions over `steps` steps of `x`: `[steps * batch, 2H]`.
    fn bilstm(
        x: FloatTensor<Self>,
        #[extension_type] fw: DirParams<Self>,
        #[extension_type] bw: DirParams<Self>,
        steps: usize,
    ) -> FloatTensor<Self>;

    /// `x` `[rows, in]` times `w` `[in, out]` plus `b` `[out]`.
    fn dense(x: FloatTensor<Self>, w: FloatTensor<Self>, b: FloatTensor<Self>)
    -> FloatTensor<Self>;

    /// `(gamma * bn(relu(x W + b)) + beta) * mask`, the batch norm by the
    /// rows' own mean and (biased) variance.
    fn front_train(
        #[extension_type] dense: DenseParams<Self>,
        #[extension_type] norm: NormParams<Self>,
        mask: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// A dense layer's input and parameters.
#[derive(ExtensionType)]
pub struct DenseParams<B: burn::backend::Backend> {
    pub x: FloatTensor<B>,
    pub w: FloatTensor<B>,
    pub b: FloatTensor<B>,
}

/// A batch norm's scale and shift.
#[derive(ExtensionType)]
pub struct NormParams<B: burn::backend::Backend> {
    pub gamma: FloatTensor<B>,
    pub beta: FloatTensor<B>,
}

/// Whether `device` runs the fused layers (the ndarray backend, with or
/// without autodiff); other devices take the per-step ones.
pub fn supported(device: &Device) -> bool {
    matches!(
        device.clone().inner().as_dispatch(),
        DispatchDevice::NdArray(_)
    )
}

/// Both directions of a BiLSTM layer over `steps` steps of `x`
/// (`[steps * batch, input]`): `[steps * batch, 2H]`. Only on a device
/// [`supported`] accepts.
pub fn bilstm(x: Tensor<2>, fw: &Lstm, bw: &Lstm, steps: usize) -> Tensor<2> {
    let params = |l: &Lstm| DirParams {
        ih: l.ih.weight.val().into_dispatch(),
        bias: l
            .ih
            .bias
            .as_ref()
            .expect("an LSTM's input projection has a bias")
            .val()
            .into_dispatch(),
        hh: l.hh.weight.val().into_dispatch(),
    };
    Tensor::from_dispatch(<Dispatch as FusedBackend>::bilstm(
        x.into_dispatch(),
        params(fw),
        params(bw),
        steps,
    ))
}

/// The training front: `(gamma * bn(relu(layer(x))) + beta) * mask`, batch
/// statistics over `x`'s rows. Only on a device [`supported`] accepts.
pub fn front_train(
    x: Tensor<2>,
    layer: &Linear,
    norm: &super::fgd::Norm,
    mask: Tensor<2>,
) -> Tensor<2> {
    let b = layer.bias.as_ref().expect("a dense layer with a bias");
    Tensor::from_dispatch(<Dispatch as FusedBackend>::front_train(
        DenseParams {
            x: x.into_dispatch(),
            w: layer.weight.val().into_dispatch(),
            b: b.val().into_dispatch(),
        },
        NormParams {
            gamma: norm.gamma.val().into_dispatch(),
            beta: norm.beta.val().into_dispatch(),
        },
        mask.into_dispatch(),
    ))
}

/// `layer` applied to `x` (`[rows, in]`), as burn's `Linear::forward`. Only
/// on a device [`supported`] accepts.
pub fn dense(x: Tensor<2>, layer: &Linear) -> Tensor<2> {
    let b = layer.bias.as_ref().expect("a dense layer with a bias");
    Tensor::from_dispatch(<Dispatch as FusedBackend>::dense(
        x.into_dispatch(),
        layer.weight.val().into_dispatch(),
        b.val().into_dispatch(),
    ))
}

/// The values of an f32 ndarray tensor, borrowed where it is contiguous.
pub(super) fn floats(t: &NdArrayTensor) -> Cow<'_, [f32]> {
    match t {
        NdArrayTensor::F32(s) => {
            let view = s.view();
            match view.to_slice() {
                Some(v) => Cow::Borrowed(v),
                None => Cow::Owned(view.iter().copied().collect()),
            }
        }
        other => panic!("the fused LSTM takes f32 tensors, not {:?}", other.dtype()),
    }
}

pub(super) fn dims(t: &NdArrayTensor) -> Vec<usize> {
    t.shape().to_vec()
}

pub(super) fn tensor(values: Vec<f32>, shape: &[usize]) -> NdArrayTensor {
    NdArray::float_from_data(TensorData::new(values, shape.to_vec()), &Default::default())
}

impl FusedBackend for NdArray {
    fn front_train(
        d: DenseParams<Self>,
        n: NormParams<Self>,
        mask: NdArrayTensor,
    ) -> NdArrayTensor {
        dense::front_forward(&d, &n, &mask).0
    }

    fn bilstm(
        x: NdArrayTensor,
        fw: DirParams<Self>,
        bw: DirParams<Self>,
        steps: usize,
    ) -> NdArrayTensor {
        lstm::run(&x, &fw, &bw, steps).0
    }

    fn dense(x: NdArrayTensor, w: NdArrayTensor, b: NdArrayTensor) -> NdArrayTensor {
        dense::dense_forward(&x, &w, &b)
    }
}

impl<C: CheckpointStrategy> FusedBackend for Autodiff<NdArray, C> {
    fn front_train(
        d: DenseParams<Self>,
        n: NormParams<Self>,
        mask: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        dense::front_tracked::<C>(d, n, mask)
    }

    fn dense(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        dense::dense_tracked::<C>(x, w, b)
    }

    fn bilstm(
        x: FloatTensor<Self>,
        fw: DirParams<Self>,
        bw: DirParams<Self>,
        steps: usize,
    ) -> FloatTensor<Self> {
        lstm::bilstm_tracked::<C>(x, fw, bw, steps)
    }
}
