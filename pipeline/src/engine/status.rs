//! `gesture status`: which stages are up to date, and why the others are not.

use std::collections::BTreeMap;

use serde_json::Value;

use crate::engine::graph::Graph;
use crate::engine::keys::{params_hash, reusable, shard_key};
use crate::engine::manifest::Manifest;
use crate::engine::stage::{Ctx, Stage};

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum State {
    UpToDate,
    Stale,
    NeverRun,
    /// The stage cannot be planned (missing corpus, missing upstream table).
    Blocked(String),
}

#[derive(Debug, Clone)]
pub struct StageStatus {
    pub stage: String,
    pub state: State,
    pub shards: usize,
    pub failed: usize,
    /// Why the stage is stale, most general first.
    pub reasons: Vec<String>,
}

/// Every stage of `graph`, in graph order; a stage whose upstream is not
/// up to date is stale too, so staleness follows the DAG downstream.
pub fn status(ctx: &Ctx<'_>, graph: &Graph) -> Vec<StageStatus> {
    let mut out: Vec<StageStatus> = Vec::new();
    for stage in graph.stages() {
        let mut st = stage_status(ctx, stage);
        let stale_upstream: Vec<&str> = stage
            .upstream()
            .iter()
            .map(|u| u.name)
            .filter(|u| {
                out.iter()
                    .any(|s| s.stage == *u && s.state != State::UpToDate)
            })
            .collect();
        if !stale_upstream.is_empty() && st.state == State::UpToDate {
            st.state = State::Stale;
        }
        for u in stale_upstream {
            st.reasons
                .insert(0, format!("upstream stage {u} is not up to date"));
        }
        out.push(st);
    }
    out
}

fn stage_status(ctx: &Ctx<'_>, stage: &dyn Stage) -> StageStatus {
    let mut st = StageStatus {
        stage: stage.name().to_string(),
        state: State::UpToDate,
        shards: 0,
        failed: 0,
        reasons: Vec::new(),
    };
    let at = stage.as_ref();
    let manifest = match Manifest::load(&at.manifest_path(ctx)) {
        Ok(Some(m)) => m,
        Ok(None) => {
            st.state = State::NeverRun;
            return st;
        }
        Err(e) => {
            st.state = State::Stale;
            st.reasons.push(e.to_string());
            return st;
        }
    };
    st.shards = manifest.shards.len();
    st.failed = manifest.shards.values().filter(|e| e.failed()).count();
    let params = stage.params();
    let phash = params_hash(params);
    if manifest.stage_version != stage.version() {
        st.reasons.push(format!(
            "code version {} -> {}",
            manifest.stage_version,
            stage.version()
        ));
    }
    if manifest.params_hash != phash {
        let mut changed = Vec::new();
        diff(stage.name(), &manifest.params, params, &mut changed);
        st.reasons
            .push(format!("params changed: {}", changed.join(", ")));
    }
    let plan = match stage.plan(ctx) {
        Ok(p) => p,
        Err(e) => {
            st.state = State::Blocked(e.to_string());
            return st;
        }
    };
    let dir = at.output_dir(ctx);
    let mut shard_reasons = Vec::new();
    for shard in &plan.shards {
        let inputs = shard.inputs.fingerprints();
        let key = shard_key(stage, &phash, &inputs);
        match manifest.shards.get(&shard.id) {
            None => shard_reasons.push(format!("{}: new", shard.id)),
            Some(e) if !reusable(e, &key, &dir, stage.output()) => {
                let changed: Vec<String> = inputs
                    .iter()
                    .filter(|(name, fp)| e.inputs.get(*name) != Some(*fp))
                    .map(|(name, fp)| match fp.split_once(':') {
                        // Corpus inputs are "path:hash"; name the file.
                        Some((path, _)) if e.inputs.contains_key(name) => {
                            format!("{name} {path} changed")
                        }
                        Some((path, _)) => format!("{name} {path} added"),
                        None => format!("{name} changed"),
                    })
                    .chain(
                        e.inputs
                            .keys()
                            .filter(|k| !inputs.contains_key(*k))
                            .map(|k| format!("{k} removed")),
                    )
                    .collect();
                if !changed.is_empty() {
                    shard_reasons.push(format!("{}: {}", shard.id, changed.join(", ")));
                } else if e.key == key {
                    shard_reasons.push(format!("{}: output file missing or altered", shard.id));
                }
            }
            Some(_) => {}
        }
    }
    let planned: Vec<&str> = plan.shards.iter().map(|s| s.id.as_str()).collect();
    for id in manifest
        .shards
        .keys()
        .filter(|id| !planned.contains(&id.as_str()))
    {
        shard_reasons.push(format!("{id}: inputs gone, shard will be removed"));
    }
    const SHOWN: usize = 10;
    let n = shard_reasons.len();
    st.reasons.extend(shard_reasons.into_iter().take(SHOWN));
    if n > SHOWN {
        st.reasons
            .push(format!("... and {} more shards", n - SHOWN));
    }
    if !st.reasons.is_empty() {
        st.state = State::Stale;
    }
    st
}

/// Dotted paths whose values differ between two JSON values.
fn diff(prefix: &str, old: &Value, new: &Value, out: &mut Vec<String>) {
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: BTreeMap<&String, ()> = a.keys().chain(b.keys()).map(|k| (k, ())).collect();
            for k in keys.keys() {
                let null = Value::Null;
                diff(
                    &format!("{prefix}.{k}"),
                    a.get(*k).unwrap_or(&null),
                    b.get(*k).unwrap_or(&null),
                    out,
                );
            }
        }
        _ if old != new => out.push(format!("{prefix} {old} -> {new}")),
        _ => {}
    }
}

/// Text for the terminal.
pub fn render(statuses: &[StageStatus]) -> String {
    let mut s = String::new();
    for st in statuses {
        let state = match &st.state {
            State::UpToDate => "up to date".to_string(),
            State::Stale => "stale".to_string(),
            State::NeverRun => "never run".to_string(),
            State::Blocked(why) => format!("cannot plan: {why}"),
        };
        let failed = if st.failed > 0 {
            format!(", {} failed", st.failed)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:<13} {state} ({} shards{failed})\n",
            st.stage, st.shards
        ));
        for r in &st.reasons {
            s.push_str(&format!("              - {r}\n"));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn param_diff_names_the_changed_keys() {
        let a = serde_json::json!({"fps": 20.0, "split": {"dev": ["a"]}});
        let b = serde_json::json!({"fps": 30.0, "split": {"dev": ["a"]}, "x": true});
        let mut out = Vec::new();
        diff("segment", &a, &b, &mut out);
        assert_eq!(out, ["segment.fps 20.0 -> 30.0", "segment.x null -> true"]);
    }
}
