//! The gate nonlinearities in a form the compiler vectorises: e^x without
//! a libm call, and sigmoid and tanh on top of it.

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
pub fn sigmoid(v: &mut [f32]) {
    for x in v {
        *x = 1.0 / (1.0 + exp(-*x));
    }
}

/// tanh(x) = 1 - 2 / (e^2x + 1) (not (e - 1) / (e + 1), which is NaN once e overflows).
#[inline(always)]
pub fn tanh1(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

#[inline(always)]
pub fn tanh(v: &mut [f32]) {
    for x in v {
        *x = tanh1(*x);
    }
}
