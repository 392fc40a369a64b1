//! A linear baseline beside the paper's network: each frame's inputs (the
//! vectoriser's row of that frame alone, no context window) mapped to its
//! DAE code by ridge regression, the penalty picked on the dev split.
//!
//! Owns [`RidgeParams`], [`fit`] and [`RidgeModel`]. Why it is here: a
//! model family any new network must beat, cheap enough to train in
//! seconds, and the proof that a model enters the pipeline through the
//! registry alone. The solve is closed-form and sequential in f64 (faer's
//! Cholesky factorisation, no threads), so its bytes do not depend on the
//! thread count.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use crate::gesture::predict::CodePredictor;
use crate::gesture::windows::Sequences;
use crate::models::weights::{Weights, model_from_files};
use gesture_core::error::InputError;
use gesture_text::layout::Group;

/// Code version of the ridge stage; bump when its output changes.
pub const VERSION: u32 = 1;

/// The `[ridge]` params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RidgeParams {
    /// Fit the baseline (off by default: the paper's systems alone).
    pub train: bool,
    /// Input groups; empty (the default): the `[model] inputs`, so that the
    /// baseline and the network see the same frames' features.
    pub inputs: Vec<Group>,
    /// Penalties tried, as a multiple of the train frame count (the
    /// diagonal of XᵀX for standardised inputs); the lowest dev MSE wins,
    /// the first on a tie.
    pub penalties: Vec<f64>,
}

impl Default for RidgeParams {
    fn default() -> Self {
        Self {
            train: false,
            inputs: Vec::new(),
            penalties: vec![0.0001, 0.001, 0.01, 0.1, 1.0, 10.0],
        }
    }
}

impl RidgeParams {
    pub fn check(&self) -> Result<(), InputError> {
        if self.penalties.is_empty() || self.penalties.iter().any(|p| !(p.is_finite() && *p > 0.0))
        {
            return Err(InputError::at(
                "ridge.penalties",
                format!(
                    "needs one or more positive penalties, got {:?}",
                    self.penalties
                ),
            ));
        }
        if self.inputs.is_empty() {
            return Err(InputError::at(
                "ridge.inputs",
                "needs at least one input group",
            ));
        }
        Ok(())
    }
}

/// A fitted ridge regression: standardised inputs to codes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RidgeModel {
    pub inputs: Vec<Group>,
    pub input_width: usize,
    pub code_width: usize,
    /// The penalty picked (a multiple of the train frame count).
    pub penalty: f64,
    /// Dev MSE (code units, mean over values) of each penalty tried, in order.
    pub dev_mse: Vec<f64>,
    pub train_frames: usize,
    /// `x_mean`, `x_std` (`[input_width]`), `y_mean` (`[code_width]`) and
    /// `w` (`[input_width, code_width]`); in weights.json.
    #[serde(skip)]
    pub weights: Weights,
}

/// Per-column mean and std of `x` (std 1 where a column is constant).
fn moments(x: &Sequences) -> (Vec<f64>, Vec<f64>) {
    let (n, d) = (x.rows().max(1) as f64, x.width);
    let mut mean = vec![0.0; d];
    for r in 0..x.rows() {
        for (m, &v) in mean.iter_mut().zip(x.row(r)) {
            *m += f64::from(v);
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = vec![0.0; d];
    for r in 0..x.rows() {
        for ((s, &v), m) in var.iter_mut().zip(x.row(r)).zip(&mean) {
            *s += (f64::from(v) - m).powi(2);
        }
    }
    let std = var
        .iter()
        .map(|s| (s / n).sqrt())
        .map(|s| if s > 1e-12 { s } else { 1.0 })
        .collect();
    (mean, std)
}

/// Ridge regression from `train_x` to `train_codes`, the penalty picked by
/// the MSE on (`dev_x`, `dev_codes`).
pub fn fit(
    train_x: &Sequences,
    train_codes: &Sequences,
    dev_x: &Sequences,
    dev_codes: &Sequences,
    params: &RidgeParams,
) -> Result<RidgeModel, InputError> {
    params.check()?;
    let (n, d, c) = (train_x.rows(), train_x.width, train_codes.width);
    if n == 0 || train_codes.rows() != n {
        return Err(InputError::new(format!(
            "the ridge baseline needs train frames with codes: {n} input rows, {} code rows",
            train_codes.rows()
        )));
    }
    if dev_x.rows() == 0 {
        return Err(InputError::new(
            "the ridge baseline picks its penalty on the dev split, which has no frames",
        ));
    }
    let (x_mean, x_std) = moments(train_x);
    let (y_mean, _) = moments(train_codes);
    let standard = |x: &Sequences, r: usize| -> Vec<f64> {
        x.row(r)
            .iter()
            .zip(x_mean.iter().zip(&x_std))
            .map(|(&v, (m, s))| (f64::from(v) - m) / s)
            .collect()
    };
    // XᵀX and XᵀY over the standardised, centred rows, in row order.
    let (mut gram, mut cross) = (Mat::<f64>::zeros(d, d), Mat::<f64>::zeros(d, c));
    for r in 0..n {
        let x = standard(train_x, r);
        let y = train_codes.row(r);
        for i in 0..d {
            for j in 0..=i {
                gram[(i, j)] += x[i] * x[j];
            }
            for (k, (&v, m)) in y.iter().zip(&y_mean).enumerate() {
                cross[(i, k)] += x[i] * (f64::from(v) - m);
            }
        }
    }
    for i in 0..d {
        for j in 0..i {
            gram[(j, i)] = gram[(i, j)];
        }
    }
    let dev_rows: Vec<Vec<f64>> = (0..dev_x.rows()).map(|r| standard(dev_x, r)).collect();
    let mut best: Option<(f64, Mat<f64>)> = None;
    let mut dev_mse = Vec::new();
    for &penalty in &params.penalties {
        let mut a = gram.clone();
        for i in 0..d {
            a[(i, i)] += penalty * n as f64;
        }
        let llt = a.llt(Side::Lower).map_err(|e| {
            InputError::new(format!(
                "ridge penalty {penalty}: not positive definite ({e:?})"
            ))
        })?;
        let w = llt.solve(&cross);
        let mut sum = 0.0;
        for (x, r) in dev_rows.iter().zip(0..) {
            for (k, (&truth, m)) in dev_codes.row(r).iter().zip(&y_mean).enumerate() {
                let p: f64 = m + (0..d).map(|i| x[i] * w[(i, k)]).sum::<f64>();
                sum += (p - f64::from(truth)).powi(2);
            }
        }
        let mse = sum / (dev_rows.len() * c) as f64;
        dev_mse.push(mse);
        if best.as_ref().is_none_or(|(b, _)| mse < *b) {
            best = Some((penalty, w));
        }
    }
    let (penalty, w) = best.expect("one or more penalties");
    let mut weights = Weights::default();
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
    weights.insert("x_mean".into(), vec![d], f32s(&x_mean));
    weights.insert("x_std".into(), vec![d], f32s(&x_std));
    weights.insert("y_mean".into(), vec![c], f32s(&y_mean));
    let w_rows: Vec<f32> = (0..d)
        .flat_map(|i| (0..c).map(move |k| (i, k)))
        .map(|(i, k)| w[(i, k)] as f32)
        .collect();
    weights.insert("w".into(), vec![d, c], w_rows);
    Ok(RidgeModel {
        inputs: params.inputs.clone(),
        input_width: d,
        code_width: c,
        penalty,
        dev_mse,
        train_frames: n,
        weights,
    })
}

impl RidgeModel {
    /// The model from its config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (RidgeModel, _) = model_from_files(config, weights)?;
        let (d, c) = (m.input_width, m.code_width);
        for (name, shape) in [
            ("x_mean", vec![d]),
            ("x_std", vec![d]),
            ("y_mean", vec![c]),
            ("w", vec![d, c]),
        ] {
            w.get(name, &shape)
                .map_err(|e| InputError::new(e.to_string()).in_file("weights.json"))?;
        }
        m.weights = w;
        Ok(m)
    }

    fn tensor(&self, name: &str, shape: &[usize]) -> &[f32] {
        self.weights
            .get(name, shape)
            .expect("checked when the model was made or loaded")
    }
}

impl CodePredictor for RidgeModel {
    fn inputs(&self) -> &[Group] {
        &self.inputs
    }

    fn code_width(&self) -> usize {
        self.code_width
    }

    fn predict_codes(&self, x: &Sequences) -> Result<Vec<f32>, InputError> {
        let (d, c) = (self.input_width, self.code_width);
        if x.width != d {
            return Err(InputError::new(format!(
                "inputs of {} values per frame, the ridge baseline was fitted on {d}",
                x.width
            )));
        }
        let (mean, std) = (self.tensor("x_mean", &[d]), self.tensor("x_std", &[d]));
        let (y_mean, w) = (self.tensor("y_mean", &[c]), self.tensor("w", &[d, c]));
        let mut out = Vec::with_capacity(x.rows() * c);
        for r in 0..x.rows() {
            let mut y: Vec<f64> = y_mean.iter().map(|&v| f64::from(v)).collect();
            for (i, &v) in x.row(r).iter().enumerate() {
                let z = (f64::from(v) - f64::from(mean[i])) / f64::from(std[i]);
                for (k, acc) in y.iter_mut().enumerate() {
                    *acc += z * f64::from(w[i * c + k]);
                }
            }
            out.extend(y.into_iter().map(|v| v as f32));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seqs(width: usize, rows: &[Vec<f32>]) -> Sequences {
        let mut s = Sequences::new(width);
        s.push(&rows.concat());
        s
    }

    #[test]
    fn recovers_a_linear_map_and_round_trips_through_its_files() {
        // y = [2 x0 - x1 + 1, 0.5 x1]: a small penalty recovers it.
        let xs: Vec<Vec<f32>> = (0..60)
            .map(|i| vec![(i as f32 * 0.37).sin(), (i as f32 * 0.11).cos() * 3.0])
            .collect();
        let ys: Vec<Vec<f32>> = xs
            .iter()
            .map(|x| vec![2.0 * x[0] - x[1] + 1.0, 0.5 * x[1]])
            .collect();
        let (x, y) = (seqs(2, &xs[..40]), seqs(2, &ys[..40]));
        let (dx, dy) = (seqs(2, &xs[40..]), seqs(2, &ys[40..]));
        let params = RidgeParams {
            inputs: vec![Group::Audio],
            penalties: vec![10.0, 1e-6],
            ..RidgeParams::default()
        };
        let m = fit(&x, &y, &dx, &dy, &params).unwrap();
        assert_eq!(m.penalty, 1e-6, "{:?}", m.dev_mse);
        assert!(
            m.dev_mse[1] < 1e-8 && m.dev_mse[0] > m.dev_mse[1],
            "{:?}",
            m.dev_mse
        );
        let p = m.predict_codes(&dx).unwrap();
        for (got, want) in p.iter().zip(ys[40..].concat()) {
            assert!((got - want).abs() < 1e-3, "{got} {want}");
        }
        let config = crate::models::weights::config_json(&m);
        let back = RidgeModel::from_files(&config, &m.weights.to_json()).unwrap();
        assert_eq!(back.predict_codes(&dx).unwrap(), p);
        assert!(m.predict_codes(&seqs(3, &[vec![0.0; 3]])).is_err());
        let bad = RidgeParams {
            penalties: vec![0.0],
            ..params.clone()
        };
        assert!(
            fit(&x, &y, &dx, &dy, &bad)
                .unwrap_err()
                .to_string()
                .contains("penalties")
        );
    }
}
