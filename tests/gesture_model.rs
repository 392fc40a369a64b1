//! The gesture model end to end on the demo corpus with its demo preset:
//! training the full model and the audio-only ablation, predictions,
//! rendered BVH files (read back by the Python `bvh` package against the
//! reference skeleton), the evaluation's code MSE and beat timing, and the
//! incremental rerun when only the smoothing changes.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow::array::{Array, Float64Array, StringArray};
use gesture_pipeline::parquet_io;
use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn run(data: &Path, build: &Path, extra: &[&str]) -> Output {
    let o = Command::new(BIN)
        .args(["run", "--data"])
        .arg(data)
        .arg("--build")
        .arg(build)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// The metrics table's split-level values: (split, system, metric) -> value.
fn metrics(build: &Path) -> Vec<(String, String, String, f64)> {
    let b = parquet_io::read(&build.join("evaluate/evaluation/metrics.parquet")).unwrap();
    let s = |n: &str| {
        b.column_by_name(n)
            .unwrap()
            .as_any()
            .downcast_ref::<StringArray>()
            .unwrap()
            .clone()
    };
    let (split, system, sequence, metric) = (s("split"), s("system"), s("sequence"), s("metric"));
    let value = b
        .column_by_name("value")
        .unwrap()
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap()
        .clone();
    (0..b.num_rows())
        .filter(|&r| sequence.is_null(r) && !split.is_null(r))
        .map(|r| {
            (
                split.value(r).to_string(),
                system.value(r).to_string(),
                metric.value(r).to_string(),
                value.value(r),
            )
        })
        .collect()
}

fn get(m: &[(String, String, String, f64)], split: &str, system: &str, metric: &str) -> f64 {
    m.iter()
        .find(|(a, b, c, _)| a == split && b == system && c == metric)
        .unwrap_or_else(|| panic!("no {metric} of {system} on {split}: {m:?}"))
        .3
}

#[test]
fn the_demo_preset_trains_predicts_renders_and_beats_the_controls() {
    let test = "the_demo_preset_trains_predicts_renders_and_beats_the_controls";
    let (dir, data) = support::demo_with_motion(Path::new(BIN));
    let model = gesture_pipeline::embeddings::spacy_model_dir(&Default::default());
    let config = dir.path().join("c.toml");
    if model.join("config.cfg").is_file() {
        fs::write(&config, "").unwrap();
    } else {
        support::skipped(
            test,
            "no spaCy model (`make models`): embeddings provider none",
        );
        fs::write(&config, "[embeddings]\nprovider = \"none\"\n").unwrap();
    }
    let build = dir.path().join("build");
    let cfg = ["--config", config.to_str().unwrap()];
    run(&data, &build, &cfg);

    // The test split (Recording_007): the model's codes are closer to
    // natural motion's than the still mean pose's and mismatched motion's,
    // and closer than the audio-only ablation's.
    let m = metrics(&build);
    let code = |s: &str| get(&m, "test", s, "code_mse");
    assert!(code("model") < code("mean_pose"), "{m:?}");
    assert!(code("model") < code("mismatched"), "{m:?}");
    assert!(code("model") < code("model_audio_only"), "{m:?}");
    // Beat timing separates natural from mismatched motion by 0.3, and the
    // model closes at least half of that gap.
    let beat = |s: &str| get(&m, "test", s, "beat_timing");
    let gap = beat("natural") - beat("mismatched");
    assert!(gap >= 0.3, "{m:?}");
    assert!((beat("mean_pose") - 0.5).abs() < 1e-9, "{m:?}");
    assert!(beat("model") - beat("mismatched") >= 0.5 * gap, "{m:?}");
    // The FGD (the reference's protocol: 30-frame windows every 15 frames)
    // is below the still mean pose's and mismatched motion's.
    let fgd = |s: &str| get(&m, "test", s, "fgd");
    assert!(fgd("model") < fgd("mean_pose"), "{m:?}");
    assert!(fgd("model") < fgd("mismatched"), "{m:?}");

    // One BVH per recording, the audio's length at 60 fps, on the reference skeleton.
    let rendered = build.join("render/bvh");
    let mut files: Vec<PathBuf> = fs::read_dir(&rendered)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 7, "{files:?}");
    for f in &files {
        let ours = gesture_stages::formats::bvh::parse(&fs::read_to_string(f).unwrap()).unwrap();
        let stem = f.file_stem().unwrap().to_str().unwrap();
        let wav = fs::read(data.join(format!("Audio/{stem}.wav"))).unwrap();
        let (samples, rate) = gesture_stages::formats::wav::read_mono(&wav).unwrap();
        let want = samples.len() as f64 / f64::from(rate) * 60.0;
        assert!(
            (ours.num_frames() as f64 - want).abs() <= 1.0,
            "{stem}: {} frames for {want:.1}",
            ours.num_frames()
        );
    }
    let reference = data.join("Motion/Recording_002.bvh");
    match support::python_with(test, &["bvh"]) {
        Some(py) => {
            let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/check_bvh.py");
            let o = Command::new(&py)
                .arg(&script)
                .arg(&reference)
                .args(&files)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            for f in &files {
                let r = &report[f.to_str().unwrap()];
                assert_eq!(r["problems"], serde_json::json!([]), "{f:?}: {r}");
                let ft = r["frame_time"].as_f64().unwrap();
                assert!((1.0 / ft - 60.0).abs() < 1e-3, "{f:?}: frame time {ft}");
            }
        }
        None => assert!(
            std::env::var("CI").ok().as_deref() != Some("true"),
            "CI=true: the bvh package must be installed (make venv)"
        ),
    }

    // A second run has nothing to do; a new smoothing window reruns
    // prediction, rendering and evaluation, and no training.
    let o = run(&data, &build, &cfg);
    assert!(stderr(&o).contains("Nothing to do"), "{}", stderr(&o));
    let mut text = fs::read_to_string(&config).unwrap();
    text.push_str("[smoothing]\nwindow = 5\n");
    fs::write(&config, text).unwrap();
    let o = run(&data, &build, &cfg);
    let log = stderr(&o);
    for stage in ["predict", "render", "evaluate"] {
        assert!(
            log.lines()
                .any(|l| l.starts_with(&format!("[{stage}] ")) && l.contains(" to run, ")),
            "{stage} did not rerun:\n{log}"
        );
    }
    for stage in ["model", "model_audio_only", "dae_model", "fgd_model"] {
        assert!(
            log.lines()
                .any(|l| l.starts_with(&format!("[{stage}] up to date"))),
            "{stage} reran:\n{log}"
        );
    }

    // The fused LSTM layers (the CPU default) and the per-step ones train
    // alike: the demo preset, the same seed, 3 epochs; every epoch's train
    // and dev loss within 1e-3 relative.
    let losses = |lstm: &str| -> Vec<f64> {
        let cfg = dir.path().join(format!("{lstm}.toml"));
        let base = fs::read_to_string(&config).unwrap();
        fs::write(
            &cfg,
            format!("{base}[model]\nepochs = 3\nlstm = \"{lstm}\"\n"),
        )
        .unwrap();
        run(
            &data,
            &build,
            &["--config", cfg.to_str().unwrap(), "--only", "model"],
        );
        let log = parquet_io::read(&build.join("model/gesture/training_log.parquet")).unwrap();
        let column = |name: &str| {
            log.column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .clone()
        };
        let (train, dev) = (column("train_loss"), column("val_loss"));
        (0..log.num_rows())
            .flat_map(|r| [train.value(r), dev.value(r)])
            .collect()
    };
    let (fused, per_step) = (losses("auto"), losses("unfused"));
    assert_eq!(fused.len(), 6, "{fused:?}");
    for (a, b) in fused.iter().zip(&per_step) {
        assert!(
            (a - b).abs() <= 1e-3 * b.abs(),
            "fused {fused:?}\nper step {per_step:?}"
        );
    }
}

#[test]
fn bench_step_prints_the_median_step_time_and_refuses_bad_arguments() {
    let bench = |args: &[&str]| -> String {
        let o = Command::new(BIN)
            .arg("bench-step")
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let out = bench(&[
        "--model", "dae", "--batch", "64", "--steps", "3", "--warmup", "1", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["model"], "dae");
    assert_eq!(v["batch"], 64);
    assert_eq!(v["steps"], 3);
    let (min, median, max) = (
        v["min_ms"].as_f64().unwrap(),
        v["step_ms"].as_f64().unwrap(),
        v["max_ms"].as_f64().unwrap(),
    );
    assert!(0.0 < min && min <= median && median <= max, "{v}");
    // One BiLSTM step at a small batch, as text, with the fused layers and
    // with the per-step ones.
    let small = ["--batch", "4", "--steps", "1", "--warmup", "0"];
    let text = bench(&small);
    assert!(
        text.starts_with("bilstm, batch 4,")
            && text.contains("fused LSTM")
            && text.contains("ms per training step"),
        "{text}"
    );
    let text = bench(&[&["--lstm", "unfused"][..], &small].concat());
    assert!(text.contains("per-step LSTM"), "{text}");
    for bad in [["--model", "lstm"], ["--batch", "0"], ["--lstm", "cudnn"]] {
        let o = Command::new(BIN)
            .arg("bench-step")
            .args(bad)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{bad:?} was accepted");
        assert!(stderr(&o).contains(bad[0]), "{}", stderr(&o));
    }
}
