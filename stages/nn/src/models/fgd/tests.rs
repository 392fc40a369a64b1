use super::*;
use burn::tensor::module::{conv_transpose1d, conv1d};
use burn::tensor::ops::{ConvOptions, ConvTransposeOptions};

fn random(shape: [usize; 3], rng: &mut Rng) -> Tensor<3> {
    let v: Vec<f32> = (0..shape.iter().product())
        .map(|_| rng.normal() as f32)
        .collect();
    Tensor::from_data(TensorData::new(v, shape), &crate::models::cpu())
}

fn max_diff(a: Tensor<3>, b: Tensor<3>) -> f32 {
    assert_eq!(a.dims(), b.dims());
    let (a, b) = (floats(a.into_data()), floats(b.into_data()));
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn im2col_convolutions_match_burns() {
    let mut rng = Rng::new(5);
    let device = crate::models::cpu();
    let bias = Tensor::<1>::from_data(TensorData::new(vec![0.5f32, -0.25, 1.0], [3]), &device);
    for (k, stride) in [(3, 1), (4, 2), (3, 2)] {
        let x = random([2, 5, 17], &mut rng);
        let w = random([3, 5, k], &mut rng);
        let ours = im2col_conv(x.clone().swap_dims(1, 2), w.clone(), bias.clone(), stride);
        let o = ConvOptions::new([stride], [0], [1], 1);
        let theirs = conv1d(x, w, Some(bias.clone()), o).swap_dims(1, 2);
        assert!(max_diff(ours, theirs) < 1e-4, "k {k} stride {stride}");
    }
    let x = random([2, 4, 9], &mut rng);
    let w = random([4, 3, 3], &mut rng);
    let conv = Conv {
        weight: Param::from_tensor(w.clone()),
        bias: Param::from_tensor(bias.clone()),
    };
    let o = ConvTransposeOptions::new([1], [0], [0], [1], 1);
    let theirs = conv_transpose1d(x.clone(), w, Some(bias), o).swap_dims(1, 2);
    let ours = conv.forward_transposed(x.swap_dims(1, 2));
    assert!(max_diff(ours, theirs) < 1e-4);
}

#[test]
fn windows_of_each_length_map_back_to_their_shape() {
    for window in [30, 60, 90] {
        let c = FgdConfig {
            dim: 42,
            window,
            feature: 32,
        };
        let device = crate::models::cpu();
        let net = c
            .build(&c.init(&mut Rng::new(1)).unwrap(), &device)
            .unwrap();
        let x = random([3, window, 42], &mut Rng::new(2));
        let mut mode = NormMode::Batch(Vec::new());
        let z = net.encode(x, &mut mode);
        assert_eq!(z.dims(), [3, 32]);
        let y = net.decode(z, &mut mode);
        assert_eq!(y.dims(), [3, window, 42]);
        let NormMode::Batch(seen) = mode else {
            unreachable!()
        };
        assert_eq!(seen.len(), 8);
    }
    let short = FgdConfig {
        dim: 42,
        window: 10,
        feature: 32,
    };
    assert!(short.init(&mut Rng::new(1)).is_err());
}
