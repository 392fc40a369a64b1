//! The LSTM recurrence on plain slices, forward and backward through time
//! (BPTT): the arithmetic of the fused layer ([`super::fused`]), with
//! no burn types.
//!
//! One direction: one GEMM projects every step's input at once, one GEMM
//! per step adds the recurrent part in place, the gate nonlinearities run
//! over contiguous rows in a form the compiler vectorises ([`exp`]), and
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

use crate::gemm::{Operand, gemm, par_gemm};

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

/// e^x in f32, branch-free so that loops over it vectorise (libm's `expf`
/// is a call per element, which dominated the gates in issue 16's profile).
/// Cephes' `expf` reduction and polynomial: within 2 ulp of the exact value
/// on [-87, 88]; outside, the argument is clamped (exp(88) = 1.6e38 keeps
/// `1 / (1 + e)` and `2 / (e + 1)` finite: sigmoid and tanh saturate to
/// within 1e-38).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    // Adding 1.5 * 2^23 rounds to an integer, whose value sits in the low bits.
    const MAGIC: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let t = x * std::f32::consts::LOG2_E + MAGIC;
    let n = t - MAGIC;
    let n_int = t.to_bits() as i32 - MAGIC.to_bits() as i32;
    // ln 2 in two parts, so that n * ln 2 is exact enough.
    let r = x - n * 0.693_359_4 + n * 2.121_944_4e-4;
    let p = (((((1.987_569_1e-4 * r + 1.398_2e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 0.166_666_65)
        * r
        + 0.5)
        * r
        * r
        + r
        + 1.0;
    f32::from_bits(((n_int + 127) << 23) as u32) * p
}

/// sigmoid(x) = 1 / (1 + e^-x), in place.
#[inline(always)]
fn sigmoid(v: &mut [f32]) {
    for x in v {
        *x = 1.0 / (1.0 + exp(-*x));
    }
}

/// tanh(x) = 1 - 2 / (e^2x + 1) (not (e - 1) / (e + 1), which is NaN once e overflows).
#[inline(always)]
fn tanh1(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

#[inline(always)]
fn tanh(v: &mut [f32]) {
    for x in v {
        *x = tanh1(*x);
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
mod tests {
    use super::*;
    use crate::models::gradient_check::along_random_direction;
    use crate::rng::Rng;

    #[test]
    fn exp_is_within_two_ulp_and_saturates() {
        let mut worst = 0.0f64;
        for i in -86_900..=87_900 {
            let x = i as f32 * 1e-3;
            let want = f64::from(x).exp();
            let got = f64::from(exp(x));
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 2.5e-7, "relative error {worst}");
        // exp(88) bounds the large end, so sigmoid(-1e4) is 6e-39, not 0.
        assert!(1.0 / (1.0 + exp(1e4)) < 1e-38);
        assert!(exp(f32::NAN).is_nan());
        assert_eq!(1.0 / (1.0 + exp(-1e4)), 1.0);
        assert_eq!(tanh1(1e4), 1.0);
        assert_eq!(tanh1(-1e4), -1.0);
    }

    struct Case {
        s: Shape,
        x: Vec<f32>,
        w: [Vec<f32>; 6],
    }

    fn case(seed: u64) -> Case {
        case_of(seed, 2)
    }

    fn case_of(seed: u64, hidden: usize) -> Case {
        let s = Shape {
            steps: 4,
            batch: 3,
            input: 5,
            hidden,
        };
        let mut rng = Rng::new(seed);
        let mut draw =
            |len: usize| -> Vec<f32> { (0..len).map(|_| rng.normal() as f32 * 0.7).collect() };
        let g4 = 4 * s.hidden;
        let x = draw(s.steps * s.batch * s.input);
        let w = [
            draw(s.input * g4),
            draw(g4),
            draw(s.hidden * g4),
            draw(s.input * g4),
            draw(g4),
            draw(s.hidden * g4),
        ];
        Case { s, x, w }
    }

    fn dirs(w: &[Vec<f32>; 6]) -> (DirWeights<'_>, DirWeights<'_>) {
        (
            DirWeights {
                ih: &w[0],
                bias: &w[1],
                hh: &w[2],
            },
            DirWeights {
                ih: &w[3],
                bias: &w[4],
                hh: &w[5],
            },
        )
    }

    /// A fixed linear function of the outputs, so the loss depends on all of them.
    fn loss(c: &Case, x: &[f32], w: &[Vec<f32>; 6]) -> f64 {
        let (fw, bw) = dirs(w);
        let (tf, tb) = bidirectional_forward(c.s, x, fw, bw);
        let y = interleave(c.s.hidden, &tf.hidden, &tb.hidden);
        y.iter()
            .enumerate()
            .map(|(k, v)| f64::from(*v) * ((k % 7) as f64 - 3.0))
            .sum()
    }

    /// Backpropagation through time agrees with central finite differences
    /// along a random direction for every weight and the input (f32).
    #[test]
    fn gradients_match_finite_differences() {
        let c = case(7);
        let (fw, bw) = dirs(&c.w);
        let (tf, tb) = bidirectional_forward(c.s, &c.x, fw, bw);
        let dy: Vec<f32> = (0..tf.hidden.len() * 2)
            .map(|k| (k % 7) as f32 - 3.0)
            .collect();
        let (gf, gb, dx) = bidirectional_backward(c.s, &c.x, (fw, bw), (&tf, &tb), &dy);
        let analytic = [&gf.ih, &gf.bias, &gf.hh, &gb.ih, &gb.bias, &gb.hh, &dx];
        let mut rng = Rng::new(11);
        for (which, grad) in analytic.iter().enumerate() {
            let (along, numeric) = along_random_direction(grad, &mut rng, 1e-2, |step, d| {
                let (mut x, mut w) = (c.x.clone(), c.w.clone());
                let target = if which == 6 { &mut x } else { &mut w[which] };
                for (v, d) in target.iter_mut().zip(d) {
                    *v += step * d;
                }
                loss(&c, &x, &w)
            });
            let rel = (numeric - along).abs() / along.abs().max(1e-6);
            assert!(
                rel < 1e-2,
                "gradient {which}: backprop {along}, finite differences {numeric}"
            );
        }
    }

    /// The kernels compiled for AVX-512 and AVX2 give the baseline's bytes.
    #[test]
    fn every_vector_width_gives_the_same_bytes() {
        // 37 units: full 16- and 8-lane blocks and a remainder.
        let c = case_of(9, 37);
        let (fw, _) = dirs(&c.w);
        let base = forward_body(c.s, &c.x, fw, true);
        let dy = vec![0.5; base.hidden.len()];
        let grads = backward_body(c.s, &c.x, fw, true, &base, &dy);
        #[cfg(target_arch = "x86_64")]
        for (name, wide) in [("avx512f", true), ("avx2", false)] {
            if !std::arch::is_x86_feature_detected!("avx512f") && wide
                || !std::arch::is_x86_feature_detected!("avx2")
            {
                eprintln!("no {name} on this CPU: not compared");
                continue;
            }
            // SAFETY: the CPU has the feature (checked above).
            let (t, g) = unsafe {
                if wide {
                    let t = x86::forward_avx512(c.s, &c.x, fw, true);
                    let g = x86::backward_avx512(c.s, &c.x, fw, true, &t, &dy);
                    (t, g)
                } else {
                    let t = x86::forward_avx2(c.s, &c.x, fw, true);
                    let g = x86::backward_avx2(c.s, &c.x, fw, true, &t, &dy);
                    (t, g)
                }
            };
            assert_eq!(
                (&t.gates, &t.cells, &t.hidden),
                (&base.gates, &base.cells, &base.hidden),
                "{name}"
            );
            assert_eq!(
                (&g.ih, &g.bias, &g.hh, &g.x),
                (&grads.ih, &grads.bias, &grads.hh, &grads.x),
                "{name}"
            );
        }
    }

    #[test]
    fn the_bytes_do_not_depend_on_the_thread_count() {
        let c = case(3);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let (fw, bw) = dirs(&c.w);
                    let (tf, tb) = bidirectional_forward(c.s, &c.x, fw, bw);
                    let dy = vec![1.0; tf.hidden.len() * 2];
                    let (gf, gb, dx) = bidirectional_backward(c.s, &c.x, (fw, bw), (&tf, &tb), &dy);
                    (
                        interleave(c.s.hidden, &tf.hidden, &tb.hidden),
                        gf.ih,
                        gb.hh,
                        dx,
                    )
                })
        };
        assert_eq!(run(1), run(2));
    }
}
