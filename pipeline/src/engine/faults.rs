//! Crash injection for the crash-safety tests.
//!
//! `GESTURE_CRASH_AT=<point>[@<stage>]:<n>` aborts the process (no
//! unwinding, no cleanup, like `kill -9`) the n-th time execution reaches
//! `point` (while stage `<stage>` runs, when given). Points: `tmp-written`
//! (an atomic write's temporary file or folder is complete, not yet
//! renamed: shards, artifacts, manifests, failure tables, checkpoints),
//! `shard-renamed` (a shard or artifact is in place, the manifest does not
//! list it yet), `manifest-written` (after a manifest checkpoint),
//! `fit-checkpoint` (a fit has saved a checkpoint), `fit-step` (a training
//! step is done: mid-epoch, between checkpoints). Unset, it costs one
//! `OnceLock` read per call.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

struct Target {
    point: String,
    stage: Option<String>,
    n: u64,
}

static TARGET: OnceLock<Option<Target>> = OnceLock::new();
static HITS: AtomicU64 = AtomicU64::new(0);
static STAGE: Mutex<String> = Mutex::new(String::new());

fn target() -> &'static Option<Target> {
    TARGET.get_or_init(|| {
        let v = std::env::var("GESTURE_CRASH_AT").ok()?;
        let (point, n) = v.rsplit_once(':')?;
        let (point, stage) = match point.split_once('@') {
            Some((p, s)) => (p, Some(s.to_string())),
            None => (point, None),
        };
        Some(Target {
            point: point.to_string(),
            stage,
            n: n.parse().ok()?,
        })
    })
}

/// The stage now running, for stage-qualified crash points.
pub fn set_stage(name: &str) {
    if target().is_some() {
        *STAGE.lock().expect("crash stage") = name.to_string();
    }
}

/// Abort here if `GESTURE_CRASH_AT` names this point (and stage) and hit count.
pub fn crash_point(point: &str) {
    let Some(t) = target() else {
        return;
    };
    if t.point != point {
        return;
    }
    if let Some(s) = &t.stage
        && *STAGE.lock().expect("crash stage") != *s
    {
        return;
    }
    if HITS.fetch_add(1, Ordering::SeqCst) + 1 == t.n {
        eprintln!("GESTURE_CRASH_AT: aborting at {point} #{}", t.n);
        std::process::abort();
    }
}
