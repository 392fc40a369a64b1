//! The DAE's training speed, for `pipeline/benches/dae.sh` (which runs
//! PyTorch on the same network in the same run): one fine-tuning step at
//! batch 128 (forward, backward, Adam) and one fine-tuning epoch over
//! 3980 frames (the demo corpus's train split), on the default CPU backend.
//! Prints one JSON line.

use std::time::Instant;

use gesture_stages::dae::scaling::Scaling;
use gesture_stages::dae::task::DaeTask;
use gesture_stages::models::dae::DaeConfig;
use gesture_stages::models::train::{PhaseSpec, Task, adam, step};
use gesture_stages::rng::Rng;

const FRAMES: usize = 3980;
const BATCH: usize = 128;
const FINETUNE: usize = 2;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    gesture_stages::models::keep_freed_memory();
    let config = DaeConfig::default();
    let mut rng = Rng::new(1);
    let rows: Vec<f32> = (0..FRAMES * 45)
        .map(|_| (rng.uniform() * 2.0 - 1.0) as f32)
        .collect();
    let scaling = Scaling::fit(&rows, &[0.0; 45], &[0.5; 45], 0.01).unwrap();
    let task = DaeTask::new(config.clone(), &scaling, &rows, &[]);
    let device = gesture_stages::models::cpu().autodiff();
    let spec = PhaseSpec {
        name: "finetune".into(),
        epochs: 1,
        learning_rate: 1e-4,
        patience: 0,
    };
    let mut model = task
        .model_of(&config.init(&mut rng, &device).weights(), &device)
        .unwrap();
    let mut optim = adam(0.9, 0.0);
    let batch: Vec<usize> = (0..BATCH).collect();
    let mut steps = Vec::new();
    for i in 0..230 {
        let t = Instant::now();
        let (next, _) = step(
            &task,
            model,
            &mut optim,
            (FINETUNE, &spec),
            &batch,
            &mut rng,
            &device,
        );
        model = next;
        if i >= 30 {
            steps.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let order: Vec<usize> = (0..FRAMES).collect();
    let mut epochs = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        for b in order.chunks(BATCH) {
            model = step(
                &task,
                model,
                &mut optim,
                (FINETUNE, &spec),
                b,
                &mut rng,
                &device,
            )
            .0;
        }
        epochs.push(t.elapsed().as_secs_f64());
    }
    println!(
        "{{\"system\": \"burn 0.22.1 ndarray\", \"step_ms\": {:.3}, \"epoch_s\": {:.4}}}",
        median(steps),
        median(epochs)
    );
}
