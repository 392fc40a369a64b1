//! The gesture model (paper 2.4): its params (`[model]`), the training
//! task over windows built on the fly, the fit, and the fitted model that
//! predicts DAE codes from per-frame inputs.
//!
//! The network is [`crate::models::bilstm`]; the loop is
//! [`crate::models::train`]; the inputs come from the vectoriser
//! ([`gesture_text::vector`]). Choices the paper leaves open are in the
//! README's "Gesture model" section.

pub mod inputs;
pub mod predict;
pub mod task;
pub mod windows;

use serde::{Deserialize, Serialize};

use crate::models::bilstm::{GestureNetConfig, LstmImpl, NormStats};
use crate::models::train::{self, Checkpoint, Hooks, LogRow, PhaseSpec, TrainParams};
use crate::models::weights::Weights;
use gesture_core::error::InputError;
use gesture_core::rng::{Rng, seed_of};
use gesture_text::layout::Group;
use task::{GestureTask, norm_stats, predict_rows, predict_targets};
use windows::Sequences;

/// Code version of the model stages; bump when their output changes.
pub const VERSION: u32 = 2;

/// The `[model]` params; defaults are the paper's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GestureParams {
    /// Feature groups of the input vector (ablations leave some out).
    pub inputs: Vec<Group>,
    /// Frames per window, odd (31).
    pub window: usize,
    pub dense: usize,
    pub hidden: usize,
    pub context: usize,
    pub dropout: f64,
    pub batch_size: usize,
    /// At most this many epochs (300)...
    pub epochs: usize,
    /// ...stopping after this many without a better dev loss (15).
    pub patience: usize,
    pub learning_rate: f64,
    /// L2 penalty on every weight (0: none, the paper's).
    pub weight_decay: f64,
    /// Std of Gaussian noise added to each standardised input value in
    /// training (0: none, the paper's).
    pub input_noise: f64,
    /// Train on every `stride`-th frame's window only (1: every frame).
    pub stride: usize,
    pub seed: u64,
    /// Fewest training frames a fit accepts.
    pub min_train_frames: usize,
    /// The LSTM layers' implementation: auto (fused on the CPU backend) or
    /// unfused (per-step tensor ops, any backend); the same function.
    pub lstm: LstmImpl,
    /// Ablations trained beside the full model, each its own artifact
    /// (`audio_only` also serves speech without words).
    pub ablations: Vec<Ablation>,
    /// Samples of each generative model (the flow) the predict stage
    /// makes: sample 1 is the model's system, samples 2.. are systems
    /// `<model>_s2`, ... (scored and previewed beside it; the evaluation's
    /// diversity across seeds reads them). No part of a model's params
    /// (left out of their keys).
    #[serde(skip_serializing_if = "is_one")]
    pub samples: u64,
}

fn is_one(n: &u64) -> bool {
    *n == 1
}

/// A model trained on fewer input groups, for comparison (and, audio only,
/// for speech without a transcript).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ablation {
    /// The audio features alone (the audio baseline's inputs).
    AudioOnly,
    /// Every group but the audio features.
    TextOnly,
    /// Every group but the word embedding.
    NoEmbedding,
}

impl Ablation {
    pub const ALL: [Ablation; 3] = [
        Ablation::AudioOnly,
        Ablation::TextOnly,
        Ablation::NoEmbedding,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Ablation::AudioOnly => "audio_only",
            Ablation::TextOnly => "text_only",
            Ablation::NoEmbedding => "no_embedding",
        }
    }

    /// The ablation's input groups, from the full model's.
    pub fn inputs(self, full: &[Group]) -> Vec<Group> {
        match self {
            Ablation::AudioOnly => vec![Group::Audio],
            Ablation::TextOnly => full
                .iter()
                .copied()
                .filter(|g| *g != Group::Audio)
                .collect(),
            Ablation::NoEmbedding => full
                .iter()
                .copied()
                .filter(|g| *g != Group::Embedding)
                .collect(),
        }
    }
}

impl Default for GestureParams {
    fn default() -> Self {
        Self {
            inputs: Group::ALL.to_vec(),
            window: 31,
            dense: 512,
            hidden: 128,
            context: 128,
            dropout: 0.5,
            batch_size: 128,
            epochs: 300,
            patience: 15,
            learning_rate: 3e-4,
            weight_decay: 0.0,
            input_noise: 0.0,
            stride: 1,
            seed: 1,
            min_train_frames: 256,
            lstm: LstmImpl::Auto,
            ablations: vec![Ablation::AudioOnly],
            samples: 1,
        }
    }
}

impl GestureParams {
    /// The params of one model: these with `ablation`'s inputs (the full
    /// model's for None) and no ablations, so that a model's params (and
    /// its key) do not change when another model is added or removed.
    pub fn of(&self, ablation: Option<Ablation>) -> GestureParams {
        let inputs = match ablation {
            Some(a) => a.inputs(&self.inputs),
            None => self.inputs.clone(),
        };
        GestureParams {
            inputs,
            ablations: Vec::new(),
            samples: 1,
            ..self.clone()
        }
    }

    pub fn network(&self, input: usize, output: usize) -> GestureNetConfig {
        GestureNetConfig {
            input,
            window: self.window,
            dense: self.dense,
            hidden: self.hidden,
            context: self.context,
            output,
            dropout: self.dropout,
            lstm: self.lstm,
        }
    }

    pub fn train_params(&self) -> TrainParams {
        TrainParams {
            batch_size: self.batch_size,
            seed: self.seed,
            phases: vec![PhaseSpec {
                name: "train".into(),
                epochs: self.epochs,
                learning_rate: self.learning_rate,
                patience: self.patience,
            }],
            beta1: 0.9,
            weight_decay: self.weight_decay,
        }
    }
}

/// What a fit learns from: per-sentence input rows (the vectoriser's) and
/// DAE codes, for the train and dev splits.
pub struct FitData {
    pub train_x: Sequences,
    pub train_codes: Sequences,
    pub dev_x: Sequences,
    pub dev_codes: Sequences,
}

/// A fitted gesture model: everything needed to predict codes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GestureModel {
    pub config: GestureNetConfig,
    pub inputs: Vec<Group>,
    /// Per-dimension mean and std of the train codes (the target's standardisation).
    pub code_mean: Vec<f32>,
    pub code_std: Vec<f32>,
    /// The BatchNorm's inference statistics.
    pub norm: NormStats,
    /// Dev MSE (standardised codes) of always predicting the train mean:
    /// the bar the model's dev loss has to clear. None without a dev split.
    pub dev_mean_baseline: Option<f64>,
    /// The final model's MSE (standardised codes, inference mode) on up to
    /// 4,096 training frames, evenly spaced: against the dev loss, how much
    /// it overfits.
    pub train_mse: f64,
    #[serde(skip)]
    pub weights: Weights,
}

pub use crate::models::train::FitError;

/// Per-dimension mean and population std (floored at 1e-6) of `codes`.
pub(crate) fn standardisation(codes: &Sequences) -> (Vec<f32>, Vec<f32>) {
    let w = codes.width;
    let n = codes.rows().max(1) as f64;
    let mut sum = vec![0.0f64; w];
    let mut sq = vec![0.0f64; w];
    for row in codes.values.chunks_exact(w.max(1)) {
        for (k, v) in row.iter().enumerate() {
            sum[k] += f64::from(*v);
            sq[k] += f64::from(*v) * f64::from(*v);
        }
    }
    let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
    let std = sq
        .iter()
        .zip(&mean)
        .map(|(q, m)| ((q / n - m * m).max(0.0).sqrt().max(1e-6)) as f32)
        .collect();
    (mean.iter().map(|&m| m as f32).collect(), std)
}

pub(crate) fn standardise(codes: &Sequences, mean: &[f32], std: &[f32]) -> Sequences {
    let mut out = codes.clone();
    for row in out.values.chunks_exact_mut(codes.width.max(1)) {
        for (k, v) in row.iter_mut().enumerate() {
            *v = (*v - mean[k]) / std[k];
        }
    }
    out
}

/// Check the data: matching rows and widths, finite values, enough frames.
fn check(data: &FitData, params: &GestureParams) -> Result<(), InputError> {
    if params.window.is_multiple_of(2) {
        return Err(InputError::at(
            "model.window",
            format!(
                "must be odd (a centre frame and as many on each side), got {}",
                params.window
            ),
        ));
    }
    for (name, x, y) in [
        ("train", &data.train_x, &data.train_codes),
        ("dev", &data.dev_x, &data.dev_codes),
    ] {
        if x.rows() != y.rows() || x.sentences.len() != y.sentences.len() {
            return Err(InputError::at(
                format!("{name} split"),
                format!("{} input rows but {} code rows", x.rows(), y.rows()),
            ));
        }
        for (what, s) in [("inputs", x), ("codes", y)] {
            if let Some(i) = s.values.iter().position(|v| !v.is_finite()) {
                return Err(InputError::at(
                    format!("{name} {what} row {} value {}", i / s.width, i % s.width),
                    format!("{} is not finite", s.values[i]),
                ));
            }
        }
    }
    if data.train_x.rows() < params.min_train_frames {
        return Err(InputError::at(
            "train split",
            format!(
                "{} training frames, the model needs at least {} (model.min_train_frames)",
                data.train_x.rows(),
                params.min_train_frames
            ),
        ));
    }
    Ok(())
}

/// Train on `data` (resuming from `resume`), reporting to `hooks`.
pub fn fit(
    data: FitData,
    params: &GestureParams,
    resume: Option<Checkpoint>,
    hooks: &mut dyn Hooks,
) -> Result<(GestureModel, Vec<LogRow>), FitError> {
    check(&data, params)?;
    let config = params.network(data.train_x.width, data.train_codes.width);
    let (code_mean, code_std) = standardisation(&data.train_codes);
    let train_y = standardise(&data.train_codes, &code_mean, &code_std);
    let dev_y = standardise(&data.dev_codes, &code_mean, &code_std);
    let dev_mean_baseline = (!dev_y.values.is_empty()).then(|| {
        dev_y
            .values
            .iter()
            .map(|v| f64::from(*v).powi(2))
            .sum::<f64>()
            / dev_y.values.len() as f64
    });
    let task = GestureTask::new(
        config.clone(),
        (data.train_x, train_y),
        (data.dev_x, dev_y),
        params.stride,
        params.input_noise,
    );
    let device = crate::models::cpu().autodiff();
    let initial = config.init(&mut Rng::new(seed_of("model/init", params.seed)));
    let trained = train::train(
        &task,
        &params.train_params(),
        &initial,
        resume,
        &device,
        hooks,
    )?;
    let weights = trained.model.weights();
    let cpu_model = config
        .build(&weights, &crate::models::cpu())
        .map_err(|e| InputError::new(format!("internal: {e}")))?;
    let norm = norm_stats(&cpu_model, &task.train_x);
    let n = task.train_x.rows();
    let rows: Vec<usize> = (0..n).step_by(n.div_ceil(4096).max(1)).collect();
    let pred = predict_targets(&cpu_model, &config, &norm, &task.train_x, &rows);
    let target = task.train_y.gather_values(&rows);
    let train_mse = pred
        .iter()
        .zip(&target)
        .map(|(p, y)| f64::from(p - y).powi(2))
        .sum::<f64>()
        / pred.len().max(1) as f64;
    let model = GestureModel {
        config,
        inputs: params.inputs.clone(),
        code_mean,
        code_std,
        norm,
        dev_mean_baseline,
        train_mse,
        weights,
    };
    Ok((model, trained.log))
}

impl GestureModel {
    /// The model from an artifact's config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (GestureModel, _) =
            crate::models::weights::model_from_files(config, weights)?;
        m.config
            .build(&w, &crate::models::cpu())
            .map_err(|e| InputError::new(e.to_string()).in_file("weights.json"))?;
        m.weights = w;
        Ok(m)
    }

    /// The DAE codes of every row of `x` (inputs from the vectoriser with
    /// this model's groups), `config.output` per row.
    pub fn predict(&self, x: &Sequences) -> Result<Vec<f32>, InputError> {
        if x.width != self.config.input {
            return Err(InputError::new(format!(
                "inputs of {} values per frame, the model was trained on {}",
                x.width, self.config.input
            )));
        }
        let net = self
            .config
            .build(&self.weights, &crate::models::cpu())
            .map_err(|e| InputError::new(e.to_string()))?;
        let mut out = predict_rows(&net, &self.config, &self.norm, x);
        for row in out.chunks_exact_mut(self.config.output) {
            for (k, v) in row.iter_mut().enumerate() {
                *v = *v * self.code_std[k] + self.code_mean[k];
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Quiet(Vec<Checkpoint>);
    impl Hooks for Quiet {
        fn checkpoint(&mut self, ck: &Checkpoint) -> Result<(), String> {
            self.0.push(ck.clone());
            Ok(())
        }
    }

    /// Sentences whose code at each frame is a function of the inputs a few
    /// frames around it: learnable only through the window.
    fn toy(sentences: usize, seed: u64) -> (Sequences, Sequences) {
        let mut rng = Rng::new(seed);
        let (mut x, mut y) = (Sequences::new(3), Sequences::new(2));
        for _ in 0..sentences {
            let n = 20 + (rng.next_u64() % 10) as usize;
            let v: Vec<f32> = (0..n * 3).map(|_| rng.normal() as f32).collect();
            let mut c = Vec::new();
            for t in 0..n {
                let at = |d: isize, k: usize| {
                    let r = (t as isize + d).clamp(0, n as isize - 1) as usize;
                    v[r * 3 + k]
                };
                c.push(at(-2, 0) + 0.5 * at(1, 1));
                c.push(at(0, 2) - at(2, 0));
            }
            x.push(&v);
            y.push(&c);
        }
        (x, y)
    }

    fn params() -> GestureParams {
        GestureParams {
            window: 7,
            dense: 16,
            hidden: 8,
            context: 8,
            dropout: 0.1,
            batch_size: 32,
            epochs: 6,
            patience: 0,
            learning_rate: 3e-3,
            min_train_frames: 10,
            ..GestureParams::default()
        }
    }

    fn data() -> FitData {
        let (train_x, train_codes) = toy(12, 1);
        let (dev_x, dev_codes) = toy(4, 2);
        FitData {
            train_x,
            train_codes,
            dev_x,
            dev_codes,
        }
    }

    #[test]
    fn training_lowers_the_dev_loss_and_resumes_to_the_same_weights() {
        let p = params();
        let mut hooks = Quiet(Vec::new());
        let (model, log) = fit(data(), &p, None, &mut hooks).unwrap();
        assert_eq!(log.len(), 6);
        let first = log[0].val_loss.unwrap();
        let best = log
            .iter()
            .filter_map(|r| r.val_loss)
            .fold(f64::INFINITY, f64::min);
        assert!(best < 0.9 * first, "dev loss {first} -> {best}");
        // Resume from the 3rd epoch's checkpoint: the same final weights.
        let ck = hooks.0[2].clone();
        let ck = Checkpoint::from_bytes(&ck.to_bytes()).unwrap();
        let (resumed, log2) = fit(data(), &p, Some(ck), &mut Quiet(Vec::new())).unwrap();
        assert_eq!(resumed.weights, model.weights);
        assert_eq!(log2, log);
        // Predictions: one code per row, in the codes' units.
        let d = data();
        let codes = model.predict(&d.dev_x).unwrap();
        assert_eq!(codes.len(), d.dev_codes.values.len());
    }

    #[test]
    fn bad_data_is_refused_naming_what() {
        let mut d = data();
        d.dev_codes.values[5] = f32::NAN;
        let e = fit(d, &params(), None, &mut Quiet(Vec::new()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("dev codes row 2"), "{e}");
        let p = GestureParams {
            window: 8,
            ..params()
        };
        let e = fit(data(), &p, None, &mut Quiet(Vec::new()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.window"), "{e}");
    }
}
