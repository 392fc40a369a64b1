//! Word embeddings: the native spaCy tok2vec against spaCy itself, and the
//! `embedder` / `word_embeddings` stages with each provider.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use arrow_array::{Array, BooleanArray, Float32Array, ListArray, StringArray};
use gesture_embed::WIDTH;
use gesture_pipeline::engine::inputs::read_shard;
use gesture_pipeline::stages::spacy_model::{load_spacy, spacy_model_dir};
use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The model `make models` unpacks, or None after a SKIPPED line (under
/// CI=true its absence fails: `make test` fetches it).
fn spacy_model(test: &str) -> Option<PathBuf> {
    let dir = spacy_model_dir(&Default::default());
    if dir.join("config.cfg").is_file() {
        return Some(dir);
    }
    support::skipped(
        test,
        &format!("no spaCy model at {} (run `make models`)", dir.display()),
    );
    None
}

fn gesture(args: &[&str]) -> std::process::Output {
    let o = Command::new(BIN).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "gesture {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Every row of a table folder's shards, by column.
fn shards(dir: &Path) -> Vec<arrow_array::RecordBatch> {
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    files.iter().map(|p| read_shard(p).unwrap()).collect()
}

fn strings(b: &arrow_array::RecordBatch, col: &str) -> Vec<String> {
    let a = b.column_by_name(col).unwrap();
    let a = a.as_any().downcast_ref::<StringArray>().unwrap();
    (0..a.len()).map(|i| a.value(i).to_string()).collect()
}

/// `gesture run --until stage` on a corpus; returns its log.
fn run_until(data: &Path, build: &Path, stage: &str) -> String {
    let o = gesture(&[
        "run",
        "--data",
        data.to_str().unwrap(),
        "--build",
        build.to_str().unwrap(),
        "--until",
        stage,
    ]);
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// The sentence texts `gesture run --until segment` makes of a corpus.
fn corpus_sentences(data: &Path, build: &Path) -> Vec<String> {
    run_until(data, build, "segment");
    shards(&build.join("segment/sentences"))
        .iter()
        .flat_map(|b| strings(b, "text"))
        .collect()
}

/// Texts that exercise every rule of the tokenizer and the attributes.
const HARD_CASES: &[&str] = &[
    "I don't know; we can't, won't and shouldn't've, y'all ain't gonna wanna.",
    "It's John's car, the kids' toys and James' hat; 'tis Ma'am's o'clock.",
    "A well-known state-of-the-art co-operative e-mail, re-enter -- and - or.",
    "In 1999, 3,000,000 people (12.5%) aged 18-25 paid 1/2 of 2nd-rate 10km/h 5kg 3x4 9am 4:30pm.",
    "It costs $5.99, €20, £3.50, ¥1000, US$40 or 5$ -- no, $ 5!",
    "Visit https://www.example.com/path?q=1&r=2 or www.spacy.io, mail john.doe@example.org.",
    "\"Hello,\" she said, 'goodbye' -- “curly” ‘quotes’, «guillemets» and ``tex''.",
    "The U.S. and the U.K. met at 5 p.m. on Jan. 3rd: Mr. and Mrs. Smith, Dr. Who et al., e.g. i.e. etc.",
    "Wait... what?! No way…… Really?!? Yes.",
    "STOP SHOUTING, I SAID DON'T DO IT! OK?",
    "Café naïve façade Zürich São Paulo Øresund Straße Ελληνικά русский 日本語 العربية.",
    "Tabs\tand  double  spaces\nnew lines, trailing space ",
    "(Parenthesised) [bracketed] {braced} <angled> :) :-( ;) <3 C++ C# a/b and/or 😀 #tag @user",
    "Um, uh, I-I mean... like, you know?",
    " leading space and 'quoted' words'",
    "",
    "ALL CAPS SENTENCE WITH NUMBERS 123 AND U.S.A. AND A.M.",
];

/// Tokens the spaCy comparison covers with the fixtures (the README's count).
const README_TOKENS: usize = 1548;

#[test]
fn the_native_tok2vec_matches_spacy_on_every_sentence_and_the_hard_cases() {
    let test = "the_native_tok2vec_matches_spacy_on_every_sentence_and_the_hard_cases";
    let Some(model) = spacy_model(test) else {
        return;
    };
    let Some(python) = support::python_with(test, &["spacy"]) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let mut texts: Vec<String> = HARD_CASES.iter().map(|s| s.to_string()).collect();
    let mut counts = Vec::new();
    for name in ["demo", "unseen"] {
        let s = corpus_sentences(&repo().join("data").join(name), &tmp.path().join(name));
        counts.push((name.to_string(), s.len()));
        texts.extend(s);
    }
    if let Some(fx) = support::fixtures(test) {
        let corpus = tmp.path().join("fixture-corpus");
        let o = Command::new(repo().join("tests/fixture_corpus.sh"))
            .arg(&fx)
            .arg(&corpus)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = corpus_sentences(&corpus, &tmp.path().join("fixtures"));
        counts.push(("fixtures".into(), s.len()));
        texts.extend(s);
    }
    for (name, n) in &counts {
        assert!(*n > 0, "no sentences from {name}");
    }
    let mut child = Command::new(&python)
        .arg(repo().join("tests/spacy_tensor.py"))
        .arg(&model)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    serde_json::to_writer(child.stdin.take().unwrap(), &texts).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "spaCy failed");
    let reference: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let ours = load_spacy(&model).unwrap();
    // All the texts in one call, as the stage batches a recording's
    // sentences: each doc must come out as it does alone.
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    let batched = ours.embed_batch(&refs);
    let (mut worst, mut tokens) = (0.0f64, 0usize);
    for ((text, want), doc) in texts.iter().zip(&reference).zip(&batched) {
        let alone = ours.embed(text);
        assert_eq!(alone.tokens, doc.tokens);
        let apart = alone
            .tensor
            .iter()
            .zip(&doc.tensor)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            apart <= 1e-5,
            "{text:?} alone and in a batch differ by {apart}"
        );
        let want_tokens = want["tokens"].as_array().unwrap();
        let got: Vec<(String, usize, bool, String)> = doc
            .tokens
            .iter()
            .map(|t| {
                (
                    t.text(text).to_string(),
                    t.char_start(text),
                    t.whitespace,
                    ours.norm(text, t),
                )
            })
            .collect();
        let expected: Vec<(String, usize, bool, String)> = want_tokens
            .iter()
            .map(|t| {
                (
                    t["text"].as_str().unwrap().to_string(),
                    t["idx"].as_u64().unwrap() as usize,
                    t["ws"].as_bool().unwrap(),
                    t["norm"].as_str().unwrap().to_string(),
                )
            })
            .collect();
        assert_eq!(got, expected, "tokens of {text:?}");
        // spaCy's tensor must be there, one row of WIDTH per token (an
        // empty `doc.tensor` would otherwise compare nothing).
        let rows = want["tensor"].as_array().unwrap();
        assert_eq!(rows.len(), got.len(), "spaCy's tensor rows for {text:?}");
        for (i, row) in rows.iter().enumerate() {
            let row = row.as_array().unwrap();
            assert_eq!(row.len(), WIDTH, "spaCy's tensor width for {text:?}");
            for (j, v) in row.iter().enumerate() {
                let d = (f64::from(doc.tensor[i * WIDTH + j]) - v.as_f64().unwrap()).abs();
                worst = worst.max(d);
            }
        }
        tokens += got.len();
    }
    eprintln!(
        "tok2vec vs spaCy: {} texts ({counts:?} + {} hard cases), {tokens} tokens, worst |difference| {worst:.2e}",
        texts.len(),
        HARD_CASES.len()
    );
    // The README's figure: 2.6e-6 over 1,548 tokens (the corpora and the
    // fixtures' transcripts); asserted at 1e-5.
    assert!(worst <= 1e-5, "worst difference {worst:e}");
    if counts.iter().any(|(name, _)| name == "fixtures") {
        assert_eq!(tokens, README_TOKENS, "tokens compared");
    }
}

/// A corpus of the demo's first three recordings, with `settings` as its
/// corpus.toml.
fn small_corpus(dir: &Path, settings: &str) -> PathBuf {
    let data = dir.join("corpus");
    let demo = repo().join("data/demo");
    for sub in ["Audio", "Transcripts"] {
        fs::create_dir_all(data.join(sub)).unwrap();
    }
    for i in 1..=3 {
        let id = format!("Recording_{i:03}");
        fs::copy(
            demo.join(format!("Audio/{id}.wav")),
            data.join(format!("Audio/{id}.wav")),
        )
        .unwrap();
        fs::copy(
            demo.join(format!("Transcripts/{id}.json")),
            data.join(format!("Transcripts/{id}.json")),
        )
        .unwrap();
    }
    fs::write(data.join("corpus.toml"), settings).unwrap();
    data
}

fn run_embeddings(data: &Path, build: &Path) -> String {
    run_until(data, build, "word_embeddings")
}

struct Rows {
    words: Vec<String>,
    known: Vec<bool>,
    vectors: Vec<Vec<f32>>,
}

fn word_rows(build: &Path) -> Rows {
    let mut r = Rows {
        words: Vec::new(),
        known: Vec::new(),
        vectors: Vec::new(),
    };
    for b in shards(&build.join("word_embeddings/word_embeddings")) {
        r.words.extend(strings(&b, "word"));
        let k = b.column_by_name("known").unwrap();
        let k = k.as_any().downcast_ref::<BooleanArray>().unwrap();
        r.known.extend((0..k.len()).map(|i| k.value(i)));
        let v = b.column_by_name("vector").unwrap();
        let v = v.as_any().downcast_ref::<ListArray>().unwrap();
        for i in 0..v.len() {
            let row = v.value(i);
            let row = row.as_any().downcast_ref::<Float32Array>().unwrap();
            r.vectors.push(row.values().to_vec());
        }
    }
    r
}

#[test]
fn the_static_provider_reduces_a_vectors_file_by_pca_on_the_train_words() {
    let tmp = tempfile::tempdir().unwrap();
    // Recording_001 is the dev split (the default rules): its words are
    // embedded, but only the train recordings' words shape the PCA.
    let data = small_corpus(tmp.path(), "");
    let sentences = corpus_sentences(&data, &tmp.path().join("probe"));
    let mut vocab: Vec<String> = sentences
        .iter()
        .flat_map(|s| {
            s.split(' ')
                .map(|w| gesture_embed::static_vectors::key(w).to_lowercase())
        })
        .filter(|w| !w.is_empty())
        .collect();
    vocab.sort();
    vocab.dedup();
    // Leave every fifth word out of the file: those must come back as zeros.
    let missing: Vec<&String> = vocab.iter().step_by(5).collect();
    let dim = 120;
    let mut file = format!("{} {dim}\n", vocab.len() - missing.len());
    for (n, w) in vocab.iter().enumerate() {
        if missing.contains(&w) {
            continue;
        }
        let v: Vec<String> = (0..dim)
            .map(|j| {
                format!(
                    "{:.5}",
                    ((n * 31 + j * 17) as f64 * 0.37).sin() * (1.0 + j as f64 / 40.0)
                )
            })
            .collect();
        file.push_str(&format!("{w} {}\n", v.join(" ")));
    }
    let vectors = tmp.path().join("vectors.txt");
    fs::write(&vectors, file).unwrap();
    let settings = format!(
        "[embeddings]\nprovider = \"static\"\nstatic_vectors = \"{}\"\n",
        vectors.display()
    );
    fs::write(data.join("corpus.toml"), &settings).unwrap();
    let build = tmp.path().join("build");
    let log = run_embeddings(&data, &build);
    let info: serde_json::Value =
        serde_json::from_slice(&fs::read(build.join("embedder/embedder/embedder.json")).unwrap())
            .unwrap();
    assert_eq!(info["provider"], "static");
    assert_eq!(info["source_dim"], dim);
    assert_eq!(info["components"], 96, "{info}");
    let explained = info["explained_variance"].as_f64().unwrap();
    assert!(
        explained > 0.0 && explained <= 1.0 + 1e-9,
        "96 of {dim} components keep a share of the variance: {explained}"
    );
    let rows = word_rows(&build);
    let unknown = rows.known.iter().filter(|k| !**k).count();
    assert!(unknown > 0, "every fifth word has no vector");
    assert!(
        log.contains(&format!("{unknown} without a vector")),
        "the summary counts the unknown words: {log}"
    );
    for ((w, k), v) in rows.words.iter().zip(&rows.known).zip(&rows.vectors) {
        assert_eq!(v.len(), WIDTH);
        let key = gesture_embed::static_vectors::key(w).to_lowercase();
        if missing.contains(&&key) {
            assert!(!k && v.iter().all(|x| *x == 0.0), "{w} is not in the file");
        } else if !key.is_empty() {
            assert!(*k && v.iter().any(|x| *x != 0.0), "{w} is in the file");
        }
    }
}

#[test]
fn the_stage_reruns_when_the_provider_changes_and_only_then() {
    let test = "the_stage_reruns_when_the_provider_changes_and_only_then";
    let tmp = tempfile::tempdir().unwrap();
    let data = small_corpus(tmp.path(), "[embeddings]\nprovider = \"none\"\n");
    let build = tmp.path().join("build");
    let log = run_embeddings(&data, &build);
    assert!(log.contains("[word_embeddings] ran"), "{log}");
    let none = word_rows(&build);
    assert!(!none.words.is_empty());
    assert!(
        none.vectors
            .iter()
            .all(|v| v.len() == WIDTH && v.iter().all(|x| *x == 0.0))
    );
    let again = run_embeddings(&data, &build);
    assert!(
        again.contains("Nothing to do"),
        "a rerun is a no-op: {again}"
    );
    let Some(_) = spacy_model(test) else { return };
    fs::write(
        data.join("corpus.toml"),
        "[embeddings]\nprovider = \"spacy\"\n",
    )
    .unwrap();
    let log = run_embeddings(&data, &build);
    assert!(
        log.contains("[embedder] ran") && log.contains("[word_embeddings] ran"),
        "{log}"
    );
    let spacy = word_rows(&build);
    assert_eq!(spacy.words, none.words);
    assert!(spacy.vectors.iter().all(|v| v.iter().any(|x| *x != 0.0)));
    assert!(run_embeddings(&data, &build).contains("Nothing to do"));
}

#[test]
fn a_missing_spacy_model_is_named_with_the_command_that_fetches_it() {
    let tmp = tempfile::tempdir().unwrap();
    let data = small_corpus(
        tmp.path(),
        &format!(
            "[embeddings]\nspacy_model = \"{}\"\n",
            tmp.path().join("nowhere").display()
        ),
    );
    let o = Command::new(BIN)
        .args(["run", "--until", "word_embeddings", "--data"])
        .arg(&data)
        .arg("--build")
        .arg(tmp.path().join("build"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("make models") && err.contains("nowhere"),
        "{err}"
    );
}
