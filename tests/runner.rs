//! The runner's contract, in process, with fake stages: key reuse, an
//! upstream change, a removed input, failure rows, and a fitting stage's
//! artifact (fit, reuse, refit, resume after a crash); and the graph's
//! checks and selections. Nothing here spawns the `gesture` binary; the one
//! crash runs this test binary again (`crash_mid_fit`, ignored by default)
//! with `GESTURE_CRASH_AT`, which aborts it like `kill -9`.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use arrow_array::RecordBatch;
use arrow_array::{Array, StringArray};
use arrow_schema::{DataType, Field, Schema};
use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_pipeline::PipelineError;
use gesture_pipeline::engine::config::Config;
use gesture_pipeline::engine::graph::{Graph, Selection};
use gesture_pipeline::engine::hashes::FileHashes;
use gesture_pipeline::engine::parquet_io;
use gesture_pipeline::engine::progress::Progress;
use gesture_pipeline::engine::runner::{self, StageReport};
use gesture_pipeline::stages::plan::{all_shards, per_upstream_shard, upstream_manifest};
use gesture_pipeline::stages::registry::pipeline;
use gesture_pipeline::stages::{
    ArtifactDef, ArtifactIn, ArtifactOutput, CorpusIn, Ctx, Family, FitWork, Inputs, Output, Plan,
    PlannedShard, StageDef, StageRef, TableIn, corpus_fingerprint, with_params,
};

// The fake stages' inputs, named as the real stages name theirs.
const FILE: CorpusIn = CorpusIn("file");
const TEXT_IN: TableIn = TableIn("text");
const UPPER_IN: TableIn = TableIn("upper");
const UPPER_ALL: Family = Family::named("upper");
const MODEL_IN: ArtifactIn = ArtifactIn("model");
use gesture_schemas::{TableDef, TableStatus};

const fn table(name: &'static str, stage: &'static str) -> TableDef {
    TableDef {
        name,
        version: 1,
        status: TableStatus::Draft,
        stage,
        grain: "one row per shard",
        sharding: "one file per corpus file",
        doc: "test table",
        columns: &[],
    }
}

const TEXT: TableDef = table("text", "source");
const UPPER: TableDef = table("upper", "upper");
const APPLIED: TableDef = table("applied", "apply");
const MODEL: ArtifactDef = ArtifactDef {
    name: "model",
    version: 1,
    doc: "test model",
};

fn text_batch(text: &str) -> RecordBatch {
    let schema = Schema::new(vec![Field::new("text", DataType::Utf8, false)]);
    RecordBatch::try_new(
        Arc::new(schema),
        vec![Arc::new(StringArray::from(vec![text.to_string()]))],
    )
    .unwrap()
}

fn text_of(b: &RecordBatch) -> String {
    let c = b.column(0).as_any().downcast_ref::<StringArray>().unwrap();
    c.value(0).to_string()
}

fn out(text: &str) -> ShardOutput {
    ShardOutput::new(text_batch(text), Vec::new(), BTreeMap::new())
}

/// `<id>.txt` corpus files -> table `text` (their content + the suffix param).
struct Source;
impl StageDef for Source {
    type Params = String;
    const NAME: &'static str = "source";
    const VERSION: u32 = 1;
    const OUTPUT: Output = Output::Table(&TEXT);
    const UPSTREAM: &'static [StageRef] = &[];
    fn params(_: &Config) -> String {
        String::new()
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &String) -> Result<Plan, PipelineError> {
        let mut shards = Vec::new();
        for name in ctx.corpus_files(1)? {
            if let Some(id) = name.strip_suffix(".txt") {
                let mut inputs = Inputs::default();
                inputs.corpus(FILE.0, &name, corpus_fingerprint(ctx, &name));
                shards.push(PlannedShard {
                    id: id.to_string(),
                    inputs,
                });
            }
        }
        Ok(Plan::new(shards))
    }
    fn run(
        &self,
        ctx: &Ctx<'_>,
        suffix: &String,
        s: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let rel = s.inputs.corpus_path(FILE).unwrap();
        let text = String::from_utf8(ctx.read_corpus(rel)?).unwrap();
        if text.starts_with("bad") {
            return Err(InputError::new("bad content").in_file(rel));
        }
        Ok(out(&format!("{text}{suffix}")))
    }
    fn summary(&self, _: &BTreeMap<String, f64>) -> String {
        "source".into()
    }
}

/// text -> upper, shard by shard.
struct Upper;
impl StageDef for Upper {
    type Params = ();
    const NAME: &'static str = "upper";
    const VERSION: u32 = 1;
    const OUTPUT: Output = Output::Table(&UPPER);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Source>()];
    fn params(_: &Config) {}
    fn plan(&self, ctx: &Ctx<'_>, _: &()) -> Result<Plan, PipelineError> {
        per_upstream_shard(ctx, Self::NAME, Self::UPSTREAM[0], TEXT_IN)
    }
    fn run(&self, _: &Ctx<'_>, _: &(), s: &PlannedShard) -> Result<ShardOutput, InputError> {
        Ok(out(&text_of(&s.inputs.read(TEXT_IN)?).to_uppercase()))
    }
    fn summary(&self, _: &BTreeMap<String, f64>) -> String {
        "upper".into()
    }
}

/// Every upper shard -> artifact `model`: `epochs` rounds of hashing,
/// checkpointed after each; records the epoch each fit started from.
struct Fit {
    starts: Arc<Mutex<Vec<usize>>>,
}
impl StageDef for Fit {
    type Params = usize;
    const NAME: &'static str = "fit";
    const VERSION: u32 = 1;
    const OUTPUT: Output = Output::Artifact(&MODEL);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Upper>()];
    const FITTED: bool = true;
    fn params(_: &Config) -> usize {
        5
    }
    fn plan(&self, ctx: &Ctx<'_>, _: &usize) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        all_shards(ctx, Self::NAME, Self::UPSTREAM[0], &UPPER_ALL, &mut inputs)?;
        Ok(Plan::one(inputs))
    }
    fn fit(
        &self,
        _: &Ctx<'_>,
        epochs: &usize,
        s: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let texts: Vec<String> = s.inputs.read_all(&UPPER_ALL)?.iter().map(text_of).collect();
        let (mut epoch, mut state) = match work.load("checkpoint.json") {
            Some(b) => serde_json::from_slice::<(usize, String)>(&b).unwrap(),
            None => (0, String::new()),
        };
        self.starts.lock().unwrap().push(epoch);
        while epoch < *epochs {
            state = blake3::hash(format!("{state}|{}", texts.join(",")).as_bytes())
                .to_hex()
                .to_string();
            epoch += 1;
            work.save(
                "checkpoint.json",
                &serde_json::to_vec(&(epoch, &state)).unwrap(),
            )?;
        }
        let mut files = BTreeMap::new();
        files.insert("weights.txt".to_string(), state.into_bytes());
        files.insert(
            "config.json".to_string(),
            format!("{{\"epochs\":{epochs}}}").into_bytes(),
        );
        Ok(ArtifactOutput {
            files,
            ..Default::default()
        })
    }
    fn summary(&self, _: &BTreeMap<String, f64>) -> String {
        "fit".into()
    }
}

/// upper + the model -> applied, shard by shard.
struct Apply;
impl StageDef for Apply {
    type Params = ();
    const NAME: &'static str = "apply";
    const VERSION: u32 = 1;
    const OUTPUT: Output = Output::Table(&APPLIED);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Upper>(), StageRef::of::<Fit>()];
    fn params(_: &Config) {}
    fn plan(&self, ctx: &Ctx<'_>, _: &()) -> Result<Plan, PipelineError> {
        let mut plan = per_upstream_shard(ctx, Self::NAME, Self::UPSTREAM[0], UPPER_IN)?;
        let fit = upstream_manifest(ctx, Self::NAME, Self::UPSTREAM[1])?;
        let e = &fit.shards["all"];
        for s in &mut plan.shards {
            let dir = Self::UPSTREAM[1].output_dir(ctx);
            s.inputs
                .artifact(MODEL_IN.0, "fit", dir, e.blake3.clone().unwrap());
        }
        Ok(plan)
    }
    fn run(&self, _: &Ctx<'_>, _: &(), s: &PlannedShard) -> Result<ShardOutput, InputError> {
        let w = fs::read_to_string(s.inputs.artifact_dir(MODEL_IN)?.join("weights.txt")).unwrap();
        Ok(out(&format!(
            "{}:{}",
            &w[..8],
            text_of(&s.inputs.read(UPPER_IN)?)
        )))
    }
    fn summary(&self, _: &BTreeMap<String, f64>) -> String {
        "apply".into()
    }
}

struct Setup {
    _dir: tempfile::TempDir,
    data: PathBuf,
    build: PathBuf,
    starts: Arc<Mutex<Vec<usize>>>,
}

fn setup(files: &[(&str, &str)]) -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    fs::create_dir_all(&data).unwrap();
    for (name, text) in files {
        fs::write(data.join(name), text).unwrap();
    }
    Setup {
        build: dir.path().join("build"),
        data,
        _dir: dir,
        starts: Arc::default(),
    }
}

fn graph(s: &Setup, suffix: &str, epochs: usize) -> Graph {
    Graph::new(vec![
        with_params(Source, suffix.to_string()),
        with_params(Upper, ()),
        with_params(
            Fit {
                starts: s.starts.clone(),
            },
            epochs,
        ),
        with_params(Apply, ()),
    ])
    .unwrap()
}

fn run_in(data: &Path, build: &Path, g: &Graph) -> BTreeMap<String, StageReport> {
    let hashes = FileHashes::open(build);
    let ctx = Ctx::new(data.to_path_buf(), build.to_path_buf(), &hashes);
    let reports = runner::run(&ctx, g, &Selection::default(), false, Progress::plain()).unwrap();
    reports.into_iter().map(|r| (r.stage.clone(), r)).collect()
}

fn run(s: &Setup, g: &Graph) -> BTreeMap<String, StageReport> {
    run_in(&s.data, &s.build, g)
}

/// (ran, kept, removed) of each stage, in graph order.
fn counts(r: &BTreeMap<String, StageReport>) -> Vec<(&str, usize, usize, usize)> {
    ["source", "upper", "fit", "apply"]
        .iter()
        .map(|n| (*n, r[*n].ran, r[*n].kept, r[*n].removed))
        .collect()
}

fn applied(build: &Path, id: &str) -> String {
    text_of(&parquet_io::read(&build.join(format!("apply/applied/{id}.parquet"))).unwrap())
}

#[test]
fn unchanged_keys_are_reused_and_an_upstream_change_reruns_what_reads_it() {
    let s = setup(&[("a.txt", "one"), ("b.txt", "two")]);
    let g = graph(&s, "", 5);
    let r = run(&s, &g);
    assert_eq!(
        counts(&r),
        [
            ("source", 2, 0, 0),
            ("upper", 2, 0, 0),
            ("fit", 1, 0, 0),
            ("apply", 2, 0, 0)
        ]
    );
    assert!(applied(&s.build, "a").ends_with(":ONE"));
    let r = run(&s, &g);
    assert!(r.values().all(|r| r.ran == 0), "{:?}", counts(&r));

    fs::write(s.data.join("b.txt"), "three").unwrap();
    let r = run(&s, &g);
    // b's shards rerun; the model, which reads every shard, refits; a's
    // applied shard reruns because the model it reads changed.
    assert_eq!(
        counts(&r),
        [
            ("source", 1, 1, 0),
            ("upper", 1, 1, 0),
            ("fit", 1, 0, 0),
            ("apply", 2, 0, 0)
        ]
    );
    assert!(applied(&s.build, "b").ends_with(":THREE"));
}

#[test]
fn a_removed_input_loses_its_shards_and_a_failure_is_a_row_not_a_stop() {
    let s = setup(&[("a.txt", "one"), ("b.txt", "two"), ("c.txt", "bad bytes")]);
    let g = graph(&s, "", 2);
    let r = run(&s, &g);
    assert_eq!(r["source"].failed.len(), 1, "{:?}", r["source"].failed);
    let f = &r["source"].failed[0];
    assert_eq!((f.shard.as_str(), f.file.as_deref()), ("c", Some("c.txt")));
    assert!(f.message.contains("bad content"), "{}", f.message);
    assert!(s.build.join("source/_failures/failures.parquet").is_file());
    // The other recordings went all the way through.
    assert!(applied(&s.build, "a").ends_with(":ONE") && applied(&s.build, "b").ends_with(":TWO"));
    // An unchanged rerun remembers the failure without redoing it.
    let r = run(&s, &g);
    assert_eq!((r["source"].ran, r["source"].failed.len()), (0, 1));

    fs::remove_file(s.data.join("a.txt")).unwrap();
    let r = run(&s, &g);
    assert_eq!(
        (r["source"].removed, r["upper"].removed, r["apply"].removed),
        (1, 1, 1)
    );
    for p in [
        "source/text/a.parquet",
        "upper/upper/a.parquet",
        "apply/applied/a.parquet",
    ] {
        assert!(!s.build.join(p).exists(), "{p}");
    }
}

#[test]
fn an_artifact_is_fitted_reused_and_refitted_when_its_params_change() {
    let s = setup(&[("a.txt", "one"), ("b.txt", "two")]);
    run(&s, &graph(&s, "", 3));
    let model = s.build.join("fit/model");
    let weights = fs::read(model.join("weights.txt")).unwrap();
    let m: serde_json::Value =
        serde_json::from_slice(&fs::read(s.build.join("fit/_manifest.json")).unwrap()).unwrap();
    let listed = &m["shards"]["all"]["files"];
    assert_eq!(
        listed["weights.txt"]["blake3"].as_str(),
        Some(blake3::hash(&weights).to_hex().as_str())
    );
    assert!(
        !s.build.join("fit/_work").read_dir().unwrap().any(|_| true),
        "work folder left"
    );

    let r = run(&s, &graph(&s, "", 3));
    assert_eq!(r["fit"].ran, 0);
    assert_eq!(*s.starts.lock().unwrap(), [0]);

    // A changed fit param refits and reruns what applies the model, nothing upstream.
    let r = run(&s, &graph(&s, "", 4));
    assert_eq!(
        counts(&r),
        [
            ("source", 0, 2, 0),
            ("upper", 0, 2, 0),
            ("fit", 1, 0, 0),
            ("apply", 2, 0, 0)
        ]
    );
    assert_ne!(fs::read(model.join("weights.txt")).unwrap(), weights);

    // A damaged artifact is refitted, not trusted.
    fs::write(model.join("weights.txt"), "x").unwrap();
    assert_eq!(run(&s, &graph(&s, "", 4))["fit"].ran, 1);
}

/// Run by `a_fit_killed_mid_training_resumes_from_its_checkpoint` in a child
/// process that aborts at its 3rd checkpoint.
#[test]
#[ignore = "run by a_fit_killed_mid_training_resumes_from_its_checkpoint"]
fn crash_mid_fit() {
    let data = PathBuf::from(std::env::var("RUNNER_TEST_DATA").unwrap());
    let build = PathBuf::from(std::env::var("RUNNER_TEST_BUILD").unwrap());
    let s = Setup {
        _dir: tempfile::tempdir().unwrap(),
        data: data.clone(),
        build: build.clone(),
        starts: Arc::default(),
    };
    run_in(&data, &build, &graph(&s, "", 6));
}

#[test]
fn a_fit_killed_mid_training_resumes_from_its_checkpoint() {
    let s = setup(&[("a.txt", "one"), ("b.txt", "two")]);
    let reference = s.build.with_file_name("reference");
    run_in(&s.data, &reference, &graph(&s, "", 6));
    s.starts.lock().unwrap().clear();

    let o = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "crash_mid_fit", "--ignored", "--nocapture"])
        .env("RUNNER_TEST_DATA", &s.data)
        .env("RUNNER_TEST_BUILD", &s.build)
        .env("GESTURE_CRASH_AT", "fit-checkpoint@fit:3")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("aborting at fit-checkpoint"),
        "{err}"
    );
    // Killed mid-fit: upstream complete, a checkpoint, no artifact, nothing listed.
    assert!(s.build.join("upper/upper/b.parquet").is_file());
    let work: Vec<PathBuf> = fs::read_dir(s.build.join("fit/_work"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(work.len(), 1);
    let ckpt: (usize, String) =
        serde_json::from_slice(&fs::read(work[0].join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(ckpt.0, 3);
    assert!(!s.build.join("fit/model").exists());
    let m: serde_json::Value =
        serde_json::from_slice(&fs::read(s.build.join("fit/_manifest.json")).unwrap()).unwrap();
    assert!(m["shards"].as_object().unwrap().is_empty(), "{m}");

    run(&s, &graph(&s, "", 6));
    assert_eq!(
        *s.starts.lock().unwrap(),
        [3],
        "did not resume from the checkpoint"
    );
    for f in [
        "fit/model/weights.txt",
        "fit/_manifest.json",
        "apply/applied/a.parquet",
    ] {
        assert_eq!(
            fs::read(s.build.join(f)).unwrap(),
            fs::read(reference.join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(
        !work[0].exists(),
        "the finished fit's checkpoints were kept"
    );
}

#[test]
fn work_folders_of_stale_keys_are_removed() {
    let s = setup(&[("a.txt", "one")]);
    let stale = s.build.join("fit/_work/0123abcd");
    fs::create_dir_all(&stale).unwrap();
    fs::write(stale.join("checkpoint.json"), "[1, \"x\"]").unwrap();
    run(&s, &graph(&s, "", 2));
    assert!(!stale.exists());
    // The stale checkpoint was not resumed from.
    assert_eq!(*s.starts.lock().unwrap(), [0]);
}

#[test]
fn graphs_with_cycles_or_unknown_upstreams_are_refused() {
    let s = setup(&[]);
    // apply reads fit, which is missing.
    let e = Graph::new(vec![
        with_params(Source, String::new()),
        with_params(Apply, ()),
    ])
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("apply reads stage upper, which is not registered"),
        "{e}"
    );
    let e = Graph::new(vec![
        with_params(Source, String::new()),
        with_params(Source, String::new()),
    ])
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("registered twice"), "{e}");
    // Registered out of order, the graph still runs upstream first.
    let g = Graph::new(vec![
        with_params(Apply, ()),
        with_params(
            Fit {
                starts: s.starts.clone(),
            },
            1,
        ),
        with_params(Upper, ()),
        with_params(Source, String::new()),
    ])
    .unwrap();
    let names: Vec<&str> = g.stages().map(|s| s.name()).collect();
    assert_eq!(names, ["source", "upper", "fit", "apply"]);
}

/// A stage that reads itself: a one-node cycle.
struct Loop;
impl StageDef for Loop {
    type Params = ();
    const NAME: &'static str = "loop";
    const VERSION: u32 = 1;
    const OUTPUT: Output = Output::Table(&TEXT);
    const UPSTREAM: &'static [StageRef] = &[StageRef::of::<Loop>()];
    fn params(_: &Config) {}
    fn plan(&self, _: &Ctx<'_>, _: &()) -> Result<Plan, PipelineError> {
        Ok(Plan::default())
    }
    fn summary(&self, _: &BTreeMap<String, f64>) -> String {
        String::new()
    }
}

#[test]
fn a_cycle_is_named() {
    let e = Graph::new(vec![with_params(Loop, ())])
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("cycle through loop"), "{e}");
}

#[test]
fn the_registry_is_a_dag_whose_tables_name_their_stages() {
    let g = pipeline(&Config::default());
    let names: Vec<&str> = g.stages().map(|s| s.name()).collect();
    assert_eq!(
        names,
        [
            "ingest",
            "segment",
            "motion",
            "motion_stats",
            "dae_model",
            "dae_codes",
            "audio_features",
            "audio_stats",
            "lexicon",
            "align_model",
            "align",
            "embedder",
            "word_embeddings",
            "embedding_stats",
            "text_features",
            "model",
            "model_audio_only",
            "model_text_only",
            "model_no_embedding",
            "ridge",
            "flow",
            "predict",
            "render",
            "fgd_model",
            "evaluate"
        ]
    );
    for s in g.stages() {
        if let Output::Table(t) = s.output() {
            assert_eq!(t.stage, s.name(), "table {}", t.name);
        }
        for u in s.upstream() {
            let pos = |n: &str| names.iter().position(|x| *x == n).unwrap();
            assert!(
                pos(u.name) < pos(s.name()),
                "{} before {}",
                u.name,
                s.name()
            );
        }
    }
    let sel = |until: &str| -> Vec<&str> {
        let sel = Selection {
            until: Some(until.into()),
            only: None,
        };
        g.select(&sel).unwrap().iter().map(|s| s.name()).collect()
    };
    assert_eq!(sel("lexicon"), ["ingest", "segment", "lexicon"]);
    assert_eq!(
        sel("motion_stats"),
        ["ingest", "segment", "motion", "motion_stats"]
    );
    assert_eq!(
        sel("align"),
        ["ingest", "segment", "lexicon", "align_model", "align"]
    );
    assert_eq!(
        sel("dae_codes"),
        [
            "ingest",
            "segment",
            "motion",
            "motion_stats",
            "dae_model",
            "dae_codes"
        ]
    );
    let e = g
        .select(&Selection {
            until: Some("nope".into()),
            only: None,
        })
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unknown stage 'nope'") && e.contains("align_model"),
        "{e}"
    );
    let dot = g.render_dot();
    assert!(
        dot.contains("align_model -> align;") && dot.contains("corpus -> ingest;"),
        "{dot}"
    );
}

/// In memory, as `gesture synthesize` runs: the graph's own stages on corpus
/// files held in memory, reading the fitted stage from the build, make the
/// shards a run on disk makes, write nothing, and leave a supplied output
/// as it was given.
#[test]
fn an_in_memory_run_makes_what_a_run_on_disk_makes_and_writes_nothing() {
    use gesture_pipeline::engine::memory::{self, InMemory};
    let s = setup(&[("a.txt", "one"), ("b.txt", "two")]);
    let g = graph(&s, "!", 5);
    run(&s, &g);
    let listing = |dir: &Path| gesture_pipeline::engine::fsutil::list_files(dir, 8).unwrap();
    let before = listing(&s.build);
    // The fitted stage is read from the build, not run.
    let stages = memory::subgraph(&g, "apply", &Default::default()).unwrap();
    let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["source", "upper", "apply"]);
    let corpus = BTreeMap::from([
        ("a.txt".to_string(), b"one".to_vec()),
        ("c.txt".to_string(), b"three".to_vec()),
    ]);
    let mut mem = InMemory::new(corpus.clone());
    let ran = memory::run(&stages, &s.build, &mut mem).unwrap();
    assert_eq!(ran.seconds.len(), 3);
    let text = |m: &InMemory, stage: &str, id: &str| text_of(m.table(stage, id).unwrap());
    assert_eq!(text(&mem, "apply", "a"), applied(&s.build, "a"));
    let model = &applied(&s.build, "a")[..8];
    assert_eq!(text(&mem, "apply", "c"), format!("{model}:THREE!"));
    assert!(mem.table("apply", "b").is_none());
    assert_eq!(listing(&s.build), before);
    // A supplied output is kept and read downstream; what only it reads is not run.
    let mut mem = InMemory::new(corpus);
    let upper = g.get("upper").unwrap();
    mem.supply(upper, vec![("z".to_string(), out("GIVEN"))]);
    let ran = memory::run(&stages, &s.build, &mut mem).unwrap();
    let ran_names: Vec<&str> = ran.seconds.iter().map(|(n, _)| *n).collect();
    assert_eq!(ran_names, ["apply"]);
    assert_eq!(text(&mem, "apply", "z"), format!("{model}:GIVEN"));
    // A stage that fails says which stage and shard.
    let mut mem = InMemory::new(BTreeMap::from([("d.txt".to_string(), b"bad".to_vec())]));
    let e = memory::run(&stages, &s.build, &mut mem)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("stage source, d") && e.contains("bad content"),
        "{e}"
    );
}
