//! Content hashes of corpus files, with a cache keyed by size and mtime so
//! that an unchanged corpus is not re-read on every run.
//!
//! The cache lives in `<build>/.cache/file_hashes.json`, outside every
//! manifest, so manifests stay identical across machines and checkouts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::UNIX_EPOCH;

use serde::{Deserialize, Serialize};

use crate::engine::fsutil::write_atomic;
use crate::error::PipelineError;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct Entry {
    size: u64,
    mtime_ns: u128,
    blake3: String,
}

pub struct FileHashes {
    path: PathBuf,
    entries: Mutex<BTreeMap<String, Entry>>,
    dirty: Mutex<bool>,
}

/// blake3 of bytes, hex.
pub fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

impl FileHashes {
    /// An empty cache that is never saved: for in-memory runs, whose corpus
    /// files are hashed from their bytes (`Ctx::corpus_hash`).
    pub fn none() -> Self {
        Self {
            path: PathBuf::new(),
            entries: Mutex::default(),
            dirty: Mutex::new(false),
        }
    }

    pub fn open(build: &Path) -> Self {
        let path = build.join(".cache").join("file_hashes.json");
        // A missing or damaged cache only costs re-hashing.
        let entries = std::fs::read(&path)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or_default();
        Self {
            path,
            entries: Mutex::new(entries),
            dirty: Mutex::new(false),
        }
    }

    /// blake3 of the file at `path`, from the cache when size and mtime match.
    pub fn hash(&self, path: &Path) -> Result<String, PipelineError> {
        let meta = std::fs::metadata(path).map_err(PipelineError::io(path))?;
        let mtime_ns = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        let key = crate::engine::fsutil::absolute(path).display().to_string();
        if let Some(e) = self.entries.lock().expect("hash cache").get(&key)
            && e.size == meta.len()
            && e.mtime_ns == mtime_ns
            && mtime_ns != 0
        {
            return Ok(e.blake3.clone());
        }
        let mut hasher = blake3::Hasher::new();
        hasher.update_mmap(path).map_err(PipelineError::io(path))?;
        let hex = hasher.finalize().to_hex().to_string();
        self.entries.lock().expect("hash cache").insert(
            key,
            Entry {
                size: meta.len(),
                mtime_ns,
                blake3: hex.clone(),
            },
        );
        *self.dirty.lock().expect("hash cache") = true;
        Ok(hex)
    }

    pub fn save(&self) -> Result<(), PipelineError> {
        if !*self.dirty.lock().expect("hash cache") {
            return Ok(());
        }
        let json =
            serde_json::to_vec(&*self.entries.lock().expect("hash cache")).expect("serialisable");
        write_atomic(&self.path, &json)
    }
}
