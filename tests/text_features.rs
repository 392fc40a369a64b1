//! The `text_features` stage on the demo corpus with its exact alignments
//! imported: the current phone, frame position and quinphone context
//! recomputed from the TextGrids alone, the question bits from the data
//! file, the rows against audio_features and motion, the vectoriser's
//! one-hots, and the incremental rerun when the phrase rule changes.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use arrow_array::RecordBatch;
use arrow_array::{
    Array, BooleanArray, Float64Array, Int32Array, Int64Array, ListArray, StringArray,
};
use gesture_formats::textgrid;
use gesture_pipeline::engine::parquet_io;
use gesture_test_support as support;
use gesture_text::layout::{Group, layout};
use gesture_text::questions::QuestionSet;
use gesture_text::vector::Vectoriser;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The demo corpus with its motion generated (tests/support), and configs
/// importing its TextGrids: `c.toml` (defaults) and `c2.toml` (a 0.1 s
/// phrase pause).
struct Demo {
    dir: tempfile::TempDir,
    data: PathBuf,
}

impl Demo {
    fn new(test: &str) -> Self {
        let (dir, data) = support::demo_with_motion(Path::new(BIN));
        let model = gesture_pipeline::stages::spacy_model::spacy_model_dir(&Default::default());
        let provider = if model.join("config.cfg").is_file() {
            "spacy"
        } else {
            support::skipped(
                test,
                "no spaCy model (`make models`): embeddings provider none",
            );
            "none"
        };
        let d = Demo { dir, data };
        d.config(
            "c.toml",
            &format!("[embeddings]\nprovider = \"{provider}\"\n"),
        );
        d.config(
            "c2.toml",
            &format!(
                "[embeddings]\nprovider = \"{provider}\"\n[text_features]\nphrase_pause_s = 0.1\n"
            ),
        );
        d
    }

    fn config(&self, name: &str, extra: &str) {
        fs::write(
            self.dir.path().join(name),
            format!("[align]\nimport_textgrids = \"Alignments\"\n{extra}"),
        )
        .unwrap();
    }

    fn data(&self) -> PathBuf {
        self.data.clone()
    }

    fn build(&self) -> PathBuf {
        self.dir.path().join("build")
    }

    /// `gesture run --until STAGE` with config `cfg`; its stderr.
    fn run(&self, cfg: &str, until: &str) -> String {
        let o = Command::new(BIN)
            .args(["run", "--until", until, "--config"])
            .arg(self.dir.path().join(cfg))
            .arg("--data")
            .arg(self.data())
            .arg("--build")
            .arg(self.build())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{err}");
        err
    }

    /// Every shard of `stage`'s table `table`, by recording.
    fn table(&self, stage: &str, table: &str) -> BTreeMap<String, RecordBatch> {
        let dir = self.build().join(stage).join(table);
        let mut out = BTreeMap::new();
        for e in fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "parquet") {
                let id = p.file_stem().unwrap().to_string_lossy().to_string();
                out.insert(id, parquet_io::read(&p).unwrap());
            }
        }
        out
    }
}

fn col<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> &'a T {
    b.column_by_name(name)
        .unwrap()
        .as_any()
        .downcast_ref()
        .unwrap()
}
fn strings<'a>(b: &'a RecordBatch, name: &str) -> &'a StringArray {
    col(b, name)
}
fn ints<'a>(b: &'a RecordBatch, name: &str) -> &'a Int32Array {
    col(b, name)
}

/// (sentence_id, frame) of every row.
fn keys(b: &RecordBatch) -> Vec<(String, i32)> {
    let (s, f) = (strings(b, "sentence_id"), ints(b, "frame"));
    (0..b.num_rows())
        .map(|r| (s.value(r).to_string(), f.value(r)))
        .collect()
}

/// What the test expects of one frame, from the TextGrid alone.
#[derive(Debug, PartialEq)]
struct Expected {
    phone: String,
    position: &'static str,
    context: [String; 4],
}

/// Every frame of one sentence from the TextGrid alone: the sentence's
/// words are the words tier's intervals whose middle lies in its transcript
/// span; its phones run from the first phone of its first word to the last
/// of its last; silences inside that run are sp, everything outside it sil.
fn expected(tg: &textgrid::TextGrid, span: (f64, f64), first: i64, count: usize) -> Vec<Expected> {
    let words = &tg.tier("words").unwrap().items;
    let tier = &tg.tier("phones").unwrap().items;
    let mine: Vec<&textgrid::Interval> = words
        .iter()
        .filter(|w| {
            let mid = (w.xmin + w.xmax) / 2.0;
            !textgrid::is_silence(&w.text) && mid >= span.0 && mid <= span.1
        })
        .collect();
    let (from, to) = (mine[0].xmin, mine[mine.len() - 1].xmax);
    let spoken: Vec<usize> = (0..tier.len())
        .filter(|&i| tier[i].xmin >= from - 1e-9 && tier[i].xmax <= to + 1e-9)
        .collect();
    let (lo, hi) = (spoken[0], *spoken.last().unwrap());
    let label = |i: isize| -> String {
        if i < lo as isize || i > hi as isize {
            return "sil".into();
        }
        let t = &tier[i as usize].text;
        if textgrid::is_silence(t) {
            "sp".into()
        } else {
            t.trim_end_matches(['0', '1', '2']).to_uppercase()
        }
    };
    let holder: Vec<usize> = (0..count)
        .map(|k| {
            let t = (first + k as i64) as f64 / 20.0;
            tier.iter()
                .position(|i| t >= i.xmin - 1e-6 && t < i.xmax - 1e-6)
                .unwrap()
        })
        .collect();
    (0..count)
        .map(|k| {
            let i = holder[k] as isize;
            let run_start = (0..=k)
                .rev()
                .take_while(|&j| holder[j] == holder[k])
                .count()
                - 1;
            let run_end = (k..count).take_while(|&j| holder[j] == holder[k]).count() - 1;
            let position = match (run_start, run_end) {
                (0, _) => "B",
                (_, 0) => "E",
                _ => "M",
            };
            Expected {
                phone: label(i),
                position,
                context: [label(i - 2), label(i - 1), label(i + 1), label(i + 2)],
            }
        })
        .collect()
}

#[test]
fn text_features_match_the_textgrids_and_line_up_with_audio_and_motion() {
    let test = "text_features_match_the_textgrids_and_line_up_with_audio_and_motion";
    let d = Demo::new(test);
    d.run("c.toml", "text_features");
    d.run("c.toml", "audio_stats");
    d.run("c.toml", "embedding_stats");
    d.run("c.toml", "motion");
    let text = d.table("text_features", "text_features");
    let sentences = d.table("segment", "sentences");
    let audio = d.table("audio_features", "audio_features");
    let motion = d.table("motion", "motion");
    assert_eq!(text.len(), 7);
    let qs = QuestionSet::builtin();
    // The data file, read here on its own.
    let file: toml::Value =
        toml::from_str(&fs::read_to_string(repo().join("data/phone_questions.toml")).unwrap())
            .unwrap();
    let members: Vec<BTreeSet<String>> = file["question"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| {
            q["members"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m.as_str().unwrap().to_string())
                .collect()
        })
        .collect();
    assert_eq!(members.len(), 57);
    let mut frames = 0;
    for (id, t) in &text {
        // Rows: exactly audio_features' and motion's.
        assert_eq!(keys(t), keys(&audio[id]), "{id}: text vs audio rows");
        assert_eq!(keys(t), keys(&motion[id]), "{id}: text vs motion rows");
        let tg =
            textgrid::parse(&fs::read(d.data().join(format!("Alignments/{id}.TextGrid"))).unwrap())
                .unwrap();
        let s = &sentences[id];
        let sid = strings(s, "sentence_id");
        let start = col::<Float64Array>(s, "start_s");
        let end = col::<Float64Array>(s, "end_s");
        let fs_ = col::<Int64Array>(s, "frame_start");
        let fc = ints(s, "frame_count");
        let (tsid, phone, pos) = (
            strings(t, "sentence_id"),
            strings(t, "phone"),
            strings(t, "frame_in_phone"),
        );
        let ctx = ["prev2", "prev", "next", "next2"].map(|c| strings(t, c));
        let questions = t
            .column_by_name("questions")
            .unwrap()
            .as_any()
            .downcast_ref::<ListArray>()
            .unwrap();
        let mut row = 0;
        for r in 0..s.num_rows() {
            let want = expected(
                &tg,
                (start.value(r), end.value(r)),
                fs_.value(r),
                fc.value(r) as usize,
            );
            for (k, w) in want.iter().enumerate() {
                assert_eq!(tsid.value(row), sid.value(r));
                let got = Expected {
                    phone: phone.value(row).to_string(),
                    position: match pos.value(row) {
                        "B" => "B",
                        "M" => "M",
                        "E" => "E",
                        other => panic!("frame_in_phone {other}"),
                    },
                    context: ctx.map(|c| c.value(row).to_string()),
                };
                assert_eq!(&got, w, "{} frame {k}", sid.value(r));
                let q = questions.value(row);
                let q = q.as_any().downcast_ref::<BooleanArray>().unwrap();
                for (i, m) in members.iter().enumerate() {
                    assert_eq!(
                        q.value(i),
                        m.contains(&got.phone),
                        "{} frame {k} question {i}",
                        sid.value(r)
                    );
                }
                row += 1;
            }
        }
        assert_eq!(row, t.num_rows(), "{id}: every sentence is aligned");
        frames += row;
    }
    // The vectoriser: 415 dimensions; each one-hot group sums to 1, the
    // structure positions and the stress to 1 on speech and 0 on silence.
    let stats = |stage: &str| {
        parquet_io::read(&d.build().join(format!("{stage}/{stage}/all.parquet"))).unwrap()
    };
    let v = Vectoriser::new(
        &Group::ALL,
        qs.clone(),
        &stats("audio_stats"),
        &stats("embedding_stats"),
    )
    .unwrap();
    let dims = v.layout();
    assert_eq!(dims.len(), 415);
    let slices = |prefix: &str| -> Vec<usize> {
        dims.iter()
            .enumerate()
            .filter(|(_, d)| d.name.starts_with(prefix))
            .map(|(i, _)| i)
            .collect()
    };
    let one_hots: Vec<Vec<usize>> = [
        "phone=",
        "frame_in_phone=",
        "prev2=",
        "prev=",
        "next=",
        "next2=",
    ]
    .iter()
    .map(|p| slices(p))
    .collect();
    let positions: Vec<Vec<usize>> = gesture_text::features::POSITIONS
        .iter()
        .map(|p| slices(&format!("{p}=")))
        .chain([slices("stress=")])
        .collect();
    let mut checked = 0;
    for (id, t) in &text {
        let m = v.matrix(t, &audio[id]).unwrap();
        let words = ints(t, "syllable");
        for (r, x) in m.chunks_exact(415).enumerate() {
            for g in &one_hots {
                let s: f32 = g.iter().map(|&i| x[i]).sum();
                assert_eq!(s, 1.0, "{id} row {r}: {}", dims[g[0]].name);
            }
            let speech = !words.is_null(r);
            for g in &positions {
                let s: f32 = g.iter().map(|&i| x[i]).sum();
                assert_eq!(
                    s,
                    if speech { 1.0 } else { 0.0 },
                    "{id} row {r}: {}",
                    dims[g[0]].name
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, frames);
    assert!(frames > 5000, "{frames}");
}

#[test]
fn changing_the_phrase_pause_reruns_text_features_only() {
    let d = Demo::new("changing_the_phrase_pause_reruns_text_features_only");
    let first = d.run("c.toml", "text_features");
    d.run("c.toml", "embedding_stats");
    let again = d.run("c.toml", "text_features");
    assert!(again.contains("Nothing to do"), "{again}");
    let phrases = |err: &str| {
        err.lines()
            .find(|l| l.starts_with("[text_features]") && l.contains("phrases"))
            .unwrap()
            .to_string()
    };
    let changed = d.run("c2.toml", "embedding_stats");
    let changed = format!("{changed}{}", d.run("c2.toml", "text_features"));
    assert!(changed.contains("[text_features] 7 to run"), "{changed}");
    for stage in [
        "ingest",
        "segment",
        "lexicon",
        "align_model",
        "align",
        "embedder",
        "word_embeddings",
        "embedding_stats",
    ] {
        assert!(
            changed.contains(&format!("[{stage}] up to date")),
            "{stage} reran:\n{changed}"
        );
    }
    // The demo's pauses inside sentences last 50-145 ms: a 0.1 s rule
    // splits phrases the 0.15 s default does not.
    assert_ne!(phrases(&first), phrases(&changed), "{changed}");
}

#[test]
fn the_layout_is_printed_with_every_dimension_named() {
    let o = Command::new(BIN)
        .args(["inspect", "text_features", "--layout"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(out.lines().count(), 1 + 415 + 1);
    assert!(out.contains("415 dimensions: 385 text + 30 audio"), "{out}");
    assert!(out.contains("101\tcontext\tprev2=AA"), "{out}");
    let want = layout(&Group::ALL, &QuestionSet::builtin(), 96, 26);
    for (i, (line, d)) in out.lines().skip(1).zip(&want).enumerate() {
        assert_eq!(line, format!("{i}\t{}\t{}", d.group.name(), d.name));
    }
    // An ablation config drops its groups from the layout.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("a.toml");
    fs::write(&cfg, "[model]\ninputs = [\"audio\"]\n").unwrap();
    let o = Command::new(BIN)
        .args(["inspect", "text_features", "--layout", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("30 dimensions: 0 text + 30 audio"), "{out}");
}
