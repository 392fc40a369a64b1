//! The incremental, crash-safe stage runner.
//!
//! For each selected stage, in graph order: plan the shards, compute each
//! shard's key (stage, code version, params hash, input fingerprints), keep
//! shards whose key and output are unchanged, remove shards whose inputs are
//! gone, and make the rest: table shards in parallel with rayon, an
//! artifact by its stage's fit. Every output is written to a temporary
//! name and renamed; the manifest is rewritten atomically after each shard,
//! listing only outputs that are complete. A killed run therefore leaves
//! complete files only, and the next run redoes exactly what the manifest
//! does not list (a fit resumes from its checkpoints in `_work/<key>/`).

mod artifact;
mod shard;

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Mutex;

use gesture_schemas::FORMAT_VERSION;
use rayon::prelude::*;

use crate::engine::failures::write_failures;
use crate::engine::faults::{crash_point, set_stage};
use crate::engine::fsutil::{remove_tmp_files, write_atomic, write_atomic_if_changed};
use crate::engine::graph::{Graph, Selection};
use crate::engine::lock::BuildLock;
use crate::engine::manifest::{IssueRecord, Manifest, ShardEntry};
use crate::engine::progress::Progress;
use crate::engine::stage::{Ctx, Output, PlannedShard, Stage};
use crate::error::PipelineError;

use crate::engine::keys::{params_hash, reusable, shard_key};
pub use artifact::listing_hash;

/// What happened to one stage in a run.
#[derive(Debug, Clone)]
pub struct StageReport {
    pub stage: String,
    pub ran: usize,
    pub kept: usize,
    pub removed: usize,
    /// Shards that failed (this run or an earlier one with the same inputs).
    pub failed: Vec<IssueRecord>,
    /// Every issue in the stage's failures table.
    pub issues: Vec<IssueRecord>,
    pub summary: String,
}

/// Run the selected stages of `graph` under the build folder's lock.
pub fn run(
    ctx: &Ctx<'_>,
    graph: &Graph,
    selection: &Selection,
    wait: bool,
    progress: Progress,
) -> Result<Vec<StageReport>, PipelineError> {
    let stages = graph.select(selection)?;
    let _lock = BuildLock::acquire(&ctx.build_dir, wait)?;
    if selection.only.is_some() {
        // --only uses the upstream outputs as they are: say when they are stale.
        let upstream: Vec<&str> = stages
            .iter()
            .flat_map(|s| s.upstream().iter().map(|u| u.name))
            .collect();
        for st in crate::engine::status::status(ctx, graph) {
            if upstream.contains(&st.stage.as_str())
                && st.state != crate::engine::status::State::UpToDate
            {
                progress.log(&format!(
                    "note: upstream stage {} is not up to date; --only uses its outputs as they are (run without --only to update it)",
                    st.stage
                ));
            }
        }
    }
    let mut reports = Vec::new();
    for stage in stages {
        set_stage(stage.name());
        let report = run_stage(ctx, stage, progress);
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
    let at = stage.as_ref();
    let output_dir = at.output_dir(ctx);
    let stage_dir = at.dir(ctx);
    std::fs::create_dir_all(&stage_dir).map_err(PipelineError::io(&stage_dir))?;
    if matches!(stage.output(), Output::Table(_)) {
        std::fs::create_dir_all(&output_dir).map_err(PipelineError::io(&output_dir))?;
        remove_tmp_files(&output_dir);
    }
    remove_tmp_files(&stage_dir);
    if let Some(dir) = at.failures_path(ctx).parent() {
        remove_tmp_files(dir);
    }
    let manifest_path = at.manifest_path(ctx);
    let old = match Manifest::load(&manifest_path) {
        Ok(m) => m,
        Err(e) => {
            // Manifests are written atomically, so this means someone edited
            // it; rebuilding the output is always safe.
            progress.log(&format!("[{}] {e}; rebuilding its output", stage.name()));
            None
        }
    };
    let params = stage.params().clone();
    let phash = params_hash(&params);
    let plan = stage.plan(ctx)?;
    if matches!(stage.output(), Output::Artifact(_)) && plan.shards.len() > 1 {
        return Err(PipelineError::Other(format!(
            "internal: stage {} planned {} shards; an artifact stage has at most one",
            stage.name(),
            plan.shards.len()
        )));
    }

    let mut manifest = Manifest {
        format_version: FORMAT_VERSION,
        table: stage.output().name().to_string(),
        schema_version: stage.output().version(),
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
        let key = shard_key(stage, &phash, &shard.inputs.fingerprints());
        match old.as_ref().and_then(|m| m.shards.get(&shard.id)) {
            Some(e) if reusable(e, &key, &output_dir, stage.output()) => {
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

    // Checkpoint before touching any output: from here on the manifest
    // lists only outputs that are final.
    write_atomic_if_changed(&manifest_path, &manifest.to_json())?;
    if matches!(stage.output(), Output::Table(_)) {
        for e in &removed {
            if let Some(f) = &e.file {
                let _ = std::fs::remove_file(output_dir.join(f));
            }
        }
    }
    let keys: Vec<&str> = todo.iter().map(|(_, k)| k.as_str()).collect();
    artifact::remove_stale_work(&at.work_root(ctx), &keys);
    let what = |n: usize| {
        if n == 0 {
            String::new()
        } else {
            format!(", {n} removed")
        }
    };
    if todo.is_empty() {
        progress.log(&format!(
            "[{}] up to date: {} shards{}",
            stage.name(),
            kept,
            what(removed.len())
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

    let bar = progress.stage(stage.name(), todo.len());
    let manifest = Mutex::new(manifest);
    let record = |id: &str, entry: ShardEntry| -> Result<(), PipelineError> {
        bar.shard_done(id, entry.failed());
        let mut m = manifest.lock().expect("manifest lock");
        m.shards.insert(id.to_string(), entry);
        write_atomic(&manifest_path, &m.to_json())?;
        crash_point("manifest-written");
        Ok(())
    };
    let outcome: Result<(), PipelineError> = match stage.output() {
        Output::Table(_) => todo.par_iter().try_for_each(|(shard, key)| {
            let entry = shard::make_shard(ctx, stage, shard, key, &phash, &output_dir)?;
            record(&shard.id, entry)
        }),
        Output::Artifact(_) => todo.iter().try_for_each(|(shard, key)| {
            let entry = artifact::fit(ctx, stage, shard, key, progress)?;
            record(&shard.id, entry)?;
            // The artifact is listed: its checkpoints have served.
            let _ = std::fs::remove_dir_all(at.work_root(ctx).join(key));
            Ok(())
        }),
    };
    bar.finish();
    outcome?;
    let manifest = manifest.into_inner().expect("manifest lock");
    write_atomic_if_changed(&manifest_path, &manifest.to_json())?;

    match stage.output() {
        Output::Table(_) => shard::remove_unlisted_shards(&output_dir, &manifest),
        Output::Artifact(_) => artifact::remove_unlisted(&output_dir, &manifest),
    }
    let issues = manifest.all_issues();
    write_failures(&at.failures_path(ctx), stage.name(), &issues)?;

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
