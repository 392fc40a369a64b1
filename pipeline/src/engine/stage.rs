//! A stage as the engine sees it: a [`StageDef`] (name, code version,
//! [`Output`], typed references to its upstream stages, typed params), bound
//! to its params by [`bind`] into a [`Stage`]. [`StageDef::plan`] lists the
//! shards with their named [`Inputs`] (each input's fingerprint goes into
//! the shard's key); [`StageDef::run`] makes one table shard and
//! [`StageDef::fit`] one artifact. Everything else (keys, skipping, files,
//! manifests, threads) is the runner's. The same stages run in memory
//! (`engine::memory`): a [`Stage`] binds again to the params a build's
//! manifest stores ([`Stage::rebind`]), and [`StageDef::FITTED`] marks the
//! stages such a run reads from the build.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_core::InputError;
use gesture_core::Issue;
use gesture_core::ShardOutput;
use gesture_schemas::TableDef;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::engine::config::Config;
use crate::engine::hashes::FileHashes;
use crate::engine::manifest::IssueRecord;
use crate::error::PipelineError;

pub use crate::engine::inputs::{ArtifactIn, CorpusIn, Family, Input, InputKind, Inputs, TableIn};

/// What a run needs to know about its surroundings; no config (see [`bind`]).
///
/// Stages read corpus files through it ([`Ctx::read_corpus`]), never from
/// `data_dir` directly, so that an in-memory run ([`InMemory`]) can hand
/// them files that are on no disk.
pub struct Ctx<'a> {
    /// Corpus folder (absolute).
    pub data_dir: PathBuf,
    /// Build folder (absolute).
    pub build_dir: PathBuf,
    pub hashes: &'a FileHashes,
    /// An in-memory run: its corpus files and the outputs made so far, in
    /// front of the build folder (whose fitted stages it reads).
    pub memory: Option<&'a dyn MemoryView>,
}

/// What an in-memory run holds, as planners and readers ask for it
/// (`engine::memory::InMemory` implements it).
pub trait MemoryView: Sync {
    /// Its corpus files' names, relative to the corpus.
    fn corpus_names(&self) -> Vec<String>;
    fn corpus_file(&self, rel: &str) -> Option<&[u8]>;
    /// The manifest planners read for stage `stage`; None to read the build's.
    fn manifest(&self, stage: &str) -> Option<crate::engine::manifest::Manifest>;
    /// Shard file `file` of stage `stage`'s table, made in memory.
    fn batch(&self, stage: &str, file: &str) -> Option<std::sync::Arc<arrow_array::RecordBatch>>;
}

impl<'a> Ctx<'a> {
    /// A run over the corpus folder `data_dir` into the build folder `build_dir`.
    pub fn new(data_dir: PathBuf, build_dir: PathBuf, hashes: &'a FileHashes) -> Self {
        Ctx {
            data_dir,
            build_dir,
            hashes,
            memory: None,
        }
    }

    /// Every corpus file, relative to the corpus folder (`/`-separated),
    /// down to `max_depth` folders.
    pub fn corpus_files(&self, max_depth: usize) -> Result<Vec<String>, PipelineError> {
        match self.memory {
            Some(m) => Ok(m.corpus_names()),
            None => crate::engine::fsutil::list_files(&self.data_dir, max_depth),
        }
    }

    /// Whether corpus file `rel` exists.
    pub fn has_corpus_file(&self, rel: &str) -> bool {
        match self.memory {
            Some(m) => m.corpus_file(rel).is_some(),
            None => self.data_dir.join(rel).is_file(),
        }
    }

    /// Corpus file `rel`'s bytes; the error names it.
    pub fn read_corpus(&self, rel: &str) -> Result<Vec<u8>, InputError> {
        let cannot = |e: String| InputError::new(format!("cannot read: {e}")).in_file(rel);
        match self.memory {
            Some(m) => m
                .corpus_file(rel)
                .map(<[u8]>::to_vec)
                .ok_or_else(|| cannot("not among the files given".into())),
            None => std::fs::read(self.data_dir.join(rel)).map_err(|e| cannot(e.to_string())),
        }
    }

    /// Corpus file `rel` as UTF-8 text; the error names it.
    pub fn read_corpus_text(&self, rel: &str) -> Result<String, InputError> {
        String::from_utf8(self.read_corpus(rel)?)
            .map_err(|_| InputError::new("cannot read: not valid UTF-8 text").in_file(rel))
    }

    /// The blake3 of corpus file `rel` (cached on disk), or why it cannot be read.
    pub fn corpus_hash(&self, rel: &str) -> Result<String, String> {
        match self.memory {
            Some(m) => m
                .corpus_file(rel)
                .map(crate::engine::hashes::blake3_hex)
                .ok_or_else(|| "not among the files given".to_string()),
            None => self
                .hashes
                .hash(&self.data_dir.join(rel))
                .map_err(|e| e.to_string()),
        }
    }
}

/// A fitted artifact: a folder of files a stage writes as one unit.
#[derive(Debug, PartialEq, Eq)]
pub struct ArtifactDef {
    /// Folder name under the stage's folder.
    pub name: &'static str,
    /// Format version of the files; bumped with any change of their meaning.
    pub version: u32,
    pub doc: &'static str,
}

/// What a stage writes.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    /// One Parquet shard per planned shard, in `<build>/<stage>/<table>/`.
    Table(&'static TableDef),
    /// One folder, `<build>/<stage>/<artifact>/`, from the stage's only shard.
    Artifact(&'static ArtifactDef),
}

/// Outputs are the same when of the same kind, name and version.
impl PartialEq for Output {
    fn eq(&self, other: &Self) -> bool {
        let kind = |o: &Output| matches!(o, Output::Table(_));
        kind(self) == kind(other)
            && self.name() == other.name()
            && self.version() == other.version()
    }
}

impl Eq for Output {}

impl Output {
    pub fn name(&self) -> &'static str {
        match self {
            Output::Table(t) => t.name,
            Output::Artifact(a) => a.name,
        }
    }

    pub fn version(&self) -> u32 {
        match self {
            Output::Table(t) => t.version,
            Output::Artifact(a) => a.version,
        }
    }
}

/// A typed reference to another stage: its name and where its output lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageRef {
    pub name: &'static str,
    pub output: Output,
}

impl StageRef {
    pub const fn of<S: StageDef>() -> Self {
        StageRef {
            name: S::NAME,
            output: S::OUTPUT,
        }
    }

    pub fn dir(&self, ctx: &Ctx<'_>) -> PathBuf {
        ctx.build_dir.join(self.name)
    }

    /// The table folder, or the artifact folder.
    pub fn output_dir(&self, ctx: &Ctx<'_>) -> PathBuf {
        self.dir(ctx).join(self.output.name())
    }

    /// Tables keep their manifest inside the table folder; an artifact,
    /// which is replaced as a whole, beside its folder.
    pub fn manifest_path(&self, ctx: &Ctx<'_>) -> PathBuf {
        self.manifest_in(&ctx.build_dir)
    }

    /// [`Self::manifest_path`] in build folder `build`.
    pub fn manifest_in(&self, build: &Path) -> PathBuf {
        let dir = build.join(self.name);
        match self.output {
            Output::Table(_) => dir.join(self.output.name()).join("_manifest.json"),
            Output::Artifact(_) => dir.join("_manifest.json"),
        }
    }

    pub fn failures_path(&self, ctx: &Ctx<'_>) -> PathBuf {
        self.dir(ctx).join("_failures").join("failures.parquet")
    }

    /// Checkpoints of unfinished fits, one folder per shard key.
    pub fn work_root(&self, ctx: &Ctx<'_>) -> PathBuf {
        self.dir(ctx).join("_work")
    }
}

#[derive(Debug, Clone)]
pub struct PlannedShard {
    pub id: String,
    /// Everything the shard reads, by name; the fingerprints make its key.
    pub inputs: Inputs,
}

#[derive(Debug, Default)]
pub struct Plan {
    pub shards: Vec<PlannedShard>,
    /// Problems that concern no planned shard (e.g. motion without audio).
    pub warnings: Vec<IssueRecord>,
}

impl Plan {
    /// A plan of `shards`, without warnings.
    pub fn new(shards: Vec<PlannedShard>) -> Self {
        Plan {
            shards,
            warnings: Vec::new(),
        }
    }

    /// One shard, `all`, reading `inputs`: a stage over the whole corpus.
    pub fn one(inputs: Inputs) -> Self {
        Plan::new(vec![PlannedShard {
            id: "all".into(),
            inputs,
        }])
    }
}

/// A fitted artifact's files (name -> bytes), written by the runner as one
/// atomic folder, plus what the runner reports about it.
#[derive(Debug, Clone, Default)]
pub struct ArtifactOutput {
    pub files: BTreeMap<String, Vec<u8>>,
    pub issues: Vec<Issue>,
    pub stats: BTreeMap<String, f64>,
    /// Wall-clock seconds by phase: printed and written to the stage's
    /// `_timings.json`, never into the artifact (whose bytes are deterministic).
    pub timings: BTreeMap<String, f64>,
}

impl ArtifactOutput {
    /// `files` and `stats`, with no issues, and the wall-clock seconds since
    /// `started` as `timing` (e.g. `training_s`) for the `_timings.json` sidecar.
    pub fn timed(
        files: BTreeMap<String, Vec<u8>>,
        stats: BTreeMap<String, f64>,
        timing: &str,
        started: std::time::Instant,
    ) -> Self {
        let seconds = started.elapsed().as_secs_f64();
        ArtifactOutput {
            files,
            issues: Vec::new(),
            stats,
            timings: BTreeMap::from([(timing.to_string(), seconds)]),
        }
    }
}

/// The work folder of one fit: checkpoints survive a kill and are removed
/// once the artifact is in place (or its key goes stale).
pub struct FitWork<'a> {
    pub dir: PathBuf,
    /// The shard's key (recorded in artifacts that name their provenance).
    pub key: &'a str,
    pub log: &'a (dyn Fn(&str) + Sync),
    /// Bars or plain lines, as the run chose (for training epochs).
    pub progress: crate::engine::progress::Progress,
}

impl FitWork<'_> {
    /// A checkpoint file written by an earlier, interrupted fit of the same key.
    pub fn load(&self, name: &str) -> Option<Vec<u8>> {
        std::fs::read(self.dir.join(name)).ok()
    }

    /// Write a checkpoint file atomically.
    pub fn save(&self, name: &str, bytes: &[u8]) -> Result<(), InputError> {
        crate::engine::fsutil::write_atomic(&self.dir.join(name), bytes)
            .map_err(|e| InputError::new(format!("writing a checkpoint: {e}")))?;
        crate::engine::faults::crash_point("fit-checkpoint");
        Ok(())
    }
}

/// A stage, typed: its params are extracted from the config by [`bind`].
pub trait StageDef: Send + Sync + 'static {
    type Params: Serialize + Send + Sync;
    const NAME: &'static str;
    /// Code version; bump when the output changes for the same input.
    const VERSION: u32;
    const OUTPUT: Output;
    /// The stages whose outputs this one reads.
    const UPSTREAM: &'static [StageRef];
    /// The output is learned from the training split (a model, a statistic):
    /// an in-memory run reads it from the build rather than making it anew.
    const FITTED: bool = false;

    /// This stage's params: all of the config its code may read.
    fn params(config: &Config) -> Self::Params;
    fn plan(&self, ctx: &Ctx<'_>, params: &Self::Params) -> Result<Plan, PipelineError>;
    /// Make one table shard.
    fn run(
        &self,
        _ctx: &Ctx<'_>,
        _params: &Self::Params,
        _shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        Err(InputError::new(format!(
            "internal: stage {} writes no table",
            Self::NAME
        )))
    }
    /// Fit the artifact of the stage's one shard.
    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        _params: &Self::Params,
        _shard: &PlannedShard,
        _work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        Err(InputError::new(format!(
            "internal: stage {} fits no artifact",
            Self::NAME
        )))
    }
    /// Facts about a shard that downstream planners read from the manifest
    /// (e.g. a recording's split), without opening the shard.
    fn labels(&self, _out: &ShardOutput) -> BTreeMap<String, String> {
        BTreeMap::new()
    }
    /// One line about the whole output, from the shards' summed stats.
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String;
}

/// A stage bound to its params, as the runner sees it.
pub trait Stage: Sync {
    fn name(&self) -> &'static str;
    fn version(&self) -> u32;
    fn output(&self) -> Output;
    fn upstream(&self) -> &'static [StageRef];
    /// See [`StageDef::FITTED`].
    fn fitted(&self) -> bool;
    fn as_ref(&self) -> StageRef {
        StageRef {
            name: self.name(),
            output: self.output(),
        }
    }
    /// The params as stored in the manifest and hashed into keys.
    fn params(&self) -> &serde_json::Value;
    /// The same stage bound to `params` (as a manifest stores them): how
    /// an in-memory run takes the params a build ran with.
    fn rebind(&self, params: &serde_json::Value) -> Result<Box<dyn Stage>, String>;
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError>;
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError>;
    fn fit(
        &self,
        ctx: &Ctx<'_>,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError>;
    fn labels(&self, out: &ShardOutput) -> BTreeMap<String, String>;
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String;
}

type Rebind = fn(&serde_json::Value) -> Result<Box<dyn Stage>, String>;

struct Bound<S: StageDef> {
    def: S,
    params: S::Params,
    json: serde_json::Value,
    /// None for stages bound by [`with_params`] (tests, tools).
    rebind: Option<Rebind>,
}

/// `def` with the params it takes from `config`.
pub fn bind<S: StageDef + Default>(def: S, config: &Config) -> Box<dyn Stage>
where
    S::Params: DeserializeOwned,
{
    rebindable(def, S::params(config))
}

fn rebindable<S: StageDef + Default>(def: S, params: S::Params) -> Box<dyn Stage>
where
    S::Params: DeserializeOwned,
{
    let json = serde_json::to_value(&params).expect("params serialise");
    let rebind: Rebind = |json| {
        let params = serde_json::from_value(json.clone()).map_err(|e| e.to_string())?;
        Ok(rebindable(S::default(), params))
    };
    Box::new(Bound {
        def,
        params,
        json,
        rebind: Some(rebind),
    })
}

/// `def` with explicit params (tests, tools).
pub fn with_params<S: StageDef>(def: S, params: S::Params) -> Box<dyn Stage> {
    let json = serde_json::to_value(&params).expect("params serialise");
    Box::new(Bound {
        def,
        params,
        json,
        rebind: None,
    })
}

impl<S: StageDef> Stage for Bound<S> {
    fn name(&self) -> &'static str {
        S::NAME
    }
    fn version(&self) -> u32 {
        S::VERSION
    }
    fn output(&self) -> Output {
        S::OUTPUT
    }
    fn upstream(&self) -> &'static [StageRef] {
        S::UPSTREAM
    }
    fn fitted(&self) -> bool {
        S::FITTED
    }
    fn params(&self) -> &serde_json::Value {
        &self.json
    }
    fn rebind(&self, params: &serde_json::Value) -> Result<Box<dyn Stage>, String> {
        let rebind = self
            .rebind
            .ok_or_else(|| format!("stage {} was bound for a test", S::NAME))?;
        rebind(params)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        self.def.plan(ctx, &self.params)
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        self.def.run(ctx, &self.params, shard)
    }
    fn fit(
        &self,
        ctx: &Ctx<'_>,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        self.def.fit(ctx, &self.params, shard, work)
    }
    fn labels(&self, out: &ShardOutput) -> BTreeMap<String, String> {
        self.def.labels(out)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        self.def.summary(stats)
    }
}

/// The corpus file at `rel`, by path and content hash: a corpus input's fingerprint.
pub fn corpus_fingerprint(ctx: &Ctx<'_>, rel: &str) -> String {
    match ctx.corpus_hash(rel) {
        Ok(h) => format!("{rel}:{h}"),
        // Reading it in `run` fails with the reason; the key changes once it is readable.
        Err(e) => format!("{rel}:unreadable:{e}"),
    }
}
