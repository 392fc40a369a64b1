//! Progress: an indicatif bar per stage on a terminal, plain log lines
//! otherwise (CI, pipes, files), all on stderr.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

#[derive(Debug, Clone, Copy)]
pub struct Progress {
    bars: bool,
}

impl Progress {
    /// Bars when stderr is a terminal.
    pub fn auto() -> Self {
        Self {
            bars: std::io::stderr().is_terminal(),
        }
    }

    /// Plain lines always.
    pub fn plain() -> Self {
        Self { bars: false }
    }

    pub fn log(&self, line: &str) {
        eprintln!("{line}");
    }

    pub fn stage(&self, name: &str, total: usize) -> StageProgress {
        let bar = (self.bars && total > 0).then(|| {
            let b = ProgressBar::new(total as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix:>10} [{bar:30}] {pos}/{len} shards, ETA {eta} {msg}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(name.to_string());
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        StageProgress {
            name: name.to_string(),
            total,
            done: AtomicUsize::new(0),
            bar,
            started: Instant::now(),
        }
    }
}

pub struct StageProgress {
    name: String,
    total: usize,
    done: AtomicUsize,
    bar: Option<ProgressBar>,
    started: Instant,
}

impl StageProgress {
    pub fn shard_done(&self, id: &str, failed: bool) {
        let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        let status = if failed { "FAILED" } else { "ok" };
        match &self.bar {
            Some(b) => {
                b.set_message(format!("{id} {status}"));
                b.inc(1);
            }
            None => eprintln!("[{}] {n}/{} {id} {status}", self.name, self.total),
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.total > 0 {
            eprintln!(
                "[{}] ran {} shards in {:.2} s",
                self.name,
                self.total,
                self.started.elapsed().as_secs_f64()
            );
        }
    }
}

/// One training epoch: a bar over its batches with the running loss on a
/// terminal; plain mode prints only the epoch's summary line.
pub struct EpochProgress {
    bar: Option<ProgressBar>,
}

impl Progress {
    pub fn epoch(&self, label: &str, batches: usize) -> EpochProgress {
        let bar = self.bars.then(|| {
            let b = ProgressBar::new(batches as u64);
            b.set_style(
                ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} batches {msg}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.set_prefix(label.to_string());
            b
        });
        EpochProgress { bar }
    }
}

impl EpochProgress {
    pub fn batch(&self, loss: f64) {
        if let Some(b) = &self.bar {
            b.set_message(format!("loss {loss:.5}"));
            b.inc(1);
        }
    }

    /// End the epoch with its summary (printed above the bars, or as a line).
    pub fn finish(&self, line: &str) {
        match &self.bar {
            Some(b) => {
                b.finish_and_clear();
                b.println(line);
            }
            None => eprintln!("{line}"),
        }
    }
}
