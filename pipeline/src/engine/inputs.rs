//! A planned shard's inputs: one map from name to what the input is (a
//! corpus file, an upstream shard, an upstream artifact), where it is, and
//! its fingerprint. The fingerprints, by name, make the shard's key.
//!
//! Stages name their inputs by typed constants, never by a string at the
//! call: [`TableIn`] (one table shard), [`Family`] (one shard or corpus file
//! per id, `<name>/<id>`), [`ArtifactIn`] (a fitted artifact) and
//! [`CorpusIn`] (a corpus file). A stage's planner adds and its run reads
//! through the same constant, so a misspelt name does not compile, and a
//! run cannot read an artifact as a table or a family as one shard.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use gesture_core::InputError;

use crate::engine::parquet_io;

/// The name of one table-shard input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableIn(pub &'static str);

/// The name of an artifact input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArtifactIn(pub &'static str);

/// The name of one corpus-file input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CorpusIn(pub &'static str);

/// A family of inputs, one per id, named `<family>/<id>`: the shards of a
/// split, every shard of an upstream table, the beats file of each
/// recording. Per-split families (`dev_motion`) are made by [`Family::split`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Family(Cow<'static, str>);

impl Family {
    pub const fn named(name: &'static str) -> Self {
        Family(Cow::Borrowed(name))
    }

    /// `<split>_<self>`: this family's inputs of one split.
    pub fn split(&self, split: &str) -> Self {
        Family(Cow::Owned(format!("{split}_{}", self.0)))
    }

    pub fn name(&self) -> &str {
        &self.0
    }

    /// The input name of member `id`.
    pub fn of(&self, id: &str) -> String {
        format!("{}/{id}", self.0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A file of the corpus folder (path relative to it).
    Corpus,
    /// A Parquet shard of an upstream stage's table.
    Shard,
    /// The artifact folder of an upstream fitting stage.
    Artifact,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    pub kind: InputKind,
    /// What must be unchanged for the shard to be reused.
    pub fingerprint: String,
    /// The stage that made it (None for corpus files).
    pub stage: Option<&'static str>,
    /// Corpus files: relative to the corpus folder; shards and artifacts: absolute.
    pub path: PathBuf,
    /// A shard an in-memory run made (`gesture synthesize`): read from here,
    /// `path` only names it.
    pub batch: Option<Arc<RecordBatch>>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Inputs(BTreeMap<String, Input>);

/// One table-shard input, to be read.
#[derive(Debug, Clone, Copy)]
pub struct TableRef<'a>(&'a Input);

impl TableRef<'_> {
    /// The shard, read (from memory in an in-memory run).
    pub fn read(&self) -> Result<RecordBatch, InputError> {
        match &self.0.batch {
            Some(b) => Ok(b.as_ref().clone()),
            None => read_shard(&self.0.path),
        }
    }
}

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

    /// A shard an in-memory run made, as input `name` (`path` names it).
    pub fn shard_in_memory(
        &mut self,
        name: impl Into<String>,
        stage: &'static str,
        path: PathBuf,
        fingerprint: String,
        batch: Arc<RecordBatch>,
    ) {
        let name = name.into();
        self.insert(
            name.clone(),
            InputKind::Shard,
            Some(stage),
            path,
            fingerprint,
        );
        if let Some(i) = self.0.get_mut(&name) {
            i.batch = Some(batch);
        }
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
                batch: None,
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

    /// The fingerprint of table input `k`, if planned.
    pub fn fingerprint(&self, k: TableIn) -> Option<&str> {
        self.0.get(k.0).map(|i| i.fingerprint.as_str())
    }

    fn of_kind(&self, name: &str, kind: InputKind) -> Result<&Input, InputError> {
        self.0
            .get(name)
            .filter(|i| i.kind == kind)
            .ok_or_else(|| InputError::new(format!("internal: no {kind:?} input named '{name}'")))
    }

    /// Table input `k`.
    pub fn table(&self, k: TableIn) -> Result<TableRef<'_>, InputError> {
        Ok(TableRef(self.of_kind(k.0, InputKind::Shard)?))
    }

    /// The shard of input `k`, read.
    pub fn read(&self, k: TableIn) -> Result<RecordBatch, InputError> {
        self.table(k)?.read()
    }

    /// The shard file of member `id` of `family` (for messages; read with [`Self::read_member`]).
    pub fn member_table(&self, family: &Family, id: &str) -> Result<&Path, InputError> {
        Ok(&self.of_kind(&family.of(id), InputKind::Shard)?.path)
    }

    /// Member `id` of `family`, read.
    pub fn read_member(&self, family: &Family, id: &str) -> Result<RecordBatch, InputError> {
        TableRef(self.of_kind(&family.of(id), InputKind::Shard)?).read()
    }

    /// Every shard of `family`, as (id, shard), by id.
    pub fn tables(&self, family: &Family) -> Vec<(&str, TableRef<'_>)> {
        self.0
            .iter()
            .filter(|(_, i)| i.kind == InputKind::Shard)
            .filter_map(|(k, i)| {
                let id = k.strip_prefix(family.name())?.strip_prefix('/')?;
                Some((id, TableRef(i)))
            })
            .collect()
    }

    /// Every shard of `family`, read, by id.
    pub fn read_all(&self, family: &Family) -> Result<Vec<RecordBatch>, InputError> {
        self.tables(family).iter().map(|(_, t)| t.read()).collect()
    }

    /// The corpus-relative path of corpus input `k`, if planned.
    pub fn corpus_path(&self, k: CorpusIn) -> Option<&str> {
        self.corpus_at(k.0)
    }

    /// The corpus-relative path of member `id` of corpus `family`, if planned.
    pub fn corpus_member(&self, family: &Family, id: &str) -> Option<&str> {
        self.corpus_at(&family.of(id))
    }

    fn corpus_at(&self, name: &str) -> Option<&str> {
        self.0
            .get(name)
            .filter(|i| i.kind == InputKind::Corpus)
            .and_then(|i| i.path.to_str())
    }

    /// Whether artifact input `k` is planned (a fit that failed is not).
    pub fn has_artifact(&self, k: ArtifactIn) -> bool {
        self.artifact_input(k).is_ok()
    }

    /// The folder of artifact input `k`.
    pub fn artifact_dir(&self, k: ArtifactIn) -> Result<&Path, InputError> {
        Ok(&self.artifact_input(k)?.path)
    }

    /// Artifact input `k`: its folder and fingerprint.
    pub fn artifact_input(&self, k: ArtifactIn) -> Result<&Input, InputError> {
        self.of_kind(k.0, InputKind::Artifact)
    }
}

/// A shard file, read; errors as the shard's input error.
pub fn read_shard(p: &Path) -> Result<RecordBatch, InputError> {
    parquet_io::read(p).map_err(|e| InputError::new(e.to_string()))
}
