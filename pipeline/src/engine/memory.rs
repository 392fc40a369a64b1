//! In-memory runs: a stage graph's stages run one after another on corpus
//! files held in memory, their outputs kept in memory, in front of a build
//! folder whose fitted stages they read. `gesture synthesize` runs the
//! registry's stages from the corpus files to `render` this way.
//!
//! The stages are the ones `gesture run` runs, with their own planners:
//! [`Ctx::read_corpus`] serves the in-memory files, the shared planners ask
//! the run's [`MemoryView::manifest`] before the build's manifests, and a
//! shard made in memory reaches the next stage as an
//! [`Input`](super::inputs::Input) holding its batch. Nothing is written;
//! a fit gets no work folder (an empty path: the stages an in-memory run
//! fits, render, keep no checkpoints; the fitted stages are read).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use arrow_array::RecordBatch;
use gesture_core::{InputError, Issue, ShardOutput};

use crate::engine::graph::Graph;
use crate::engine::hashes::FileHashes;
use crate::engine::manifest::{Manifest, ShardEntry};
use crate::engine::progress::Progress;
use crate::engine::stage::{ArtifactOutput, Ctx, FitWork, MemoryView, Output, Stage};
use crate::error::PipelineError;

/// The corpus files and stage outputs of an in-memory run.
#[derive(Default)]
pub struct InMemory {
    corpus: BTreeMap<String, Vec<u8>>,
    made: BTreeMap<&'static str, Made>,
    /// Stages read as built with no shard (fitted models the run leaves out).
    hidden: BTreeSet<&'static str>,
}

/// One stage's output in memory.
struct Made {
    manifest: Manifest,
    tables: BTreeMap<String, Arc<RecordBatch>>,
    artifact: Option<ArtifactOutput>,
}

/// A problem one shard of an in-memory run reported.
#[derive(Debug, Clone)]
pub struct StageIssue {
    pub stage: &'static str,
    pub shard: String,
    pub issue: Issue,
}

impl InMemory {
    /// A run over `corpus` (corpus-relative path -> bytes).
    pub fn new(corpus: BTreeMap<String, Vec<u8>>) -> Self {
        InMemory {
            corpus,
            ..Self::default()
        }
    }

    /// Read stage `name` as built without a shard: planners leave it out.
    pub fn hide(&mut self, name: &'static str) {
        self.hidden.insert(name);
    }

    /// Whether stage `name`'s output is in memory (made, or given by [`Self::supply`]).
    pub fn has(&self, name: &str) -> bool {
        self.made.contains_key(name)
    }

    /// Table shard `id` of stage `name`, made in memory.
    pub fn table(&self, name: &str, id: &str) -> Option<&RecordBatch> {
        self.made
            .get(name)?
            .tables
            .get(&shard_file(id))
            .map(Arc::as_ref)
    }

    /// Stage `name`'s artifact, fitted in memory.
    pub fn artifact(&self, name: &str) -> Option<&ArtifactOutput> {
        self.made.get(name)?.artifact.as_ref()
    }

    /// Give stage `stage`'s table shards instead of running it: a caller's
    /// own way to the same table (synthesis without words, say).
    pub fn supply(&mut self, stage: &dyn Stage, shards: Vec<(String, ShardOutput)>) {
        let mut entries = BTreeMap::new();
        let mut tables = BTreeMap::new();
        for (id, out) in shards {
            let file = shard_file(&id);
            entries.insert(id.clone(), entry(stage, &id, &out, Some(file.clone())));
            tables.insert(file, Arc::new(out.batch));
        }
        let manifest = manifest_of(stage.name(), entries);
        self.made.insert(
            stage.name(),
            Made {
                manifest,
                tables,
                artifact: None,
            },
        );
    }
}

impl MemoryView for InMemory {
    fn corpus_names(&self) -> Vec<String> {
        self.corpus.keys().cloned().collect()
    }

    fn corpus_file(&self, rel: &str) -> Option<&[u8]> {
        self.corpus.get(rel).map(Vec::as_slice)
    }

    /// Its in-memory output's, an empty one for a hidden stage, None to read the build's.
    fn manifest(&self, name: &str) -> Option<Manifest> {
        if let Some(m) = self.made.get(name) {
            return Some(m.manifest.clone());
        }
        self.hidden
            .contains(name)
            .then(|| manifest_of(name, BTreeMap::new()))
    }

    fn batch(&self, name: &str, file: &str) -> Option<Arc<RecordBatch>> {
        self.made.get(name)?.tables.get(file).cloned()
    }
}

fn shard_file(id: &str) -> String {
    format!("{id}.parquet")
}

/// A manifest as planners read it: the shards, nothing else they consult.
fn manifest_of(stage: &str, shards: BTreeMap<String, ShardEntry>) -> Manifest {
    Manifest {
        format_version: 0,
        table: String::new(),
        schema_version: 0,
        stage: stage.to_string(),
        stage_version: 0,
        params_hash: String::new(),
        params: serde_json::Value::Null,
        shards,
        warnings: Vec::new(),
    }
}

fn entry(stage: &dyn Stage, id: &str, out: &ShardOutput, file: Option<String>) -> ShardEntry {
    ShardEntry {
        key: String::new(),
        inputs: BTreeMap::new(),
        // Downstream fingerprints; nothing is cached by them in memory.
        blake3: file
            .as_ref()
            .map(|_| format!("memory:{}/{id}", stage.name())),
        file,
        bytes: 0,
        rows: out.batch.num_rows() as u64,
        stats: out.stats.clone(),
        issues: Vec::new(),
        labels: stage.labels(out),
        files: BTreeMap::new(),
    }
}

/// What an in-memory run did: the shards' issues and each stage's seconds, in order.
#[derive(Debug, Default)]
pub struct Ran {
    pub issues: Vec<StageIssue>,
    pub seconds: Vec<(&'static str, f64)>,
}

/// Make the last of `stages` (a list in graph order) in memory on
/// `memory`'s corpus, reading the fitted stages of `build`: it and the
/// stages of the list it reads, directly or not, except those whose output
/// `memory` already holds. A shard that fails is an error naming its stage.
pub fn run(
    stages: &[&dyn Stage],
    build: &Path,
    memory: &mut InMemory,
) -> Result<Ran, PipelineError> {
    let mut needed = BTreeSet::new();
    let mut todo: Vec<&str> = stages.last().map(|s| s.name()).into_iter().collect();
    while let Some(name) = todo.pop() {
        if memory.has(name) || !needed.insert(name) {
            continue;
        }
        if let Some(s) = stages.iter().find(|s| s.name() == name) {
            todo.extend(s.upstream().iter().map(|u| u.name));
        }
    }
    // Corpus files are hashed from their bytes; the build's hash cache
    // (a file as large as the corpus is long) is not read.
    let hashes = FileHashes::none();
    let mut ran = Ran::default();
    for stage in stages.iter().filter(|s| needed.contains(s.name())) {
        let started = Instant::now();
        let ctx = Ctx {
            data_dir: PathBuf::new(),
            build_dir: build.to_path_buf(),
            hashes: &hashes,
            memory: Some(memory),
        };
        let plan = stage.plan(&ctx)?;
        let failed = |shard: &str, e: InputError| {
            PipelineError::Other(format!("stage {}, {shard}: {e}", stage.name()))
        };
        let mut made = Made {
            manifest: manifest_of(stage.name(), BTreeMap::new()),
            tables: BTreeMap::new(),
            artifact: None,
        };
        for shard in &plan.shards {
            let issues = match stage.output() {
                Output::Table(_) => {
                    let out = stage.run(&ctx, shard).map_err(|e| failed(&shard.id, e))?;
                    let file = shard_file(&shard.id);
                    made.manifest.shards.insert(
                        shard.id.clone(),
                        entry(*stage, &shard.id, &out, Some(file.clone())),
                    );
                    made.tables.insert(file, Arc::new(out.batch));
                    out.issues
                }
                Output::Artifact(_) => {
                    // No checkpoints: the stages of an in-memory run fit
                    // nothing (fitted stages are read from the build).
                    let log = |_: &str| {};
                    let work = FitWork {
                        dir: PathBuf::new(),
                        key: "memory",
                        log: &log,
                        progress: Progress::plain(),
                    };
                    let out = stage
                        .fit(&ctx, shard, &work)
                        .map_err(|e| failed(&shard.id, e))?;
                    let issues = out.issues.clone();
                    made.artifact = Some(out);
                    issues
                }
            };
            ran.issues
                .extend(issues.into_iter().map(|issue| StageIssue {
                    stage: stage.name(),
                    shard: shard.id.clone(),
                    issue,
                }));
        }
        drop(ctx);
        memory.made.insert(stage.name(), made);
        ran.seconds
            .push((stage.name(), started.elapsed().as_secs_f64()));
    }
    Ok(ran)
}

/// The stages an in-memory run of `target` runs, in graph order: `target`
/// and every stage it reads through stages that are not fitted (models,
/// statistics: read from the build) and not in `given` (supplied).
pub fn subgraph<'g>(
    graph: &'g Graph,
    target: &str,
    given: &BTreeSet<&str>,
) -> Result<Vec<&'g dyn Stage>, PipelineError> {
    let mut keep = BTreeSet::new();
    let mut todo = vec![target.to_string()];
    while let Some(name) = todo.pop() {
        let s = graph
            .get(&name)
            .ok_or_else(|| PipelineError::UnknownStage {
                name: name.clone(),
                known: graph.names(),
            })?;
        if keep.insert(s.name()) {
            for u in s.upstream() {
                let up = graph.get(u.name);
                if !given.contains(u.name) && up.is_some_and(|up| !up.fitted()) {
                    todo.push(u.name.to_string());
                }
            }
        }
    }
    Ok(graph.stages().filter(|s| keep.contains(s.name())).collect())
}
