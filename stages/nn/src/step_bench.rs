//! Training-step timing of the project's networks on random inputs of the
//! paper's shapes (forward, backward, Adam), on the default CPU backend:
//! what `gesture bench-step` prints and the step benchmarks measure, so
//! that backends and machines can be compared.
//!
//! Owns [`StepBench`] (a task, its model and optimiser, stepped on given
//! batches) and the timing of warm-up plus measured steps. No file I/O.

use std::time::Instant;

use crate::dae::scaling::Scaling;
use crate::dae::task::DaeTask;
use crate::gesture::task::GestureTask;
use crate::gesture::windows::Sequences;
use crate::models::bilstm::{GestureNetConfig, LstmImpl};
use crate::models::dae::DaeConfig;
use crate::models::train::{PhaseSpec, Task, adam, step};
use burn::optim::ModuleOptimizer;
use gesture_core::rng::Rng;

/// The networks `gesture bench-step` times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Network {
    /// The paper's encoder-decoder BiLSTM: 31-frame windows of 412 inputs.
    Bilstm,
    /// The paper's DAE (45-325-40-325-45), in its fine-tuning phase.
    Dae,
}

impl Network {
    /// bilstm | dae, as the command line spells it.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "bilstm" => Some(Self::Bilstm),
            "dae" => Some(Self::Dae),
            _ => None,
        }
    }
}

/// A task with its model and optimiser, ready to take training steps.
pub struct StepBench<T: Task> {
    task: T,
    model: Option<T::Model>,
    optim: ModuleOptimizer,
    spec: PhaseSpec,
    phase: usize,
    rng: Rng,
    device: burn::tensor::Device,
    /// Training rows batches may index.
    pub rows: usize,
}

impl<T: Task> StepBench<T> {
    /// `model` of `task` with a fresh Adam (betas 0.9 / 0.999) at
    /// `learning_rate`, stepping the task's phase `phase`, on the default
    /// CPU backend with autodiff.
    pub fn new(task: T, model: T::Model, learning_rate: f64, phase: usize, rng: Rng) -> Self {
        Self {
            rows: task.train_rows(),
            task,
            model: Some(model),
            optim: adam(0.9, 0.0),
            spec: PhaseSpec {
                name: "bench".into(),
                epochs: 1,
                learning_rate,
                patience: 0,
            },
            phase,
            rng,
            device: device(),
        }
    }

    /// The task and the model as the last step left it.
    pub fn parts(&self) -> (&T, &T::Model) {
        (
            &self.task,
            self.model.as_ref().expect("a model between steps"),
        )
    }

    /// One training step on the rows `batch`.
    pub fn step(&mut self, batch: &[usize]) {
        let model = self.model.take().expect("a model between steps");
        let (next, _) = step(
            &self.task,
            model,
            &mut self.optim,
            (self.phase, &self.spec),
            batch,
            &mut self.rng,
            &self.device,
        );
        self.model = Some(next);
    }

    /// Milliseconds of each of `steps` steps at `batch` rows, after `warmup`
    /// untimed ones; batches walk through the rows in order, wrapping.
    pub fn time_steps(&mut self, batch: usize, warmup: usize, steps: usize) -> Vec<f64> {
        let mut times = Vec::with_capacity(steps);
        for i in 0..warmup + steps {
            let rows: Vec<usize> = (0..batch).map(|k| (i * batch + k) % self.rows).collect();
            let t = Instant::now();
            self.step(&rows);
            if i >= warmup {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        times
    }
}

/// The device benches step on: the default CPU backend, with autodiff.
pub fn device() -> burn::tensor::Device {
    crate::models::cpu().autodiff()
}

/// `count` sentences of `frames` frames of standard-normal inputs and
/// targets of `config`'s widths.
pub fn random_sentences(
    count: usize,
    frames: usize,
    config: &GestureNetConfig,
    rng: &mut Rng,
) -> (Sequences, Sequences) {
    let (mut x, mut y) = (Sequences::new(config.input), Sequences::new(config.output));
    for _ in 0..count {
        let v: Vec<f32> = (0..frames * config.input)
            .map(|_| rng.normal() as f32)
            .collect();
        let c: Vec<f32> = (0..frames * config.output)
            .map(|_| rng.normal() as f32)
            .collect();
        x.push(&v);
        y.push(&c);
    }
    (x, y)
}

/// `task`'s network with fresh weights drawn from `rng`, stepping at the
/// paper's learning rate (3e-4).
pub fn gesture(task: GestureTask, mut rng: Rng) -> StepBench<GestureTask> {
    let model = task
        .model_of(&task.config.init(&mut rng), &device())
        .expect("fresh weights fit their network");
    StepBench::new(task, model, 3e-4, 0, rng)
}

/// The paper's BiLSTM on random sentences of 100 frames, with at least
/// `rows` training windows (20 sentences at the least), its LSTM layers
/// computed by `lstm`.
pub fn bilstm(rows: usize, lstm: LstmImpl) -> StepBench<GestureTask> {
    let config = GestureNetConfig {
        lstm,
        ..GestureNetConfig::default()
    };
    let mut rng = Rng::new(1);
    let train = random_sentences(rows.div_ceil(100).max(20), 100, &config, &mut rng);
    let empty = (Sequences::new(config.input), Sequences::new(config.output));
    gesture(GestureTask::new(config, train, empty, 1, 0.0), rng)
}

/// Phase index of the DAE's fine-tuning (after the two pretraining phases).
const DAE_FINETUNE: usize = 2;

/// The paper's DAE on `rows` random frames (3,980 at the least: the demo
/// corpus's train split), in its fine-tuning phase.
pub fn dae(rows: usize) -> StepBench<DaeTask> {
    let config = DaeConfig::default();
    let mut rng = Rng::new(1);
    let frames = rows.max(3980);
    let values: Vec<f32> = (0..frames * config.input)
        .map(|_| (rng.uniform() * 2.0 - 1.0) as f32)
        .collect();
    let (mean, std) = (vec![0.0; config.input], vec![0.5; config.input]);
    let scaling = Scaling::fit(&values, &mean, &std, 0.01).expect("finite random frames");
    let task = DaeTask::new(config.clone(), &scaling, &values, &[]);
    let model = task
        .model_of(&config.init(&mut rng, &device()).weights(), &device())
        .expect("fresh weights fit their network");
    StepBench::new(task, model, 1e-4, DAE_FINETUNE, rng)
}

/// Milliseconds per step of `network` at `batch`: `steps` timed steps after
/// `warmup` untimed ones (`lstm`: the BiLSTM's layers).
pub fn time(
    network: Network,
    lstm: LstmImpl,
    batch: usize,
    warmup: usize,
    steps: usize,
) -> Vec<f64> {
    match network {
        Network::Bilstm => bilstm(2 * batch, lstm).time_steps(batch, warmup, steps),
        Network::Dae => dae(batch).time_steps(batch, warmup, steps),
    }
}

/// The median of `v` (the upper one of an even count); NaN when empty.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_timed_after_the_warmup_and_batches_wrap_the_rows() {
        let mut b = dae(10);
        assert_eq!(b.rows, 3980);
        let t = b.time_steps(3000, 1, 2);
        assert_eq!(t.len(), 2);
        assert!(t.iter().all(|&ms| ms > 0.0 && ms.is_finite()), "{t:?}");
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert!(median(Vec::new()).is_nan());
        assert_eq!(Network::parse("bilstm"), Some(Network::Bilstm));
        assert_eq!(Network::parse("lstm"), None);
    }
}
