//! Errors that stop a command (as opposed to per-shard failures, which are
//! recorded in the stage's `_failures` table and do not stop the run).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("config {origin}: {message}")]
    Config { origin: String, message: String },
    #[error("{}: {message}", path.display())]
    Parquet { path: PathBuf, message: String },
    #[error("{}: unreadable manifest: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    #[error(
        "another gesture run is using the build folder {} (lock file {}); wait for it to finish, or pass --wait",
        build.display(),
        build.join(".lock").display()
    )]
    Busy { build: PathBuf },
    #[error("corpus folder {} not found{hint}", path.display())]
    NoCorpus { path: PathBuf, hint: String },
    #[error("unknown stage '{name}'; stages are: {known}")]
    UnknownStage { name: String, known: String },
    #[error("{0}")]
    Other(String),
}

impl PipelineError {
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| PipelineError::Io { path, source }
    }
}
