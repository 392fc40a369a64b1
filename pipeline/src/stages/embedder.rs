//! Stage `embedder`: the word-embedding provider `[embeddings]` chooses,
//! made ready -> artifact `embedder` (`<build>/embedder/embedder/`).
//!
//! - `spacy`: the model folder is checked (architecture, files) and named by
//!   the content hashes of the files the native tok2vec reads, so a changed
//!   model reruns the embeddings; the weights stay where they are.
//! - `static`: the vectors file is read once and reduced to 96-D by a PCA
//!   fitted on the training split's words; the artifact keeps the corpus's
//!   words' reduced vectors (`static_vectors.json`).
//! - `none`: nothing to prepare.

use std::collections::{BTreeMap, BTreeSet};

use crate::engine::fit::{Artifact, read_file};
use std::path::Path;

use gesture_core::InputError;
use gesture_embed::static_vectors::key;
use gesture_embed::{Embedder, SpacyFiles, StaticFit, StaticVectors};
use gesture_stages::tables::segment::sentence_words;
use gesture_stages::tables::word_embeddings::{EmbeddingsParams, Provider};

use super::plan::all_shards;
use super::segment::Segment;
use super::spacy_model::{load_spacy, spacy_model_dir};
use super::{
    ArtifactDef, ArtifactOutput, Ctx, Family, FitWork, Inputs, Output, Plan, PlannedShard,
    StageDef, StageRef,
};

/// Every recording's sentences (the static provider's PCA reads them).
const SENTENCES_OF: Family = Family::named("sentences");
use crate::engine::config::Config;
use crate::error::PipelineError;

#[derive(Default)]
pub struct EmbedderStage;

pub const EMBEDDER_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "embedder",
    version: 1,
    doc: "The word-embedding provider: embedder.json (provider; for spacy the model's name, \
          folder and file hashes; for static the PCA's summary) and, for static, \
          static_vectors.json (the corpus's words reduced to 96-D)",
};

const INFO_FILE: &str = "embedder.json";
const STATIC_FILE: &str = "static_vectors.json";
const SENTENCES: StageRef = StageRef::of::<Segment>();

fn model_input(rel: &str) -> String {
    format!("spacy_model/{rel}")
}

impl StageDef for EmbedderStage {
    type Params = EmbeddingsParams;
    const NAME: &'static str = "embedder";
    const VERSION: u32 = gesture_embed::VERSION;
    const OUTPUT: Output = Output::Artifact(&EMBEDDER_ARTIFACT);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = &[SENTENCES];

    fn params(config: &Config) -> EmbeddingsParams {
        config.embeddings.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, params: &EmbeddingsParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        let mut file = |name: String, path: &Path| {
            let h = ctx
                .hashes
                .hash(path)
                .unwrap_or_else(|e| format!("unreadable:{e}"));
            inputs.corpus(name, &path.display().to_string(), h);
        };
        match params.provider {
            Provider::Spacy => {
                let dir = spacy_model_dir(params);
                for rel in SpacyFiles::PATHS {
                    file(model_input(rel), &dir.join(rel));
                }
            }
            Provider::Static => {
                file("static_vectors".into(), Path::new(&params.static_vectors));
                all_shards(ctx, Self::NAME, SENTENCES, &SENTENCES_OF, &mut inputs)?;
            }
            Provider::None => {}
        }
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        params: &EmbeddingsParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let mut info = serde_json::json!({ "provider": params.provider });
        let mut files = BTreeMap::new();
        let mut stats = BTreeMap::new();
        match params.provider {
            Provider::Spacy => {
                let dir = spacy_model_dir(params);
                let model = load_spacy(&dir).map_err(|e| InputError::new(e.to_string()))?;
                let hashes: BTreeMap<&str, String> = SpacyFiles::PATHS
                    .iter()
                    .filter_map(|rel| {
                        let fp = &shard.inputs.get(&model_input(rel))?.fingerprint;
                        Some((*rel, fp.clone()))
                    })
                    .collect();
                (work.log)(&format!(
                    "[{}] spaCy model {} at {}",
                    Self::NAME,
                    model.name,
                    dir.display()
                ));
                info["model"] = model.name.clone().into();
                info["folder"] = dir.display().to_string().into();
                info["files_blake3"] = serde_json::to_value(hashes).expect("hashes serialise");
            }
            Provider::Static => {
                let path = &params.static_vectors;
                if path.is_empty() {
                    return Err(InputError::new(
                        "provider = \"static\" needs [embeddings] static_vectors (a word2vec / GloVe / fastText text file)",
                    ));
                }
                let text = std::fs::read_to_string(path)
                    .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(path))?;
                let (mut train, mut corpus) = (BTreeSet::new(), BTreeSet::new());
                for batch in shard.inputs.read_all(&SENTENCES_OF)? {
                    let splits = batch
                        .column_by_name("split")
                        .and_then(|c| c.as_any().downcast_ref::<arrow_array::StringArray>())
                        .ok_or_else(|| InputError::at("sentences.split", "missing column"))?;
                    for (row, s) in sentence_words(&batch)?.into_iter().enumerate() {
                        for w in &s.words {
                            let k = key(w);
                            if k.is_empty() {
                                continue;
                            }
                            if splits.value(row) == "train" {
                                train.insert(k.to_string());
                            }
                            corpus.insert(k.to_string());
                        }
                    }
                }
                let fit = StaticFit {
                    text: &text,
                    file: path,
                    train,
                    corpus,
                };
                let vectors =
                    StaticVectors::fit(&fit).map_err(|e| InputError::new(e.to_string()))?;
                (work.log)(&format!(
                    "[{}] PCA of {} train words ({} -> {} dims, {:.1}% of the variance); {} of {} corpus words have a vector",
                    Self::NAME,
                    vectors.train_words,
                    vectors.source_dim,
                    vectors.components,
                    100.0 * vectors.explained_variance,
                    vectors.vectors.len(),
                    fit.corpus.len()
                ));
                info["file"] = path.clone().into();
                info["source_dim"] = vectors.source_dim.into();
                info["components"] = vectors.components.into();
                info["explained_variance"] = vectors.explained_variance.into();
                info["train_words"] = vectors.train_words.into();
                info["corpus_words"] = fit.corpus.len().into();
                info["corpus_words_with_vector"] = vectors.vectors.len().into();
                stats.insert("corpus_words".to_string(), fit.corpus.len() as f64);
                stats.insert(
                    "words_with_vector".to_string(),
                    vectors.vectors.len() as f64,
                );
                let mut json = serde_json::to_vec(&vectors).expect("vectors serialise");
                json.push(b'\n');
                files.insert(STATIC_FILE.to_string(), json);
            }
            Provider::None => {}
        }
        let mut bytes = serde_json::to_vec_pretty(&info).expect("info serialises");
        bytes.push(b'\n');
        files.insert(INFO_FILE.to_string(), bytes);
        Ok(ArtifactOutput {
            files,
            issues: Vec::new(),
            stats,
            timings: BTreeMap::new(),
        })
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        match stats.get("corpus_words") {
            Some(n) => format!(
                "static vectors: {} of {n} corpus words have one",
                stats.get("words_with_vector").copied().unwrap_or(0.0)
            ),
            None => "embedding provider ready".into(),
        }
    }
}

/// The provider of an `embedder` artifact folder, ready to embed.
impl Artifact for Embedder {
    fn load(dir: &Path) -> Result<Embedder, InputError> {
        let read = |name: &str| read_file(dir, name);
        let info: serde_json::Value = serde_json::from_slice(&read(INFO_FILE)?)
            .map_err(|e| InputError::new(format!("not JSON: {e}")).in_file(INFO_FILE))?;
        match info["provider"].as_str() {
            Some("spacy") => {
                let folder = info["folder"].as_str().unwrap_or_default();
                let model =
                    load_spacy(Path::new(folder)).map_err(|e| InputError::new(e.to_string()))?;
                Ok(Embedder::Spacy(Box::new(model)))
            }
            Some("static") => {
                let v: StaticVectors =
                    serde_json::from_slice(&read(STATIC_FILE)?).map_err(|e| {
                        InputError::new(format!("not static vectors: {e}")).in_file(STATIC_FILE)
                    })?;
                Ok(Embedder::Static(v))
            }
            Some("none") => Ok(Embedder::None),
            other => Err(InputError::new(format!("unknown provider {other:?}")).in_file(INFO_FILE)),
        }
    }
}
