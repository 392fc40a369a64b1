//! The fused BiLSTM layer (see the parent module): the glue between ndarray
//! tensors and [`crate::models::lstm_kernel`], and its backward step.

use std::borrow::Cow;
use std::sync::Arc;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, NdArray};

use super::{DirParams, dims, floats, tensor};
use crate::models::lstm_kernel::{self, DirTrace, DirWeights, Shape};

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
pub(super) fn run(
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

/// [`super::FusedBackend::bilstm`] under autodiff.
pub(super) fn bilstm_tracked<C: CheckpointStrategy>(
    x: FloatTensor<Autodiff<NdArray, C>>,
    fw: DirParams<Autodiff<NdArray, C>>,
    bw: DirParams<Autodiff<NdArray, C>>,
    steps: usize,
) -> FloatTensor<Autodiff<NdArray, C>> {
    let nodes = [
        x.node(),
        fw.ih.node(),
        fw.bias.node(),
        fw.hh.node(),
        bw.ih.node(),
        bw.bias.node(),
        bw.hh.node(),
    ];
    let inner = |p: DirParams<Autodiff<NdArray, C>>| DirParams::<NdArray> {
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
