//! The lexicon and align stages end to end, through the `gesture` binary:
//! accuracy on the demo corpus's exact Festival alignments (never shown to
//! the aligner), mismatch detection, TextGrid import, and `gesture align`
//! on real speech.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo")
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A corpus folder with the demo's audio and transcripts only (no
/// reference alignments in sight of the pipeline), plus `extra` links.
fn demo_corpus(dir: &Path) -> PathBuf {
    let corpus = dir.join("demo");
    fs::create_dir_all(&corpus).unwrap();
    for sub in ["Audio", "Transcripts"] {
        std::os::unix::fs::symlink(demo().join(sub), corpus.join(sub)).unwrap();
    }
    corpus
}

fn run_until_align(corpus: &Path, build: &Path, config: Option<&Path>) -> Output {
    let mut c = Command::new(BIN);
    c.args(["run", "--until", "align", "--data"])
        .arg(corpus)
        .arg("--build")
        .arg(build);
    if let Some(cfg) = config {
        c.arg("--config").arg(cfg);
    }
    c.output().unwrap()
}

/// `gesture align-eval` of `build` against the demo's reference TextGrids.
fn align_eval(build: &Path) -> String {
    let o = Command::new(BIN)
        .args(["align-eval", "--build"])
        .arg(build)
        .arg("--reference")
        .arg(demo().join("Alignments"))
        .output()
        .unwrap();
    assert_ok(&o);
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// (share within the first tolerance..., mean abs error ms) of one line of align-eval.
fn figures(report: &str, what: &str) -> (f64, Vec<f64>) {
    let line = report.lines().find(|l| l.starts_with(what)).expect(what);
    let mae: f64 = line
        .split("mean abs error")
        .nth(1)
        .and_then(|r| r.trim().split(' ').next())
        .and_then(|x| x.parse().ok())
        .expect("mae");
    let shares = line
        .split('%')
        .filter_map(|p| p.rsplit(' ').next().and_then(|x| x.parse().ok()))
        .collect();
    (mae, shares)
}

#[test]
fn the_demo_corpus_aligns_from_a_flat_start_within_the_accuracy_gate() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = demo_corpus(dir.path());
    let build = dir.path().join("build");
    let o = run_until_align(&corpus, &build, None);
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("[align] 85 sentences aligned"), "{err}");
    assert!(err.contains("0 could not be aligned"), "{err}");
    assert!(
        build
            .join("align_model/acoustic_model/acoustic_model.json")
            .is_file()
    );

    let report = align_eval(&build);
    println!("{report}");
    let (phone_mae, phone) = figures(&report, "phone boundaries");
    let (word_mae, word) = figures(&report, "word boundaries");
    // The gate. Measured: phone MAE 8.4 ms, 91.1% within 20 ms; words 96.1%.
    assert!(phone_mae <= 12.0, "phone MAE {phone_mae} ms\n{report}");
    assert!(
        phone[1] >= 90.0,
        "phones within 20 ms {}%\n{report}",
        phone[1]
    );
    assert!(word[1] >= 95.0, "words within 25 ms {}%\n{report}", word[1]);
    assert!(word_mae <= 12.0, "word MAE {word_mae} ms\n{report}");

    // A second run reuses everything, the model included.
    let o = run_until_align(&corpus, &build, None);
    assert_ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("Nothing to do"));

    // The tiers tile each sentence on the 10 ms grid, words on phone boundaries.
    let o = Command::new(BIN)
        .args(["inspect", "--head", "12", "--build"])
        .arg(&build)
        .arg("alignments")
        .output()
        .unwrap();
    assert_ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("token") && text.contains("word_index"),
        "{text}"
    );
}

#[test]
fn a_transcript_of_other_audio_is_dropped_and_textgrids_import() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("corpus");
    fs::create_dir_all(corpus.join("Audio")).unwrap();
    fs::create_dir_all(corpus.join("Transcripts")).unwrap();
    for i in 1..=7 {
        let n = format!("Recording_00{i}");
        std::os::unix::fs::symlink(
            demo().join(format!("Audio/{n}.wav")),
            corpus.join(format!("Audio/{n}.wav")),
        )
        .unwrap();
        // Recording_002 gets Recording_003's transcript.
        let t = if i == 2 { 3 } else { i };
        fs::copy(
            demo().join(format!("Transcripts/Recording_00{t}.json")),
            corpus.join(format!("Transcripts/{n}.json")),
        )
        .unwrap();
    }
    let build = dir.path().join("build");
    let o = run_until_align(&corpus, &build, None);
    // Dropped sentences are not failed shards: the run succeeds.
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    let dropped: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("dropped") && l.contains("does not match the transcript"))
        .collect();
    assert!(
        dropped
            .iter()
            .filter(|l| l.contains("Recording_002"))
            .count()
            >= 8,
        "{err}"
    );
    assert!(
        dropped.iter().all(|l| l.contains("Recording_002")),
        "only the mismatched recording loses sentences:\n{err}"
    );

    // Importing the reference TextGrids reproduces them exactly.
    let corpus = demo_corpus(&dir.path().join("import"));
    std::os::unix::fs::symlink(demo().join("Alignments"), corpus.join("Alignments")).unwrap();
    let cfg = dir.path().join("import.toml");
    fs::write(&cfg, "[align]\nimport_textgrids = \"Alignments\"\n").unwrap();
    let build = dir.path().join("import/build");
    let o = run_until_align(&corpus, &build, Some(&cfg));
    assert_ok(&o);
    assert!(
        !build
            .join("align_model/acoustic_model/acoustic_model.json")
            .exists(),
        "nothing to train"
    );
    let report = align_eval(&build);
    let (phone_mae, phone) = figures(&report, "phone boundaries");
    let (word_mae, word) = figures(&report, "word boundaries");
    assert!(phone_mae < 1e-3 && word_mae < 1e-3, "{report}");
    assert!(phone[0] >= 99.9 && word[0] >= 99.9, "{report}");
}

/// pocketsphinx's word times: (begin, end, word) without silences.
fn pocketsphinx_words(json: &Path) -> Vec<(f64, f64, String)> {
    let v: serde_json::Value = serde_json::from_slice(&fs::read(json).unwrap()).unwrap();
    v["w"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| !w["t"].as_str().unwrap().starts_with('<'))
        .map(|w| {
            let b = w["b"].as_f64().unwrap();
            let t = w["t"].as_str().unwrap();
            (
                b,
                b + w["d"].as_f64().unwrap(),
                t.split('(').next().unwrap().to_string(),
            )
        })
        .collect()
}

#[test]
fn librivox_words_agree_with_pocketsphinx_when_trained_with_the_demo_corpus() {
    let Some(fixtures) = support::fixtures("librivox_words_agree_with_pocketsphinx") else {
        return;
    };
    let lv = fixtures.join("librivox-pocketsphinx");
    // MFA's way: train on the corpus being aligned (here the demo plus the
    // LibriVox utterances, a speaker the demo voice is not).
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("corpus");
    fs::create_dir_all(&corpus).unwrap();
    for i in 1..=7 {
        let n = format!("Recording_00{i}");
        std::os::unix::fs::symlink(
            demo().join(format!("Audio/{n}.wav")),
            corpus.join(format!("{n}.wav")),
        )
        .unwrap();
        std::os::unix::fs::symlink(
            demo().join(format!("Transcripts/{n}.json")),
            corpus.join(format!("{n}.json")),
        )
        .unwrap();
    }
    let stems: Vec<String> = ["0870", "0880", "0890", "0920", "0930"]
        .iter()
        .map(|u| format!("sense_and_sensibility_01_austen_64kb-{u}"))
        .collect();
    for s in &stems {
        for ext in ["wav", "txt"] {
            std::os::unix::fs::symlink(
                lv.join(format!("{s}.{ext}")),
                corpus.join(format!("{s}.{ext}")),
            )
            .unwrap();
        }
    }
    let build = dir.path().join("build");
    let (mut close, mut total) = (0, 0);
    for (k, s) in stems.iter().enumerate() {
        let out = dir.path().join(format!("{s}.TextGrid"));
        let mut c = Command::new(BIN);
        c.arg("align")
            .arg(lv.join(format!("{s}.wav")))
            .arg(lv.join(format!("{s}.txt")))
            .arg("-o")
            .arg(&out);
        if k == 0 {
            c.arg("--train-on").arg(&corpus).arg("--build").arg(&build);
        } else {
            c.arg("--model")
                .arg(build.join("align_model/acoustic_model"));
        }
        assert_ok(&c.output().unwrap());
        let tg = gesture_stages::formats::textgrid::parse(&fs::read(&out).unwrap()).unwrap();
        let ours: Vec<_> = tg
            .tier("words")
            .unwrap()
            .items
            .iter()
            .filter(|i| !i.text.is_empty())
            .collect();
        let reference = pocketsphinx_words(&lv.join(format!("{s}.json")));
        assert_eq!(ours.len(), reference.len(), "{s}");
        for (h, r) in ours.iter().zip(&reference) {
            assert_eq!(h.text, r.2, "{s}");
            for (a, b) in [(h.xmin, r.0), (h.xmax, r.1)] {
                total += 1;
                close += usize::from((a - b).abs() <= 0.1);
            }
        }
    }
    let share = close as f64 / total as f64;
    println!(
        "LibriVox: {close} of {total} word boundaries within 100 ms of pocketsphinx ({:.1}%)",
        100.0 * share
    );
    // Measured 94.4%.
    assert!(share >= 0.8, "{close} of {total}");
}

#[test]
fn the_demo_model_aligns_an_unseen_voice_and_unseen_texts() {
    // data/unseen: Festival's kal_diphone voice (a male diphone voice; the
    // demo is the female SLT HTS voice) reading sentences not in the demo.
    let dir = tempfile::tempdir().unwrap();
    let corpus = demo_corpus(dir.path());
    let build = dir.path().join("build");
    assert_ok(&run_until_align(&corpus, &build, None));
    let unseen = demo().join("../unseen");
    let out = dir.path().join("unseen");
    fs::create_dir_all(&out).unwrap();
    for n in ["Unseen_001", "Unseen_002"] {
        let o = Command::new(BIN)
            .arg("align")
            .arg(unseen.join(format!("Audio/{n}.wav")))
            .arg(unseen.join(format!("Transcripts/{n}.json")))
            .arg("-o")
            .arg(out.join(format!("{n}.TextGrid")))
            .arg("--model")
            .arg(build.join("align_model/acoustic_model"))
            .output()
            .unwrap();
        assert_ok(&o);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("not aligned"));
    }
    let o = Command::new(BIN)
        .args(["align-eval", "--textgrids"])
        .arg(&out)
        .arg("--reference")
        .arg(unseen.join("Alignments"))
        .output()
        .unwrap();
    assert_ok(&o);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    println!("{report}");
    let (phone_mae, _) = figures(&report, "phone boundaries");
    let (_, word) = figures(&report, "word boundaries");
    // Measured: phone MAE 29.5 ms; words 94.5% within 100 ms, 81.3% within 50 ms.
    assert!(phone_mae <= 40.0, "{report}");
    assert!(word[3] >= 90.0, "{report}");
}

#[test]
fn triphones_train_and_align_when_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = demo_corpus(dir.path());
    let build = dir.path().join("build");
    let cfg = dir.path().join("tri.toml");
    fs::write(&cfg, "[align.train]\ntriphone_leaves = 2000\n").unwrap();
    let o = run_until_align(&corpus, &build, Some(&cfg));
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("0 could not be aligned"), "{err}");
    let model =
        fs::read_to_string(build.join("align_model/acoustic_model/acoustic_model.json")).unwrap();
    let model: serde_json::Value = serde_json::from_str(&model).unwrap();
    let leaves = model["tree"]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n.get("Leaf").is_some())
        .count();
    // More tied states than the 117 monophone speech states.
    assert!(leaves > 117, "{leaves} leaves");
    let report = align_eval(&build);
    let (phone_mae, _) = figures(&report, "phone boundaries");
    // Measured 8.3 ms (90.2% within 20 ms; monophones: 8.4 ms, 91.1%).
    assert!(phone_mae <= 12.0, "{report}");
}
