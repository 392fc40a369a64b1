//! The kernel against a plain per-step LSTM, its gradients against finite
//! differences, and its nonlinearities against libm.

use super::gates::{exp, tanh1};
use super::*;
use crate::models::gradient_check::along_random_direction;
use gesture_core::rng::Rng;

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
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
    let mut compared: Vec<&str> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    for (name, wide) in [("avx512f", true), ("avx2", false)] {
        if !std::arch::is_x86_feature_detected!("avx512f") && wide
            || !std::arch::is_x86_feature_detected!("avx2")
        {
            // Reported below only when no width could be compared.
            continue;
        }
        compared.push(name);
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
    if compared.is_empty() {
        gesture_test_support::unsupported(
            "every_vector_width_gives_the_same_bytes",
            "no AVX2 on this CPU: only the baseline kernel runs, nothing to compare it with",
        );
    } else {
        println!("compared with the baseline: {}", compared.join(", "));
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
