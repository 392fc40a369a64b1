//! The incremental, crash-safe stage runner.
//!
//! For each stage: plan the shards, compute each shard's key (stage, code
//! version, params hash, input fingerprints), keep shards whose key and file
//! are unchanged, remove shards whose inputs are gone, and make the rest in
//! parallel with rayon. Every shard is written to a temporary file and
//! renamed; the manifest is rewritten atomically after each shard, listing
//! only shards that are complete. A killed run therefore leaves complete
//! files only, and the next run redoes exactly the shards the manifest does
//! not list.

use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;

use gesture_schemas::{
    FORMAT_VERSION, META_FORMAT_VERSION, META_PARAMS_HASH, META_SCHEMA_VERSION, META_STAGE,
    META_STAGE_VERSION, META_TABLE,
};
use gesture_stages::{InputError, Severity, ShardOutput};
use rayon::prelude::*;

use crate::error::PipelineError;
use crate::failures::write_failures;
use crate::faults::crash_point;
use crate::fsutil::{remove_tmp_files, write_atomic, write_atomic_if_changed};
use crate::hashes::blake3_hex;
use crate::lock::BuildLock;
use crate::manifest::{IssueRecord, Manifest, ShardEntry};
use crate::parquet_io;
use crate::progress::Progress;
use crate::stage::{Ctx, PlannedShard, Stage, all_stages, stage_names};

/// Which stages a run covers.
#[derive(Debug, Clone, Default)]
pub struct Selection {
    /// Run every stage up to and including this one.
    pub until: Option<String>,
    /// Run only this stage, on the upstream tables as they are.
    pub only: Option<String>,
}

impl Selection {
    pub fn stages(&self) -> Result<Vec<Box<dyn Stage>>, PipelineError> {
        let all = all_stages();
        let find = |name: &str| {
            all.iter()
                .position(|s| s.name() == name)
                .ok_or_else(|| PipelineError::UnknownStage {
                    name: name.to_string(),
                    known: stage_names(),
                })
        };
        let range = match (&self.only, &self.until) {
            (Some(o), _) => {
                let i = find(o)?;
                i..i + 1
            }
            (None, Some(u)) => 0..find(u)? + 1,
            (None, None) => 0..all.len(),
        };
        Ok(all
            .into_iter()
            .skip(range.start)
            .take(range.len())
            .collect())
    }
}

/// What happened to one stage in a run.
#[derive(Debug, Clone)]
pub struct StageReport {
    pub stage: String,
    pub ran: usize,
    pub kept: usize,
    pub removed: usize,
    /// Shards of the table that failed (this run or an earlier one with the same inputs).
    pub failed: Vec<IssueRecord>,
    /// Every issue in the stage's failures table.
    pub issues: Vec<IssueRecord>,
    pub summary: String,
}

/// Params hash: blake3 of the canonical JSON of the params.
pub fn params_hash(params: &serde_json::Value) -> String {
    blake3_hex(&serde_json::to_vec(params).expect("params serialise"))
}

/// A shard's key: what must match for a stored shard to be reused.
pub fn shard_key(
    stage: &dyn Stage,
    params_hash: &str,
    inputs: &BTreeMap<String, String>,
) -> String {
    let key = serde_json::json!({
        "stage": stage.name(),
        "version": stage.version(),
        "params": params_hash,
        "inputs": inputs,
    });
    blake3_hex(&serde_json::to_vec(&key).expect("key serialises"))
}

/// Whether a stored shard can be kept: same key, and its file still there.
pub fn reusable(entry: &ShardEntry, key: &str, table_dir: &Path) -> bool {
    entry.key == key
        && match &entry.file {
            None => true,
            Some(f) => std::fs::metadata(table_dir.join(f)).is_ok_and(|m| m.len() == entry.bytes),
        }
}

/// Run the selected stages under the build folder's lock.
pub fn run(
    ctx: &Ctx<'_>,
    selection: &Selection,
    wait: bool,
    progress: Progress,
) -> Result<Vec<StageReport>, PipelineError> {
    let stages = selection.stages()?;
    let _lock = BuildLock::acquire(&ctx.build_dir, wait)?;
    if selection.only.is_some() {
        // --only uses the upstream tables as they are: say when they are stale.
        let upstream: Vec<&str> = stages
            .iter()
            .flat_map(|s| s.upstream().iter().copied())
            .collect();
        for st in crate::status::status(ctx) {
            if upstream.contains(&st.stage.as_str()) && st.state != crate::status::State::UpToDate {
                progress.log(&format!(
                    "note: upstream stage {} is not up to date; --only uses its tables as they are (run without --only to update it)",
                    st.stage
                ));
            }
        }
    }
    let mut reports = Vec::new();
    for stage in &stages {
        let report = run_stage(ctx, stage.as_ref(), progress);
        ctx.hashes.save()?;
        reports.push(report?);
    }
    Ok(reports)
}

fn run_stage(
    ctx: &Ctx<'_>,
    stage: &dyn Stage,
    progress: Progress,
) -> Result<StageReport, PipelineError> {
    let table_dir = ctx.table_dir(stage);
    std::fs::create_dir_all(&table_dir).map_err(PipelineError::io(&table_dir))?;
    remove_tmp_files(&table_dir);
    if let Some(dir) = ctx.failures_path(stage).parent() {
        remove_tmp_files(dir);
    }
    let manifest_path = ctx.manifest_path(stage);
    let old = match Manifest::load(&manifest_path) {
        Ok(m) => m,
        Err(e) => {
            // Manifests are written atomically, so this means someone edited
            // it; rebuilding the table is always safe.
            progress.log(&format!("[{}] {e}; rebuilding the table", stage.name()));
            None
        }
    };
    let params = stage.params(ctx.config);
    let phash = params_hash(&params);
    let plan = stage.plan(ctx)?;

    let mut manifest = Manifest {
        format_version: FORMAT_VERSION,
        table: stage.table().name.to_string(),
        schema_version: stage.table().version,
        stage: stage.name().to_string(),
        stage_version: stage.version(),
        params_hash: phash.clone(),
        params,
        shards: BTreeMap::new(),
        warnings: plan.warnings,
    };
    let mut todo: Vec<(&PlannedShard, String)> = Vec::new();
    let planned: BTreeSet<String> = plan.shards.iter().map(|s| s.id.clone()).collect();
    for shard in &plan.shards {
        let key = shard_key(stage, &phash, &shard.inputs);
        match old.as_ref().and_then(|m| m.shards.get(&shard.id)) {
            Some(e) if reusable(e, &key, &table_dir) => {
                manifest.shards.insert(shard.id.clone(), e.clone());
            }
            _ => todo.push((shard, key)),
        }
    }
    let kept = manifest.shards.len();
    let removed: Vec<ShardEntry> = old
        .iter()
        .flat_map(|m| m.shards.iter())
        .filter(|(id, _)| !planned.contains(*id))
        .map(|(_, e)| e.clone())
        .collect();

    // Checkpoint before touching any shard file: from here on the manifest
    // lists only shards whose files are final.
    write_atomic_if_changed(&manifest_path, &manifest.to_json())?;
    for e in &removed {
        if let Some(f) = &e.file {
            let _ = std::fs::remove_file(table_dir.join(f));
        }
    }
    if todo.is_empty() {
        progress.log(&format!(
            "[{}] up to date: {} shards{}",
            stage.name(),
            kept,
            if removed.is_empty() {
                String::new()
            } else {
                format!(", {} removed", removed.len())
            }
        ));
    } else {
        progress.log(&format!(
            "[{}] {} to run, {} up to date, {} removed",
            stage.name(),
            todo.len(),
            kept,
            removed.len()
        ));
    }

    if !todo.is_empty() {
        let refs: Vec<&PlannedShard> = todo.iter().map(|(s, _)| *s).collect();
        stage.prepare(ctx, &plan.shards, &refs, &|line| progress.log(line));
    }
    let bar = progress.stage(stage.name(), todo.len());
    let manifest = Mutex::new(manifest);
    let outcome: Result<(), PipelineError> = todo.par_iter().try_for_each(|(shard, key)| {
        let entry = make_shard(ctx, stage, shard, key, &phash, &table_dir)?;
        bar.shard_done(&shard.id, entry.failed());
        let mut m = manifest.lock().expect("manifest lock");
        m.shards.insert(shard.id.clone(), entry);
        write_atomic(&manifest_path, &m.to_json())?;
        crash_point("manifest-written");
        Ok(())
    });
    bar.finish();
    outcome?;
    let manifest = manifest.into_inner().expect("manifest lock");
    write_atomic_if_changed(&manifest_path, &manifest.to_json())?;

    remove_unlisted_shards(&table_dir, &manifest);
    let issues = manifest.all_issues();
    write_failures(&ctx.failures_path(stage), stage.name(), &issues)?;

    let mut stats: BTreeMap<String, f64> = BTreeMap::new();
    for e in manifest.shards.values() {
        for (k, v) in &e.stats {
            *stats.entry(k.clone()).or_insert(0.0) += v;
        }
    }
    Ok(StageReport {
        stage: stage.name().to_string(),
        ran: todo.len(),
        kept,
        removed: removed.len(),
        failed: issues.iter().filter(|i| i.is_error()).cloned().collect(),
        issues,
        summary: stage.summary(&stats),
    })
}

/// Make one shard: run the stage, write the file, return its manifest entry.
/// Input problems (and panics, which would be bugs) become a failed entry.
fn make_shard(
    ctx: &Ctx<'_>,
    stage: &dyn Stage,
    shard: &PlannedShard,
    key: &str,
    phash: &str,
    table_dir: &Path,
) -> Result<ShardEntry, PipelineError> {
    let result = catch_unwind(AssertUnwindSafe(|| stage.run(ctx, shard))).unwrap_or_else(|panic| {
        let msg = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(InputError::new(format!(
            "internal error (please report): {msg}"
        )))
    });
    let file = format!("{}.parquet", shard.id);
    let path = table_dir.join(&file);
    let failed = |e: InputError| {
        // A shard that used to succeed must not leave its old file behind.
        let _ = std::fs::remove_file(&path);
        ShardEntry {
            key: key.to_string(),
            inputs: shard.inputs.clone(),
            file: None,
            blake3: None,
            bytes: 0,
            rows: 0,
            stats: BTreeMap::new(),
            issues: vec![IssueRecord::new(&shard.id, Severity::Error, None, &e)],
        }
    };
    let ShardOutput {
        batch,
        issues,
        stats,
        metadata,
    } = match result {
        Ok(out) => out,
        Err(e) => return Ok(failed(e)),
    };
    let mut meta = vec![
        (META_TABLE, stage.table().name.to_string()),
        (META_SCHEMA_VERSION, stage.table().version.to_string()),
        (META_FORMAT_VERSION, FORMAT_VERSION.to_string()),
        (META_STAGE, stage.name().to_string()),
        (META_STAGE_VERSION, stage.version().to_string()),
        (META_PARAMS_HASH, phash.to_string()),
    ];
    meta.extend(metadata.iter().map(|(k, v)| (k.as_str(), v.clone())));
    let bytes = match parquet_io::encode(&batch, &meta) {
        Ok(b) => b,
        Err(e) => {
            return Ok(failed(InputError::new(format!(
                "internal: cannot encode Parquet: {e}"
            ))));
        }
    };
    write_atomic(&path, &bytes)?;
    crash_point("shard-renamed");
    Ok(ShardEntry {
        key: key.to_string(),
        inputs: shard.inputs.clone(),
        file: Some(file),
        blake3: Some(blake3_hex(&bytes)),
        bytes: bytes.len() as u64,
        rows: batch.num_rows() as u64,
        stats,
        issues: issues
            .iter()
            .map(|i| IssueRecord::from_issue(&shard.id, i))
            .collect(),
    })
}

/// Shard files the manifest does not list: left by a run killed between a
/// rename and its manifest checkpoint, or by shards that disappeared.
fn remove_unlisted_shards(table_dir: &Path, manifest: &Manifest) {
    let listed: BTreeSet<&str> = manifest
        .shards
        .values()
        .filter_map(|e| e.file.as_deref())
        .collect();
    let Ok(entries) = std::fs::read_dir(table_dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".parquet") && !listed.contains(name.as_str()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
