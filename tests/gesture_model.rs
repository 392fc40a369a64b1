//! The gesture model end to end on the demo corpus with its demo preset:
//! training the full model and the audio-only ablation, predictions,
//! rendered BVH files (read back by the Python `bvh` package against the
//! reference skeleton), the evaluation's code MSE and beat timing, and the
//! incremental rerun when only the smoothing changes.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow_array::{Array, Float64Array, StringArray};
use gesture_pipeline::engine::parquet_io;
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
    let model = gesture_pipeline::stages::spacy_model::spacy_model_dir(&Default::default());
    let config = dir.path().join("c.toml");
    // The ridge baseline comes in through the model registry alone
    // (its module, its stage, its config section, one registry entry).
    let ridge = "[ridge]\ntrain = true\n";
    if model.join("config.cfg").is_file() {
        fs::write(&config, ridge).unwrap();
    } else {
        support::skipped(
            test,
            "no spaCy model (`make models`): embeddings provider none",
        );
        fs::write(
            &config,
            format!("{ridge}[embeddings]\nprovider = \"none\"\n"),
        )
        .unwrap();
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
    // The registered linear baseline is predicted and scored like every
    // model: below the mean pose, above the paper's network.
    assert!(code("ridge") < code("mean_pose"), "{m:?}");
    assert!(code("model") < code("ridge"), "{m:?}");
    // Beat timing separates natural from mismatched motion by 0.3, and the
    // model closes 0.9 of the 96% of that gap the README reports (0.979
    // against natural 0.992 and mismatched 0.677), beating the audio-only
    // ablation there too.
    let beat = |s: &str| get(&m, "test", s, "beat_timing");
    let gap = beat("natural") - beat("mismatched");
    assert!(gap >= 0.3, "{m:?}");
    assert!((beat("mean_pose") - 0.5).abs() < 1e-9, "{m:?}");
    assert!(
        beat("model") - beat("mismatched") >= 0.9 * 0.96 * gap,
        "{m:?}"
    );
    assert!(beat("model") > beat("model_audio_only"), "{m:?}");
    // The FGD (the reference's protocol: 30-frame windows every 15 frames)
    // is below the still mean pose's and mismatched motion's.
    let fgd = |s: &str| get(&m, "test", s, "fgd");
    assert!(fgd("model") < fgd("mean_pose"), "{m:?}");
    assert!(fgd("model") < fgd("mismatched"), "{m:?}");
    assert!(fgd("model") < fgd("ridge"), "{m:?}");
    assert!(fgd("model") < fgd("model_audio_only"), "{m:?}");
    let listed = gesture(&["models".as_ref(), "--names".as_ref()]);
    let names = String::from_utf8_lossy(&listed.stdout).into_owned();
    assert!(
        listed.status.success() && names.lines().any(|l| l == "ridge"),
        "{names}"
    );

    // One BVH per recording, the audio's length at 60 fps, on the reference skeleton.
    // (and the skeleton they are rendered on, which synthesis reads).
    let rendered = build.join("render/bvh");
    let mut files: Vec<PathBuf> = fs::read_dir(&rendered)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.ends_with("_skeleton.bvh"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 7, "{files:?}");
    assert!(rendered.join("_skeleton.bvh").is_file());
    for f in &files {
        let ours = gesture_formats::bvh::parse(&fs::read_to_string(f).unwrap()).unwrap();
        let stem = f.file_stem().unwrap().to_str().unwrap();
        let wav = fs::read(data.join(format!("Audio/{stem}.wav"))).unwrap();
        let (samples, rate) = gesture_formats::wav::read_mono(&wav).unwrap();
        let want = samples.len() as f64 / f64::from(rate) * 60.0;
        assert!(
            (ours.num_frames() as f64 - want).abs() <= 1.0,
            "{stem}: {} frames for {want:.1}",
            ours.num_frames()
        );
    }
    let reference = data.join("Motion/Recording_002.bvh");
    check_bvh(test, &reference, &files);

    // The flow generator (the demo's corpus.toml trains it, with three
    // samples): scored beside the BiLSTM; its samples of one sentence
    // differ, and lie closer together than natural motion of different
    // sentences; on the beats, above mismatched motion.
    let spread = |s: &str| get(&m, "test", s, "seed_spread");
    assert!(spread("flow") > 0.0, "{m:?}");
    assert!(spread("flow") < spread("natural"), "{m:?}");
    assert!(beat("flow") > beat("mismatched") + 0.5 * gap, "{m:?}");
    assert!(fgd("flow") < fgd("mismatched"), "{m:?}");
    for k in [2, 3] {
        assert!(fgd(&format!("flow_s{k}")) < fgd("mean_pose"), "{m:?}");
    }
    synthesizes_flow_samples(&build, &data, dir.path());

    synthesizes_unseen_speech(test, &build, &reference, dir.path());
    synthesizes_a_beat2_take_in_sentences(test, &build, dir.path());
    fills_a_mismatched_sentence_from_the_audio_only_model(&build, &data, dir.path());
    // Two recordings, Recording_001 (dev) and Recording_007 (test): each
    // synthesis loads the build afresh (about 4 s), and the contract is per
    // recording, so one of each split the model did not train on checks it.
    synthesis_equals_render(&build, &data, dir.path(), &[&files[0], &files[6]]);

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
    for stage in [
        "model",
        "model_audio_only",
        "ridge",
        "dae_model",
        "fgd_model",
    ] {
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

/// Python's `bvh` package reads each of `files` as `reference`'s skeleton
/// (hierarchy, frame count, values per line) at 60 fps (tests/check_bvh.py).
fn check_bvh(test: &str, reference: &Path, files: &[PathBuf]) {
    let Some(py) = support::python_with(test, &["bvh"]) else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/check_bvh.py");
    let o = Command::new(&py)
        .arg(&script)
        .arg(reference)
        .args(files)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for f in files {
        let r = &report[f.to_str().unwrap()];
        assert_eq!(r["problems"], serde_json::json!([]), "{f:?}: {r}");
        let ft = r["frame_time"].as_f64().unwrap();
        assert!((1.0 / ft - 60.0).abs() < 1e-3, "{f:?}: frame time {ft}");
    }
}

/// `gesture synthesize --model flow --samples 2 --seed S`: two files that
/// differ, the same bytes again for the same seed, other motion for
/// another seed; a deterministic model refuses `--samples`, an unknown
/// model is named.
fn synthesizes_flow_samples(build: &Path, data: &Path, tmp: &Path) {
    let audio = data.join("Audio/Recording_007.wav");
    let transcript = data.join("Transcripts/Recording_007.json");
    let synthesize = |out: &Path, extra: &[&str]| -> Output {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "synthesize".as_ref(),
            audio.as_os_str(),
            "--transcript".as_ref(),
            transcript.as_os_str(),
            "--build".as_ref(),
            build.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        gesture(&args)
    };
    let (a, b) = (tmp.join("flow_a.bvh"), tmp.join("flow_b.bvh"));
    for out in [&a, &b] {
        let o = synthesize(out, &["--model", "flow", "--samples", "2", "--seed", "7"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(text.contains("model flow"), "{text}");
    }
    let read = |p: PathBuf| fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let (a1, a2) = (
        read(tmp.join("flow_a_s1.bvh")),
        read(tmp.join("flow_a_s2.bvh")),
    );
    assert_ne!(a1, a2, "two samples of one seed are the same motion");
    assert_eq!(
        a1,
        read(tmp.join("flow_b_s1.bvh")),
        "the same seed, other bytes"
    );
    assert_eq!(a2, read(tmp.join("flow_b_s2.bvh")));
    let other = tmp.join("flow_c.bvh");
    let o = synthesize(&other, &["--model", "flow", "--seed", "8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(a1, read(other), "another seed, the same motion");
    let o = synthesize(&tmp.join("bilstm.bvh"), &["--samples", "2"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is deterministic"), "{}", stderr(&o));
    let o = synthesize(&tmp.join("none.bvh"), &["--model", "nothing"]);
    assert!(stderr(&o).contains("no such model"), "{}", stderr(&o));
}

fn gesture(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// Each wrist's speed (cm/s, hip-centred) between consecutive frames:
/// `[frame - 1][wrist]`.
fn wrist_speeds(b: &gesture_formats::bvh::Bvh) -> Vec<[f64; 2]> {
    let joints = ["RightHand".to_string(), "LeftHand".to_string()];
    let p = gesture_eval::eval::positions::positions(b, &joints, b.fps()).unwrap();
    let w = p.width();
    (1..p.frames())
        .map(|f| {
            [0, 1].map(|j| {
                let d: f64 = (0..3)
                    .map(|a| p.values[f * w + j * 3 + a] - p.values[(f - 1) * w + j * 3 + a])
                    .map(|x| x * x)
                    .sum();
                d.sqrt() * p.fps
            })
        })
        .collect()
}

/// Share of frames where the faster wrist moves above 1 cm/s.
fn moving_share(b: &gesture_formats::bvh::Bvh) -> f64 {
    let speeds = wrist_speeds(b);
    let fast = speeds.iter().filter(|s| s[0].max(s[1]) > 1.0).count();
    fast as f64 / speeds.len() as f64
}

/// Mean wrist speed over frames and both wrists, cm/s.
fn mean_wrist_speed(b: &gesture_formats::bvh::Bvh) -> f64 {
    let speeds = wrist_speeds(b);
    speeds.iter().map(|s| s[0] + s[1]).sum::<f64>() / (2 * speeds.len()) as f64
}

/// One sentence of an unseen recording: its span in the recording (s) and
/// its planted beats, s from the sentence's start.
struct BeatSentence {
    start_s: f64,
    end_s: f64,
    onsets: Vec<f64>,
}

/// A recording's sentences with their beats: a sentence runs from its first
/// word's start to the end of the word that ends it with `.`, `?` or `!`
/// (the transcript's times).
fn beat_sentences(transcript: &Path, onsets: &[f64]) -> Vec<BeatSentence> {
    let name = transcript.file_name().unwrap().to_str().unwrap();
    let t = gesture_formats::transcript::parse(name, &fs::read(transcript).unwrap()).unwrap();
    let mut out = Vec::new();
    let mut start = None;
    for w in t.words() {
        start = start.or(w.start_s);
        if w.word.ends_with(['.', '?', '!']) {
            let (start_s, end_s) = (start.take().unwrap(), w.end_s.unwrap());
            let inside = onsets.iter().filter(|&&o| o >= start_s && o <= end_s);
            let onsets = inside.map(|o| o - start_s).collect();
            out.push(BeatSentence {
                start_s,
                end_s,
                onsets,
            });
        }
    }
    out
}

/// The evaluation's beat-timing score (`gesture_eval::eval::beats`: the share
/// of shifted beat trains the true timing out-correlates on the summed wrist
/// speed, mean over sentences) of `b`'s motion for `own` sentences, against
/// their own beats and, as the mismatched control, against the beats of every
/// other sentence in `all` laid on it from its start (mean over the pairs).
fn beat_timing(
    b: &gesture_formats::bvh::Bvh,
    own: &[BeatSentence],
    all: &[&BeatSentence],
) -> (f64, f64) {
    use gesture_eval::eval::beats::{BeatTally, WRISTS};
    use gesture_eval::eval::positions::{Positions, positions};
    let joints = WRISTS.map(str::to_string);
    let pos = positions(b, &joints, b.fps()).unwrap();
    let w = pos.width();
    let (mut matched, mut mismatched) = (BeatTally::default(), BeatTally::default());
    for s in own {
        let first = (s.start_s * pos.fps).round() as usize;
        let last = ((s.end_s * pos.fps).round() as usize).min(pos.frames());
        let motion = Positions {
            joints: pos.joints.clone(),
            fps: pos.fps,
            values: pos.values[first * w..last * w].to_vec(),
        };
        matched.add(&motion, 0.0, &s.onsets).unwrap();
        for other in all.iter().filter(|o| !std::ptr::eq(**o, s)) {
            mismatched.add(&motion, 0.0, &other.onsets).unwrap();
        }
    }
    (matched.score().unwrap(), mismatched.score().unwrap())
}

/// The beats the demo corpus's generator plants on `unseen`'s recordings
/// (one per stressed content word, from the exact alignments): `gesture
/// demo-motion` on a copy, its `Beats/<recording>.csv` read back.
fn planted_beats(unseen: &Path, tmp: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let copy = tmp.join("unseen_beats");
    for dir in ["Audio", "Transcripts", "Alignments"] {
        fs::create_dir_all(copy.join(dir)).unwrap();
        for f in fs::read_dir(unseen.join(dir)).unwrap() {
            let f = f.unwrap().path();
            fs::copy(&f, copy.join(dir).join(f.file_name().unwrap())).unwrap();
        }
    }
    let o = gesture(&["demo-motion".as_ref(), copy.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    names
        .iter()
        .map(|n| {
            let rel = format!("Beats/{n}.csv");
            let text = fs::read_to_string(copy.join(&rel)).unwrap();
            let marks = gesture_eval::eval::beats::parse_beats(&text, &rel).unwrap();
            marks.iter().map(|m| m.onset_s).collect()
        })
        .collect()
}

/// `gesture synthesize` on the real BEAT2 take with its MFA TextGrid (no
/// punctuation, 64 s): the segment stage's pause rule cuts it into sentences
/// of 3-9 s on average (the stage's own test; 10 sentences), not one, and the
/// BVH lasts the audio.
fn synthesizes_a_beat2_take_in_sentences(test: &str, build: &Path, tmp: &Path) {
    let Some(fx) = support::fixtures_with(test, &["beat2-take"]) else {
        return;
    };
    let take = fx.join("beat2-take");
    let out = tmp.join("beat2.bvh");
    let o = gesture(&[
        "synthesize".as_ref(),
        take.join("2_scott_0_1_1.wav").as_os_str(),
        "--transcript".as_ref(),
        take.join("2_scott_0_1_1.TextGrid").as_os_str(),
        "--build".as_ref(),
        build.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let sentences: usize = stdout
        .split(" words aligned in ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no sentence count in {stdout}"));
    // 62 s of speech in sentences of 3-9 s on average.
    assert!((7..=20).contains(&sentences), "{stdout}");
    let b = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
    let (samples, rate) =
        gesture_formats::wav::read_mono(&fs::read(take.join("2_scott_0_1_1.wav")).unwrap())
            .unwrap();
    let want = samples.len() as f64 / f64::from(rate) * b.fps();
    assert!(
        (b.num_frames() as f64 - want).abs() <= 1.0,
        "{} frames",
        b.num_frames()
    );
}

/// `gesture synthesize --on-mismatch audio-only`: Recording_001's timed
/// transcript with one sentence's words (13.9-16.3 s) replaced by German
/// ones at the same times. The aligner flags that sentence, the warning
/// names it and what its frames are, and the BVH is the default one
/// outside the sentence, the audio-only synthesis's (no words) inside it
/// away from the 0.2 s fades.
fn fills_a_mismatched_sentence_from_the_audio_only_model(build: &Path, data: &Path, tmp: &Path) {
    let audio = data.join("Audio/Recording_001.wav");
    let mut json: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(data.join("Transcripts/Recording_001.json")).unwrap(),
    )
    .unwrap();
    let german = "der schnelle braune fuchs springt über den faulen.".split(' ');
    let words = json[1]["alternatives"][0]["words"].as_array_mut().unwrap();
    assert_eq!(words[0]["start_time"], "13.9s");
    assert_eq!(words.len(), 8);
    for (w, g) in words.iter_mut().zip(german) {
        w["word"] = g.into();
    }
    let transcript = tmp.join("Recording_001.json");
    fs::write(&transcript, json.to_string()).unwrap();
    let synthesize = |name: &str, extra: &[&str]| {
        let out = tmp.join(format!("mismatch_{name}.bvh"));
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "synthesize".as_ref(),
            audio.as_os_str(),
            "--build".as_ref(),
            build.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let o = gesture(&args);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let b = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
        (b, text)
    };
    let t = transcript.to_str().unwrap();
    let (mean_pose, said) = synthesize("mean_pose", &["--transcript", t]);
    assert!(
        said.contains("Recording_001_s0003 (align): mismatch: ")
            && said.contains("its frames take the mean pose"),
        "{said}"
    );
    let (filled, said) = synthesize(
        "filled",
        &["--transcript", t, "--on-mismatch", "audio-only"],
    );
    assert!(
        said.contains("Recording_001_s0003 (align): mismatch: ")
            && said.contains("its frames are model_audio_only's (--on-mismatch audio-only)"),
        "{said}"
    );
    let (audio_only, _) = synthesize("audio_only", &[]);
    let fps = filled.fps();
    let (mut inside, mut outside) = (0, 0);
    for f in 0..filled.num_frames() {
        let t = f as f64 / fps;
        let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
        if !(13.0..=17.5).contains(&t) {
            assert!(
                same(filled.frame(f), mean_pose.frame(f)),
                "frame {f} ({t:.2} s)"
            );
            outside += 1;
        } else if same(filled.frame(f), audio_only.frame(f))
            && !same(filled.frame(f), mean_pose.frame(f))
        {
            inside += 1;
        }
    }
    // The sentence's span (segment pads it) but its fades: about 2 s at 60 fps.
    assert!(
        inside as f64 > 1.5 * fps,
        "{inside} frames from the audio-only model"
    );
    assert!(outside > 0);
}

/// One graph, one result: `gesture synthesize` on each corpus recording
/// with its corpus transcript, on the build that trained on that corpus,
/// writes the very bytes of that build's `render/bvh/<recording>.bvh`
/// (`rendered`): the same stages with the same params, in memory.
fn synthesis_equals_render(build: &Path, data: &Path, tmp: &Path, rendered: &[&PathBuf]) {
    for f in rendered {
        let stem = f.file_stem().unwrap().to_str().unwrap();
        let audio = data.join(format!("Audio/{stem}.wav"));
        let transcript = data.join(format!("Transcripts/{stem}.json"));
        let out = tmp.join(format!("resynthesized_{stem}.bvh"));
        let o = gesture(&[
            "synthesize".as_ref(),
            audio.as_os_str(),
            "--transcript".as_ref(),
            transcript.as_os_str(),
            "--build".as_ref(),
            build.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ]);
        assert!(o.status.success(), "{stem}: {}", stderr(&o));
        assert!(
            fs::read(&out).unwrap() == fs::read(f).unwrap(),
            "{stem}: synthesize's BVH differs from render/bvh/{stem}.bvh"
        );
    }
}

/// `gesture synthesize` on speech the models never saw (`data/unseen`, another
/// voice and other texts): with its transcript, with its words as plain text,
/// and with no words (the audio-only model). Each BVH lasts the audio's
/// duration within one frame, reads in Python's `bvh` on the reference
/// skeleton, and moves with the speech: its mean wrist speed at least a
/// quarter of the natural demo motion's, and its beat timing against the
/// beats the demo corpus's rule plants on this speech at least 0.3 above the
/// same motion's against the other unseen sentences' beats (measured 0.81-0.85
/// against 0.43-0.45). The preview GIF has one frame per 1/10 s; the mistakes a
/// user makes get clear errors.
fn synthesizes_unseen_speech(test: &str, build: &Path, reference: &Path, tmp: &Path) {
    let unseen = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/unseen");
    let audio = unseen.join("Audio/Unseen_001.wav");
    let (samples, rate) = gesture_formats::wav::read_mono(&fs::read(&audio).unwrap()).unwrap();
    let duration = samples.len() as f64 / f64::from(rate);
    let text = "The river was quiet when we reached the old bridge. Nobody remembered who \
                had painted the boats so brightly. A cold wind came down from the hills \
                after sunset. We counted seven lanterns along the northern shore.";
    let transcript = unseen.join("Transcripts/Unseen_001.json");
    // The same speech as 32 kHz stereo (each sample twice, in both channels).
    let stereo = tmp.join("unseen_stereo.wav");
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 2 * rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&stereo, spec).unwrap();
    for &x in &samples {
        for _ in 0..4 {
            w.write_sample((x * 32767.0) as i16).unwrap();
        }
    }
    w.finalize().unwrap();
    let with_transcript = || vec!["--transcript".as_ref(), transcript.as_os_str()];
    let cases: [(&str, &Path, Vec<&std::ffi::OsStr>, &str); 4] = [
        ("transcript", &audio, with_transcript(), "model model)"),
        (
            "text",
            &audio,
            vec!["--text".as_ref(), text.as_ref()],
            "model model)",
        ),
        ("none", &audio, vec![], "model model_audio_only"),
        ("stereo", &stereo, with_transcript(), "model model)"),
    ];
    let natural = gesture_formats::bvh::parse(&fs::read_to_string(reference).unwrap()).unwrap();
    let natural_speed = mean_wrist_speed(&natural);
    // Tied to the speech: beat timing against the beats the demo's rule plants
    // on this speech, above the mismatched control (the same motion against
    // the beats of the unseen set's other sentences).
    let beats = planted_beats(&unseen, tmp, &["Unseen_001", "Unseen_002"]);
    let own = beat_sentences(&transcript, &beats[0]);
    let others = beat_sentences(&unseen.join("Transcripts/Unseen_002.json"), &beats[1]);
    let all: Vec<&BeatSentence> = own.iter().chain(&others).collect();
    let mut outputs = Vec::new();
    for (name, audio, words, model) in &cases {
        let out = tmp.join(format!("unseen_{name}.bvh"));
        let gif = tmp.join(format!("unseen_{name}.gif"));
        let mut args: Vec<&std::ffi::OsStr> = vec!["synthesize".as_ref(), audio.as_os_str()];
        args.extend(words.iter().copied());
        args.extend([
            "--build".as_ref(),
            build.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--preview".as_ref(),
            gif.as_os_str(),
        ]);
        let o = gesture(&args);
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(stdout.contains(model), "{name}: {stdout}");
        let b = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
        assert!(
            (b.num_frames() as f64 - duration * b.fps()).abs() <= 1.0,
            "{name}: {} frames for {duration:.2} s",
            b.num_frames()
        );
        let share = moving_share(&b);
        assert!(
            share >= 0.2,
            "{name}: the wrists move in {share:.2} of the frames"
        );
        // Gestures, not jitter: the wrists move on average at least a
        // quarter as fast as in the natural demo motion.
        let speed = mean_wrist_speed(&b);
        assert!(
            speed >= 0.25 * natural_speed,
            "{name}: mean wrist speed {speed:.2} cm/s, natural {natural_speed:.2}"
        );
        eprintln!("{name}: mean wrist speed {speed:.2} cm/s (natural {natural_speed:.2})");
        let (matched, mismatched) = beat_timing(&b, &own, &all);
        eprintln!("{name}: beat timing {matched:.3}, mismatched {mismatched:.3}");
        assert!(
            matched >= mismatched + 0.3,
            "{name}: beat timing {matched:.3} on its own beats, {mismatched:.3} on other sentences'"
        );
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut d = options.read_info(fs::File::open(&gif).unwrap()).unwrap();
        let mut frames = 0usize;
        while d.read_next_frame().unwrap().is_some() {
            frames += 1;
        }
        let want = (duration * 10.0 - 1e-9).ceil() as usize;
        assert!(
            frames.abs_diff(want) <= 1,
            "{name}: {frames} GIF frames, {want} expected"
        );
        outputs.push(out);
    }
    check_bvh(test, reference, &outputs);
    outputs.pop();
    // A contact sheet of the three side by side: 4 frames, 3 x 2 views wide.
    let sheet = tmp.join("unseen.png");
    let o = gesture(&[
        "preview".as_ref(),
        outputs[0].as_os_str(),
        "--compare".as_ref(),
        outputs[1].as_os_str(),
        "--compare".as_ref(),
        outputs[2].as_os_str(),
        "--audio".as_ref(),
        audio.as_os_str(),
        "--words".as_ref(),
        unseen.join("Alignments/Unseen_001.TextGrid").as_os_str(),
        "-o".as_ref(),
        sheet.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = png::Decoder::new(std::io::BufReader::new(fs::File::open(&sheet).unwrap()));
    let info = png.read_info().unwrap();
    assert_eq!(
        (info.info().width, info.info().height),
        (3 * 2 * 180, 4 * (30 + 220 + 64))
    );
    // MP4 with the sound where ffmpeg is installed (ffprobe counts the frames),
    // else an error that says what is missing.
    let mp4 = tmp.join("unseen.mp4");
    let o = gesture(&[
        "preview".as_ref(),
        outputs[0].as_os_str(),
        "--audio".as_ref(),
        audio.as_os_str(),
        "--end".as_ref(),
        "3".as_ref(),
        "-o".as_ref(),
        mp4.as_os_str(),
    ]);
    if gesture_pipeline::commands::preview::has_ffmpeg() {
        assert!(o.status.success(), "{}", stderr(&o));
        let probe = Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
            .arg(&mp4)
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "30");
    } else {
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("MP4 needs ffmpeg"), "{}", stderr(&o));
        assert!(!mp4.exists());
    }
    // Errors: no words in --text, a folder that is no build, an unknown preview format.
    let fail = |args: &[&std::ffi::OsStr], want: &str| {
        let o = gesture(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    };
    let out = tmp.join("x.bvh");
    fail(
        &[
            "synthesize".as_ref(),
            audio.as_os_str(),
            "--text".as_ref(),
            " ".as_ref(),
            "--build".as_ref(),
            build.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        "no words",
    );
    fail(
        &[
            "synthesize".as_ref(),
            audio.as_os_str(),
            "--build".as_ref(),
            tmp.join("nothing").as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        "no build folder",
    );
    fail(
        &[
            "preview".as_ref(),
            outputs[0].as_os_str(),
            "-o".as_ref(),
            tmp.join("x.jpg").as_os_str(),
        ],
        ".gif, .png or .mp4",
    );
    assert!(!out.exists());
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
