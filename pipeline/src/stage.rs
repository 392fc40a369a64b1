//! The stage graph: what each stage reads, how its shards are planned and run.
//!
//! A stage declares its name, code version, output table, upstream stages and
//! params; `plan` lists its shards with the fingerprints of exactly the inputs
//! each one reads, and `run` makes one shard by calling the pure stage
//! function in `gesture-stages`. Everything else (keys, skipping, files,
//! manifests, threads) is the runner's.

use std::collections::BTreeMap;
use std::path::PathBuf;

use arrow::array::{Array, StringArray};
use arrow::record_batch::RecordBatch;

use gesture_schemas::{
    AUDIO_FEATURES, AUDIO_STATS, MOTION, MOTION_STATS, RECORDINGS, SENTENCES, TableDef,
};
use gesture_stages::formats::{bvh, wav};
use gesture_stages::tables::ingest::{self, RecordingFiles, RecordingSource, SourceFile};
use gesture_stages::tables::{audio_features, motion_table, segment};
use gesture_stages::{InputError, Severity, ShardOutput};
use rayon::prelude::*;

use crate::align_stage::{AlignStage, LexiconStage};
use crate::config::Config;
use crate::error::PipelineError;
use crate::fsutil::list_files;
use crate::hashes::{FileHashes, blake3_hex};
use crate::manifest::{IssueRecord, Manifest};
use crate::parquet_io;

/// What a run needs to know about its surroundings.
pub struct Ctx<'a> {
    pub config: &'a Config,
    /// Corpus folder (absolute).
    pub data_dir: PathBuf,
    /// Build folder (absolute).
    pub build_dir: PathBuf,
    pub hashes: &'a FileHashes,
}

impl Ctx<'_> {
    pub fn stage_dir(&self, stage: &dyn Stage) -> PathBuf {
        self.build_dir.join(stage.name())
    }

    pub fn table_dir(&self, stage: &dyn Stage) -> PathBuf {
        self.stage_dir(stage).join(stage.table().name)
    }

    pub fn manifest_path(&self, stage: &dyn Stage) -> PathBuf {
        self.table_dir(stage).join("_manifest.json")
    }

    pub fn failures_path(&self, stage: &dyn Stage) -> PathBuf {
        self.stage_dir(stage)
            .join("_failures")
            .join("failures.parquet")
    }
}

/// The input a shard is made from.
#[derive(Debug, Clone)]
pub enum Work {
    /// A recording's corpus files.
    Recording(RecordingFiles),
    /// Shard files of upstream tables, in the order the stage expects them.
    Tables(Vec<PathBuf>),
}

#[derive(Debug, Clone)]
pub struct PlannedShard {
    pub id: String,
    /// Input name -> fingerprint; part of the shard's key.
    pub inputs: BTreeMap<String, String>,
    pub work: Work,
}

#[derive(Debug, Default)]
pub struct Plan {
    pub shards: Vec<PlannedShard>,
    /// Problems that concern no planned shard (e.g. motion without audio).
    pub warnings: Vec<IssueRecord>,
}

pub trait Stage: Sync {
    fn name(&self) -> &'static str;
    /// Code version; bump when the output changes for the same input.
    fn version(&self) -> u32;
    fn table(&self) -> &'static TableDef;
    /// Stages whose tables this one reads.
    fn upstream(&self) -> &'static [&'static str];
    /// This stage's params, as stored in the manifest and hashed into keys.
    fn params(&self, config: &Config) -> serde_json::Value;
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError>;
    /// Once per run, before the stale shards `todo` (never empty) of the
    /// plan `all` run in parallel: corpus-wide work such as training a model.
    fn prepare(
        &self,
        _ctx: &Ctx<'_>,
        _all: &[PlannedShard],
        _todo: &[&PlannedShard],
        _log: &dyn Fn(&str),
    ) {
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError>;
    /// One line about the whole table, from the shards' summed stats.
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String;
}

/// Every stage, in pipeline order.
pub fn all_stages() -> Vec<Box<dyn Stage>> {
    vec![
        Box::new(IngestStage),
        Box::new(SegmentStage),
        Box::new(MotionStage),
        Box::new(MotionStatsStage),
        Box::new(AudioFeaturesStage),
        Box::new(AudioStatsStage),
        Box::new(LexiconStage),
        Box::new(AlignStage::default()),
    ]
}

pub fn stage_names() -> String {
    all_stages()
        .iter()
        .map(|s| s.name())
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("params serialise")
}

/// ingest: corpus files -> recordings.
pub struct IngestStage;

impl IngestStage {
    fn fingerprint(ctx: &Ctx<'_>, rel: &str) -> String {
        match ctx.hashes.hash(&ctx.data_dir.join(rel)) {
            Ok(h) => format!("{rel}:{h}"),
            // Reading it in `run` fails with the reason; the key changes once it is readable.
            Err(e) => format!("{rel}:unreadable:{e}"),
        }
    }
}

impl Stage for IngestStage {
    fn name(&self) -> &'static str {
        "ingest"
    }
    fn version(&self) -> u32 {
        ingest::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &RECORDINGS
    }
    fn upstream(&self) -> &'static [&'static str] {
        &[]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.ingest)
    }

    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        if !ctx.data_dir.is_dir() {
            return Err(PipelineError::NoCorpus {
                path: ctx.data_dir.clone(),
                hint: "; pass --data DIR or set paths.data in the config".into(),
            });
        }
        let files = list_files(&ctx.data_dir, 3)?;
        let found = ingest::discover(&files);
        if found.recordings.is_empty() {
            return Err(PipelineError::Other(format!(
                "no recordings in {}: expected Audio/NAME.wav (GENEA 2020 layout), Training_data/ and \
                 Test_data/ (release root), or NAME.wav files at the top level",
                ctx.data_dir.display()
            )));
        }
        let shards = found
            .recordings
            .into_par_iter()
            .map(|r| {
                let mut inputs = BTreeMap::new();
                inputs.insert("audio".to_string(), Self::fingerprint(ctx, &r.audio));
                for (name, f) in [("motion", &r.motion), ("transcript", &r.transcript)] {
                    if let Some(f) = f {
                        inputs.insert(name.to_string(), Self::fingerprint(ctx, f));
                    }
                }
                PlannedShard {
                    id: r.id.clone(),
                    inputs,
                    work: Work::Recording(r),
                }
            })
            .collect();
        let warnings = found
            .orphans
            .iter()
            .map(|(id, e)| IssueRecord::new(id, Severity::Warning, None, e))
            .collect();
        Ok(Plan { shards, warnings })
    }

    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        let Work::Recording(r) = &shard.work else {
            return Err(InputError::new(
                "internal: ingest shard without recording files",
            ));
        };
        struct Read {
            path: String,
            bytes: Vec<u8>,
            blake3: String,
        }
        let read = |rel: &str, input: &str| -> Result<Read, InputError> {
            let bytes = std::fs::read(ctx.data_dir.join(rel))
                .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(rel))?;
            let blake3 = blake3_hex(&bytes);
            if shard.inputs.get(input).map(String::as_str)
                != Some(format!("{rel}:{blake3}").as_str())
            {
                return Err(InputError::new("file changed during the run; run again").in_file(rel));
            }
            Ok(Read {
                path: rel.to_string(),
                bytes,
                blake3,
            })
        };
        let audio = read(&r.audio, "audio")?;
        let motion = r.motion.as_deref().map(|m| read(m, "motion")).transpose()?;
        let transcript = r
            .transcript
            .as_deref()
            .map(|t| read(t, "transcript"))
            .transpose()?;
        fn src_of(f: &Read) -> SourceFile<'_> {
            SourceFile {
                path: &f.path,
                bytes: &f.bytes,
                blake3: &f.blake3,
            }
        }
        let src = RecordingSource {
            id: &r.id,
            subset: r.subset.as_deref(),
            audio: src_of(&audio),
            motion: motion.as_ref().map(|f| src_of(f)),
            transcript: transcript.as_ref().map(|f| src_of(f)),
        };
        ingest::ingest_recording(&src, &ctx.config.ingest)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        ingest::summary(stats)
    }
}

/// segment: recordings -> sentences.
pub struct SegmentStage;

/// Plan one shard per successful shard of an upstream per-recording table.
fn per_upstream_shard(
    ctx: &Ctx<'_>,
    me: &dyn Stage,
    upstream: &dyn Stage,
) -> Result<Plan, PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    let dir = ctx.table_dir(upstream);
    let shards = m
        .shards
        .iter()
        .filter_map(|(id, e)| {
            let file = e.file.as_ref()?;
            let mut inputs = BTreeMap::new();
            inputs.insert(
                upstream.table().name.to_string(),
                e.blake3.clone().unwrap_or_default(),
            );
            Some(PlannedShard {
                id: id.clone(),
                inputs,
                work: Work::Tables(vec![dir.join(file)]),
            })
        })
        .collect();
    Ok(Plan {
        shards,
        warnings: Vec::new(),
    })
}

/// The upstream shard files of a shard, read.
pub(crate) fn read_upstream(work: &Work) -> Result<Vec<RecordBatch>, InputError> {
    let Work::Tables(paths) = work else {
        return Err(InputError::new("internal: shard without upstream files"));
    };
    paths
        .iter()
        .map(|p| parquet_io::read(p).map_err(|e| InputError::new(e.to_string())))
        .collect()
}

fn read_one(work: &Work) -> Result<RecordBatch, InputError> {
    read_upstream(work)?
        .into_iter()
        .next()
        .ok_or_else(|| InputError::new("internal: no upstream file"))
}

impl Stage for SegmentStage {
    fn name(&self) -> &'static str {
        "segment"
    }
    fn version(&self) -> u32 {
        segment::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &SENTENCES
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["ingest"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.segment)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        per_upstream_shard(ctx, self, &IngestStage)
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        segment::segment(&read_one(&shard.work)?, &ctx.config.segment)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        segment::summary(stats)
    }
}

/// Load an upstream stage's manifest, or say which stage to run first.
pub(crate) fn upstream_manifest(
    ctx: &Ctx<'_>,
    me: &dyn Stage,
    upstream: &dyn Stage,
) -> Result<Manifest, PipelineError> {
    Manifest::load(&ctx.manifest_path(upstream))?.ok_or_else(|| {
        PipelineError::Other(format!(
            "{} reads table {} of stage {}, which has not been built in {}; run `gesture run --until {}` first",
            me.name(),
            upstream.table().name,
            upstream.name(),
            ctx.build_dir.display(),
            upstream.name()
        ))
    })
}

/// One shard per recording that has both a sentences and a recordings shard:
/// inputs `sentences` and `recordings` (the latter names and hashes the
/// recording's corpus files), in that order in the work.
pub(crate) fn per_sentences_and_recording(
    ctx: &Ctx<'_>,
    me: &dyn Stage,
) -> Result<Plan, PipelineError> {
    let sentences = upstream_manifest(ctx, me, &SegmentStage)?;
    let recordings = upstream_manifest(ctx, me, &IngestStage)?;
    let (sdir, rdir) = (ctx.table_dir(&SegmentStage), ctx.table_dir(&IngestStage));
    let shards = sentences
        .shards
        .iter()
        .filter_map(|(id, s)| {
            let r = recordings.shards.get(id)?;
            let (sf, rf) = (s.file.as_ref()?, r.file.as_ref()?);
            let mut inputs = BTreeMap::new();
            inputs.insert(
                "sentences".to_string(),
                s.blake3.clone().unwrap_or_default(),
            );
            inputs.insert(
                "recordings".to_string(),
                r.blake3.clone().unwrap_or_default(),
            );
            Some(PlannedShard {
                id: id.clone(),
                inputs,
                work: Work::Tables(vec![sdir.join(sf), rdir.join(rf)]),
            })
        })
        .collect();
    Ok(Plan {
        shards,
        warnings: Vec::new(),
    })
}

/// A corpus file a recordings row names (`{kind}_file`, `{kind}_blake3`),
/// read and checked against the hash ingest recorded; None when the row has none.
pub(crate) fn corpus_file(
    ctx: &Ctx<'_>,
    recordings: &RecordBatch,
    kind: &str,
) -> Result<Option<(String, Vec<u8>)>, InputError> {
    let text = |name: &str| {
        recordings
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<StringArray>())
            .and_then(|c| (c.len() == 1 && !c.is_null(0)).then(|| c.value(0).to_string()))
    };
    let Some(file) = text(&format!("{kind}_file")) else {
        return Ok(None);
    };
    let bytes = std::fs::read(ctx.data_dir.join(&file))
        .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(&file))?;
    if Some(blake3_hex(&bytes)) != text(&format!("{kind}_blake3")) {
        return Err(InputError::new("changed since ingest read it; run again").in_file(&file));
    }
    Ok(Some((file, bytes)))
}

/// Ids of the recordings in the train split, from the recordings shards.
fn train_ids(ctx: &Ctx<'_>, recordings: &Manifest) -> Result<Vec<String>, PipelineError> {
    let dir = ctx.table_dir(&IngestStage);
    let mut ids = Vec::new();
    for (id, e) in &recordings.shards {
        let Some(f) = &e.file else { continue };
        let b = parquet_io::read(&dir.join(f))?;
        let split = b
            .column_by_name("split")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
        if split.is_some_and(|s| s.len() == 1 && s.value(0) == "train") {
            ids.push(id.clone());
        }
    }
    Ok(ids)
}

/// One shard, `all`, over the train recordings' shards of `upstream`.
fn train_split_aggregate(
    ctx: &Ctx<'_>,
    me: &dyn Stage,
    upstream: &dyn Stage,
) -> Result<Plan, PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    let recordings = upstream_manifest(ctx, me, &IngestStage)?;
    let dir = ctx.table_dir(upstream);
    let mut inputs = BTreeMap::new();
    let mut paths = Vec::new();
    for id in train_ids(ctx, &recordings)? {
        if let Some(e) = m.shards.get(&id)
            && let Some(f) = &e.file
        {
            inputs.insert(
                format!("{}/{id}", upstream.table().name),
                e.blake3.clone().unwrap_or_default(),
            );
            paths.push(dir.join(f));
        }
    }
    Ok(Plan {
        shards: vec![PlannedShard {
            id: "all".into(),
            inputs,
            work: Work::Tables(paths),
        }],
        warnings: Vec::new(),
    })
}

fn stats_summary(stats: &BTreeMap<String, f64>) -> String {
    format!(
        "normalisation statistics over {} train frames",
        stats.get("frames").copied().unwrap_or(0.0)
    )
}

/// motion: sentences + recordings + the BVH file -> motion.
pub struct MotionStage;

impl Stage for MotionStage {
    fn name(&self) -> &'static str {
        "motion"
    }
    fn version(&self) -> u32 {
        motion_table::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &MOTION
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["segment", "ingest"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.motion)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        per_sentences_and_recording(ctx, self)
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        let tables = read_upstream(&shard.work)?;
        let Some((file, bytes)) = corpus_file(ctx, &tables[1], "motion")? else {
            return motion_table::motion_table(&tables[0], None, &ctx.config.motion);
        };
        let b = bvh::parse(&String::from_utf8_lossy(&bytes)).map_err(|e| e.in_file(&file))?;
        motion_table::motion_table(&tables[0], Some(&b), &ctx.config.motion)
            .map_err(|e| e.in_file(&file))
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        motion_table::summary(stats)
    }
}

/// motion_stats: the training split's motion -> per-dimension mean and std.
pub struct MotionStatsStage;

impl Stage for MotionStatsStage {
    fn name(&self) -> &'static str {
        "motion_stats"
    }
    fn version(&self) -> u32 {
        motion_table::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &MOTION_STATS
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["motion", "ingest"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.motion.joints)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        train_split_aggregate(ctx, self, &MotionStage)
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        motion_table::motion_stats(&read_upstream(&shard.work)?, &ctx.config.motion.joints)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        stats_summary(stats)
    }
}

/// audio_features: sentences + recordings + the WAV file -> audio_features.
pub struct AudioFeaturesStage;

impl Stage for AudioFeaturesStage {
    fn name(&self) -> &'static str {
        "audio_features"
    }
    fn version(&self) -> u32 {
        audio_features::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &AUDIO_FEATURES
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["segment", "ingest"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.audio_features)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        per_sentences_and_recording(ctx, self)
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        let tables = read_upstream(&shard.work)?;
        let (file, bytes) = corpus_file(ctx, &tables[1], "audio")?
            .ok_or_else(|| InputError::new("recording has no audio"))?;
        let (samples, rate) = wav::read_mono(&bytes).map_err(|e| e.in_file(&file))?;
        drop(bytes);
        audio_features::audio_table(&tables[0], &samples, rate, &ctx.config.audio_features)
            .map_err(|e| e.in_file(&file))
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        audio_features::summary(stats)
    }
}

/// audio_stats: the training split's audio features -> per-dimension mean and std.
pub struct AudioStatsStage;

impl Stage for AudioStatsStage {
    fn name(&self) -> &'static str {
        "audio_stats"
    }
    fn version(&self) -> u32 {
        audio_features::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &AUDIO_STATS
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["audio_features", "ingest"]
    }
    fn params(&self, _config: &Config) -> serde_json::Value {
        serde_json::Value::Null
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        train_split_aggregate(ctx, self, &AudioFeaturesStage)
    }
    fn run(&self, _ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        audio_features::audio_stats(&read_upstream(&shard.work)?)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        stats_summary(stats)
    }
}
