//! Peak memory of training the gesture model on a corpus the size of GENEA
//! 2020's (about 4 hours: 288,000 training frames at 20 fps, 28,800 dev),
//! with the paper's network (31-frame windows of 415 inputs): the frames
//! are held once (windows are gathered per batch, never materialised; a
//! materialised window tensor would be 288,000 x 31 x 415 x 4 bytes = 14.8
//! GB), plus the copy the `model` stage keeps of them while it fits. Runs
//! `STEPS` training steps and one dev loss (the BatchNorm statistics over
//! 16,384 training frames, then every dev frame), then prints the process's
//! peak resident set (VmHWM) as one JSON line.
//!   cargo bench -p gesture-stages --bench model_memory

use gesture_stages::gesture::task::GestureTask;
use gesture_stages::gesture::windows::Sequences;
use gesture_stages::models::bilstm::GestureNetConfig;
use gesture_stages::models::train::{PhaseSpec, Task, adam, step};
use gesture_stages::rng::Rng;

const TRAIN_FRAMES: usize = 288_000;
const DEV_FRAMES: usize = 28_800;
/// Frames per synthetic sentence (the corpus's mean sentence is about 4 s).
const SENTENCE: usize = 80;
const STEPS: usize = 20;

fn corpus(frames: usize, config: &GestureNetConfig, rng: &mut Rng) -> (Sequences, Sequences) {
    let (mut x, mut y) = (Sequences::new(config.input), Sequences::new(config.output));
    for _ in 0..frames / SENTENCE {
        let v: Vec<f32> = (0..SENTENCE * config.input)
            .map(|_| rng.normal() as f32)
            .collect();
        let c: Vec<f32> = (0..SENTENCE * config.output)
            .map(|_| rng.normal() as f32)
            .collect();
        x.push(&v);
        y.push(&c);
    }
    (x, y)
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    gesture_stages::models::keep_freed_memory();
    let config = GestureNetConfig {
        input: 415,
        ..GestureNetConfig::default()
    };
    let mut rng = Rng::new(1);
    let train = corpus(TRAIN_FRAMES, &config, &mut rng);
    let dev = corpus(DEV_FRAMES, &config, &mut rng);
    // The stage holds its own copy of the rows while the fit runs.
    let held = (train.clone(), dev.clone());
    let task = GestureTask::new(config.clone(), train, dev, 1, 0.0);
    let device = gesture_stages::models::cpu().autodiff();
    let spec = PhaseSpec {
        name: "train".into(),
        epochs: 1,
        learning_rate: 3e-4,
        patience: 0,
    };
    let mut model = task.model_of(&config.init(&mut rng), &device).unwrap();
    let mut optim = adam(0.9, 0.0);
    let started = std::time::Instant::now();
    for i in 0..STEPS {
        let batch: Vec<usize> = (0..128)
            .map(|k| (i * 7919 + k * 2251) % task.train_rows())
            .collect();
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
    }
    let train_s = started.elapsed().as_secs_f64();
    let dev_loss = task.dev_loss(&model, 0).unwrap_or(f64::NAN);
    println!(
        "{{\"train_frames\": {TRAIN_FRAMES}, \"dev_frames\": {DEV_FRAMES}, \"steps\": {STEPS}, \"step_s\": {:.2}, \"dev_loss\": {dev_loss:.4}, \"peak_rss_mb\": {:.0}, \"held_rows\": {}}}",
        train_s / STEPS as f64,
        peak_rss_mb(),
        held.0.0.rows() + held.1.0.rows()
    );
}
