//! The LSTM recurrence on plain slices, forward and backward through time
//! (BPTT): the arithmetic of the fused layer ([`super::fused`]), with
//! no burn types.
//!
//! One direction: one GEMM projects every step's input at once, one GEMM
//! per step adds the recurrent part in place, the gate nonlinearities run
//! over contiguous rows in a form the compiler vectorises (`gates`), and
//! every buffer is allocated once per call, not per step. The backward pass
//! keeps the same shape: per step only the elementwise gate derivatives and
//! the one GEMM that carries the gradient to the previous step; the weight
//! and input gradients are three GEMMs over all steps at the end.
//!
//! A bidirectional layer runs its two directions at once (`rayon::join`);
//! each direction is single-threaded and the two never share a sum, so the
//! bytes are the same at any thread count.
//!
//! Layout: inputs `[steps * batch, input]` step-major (row `t * batch + n`),
//! kernels `[in, 4H]` with the gates in PyTorch's order i, f, g, o (burn's
//! `Linear` layout), hidden states `[steps * batch, H]` indexed by step.

use gesture_core::gemm::{Operand, gemm, par_gemm};

mod gates;
use gates::{sigmoid, tanh};

/// One direction's weights, row-major.
#[derive(Clone, Copy)]
pub struct DirWeights<'a> {
    /// Input kernel `[input, 4H]`.
    pub ih: &'a [f32],
    /// Bias `[4H]` (added once, with the input projection).
    pub bias: &'a [f32],
    /// Recurrent kernel `[H, 4H]`.
    pub hh: &'a [f32],
}

/// Sizes of one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    pub steps: usize,
    pub batch: usize,
    pub input: usize,
    pub hidden: usize,
}

impl Shape {
    fn rows(&self) -> usize {
        self.steps * self.batch
    }
}

/// What the backward pass needs of one direction's forward pass.
#[derive(Debug, Clone)]
pub struct DirTrace {
    /// Gate activations `[steps * batch, 4H]`: sigmoid(i), sigmoid(f), tanh(g), sigmoid(o).
    pub gates: Vec<f32>,
    /// Cell states `[steps * batch, H]`.
    pub cells: Vec<f32>,
    /// Hidden states `[steps * batch, H]`: the direction's output.
    pub hidden: Vec<f32>,
}

/// One direction's gradients.
#[derive(Debug, Clone)]
pub struct DirGrads {
    pub ih: Vec<f32>,
    pub bias: Vec<f32>,
    pub hh: Vec<f32>,
    /// With respect to the input `[steps * batch, input]`.
    pub x: Vec<f32>,
}

/// The steps in the order a direction visits them.
fn order(steps: usize, reverse: bool) -> Vec<usize> {
    if reverse {
        (0..steps).rev().collect()
    } else {
        (0..steps).collect()
    }
}

/// Rows `a` (mutable) and `b` (shared) of `size` values each, a != b.
fn two_rows(v: &mut [f32], size: usize, a: usize, b: usize) -> (&mut [f32], &[f32]) {
    assert_ne!(a, b);
    if a < b {
        let (lo, hi) = v.split_at_mut(b * size);
        (&mut lo[a * size..(a + 1) * size], &hi[..size])
    } else {
        let (lo, hi) = v.split_at_mut(a * size);
        (&mut hi[..size], &lo[b * size..(b + 1) * size])
    }
}

/// Calls `$body`'s function compiled for the widest vector unit the CPU has
/// (AVX-512, AVX2, else the baseline SSE2), so that the gate loops run 16,
/// 8 or 4 lanes wide. Single-precision IEEE arithmetic without fused
/// multiply-adds at every width, so every width gives the same bytes.
macro_rules! widest {
    ($body:ident, $avx512:ident, $avx2:ident, ($($arg:ident),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { x86::$avx512($($arg),*) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { x86::$avx2($($arg),*) };
            }
        }
        $body($($arg),*)
    }};
}

/// The kernels compiled with wider vector units, called by `widest!`.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;

    /// A forward and a backward kernel compiled with `$feature`.
    macro_rules! compiled_with {
        ($feature:literal, $forward:ident, $backward:ident) => {
            #[target_feature(enable = $feature)]
            pub fn $forward(s: Shape, x: &[f32], w: DirWeights, reverse: bool) -> DirTrace {
                forward_body(s, x, w, reverse)
            }

            #[target_feature(enable = $feature)]
            pub fn $backward(
                s: Shape,
                x: &[f32],
                w: DirWeights,
                reverse: bool,
                trace: &DirTrace,
                dh: &[f32],
            ) -> DirGrads {
                backward_body(s, x, w, reverse, trace, dh)
            }
        };
    }

    compiled_with!("avx512f", forward_avx512, backward_avx512);
    compiled_with!("avx2", forward_avx2, backward_avx2);
}

/// One direction over `x`, from the first step to the last or (`reverse`)
/// from the last to the first, starting from zero states.
pub fn forward(s: Shape, x: &[f32], w: DirWeights, reverse: bool) -> DirTrace {
    widest!(
        forward_body,
        forward_avx512,
        forward_avx2,
        (s, x, w, reverse)
    )
}

#[inline(always)]
fn forward_body(s: Shape, x: &[f32], w: DirWeights, reverse: bool) -> DirTrace {
    let (n, h, g4) = (s.batch, s.hidden, 4 * s.hidden);
    assert_eq!(x.len(), s.rows() * s.input, "lstm: input size");
    assert_eq!(
        (w.ih.len(), w.bias.len(), w.hh.len()),
        (s.input * g4, g4, h * g4)
    );
    let mut gates = vec![0.0; s.rows() * g4];
    for row in gates.chunks_exact_mut(g4) {
        row.copy_from_slice(w.bias);
    }
    par_gemm(
        s.rows(),
        s.input,
        g4,
        Operand::plain(x, s.input),
        Operand::plain(w.ih, g4),
        1.0,
        &mut gates,
    );
    let mut cells = vec![0.0; s.rows() * h];
    let mut hidden = vec![0.0; s.rows() * h];
    let mut tanh_c = vec![0.0; h];
    let mut prev: Option<usize> = None;
    for t in order(s.steps, reverse) {
        let block = &mut gates[t * n * g4..(t + 1) * n * g4];
        if let Some(p) = prev {
            let h_prev = &hidden[p * n * h..(p + 1) * n * h];
            gemm(
                n,
                h,
                g4,
                Operand::plain(h_prev, h),
                Operand::plain(w.hh, g4),
                1.0,
                block,
            );
        }
        let (c_block, c_prev_block) = match prev {
            Some(p) => {
                let (c, c_prev) = two_rows(&mut cells, n * h, t, p);
                (c, Some(c_prev))
            }
            None => (&mut cells[t * n * h..(t + 1) * n * h], None),
        };
        let h_block = &mut hidden[t * n * h..(t + 1) * n * h];
        for b in 0..n {
            let row = &mut block[b * g4..(b + 1) * g4];
            let (i, rest) = row.split_at_mut(h);
            let (f, rest) = rest.split_at_mut(h);
            let (g, o) = rest.split_at_mut(h);
            sigmoid(i);
            sigmoid(f);
            tanh(g);
            sigmoid(o);
            // Slices of exactly h values, so the loops need no bounds checks.
            let (i, f, g, o) = (&i[..h], &f[..h], &g[..h], &o[..h]);
            let c = &mut c_block[b * h..(b + 1) * h][..h];
            match c_prev_block {
                Some(cp) => {
                    let cp = &cp[b * h..(b + 1) * h][..h];
                    for k in 0..h {
                        c[k] = f[k] * cp[k] + i[k] * g[k];
                    }
                }
                None => {
                    for k in 0..h {
                        c[k] = i[k] * g[k];
                    }
                }
            }
            tanh_c.copy_from_slice(c);
            tanh(&mut tanh_c);
            let hr = &mut h_block[b * h..(b + 1) * h][..h];
            let tanh_c = &tanh_c[..h];
            for k in 0..h {
                hr[k] = o[k] * tanh_c[k];
            }
        }
        prev = Some(t);
    }
    DirTrace {
        gates,
        cells,
        hidden,
    }
}

/// Gradients of one direction, given `dh` (`[steps * batch, H]`): the
/// loss's gradient with respect to each step's hidden state from above.
pub fn backward(
    s: Shape,
    x: &[f32],
    w: DirWeights,
    reverse: bool,
    trace: &DirTrace,
    dh: &[f32],
) -> DirGrads {
    widest!(
        backward_body,
        backward_avx512,
        backward_avx2,
        (s, x, w, reverse, trace, dh)
    )
}

#[inline(always)]
fn backward_body(
    s: Shape,
    x: &[f32],
    w: DirWeights,
    reverse: bool,
    trace: &DirTrace,
    dh: &[f32],
) -> DirGrads {
    let (n, h, g4) = (s.batch, s.hidden, 4 * s.hidden);
    assert_eq!(dh.len(), s.rows() * h, "lstm: output gradient size");
    let mut dgates = vec![0.0; s.rows() * g4];
    let mut dh_next = vec![0.0; n * h];
    let mut dc_next = vec![0.0; n * h];
    let mut tanh_c = vec![0.0; h];
    let zeros = vec![0.0; h];
    let seq = order(s.steps, reverse);
    for (pos, &t) in seq.iter().enumerate().rev() {
        let prev = pos.checked_sub(1).map(|q| seq[q]);
        for b in 0..n {
            let r = t * n + b;
            let a = &trace.gates[r * g4..(r + 1) * g4];
            let (ai, af, ag, ao) = (&a[..h], &a[h..2 * h], &a[2 * h..3 * h], &a[3 * h..]);
            let c = &trace.cells[r * h..(r + 1) * h];
            let cp = match prev {
                Some(p) => &trace.cells[(p * n + b) * h..(p * n + b + 1) * h],
                None => &zeros[..],
            };
            tanh_c.copy_from_slice(c);
            tanh(&mut tanh_c);
            let d = &mut dgates[r * g4..(r + 1) * g4];
            let (di, rest) = d.split_at_mut(h);
            let (df, rest) = rest.split_at_mut(h);
            let (dg, do_) = rest.split_at_mut(h);
            let dhn = &mut dh_next[b * h..(b + 1) * h];
            let dcn = &mut dc_next[b * h..(b + 1) * h];
            let dh_row = &dh[r * h..(r + 1) * h];
            // Slices of exactly h values, so the loop needs no bounds checks.
            let (ai, af, ag, ao, cp) = (&ai[..h], &af[..h], &ag[..h], &ao[..h], &cp[..h]);
            let (di, df, dg, do_) = (&mut di[..h], &mut df[..h], &mut dg[..h], &mut do_[..h]);
            let (dhn, dcn, dh_row, tanh_c) =
                (&mut dhn[..h], &mut dcn[..h], &dh_row[..h], &tanh_c[..h]);
            for k in 0..h {
                let dhk = dh_row[k] + dhn[k];
                let tc = tanh_c[k];
                let dc = dcn[k] + dhk * ao[k] * (1.0 - tc * tc);
                do_[k] = dhk * tc * ao[k] * (1.0 - ao[k]);
                di[k] = dc * ag[k] * ai[k] * (1.0 - ai[k]);
                dg[k] = dc * ai[k] * (1.0 - ag[k] * ag[k]);
                df[k] = dc * cp[k] * af[k] * (1.0 - af[k]);
                dcn[k] = dc * af[k];
            }
        }
        if prev.is_some() {
            let block = &dgates[t * n * g4..(t + 1) * n * g4];
            gemm(
                n,
                g4,
                h,
                Operand::plain(block, g4),
                Operand::transposed(w.hh, g4),
                0.0,
                &mut dh_next,
            );
        }
    }
    // dW_hh = sum over steps of h_prev^T dG: the hidden rows shifted by one step.
    let mut dhh = vec![0.0; h * g4];
    if s.steps > 1 {
        let k = (s.steps - 1) * n;
        let (h_prev, dg) = if reverse {
            (&trace.hidden[n * h..], &dgates[..k * g4])
        } else {
            (&trace.hidden[..k * h], &dgates[n * g4..])
        };
        par_gemm(
            h,
            k,
            g4,
            Operand::transposed(h_prev, h),
            Operand::plain(dg, g4),
            0.0,
            &mut dhh,
        );
    }
    let mut dih = vec![0.0; s.input * g4];
    par_gemm(
        s.input,
        s.rows(),
        g4,
        Operand::transposed(x, s.input),
        Operand::plain(&dgates, g4),
        0.0,
        &mut dih,
    );
    let mut dbias = vec![0.0; g4];
    for row in dgates.chunks_exact(g4) {
        for (acc, v) in dbias.iter_mut().zip(row) {
            *acc += v;
        }
    }
    let mut dx = vec![0.0; s.rows() * s.input];
    par_gemm(
        s.rows(),
        g4,
        s.input,
        Operand::plain(&dgates, g4),
        Operand::transposed(w.ih, g4),
        0.0,
        &mut dx,
    );
    DirGrads {
        ih: dih,
        bias: dbias,
        hh: dhh,
        x: dx,
    }
}

/// Both directions over `x` at once: the forward one first to last, the
/// backward one last to first.
pub fn bidirectional_forward(
    s: Shape,
    x: &[f32],
    fw: DirWeights,
    bw: DirWeights,
) -> (DirTrace, DirTrace) {
    rayon::join(|| forward(s, x, fw, false), || forward(s, x, bw, true))
}

/// The two directions' hidden states side by side, `[steps * batch, 2H]`:
/// row r is `[fw_r, bw_r]`.
pub fn interleave(h: usize, fw: &[f32], bw: &[f32]) -> Vec<f32> {
    let mut out = Vec::with_capacity(2 * fw.len());
    for (f, b) in fw.chunks_exact(h).zip(bw.chunks_exact(h)) {
        out.extend_from_slice(f);
        out.extend_from_slice(b);
    }
    out
}

/// Gradients of both directions and of the shared input, given `dy`
/// (`[steps * batch, 2H]`, the layout of [`interleave`]).
pub fn bidirectional_backward(
    s: Shape,
    x: &[f32],
    (fw, bw): (DirWeights, DirWeights),
    (tf, tb): (&DirTrace, &DirTrace),
    dy: &[f32],
) -> (DirGrads, DirGrads, Vec<f32>) {
    let h = s.hidden;
    assert_eq!(dy.len(), s.rows() * 2 * h, "bilstm: output gradient size");
    let half = |k: usize| -> Vec<f32> {
        dy.chunks_exact(2 * h)
            .flat_map(|r| r[k * h..(k + 1) * h].iter().copied())
            .collect()
    };
    let (gf, gb) = rayon::join(
        || backward(s, x, fw, false, tf, &half(0)),
        || backward(s, x, bw, true, tb, &half(1)),
    );
    let dx = gf.x.iter().zip(&gb.x).map(|(a, b)| a + b).collect();
    (gf, gb, dx)
}

#[cfg(test)]
mod tests;
