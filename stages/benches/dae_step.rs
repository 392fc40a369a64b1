//! The DAE's training speed, for `pipeline/benches/dae.sh` (which runs
//! PyTorch on the same network in the same run): one fine-tuning step at
//! batch 128 (forward, backward, Adam) and one fine-tuning epoch over
//! 3980 frames (the demo corpus's train split), on the default CPU backend
//! ([`gesture_nn::step_bench`]). Prints one JSON line.

use std::time::Instant;

use gesture_nn::step_bench::{dae, median};

const FRAMES: usize = 3980;
const BATCH: usize = 128;

fn main() {
    gesture_nn::models::keep_freed_memory();
    let mut bench = dae(FRAMES);
    // The same batch every step, as the PyTorch side.
    let batch: Vec<usize> = (0..BATCH).collect();
    let steps: Vec<f64> = (0..230)
        .map(|_| {
            let t = Instant::now();
            bench.step(&batch);
            t.elapsed().as_secs_f64() * 1e3
        })
        .skip(30)
        .collect();
    let order: Vec<usize> = (0..FRAMES).collect();
    let epochs: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            for b in order.chunks(BATCH) {
                bench.step(b);
            }
            t.elapsed().as_secs_f64()
        })
        .collect();
    println!(
        "{{\"system\": \"burn 0.22.1 ndarray\", \"step_ms\": {:.3}, \"epoch_s\": {:.4}}}",
        median(steps),
        median(epochs)
    );
}
