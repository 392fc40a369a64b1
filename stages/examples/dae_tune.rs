//! Dev-split numbers for the DAE's open choices: `cargo run --release
//! --example dae_tune -- BVH '{"finetune_epochs": 40}'` trains on the first
//! 80% of BVH's frames with the given `[dae]` params (JSON, over the
//! defaults) and prints R^2 and the geodesic error on the last 20%.

use gesture_core::columns::MeanStd;
use gesture_formats::bvh;
use gesture_motion::motion::forward::{grid_frames, sample_on_grid};
use gesture_motion::motion::{PAPER_JOINTS, select_joints};
use gesture_nn::dae::eval::reconstruction;
use gesture_nn::dae::{DaeParams, FitData, fit};
use gesture_nn::models::train::{Checkpoint, Hooks, LogRow};

static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
struct Quiet;
impl Hooks for Quiet {
    fn epoch(&mut self, row: &LogRow) {
        if std::env::var_os("VERBOSE").is_some() {
            eprintln!(
                "{:?} {} {} {:.5}",
                START.get_or_init(std::time::Instant::now).elapsed(),
                row.phase,
                row.epoch,
                row.train_loss
            );
        }
    }
    fn checkpoint(&mut self, _: &Checkpoint) -> Result<(), String> {
        Ok(())
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("BVH");
    let params: DaeParams = serde_json::from_str(args.get(2).map_or("{}", |s| s)).expect("params");
    let b = bvh::parse(&text).expect("BVH parses");
    let joints: Vec<String> = PAPER_JOINTS.map(String::from).to_vec();
    let ids = select_joints(&b, &joints).expect("joints");
    let g = sample_on_grid(&b, &ids, 20.0, grid_frames(&b, 20.0));
    let rows: Vec<f32> = g.expmap.iter().map(|&v| v as f32).collect();
    let cut = (rows.len() / 45 * 4 / 5) * 45;
    let (train, dev) = rows.split_at(cut);
    let mut acc = MeanStd::new(45);
    for r in train.chunks_exact(45) {
        acc.add(r.iter().map(|&v| f64::from(v)));
    }
    let (mean, std, _) = acc.finish();
    let data = FitData {
        joints: &joints,
        train,
        dev,
        mean: &mean,
        std: &std,
    };
    let t = std::time::Instant::now();
    let (model, log) = fit(&data, &params, None, &mut Quiet).expect("fit");
    let secs = t.elapsed().as_secs_f64();
    let r = reconstruction(dev, &model.reconstruct(dev).unwrap(), 45);
    let rt = reconstruction(train, &model.reconstruct(train).unwrap(), 45);
    println!(
        "dev R2 {:.4} (dims {:.4}) err {:.4} rad | train R2 {:.4} | {} epochs {:.1} s",
        r.r2,
        r.r2_mean_dim,
        r.mean_error_rad,
        rt.r2,
        log.len(),
        secs
    );
}
