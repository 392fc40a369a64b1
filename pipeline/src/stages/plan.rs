//! The shared planners: one shard per upstream shard, one per recording
//! (its sentences and recordings shards), one over the train split, one
//! over every shard of a table; and reading a corpus file a recordings row
//! names.

use arrow_array::RecordBatch;
use arrow_array::{Array, StringArray};
use gesture_core::InputError;

use super::{ArtifactIn, Ctx, Family, Inputs, Plan, PlannedShard, StageRef, TableIn};
use crate::engine::hashes::blake3_hex;
use crate::engine::manifest::{Manifest, ShardEntry};
use crate::engine::parquet_io;
use crate::error::PipelineError;

/// The label ingest puts on each recordings shard: the recording's split.
pub const SPLIT_LABEL: &str = "split";

/// A recording's sentences and recordings shards, as [`per_recording`] plans them.
pub const SENTENCES: TableIn = TableIn("sentences");
pub const RECORDINGS: TableIn = TableIn("recordings");

/// An upstream stage's manifest (in an in-memory run, its in-memory
/// output's first), or an error saying which stage to run first.
pub fn upstream_manifest(
    ctx: &Ctx<'_>,
    me: &str,
    upstream: StageRef,
) -> Result<Manifest, PipelineError> {
    if let Some(m) = ctx.memory.and_then(|m| m.manifest(upstream.name)) {
        return Ok(m);
    }
    Manifest::load(&upstream.manifest_path(ctx))?.ok_or_else(|| {
        PipelineError::Other(format!(
            "{me} reads {} of stage {}, which has not been built in {}; run `gesture run --until {}` first",
            upstream.output.name(),
            upstream.name,
            ctx.build_dir.display(),
            upstream.name
        ))
    })
}

/// Add the shard `e` of `upstream` as input `name`; false when it failed (no file).
pub fn add_shard(
    inputs: &mut Inputs,
    ctx: &Ctx<'_>,
    name: impl Into<String>,
    upstream: StageRef,
    e: &ShardEntry,
) -> bool {
    let Some(file) = &e.file else {
        return false;
    };
    let path = upstream.output_dir(ctx).join(file);
    let fingerprint = e.blake3.clone().unwrap_or_default();
    match ctx.memory.and_then(|m| m.batch(upstream.name, file)) {
        Some(batch) => inputs.shard_in_memory(name, upstream.name, path, fingerprint, batch),
        None => inputs.shard(name, upstream.name, path, fingerprint),
    }
    true
}

/// Add the one shard (`all`) of a corpus-wide `upstream` as input `name`,
/// or say that its build failed.
pub fn add_corpus_shard(
    ctx: &Ctx<'_>,
    me: &str,
    upstream: StageRef,
    name: TableIn,
    inputs: &mut Inputs,
) -> Result<(), PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    match m.shards.get("all") {
        Some(e) if add_shard(inputs, ctx, name.0, upstream, e) => Ok(()),
        _ => Err(PipelineError::Other(format!(
            "{me} needs {}, whose build failed; see `gesture status`",
            upstream.name
        ))),
    }
}

/// One shard per successful shard of `upstream`, reading it as input `name`.
pub fn per_upstream_shard(
    ctx: &Ctx<'_>,
    me: &str,
    upstream: StageRef,
    name: TableIn,
) -> Result<Plan, PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    let shards = m
        .shards
        .iter()
        .filter_map(|(id, e)| {
            let mut inputs = Inputs::default();
            add_shard(&mut inputs, ctx, name.0, upstream, e).then(|| PlannedShard {
                id: id.clone(),
                inputs,
            })
        })
        .collect();
    Ok(Plan::new(shards))
}

/// One shard per recording that has both a sentences and a recordings
/// shard: inputs `sentences` and `recordings` (the latter names and hashes
/// the recording's corpus files).
pub fn per_recording(
    ctx: &Ctx<'_>,
    me: &str,
    sentences: StageRef,
    recordings: StageRef,
) -> Result<Plan, PipelineError> {
    per_shard_of_all(ctx, me, &[(sentences, SENTENCES), (recordings, RECORDINGS)])
}

/// One shard per id that every `(upstream, input name)` has a successful
/// shard for, reading each as its input name.
pub fn per_shard_of_all(
    ctx: &Ctx<'_>,
    me: &str,
    upstreams: &[(StageRef, TableIn)],
) -> Result<Plan, PipelineError> {
    let manifests = upstreams
        .iter()
        .map(|(u, _)| upstream_manifest(ctx, me, *u))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(first) = manifests.first() else {
        return Ok(Plan::new(Vec::new()));
    };
    let shards = first
        .shards
        .keys()
        .filter_map(|id| {
            let mut inputs = Inputs::default();
            for ((u, name), m) in upstreams.iter().zip(&manifests) {
                if !add_shard(&mut inputs, ctx, name.0, *u, m.shards.get(id)?) {
                    return None;
                }
            }
            Some(PlannedShard {
                id: id.clone(),
                inputs,
            })
        })
        .collect();
    Ok(Plan::new(shards))
}

/// Give every shard of `plan` the fitted artifact of `upstream` as input
/// `name`, when its fit succeeded (else the shards run without it and
/// should say that the artifact is missing).
pub fn add_artifact_to_all(
    ctx: &Ctx<'_>,
    me: &str,
    plan: &mut Plan,
    upstream: StageRef,
    name: ArtifactIn,
) -> Result<(), PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    if let Some(e) = m.shards.get("all").filter(|e| !e.failed()) {
        let fp = e.blake3.clone().unwrap_or_default();
        for s in &mut plan.shards {
            s.inputs
                .artifact(name.0, upstream.name, upstream.output_dir(ctx), fp.clone());
        }
    }
    Ok(())
}

/// The split of a recordings shard: from the manifest's label, or (builds
/// made before labels) from the shard itself.
fn split_of(ctx: &Ctx<'_>, recordings: StageRef, e: &ShardEntry) -> Result<String, PipelineError> {
    if let Some(split) = e.labels.get(SPLIT_LABEL) {
        return Ok(split.clone());
    }
    let Some(f) = &e.file else {
        return Ok(String::new());
    };
    let b = parquet_io::read(&recordings.output_dir(ctx).join(f))?;
    let split = b
        .column_by_name("split")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
    Ok(split
        .filter(|s| s.len() == 1)
        .map(|s| s.value(0).to_string())
        .unwrap_or_default())
}

/// Add the shards of `upstream` whose recording is in `split` as inputs
/// `<prefix>/<recording id>`; returns how many. The split comes from the
/// recordings manifest's labels, so planning opens no shard.
pub fn add_split(
    ctx: &Ctx<'_>,
    me: &str,
    (upstream, recordings): (StageRef, StageRef),
    split: &str,
    family: &Family,
    inputs: &mut Inputs,
) -> Result<usize, PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    let rec = upstream_manifest(ctx, me, recordings)?;
    let mut n = 0;
    for (id, r) in &rec.shards {
        if split_of(ctx, recordings, r)? == split
            && let Some(e) = m.shards.get(id)
            && add_shard(inputs, ctx, family.of(id), upstream, e)
        {
            n += 1;
        }
    }
    Ok(n)
}

/// One shard, `all`, over the train recordings' shards of `upstream`
/// (inputs `<family>/<recording id>`).
pub fn train_split(
    ctx: &Ctx<'_>,
    me: &str,
    (upstream, recordings): (StageRef, StageRef),
    family: &Family,
) -> Result<Plan, PipelineError> {
    let mut inputs = Inputs::default();
    add_split(
        ctx,
        me,
        (upstream, recordings),
        "train",
        family,
        &mut inputs,
    )?;
    Ok(Plan::one(inputs))
}

/// Every successful shard of `upstream` as inputs `<family>/<shard id>` of one shard.
pub fn all_shards(
    ctx: &Ctx<'_>,
    me: &str,
    upstream: StageRef,
    family: &Family,
    inputs: &mut Inputs,
) -> Result<(), PipelineError> {
    let m = upstream_manifest(ctx, me, upstream)?;
    for (id, e) in &m.shards {
        add_shard(inputs, ctx, family.of(id), upstream, e);
    }
    Ok(())
}

/// A corpus file a recordings row names (`{kind}_file`, `{kind}_blake3`),
/// read and checked against the hash ingest recorded; None when the row has none.
pub fn corpus_file(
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
    let bytes = ctx.read_corpus(&file)?;
    if Some(blake3_hex(&bytes)) != text(&format!("{kind}_blake3")) {
        return Err(InputError::new("changed since ingest read it; run again").in_file(&file));
    }
    Ok(Some((file, bytes)))
}

/// A recording's audio, decoded to mono, from its recordings row.
pub fn recording_audio(
    ctx: &Ctx<'_>,
    recordings: &RecordBatch,
) -> Result<(String, Vec<f32>, u32), InputError> {
    let (file, bytes) = corpus_file(ctx, recordings, "audio")?
        .ok_or_else(|| InputError::new("recording has no audio"))?;
    let (samples, rate) = gesture_formats::wav::read_mono(&bytes).map_err(|e| e.in_file(&file))?;
    Ok((file, samples, rate))
}

/// Add artifact `upstream` as input `name` when it was built.
pub fn add_artifact(
    ctx: &Ctx<'_>,
    me: &str,
    upstream: StageRef,
    name: ArtifactIn,
    inputs: &mut Inputs,
) {
    if let Ok(m) = upstream_manifest(ctx, me, upstream)
        && let Some(e) = m.shards.get("all").filter(|e| !e.failed())
    {
        let fp = e.blake3.clone().unwrap_or_default();
        inputs.artifact(name.0, upstream.name, upstream.output_dir(ctx), fp);
    }
}
