//! The lexicon and align stages end to end, through the `gesture` binary:
//! accuracy on the demo corpus's exact Festival alignments (never shown to
//! the aligner), mismatch detection, TextGrid import, and `gesture align`
//! on real speech.

use std::collections::BTreeMap;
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

/// One line of align-eval: the mean abs error (ms) and the share (%) within
/// each tolerance (ms) it reports, as `... mean abs error   8.4 ms;  91.1% <= 20 ms ...`.
struct Figures {
    mae_ms: f64,
    within: Vec<(f64, f64)>,
}

impl Figures {
    /// The share within `ms`; panics when the report has no such tolerance.
    fn share(&self, ms: f64) -> f64 {
        self.within
            .iter()
            .find(|(t, _)| (t - ms).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no share within {ms} ms in {:?}", self.within))
            .1
    }
}

fn figures(report: &str, what: &str) -> Figures {
    let line = report.lines().find(|l| l.starts_with(what)).expect(what);
    let mut parts = line.split(';');
    let mae_ms = parts
        .nth(1)
        .and_then(|p| p.trim().strip_prefix("mean abs error"))
        .and_then(|r| r.trim().strip_suffix("ms"))
        .and_then(|x| x.trim().parse().ok())
        .unwrap_or_else(|| panic!("no mean abs error in {line:?}"));
    let within: Vec<(f64, f64)> = parts
        .flat_map(|p| {
            p.split(" ms")
                .filter(|x| !x.trim().is_empty())
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
        })
        .map(|x| {
            let (share, tol) = x
                .split_once("% <=")
                .unwrap_or_else(|| panic!("{x:?} in {line:?}"));
            (
                tol.trim().parse().expect("tolerance"),
                share.trim().parse().expect("share"),
            )
        })
        .collect();
    assert!(!within.is_empty(), "no shares in {line:?}");
    Figures { mae_ms, within }
}

/// (sentences aligned, sentences that could not be aligned) from the stage's
/// summary `[align] {n} sentences aligned ({m:.1} min), {k} could not be aligned`.
fn align_summary(stderr: &str) -> (usize, usize) {
    let line = stderr
        .lines()
        .find(|l| l.contains("[align]") && l.contains("could not be aligned"))
        .unwrap_or_else(|| panic!("no align summary in:\n{stderr}"));
    let rest = line.split("[align]").nth(1).unwrap();
    let number = |s: &str| -> usize {
        s.split_whitespace()
            .next()
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{line:?}"))
    };
    let aligned = number(rest);
    let failed = number(rest.rsplit("),").next().unwrap());
    (aligned, failed)
}

/// The `alignments` table of `build`: per sentence (in recording order),
/// its word and phone rows (label, start_s, end_s, word_index) by index.
type Row = (String, f64, f64, Option<i32>);
/// Rows with their `index`, as read.
type Indexed = Vec<(i32, Row)>;

fn read_alignments(build: &Path) -> BTreeMap<String, (Vec<Row>, Vec<Row>)> {
    use arrow_array::{Array, Float64Array, Int32Array, StringArray};
    let mut out: BTreeMap<String, (Indexed, Indexed)> = BTreeMap::new();
    let mut files: Vec<PathBuf> = fs::read_dir(build.join("align/alignments"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no alignments shards");
    for f in files {
        let b = gesture_pipeline::engine::parquet_io::read(&f).unwrap();
        let col = |n: &str| b.column_by_name(n).unwrap_or_else(|| panic!("{n}"));
        let text = |n: &str| col(n).as_any().downcast_ref::<StringArray>().unwrap();
        let int = |n: &str| col(n).as_any().downcast_ref::<Int32Array>().unwrap();
        let real = |n: &str| col(n).as_any().downcast_ref::<Float64Array>().unwrap();
        let (sid, tier, index, label) = (
            text("sentence_id"),
            text("tier"),
            int("index"),
            text("label"),
        );
        let (start, end, word) = (real("start_s"), real("end_s"), int("word_index"));
        for r in 0..b.num_rows() {
            let row = (
                label.value(r).to_string(),
                start.value(r),
                end.value(r),
                (!word.is_null(r)).then(|| word.value(r)),
            );
            let s = out.entry(sid.value(r).to_string()).or_default();
            match tier.value(r) {
                "word" => s.0.push((index.value(r), row)),
                "phone" => s.1.push((index.value(r), row)),
                other => panic!("tier {other:?}"),
            }
        }
    }
    out.into_iter()
        .map(|(sid, (mut w, mut p))| {
            let ordered = |v: &mut Indexed| -> Vec<Row> {
                v.sort_by_key(|x| x.0);
                let idx: Vec<i32> = v.iter().map(|x| x.0).collect();
                assert_eq!(idx, (0..v.len() as i32).collect::<Vec<_>>(), "{sid}");
                v.drain(..).map(|x| x.1).collect()
            };
            let words = ordered(&mut w);
            let phones = ordered(&mut p);
            (sid, (words, phones))
        })
        .collect()
}

/// Sentence id -> (start_s, end_s) of its transcript words, from `sentences`.
fn sentence_spans(build: &Path) -> BTreeMap<String, (f64, f64)> {
    use arrow_array::{Float64Array, StringArray};
    let mut out = BTreeMap::new();
    for e in fs::read_dir(build.join("segment/sentences")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "parquet") {
            continue;
        }
        let b = gesture_pipeline::engine::parquet_io::read(&p).unwrap();
        let col = |n: &str| b.column_by_name(n).unwrap().as_any();
        let sid = col("sentence_id").downcast_ref::<StringArray>().unwrap();
        let start = col("start_s").downcast_ref::<Float64Array>().unwrap();
        let end = col("end_s").downcast_ref::<Float64Array>().unwrap();
        for r in 0..b.num_rows() {
            out.insert(sid.value(r).to_string(), (start.value(r), end.value(r)));
        }
    }
    out
}

/// Every sentence's phone rows tile one window on the 10 ms grid (no gap, no
/// overlap, no empty row), its word rows tile the same window, every word
/// starts and ends on a boundary of its own phones, the window holds the
/// sentence's transcript span, and the windows of a recording overlap by at
/// most one frame.
/// Returns the number of sentences checked.
fn assert_tiers_tile_the_sentences(build: &Path) -> usize {
    const TOL: f64 = 1e-6;
    let on_grid = |x: f64| (x * 100.0 - (x * 100.0).round()).abs() * 0.01 <= TOL;
    let spans = sentence_spans(build);
    let sentences = read_alignments(build);
    let mut last_end: BTreeMap<String, (String, f64)> = BTreeMap::new();
    let mut shared_frames = 0;
    for (sid, (words, phones)) in &sentences {
        for (tier, rows) in [("word", words), ("phone", phones)] {
            assert!(!rows.is_empty(), "{sid}: no {tier} rows");
            for (i, r) in rows.iter().enumerate() {
                assert!(
                    on_grid(r.1) && on_grid(r.2),
                    "{sid}: {tier} {i} {r:?} is off the 10 ms grid"
                );
                assert!(r.2 - r.1 >= 0.01 - TOL, "{sid}: {tier} {i} {r:?} is empty");
            }
            for (i, w) in rows.windows(2).enumerate() {
                assert!(
                    (w[0].2 - w[1].1).abs() <= TOL,
                    "{sid}: {tier} {i} ends at {} but {tier} {} starts at {}",
                    w[0].2,
                    i + 1,
                    w[1].1
                );
            }
        }
        let window = (phones[0].1, phones[phones.len() - 1].2);
        assert!(
            (words[0].1 - window.0).abs() <= TOL
                && (words[words.len() - 1].2 - window.1).abs() <= TOL,
            "{sid}: words span {}-{}, phones {}-{}",
            words[0].1,
            words[words.len() - 1].2,
            window.0,
            window.1
        );
        let span = spans[sid];
        assert!(
            window.0 <= span.0 + TOL && window.1 >= span.1 - TOL,
            "{sid}: window {window:?} does not hold the transcript span {span:?}"
        );
        let recording = sid.rsplit_once("_s").unwrap().0.to_string();
        if let Some((prev, end)) = last_end.get(&recording) {
            // Neighbouring windows meet half way between the sentences, each
            // rounded outwards to the grid, so they may share one frame.
            assert!(
                window.0 >= end - 0.01 - TOL,
                "{sid} starts at {} before {prev} ends at {end}",
                window.0
            );
            shared_frames += usize::from(window.0 < end - TOL);
        }
        last_end.insert(recording, (sid.clone(), window.1));
        for (w, word) in words.iter().enumerate() {
            let own: Vec<&Row> = phones.iter().filter(|p| p.3 == Some(w as i32)).collect();
            if own.is_empty() {
                // A silence: one phone row with its label, at its times
                // (untranscribed speech, `spn`, over an `sp` phone row).
                let label = if word.0 == "spn" {
                    "sp"
                } else {
                    word.0.as_str()
                };
                assert!(
                    phones.iter().any(|p| p.0 == label
                        && p.3.is_none()
                        && (p.1 - word.1).abs() <= TOL
                        && (p.2 - word.2).abs() <= TOL),
                    "{sid}: word {w} {word:?} has no phones"
                );
                continue;
            }
            assert!(
                (own[0].1 - word.1).abs() <= TOL && (own[own.len() - 1].2 - word.2).abs() <= TOL,
                "{sid}: word {w} {word:?} is not on its phones' boundaries {}-{}",
                own[0].1,
                own[own.len() - 1].2
            );
        }
        for (i, p) in phones.iter().enumerate() {
            if let Some(w) = p.3 {
                let word = &words[w as usize];
                assert!(
                    p.1 >= word.1 - TOL && p.2 <= word.2 + TOL,
                    "{sid}: phone {i} {p:?} lies outside its word {word:?}"
                );
            }
        }
    }
    println!(
        "{} sentences tile their windows; {shared_frames} share a frame with the previous one",
        sentences.len()
    );
    sentences.len()
}

#[test]
fn the_demo_corpus_aligns_from_a_flat_start_within_the_accuracy_gate() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = demo_corpus(dir.path());
    let build = dir.path().join("build");
    let o = run_until_align(&corpus, &build, None);
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(align_summary(&err), (85, 0), "{err}");
    assert!(
        build
            .join("align_model/acoustic_model/acoustic_model.json")
            .is_file()
    );

    let report = align_eval(&build);
    println!("{report}");
    let phone = figures(&report, "phone boundaries");
    let word = figures(&report, "word boundaries");
    // The gate. Measured: phone MAE 8.4 ms, 91.0% within 20 ms; words 95.9%
    // (8.4 / 91.1 / 96.1 before issue 18's speaker adaptation and fillers).
    assert!(
        phone.mae_ms <= 12.0,
        "phone MAE {} ms\n{report}",
        phone.mae_ms
    );
    assert!(
        phone.share(20.0) >= 90.0,
        "phones within 20 ms {}%\n{report}",
        phone.share(20.0)
    );
    assert!(
        word.share(25.0) >= 95.0,
        "words within 25 ms {}%\n{report}",
        word.share(25.0)
    );
    assert!(word.mae_ms <= 12.0, "word MAE {} ms\n{report}", word.mae_ms);

    // The tiers tile each sentence on the 10 ms grid, words on phone boundaries.
    assert_eq!(assert_tiers_tile_the_sentences(&build), 85);

    // A second run reuses everything, the model included.
    let o = run_until_align(&corpus, &build, None);
    assert_ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("Nothing to do"));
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
    let (phone, word) = (
        figures(&report, "phone boundaries"),
        figures(&report, "word boundaries"),
    );
    assert!(phone.mae_ms < 1e-3 && word.mae_ms < 1e-3, "{report}");
    assert!(
        phone.share(10.0) >= 99.9 && word.share(10.0) >= 99.9,
        "{report}"
    );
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
    let Some(fixtures) = support::fixtures_with(
        "librivox_words_agree_with_pocketsphinx",
        &["librivox-pocketsphinx"],
    ) else {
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
        let tg = gesture_formats::textgrid::parse(&fs::read(&out).unwrap()).unwrap();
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

/// `gesture align` of every `<corpus>/Audio/*.wav` with its
/// `Transcripts/*.json` and `model`, into `out/<name>.TextGrid`; `extra`
/// flags go to each call. Returns the stderr of every call.
fn align_folder(corpus: &Path, model: &Path, out: &Path, extra: &[&str]) -> String {
    fs::create_dir_all(out).unwrap();
    let mut wavs: Vec<PathBuf> = fs::read_dir(corpus.join("Audio"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    wavs.sort();
    let mut err = String::new();
    for wav in wavs {
        let n = wav.file_stem().unwrap().to_str().unwrap().to_string();
        let o = Command::new(BIN)
            .arg("align")
            .arg(&wav)
            .arg(corpus.join(format!("Transcripts/{n}.json")))
            .arg("-o")
            .arg(out.join(format!("{n}.TextGrid")))
            .arg("--model")
            .arg(model)
            .args(extra)
            .output()
            .unwrap();
        assert_ok(&o);
        err.push_str(&String::from_utf8_lossy(&o.stderr));
    }
    err
}

/// `align-eval` of a folder of TextGrids against `reference`.
fn align_eval_textgrids(hyp: &Path, reference: &Path) -> String {
    let o = Command::new(BIN)
        .args(["align-eval", "--textgrids"])
        .arg(hyp)
        .arg("--reference")
        .arg(reference)
        .output()
        .unwrap();
    assert_ok(&o);
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The demo corpus's acoustic model, trained into `dir/build`.
fn demo_model(dir: &Path) -> PathBuf {
    let corpus = demo_corpus(dir);
    let build = dir.join("build");
    assert_ok(&run_until_align(&corpus, &build, None));
    build.join("align_model/acoustic_model")
}

/// `gesture align WAV TRANSCRIPT --model MODEL --scores` (the TextGrid into
/// `dir`): its stderr.
fn align_with_scores(wav: &Path, transcript: &Path, model: &Path, dir: &Path) -> String {
    let o = Command::new(BIN)
        .arg("align")
        .arg(wav)
        .arg(transcript)
        .arg("-o")
        .arg(dir.join("x.TextGrid"))
        .arg("--model")
        .arg(model)
        .arg("--scores")
        .output()
        .unwrap();
    assert_ok(&o);
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// `(utterance, transcript cost)` of every `score:` line of `gesture align --scores`.
fn scores(stderr: &str) -> Vec<(String, f64)> {
    stderr
        .lines()
        .filter_map(|l| l.trim().strip_prefix("score: "))
        .map(|l| {
            let mut it = l.split_whitespace();
            let id = it.next().unwrap().to_string();
            assert_eq!(it.next(), Some("transcript_cost"), "{l}");
            (id, it.next().unwrap().parse().unwrap())
        })
        .collect()
}

/// A transcript's words, lower-cased, punctuation left out (so that a
/// shuffled copy keeps its sentence).
fn plain_words(file: &Path) -> Vec<String> {
    let name = file.file_name().unwrap().to_string_lossy();
    gesture_formats::transcript::parse(&name, &fs::read(file).unwrap())
        .unwrap()
        .words()
        .map(|w| {
            w.word
                .chars()
                .filter(|c| c.is_alphanumeric() || *c == '\'')
                .collect::<String>()
                .to_lowercase()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

/// The corrupted copies of `words` the issue lists, named: a third, a
/// tenth, one word; 10% and 30% dropped; 20% more inserted (from `pool`);
/// `other` (another utterance's words); shuffled; German. A copy equal to
/// `words` (nothing dropped from a short one) is left out.
fn corruptions(
    name: &str,
    words: &[String],
    other: &[String],
    pool: &[String],
) -> Vec<(&'static str, Vec<String>)> {
    let mut rng = gesture_core::rng::Rng::new(gesture_core::rng::seed_of(name, 35));
    let n = words.len();
    let mut out = vec![
        ("third", words[..(n / 3).max(1)].to_vec()),
        ("tenth", words[..(n / 10).max(1)].to_vec()),
        ("one", words[..1].to_vec()),
    ];
    for (tag, p) in [("drop10", 0.1), ("drop30", 0.3)] {
        let kept = words.iter().filter(|_| rng.uniform() >= p).cloned();
        out.push((tag, kept.collect()));
    }
    let mut inserted = Vec::new();
    for w in words {
        inserted.push(w.clone());
        if rng.uniform() < 0.2 {
            inserted.push(pool[(rng.next_u64() % pool.len() as u64) as usize].clone());
        }
    }
    out.push(("insert20", inserted));
    out.push(("other", other.to_vec()));
    let mut shuffled = words.to_vec();
    for i in (1..n).rev() {
        shuffled.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    out.push(("shuffled", shuffled));
    let german = "der schnelle braune fuchs springt über den faulen hund und läuft dann weiter \
                  in den wald wo er sich versteckt";
    out.push((
        "german",
        german
            .split(' ')
            .cycle()
            .take(n)
            .map(str::to_string)
            .collect(),
    ));
    // Each distinct copy once, under its first name (a tenth of a short
    // transcript is its first word).
    let mut distinct: Vec<(&'static str, Vec<String>)> = Vec::new();
    for (tag, v) in out {
        if v != words && distinct.iter().all(|(_, d)| *d != v) {
            distinct.push((tag, v));
        }
    }
    distinct
}

/// The worst sentence's misfit ([`gesture_align::misfit`], from `gesture
/// align --scores`) of `words` over `wav`; infinite when the aligner
/// refuses them outright (too few frames for the words).
fn misfit_of(wav: &Path, words: &[String], model: &Path, dir: &Path) -> (f64, String) {
    let txt = dir.join("words.txt");
    fs::write(&txt, words.join(" ") + "\n").unwrap();
    let o = Command::new(BIN)
        .arg("align")
        .arg(wav)
        .arg(&txt)
        .arg("-o")
        .arg(dir.join("out.TextGrid"))
        .arg("--model")
        .arg(model)
        .arg("--scores")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        assert!(err.contains("too short for its phone string"), "{err}");
        return (
            f64::INFINITY,
            "refused: too short for its phone string".into(),
        );
    }
    let lines: Vec<&str> = err
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("score: "))
        .collect();
    let misfits: Vec<f64> = err
        .lines()
        .filter(|l| l.trim().starts_with("score: "))
        .map(|l| l.rsplit_once("misfit ").unwrap().1.trim().parse().unwrap())
        .collect();
    assert!(!misfits.is_empty(), "{err}");
    let worst = misfits.into_iter().fold(0.0, f64::max);
    // The printed misfit is rounded: a flagged 1.0004 reads 1.000.
    let worst = if err.contains("    mismatch: ") {
        worst.max(1.0 + 1e-9)
    } else {
        worst
    };
    (worst, lines.join("\n"))
}

/// The area under the ROC curve of `scores` telling `positive` from the
/// rest: the chance a positive outscores a negative (ties count half).
fn auc(scored: &[(bool, f64)]) -> f64 {
    let (mut wins, mut pairs) = (0.0, 0.0);
    for (_, x) in scored.iter().filter(|s| s.0) {
        for (_, y) in scored.iter().filter(|s| !s.0) {
            pairs += 1.0;
            wins += if x > y {
                1.0
            } else if x == y {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / pairs
}

#[test]
fn corrupted_transcripts_of_real_speech_score_worse_than_the_correct_ones() {
    let Some(fixtures) = support::fixtures_with(
        "corrupted_transcripts_of_real_speech_score_worse_than_the_correct_ones",
        &["librivox-pocketsphinx", "praatio", "dsg-tts", "beat2-take"],
    ) else {
        return;
    };
    // Real speech with its correct transcripts beside the demo, trained on
    // together (MFA's way): five LibriVox utterances, praatio's two, a TTS
    // clip, the BEAT2 take.
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("corpus");
    fs::create_dir_all(&corpus).unwrap();
    let link =
        |from: PathBuf, name: &str| std::os::unix::fs::symlink(from, corpus.join(name)).unwrap();
    for i in 1..=7 {
        let n = format!("Recording_00{i}");
        link(demo().join(format!("Audio/{n}.wav")), &format!("{n}.wav"));
        link(
            demo().join(format!("Transcripts/{n}.json")),
            &format!("{n}.json"),
        );
    }
    let mut utterances: Vec<(String, &str)> = ["0870", "0880", "0890", "0920", "0930"]
        .iter()
        .map(|u| (format!("sense_and_sensibility_01_austen_64kb-{u}"), "txt"))
        .collect();
    utterances.extend([
        ("bobby".into(), "TextGrid"),
        ("mary".into(), "TextGrid"),
        ("tts".into(), "txt"),
        ("2_scott_0_1_1".into(), "TextGrid"),
    ]);
    let lv = fixtures.join("librivox-pocketsphinx");
    for (s, _) in &utterances[..5] {
        link(lv.join(format!("{s}.wav")), &format!("{s}.wav"));
        link(lv.join(format!("{s}.txt")), &format!("{s}.txt"));
    }
    let praat = fixtures.join("praatio");
    link(praat.join("bobby.wav"), "bobby.wav");
    link(praat.join("bobby_words.TextGrid"), "bobby.TextGrid");
    link(praat.join("mary.wav"), "mary.wav");
    link(praat.join("mary.TextGrid"), "mary.TextGrid");
    link(fixtures.join("dsg-tts/tts.wav"), "tts.wav");
    link(fixtures.join("dsg-tts/tts.txt"), "tts.txt");
    let take = fixtures.join("beat2-take/2_scott_0_1_1");
    link(take.with_extension("wav"), "2_scott_0_1_1.wav");
    link(take.with_extension("TextGrid"), "2_scott_0_1_1.TextGrid");
    let build = dir.path().join("build");
    let o = run_until_align(&corpus, &build, None);
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    // Every matched sentence is kept (the cost's old cut-off, 2.0, dropped
    // two LibriVox utterances at 2.3).
    assert_eq!(align_summary(&err), (103, 0), "{err}");

    // Each utterance's correct transcript and its corrupted copies, scored
    // by their misfit (1 = the cut-off), two at a time.
    let model = build.join("align_model/acoustic_model");
    let words: Vec<Vec<String>> = utterances
        .iter()
        .map(|(s, ext)| plain_words(&corpus.join(format!("{s}.{ext}"))))
        .collect();
    let mut cases: Vec<(String, &'static str, Vec<String>)> = Vec::new();
    for (k, (s, _)) in utterances.iter().enumerate() {
        let other = &words[(k + 1) % words.len()];
        let pool: Vec<String> = (0..words.len())
            .filter(|&j| j != k)
            .flat_map(|j| words[j].clone())
            .collect();
        cases.push((s.clone(), "correct", words[k].clone()));
        for (tag, v) in corruptions(s, &words[k], other, &pool) {
            cases.push((s.clone(), tag, v));
        }
    }
    let scores: Vec<(f64, String)> = std::thread::scope(|scope| {
        let halves: Vec<_> = [0, 1]
            .map(|half| {
                let (cases, model, dir, corpus) = (&cases, &model, dir.path(), &corpus);
                scope.spawn(move || {
                    let work = dir.join(format!("score{half}"));
                    fs::create_dir_all(&work).unwrap();
                    cases
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| i % 2 == half)
                        .map(|(i, (s, _, w))| {
                            (
                                i,
                                misfit_of(&corpus.join(format!("{s}.wav")), w, model, &work),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .into();
        let mut all: Vec<(usize, (f64, String))> =
            halves.into_iter().flat_map(|h| h.join().unwrap()).collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, m)| m).collect()
    });
    let misfits: Vec<f64> = scores.iter().map(|(m, _)| *m).collect();
    let mut by_kind: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for ((s, tag, w), (m, lines)) in cases.iter().zip(&scores) {
        // Each case with its sentences' measures (the README's tables).
        println!(
            "{s:40} {tag:9} {:4} words  misfit {m:.3}\n  {lines}",
            w.len()
        );
        let e = by_kind.entry(tag).or_default();
        e.0 += usize::from(*m > 1.0);
        e.1 += 1;
    }
    let scored: Vec<(bool, f64)> = cases
        .iter()
        .zip(&misfits)
        .map(|((_, tag, _), m)| (*tag != "correct", *m))
        .collect();
    let area = auc(&scored);
    let sorted = |corrupt: bool| {
        let mut of: Vec<f64> = scored
            .iter()
            .filter(|s| s.0 == corrupt)
            .map(|s| s.1)
            .collect();
        of.sort_by(f64::total_cmp);
        of
    };
    let (corrupted, correct) = (sorted(true), sorted(false));
    let flagged = |of: &[f64]| of.iter().filter(|&&m| m > 1.0).count();
    let (bad, good) = (flagged(&corrupted), flagged(&correct));
    println!(
        "misfit of the correct transcripts: {correct:.2?}\nof the corrupted: {corrupted:.2?}\n\
         AUC {area:.3}; flagged at the cut-off: {bad} of {} corrupted, {good} of {} correct; \
         by kind (flagged, of): {by_kind:?}",
        corrupted.len(),
        correct.len()
    );
    // Measured: AUC 0.984; 48 of 69 corrupted flagged (70%), none of the 9
    // correct; every cut to a third, a tenth or one word, every other
    // utterance's and every German transcript flagged, 7 of 9 shuffled;
    // 10% dropped and 20% inserted words are not told from the right ones
    // (README: the 95% is not reached).
    assert!(area >= 0.98, "AUC {area:.3}");
    for kind in ["third", "tenth", "one", "other", "german"] {
        let (k, of) = by_kind[kind];
        assert_eq!(k, of, "{kind}: {k} of {of} flagged");
    }
    assert!(
        bad as f64 >= 0.65 * corrupted.len() as f64,
        "{bad} of {}",
        corrupted.len()
    );
    assert_eq!(good, 0, "correct transcripts flagged");
}

#[test]
fn the_demo_model_aligns_an_unseen_voice_and_unseen_texts() {
    // data/unseen: Festival's kal_diphone voice (a male diphone voice; the
    // demo is the female SLT HTS voice) reading sentences not in the demo.
    let dir = tempfile::tempdir().unwrap();
    let model = demo_model(dir.path());
    let unseen = demo().join("../unseen");
    let mut reports = Vec::new();
    for (name, flags) in [("adapted", &[][..]), ("plain", &["--no-adapt"][..])] {
        let out = dir.path().join(name);
        let err = align_folder(&unseen, &model, &out, flags);
        assert!(!err.contains("not aligned"), "{err}");
        let report = align_eval_textgrids(&out, &unseen.join("Alignments"));
        println!("{name}:\n{report}");
        reports.push(report);
    }
    let phone = figures(&reports[0], "phone boundaries");
    let word = figures(&reports[0], "word boundaries");
    let plain = figures(&reports[1], "phone boundaries");
    // Measured, adapted (four rounds of block fMLLR, one of MLLR means):
    // phone MAE 14.4 ms, 74.7% within 20 ms, words 100% within 100 ms.
    // Unadapted: 30.4 ms, 54.5%. (The 80% within 20 ms is not
    // reached: see the README, "Real speech".)
    assert!(phone.mae_ms <= 15.0, "{}", reports[0]);
    assert!(phone.share(20.0) >= 73.0, "{}", reports[0]);
    assert!(word.share(100.0) >= 95.0, "{}", reports[0]);
    assert!(plain.mae_ms >= phone.mae_ms + 8.0, "{}", reports[1]);
}

/// Build a spliced test set (`tests/spliced_corpus.py MODE`) of the demo into `out`.
fn spliced(mode: &str, out: &Path) {
    let o = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/spliced_corpus.py"))
        .arg(mode)
        .arg(demo())
        .arg(out)
        .output()
        .unwrap();
    assert_ok(&o);
}

/// The share (%) within `ms` of the boundaries next to a splice, from
/// `spliced_corpus.py score`.
fn splice_share(set: &Path, hyp: &Path, ms: u32) -> (f64, String) {
    let o = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/spliced_corpus.py"))
        .arg("score")
        .arg(set)
        .arg(hyp)
        .output()
        .unwrap();
    assert_ok(&o);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    let share = report
        .split(';')
        .find_map(|p| p.trim().strip_suffix(&format!("% <= {ms} ms")))
        .and_then(|x| x.trim().parse().ok())
        .unwrap_or_else(|| panic!("no share within {ms} ms in {report}"));
    (share, report)
}

#[test]
fn long_pauses_inside_sentences_and_untranscribed_speech_keep_the_neighbouring_boundaries() {
    // The demo with (a) 0.3-1.5 s of silence spliced between chosen words
    // inside sentences, (b) untranscribed speech spliced in instead ("um"
    // made of the voice's own AH and M, a repeated word, a word the
    // transcript leaves out); the references shifted to match.
    let dir = tempfile::tempdir().unwrap();
    let model = demo_model(dir.path());
    let mut shares = Vec::new();
    for mode in ["pauses", "fillers"] {
        let set = dir.path().join(mode);
        spliced(mode, &set);
        let hyp = dir.path().join(format!("{mode}-hyp"));
        align_folder(&set, &model, &hyp, &[]);
        let (share, report) = splice_share(&set, &hyp, 25);
        println!("{mode}: {report}");
        shares.push(share);
        // The rest of each recording keeps the demo's accuracy.
        let all = align_eval_textgrids(&hyp, &set.join("Alignments"));
        println!("{all}");
        if mode == "pauses" {
            let phone = figures(&all, "phone boundaries");
            assert!(phone.mae_ms <= 12.0 && phone.share(20.0) >= 88.0, "{all}");
        } else {
            let tg = fs::read_to_string(hyp.join("Recording_001.TextGrid")).unwrap();
            assert!(tg.contains("\"spn\""), "untranscribed speech is marked");
        }
    }
    // Measured: 97.6% next to pauses (85.2% with only the one-state `sp`
    // between words); 75.1% next to untranscribed speech (35.8% without the
    // filler).
    assert!(shares[0] >= 95.0, "pauses: {}%", shares[0]);
    assert!(shares[1] >= 65.0, "fillers: {}%", shares[1]);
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
    assert_eq!(align_summary(&err), (85, 0), "{err}");
    assert_eq!(assert_tiers_tile_the_sentences(&build), 85);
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
    let phone = figures(&report, "phone boundaries");
    // Measured 8.3 ms (90.2% within 20 ms; monophones: 8.4 ms, 91.1%).
    assert!(phone.mae_ms <= 12.0, "{report}");
}

#[test]
fn transcripts_with_too_few_words_are_flagged_with_their_reasons() {
    let Some(fx) = support::fixtures_with(
        "transcripts_with_too_few_words_are_flagged_with_their_reasons",
        &["trinity-audio", "beat2-take", "librivox-pocketsphinx"],
    ) else {
        return;
    };
    // The cases, with the demo's own model: six words over 20 s of
    // Trinity speech and over the 64 s BEAT2 take stretched one phone over
    // 9 and 38 s; the take's own 199 words fit (order ratio 0.35).
    let dir = tempfile::tempdir().unwrap();
    let model = demo_model(dir.path());
    let align =
        |wav: &Path, transcript: &Path| align_with_scores(wav, transcript, &model, dir.path());
    let cat = dir.path().join("cat.txt");
    fs::write(&cat, "the cat sat on the mat\n").unwrap();
    let take = fx.join("beat2-take/2_scott_0_1_1");
    for wav in [
        fx.join("trinity-audio/audio3_20sec.wav"),
        take.with_extension("wav"),
    ] {
        let err = align(&wav, &cat);
        assert!(
            err.contains("    mismatch: the phone") && err.contains("align.max_phone_s = 2.5"),
            "{err}"
        );
        assert!(err.contains("warning: mismatch: 1 of 1 sentences"), "{err}");
    }
    // An empty transcript: refused, saying so.
    let empty = dir.path().join("empty.txt");
    fs::write(&empty, "").unwrap();
    let o = Command::new(BIN)
        .arg("align")
        .arg(take.with_extension("wav"))
        .arg(&empty)
        .arg("-o")
        .arg(dir.path().join("empty.TextGrid"))
        .arg("--model")
        .arg(&model)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("empty.txt: no words to align"),
        "{err}"
    );
    let own = align(
        &take.with_extension("wav"),
        &take.with_extension("TextGrid"),
    );
    assert!(!own.contains("mismatch"), "{own}");
    assert_eq!(scores(&own).len(), 1, "{own}");
    // The first third of its words, as plain text: flagged too.
    let tg = gesture_formats::textgrid::parse(&fs::read(take.with_extension("TextGrid")).unwrap())
        .unwrap();
    let words: Vec<String> = tg
        .tier("words")
        .unwrap()
        .items
        .iter()
        .map(|i| i.text.trim().to_string())
        .filter(|w| !w.is_empty())
        .collect();
    let third = dir.path().join("third.txt");
    fs::write(&third, words[..words.len() / 3].join(" ")).unwrap();
    let err = align(&take.with_extension("wav"), &third);
    assert!(err.contains("    mismatch: "), "{err}");
    // 45 wrong English words at a plausible pace (the LibriVox texts'
    // first words) over the Trinity clip: they cost 3.315, under the
    // cost's cut-off, but fit no better in their order than shuffled.
    let lv = fx.join("librivox-pocketsphinx");
    let mut wrong = Vec::new();
    for u in ["0870", "0890", "0920", "0930"] {
        let t =
            fs::read_to_string(lv.join(format!("sense_and_sensibility_01_austen_64kb-{u}.txt")))
                .unwrap();
        wrong.extend(t.split_whitespace().map(str::to_string));
    }
    let wrong_txt = dir.path().join("wrong.txt");
    fs::write(&wrong_txt, wrong[..45].join(" ")).unwrap();
    let err = align(&fx.join("trinity-audio/audio3_20sec.wav"), &wrong_txt);
    assert!(
        err.contains("    mismatch: the words in a shuffled order fit the audio about as well"),
        "{err}"
    );
}
