//! End-to-end tests of the `gesture` binary on small GENEA-layout corpora
//! built from generated files and, when present, the shared fixtures.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

/// A corpus in the GENEA 2020 layout inside a temporary folder, with a
/// build folder beside it.
struct Corpus {
    dir: tempfile::TempDir,
    /// Generated recordings (always there).
    generated: Vec<String>,
    /// Recordings made from fixture files (when the fixtures are present).
    from_fixtures: Vec<String>,
}

impl Corpus {
    fn new(test: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("corpus");
        for sub in ["Audio", "Motion", "Transcripts"] {
            fs::create_dir_all(data.join(sub)).unwrap();
        }
        // The demo corpus's speech and transcripts (copies: tests edit them),
        // so that every stage, the aligner included, does its real work;
        // generated motion of the audio's length.
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo");
        let mut generated = Vec::new();
        for i in 1..=4 {
            let id = format!("Recording_{i:03}");
            let wav = data.join(format!("Audio/{id}.wav"));
            fs::copy(demo.join(format!("Audio/{id}.wav")), &wav).unwrap();
            fs::copy(
                demo.join(format!("Transcripts/{id}.json")),
                data.join(format!("Transcripts/{id}.json")),
            )
            .unwrap();
            let r = hound::WavReader::open(&wav).unwrap();
            let seconds = f64::from(r.duration()) / f64::from(r.spec().sample_rate);
            let frames = (seconds * 60.0).round() as usize;
            fs::write(
                data.join(format!("Motion/{id}.bvh")),
                support::bvh_text(frames, 60.0),
            )
            .unwrap();
            generated.push(id);
        }
        // A short DAE schedule (2 + 2 pretraining, 3 fine-tuning epochs) and
        // a small gesture model (3 epochs on every 4th frame's window):
        // the tests check the machinery; `make demo` trains the paper's.
        // Without the spaCy model (`make models`), the word embeddings are
        // zeros here; tests/embed.rs checks the model itself.
        let model = gesture_pipeline::stages::spacy_model::spacy_model_dir(&Default::default());
        let provider = if model.join("config.cfg").is_file() {
            "spacy"
        } else {
            support::skipped(
                test,
                &format!(
                    "no spaCy model at {} (`make models`): embeddings provider none",
                    model.display()
                ),
            );
            "none"
        };
        fs::write(
            data.join("corpus.toml"),
            format!(
                "[dae]\npretrain_epochs = 2\nfinetune_epochs = 3\n\
                 [model]\nwindow = 9\ndense = 32\nhidden = 16\ncontext = 16\nepochs = 3\nstride = 4\n\
                 ablations = [\"audio_only\", \"text_only\", \"no_embedding\"]\nsamples = 2\n\
                 [ridge]\ntrain = true\n\
                 [flow]\ntrain = true\nwindow = 16\noverlap = 4\nhop = 8\nhidden = 16\nblocks = 2\n\
                 epochs = 3\nsteps = 4\n\
                 [evaluate.fgd]\nwindow = 30\nepochs = 3\n\
                 [embeddings]\nprovider = \"{provider}\"\n"
            ),
        )
        .unwrap();
        let mut from_fixtures = Vec::new();
        let sets = ["zeggs-067", "trinity-gesticulator", "trinity-audio"];
        if let Some(fx) = support::fixtures_with(test, &sets) {
            // Real mocap with its real speech (no transcript: audio + motion only).
            let zeggs = fx.join("zeggs-067");
            fs::copy(
                zeggs.join("067_Speech_2_x_1_0.wav"),
                data.join("Audio/Recording_005.wav"),
            )
            .unwrap();
            fs::copy(
                zeggs.join("067_Speech_2_x_1_0.bvh"),
                data.join("Motion/Recording_005.bvh"),
            )
            .unwrap();
            from_fixtures.push("Recording_005".to_string());
            // The Trinity skeleton and a real Google STT transcript, with real 44.1 kHz stereo speech.
            let tri = fx.join("trinity-gesticulator");
            let audio = fx.join("trinity-audio/audio3_20sec.wav");
            fs::copy(&audio, data.join("Audio/Recording_006.wav")).unwrap();
            fs::copy(
                tri.join("gesticulator_jeremy_howard_20fps.bvh"),
                data.join("Motion/Recording_006.bvh"),
            )
            .unwrap();
            fs::copy(
                tri.join("jeremy_howard.json"),
                data.join("Transcripts/Recording_006.json"),
            )
            .unwrap();
            from_fixtures.push("Recording_006".to_string());
        }
        Corpus {
            dir,
            generated,
            from_fixtures,
        }
    }

    fn data(&self) -> PathBuf {
        self.dir.path().join("corpus")
    }

    fn build(&self) -> PathBuf {
        self.dir.path().join("build")
    }

    fn recordings(&self) -> usize {
        self.generated.len() + self.from_fixtures.len()
    }

    fn gesture(&self, args: &[&str]) -> Output {
        self.gesture_in(&self.build(), args, &[])
    }

    fn gesture_in(&self, build: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
        let mut c = Command::new(BIN);
        c.args(args);
        if matches!(args.first(), Some(&"run") | Some(&"status")) {
            c.arg("--data").arg(self.data()).arg("--build").arg(build);
        }
        c.env_remove("GESTURE_CRASH_AT");
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().unwrap()
    }

    fn run(&self, extra: &[&str]) -> Output {
        let mut args = vec!["run", "--until", "segment"];
        args.extend_from_slice(extra);
        self.gesture(&args)
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        stdout(o),
        stderr(o)
    );
}

/// Every file of a build folder (but the lock and the hash cache), by relative path.
fn snapshot(build: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            // Wall-clock timings are the one non-deterministic file.
            if rel == ".lock" || rel.starts_with(".cache") || rel.ends_with("_timings.json") {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(build, build, &mut out);
    out
}

fn assert_same_files(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    let ka: Vec<_> = a.keys().collect();
    let kb: Vec<_> = b.keys().collect();
    assert_eq!(ka, kb, "{what}: different file sets");
    for (k, v) in a {
        assert!(v == &b[k], "{what}: {k} differs");
    }
}

fn mtimes(build: &Path) -> BTreeMap<String, std::time::SystemTime> {
    snapshot(build)
        .keys()
        .map(|k| {
            (
                k.clone(),
                fs::metadata(build.join(k)).unwrap().modified().unwrap(),
            )
        })
        .collect()
}

fn manifest(build: &Path, stage: &str, table: &str) -> serde_json::Value {
    let p = build.join(stage).join(table).join("_manifest.json");
    serde_json::from_slice(&fs::read(p).unwrap()).unwrap()
}

fn rows(build: &Path, stage: &str, table: &str) -> u64 {
    let m = manifest(build, stage, table);
    m["shards"]
        .as_object()
        .unwrap()
        .values()
        .map(|s| s["rows"].as_u64().unwrap())
        .sum()
}

/// The failures table of a stage, as rows of column -> value ("" for null).
fn read_failures(build: &Path, stage: &str) -> Vec<BTreeMap<String, String>> {
    use arrow_array::{Array, StringArray};
    let b = gesture_pipeline::engine::parquet_io::read(
        &build.join(stage).join("_failures/failures.parquet"),
    )
    .unwrap();
    (0..b.num_rows())
        .map(|r| {
            b.schema()
                .fields()
                .iter()
                .zip(b.columns())
                .map(|(f, c)| {
                    let c = c.as_any().downcast_ref::<StringArray>().unwrap();
                    (
                        f.name().clone(),
                        if c.is_null(r) {
                            String::new()
                        } else {
                            c.value(r).to_string()
                        },
                    )
                })
                .collect()
        })
        .collect()
}

#[test]
fn builds_recordings_and_sentences_then_a_second_run_does_nothing() {
    let c = Corpus::new("builds_recordings_and_sentences_then_a_second_run_does_nothing");
    let o = c.run(&[]);
    assert_ok(&o);
    let n = c.recordings();
    assert_eq!(rows(&c.build(), "ingest", "recordings"), n as u64);
    let sentences = rows(&c.build(), "segment", "sentences");
    assert!(sentences >= 4 * 3, "{sentences} sentences");
    for id in c.generated.iter().chain(&c.from_fixtures) {
        assert!(
            c.build()
                .join(format!("ingest/recordings/{id}.parquet"))
                .is_file(),
            "{id}"
        );
        assert!(
            c.build()
                .join(format!("segment/sentences/{id}.parquet"))
                .is_file(),
            "{id}"
        );
    }
    let err = stderr(&o);
    assert!(err.contains(&format!("[ingest] {n} to run")), "{err}");
    assert!(err.contains("sentences, mean duration"), "{err}");

    let before = mtimes(&c.build());
    let o = c.run(&[]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(err.contains("Nothing to do"), "{err}");
    assert!(
        err.contains("[ingest] up to date") && err.contains("[segment] up to date"),
        "{err}"
    );
    assert_eq!(
        before,
        mtimes(&c.build()),
        "a run with nothing to do rewrote files"
    );
}

#[test]
fn editing_one_transcript_reruns_only_that_recording() {
    let c = Corpus::new("editing_one_transcript_reruns_only_that_recording");
    assert_ok(&c.run(&[]));
    let before = snapshot(&c.build());
    let t = c.data().join("Transcripts/Recording_002.json");
    let text = fs::read_to_string(&t)
        .unwrap()
        .replacen("\"the", "\"The", 1);
    fs::write(&t, text).unwrap();

    let st = stdout(&c.gesture(&["status"]));
    assert!(
        st.contains("Recording_002: transcript Transcripts/Recording_002.json changed"),
        "{st}"
    );
    assert!(
        st.contains("upstream stage ingest is not up to date"),
        "{st}"
    );

    let o = c.run(&[]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(err.contains("[ingest] 1 to run"), "{err}");
    assert!(err.contains("[segment] 1 to run"), "{err}");
    let after = snapshot(&c.build());
    for (k, v) in &before {
        let changed = after.get(k) != Some(v);
        let expected = k.contains("Recording_002") || k.ends_with("_manifest.json");
        assert_eq!(changed, expected, "{k}: changed={changed}");
    }
    let st = stdout(&c.gesture(&["status"]));
    assert!(
        st.starts_with("ingest        up to date") && st.contains("\nsegment       up to date"),
        "{st}"
    );
}

#[test]
fn the_full_run_makes_motion_frames_for_every_timed_sentence_and_train_statistics() {
    let c = Corpus::new(
        "the_full_run_makes_motion_frames_for_every_timed_sentence_and_train_statistics",
    );
    let o = c.gesture(&["run"]);
    assert_ok(&o);
    let b = c.build();
    // Every generated recording has motion covering its sentences: one motion row per sentence frame.
    for id in &c.generated {
        let s = gesture_pipeline::engine::parquet_io::read(
            &b.join(format!("segment/sentences/{id}.parquet")),
        )
        .unwrap();
        let counts = s
            .column_by_name("frame_count")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::Int32Array>()
            .unwrap()
            .clone();
        let want: i64 = counts.values().iter().map(|&n| i64::from(n)).sum();
        let m = gesture_pipeline::engine::parquet_io::read(
            &b.join(format!("motion/motion/{id}.parquet")),
        )
        .unwrap();
        assert_eq!(m.num_rows() as i64, want, "{id}");
        let (e, width) = gesture_stages::tables::motion_table::expmap_rows(&m).unwrap();
        assert_eq!(width, 45, "{id}");
        assert!(
            e.iter()
                .all(|x| x.is_finite() && x.abs() < 2.0 * std::f64::consts::PI),
            "{id}"
        );
    }
    let stats = gesture_pipeline::engine::parquet_io::read(
        &b.join("motion_stats/motion_stats/all.parquet"),
    )
    .unwrap();
    assert_eq!(stats.num_rows(), 45);
    let info = gesture_pipeline::engine::parquet_io::file_info(
        &b.join("motion/motion/Recording_002.parquet"),
    )
    .unwrap();
    let joints = info
        .key_values
        .iter()
        .find(|(k, _)| k == "gesture.joints")
        .map(|(_, v)| v.clone());
    assert_eq!(
        joints.as_deref(),
        Some(gesture_motion::motion::PAPER_JOINTS.join(",").as_str())
    );
    let err = stderr(&o);
    assert!(
        err.contains("[motion_stats] normalisation statistics over"),
        "{err}"
    );
    // The speech is real enough that the aligner aligns every sentence of it.
    let sentences: u64 = c
        .generated
        .iter()
        .map(|id| {
            let m = manifest(&b, "segment", "sentences");
            m["shards"][id]["rows"].as_u64().unwrap()
        })
        .sum();
    let m = manifest(&b, "align", "alignments");
    let aligned: f64 = c
        .generated
        .iter()
        .map(|id| m["shards"][id]["stats"]["sentences"].as_f64().unwrap())
        .sum();
    assert!(sentences >= 40, "{sentences} sentences");
    assert_eq!(aligned as u64, sentences, "{err}");
    // The DAE encodes every motion frame (40-D codes, finite reconstruction errors)...
    for id in &c.generated {
        let codes = gesture_pipeline::engine::parquet_io::read(
            &b.join(format!("dae_codes/dae_codes/{id}.parquet")),
        )
        .unwrap();
        let motion = gesture_pipeline::engine::parquet_io::read(
            &b.join(format!("motion/motion/{id}.parquet")),
        )
        .unwrap();
        assert_eq!(codes.num_rows(), motion.num_rows(), "{id}");
        let (code, width) = gesture_core::columns::float_list(&codes, "code", "code").unwrap();
        assert_eq!(width, 40);
        assert!(code.iter().all(|v| v.abs() <= 1.0), "{id}: tanh codes");
        let e = codes
            .column_by_name("recon_error")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::Float32Array>()
            .unwrap()
            .clone();
        assert!(
            e.values().iter().all(|v| v.is_finite() && *v >= 0.0),
            "{id}"
        );
    }
    assert!(err.contains("[dae_model] DAE trained on"), "{err}");
    // ...`dae-eval` scores a split...
    let o = Command::new(BIN)
        .args(["dae-eval", "--json", "--build"])
        .arg(&b)
        .output()
        .unwrap();
    assert_ok(&o);
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(report["recordings"], serde_json::json!(["Recording_001"]));
    let r2 = report["r2"].as_f64().unwrap();
    assert!(r2 > 0.0 && r2 <= 1.0, "{report}");
    assert_eq!(report["joint_error_rad"].as_array().unwrap().len(), 15);
    // ...and features2bvh decodes a codes file back to motion on the skeleton.
    let out = c.dir.path().join("decoded.bvh");
    let skeleton = c.data().join("Motion/Recording_002.bvh");
    let sentence = "Recording_002_s0001";
    let render = |dae: &[&Path]| {
        Command::new(BIN)
            .arg("features2bvh")
            .arg(b.join("dae_codes/dae_codes/Recording_002.parquet"))
            .args(dae.iter().flat_map(|d| [Path::new("--dae"), d]))
            .arg("--skeleton")
            .arg(&skeleton)
            .args(["--sentence", sentence, "-o"])
            .arg(&out)
            .output()
            .unwrap()
    };
    assert_ok(&render(&[&b.join("dae_model/dae")]));
    let decoded = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
    let frames = |t: &arrow_array::RecordBatch| {
        let ids = t
            .column_by_name("sentence_id")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::StringArray>()
            .unwrap()
            .clone();
        ids.iter().filter(|s| *s == Some(sentence)).count()
    };
    let m =
        gesture_pipeline::engine::parquet_io::read(&b.join("motion/motion/Recording_002.parquet"))
            .unwrap();
    // 20 fps codes rendered at the skeleton's 60 fps.
    let want = frames(&m) * 3;
    assert!(
        decoded.num_frames().abs_diff(want) <= 3,
        "{} vs {want}",
        decoded.num_frames()
    );
    // Codes without --dae are not a motion table: a clear error.
    let o = render(&[]);
    assert!(
        !o.status.success() && stderr(&o).contains("expmap"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bvh2features_and_features2bvh_round_trip_a_file() {
    let c = Corpus::new("bvh2features_and_features2bvh_round_trip_a_file");
    let bvh = c.data().join("Motion/Recording_001.bvh");
    let pq = c.dir.path().join("r1.parquet");
    let out = c.dir.path().join("r1.bvh");
    assert_ok(&c.gesture(&[
        "bvh2features",
        bvh.to_str().unwrap(),
        "-o",
        pq.to_str().unwrap(),
        "--fps",
        "source",
    ]));
    let o = c.gesture(&[
        "features2bvh",
        pq.to_str().unwrap(),
        "--skeleton",
        bvh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let a = gesture_formats::bvh::parse(&fs::read_to_string(&bvh).unwrap()).unwrap();
    let b = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(a.num_frames(), b.num_frames());
    assert_eq!(a.joints, b.joints);
    for f in 0..a.num_frames() {
        for j in 1..a.joints.len() {
            let (qa, qb) = (
                gesture_motion::geometry::fk::local_rotation(&a.joints[j], a.frame(f)),
                gesture_motion::geometry::fk::local_rotation(&b.joints[j], b.frame(f)),
            );
            assert!(
                gesture_motion::geometry::rotation::angle_between(qa, qb) < 1e-4,
                "frame {f} joint {j}"
            );
        }
    }
    // 20 fps features, smoothed, back at 60 fps; and the errors name what is wrong.
    assert_ok(&c.gesture(&[
        "bvh2features",
        bvh.to_str().unwrap(),
        "-o",
        pq.to_str().unwrap(),
    ]));
    assert_ok(&c.gesture(&[
        "features2bvh",
        pq.to_str().unwrap(),
        "--skeleton",
        bvh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--smooth",
        "9,3",
    ]));
    let b = gesture_formats::bvh::parse(&fs::read_to_string(&out).unwrap()).unwrap();
    assert!(
        (b.fps() - 60.0).abs() < 1e-3 && b.num_frames() + 3 >= a.num_frames(),
        "{} frames",
        b.num_frames()
    );
    let o = c.gesture(&[
        "features2bvh",
        pq.to_str().unwrap(),
        "--skeleton",
        bvh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--smooth",
        "8,3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("window must be odd"), "{}", stderr(&o));
    let o = c.gesture(&[
        "bvh2features",
        bvh.to_str().unwrap(),
        "-o",
        pq.to_str().unwrap(),
        "--joints",
        "Spine,Tail",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("joint 'Tail' is not in the skeleton; its joints are: Hips, Spine"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_recording_that_disappears_loses_its_shards_downstream() {
    let c = Corpus::new("a_recording_that_disappears_loses_its_shards_downstream");
    assert_ok(&c.run(&[]));
    fs::remove_file(c.data().join("Audio/Recording_003.wav")).unwrap();
    let st = stdout(&c.gesture(&["status"]));
    assert!(st.contains("Recording_003: inputs gone"), "{st}");
    let o = c.run(&[]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("[ingest] up to date") && err.contains("1 removed"),
        "{err}"
    );
    // Its motion and transcript are now files without audio: reported, not dropped silently.
    assert!(
        err.contains(
            "warning Recording_003: Motion/Recording_003.bvh: motion file has no audio file"
        ),
        "{err}"
    );
    for t in ["ingest/recordings", "segment/sentences"] {
        assert!(
            !c.build()
                .join(format!("{t}/Recording_003.parquet"))
                .exists(),
            "{t}"
        );
        assert!(
            manifest(
                &c.build(),
                t.split('/').next().unwrap(),
                t.split('/').nth(1).unwrap()
            )["shards"]
                .get("Recording_003")
                .is_none()
        );
    }
    assert_eq!(
        rows(&c.build(), "ingest", "recordings"),
        c.recordings() as u64 - 1
    );
}

#[test]
fn a_changed_segment_param_reruns_segment_only() {
    let c = Corpus::new("a_changed_segment_param_reruns_segment_only");
    assert_ok(&c.run(&[]));
    let before = snapshot(&c.build());
    let cfg = c.dir.path().join("custom.toml");
    fs::write(&cfg, "[segment]\nfps = 25.0\n").unwrap();
    let cfg = cfg.to_str().unwrap();

    let st = stdout(&c.gesture(&["status", "--config", cfg]));
    assert!(
        st.contains("params changed: segment.fps 20.0 -> 25.0"),
        "{st}"
    );
    assert!(st.lines().next().unwrap().contains("up to date"), "{st}");

    let o = c.run(&["--config", cfg]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(err.contains("[ingest] up to date"), "{err}");
    assert!(
        err.contains(&format!("[segment] {} to run", c.recordings())),
        "{err}"
    );
    let after = snapshot(&c.build());
    for (k, v) in &before {
        if k.starts_with("ingest") {
            assert_eq!(after.get(k), Some(v), "{k} changed");
        }
    }
    let fps = manifest(&c.build(), "segment", "sentences")["params"]["fps"].as_f64();
    assert_eq!(fps, Some(25.0));

    // --only on a stale upstream runs, and says the upstream is stale.
    let t = c.data().join("Transcripts/Recording_001.json");
    let text = fs::read_to_string(&t)
        .unwrap()
        .replacen("\"the", "\"The", 1);
    fs::write(&t, text).unwrap();
    let o = c.gesture(&["run", "--only", "segment", "--config", cfg]);
    assert_ok(&o);
    assert!(
        stderr(&o).contains("note: upstream stage ingest is not up to date"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn outputs_are_byte_identical_at_one_and_two_threads() {
    let c = Corpus::new("outputs_are_byte_identical_at_one_and_two_threads");
    let b1 = c.dir.path().join("build1");
    let b2 = c.dir.path().join("build2");
    assert_ok(&c.gesture_in(&b1, &["run"], &[("RAYON_NUM_THREADS", "1")]));
    assert_ok(&c.gesture_in(&b2, &["run"], &[("RAYON_NUM_THREADS", "2")]));
    assert_same_files(&snapshot(&b1), &snapshot(&b2), "1 vs 2 threads");
}

/// The stages in run order, with the folder of what each writes.
const OUTPUTS: [(&str, &str); 25] = [
    ("ingest", "ingest/recordings"),
    ("segment", "segment/sentences"),
    ("motion", "motion/motion"),
    ("motion_stats", "motion_stats/motion_stats"),
    ("dae_model", "dae_model"),
    ("dae_codes", "dae_codes/dae_codes"),
    ("audio_features", "audio_features/audio_features"),
    ("audio_stats", "audio_stats/audio_stats"),
    ("lexicon", "lexicon/lexicon"),
    ("align_model", "align_model"),
    ("align", "align/alignments"),
    ("embedder", "embedder"),
    ("word_embeddings", "word_embeddings/word_embeddings"),
    ("embedding_stats", "embedding_stats/embedding_stats"),
    ("text_features", "text_features/text_features"),
    ("model", "model"),
    ("model_audio_only", "model_audio_only"),
    ("model_text_only", "model_text_only"),
    ("model_no_embedding", "model_no_embedding"),
    ("ridge", "ridge"),
    ("flow", "flow"),
    ("predict", "predict/predictions"),
    ("render", "render"),
    ("fgd_model", "fgd_model"),
    ("evaluate", "evaluate"),
];

/// Shards (or the artifact) the manifest of a stage's output lists as complete.
fn listed(build: &Path, out: &str) -> usize {
    let Ok(bytes) = fs::read(build.join(out).join("_manifest.json")) else {
        return 0;
    };
    // Written atomically, so any manifest read is whole.
    let m: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    m["shards"]
        .as_object()
        .unwrap()
        .values()
        .filter(|e| !e["file"].is_null())
        .count()
}

/// Every shard and artifact file a manifest lists is complete: the size it records.
fn assert_listed_outputs_complete(build: &Path, what: &str) {
    for (_, out) in OUTPUTS {
        let Ok(bytes) = fs::read(build.join(out).join("_manifest.json")) else {
            continue;
        };
        let m: serde_json::Value = serde_json::from_slice(&bytes)
            .unwrap_or_else(|e| panic!("{what}: {out}/_manifest.json is not whole: {e}"));
        for (id, e) in m["shards"].as_object().unwrap() {
            let Some(file) = e["file"].as_str() else {
                continue;
            };
            let files = e["files"].as_object();
            match files {
                // An artifact: each file of its folder at its size.
                Some(files) => {
                    for (name, f) in files {
                        let p = build.join(out).join(file).join(name);
                        assert_eq!(
                            fs::metadata(&p).map(|m| m.len()).ok(),
                            f["bytes"].as_u64(),
                            "{what}: {out} {id} {name}"
                        );
                    }
                }
                None => assert_eq!(
                    fs::metadata(build.join(out).join(file))
                        .map(|m| m.len())
                        .ok(),
                    e["bytes"].as_u64(),
                    "{what}: {out} {id}"
                ),
            }
        }
    }
}

/// The position of `stage` in OUTPUTS (the run order).
fn stage_index(stage: &str) -> usize {
    OUTPUTS
        .iter()
        .position(|(s, _)| *s == stage)
        .unwrap_or_else(|| panic!("{stage} is not in OUTPUTS"))
}

/// The build folder's top-level entry of a stage's outputs.
fn stage_folder(stage: &str) -> &'static str {
    OUTPUTS[stage_index(stage)].1.split('/').next().unwrap()
}

/// Copy of the finished build `reference` without the folders of `stage`
/// and of every stage after it (and without its lock): what a fresh run's
/// build folder holds when it reaches `stage`, since the stages run one
/// after another in OUTPUTS' order and each writes the same bytes every
/// time (`outputs_are_byte_identical_at_one_and_two_threads`).
fn build_reaching(reference: &Path, stage: &str, to: &Path) {
    /// `from` (a file, or a folder and all below it) copied to `to`.
    fn copy(from: &Path, to: &Path) {
        if from.is_dir() {
            fs::create_dir_all(to).unwrap();
            for e in fs::read_dir(from).unwrap().flatten() {
                copy(&e.path(), &to.join(e.file_name()));
            }
        } else {
            fs::copy(from, to).unwrap();
        }
    }
    let later: Vec<&str> = OUTPUTS[stage_index(stage)..]
        .iter()
        .map(|(s, _)| stage_folder(s))
        .collect();
    fs::create_dir_all(to).unwrap();
    for e in fs::read_dir(reference).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name != ".lock" && !later.contains(&name.as_str()) {
            copy(&e.path(), &to.join(&name));
        }
    }
}

/// The files of `snapshot` in the folders of the stages up to `stage`.
fn snapshot_until(snapshot: &BTreeMap<String, Vec<u8>>, stage: &str) -> BTreeMap<String, Vec<u8>> {
    let upto: Vec<&str> = OUTPUTS[..=stage_index(stage)]
        .iter()
        .map(|(s, _)| stage_folder(s))
        .collect();
    snapshot
        .iter()
        .filter(|(k, _)| upto.contains(&k.split('/').next().unwrap()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

#[test]
fn a_run_crashed_in_any_stage_resumes_to_the_same_bytes() {
    let c = Corpus::new("a_run_crashed_in_any_stage_resumes_to_the_same_bytes");
    let reference = c.dir.path().join("reference");
    assert_ok(&c.gesture_in(&reference, &["run"], &[]));
    let want = snapshot(&reference);
    let registry =
        gesture_pipeline::stages::registry::pipeline(&gesture_pipeline::Config::default());
    assert_eq!(
        OUTPUTS.map(|(s, _)| s).to_vec(),
        registry.stages().map(|s| s.name()).collect::<Vec<_>>(),
        "OUTPUTS lists every stage of the registry, in order"
    );

    // Crash injection in every stage, at each step of a write, and mid-fit.
    let mut points: Vec<String> = OUTPUTS
        .iter()
        .map(|(stage, _)| format!("shard-renamed@{stage}:1"))
        .collect();
    points.extend(
        [
            "tmp-written@ingest:2",
            "manifest-written@segment:3",
            "tmp-written@motion:1",
            "manifest-written@audio_features:2",
            "tmp-written@align_model:1",
            // Mid-training: after a round's log, before its checkpoint; after a checkpoint.
            "fit-checkpoint@align_model:7",
            "fit-checkpoint@align_model:12",
            // The DAE: killed at an epoch boundary (its 4th checkpoint,
            // into pretraining's 2nd phase) and mid-epoch (step 40 of 7 x ~25).
            "fit-checkpoint@dae_model:4",
            "fit-step@dae_model:40",
            "tmp-written@dae_codes:2",
            "tmp-written@align:2",
            "manifest-written@align:3",
            "tmp-written@word_embeddings:2",
            "tmp-written@text_features:3",
            // The FGD encoder: mid-epoch, in its 2nd epoch.
            "fit-step@fgd_model:4",
            // The gesture model: mid-epoch, in its 2nd epoch (6 steps an epoch).
            "fit-step@model:8",
        ]
        .map(String::from),
    );
    // Each crash lands in a run of its stage alone (`--until`) on the
    // reference's build as a fresh run has it on reaching that stage, and
    // the resumed run must leave that stage's bytes and every earlier
    // stage's as the reference has them. (The stages after it read only
    // those bytes, so a whole run from scratch per point, 41 of them, would
    // check nothing more, at about 10 minutes of this test.)
    for (i, point) in points.iter().enumerate() {
        let stage = point.split(['@', ':']).nth(1).unwrap();
        let until = ["run", "--until", stage];
        let want = snapshot_until(&want, stage);
        let b = c.dir.path().join(format!("crash{i}"));
        build_reaching(&reference, stage, &b);
        let o = c.gesture_in(&b, &until, &[("GESTURE_CRASH_AT", point)]);
        assert!(
            !o.status.success() && stderr(&o).contains("GESTURE_CRASH_AT: aborting"),
            "{point}: the run was not interrupted\n{}",
            stderr(&o)
        );
        assert_listed_outputs_complete(&b, point);
        assert!(
            snapshot(&b) != want,
            "{point}: the crash left a complete build"
        );
        let o = c.gesture_in(&b, &until, &[]);
        assert_ok(&o);
        assert_same_files(&want, &snapshot(&b), &format!("crash at {point}"));
        if point.contains("@dae_model")
            || point.contains("fit-step@fgd_model")
            || point.contains("fit-step@model")
        {
            // The fit went on from its last epoch's checkpoint, and is then done.
            assert!(
                stderr(&o).contains(&format!("[{stage}] resuming from the checkpoint after")),
                "{point}: {}",
                stderr(&o)
            );
            let again = c.gesture_in(&b, &until, &[]);
            assert!(
                stderr(&again).contains("Nothing to do"),
                "{}",
                stderr(&again)
            );
        }
        fs::remove_dir_all(&b).unwrap();
    }
}

#[test]
fn a_run_killed_mid_stage_resumes_to_the_same_bytes() {
    let c = Corpus::new("a_run_killed_mid_stage_resumes_to_the_same_bytes");
    let reference = c.dir.path().join("reference");
    assert_ok(&c.gesture_in(&reference, &["run"], &[]));
    let want = snapshot(&reference);

    // SIGKILL once the k-th shard of a stage is listed, in every stage with
    // several shards, and while align_model and the gesture model fit; read
    // from the manifests.
    let moments: [(&str, usize); 10] = [
        ("ingest", 2),
        ("segment", 3),
        ("motion", 1),
        ("audio_features", 2),
        ("lexicon", 1),
        ("align_model", 0),
        ("align", 2),
        ("word_embeddings", 2),
        ("model", 0),
        ("flow", 0),
    ];
    let fits = ["align_model", "model", "flow"];
    for (stage, k) in moments {
        let out = OUTPUTS[stage_index(stage)].1;
        let b = c.dir.path().join(format!("kill-{stage}"));
        // From the build a fresh run has on reaching the stage (as in the
        // crash test), then the whole run from there.
        build_reaching(&reference, stage, &b);
        let mut child = Command::new(BIN)
            .args(["run", "--data"])
            .arg(c.data())
            .arg("--build")
            .arg(&b)
            .env_remove("GESTURE_CRASH_AT")
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // A checkpoint of the fit in progress (the aligner's is JSON, the
        // burn models' binary).
        let fitting = |b: &Path| {
            fs::read_dir(b.join(stage).join("_work")).is_ok_and(|d| {
                d.flatten().any(|e| {
                    ["checkpoint.json", "checkpoint.bin"]
                        .iter()
                        .any(|f| e.path().join(f).is_file())
                })
            })
        };
        loop {
            assert!(
                child.try_wait().unwrap().is_none(),
                "{stage}: the run ended before its shard {k} was listed"
            );
            let reached = if fits.contains(&stage) {
                fitting(&b)
            } else {
                listed(&b, out) >= k
            };
            if reached {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        if stage == "align_model" {
            // A few rounds further into the training. (The gesture model is
            // killed at once: its first checkpoint is an epoch in, and the
            // kill lands in the next epoch.)
            std::thread::sleep(std::time::Duration::from_millis(300));
        }
        child.kill().unwrap();
        child.wait().unwrap();
        // The kill interrupted real work: the aligner (the stages before it)
        // or the evaluation (the stages after it) is not complete.
        let before_align = stage_index(stage) <= stage_index("align");
        let last = if before_align {
            "align/alignments"
        } else {
            "evaluate"
        };
        assert!(
            listed(&b, last) < listed(&reference, last),
            "{stage}: killed after the run was done"
        );
        if fits.contains(&stage) {
            let artifact = match stage {
                "model" => "model/gesture",
                "flow" => "flow/flow",
                _ => "align_model/acoustic_model",
            };
            assert!(
                !b.join(artifact).exists() && fitting(&b),
                "{stage}: the kill did not land mid-fit"
            );
        }
        assert_listed_outputs_complete(&b, stage);
        let o = c.gesture_in(&b, &["run"], &[]);
        assert_ok(&o);
        if fits.contains(&stage) {
            assert!(
                stderr(&o).contains(&format!("[{stage}] resuming from the checkpoint after")),
                "{}",
                stderr(&o)
            );
        }
        assert_same_files(&want, &snapshot(&b), &format!("killed in {stage}"));
    }
}

#[test]
fn bad_files_are_failures_naming_the_file_and_the_rest_completes() {
    let c = Corpus::new("bad_files_are_failures_naming_the_file_and_the_rest_completes");
    let d = c.data();
    // A corrupt WAV.
    fs::write(
        d.join("Audio/Recording_007.wav"),
        b"RIFF\x24\x00\x00\x00WAVEfmt garbage",
    )
    .unwrap();
    // A truncated BVH.
    fs::write(
        d.join("Audio/Recording_008.wav"),
        support::wav_bytes(3.0, 16000, 8),
    )
    .unwrap();
    let bvh = support::bvh_text(180, 60.0);
    fs::write(
        d.join("Motion/Recording_008.bvh"),
        &bvh[..bvh.len() * 2 / 3],
    )
    .unwrap();
    // A malformed transcript.
    fs::write(
        d.join("Audio/Recording_009.wav"),
        support::wav_bytes(3.0, 16000, 9),
    )
    .unwrap();
    fs::write(
        d.join("Transcripts/Recording_009.json"),
        "[{\"alternatives\": [{\"words\": [\n{\"word\": \"hi\",}]}]}]",
    )
    .unwrap();
    // Word times that go backwards: only that sentence is dropped.
    let t = d.join("Transcripts/Recording_003.json");
    let mut segs = support::transcript_for(5.0, 2);
    segs[0][1].1 = segs[0][0].1 - 0.1;
    fs::write(&t, support::google_json(&segs)).unwrap();

    let o = c.run(&[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("3 shard(s) failed"), "{err}");
    assert_eq!(
        rows(&c.build(), "ingest", "recordings"),
        c.recordings() as u64
    );

    let failures: Vec<_> = read_failures(&c.build(), "ingest")
        .into_iter()
        .filter(|f| f["severity"] == "error")
        .collect();
    assert_eq!(failures.len(), 3, "{failures:?}");
    for (file, what) in [
        ("Audio/Recording_007.wav", "not a readable WAV"),
        (
            "Motion/Recording_008.bvh",
            "truncated: 'Frames:' declares 180 frames, the file ends after",
        ),
        ("Transcripts/Recording_009.json", "malformed JSON"),
    ] {
        let f = failures
            .iter()
            .find(|f| f["file"] == file)
            .unwrap_or_else(|| panic!("{file} not in {failures:?}"));
        assert_eq!(f["severity"], "error");
        assert!(
            f["message"].starts_with(file) && f["message"].contains(what),
            "{f:?}"
        );
    }
    let bvh_line = &failures
        .iter()
        .find(|f| f["file"] == "Motion/Recording_008.bvh")
        .unwrap()["location"];
    assert!(bvh_line.starts_with("line "), "{bvh_line}");
    let json_line = &failures
        .iter()
        .find(|f| f["file"] == "Transcripts/Recording_009.json")
        .unwrap()["location"];
    assert_eq!(json_line, "line 2:15");
    let dropped: Vec<_> = read_failures(&c.build(), "segment")
        .into_iter()
        .filter(|f| f["shard"] == "Recording_003")
        .collect();
    assert_eq!(dropped.len(), 1, "{dropped:?}");
    assert_eq!(dropped[0]["severity"], "dropped");
    assert_eq!(dropped[0]["item"], "Recording_003_s0000");
    assert!(
        dropped[0]["message"]
            .starts_with("Transcripts/Recording_003.json: [0].alternatives[0].words[1]: word"),
        "{dropped:?}"
    );
    let out = stdout(&c.gesture(&[
        "inspect",
        "ingest/_failures",
        "--build",
        c.build().to_str().unwrap(),
    ]));
    assert!(
        out.contains("ingest/_failures") && out.contains("stage=ingest"),
        "{out}"
    );

    // The failures are remembered: an unchanged rerun reports them again without redoing work.
    let o = c.run(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("Nothing to do"), "{}", stderr(&o));
}

#[test]
fn a_second_run_on_the_same_build_folder_is_refused_clearly() {
    let c = Corpus::new("a_second_run_on_the_same_build_folder_is_refused_clearly");
    let _held = gesture_pipeline::engine::lock::BuildLock::acquire(&c.build(), false).unwrap();
    let o = c.run(&[]);
    assert_eq!(o.status.code(), Some(75), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another gesture run is using the build folder"),
        "{}",
        stderr(&o)
    );
    assert!(
        !c.build().join("ingest").exists(),
        "the refused run wrote into the build folder"
    );
}

#[test]
fn release_root_layout_marks_test_data_as_test() {
    let c = Corpus::new("release_root_layout_marks_test_data_as_test");
    let root = c.dir.path().join("release");
    fs::create_dir_all(root.join("Test_data/Audio")).unwrap();
    fs::create_dir_all(root.join("Test_data/Transcripts")).unwrap();
    fs::rename(c.data(), root.join("Training_data")).unwrap();
    // The corpus settings (the tests' short trainings) live at the root the
    // run is given, not in Training_data: without this move the run trained
    // the default (the paper's) schedules, 4 minutes of this test.
    fs::rename(
        root.join("Training_data/corpus.toml"),
        root.join("corpus.toml"),
    )
    .unwrap();
    fs::write(
        root.join("Test_data/Audio/TestSeq001.wav"),
        support::wav_bytes(4.0, 16000, 3),
    )
    .unwrap();
    let t = support::transcript_for(4.0, 3);
    fs::write(
        root.join("Test_data/Transcripts/TestSeq001.json"),
        support::google_json(&t),
    )
    .unwrap();
    let b = c.build();
    assert_ok(&run_on(&root, &b, &[]));
    let out = stdout(
        &Command::new(BIN)
            .args(["inspect", "recordings", "--head", "20", "--build"])
            .arg(&b)
            .output()
            .unwrap(),
    );
    let line = |id: &str| {
        let row = format!("| {id} ");
        out.lines()
            .find(|l| l.starts_with(&row))
            .unwrap_or_else(|| panic!("{id} missing:\n{out}"))
            .to_string()
    };
    assert!(
        line("TestSeq001").contains("| Test_data     | test  | Test_data/Audio/TestSeq001.wav"),
        "{out}"
    );
    assert!(line("Recording_001").contains("| dev "), "{out}");
    assert!(line("Recording_002").contains("| train "), "{out}");
}

#[test]
fn config_and_path_errors_are_clear() {
    let c = Corpus::new("config_and_path_errors_are_clear");
    let cfg = c.dir.path().join("bad.toml");
    fs::write(&cfg, "[segment]\nfsp = 20\n").unwrap();
    let o = c.run(&["--config", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.toml") && stderr(&o).contains("fsp"),
        "{}",
        stderr(&o)
    );

    let o = Command::new(BIN)
        .args(["run", "--data", "/nonexistent/corpus", "--build"])
        .arg(c.build())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("corpus folder /nonexistent/corpus not found"),
        "{}",
        stderr(&o)
    );

    let o = c.gesture(&["run", "--only", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown stage 'nope'; stages are: ingest, segment"),
        "{}",
        stderr(&o)
    );

    let o = Command::new(BIN)
        .args(["run", "--only", "segment", "--data"])
        .arg(c.data())
        .arg("--build")
        .arg(c.build())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("run `gesture run --until ingest` first"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn inspect_and_schema_describe_the_tables() {
    let c = Corpus::new("inspect_and_schema_describe_the_tables");
    assert_ok(&c.run(&[]));
    let b = c.build();
    let out = stdout(&c.gesture(&[
        "inspect",
        "sentences",
        "--head",
        "2",
        "--build",
        b.to_str().unwrap(),
    ]));
    assert!(
        out.contains("table=sentences") && out.contains("stage=segment"),
        "{out}"
    );
    assert!(out.contains("start_s") && out.contains("[s]"), "{out}");
    assert!(out.contains("first 2 rows"), "{out}");
    let file = b.join("ingest/recordings/Recording_001.parquet");
    let out = stdout(&c.gesture(&["inspect", file.to_str().unwrap()]));
    assert!(
        out.contains("1 rows") && out.contains("Recording_001"),
        "{out}"
    );

    let out = stdout(&c.gesture(&["schema"]));
    for t in [
        "recordings",
        "sentences",
        "alignments",
        "audio_features",
        "motion",
        "dae_codes",
        "predictions",
        "training_log",
        "metrics",
    ] {
        assert!(out.contains(t), "{t} missing from\n{out}");
    }
    let out = stdout(&c.gesture(&["schema", "sentences"]));
    assert!(
        out.contains("| `frame_start` | Int64 | yes | frames @ fps |"),
        "{out}"
    );
    let o = c.gesture(&["schema", "nope"]);
    assert_eq!(o.status.code(), Some(2));
}

/// The demo corpus as committed, in a temporary folder (links), with its
/// procedural motion generated there by `gesture demo-motion`.
fn demo_with_motion() -> (tempfile::TempDir, PathBuf) {
    support::demo_with_motion(Path::new(BIN))
}

/// `gesture run` on `data` into `build`, with `extra` arguments.
fn run_on(data: &Path, build: &Path, extra: &[&str]) -> Output {
    Command::new(BIN)
        .arg("run")
        .args(extra)
        .arg("--data")
        .arg(data)
        .arg("--build")
        .arg(build)
        .output()
        .unwrap()
}

/// The stage folders of a build folder, sorted.
fn stage_folders(build: &Path) -> Vec<String> {
    let mut built: Vec<String> = fs::read_dir(build)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    built.sort();
    built
}

#[test]
fn the_demo_corpus_ingests_and_segments_with_zero_failures() {
    let (dir, demo) = demo_with_motion();
    let build = dir.path().join("build");
    let o = run_on(&demo, &build, &["--until", "segment"]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(
        !err.contains("failed,") && !err.contains("warning "),
        "{err}"
    );
    assert!(
        err.contains("7 recordings, 5.7 min of audio; 7 with motion"),
        "{err}"
    );
    assert_eq!(rows(&build, "ingest", "recordings"), 7);
    assert_eq!(rows(&build, "segment", "sentences"), 85, "{err}");
    assert!(
        read_failures(&build, "ingest").is_empty() && read_failures(&build, "segment").is_empty()
    );
    // Audio and motion durations agree within one motion frame.
    for e in fs::read_dir(build.join("ingest/recordings"))
        .unwrap()
        .flatten()
    {
        if e.path().extension().is_some_and(|x| x == "parquet") {
            let b = gesture_pipeline::engine::parquet_io::read(&e.path()).unwrap();
            let d = b
                .column_by_name("duration_mismatch_s")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::Float64Array>()
                .unwrap()
                .value(0);
            assert!(
                d.abs() <= 1.0 / 60.0 + 1e-9,
                "{}: {d} s",
                e.path().display()
            );
        }
    }
    // corpus.toml makes one recording test; the default rule makes Recording_001 dev.
    let out = stdout(
        &Command::new(BIN)
            .args(["inspect", "recordings", "--head", "10", "--build"])
            .arg(&build)
            .output()
            .unwrap(),
    );
    let split = |id: &str| {
        out.lines()
            .find(|l| l.starts_with(&format!("| {id} ")))
            .map(|l| l.split('|').nth(3).unwrap().trim().to_string())
    };
    assert_eq!(split("Recording_001").as_deref(), Some("dev"), "{out}");
    assert_eq!(split("Recording_007").as_deref(), Some("test"), "{out}");
    assert_eq!(split("Recording_004").as_deref(), Some("train"), "{out}");
    // --until lexicon runs lexicon and its ancestors (ingest, segment) only.
    let partial = dir.path().join("until-lexicon");
    let o = run_on(&demo, &partial, &["--until", "lexicon"]);
    assert_ok(&o);
    assert_eq!(
        stage_folders(&partial),
        ["ingest", "lexicon", "segment"],
        "{}",
        stderr(&o)
    );
    // The whole pipeline on the demo corpus (its own settings, with the ridge
    // baseline) is tests/gesture_model.rs's, which checks what it makes.
}

/// One demo recording's wrist speeds, each hand's over its own mean speed in
/// the recording (so 1.0 is an average frame), and the beats placed in it.
struct WristTrack {
    right: Vec<f64>,
    left: Vec<f64>,
    fps: f64,
    beats: Vec<gesture_motion::demo_motion::Beat>,
}

/// An event for the triggered average: (track, time s, beating hand).
type BeatEvent = (usize, f64, gesture_motion::demo_motion::Hand);

/// The event-triggered average reaches this many frames either side (0.5 s at 60 fps).
const ETA_LAGS: i64 = 30;

/// Event-triggered average of the beating hand's normalised wrist speed
/// (both hands averaged for `Both`) around events (track, time s, hand), at
/// lags -ETA_LAGS..=ETA_LAGS frames.
fn wrist_speed_eta(tracks: &[WristTrack], events: &[BeatEvent]) -> Vec<f64> {
    use gesture_motion::demo_motion::Hand;
    let n = (2 * ETA_LAGS + 1) as usize;
    let (mut sum, mut count) = (vec![0.0; n], vec![0usize; n]);
    for &(k, t, hand) in events {
        let track = &tracks[k];
        let c = (t * track.fps).round() as i64;
        for (i, lag) in (-ETA_LAGS..=ETA_LAGS).enumerate() {
            let Ok(f) = usize::try_from(c + lag) else {
                continue;
            };
            if f >= track.right.len() {
                continue;
            }
            sum[i] += match hand {
                Hand::Right => track.right[f],
                Hand::Left => track.left[f],
                Hand::Both => 0.5 * (track.right[f] + track.left[f]),
            };
            count[i] += 1;
        }
    }
    sum.iter().zip(&count).map(|(s, &c)| s / c as f64).collect()
}

/// The hand of the beat nearest to `t`: the hand that beats at that time.
fn beating_hand(track: &WristTrack, t: f64) -> gesture_motion::demo_motion::Hand {
    track
        .beats
        .iter()
        .min_by(|a, b| (a.onset_s - t).abs().total_cmp(&(b.onset_s - t).abs()))
        .expect("a beat")
        .hand
}

/// Every beat's onset moved by `dt` s, with the hand that beats at the new time
/// (at `dt` = 0 the beat's own hand).
fn beat_times(tracks: &[WristTrack], dt: f64) -> Vec<BeatEvent> {
    tracks
        .iter()
        .enumerate()
        .flat_map(|(k, t)| {
            t.beats
                .iter()
                .map(move |b| (k, b.onset_s + dt, beating_hand(t, b.onset_s + dt)))
        })
        .collect()
}

#[test]
fn demo_motion_is_deterministic_and_wrist_speed_peaks_on_stressed_vowels_not_control_times() {
    use gesture_formats::{bvh, textgrid, transcript, wav};
    use gesture_motion::demo_motion;
    use gesture_motion::geometry::fk;
    let (dir, demo) = demo_with_motion();
    let first: Vec<Vec<u8>> = (1..=7)
        .map(|i| fs::read(demo.join(format!("Motion/Recording_00{i}.bvh"))).unwrap())
        .collect();
    assert_ok(
        &Command::new(BIN)
            .arg("demo-motion")
            .arg(&demo)
            .output()
            .unwrap(),
    );
    for (i, bytes) in first.iter().enumerate() {
        assert!(
            bytes == &fs::read(demo.join(format!("Motion/Recording_00{}.bvh", i + 1))).unwrap(),
            "regenerated motion differs"
        );
    }
    let mut tracks = Vec::new();
    for i in 1..=7 {
        let name = format!("Recording_00{i}");
        let b = bvh::parse(&String::from_utf8_lossy(&first[i - 1])).unwrap();
        let tg =
            textgrid::parse(&fs::read(demo.join(format!("Alignments/{name}.TextGrid"))).unwrap())
                .unwrap();
        let (audio, rate) =
            wav::read_mono(&fs::read(demo.join(format!("Audio/{name}.wav"))).unwrap()).unwrap();
        let tr = transcript::parse(
            "t.json",
            &fs::read(demo.join(format!("Transcripts/{name}.json"))).unwrap(),
        )
        .unwrap();
        let words: Vec<_> = tg
            .tier("words")
            .unwrap()
            .items
            .iter()
            .filter(|w| !textgrid::is_silence(&w.text))
            .collect();
        let ends: Vec<f64> = tr
            .words()
            .zip(&words)
            .filter(|(w, _)| w.word.ends_with(['.', '?', '!']))
            .map(|(_, g)| g.xmax)
            .collect();
        let (again, beats) = demo_motion::generate(
            &tg,
            &audio,
            rate,
            &ends,
            gesture_core::rng::seed_of(&name, gesture_pipeline::commands::tools::DEMO_MOTION_SEED),
        )
        .unwrap();
        assert_eq!(
            again.motion, b.motion,
            "{name}: the file is not the model's output"
        );
        // Every beat is timed to the onset of a primary-stressed vowel of the alignment.
        let stressed: Vec<f64> = tg
            .tier("phones")
            .unwrap()
            .items
            .iter()
            .filter(|p| p.text.ends_with('1'))
            .map(|p| p.xmin)
            .collect();
        for beat in &beats {
            assert!(
                stressed.iter().any(|&t| (t - beat.onset_s).abs() < 1e-9),
                "{name}: a beat at {} s is on no stressed vowel onset",
                beat.onset_s
            );
        }
        let speed = |hand: &str| -> Vec<f64> {
            let j = b.joint_index(hand).unwrap();
            let pos: Vec<[f64; 3]> = (0..b.num_frames())
                .map(|f| fk::global_positions(&b, f)[j])
                .collect();
            let mut v = vec![0.0; pos.len()];
            for f in 1..pos.len() - 1 {
                v[f] = (0..3)
                    .map(|k| (pos[f + 1][k] - pos[f - 1][k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
                    * b.fps()
                    / 2.0;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            v.iter().map(|x| x / mean).collect()
        };
        // Smooth: no frame-to-frame change of any rotation channel above 10
        // degrees (600 deg/s, about the fastest a forearm beats).
        let c = b.channels_per_frame();
        for f in 1..b.num_frames() {
            for k in 6..c {
                assert!(
                    (b.motion[f * c + k] - b.motion[(f - 1) * c + k]).abs() < 10.0,
                    "{name}: jump at frame {f}"
                );
            }
        }
        tracks.push(WristTrack {
            right: speed("RightHand"),
            left: speed("LeftHand"),
            fps: b.fps(),
            beats,
        });
    }
    let total: usize = tracks.iter().map(|t| t.beats.len()).sum();
    assert!(total > 400, "{total} beats");

    // Each beat's downstroke is timed so that its speed peak falls on the
    // vowel onset (the upstroke's follows 0.1-0.2 s later), so the average
    // speed of the beating hand around the onsets peaks at lag 0. Controls:
    // the same onsets 250 ms late or early, the next recording's beat times,
    // and as many uniform random times over the recording's beats' span.
    let mut rng = gesture_core::rng::Rng::new(gesture_core::rng::seed_of("controls", 1));
    let sets: Vec<(&str, Vec<BeatEvent>)> = vec![
        ("true beats", beat_times(&tracks, 0.0)),
        ("beats +250 ms", beat_times(&tracks, 0.25)),
        ("beats -250 ms", beat_times(&tracks, -0.25)),
        (
            "next recording's beats",
            tracks
                .iter()
                .enumerate()
                .flat_map(|(k, t)| {
                    let duration = t.right.len() as f64 / t.fps;
                    tracks[(k + 1) % tracks.len()]
                        .beats
                        .iter()
                        .filter(move |b| b.onset_s < duration)
                        .map(move |b| (k, b.onset_s, beating_hand(t, b.onset_s)))
                })
                .collect(),
        ),
        (
            "random times",
            tracks
                .iter()
                .enumerate()
                .flat_map(|(k, t)| {
                    let (lo, hi) = (t.beats[0].onset_s, t.beats[t.beats.len() - 1].onset_s);
                    (0..t.beats.len())
                        .map(|_| {
                            let at = lo + (hi - lo) * rng.uniform();
                            (k, at, beating_hand(t, at))
                        })
                        .collect::<Vec<_>>()
                })
                .collect(),
        ),
    ];
    let scores: Vec<(&str, f64, i64)> = sets
        .iter()
        .map(|(what, events)| {
            let eta = wrist_speed_eta(&tracks, events);
            let peak = (0..eta.len())
                .max_by(|&a, &b| eta[a].total_cmp(&eta[b]))
                .unwrap() as i64
                - ETA_LAGS;
            (*what, eta[ETA_LAGS as usize], peak)
        })
        .collect();
    let shown: Vec<String> = scores
        .iter()
        .map(|(what, s, peak)| {
            format!(
                "{what}: {s:.2} (peak at {:+.0} ms)",
                1000.0 * *peak as f64 / tracks[0].fps
            )
        })
        .collect();
    eprintln!(
        "demo motion, {total} beats: beating hand's wrist speed at the event over its mean: {}",
        shown.join("; ")
    );
    let (_, truth, peak) = scores[0];
    assert!(
        peak.abs() <= 1,
        "the wrist speed peaks {peak} frames off the vowel onsets: {}",
        shown.join("; ")
    );
    // Measured: true beats 3.57; +250 ms 0.61, -250 ms 1.05, the next
    // recording's beats 0.99, random times 1.07 (the old score, a speed peak
    // within 150 ms of 80% of the events, passed the +250 ms onsets).
    for &(what, score, _) in &scores[1..] {
        assert!(
            truth >= 2.0 * score,
            "true beats score {truth:.2}, {what} {score:.2}: {}",
            shown.join("; ")
        );
    }
    drop(dir);
}

#[test]
fn demo_motion_reads_in_an_independent_bvh_parser() {
    let test = "demo_motion_reads_in_an_independent_bvh_parser";
    let Some(py) = support::python_with(test, &["pyarrow"]) else {
        return;
    };
    if !Command::new(&py)
        .args(["-c", "import bvh"])
        .output()
        .is_ok_and(|o| o.status.success())
    {
        support::skipped(
            test,
            "python package bvh not installed (make test installs it in .venv)",
        );
        return;
    }
    let (_dir, demo) = demo_with_motion();
    let script = "import sys\nfrom bvh import Bvh\nfor p in sys.argv[1:]:\n    m = Bvh(open(p).read())\n    print(m.nframes, m.frame_time, len(m.get_joints_names()), m.frame_joint_channel(m.nframes - 1, 'RightForeArm', 'Yrotation'))\n";
    let files: Vec<PathBuf> = (1..=7)
        .map(|i| demo.join(format!("Motion/Recording_00{i}.bvh")))
        .collect();
    let o = Command::new(&py)
        .arg("-c")
        .arg(script)
        .args(&files)
        .output()
        .unwrap();
    assert_ok(&o);
    for (line, f) in stdout(&o).lines().zip(&files) {
        let ours = gesture_formats::bvh::parse(&fs::read_to_string(f).unwrap()).unwrap();
        let parts: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(parts[0].parse::<usize>().unwrap(), ours.num_frames());
        assert!((parts[1].parse::<f64>().unwrap() - ours.frame_time).abs() < 1e-12);
        assert_eq!(parts[2].parse::<usize>().unwrap(), ours.joints.len());
        let j = ours.joint_index("RightForeArm").unwrap();
        let want = ours.frame(ours.num_frames() - 1)[ours.joints[j].first_channel + 2];
        // The file holds 4 decimals; our f32 and Python's float agree to f32 precision.
        assert!(
            (parts[3].parse::<f64>().unwrap() - f64::from(want)).abs() < 1e-4,
            "{line}"
        );
    }
}

#[test]
fn audio_features_cli_writes_a_table_and_names_bad_files() {
    let c = Corpus::new("audio_features_cli_writes_a_table_and_names_bad_files");
    let d = c.dir.path();
    let wav = d.join("six_seconds.wav");
    fs::write(&wav, support::wav_bytes(6.0, 16000, 1)).unwrap();
    let out = d.join("a.parquet");
    assert_ok(&c.gesture(&[
        "audio-features",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]));
    let b = gesture_pipeline::engine::parquet_io::read(&out).unwrap();
    assert_eq!(b.num_rows(), 120, "6 s at 20 fps");
    assert_ok(&c.gesture(&[
        "audio-features",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--fps",
        "100",
    ]));
    // python_speech_features framing: 1 + ceil((96000 - 400) / 160).
    assert_eq!(
        gesture_pipeline::engine::parquet_io::read(&out)
            .unwrap()
            .num_rows(),
        599
    );
    let full = support::wav_bytes(1.0, 16000, 1);
    let cases: [(&str, Vec<u8>, &str); 5] = [
        ("empty.wav", Vec::new(), "not a readable WAV file"),
        (
            "truncated.wav",
            full[..full.len() / 2].to_vec(),
            "truncated",
        ),
        (
            "text.wav",
            b"this is not audio at all, just text".to_vec(),
            "not a readable WAV file",
        ),
        (
            "zero.wav",
            support::wav_bytes(0.0, 16000, 1),
            "audio has no samples",
        ),
        (
            "short.wav",
            support::wav_bytes(0.01, 16000, 1),
            "shorter than one 25 ms analysis window",
        ),
    ];
    for (name, bytes, want) in cases {
        let p = d.join(name);
        fs::write(&p, bytes).unwrap();
        let o = c.gesture(&[
            "audio-features",
            p.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(name) && stderr(&o).contains(want),
            "{name}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{name}");
    }
}

#[test]
fn schemas_readme_is_current() {
    let o = Command::new(BIN)
        .args(["schema", "--markdown"])
        .output()
        .unwrap();
    let committed =
        fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../schemas/README.md"))
            .unwrap_or_default();
    assert!(
        stdout(&o) == committed,
        "schemas/README.md is out of date: run `target/release/gesture schema --markdown > schemas/README.md`"
    );
}

/// Python with pyarrow (and maybe duckdb and polars): the venv `make test`
/// prepares, `GESTURE_PYTHON`, or the system python3.
#[test]
fn every_table_reads_in_pyarrow_duckdb_and_polars() {
    let test = "every_table_reads_in_pyarrow_duckdb_and_polars";
    let Some(py) = support::python_with(test, &["pyarrow"]) else {
        return;
    };
    let c = Corpus::new(test);
    // A full run, with a failing recording so that failures tables have rows.
    fs::write(c.data().join("Audio/Recording_009.wav"), b"RIFF garbage").unwrap();
    let o = c.gesture(&["run"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/read_tables.py");
    let o = Command::new(&py)
        .arg(&script)
        .arg(c.build())
        .output()
        .unwrap();
    assert_ok(&o);
    let counts: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let graph = gesture_pipeline::stages::registry::pipeline(&gesture_pipeline::Config::default());
    let mut expected = Vec::new();
    for s in graph.stages() {
        if let gesture_pipeline::stages::Output::Table(t) = s.output() {
            expected.push((
                format!("{}/{}", s.name(), t.name),
                rows(&c.build(), s.name(), t.name),
            ));
        }
        if let gesture_pipeline::stages::Output::Artifact(a) = s.output() {
            // The Parquet files inside artifacts: the evaluation's metrics,
            // the training logs.
            let dir = c.build().join(s.name()).join(a.name);
            let files = gesture_pipeline::engine::fsutil::list_files(&dir, 4).unwrap_or_default();
            for f in files.iter().filter(|f| f.ends_with(".parquet")) {
                let rows = gesture_pipeline::engine::parquet_io::read(&dir.join(f))
                    .unwrap()
                    .num_rows() as u64;
                expected.push((format!("{}/{}/{f}", s.name(), a.name), rows));
            }
        }
        let failures = read_failures(&c.build(), s.name()).len() as u64;
        expected.push((format!("{}/_failures", s.name()), failures));
    }
    for inside in [
        "evaluate/evaluation/metrics.parquet",
        "dae_model/dae/training_log.parquet",
        "model/gesture/training_log.parquet",
    ] {
        assert!(
            expected.iter().any(|(k, n)| k == inside && *n > 0),
            "{inside}: not in the build, or empty"
        );
    }
    let ingest_failures = read_failures(&c.build(), "ingest");
    assert!(
        ingest_failures
            .iter()
            .any(|f| f["shard"] == "Recording_009" && f["severity"] == "error"),
        "{ingest_failures:?}"
    );
    let read: Vec<&String> = counts.as_object().unwrap().keys().collect();
    for (key, n) in &expected {
        assert!(read.contains(&key), "{key} not read: {counts}");
        assert_eq!(
            counts[key]["pyarrow"].as_u64(),
            Some(*n),
            "pyarrow {key}: {counts}"
        );
        for reader in ["duckdb", "polars"] {
            match counts[key][reader].as_u64() {
                Some(got) => assert_eq!(got, *n, "{reader} {key}"),
                None => support::skipped(
                    test,
                    &format!("{reader} not installed for {}", py.display()),
                ),
            }
        }
    }
    assert_eq!(
        counts["doc"].as_str(),
        Some("Start of the first word; null when the transcript has no times")
    );
}

#[test]
fn until_runs_a_stage_and_its_ancestors_and_an_align_param_reruns_the_aligner_and_its_readers_only()
{
    let c = Corpus::new("until_runs_a_stage_and_its_ancestors");
    let o = c.gesture(&["run", "--until", "lexicon"]);
    assert_ok(&o);
    assert_eq!(
        stage_folders(&c.build()),
        ["ingest", "lexicon", "segment"],
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("[audio_features]"), "{}", stderr(&o));

    assert_ok(&c.gesture(&["run"]));
    let before = snapshot(&c.build());
    let cfg = c.dir.path().join("align.toml");
    fs::write(&cfg, "[align]\nmax_transcript_cost = 2.5\n").unwrap();
    let cfg = cfg.to_str().unwrap();
    let o = c.gesture(&["run", "--config", cfg]);
    assert_ok(&o);
    let err = stderr(&o);
    assert!(err.contains("[align_model] 1 to run"), "{err}");
    assert!(
        err.contains(&format!(
            "[align] {} to run",
            listed(&c.build(), "align/alignments")
        )),
        "{err}"
    );
    for (stage, _) in &OUTPUTS[..7] {
        assert!(
            err.contains(&format!("[{stage}] up to date")),
            "{stage}: {err}"
        );
    }
    // What may change: the aligner's two stages and the stages that read
    // them, directly or not (text_features reads the alignments).
    let registry =
        gesture_pipeline::stages::registry::pipeline(&gesture_pipeline::Config::default());
    let mut downstream = vec!["align_model".to_string()];
    for s in registry.stages() {
        if s.upstream()
            .iter()
            .any(|u| downstream.iter().any(|d| d == u.name))
        {
            downstream.push(s.name().to_string());
        }
    }
    assert!(
        downstream.iter().any(|d| d == "text_features"),
        "{downstream:?}"
    );
    let after = snapshot(&c.build());
    for (k, v) in &before {
        let changed = after.get(k) != Some(v);
        let aligner = k.starts_with("align_model/") || k.starts_with("align/");
        let reads_it = downstream.iter().any(|d| k.starts_with(&format!("{d}/")));
        assert!(!changed || reads_it, "{k} changed");
        if k.ends_with("_manifest.json") && aligner {
            assert!(changed, "{k} did not change");
        }
    }
    let o = c.gesture(&["run", "--config", cfg]);
    assert!(stderr(&o).contains("Nothing to do"), "{}", stderr(&o));

    // Every input a stage plans belongs to one of its declared upstreams.
    let config = gesture_pipeline::Config::layered(None, Some(&c.data())).unwrap();
    let hashes = gesture_pipeline::engine::hashes::FileHashes::open(&c.build());
    let ctx = gesture_pipeline::stages::Ctx::new(c.data(), c.build(), &hashes);
    let graph = gesture_pipeline::stages::registry::pipeline(&config);
    for s in graph.stages() {
        let declared: Vec<&str> = s.upstream().iter().map(|u| u.name).collect();
        let plan = s.plan(&ctx).unwrap();
        assert!(!plan.shards.is_empty(), "{}", s.name());
        for shard in &plan.shards {
            for (name, input) in shard.inputs.iter() {
                use gesture_pipeline::stages::InputKind;
                match input.kind {
                    InputKind::Corpus => assert!(input.stage.is_none()),
                    InputKind::Shard | InputKind::Artifact => assert!(
                        input.stage.is_some_and(|u| declared.contains(&u)),
                        "{}: input {name} from {:?} is not a declared upstream",
                        s.name(),
                        input.stage
                    ),
                }
            }
        }
    }
}

#[test]
fn graph_prints_the_dag_the_readme_draws() {
    let o = Command::new(BIN).arg("graph").output().unwrap();
    assert_ok(&o);
    let text = stdout(&o);
    let readme =
        fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
    assert!(
        readme.contains(&text),
        "README.md's pipeline section must hold `gesture graph`'s output:\n{text}"
    );
    let o = Command::new(BIN).args(["graph", "--dot"]).output().unwrap();
    assert_ok(&o);
    let dot = stdout(&o);
    assert!(
        dot.starts_with("digraph gesture {") && dot.contains("lexicon -> align_model;"),
        "{dot}"
    );
}
