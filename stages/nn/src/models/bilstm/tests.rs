//! The gesture network's shapes, gradients and fused/unfused agreement.

use super::*;
use crate::models::gradient_check::along_random_direction;
use gesture_core::rng::Rng;

fn small() -> GestureNetConfig {
    GestureNetConfig {
        input: 6,
        window: 5,
        dense: 8,
        hidden: 4,
        context: 3,
        output: 2,
        dropout: 0.5,
        lstm: LstmImpl::Auto,
    }
}

fn window(c: &GestureNetConfig, n: usize, rng: &mut Rng, device: &Device) -> Vec<Tensor<2>> {
    (0..c.window)
        .map(|_| {
            let v: Vec<f32> = (0..n * c.input).map(|_| rng.normal() as f32).collect();
            Tensor::from_data(TensorData::new(v, [n, c.input]), device)
        })
        .collect()
}

#[test]
fn weights_round_trip_and_the_output_has_the_codes_shape() {
    let c = GestureNetConfig::default();
    let device = crate::models::cpu();
    let w = c.init(&mut Rng::new(1));
    let net = c.build(&w, &device).unwrap();
    assert_eq!(net.weights(), w);
    let n_params: usize = w.0.values().map(|a| a.values.len()).sum();
    // 412x512 + 512 dense, 2 x 512 norm, the LSTMs, context and output.
    let lstm = |i: usize| i * 512 + 512 + 128 * 512;
    let want = 412 * 512
        + 512
        + 1024
        + 2 * lstm(512)
        + 2 * lstm(256)
        + 256 * 128
        + 128
        + 2 * lstm(128)
        + 256 * 40
        + 40;
    assert_eq!(n_params, want);
    let stats = NormStats {
        mean: vec![0.0; 512],
        var: vec![1.0; 512],
    };
    let y = net.forward(
        window(&c, 3, &mut Rng::new(2), &device),
        Pass::Infer(&stats),
    );
    assert_eq!(y.dims(), [3, 40]);
    // A wrong shape is refused, naming the tensor.
    let mut bad = w.clone();
    bad.insert("out.bias".into(), vec![41], vec![0.0; 41]);
    let e = c.build(&bad, &device).unwrap_err().to_string();
    assert!(e.contains("out.bias"), "{e}");
}

/// Every parameter's gradient of the network's L2 loss, and the output.
fn grads_of(
    net: &GestureNet,
    c: &GestureNetConfig,
    x: &[Tensor<2>],
    masks: &[Vec<f32>],
) -> (Vec<f32>, Vec<(String, Vec<f32>)>) {
    let ad = crate::models::cpu().autodiff();
    let n = x[0].dims()[0];
    let steps = x
        .iter()
        .map(|t| Tensor::from_data(t.to_data(), &ad))
        .collect();
    let masks = masks
        .iter()
        .map(|m| Tensor::from_data(TensorData::new(m.clone(), [n, c.dense]), &ad))
        .collect();
    let y = net.forward(steps, Pass::Train(masks));
    let out = floats(y.clone().into_data());
    let grads = y.powi_scalar(2).sum().backward();
    let mut all = Vec::new();
    let mut put = |name: &str, p: &burn::module::Param<Tensor<2>>| {
        all.push((
            name.to_string(),
            floats(p.val().grad(&grads).expect("a gradient").into_data()),
        ));
    };
    put("front", &net.front.weight);
    for (name, l) in [
        ("enc1_fw", &net.enc1_fw),
        ("enc1_bw", &net.enc1_bw),
        ("enc2_fw", &net.enc2_fw),
        ("enc2_bw", &net.enc2_bw),
        ("dec_fw", &net.dec_fw),
        ("dec_bw", &net.dec_bw),
    ] {
        put(&format!("{name}.ih"), &l.ih.weight);
        put(&format!("{name}.hh"), &l.hh.weight);
    }
    put("ctx", &net.ctx.weight);
    put("out", &net.out.weight);
    let bias = net
        .enc2_bw
        .ih
        .bias
        .as_ref()
        .unwrap()
        .val()
        .grad(&grads)
        .unwrap();
    all.push(("enc2_bw.bias".into(), floats(bias.into_data())));
    let gamma = net.norm.gamma.val().grad(&grads).unwrap();
    all.push(("norm.gamma".into(), floats(gamma.into_data())));
    (out, all)
}

/// The fused layers compute the per-step network's function and
/// gradients: every parameter's gradient within 1e-4 relative (L2).
#[test]
fn the_fused_layers_match_the_per_step_ones() {
    let mut c = small();
    c.window = 7;
    let ad = crate::models::cpu().autodiff();
    let mut w = c.init(&mut Rng::new(3));
    let (i, o) = (2 * c.hidden, c.output);
    let mut r = Rng::new(5);
    w.insert(
        "out.weight".into(),
        vec![i, o],
        (0..i * o).map(|_| (r.uniform() - 0.5) as f32).collect(),
    );
    let n = 5;
    let x = window(&c, n, &mut Rng::new(4), &crate::models::cpu());
    let masks: Vec<Vec<f32>> = (0..c.window)
        .map(|_| {
            let mut m = vec![1.0f32; n * c.dense];
            r.fill_mask(&mut m, 0.3, 1.0 / 0.7);
            m
        })
        .collect();
    let fused = c.build(&w, &ad).unwrap();
    assert!(fused.fused, "the ndarray backend runs the fused layer");
    let unfused = GestureNetConfig {
        lstm: LstmImpl::Unfused,
        ..c.clone()
    }
    .build(&w, &ad)
    .unwrap();
    assert!(!unfused.fused);
    let (yf, gf) = grads_of(&fused, &c, &x, &masks);
    let (yu, gu) = grads_of(&unfused, &c, &x, &masks);
    let rel = |a: &[f32], b: &[f32]| {
        let d: f64 = a.iter().zip(b).map(|(a, b)| f64::from(a - b).powi(2)).sum();
        let n: f64 = b.iter().map(|b| f64::from(*b).powi(2)).sum();
        (d / n.max(1e-30)).sqrt()
    };
    assert!(rel(&yf, &yu) < 1e-5, "outputs differ by {}", rel(&yf, &yu));
    for ((name, a), (_, b)) in gf.iter().zip(&gu) {
        assert!(b.iter().any(|v| *v != 0.0), "{name}: no gradient");
        assert!(
            rel(a, b) < 1e-4,
            "{name}: fused and per-step gradients differ by {}",
            rel(a, b)
        );
    }
    // Inference, batch statistics fixed.
    let stats = NormStats {
        mean: vec![0.1; c.dense],
        var: vec![0.8; c.dense],
    };
    let infer = |net: &GestureNet| {
        floats(
            net.valid()
                .forward(x.clone(), Pass::Infer(&stats))
                .into_data(),
        )
    };
    assert!(rel(&infer(&fused), &infer(&unfused)) < 1e-5);
}

/// Backpropagation through the whole network agrees with central finite
/// differences on a small one (f32: a relative 2e-2 on the larger gradients).
#[test]
fn gradients_match_finite_differences() {
    let c = small();
    let cpu = crate::models::cpu();
    let ad = cpu.clone().autodiff();
    let mut w = c.init(&mut Rng::new(3));
    // The output layer starts at zero; give it values so that every
    // layer below it has a gradient to check.
    let (i, o) = (2 * c.hidden, c.output);
    let mut r = Rng::new(5);
    let out: Vec<f32> = (0..i * o).map(|_| (r.uniform() - 0.5) as f32).collect();
    w.insert("out.weight".into(), vec![i, o], out);
    let x = window(&c, 4, &mut Rng::new(4), &cpu);
    let target: Vec<f32> = (0..8).map(|k| k as f32 * 0.1).collect();
    let loss_of = |w: &Weights, device: &Device| -> Tensor<1> {
        let net = c.build(w, device).unwrap();
        let steps = x
            .iter()
            .map(|t| Tensor::from_data(t.to_data(), device))
            .collect();
        // Training pass (batch statistics), masks of ones: deterministic.
        let masks = (0..c.window)
            .map(|_| Tensor::ones([4, c.dense], device))
            .collect();
        let y = net.forward(steps, Pass::Train(masks));
        let t = Tensor::<2>::from_data(TensorData::new(target.clone(), [4, 2]), device);
        (y - t).powi_scalar(2).mean()
    };
    let net = c.build(&w, &ad).unwrap();
    let loss = {
        let steps = x
            .iter()
            .map(|t| Tensor::from_data(t.to_data(), &ad))
            .collect();
        let masks = (0..c.window)
            .map(|_| Tensor::ones([4, c.dense], &ad))
            .collect();
        let y = net.forward(steps, Pass::Train(masks));
        let t = Tensor::<2>::from_data(TensorData::new(target.clone(), [4, 2]), &ad);
        (y - t).powi_scalar(2).mean()
    };
    let grads = loss.backward();
    let grad_of = |p: &burn::module::Param<Tensor<2>>| -> Vec<f32> {
        floats(p.val().grad(&grads).expect("a gradient").into_data())
    };
    let checks = [
        ("front.weight", grad_of(&net.front.weight)),
        ("enc1_fw.hh.weight", grad_of(&net.enc1_fw.hh.weight)),
        ("enc2_bw.ih.weight", grad_of(&net.enc2_bw.ih.weight)),
        ("dec_fw.hh.weight", grad_of(&net.dec_fw.hh.weight)),
        ("out.weight", grad_of(&net.out.weight)),
    ];
    let value = |w: &Weights| f64::from(loss_of(w, &cpu).into_scalar::<f32>());
    // Directional derivatives along a random +-1 direction per tensor.
    let mut bad = Vec::new();
    let mut rng = Rng::new(5);
    for (name, analytic) in checks {
        let (along, numeric) = along_random_direction(&analytic, &mut rng, 1e-2, |step, d| {
            let mut w = w.clone();
            for (v, d) in w.0.get_mut(name).unwrap().values.iter_mut().zip(d) {
                *v += step * d;
            }
            value(&w)
        });
        let rel = (numeric - along).abs() / along.abs().max(1e-9);
        if rel >= 2e-2 {
            bad.push(format!(
                "{name}: backprop {along}, finite differences {numeric}"
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
