//! `gesture evaluate --audio`: BC against librosa and the GENEA
//! Leaderboard's formula, the mismatch test on natural motion, and the
//! bootstrap intervals' basic promises, on real speech and motion.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use gesture_test_support as support;

mod smpl_support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

/// Cut the BVH `bvh` and its WAV `wav` into `n` equal pieces `pK` in
/// `out/motion` and `out/audio`.
fn pieces(bvh: &Path, wav: &Path, n: usize, out: &Path) -> (PathBuf, PathBuf) {
    let (motion, audio) = (out.join("motion"), out.join("audio"));
    fs::create_dir_all(&motion).unwrap();
    fs::create_dir_all(&audio).unwrap();
    let text = fs::read_to_string(bvh).unwrap();
    let (head, rest) = text.split_once("MOTION\n").unwrap();
    let lines: Vec<&str> = rest.lines().collect();
    let frame_time: f64 = lines[1].split_whitespace().last().unwrap().parse().unwrap();
    let frames = &lines[2..];
    let mut r = hound::WavReader::open(wav).unwrap();
    let spec = r.spec();
    let samples: Vec<i16> = r.samples::<i16>().map(Result::unwrap).collect();
    let per = frames.len() / n;
    for k in 0..n {
        let part = &frames[k * per..(k + 1) * per];
        let body = format!(
            "{head}MOTION\nFrames: {}\n{}\n{}\n",
            part.len(),
            lines[1],
            part.join("\n")
        );
        fs::write(motion.join(format!("p{k}.bvh")), body).unwrap();
        let rate = f64::from(spec.sample_rate);
        let (a, b) = (
            (k as f64 * per as f64 * frame_time * rate) as usize,
            ((k + 1) as f64 * per as f64 * frame_time * rate) as usize,
        );
        let mut w = hound::WavWriter::create(audio.join(format!("p{k}.wav")), spec).unwrap();
        for s in &samples[a..b.min(samples.len())] {
            w.write_sample(*s).unwrap();
        }
        w.finalize().unwrap();
    }
    (motion, audio)
}

/// The BEAT2 take in `n` pieces under `dir/beat2`, and the `--body-model`
/// argument of a synthetic body model (real rotations, made-up bones).
fn beat2_pieces(fx: &Path, dir: &Path, n: usize) -> (PathBuf, String) {
    let beat2 = dir.join("beat2");
    smpl_support::beat2_corpus(&fx.join("beat2-take"), &beat2, n, &["train"]);
    let model = dir.join("body.npz");
    let bytes = gesture_formats::npz::write(&smpl_support::body_model()).unwrap();
    fs::write(&model, bytes).unwrap();
    (beat2, model.display().to_string())
}

fn evaluate(reference: &Path, audio: &Path, out: &Path, extra: &[&str]) -> String {
    let o = Command::new(BIN)
        .arg("evaluate")
        .arg("--reference")
        .arg(reference)
        .arg("--audio")
        .arg(audio)
        .args(["--no-plots", "-o"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    fs::read_to_string(out.join("report.md")).unwrap()
}

/// The overall (value, low, high) of (system, metric) in `metrics.parquet`
/// (NaN ends without an interval).
fn overall(dir: &Path, system: &str, metric: &str) -> (f64, f64, f64) {
    use arrow_array::{Array, Float64Array, StringArray};
    let batches =
        [gesture_pipeline::engine::parquet_io::read(&dir.join("metrics.parquet")).unwrap()];
    for b in batches {
        let s = |n: &str| {
            b.column_by_name(n)
                .unwrap()
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap()
                .clone()
        };
        let f = |n: &str| {
            b.column_by_name(n)
                .unwrap()
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .clone()
        };
        let (sys, seq, met) = (s("system"), s("sequence"), s("metric"));
        let (v, lo, hi) = (f("value"), f("low"), f("high"));
        for i in 0..b.num_rows() {
            if sys.value(i) == system && met.value(i) == metric && seq.is_null(i) {
                let end = |a: &Float64Array| if a.is_null(i) { f64::NAN } else { a.value(i) };
                return (v.value(i), end(&lo), end(&hi));
            }
        }
    }
    panic!("no overall {system} {metric}");
}

#[test]
fn bc_and_its_onsets_match_librosa_and_the_leaderboards_formula_on_real_speech() {
    let t = "bc_and_its_onsets_match_librosa_and_the_leaderboards_formula_on_real_speech";
    let Some(fx) = support::fixtures_with(t, &["zeggs-067", "beat2-take"]) else {
        return;
    };
    let Some(py) = support::python_with(t, &["numpy", "scipy", "librosa"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // ZEGGS: one BVH take; BEAT2: the SMPL-X take in four pieces, placed
    // by a synthetic body model (real rotations, made-up bones).
    let z = fx.join("zeggs-067");
    let (zm, za) = (dir.path().join("z/motion"), dir.path().join("z/audio"));
    fs::create_dir_all(&zm).unwrap();
    fs::create_dir_all(&za).unwrap();
    fs::copy(z.join("067_Speech_2_x_1_0.bvh"), zm.join("take.bvh")).unwrap();
    fs::copy(z.join("067_Speech_2_x_1_0.wav"), za.join("take.wav")).unwrap();
    let (beat2, model_arg) = beat2_pieces(&fx, dir.path(), 4);
    let cases: [(&str, PathBuf, PathBuf, Vec<&str>); 2] = [
        ("zeggs-067", zm, za, vec![]),
        (
            "beat2-take",
            beat2.join("smplxflame_30"),
            beat2.join("wave16k"),
            vec!["--body-model", &model_arg],
        ),
    ];
    for (name, motion, audio, extra) in cases {
        let out = dir.path().join(format!("{name}-eval"));
        let mut args = vec!["--fps", "30", "--save-positions", "--replicates", "100"];
        args.extend(extra);
        evaluate(&motion, &audio, &out, &args);
        let o = Command::new(&py)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/beat_consistency.py"))
            .arg(out.join("positions/natural"))
            .arg(&audio)
            .arg("30")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let theirs: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        // Onsets: the same frames, within one hop (32 ms), as librosa's.
        let hop = 512.0 / 16000.0;
        for (stem, onsets) in theirs["onsets"].as_object().unwrap() {
            let want: Vec<f64> = onsets
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let bytes = fs::read(audio.join(format!("{stem}.wav"))).unwrap();
            let (y, sr) = gesture_formats::wav::read_mono(&bytes).unwrap();
            assert_eq!(sr, 16000, "{name}/{stem}");
            let npy = fs::read(out.join(format!("positions/natural/{stem}.npy"))).unwrap();
            let frames = gesture_formats::npz::npy::parse(&npy).unwrap().shape[0];
            let ours = gesture_eval::eval::speech::bc_onsets(&y, frames, 30.0);
            assert_eq!(ours.len(), want.len(), "{name}/{stem}: {ours:?}\n{want:?}");
            for (a, b) in ours.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= hop + 1e-9,
                    "{name}/{stem}: onset {a} against librosa's {b}"
                );
            }
            eprintln!("{name}/{stem}: {} onsets as librosa's", ours.len());
        }
        for m in ["bc_a2m", "bc_m2a"] {
            let (ours, _, _) = overall(&out, "natural", m);
            let want = theirs[m].as_f64().unwrap();
            eprintln!("{name} {m}: ours {ours:.6}, the Leaderboard's formula {want:.6}");
            assert!(
                (ours - want).abs() <= 1e-3,
                "{name} {m}: {ours} against {want}"
            );
        }
    }
}

#[test]
fn natural_motion_is_above_chance_on_the_mismatch_test_and_natural_against_itself_is_at_zero() {
    let t =
        "natural_motion_is_above_chance_on_the_mismatch_test_and_natural_against_itself_is_at_zero";
    let Some(fx) = support::fixtures_with(t, &["zeggs-067", "beat2-take"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The demo's recordings (motion from its generator), ZEGGS in eight
    // 8.6 s pieces, the BEAT2 take in eight 8 s pieces.
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo");
    let corpus = dir.path().join("demo");
    fs::create_dir_all(&corpus).unwrap();
    for sub in ["Audio", "Transcripts", "Alignments"] {
        std::os::unix::fs::symlink(demo.join(sub), corpus.join(sub)).unwrap();
    }
    let o = Command::new(BIN)
        .arg("demo-motion")
        .arg(&corpus)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let z = fx.join("zeggs-067");
    let (zm, za) = pieces(
        &z.join("067_Speech_2_x_1_0.bvh"),
        &z.join("067_Speech_2_x_1_0.wav"),
        8,
        &dir.path().join("z"),
    );
    let (beat2, model_arg) = beat2_pieces(&fx, dir.path(), 8);
    let cases: [(&str, PathBuf, PathBuf, Vec<&str>); 3] = [
        ("demo", corpus.join("Motion"), corpus.join("Audio"), vec![]),
        ("zeggs-067", zm, za, vec![]),
        (
            "beat2-take",
            beat2.join("smplxflame_30"),
            beat2.join("wave16k"),
            vec!["--body-model", &model_arg],
        ),
    ];
    for (name, motion, audio, extra) in cases {
        let out = dir.path().join(format!("{name}-eval"));
        let report = evaluate(&motion, &audio, &out, &extra);
        let (v, lo, hi) = overall(&out, "natural", "mismatch_win");
        assert!(lo.is_finite() && hi.is_finite(), "{name}: no interval");
        eprintln!("{name}: natural wins {v:.3} [{lo:.3}, {hi:.3}] of its mismatches");
        // The README's values: demo 1.000 [1.000, 1.000], ZEGGS 1.000
        // [1.000, 1.000], BEAT2 0.714 [0.518, 0.893] (seeded, so exact).
        assert!(
            lo > 0.5 && v > 0.7,
            "{name}: natural motion's mismatch interval [{lo}, {hi}] reaches chance"
        );
        assert!(report.contains("the null distribution"), "{report}");
        // Natural motion against itself: every distance's interval holds 0.
        for m in ["hellinger_speed", "fd_g", "fd_k"] {
            let (v, lo, hi) = overall(&out, "natural", m);
            assert!(
                v == 0.0 && lo <= 0.0 && hi >= 0.0,
                "{name} {m}: {v} [{lo}, {hi}]"
            );
        }
        // The same bytes on a second run.
        let again = dir.path().join(format!("{name}-again"));
        evaluate(&motion, &audio, &again, &extra);
        assert_eq!(
            fs::read(out.join("metrics.parquet")).unwrap(),
            fs::read(again.join("metrics.parquet")).unwrap(),
            "{name}"
        );
    }
}
