//! The gesture model's training speed, for `pipeline/benches/model.sh`
//! (which runs PyTorch on the same network in the same run): one step at
//! batch 128 (31-frame windows of 412 inputs; forward, backward, Adam) on
//! the default CPU backend. Prints one JSON line.

use std::time::Instant;

use gesture_stages::gesture::task::GestureTask;
use gesture_stages::gesture::windows::Sequences;
use gesture_stages::models::bilstm::GestureNetConfig;
use gesture_stages::models::train::{PhaseSpec, Task, adam, step};
use gesture_stages::rng::Rng;

const BATCH: usize = 128;
const WARMUP: usize = 3;
const STEPS: usize = 10;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    gesture_stages::models::keep_freed_memory();
    let config = GestureNetConfig::default();
    let mut rng = Rng::new(1);
    // 20 sentences of 100 frames: windows of real shape, edges included.
    let (mut x, mut y) = (Sequences::new(config.input), Sequences::new(config.output));
    for _ in 0..20 {
        let v: Vec<f32> = (0..100 * config.input)
            .map(|_| rng.normal() as f32)
            .collect();
        let c: Vec<f32> = (0..100 * config.output)
            .map(|_| rng.normal() as f32)
            .collect();
        x.push(&v);
        y.push(&c);
    }
    let task = GestureTask::new(
        config.clone(),
        (x, y),
        (Sequences::new(config.input), Sequences::new(config.output)),
        1,
        0.0,
    );
    let device = gesture_stages::models::cpu().autodiff();
    let spec = PhaseSpec {
        name: "train".into(),
        epochs: 1,
        learning_rate: 3e-4,
        patience: 0,
    };
    let mut model = task.model_of(&config.init(&mut rng), &device).unwrap();
    let mut optim = adam(0.9, 0.0);
    let mut times = Vec::new();
    for i in 0..WARMUP + STEPS {
        let batch: Vec<usize> = (0..BATCH).map(|k| (i * BATCH + k) % 2000).collect();
        let t = Instant::now();
        let (next, _) = step(
            &task,
            model,
            &mut optim,
            (0, &spec),
            &batch,
            &mut rng,
            &device,
        );
        model = next;
        if i >= WARMUP {
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    println!(
        "{{\"system\": \"burn 0.22.1, ndarray backend\", \"step_ms\": {:.1}}}",
        median(times)
    );
}
