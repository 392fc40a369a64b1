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
//!   cores ([`crate::gemm::par_gemm`]), where burn-ndarray's run on one.
//! - [`front_train`]: the network's training front, Dense + ReLU +
//!   BatchNorm (batch statistics) + dropout, in a few passes over the rows
//!   instead of a dozen tensor ops and their gradients.
//!
//! Other backends keep the per-step layers of [`super::bilstm`];
//! [`supported`] says which a device gets.

// burn 0.22 marks its ndarray backend deprecated (in favour of flex); it is
// this project's CPU backend (the README's "Gesture model" says why), so the
// operation is written for it.
#![allow(deprecated)]

use std::borrow::Cow;
use std::sync::Arc;

use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, Dispatch, DispatchDevice, ExtensionType, NdArray, TensorMetadata, backend_extension,
};
use burn::tensor::{Device, Tensor, TensorData};

use super::bilstm::Lstm;
use super::lstm_kernel::{self, DirTrace, DirWeights, Shape};
use crate::gemm::{Operand, par_gemm};
use burn::nn::Linear;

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

/// BatchNorm's variance epsilon (as [`super::bilstm`]'s).
const NORM_EPS: f32 = 1e-5;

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
fn floats(t: &NdArrayTensor) -> Cow<'_, [f32]> {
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

fn dims(t: &NdArrayTensor) -> Vec<usize> {
    t.shape().to_vec()
}

fn tensor(values: Vec<f32>, shape: &[usize]) -> NdArrayTensor {
    NdArray::float_from_data(TensorData::new(values, shape.to_vec()), &Default::default())
}

/// The call's sizes, checked against every parameter's shape.
fn shape(
    x: &NdArrayTensor,
    fw: &DirParams<NdArray>,
    bw: &DirParams<NdArray>,
    steps: usize,
) -> Shape {
    let xd = dims(x);
    let hd = dims(&fw.hh);
    assert!(
        xd.len() == 2 && hd.len() == 2 && steps > 0,
        "fused LSTM: x {xd:?}, hh {hd:?}"
    );
    let (input, hidden) = (xd[1], hd[0]);
    assert_eq!(
        xd[0] % steps,
        0,
        "fused LSTM: {} rows are not {steps} steps",
        xd[0]
    );
    for p in [fw, bw] {
        assert_eq!(dims(&p.ih), [input, 4 * hidden], "fused LSTM: input kernel");
        assert_eq!(dims(&p.bias), [4 * hidden], "fused LSTM: bias");
        assert_eq!(
            dims(&p.hh),
            [hidden, 4 * hidden],
            "fused LSTM: recurrent kernel"
        );
    }
    Shape {
        steps,
        batch: xd[0] / steps,
        input,
        hidden,
    }
}

fn weights<'a>(v: &'a [Cow<'a, [f32]>; 3]) -> DirWeights<'a> {
    DirWeights {
        ih: &v[0],
        bias: &v[1],
        hh: &v[2],
    }
}

fn values(p: &DirParams<NdArray>) -> [Cow<'_, [f32]>; 3] {
    [floats(&p.ih), floats(&p.bias), floats(&p.hh)]
}

/// The forward pass: the output tensor and both directions' traces.
fn run(
    x: &NdArrayTensor,
    fw: &DirParams<NdArray>,
    bw: &DirParams<NdArray>,
    steps: usize,
) -> (NdArrayTensor, Shape, DirTrace, DirTrace) {
    let s = shape(x, fw, bw, steps);
    let xv = floats(x);
    let (fv, bv) = (values(fw), values(bw));
    let (tf, tb) = lstm_kernel::bidirectional_forward(s, &xv, weights(&fv), weights(&bv));
    let y = lstm_kernel::interleave(s.hidden, &tf.hidden, &tb.hidden);
    (tensor(y, &[s.steps * s.batch, 2 * s.hidden]), s, tf, tb)
}

/// `x W + b`.
fn dense_forward(x: &NdArrayTensor, w: &NdArrayTensor, b: &NdArrayTensor) -> NdArrayTensor {
    let (xd, wd) = (dims(x), dims(w));
    assert!(
        xd.len() == 2 && wd.len() == 2 && xd[1] == wd[0] && dims(b) == [wd[1]],
        "fused dense: x {xd:?}, w {wd:?}, b {:?}",
        dims(b)
    );
    let (rows, input, out) = (xd[0], xd[1], wd[1]);
    let mut y = Vec::with_capacity(rows * out);
    let bias = floats(b);
    for _ in 0..rows {
        y.extend_from_slice(&bias);
    }
    let (xv, wv) = (floats(x), floats(w));
    par_gemm(
        rows,
        input,
        out,
        Operand::plain(&xv, input),
        Operand::plain(&wv, out),
        1.0,
        &mut y,
    );
    tensor(y, &[rows, out])
}

/// What the front's backward keeps: the dense input and kernel, gamma, the
/// mask, the normalised ReLU output, where the ReLU passed, and the inverse
/// standard deviations.
#[derive(Debug)]
struct FrontSaved {
    x: NdArrayTensor,
    w: NdArrayTensor,
    gamma: NdArrayTensor,
    mask: NdArrayTensor,
    /// `[rows, C]`: (relu - mean) / std.
    xhat: Vec<f32>,
    /// `[rows, C]`: the ReLU's input was positive.
    active: Vec<bool>,
    inv_std: Vec<f32>,
}

/// Per-channel sums over the rows of `f(a_row, b_row)` (`[rows, c]`
/// row-major), row by row (the loop over a row's channels vectorises).
fn column_sums(a: &[f32], b: &[f32], c: usize, f: impl Fn(f32, f32) -> f32) -> Vec<f32> {
    let mut acc = vec![0.0; c];
    for (ra, rb) in a.chunks_exact(c).zip(b.chunks_exact(c)) {
        for ((s, &x), &y) in acc.iter_mut().zip(ra).zip(rb) {
            *s += f(x, y);
        }
    }
    acc
}

/// The front's forward pass: the output and what its backward needs.
fn front_forward(
    d: &DenseParams<NdArray>,
    n: &NormParams<NdArray>,
    mask: &NdArrayTensor,
) -> (NdArrayTensor, FrontSaved) {
    let z = dense_forward(&d.x, &d.w, &d.b);
    let shape = dims(&z);
    let (rows, c) = (shape[0], shape[1]);
    assert_eq!(dims(mask), shape, "fused front: mask");
    let a: Vec<f32> = floats(&z).iter().map(|v| v.max(0.0)).collect();
    let mean: Vec<f32> = column_sums(&a, &a, c, |x, _| x)
        .iter()
        .map(|s| s / rows as f32)
        .collect();
    let mut sq = vec![0.0; c];
    for row in a.chunks_exact(c) {
        for ((s, &x), &m) in sq.iter_mut().zip(row).zip(&mean) {
            *s += (x - m) * (x - m);
        }
    }
    let inv_std: Vec<f32> = sq
        .iter()
        .map(|s| 1.0 / (s / rows as f32 + NORM_EPS).sqrt())
        .collect();
    let (gamma, beta, m) = (floats(&n.gamma), floats(&n.beta), floats(mask));
    let mut xhat = vec![0.0; rows * c];
    let mut y = vec![0.0; rows * c];
    let (gamma, beta) = (&gamma[..c], &beta[..c]);
    for (((row, mrow), hrow), yrow) in a
        .chunks_exact(c)
        .zip(m.chunks_exact(c))
        .zip(xhat.chunks_exact_mut(c))
        .zip(y.chunks_exact_mut(c))
    {
        for k in 0..c {
            let h = (row[k] - mean[k]) * inv_std[k];
            hrow[k] = h;
            yrow[k] = (h * gamma[k] + beta[k]) * mrow[k];
        }
    }
    let saved = FrontSaved {
        x: d.x.clone(),
        w: d.w.clone(),
        gamma: n.gamma.clone(),
        mask: mask.clone(),
        active: a.iter().map(|v| *v > 0.0).collect(),
        xhat,
        inv_std,
    };
    (tensor(y, &shape), saved)
}

#[derive(Debug)]
struct FrontBackward;

impl Backward<NdArray, 6> for FrontBackward {
    type State = Arc<FrontSaved>;

    fn backward(self, ops: Ops<Self::State, 6>, grads: &mut Gradients, _: &mut Checkpointer) {
        let dy = grads.consume::<NdArray>(&ops.node);
        let s = &ops.state;
        let (xd, wd) = (dims(&s.x), dims(&s.w));
        let (rows, input, c) = (xd[0], xd[1], wd[1]);
        let (dy, m, gamma) = (floats(&dy), floats(&s.mask), floats(&s.gamma));
        // Through the mask and the affine part.
        let dyh: Vec<f32> = dy.iter().zip(m.iter()).map(|(d, m)| d * m).collect();
        let dbeta = column_sums(&dyh, &dyh, c, |d, _| d);
        let dgamma = column_sums(&dyh, &s.xhat, c, |d, h| d * h);
        // Through the normalisation, with dxhat = dyh * gamma:
        // da = inv_std * (dxhat - mean(dxhat) - xhat * mean(dxhat * xhat)).
        let r = rows as f32;
        let mean_d: Vec<f32> = (0..c).map(|k| gamma[k] * dbeta[k] / r).collect();
        let mean_dh: Vec<f32> = (0..c).map(|k| gamma[k] * dgamma[k] / r).collect();
        let mut dz = vec![0.0; rows * c];
        let (gamma, inv_std) = (&gamma[..c], &s.inv_std[..c]);
        let rows_of = dyh.chunks_exact(c).zip(s.xhat.chunks_exact(c));
        for (((drow, hrow), arow), zrow) in rows_of
            .zip(s.active.chunks_exact(c))
            .zip(dz.chunks_exact_mut(c))
        {
            for k in 0..c {
                let dxhat = drow[k] * gamma[k];
                let da = inv_std[k] * (dxhat - mean_d[k] - hrow[k] * mean_dh[k]);
                zrow[k] = if arow[k] { da } else { 0.0 };
            }
        }
        let [node_x, node_w, node_b, node_gamma, node_beta, _mask] = ops.parents;
        let ids = [node_x, node_w, node_b].map(|n| n.map(|n| n.id));
        dense_grads(grads, ids, (&s.x, &s.w), &dz, (rows, input, c));
        for (node, values) in [(node_gamma, dgamma), (node_beta, dbeta)] {
            if let Some(node) = node {
                grads.register::<NdArray>(node.id, tensor(values, &[c]));
            }
        }
    }
}

impl FusedBackend for NdArray {
    fn front_train(
        d: DenseParams<Self>,
        n: NormParams<Self>,
        mask: NdArrayTensor,
    ) -> NdArrayTensor {
        front_forward(&d, &n, &mask).0
    }

    fn bilstm(
        x: NdArrayTensor,
        fw: DirParams<Self>,
        bw: DirParams<Self>,
        steps: usize,
    ) -> NdArrayTensor {
        run(&x, &fw, &bw, steps).0
    }

    fn dense(x: NdArrayTensor, w: NdArrayTensor, b: NdArrayTensor) -> NdArrayTensor {
        dense_forward(&x, &w, &b)
    }
}

#[derive(Debug)]
struct DenseBackward;

impl Backward<NdArray, 3> for DenseBackward {
    /// The input and the kernel.
    type State = (NdArrayTensor, NdArrayTensor);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let dy = grads.consume::<NdArray>(&ops.node);
        let (x, w) = &ops.state;
        let (xd, wd) = (dims(x), dims(w));
        let sizes = (xd[0], xd[1], wd[1]);
        let ids = ops.parents.map(|n| n.map(|n| n.id));
        dense_grads(grads, ids, (x, w), &floats(&dy), sizes);
    }
}

/// Registers the gradients of `x W + b` (parents x, w, b), given `dz`, the
/// gradient of its output (`[rows, out]`), for the parents that need one.
fn dense_grads(
    grads: &mut Gradients,
    [node_x, node_w, node_b]: [Option<NodeId>; 3],
    (x, w): (&NdArrayTensor, &NdArrayTensor),
    dz: &[f32],
    (rows, input, out): (usize, usize, usize),
) {
    let (xv, wv) = (floats(x), floats(w));
    if let Some(node) = node_x {
        let mut dx = vec![0.0; rows * input];
        let (dz_op, w_t) = (Operand::plain(dz, out), Operand::transposed(&wv, out));
        par_gemm(rows, out, input, dz_op, w_t, 0.0, &mut dx);
        grads.register::<NdArray>(node, tensor(dx, &[rows, input]));
    }
    if let Some(node) = node_w {
        let mut dw = vec![0.0; input * out];
        let (x_t, dz_op) = (Operand::transposed(&xv, input), Operand::plain(dz, out));
        par_gemm(input, rows, out, x_t, dz_op, 0.0, &mut dw);
        grads.register::<NdArray>(node, tensor(dw, &[input, out]));
    }
    if let Some(node) = node_b {
        grads.register::<NdArray>(node, tensor(column_sums(dz, dz, out, |d, _| d), &[out]));
    }
}

/// What the backward pass keeps of the forward pass.
#[derive(Debug)]
struct Saved {
    shape: Shape,
    x: NdArrayTensor,
    /// Forward then backward direction: ih, bias, hh.
    params: [NdArrayTensor; 6],
    traces: (DirTrace, DirTrace),
}

#[derive(Debug)]
struct BilstmBackward;

impl Backward<NdArray, 7> for BilstmBackward {
    type State = Arc<Saved>;

    fn backward(self, ops: Ops<Self::State, 7>, grads: &mut Gradients, _: &mut Checkpointer) {
        let dy = grads.consume::<NdArray>(&ops.node);
        let s = &ops.state;
        let p = &s.params;
        let fv = [floats(&p[0]), floats(&p[1]), floats(&p[2])];
        let bv = [floats(&p[3]), floats(&p[4]), floats(&p[5])];
        let (gf, gb, dx) = lstm_kernel::bidirectional_backward(
            s.shape,
            &floats(&s.x),
            (weights(&fv), weights(&bv)),
            (&s.traces.0, &s.traces.1),
            &floats(&dy),
        );
        let sh = s.shape;
        let (g4, rows) = (4 * sh.hidden, sh.steps * sh.batch);
        let outputs = [
            (dx, vec![rows, sh.input]),
            (gf.ih, vec![sh.input, g4]),
            (gf.bias, vec![g4]),
            (gf.hh, vec![sh.hidden, g4]),
            (gb.ih, vec![sh.input, g4]),
            (gb.bias, vec![g4]),
            (gb.hh, vec![sh.hidden, g4]),
        ];
        for (parent, (values, shape)) in ops.parents.into_iter().zip(outputs) {
            if let Some(node) = parent {
                grads.register::<NdArray>(node.id, tensor(values, &shape));
            }
        }
    }
}

impl<C: CheckpointStrategy> FusedBackend for Autodiff<NdArray, C> {
    fn front_train(
        d: DenseParams<Self>,
        n: NormParams<Self>,
        mask: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let nodes = [
            d.x.node(),
            d.w.node(),
            d.b.node(),
            n.gamma.node(),
            n.beta.node(),
            mask.node(),
        ];
        let d = DenseParams::<NdArray> {
            x: d.x.into_primitive(),
            w: d.w.into_primitive(),
            b: d.b.into_primitive(),
        };
        let n = NormParams::<NdArray> {
            gamma: n.gamma.into_primitive(),
            beta: n.beta.into_primitive(),
        };
        let mask = mask.into_primitive();
        match FrontBackward.prepare::<C>(nodes).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let (y, saved) = front_forward(&d, &n, &mask);
                prep.finish(Arc::new(saved), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(front_forward(&d, &n, &mask).0),
        }
    }

    fn dense(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let nodes = [x.node(), w.node(), b.node()];
        let (x, w, b) = (x.into_primitive(), w.into_primitive(), b.into_primitive());
        match DenseBackward.prepare::<C>(nodes).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let y = dense_forward(&x, &w, &b);
                prep.finish((x, w), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(dense_forward(&x, &w, &b)),
        }
    }

    fn bilstm(
        x: FloatTensor<Self>,
        fw: DirParams<Self>,
        bw: DirParams<Self>,
        steps: usize,
    ) -> FloatTensor<Self> {
        let nodes = [
            x.node(),
            fw.ih.node(),
            fw.bias.node(),
            fw.hh.node(),
            bw.ih.node(),
            bw.bias.node(),
            bw.hh.node(),
        ];
        let inner = |p: DirParams<Self>| DirParams::<NdArray> {
            ih: p.ih.into_primitive(),
            bias: p.bias.into_primitive(),
            hh: p.hh.into_primitive(),
        };
        let (x, fw, bw) = (x.into_primitive(), inner(fw), inner(bw));
        match BilstmBackward
            .prepare::<C>(nodes)
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (y, shape, tf, tb) = run(&x, &fw, &bw, steps);
                let saved = Saved {
                    shape,
                    x,
                    params: [fw.ih, fw.bias, fw.hh, bw.ih, bw.bias, bw.hh],
                    traces: (tf, tb),
                };
                prep.finish(Arc::new(saved), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(run(&x, &fw, &bw, steps).0),
        }
    }
}
