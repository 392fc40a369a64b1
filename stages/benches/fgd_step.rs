//! The FGD autoencoder's training speed, for `pipeline/benches/fgd.sh`
//! (which runs the reference network in PyTorch in the same run): one step
//! (forward, backward, Adam) at batch 64 on windows of 60 and of 30 frames
//! of 42 values, on the default CPU backend. Prints one JSON line per window.

use std::time::Instant;

use gesture_core::rng::Rng;
use gesture_eval::eval::fgd::FgdTask;
use gesture_nn::models::fgd::FgdConfig;
use gesture_nn::models::train::{PhaseSpec, Task, adam, step};

const BATCH: usize = 64;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    gesture_nn::models::keep_freed_memory();
    for window in [60, 30] {
        let config = FgdConfig {
            dim: 42,
            window,
            feature: 32,
        };
        let mut rng = Rng::new(1);
        let train: Vec<f32> = (0..BATCH * window * 42)
            .map(|_| rng.normal() as f32)
            .collect();
        let task = FgdTask {
            config: config.clone(),
            train,
        };
        let device = gesture_nn::models::cpu().autodiff();
        let spec = PhaseSpec {
            name: "autoencoder".into(),
            epochs: 1,
            learning_rate: 5e-4,
            patience: 0,
        };
        let mut model = task
            .model_of(&config.init(&mut rng).unwrap(), &device)
            .unwrap();
        let mut optim = adam(0.5, 0.0);
        let batch: Vec<usize> = (0..BATCH).collect();
        let mut steps = Vec::new();
        for i in 0..60 {
            let t = Instant::now();
            model = step(
                &task,
                model,
                &mut optim,
                (0, &spec),
                &batch,
                &mut rng,
                &device,
            )
            .0;
            if i >= 10 {
                steps.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        println!(
            "{{\"system\": \"burn 0.22.1, ndarray backend, 1 thread\", \"window\": {window}, \"step_ms\": {:.3}}}",
            median(steps)
        );
    }
}
