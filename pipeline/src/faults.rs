//! Crash injection for the crash-safety tests.
//!
//! `GESTURE_CRASH_AT=<point>:<n>` aborts the process (no unwinding, no
//! cleanup, like `kill -9`) the n-th time execution reaches `point`. Points:
//! `tmp-written` (an atomic write's temporary file is complete, not yet
//! renamed: shards, manifests, failure tables), `shard-renamed` (a shard is
//! in place, the manifest does not list it yet), `manifest-written` (after a
//! manifest checkpoint). Unset, it costs one `OnceLock` read per call.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

static TARGET: OnceLock<Option<(String, u64)>> = OnceLock::new();
static HITS: AtomicU64 = AtomicU64::new(0);

fn target() -> &'static Option<(String, u64)> {
    TARGET.get_or_init(|| {
        let v = std::env::var("GESTURE_CRASH_AT").ok()?;
        let (point, n) = v.rsplit_once(':')?;
        Some((point.to_string(), n.parse().ok()?))
    })
}

/// Abort here if `GESTURE_CRASH_AT` names this point and hit count.
pub fn crash_point(point: &str) {
    if let Some((p, n)) = target()
        && p == point
        && HITS.fetch_add(1, Ordering::SeqCst) + 1 == *n
    {
        eprintln!("GESTURE_CRASH_AT: aborting at {point} #{n}");
        std::process::abort();
    }
}
