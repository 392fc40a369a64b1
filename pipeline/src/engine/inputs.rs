//! A planned shard's inputs: one map from name to what the input is (a
//! corpus file, an upstream shard, an upstream artifact), where it is, and
//! its fingerprint. The fingerprints, by name, make the shard's key; stages
//! read their inputs by name (`inputs.read("sentences")`), never by position.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow_array::RecordBatch;
use gesture_core::InputError;

use crate::engine::parquet_io;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A file of the corpus folder (path relative to it).
    Corpus,
    /// A Parquet shard of an upstream stage's table.
    Shard,
    /// The artifact folder of an upstream fitting stage.
    Artifact,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Input {
    pub kind: InputKind,
    /// What must be unchanged for the shard to be reused.
    pub fingerprint: String,
    /// The stage that made it (None for corpus files).
    pub stage: Option<&'static str>,
    /// Corpus files: relative to the corpus folder; shards and artifacts: absolute.
    pub path: PathBuf,
}

#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Inputs(BTreeMap<String, Input>);

impl Inputs {
    pub fn corpus(&mut self, name: impl Into<String>, rel: &str, fingerprint: String) {
        self.insert(
            name,
            InputKind::Corpus,
            None,
            PathBuf::from(rel),
            fingerprint,
        );
    }

    pub fn shard(
        &mut self,
        name: impl Into<String>,
        stage: &'static str,
        path: PathBuf,
        fingerprint: String,
    ) {
        self.insert(name, InputKind::Shard, Some(stage), path, fingerprint);
    }

    pub fn artifact(
        &mut self,
        name: impl Into<String>,
        stage: &'static str,
        dir: PathBuf,
        fingerprint: String,
    ) {
        self.insert(name, InputKind::Artifact, Some(stage), dir, fingerprint);
    }

    fn insert(
        &mut self,
        name: impl Into<String>,
        kind: InputKind,
        stage: Option<&'static str>,
        path: PathBuf,
        fingerprint: String,
    ) {
        self.0.insert(
            name.into(),
            Input {
                kind,
                fingerprint,
                stage,
                path,
            },
        );
    }

    /// Add every input of `other`, named `rename(name)`.
    pub fn absorb(&mut self, other: &Inputs, rename: impl Fn(&str) -> String) {
        for (k, v) in &other.0 {
            self.0.insert(rename(k), v.clone());
        }
    }

    pub fn get(&self, name: &str) -> Option<&Input> {
        self.0.get(name)
    }

    pub fn contains(&self, name: &str) -> bool {
        self.0.contains_key(name)
    }

    pub fn iter(&self) -> impl Iterator<Item = (&String, &Input)> {
        self.0.iter()
    }

    /// Name -> fingerprint: what the key hashes and the manifest records.
    pub fn fingerprints(&self) -> BTreeMap<String, String> {
        self.0
            .iter()
            .map(|(k, v)| (k.clone(), v.fingerprint.clone()))
            .collect()
    }

    fn of_kind(&self, name: &str, kind: InputKind) -> Result<&Input, InputError> {
        self.0
            .get(name)
            .filter(|i| i.kind == kind)
            .ok_or_else(|| InputError::new(format!("internal: no {kind:?} input named '{name}'")))
    }

    /// The shard file of input `name`.
    pub fn table(&self, name: &str) -> Result<&Path, InputError> {
        Ok(&self.of_kind(name, InputKind::Shard)?.path)
    }

    /// The shard of input `name`, read.
    pub fn read(&self, name: &str) -> Result<RecordBatch, InputError> {
        read_shard(self.table(name)?)
    }

    /// Every shard input named `{prefix}/<id>`, as (id, path), by id.
    pub fn tables(&self, prefix: &str) -> Vec<(&str, &Path)> {
        self.0
            .iter()
            .filter(|(_, i)| i.kind == InputKind::Shard)
            .filter_map(|(k, i)| {
                let id = k.strip_prefix(prefix)?.strip_prefix('/')?;
                Some((id, i.path.as_path()))
            })
            .collect()
    }

    /// Every shard input named `{prefix}/<id>`, read, by id.
    pub fn read_all(&self, prefix: &str) -> Result<Vec<RecordBatch>, InputError> {
        self.tables(prefix)
            .into_iter()
            .map(|(_, p)| read_shard(p))
            .collect()
    }

    /// The corpus-relative path of corpus input `name`, if planned.
    pub fn corpus_path(&self, name: &str) -> Option<&str> {
        self.0
            .get(name)
            .filter(|i| i.kind == InputKind::Corpus)
            .and_then(|i| i.path.to_str())
    }

    /// The folder of artifact input `name`.
    pub fn artifact_dir(&self, name: &str) -> Result<&Path, InputError> {
        Ok(&self.artifact_input(name)?.path)
    }

    /// Artifact input `name`: its folder and fingerprint.
    pub fn artifact_input(&self, name: &str) -> Result<&Input, InputError> {
        self.of_kind(name, InputKind::Artifact)
    }
}

/// A shard file, read; errors as the shard's input error.
pub fn read_shard(p: &Path) -> Result<RecordBatch, InputError> {
    parquet_io::read(p).map_err(|e| InputError::new(e.to_string()))
}
