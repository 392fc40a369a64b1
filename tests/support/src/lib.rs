//! Test helpers shared by every crate's tests.
//!
//! - [`fixtures`]/[`fixture`]: the one way tests find the real recordings in
//!   `../shared/fixtures` (override with `GESTURE_FIXTURES`). When they are
//!   absent the test prints a visible `SKIPPED` line (written straight to the
//!   process's stderr, which the test harness does not capture) and the
//!   caller returns early; under `CI=true` ([`in_ci`]) it fails instead,
//!   naming what is missing, as it does for a Python package or model
//!   ([`skipped`]). A check this machine cannot make (a CPU feature) says so
//!   with [`unsupported`], in CI too.
//! - Generators for small WAV, BVH and Google STT JSON files, so the tests
//!   that must always run have inputs of their own.

use std::io::{Cursor, Write};
use std::path::PathBuf;

/// Whether the tests run under CI (`CI=true`), where every input they
/// need is installed and a missing one is a failure.
pub fn in_ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

/// Something test `test` needs is missing (`why`: what, and how to get it):
/// outside CI a line the test harness does not swallow (`SKIPPED ...`, which
/// `make test` counts) and the caller returns early; under `CI=true` the test
/// fails with the same words.
pub fn skipped(test: &str, why: &str) {
    assert!(
        !in_ci(),
        "{test}: {why}; under CI=true a missing fixture, package or model fails the test"
    );
    let _ = writeln!(std::io::stderr(), "SKIPPED {test}: {why}");
}

/// This machine cannot make test `test`'s check (a CPU without the
/// feature it tests): a `SKIPPED` line in CI too, since nothing installs a CPU.
pub fn unsupported(test: &str, why: &str) {
    let _ = writeln!(std::io::stderr(), "SKIPPED {test}: {why}");
}

/// The fixtures folder, or `None` (after [`skipped`]) when it is absent or
/// holds no fixture set (a folder with its `SOURCE.txt`).
pub fn fixtures(test: &str) -> Option<PathBuf> {
    fixtures_with(test, &[])
}

/// The fixtures folder with each of the fixture sets `sets` in it (folders
/// such as `zeggs-067`, each with its `SOURCE.txt`), or `None` (after
/// [`skipped`], naming what is missing).
pub fn fixtures_with(test: &str, sets: &[&str]) -> Option<PathBuf> {
    let dir = match std::env::var_os("GESTURE_FIXTURES") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures"),
    };
    let has_set = |name: &str| dir.join(name).join("SOURCE.txt").is_file();
    let any_set = std::fs::read_dir(&dir).is_ok_and(|d| {
        d.flatten()
            .any(|e| has_set(&e.file_name().to_string_lossy()))
    });
    if !any_set {
        skipped(
            test,
            &format!(
                "no fixtures at {} (folders with a SOURCE.txt; set GESTURE_FIXTURES)",
                dir.display()
            ),
        );
        return None;
    }
    let missing: Vec<&str> = sets.iter().copied().filter(|s| !has_set(s)).collect();
    if !missing.is_empty() {
        skipped(
            test,
            &format!(
                "fixture sets {} not in {} (set GESTURE_FIXTURES)",
                missing.join(", "),
                dir.display()
            ),
        );
        return None;
    }
    Some(dir)
}

/// One fixture file, or `None` (after a SKIPPED line) when it is absent.
pub fn fixture(test: &str, rel: &str) -> Option<PathBuf> {
    let p = fixtures(test)?.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        skipped(test, &format!("fixture {} not found", p.display()));
        None
    }
}

/// The repository's demo corpus (`data/demo`) in a temporary folder: its
/// audio, transcripts and alignments linked, its `corpus.toml` copied, its
/// procedural motion generated there by `gesture demo-motion` (`gesture`
/// is the binary). Returns the folder's guard and the corpus path.
pub fn demo_with_motion(gesture: &std::path::Path) -> (tempfile::TempDir, PathBuf) {
    let demo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/demo");
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("demo");
    std::fs::create_dir_all(&corpus).unwrap();
    for sub in ["Audio", "Transcripts", "Alignments"] {
        std::os::unix::fs::symlink(demo.join(sub), corpus.join(sub)).unwrap();
    }
    std::fs::copy(demo.join("corpus.toml"), corpus.join("corpus.toml")).unwrap();
    let o = std::process::Command::new(gesture)
        .arg("demo-motion")
        .arg(&corpus)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "gesture demo-motion: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (dir, corpus)
}

/// A Python that imports every one of `modules` (`$GESTURE_PYTHON`, the
/// repository's `.venv` that `make test` installs, or `python3`), or `None`
/// after a SKIPPED line.
pub fn python_with(test: &str, modules: &[&str]) -> Option<PathBuf> {
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python");
    let candidates = [
        std::env::var_os("GESTURE_PYTHON").map(PathBuf::from),
        Some(venv),
        Some(PathBuf::from("python3")),
    ];
    let import = format!("import {}", modules.join(", "));
    for p in candidates.into_iter().flatten() {
        let ok = std::process::Command::new(&p)
            .args(["-c", &import])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(p);
        }
    }
    skipped(
        test,
        &format!(
            "no python with {} (make test installs one in .venv)",
            modules.join(", ")
        ),
    );
    None
}

/// A 16-bit mono WAV of `seconds` of a voiced-like tone with pauses.
pub fn wav_bytes(seconds: f64, sample_rate: u32, seed: u32) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::new(&mut buf, spec).expect("wav header");
    let n = (seconds * f64::from(sample_rate)).round() as usize;
    let f0 = 110.0 + f64::from(seed % 7) * 15.0;
    for i in 0..n {
        let t = i as f64 / f64::from(sample_rate);
        let envelope = if (t * 1.3).fract() < 0.8 { 0.4 } else { 0.0 };
        let v = envelope
            * ((2.0 * std::f64::consts::PI * f0 * t).sin()
                + 0.3 * (2.0 * std::f64::consts::PI * 2.0 * f0 * t).sin());
        w.write_sample((v * 20000.0) as i16).expect("sample");
    }
    w.finalize().expect("finalize");
    buf.into_inner()
}

/// A BVH with the Trinity upper-body joint names (ZXY rotations, 6-channel
/// root) moving smoothly for `frames` frames.
pub fn bvh_text(frames: usize, fps: f64) -> String {
    // (name, parent index, offset)
    let joints: [(&str, usize, [f64; 3]); 16] = [
        ("Hips", 0, [0.0, 0.0, 0.0]),
        ("Spine", 0, [0.0, 10.0, 0.0]),
        ("Spine1", 1, [0.0, 8.0, 0.0]),
        ("Spine2", 2, [0.0, 8.0, 0.0]),
        ("Spine3", 3, [0.0, 8.0, 0.0]),
        ("Neck", 4, [0.0, 11.0, 1.0]),
        ("Neck1", 5, [0.0, 7.0, 0.0]),
        ("Head", 6, [0.0, 7.0, 0.0]),
        ("RightShoulder", 4, [-3.0, 8.0, 0.0]),
        ("RightArm", 8, [-14.0, 0.0, 0.0]),
        ("RightForeArm", 9, [-28.0, 0.0, 0.0]),
        ("RightHand", 10, [-26.0, 0.0, 0.0]),
        ("LeftShoulder", 4, [3.0, 8.0, 0.0]),
        ("LeftArm", 12, [14.0, 0.0, 0.0]),
        ("LeftForeArm", 13, [28.0, 0.0, 0.0]),
        ("LeftHand", 14, [26.0, 0.0, 0.0]),
    ];
    fn emit(s: &mut String, joints: &[(&str, usize, [f64; 3])], j: usize, depth: usize) {
        let ind = "\t".repeat(depth);
        let (name, _, o) = joints[j];
        let kind = if j == 0 { "ROOT" } else { "JOINT" };
        let channels = if j == 0 {
            "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        } else {
            "3 Zrotation Xrotation Yrotation"
        };
        s.push_str(&format!(
            "{ind}{kind} {name}\n{ind}{{\n{ind}\tOFFSET {} {} {}\n{ind}\tCHANNELS {channels}\n",
            o[0], o[1], o[2]
        ));
        let children: Vec<usize> = (1..joints.len())
            .filter(|&c| c != j && joints[c].1 == j)
            .collect();
        if children.is_empty() {
            s.push_str(&format!(
                "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET 0 5 0\n{ind}\t}}\n"
            ));
        }
        for c in children {
            emit(s, joints, c, depth + 1);
        }
        s.push_str(&format!("{ind}}}\n"));
    }
    let mut s = String::from("HIERARCHY\n");
    emit(&mut s, &joints, 0, 0);
    s.push_str(&format!(
        "MOTION\nFrames: {frames}\nFrame Time: {:.7}\n",
        1.0 / fps
    ));
    for i in 0..frames {
        let t = i as f64 / fps;
        let mut v = vec![
            2.0 * (0.3 * t).sin(),
            90.0,
            (0.2 * t).sin(),
            3.0 * (0.5 * t).sin(),
            2.0 * (0.7 * t).sin(),
            4.0 * (0.4 * t).sin(),
        ];
        for j in 1..joints.len() {
            let w = 0.5 + 0.15 * j as f64;
            let amp = if j >= 8 { 25.0 } else { 4.0 };
            v.extend([
                amp * (w * t).sin(),
                0.6 * amp * (1.3 * w * t + 1.0).cos(),
                0.8 * amp * (0.7 * w * t).sin(),
            ]);
        }
        let line: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    s
}

/// Google Speech-to-Text JSON with the given segments of (word, start, end).
pub fn google_json(segments: &[Vec<(String, f64, f64)>]) -> String {
    let segs: Vec<String> = segments
        .iter()
        .map(|ws| {
            let words: Vec<String> = ws
                .iter()
                .map(|(w, a, b)| format!(r#"{{"start_time": "{a:.1}s", "end_time": "{b:.1}s", "word": "{w}"}}"#))
                .collect();
            let text: Vec<&str> = ws.iter().map(|(w, _, _)| w.as_str()).collect();
            format!(
                r#"{{"alternatives": [{{"transcript": "{}", "confidence": 0.9, "words": [{}]}}], "language_code": "en-us"}}"#,
                text.join(" "),
                words.join(", ")
            )
        })
        .collect();
    format!("[{}]\n", segs.join(", "))
}

/// A transcript of `seconds` of speech: words of 0.3 s from 0.2 s on,
/// sentences of 4-7 words ending in '.' or '?', a new segment every third
/// sentence. Deterministic in `seed`.
pub fn transcript_for(seconds: f64, seed: u32) -> Vec<Vec<(String, f64, f64)>> {
    const WORDS: &[&str] = &[
        "so", "the", "model", "learns", "gestures", "from", "speech", "and", "text", "we", "see",
        "hands", "move", "here", "today",
    ];
    let mut segments = vec![Vec::new()];
    let mut t = 0.2;
    let mut k = seed as usize;
    let mut sentence = 0;
    while t + 0.3 < seconds - 0.2 {
        let len = 4 + k % 4;
        for i in 0..len {
            if t + 0.3 >= seconds - 0.2 {
                break;
            }
            k = k.wrapping_mul(1_103_515_245).wrapping_add(12_345) % (1 << 31);
            let mut w = WORDS[k % WORDS.len()].to_string();
            if i + 1 == len {
                w.push(if sentence % 3 == 2 { '?' } else { '.' });
            }
            segments.last_mut().expect("segment").push((w, t, t + 0.3));
            t += 0.3;
        }
        t += 0.5;
        sentence += 1;
        if sentence % 3 == 0 {
            segments.push(Vec::new());
        }
    }
    segments.retain(|s| !s.is_empty());
    segments
}
