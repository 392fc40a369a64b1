//! Activations built from f32 tensor ops. burn-ndarray 0.22 evaluates
//! `tanh` element by element in f64 (libm `tanh`), which took over half of
//! a DAE training step; `1 - 2 / (exp(2x) + 1)` in f32 ops is the same
//! function to within 1e-7 and several times faster (`make bench`).

use burn::tensor::Tensor;

/// tanh(x) = 1 - 2 / (exp(2x) + 1); saturates cleanly (exp overflowing to
/// infinity gives 1, underflowing to 0 gives -1).
pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    // Not (e - 1) / (e + 1): that is inf / inf = NaN once exp(2x) overflows.
    x.mul_scalar(2.0)
        .exp()
        .add_scalar(1.0)
        .recip()
        .mul_scalar(-2.0)
        .add_scalar(1.0)
}

/// sigmoid(x) = 1 / (1 + exp(-x)) in f32 ops (exp overflowing to infinity
/// gives 0, underflowing gives 1).
pub fn sigmoid<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.neg().exp().add_scalar(1.0).recip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn sigmoid_matches_the_f64_one_and_saturates() {
        let xs: Vec<f32> = vec![-1e4, -90.0, -3.0, 0.0, 0.5, 3.0, 90.0, 1e4];
        let device = crate::models::cpu();
        let t = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &device);
        let ys = crate::models::floats(sigmoid(t).into_data());
        for (x, y) in xs.iter().zip(ys) {
            let want = 1.0 / (1.0 + (-f64::from(*x)).exp());
            assert!(
                (f64::from(y) - want).abs() < 1e-7,
                "sigmoid({x}) = {y}, not {want}"
            );
        }
    }

    #[test]
    fn matches_the_f64_tanh() {
        let mut xs: Vec<f32> = (-400..=400).map(|i| i as f32 * 0.05).collect();
        xs.extend([-1e4, -90.0, 45.0, 90.0, 1e4]);
        let device = crate::models::cpu();
        let t = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &device);
        let ys = crate::models::floats(tanh(t).into_data());
        for (x, y) in xs.iter().zip(ys) {
            let want = f64::from(*x).tanh();
            assert!(
                (f64::from(y) - want).abs() < 2e-7,
                "tanh({x}) = {y}, not {want}"
            );
        }
    }
}
