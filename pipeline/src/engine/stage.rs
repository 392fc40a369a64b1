//! A stage as the engine sees it: a [`StageDef`] (name, code version,
//! [`Output`], typed references to its upstream stages, typed params), bound
//! to its params by [`bind`] into a [`Stage`]. [`StageDef::plan`] lists the
//! shards with their named [`Inputs`] (each input's fingerprint goes into
//! the shard's key); [`StageDef::run`] makes one table shard and
//! [`StageDef::fit`] one artifact. Everything else (keys, skipping, files,
//! manifests, threads) is the runner's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_core::InputError;
use gesture_core::Issue;
use gesture_core::ShardOutput;
use gesture_schemas::TableDef;
use serde::Serialize;

use crate::engine::config::Config;
use crate::engine::hashes::FileHashes;
use crate::engine::manifest::IssueRecord;
use crate::error::PipelineError;

pub use crate::engine::inputs::{ArtifactIn, CorpusIn, Family, Input, InputKind, Inputs, TableIn};

/// What a run needs to know about its surroundings; no config (see [`bind`]).
pub struct Ctx<'a> {
    /// Corpus folder (absolute).
    pub data_dir: PathBuf,
    /// Build folder (absolute).
    pub build_dir: PathBuf,
    pub hashes: &'a FileHashes,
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
    fn as_ref(&self) -> StageRef {
        StageRef {
            name: self.name(),
            output: self.output(),
        }
    }
    /// The params as stored in the manifest and hashed into keys.
    fn params(&self) -> &serde_json::Value;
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

struct Bound<S: StageDef> {
    def: S,
    params: S::Params,
    json: serde_json::Value,
}

/// `def` with the params it takes from `config`.
pub fn bind<S: StageDef>(def: S, config: &Config) -> Box<dyn Stage> {
    with_params(def, S::params(config))
}

/// `def` with explicit params (tests, tools).
pub fn with_params<S: StageDef>(def: S, params: S::Params) -> Box<dyn Stage> {
    let json = serde_json::to_value(&params).expect("params serialise");
    Box::new(Bound { def, params, json })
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
    fn params(&self) -> &serde_json::Value {
        &self.json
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
    match ctx.hashes.hash(&ctx.data_dir.join(rel)) {
        Ok(h) => format!("{rel}:{h}"),
        // Reading it in `run` fails with the reason; the key changes once it is readable.
        Err(e) => format!("{rel}:unreadable:{e}"),
    }
}
