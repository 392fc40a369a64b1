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

use gesture_core::rng::Rng;
use gesture_nn::gesture::task::GestureTask;
use gesture_nn::models::bilstm::GestureNetConfig;
use gesture_nn::models::train::Task;
use gesture_nn::step_bench::{gesture, random_sentences};

const TRAIN_FRAMES: usize = 288_000;
const DEV_FRAMES: usize = 28_800;
/// Frames per synthetic sentence (the corpus's mean sentence is about 4 s).
const SENTENCE: usize = 80;
const STEPS: usize = 20;

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    gesture_nn::models::keep_freed_memory();
    let config = GestureNetConfig {
        input: 415,
        ..GestureNetConfig::default()
    };
    let mut rng = Rng::new(1);
    let train = random_sentences(TRAIN_FRAMES / SENTENCE, SENTENCE, &config, &mut rng);
    let dev = random_sentences(DEV_FRAMES / SENTENCE, SENTENCE, &config, &mut rng);
    // The stage holds its own copy of the rows while the fit runs.
    let held = (train.clone(), dev.clone());
    let mut bench = gesture(GestureTask::new(config, train, dev, 1, 0.0), rng);
    let started = std::time::Instant::now();
    for i in 0..STEPS {
        let batch: Vec<usize> = (0..128)
            .map(|k| (i * 7919 + k * 2251) % bench.rows)
            .collect();
        bench.step(&batch);
    }
    let train_s = started.elapsed().as_secs_f64();
    let (task, model) = bench.parts();
    let dev_loss = task.dev_loss(model, 0).unwrap_or(f64::NAN);
    println!(
        "{{\"train_frames\": {TRAIN_FRAMES}, \"dev_frames\": {DEV_FRAMES}, \"steps\": {STEPS}, \"step_s\": {:.2}, \"dev_loss\": {dev_loss:.4}, \"peak_rss_mb\": {:.0}, \"held_rows\": {}}}",
        train_s / STEPS as f64,
        peak_rss_mb(),
        held.0.0.rows() + held.1.0.rows()
    );
}
