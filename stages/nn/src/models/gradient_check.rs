//! Test helper: a gradient checked against central finite differences along
//! one random +-1 direction (the sum over every entry lifts the signal well
//! above f32 rounding, where entry-by-entry differences would drown in it).

use gesture_core::rng::Rng;

/// (backprop, finite differences) of the derivative along a random +-1
/// direction `d` (drawn from `rng`, one entry per value of `analytic`):
/// `analytic . d` against `(loss(+h d) - loss(-h d)) / 2h`, where
/// `loss(sign, d)` is the loss with the checked values moved by `sign * h * d`.
pub fn along_random_direction(
    analytic: &[f32],
    rng: &mut Rng,
    h: f32,
    loss: impl Fn(f32, &[f32]) -> f64,
) -> (f64, f64) {
    let d: Vec<f32> = analytic
        .iter()
        .map(|_| if rng.uniform() < 0.5 { -1.0 } else { 1.0 })
        .collect();
    let along: f64 = analytic.iter().zip(&d).map(|(g, d)| f64::from(g * d)).sum();
    let numeric = (loss(h, &d) - loss(-h, &d)) / (2.0 * f64::from(h));
    (along, numeric)
}
