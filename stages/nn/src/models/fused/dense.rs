//! The fused dense layer and training front (see the parent module): their
//! forward passes on ndarray tensors and their backward steps.

use std::sync::Arc;

use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, NdArray};

use super::{DenseParams, NormParams, dims, floats, tensor};
use gesture_core::gemm::{Operand, par_gemm};

/// BatchNorm's variance epsilon (as [`super::super::bilstm`]'s).
const NORM_EPS: f32 = 1e-5;

/// `x W + b`.
pub(super) fn dense_forward(
    x: &NdArrayTensor,
    w: &NdArrayTensor,
    b: &NdArrayTensor,
) -> NdArrayTensor {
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
pub(super) struct FrontSaved {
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
pub(super) fn front_forward(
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

/// [`super::FusedBackend::front_train`] under autodiff.
pub(super) fn front_tracked<C: CheckpointStrategy>(
    d: DenseParams<Autodiff<NdArray, C>>,
    n: NormParams<Autodiff<NdArray, C>>,
    mask: FloatTensor<Autodiff<NdArray, C>>,
) -> FloatTensor<Autodiff<NdArray, C>> {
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

/// [`super::FusedBackend::dense`] under autodiff.
pub(super) fn dense_tracked<C: CheckpointStrategy>(
    x: FloatTensor<Autodiff<NdArray, C>>,
    w: FloatTensor<Autodiff<NdArray, C>>,
    b: FloatTensor<Autodiff<NdArray, C>>,
) -> FloatTensor<Autodiff<NdArray, C>> {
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
