//! The stages `lexicon` (corpus words -> pronunciations) and `align`
//! (sentences + audio + lexicon -> word and phone alignments).
//!
//! `align` trains its acoustic model once per run, before its shards, on
//! every recording it aligns (the model depends on the whole corpus, so each
//! shard's key includes the corpus fingerprint). The model is saved as
//! `<build>/align/model/acoustic_model.json` with that fingerprint; a rerun
//! with the same inputs (e.g. after a kill) loads it instead of retraining.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use arrow::record_batch::RecordBatch;
use gesture_schemas::{ALIGNMENTS, LEXICON, TableDef};
use gesture_stages::align::model::AcousticModel;
use gesture_stages::align::{self, RecordingInput};
use gesture_stages::formats::{textgrid, wav};
use gesture_stages::lexicon::Lexicon;
use gesture_stages::tables::lexicon_table::{self, Pronouncer};
use gesture_stages::{InputError, ShardOutput};
use rayon::prelude::*;

use crate::config::Config;
use crate::error::PipelineError;
use crate::fsutil::write_atomic;
use crate::stage::{
    Ctx, Plan, PlannedShard, SegmentStage, Stage, Work, corpus_file, per_sentences_and_recording,
    read_upstream, to_json, upstream_manifest,
};

/// lexicon: every sentence shard -> one lexicon shard `all`.
pub struct LexiconStage;

impl Stage for LexiconStage {
    fn name(&self) -> &'static str {
        "lexicon"
    }
    fn version(&self) -> u32 {
        lexicon_table::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &LEXICON
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["segment"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.lexicon)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        let m = upstream_manifest(ctx, self, &SegmentStage)?;
        let dir = ctx.table_dir(&SegmentStage);
        let mut inputs = BTreeMap::new();
        let mut paths = Vec::new();
        for (id, e) in &m.shards {
            if let Some(f) = &e.file {
                inputs.insert(
                    format!("sentences/{id}"),
                    e.blake3.clone().unwrap_or_default(),
                );
                paths.push(dir.join(f));
            }
        }
        let user = &ctx.config.lexicon.user_lexicon;
        if !user.is_empty() {
            let h = ctx
                .hashes
                .hash(&ctx.data_dir.join(user))
                .unwrap_or_else(|e| format!("unreadable:{e}"));
            inputs.insert(format!("user_lexicon/{user}"), h);
        }
        Ok(Plan {
            shards: vec![PlannedShard {
                id: "all".into(),
                inputs,
                work: Work::Tables(paths),
            }],
            warnings: Vec::new(),
        })
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        let user = &ctx.config.lexicon.user_lexicon;
        let text = if user.is_empty() {
            None
        } else {
            Some(
                std::fs::read_to_string(ctx.data_dir.join(user))
                    .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(user))?,
            )
        };
        let lexicon = Lexicon::new(text.as_deref().map(|t| (t, user.as_str())))
            .map_err(|e| InputError::new(e.to_string()).in_file(user))?;
        lexicon_table::lexicon_table(&read_upstream(&shard.work)?, &lexicon)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        lexicon_table::summary(stats)
    }
}

/// align: sentences + recordings + lexicon (+ the WAV) -> alignments.
#[derive(Default)]
pub struct AlignStage {
    model: Mutex<Option<Result<Arc<AcousticModel>, InputError>>>,
    /// Features computed for training, kept for the shard that aligns them.
    inputs: Mutex<HashMap<String, Arc<RecordingInput>>>,
}

/// Where the trained model is saved.
pub fn model_path(build_dir: &Path) -> PathBuf {
    build_dir
        .join("align")
        .join("model")
        .join("acoustic_model.json")
}

const MODEL_KEY: &str = "model";
const TEXTGRID: &str = "textgrid";

impl AlignStage {
    fn textgrid_file(ctx: &Ctx<'_>, id: &str) -> Option<String> {
        let dir = &ctx.config.align.import_textgrids;
        if dir.is_empty() {
            return None;
        }
        let rel = format!("{}/{id}.TextGrid", dir.trim_end_matches('/'));
        ctx.data_dir.join(&rel).is_file().then_some(rel)
    }

    fn input(
        ctx: &Ctx<'_>,
        id: &str,
        work: &Work,
        pron: &Pronouncer,
    ) -> Result<RecordingInput, InputError> {
        let tables = read_upstream(work)?;
        let (file, bytes) = corpus_file(ctx, &tables[1], "audio")?
            .ok_or_else(|| InputError::new("recording has no audio"))?;
        let (samples, rate) = wav::read_mono(&bytes).map_err(|e| e.in_file(&file))?;
        drop(bytes);
        align::recording_input(
            id,
            &gesture_stages::tables::segment::sentence_words(&tables[0])?,
            &samples,
            rate,
            pron,
            &ctx.config.align,
        )
        .map_err(|e| e.in_file(&file))
    }

    fn pronouncer(work: &Work) -> Result<Pronouncer, InputError> {
        let Work::Tables(paths) = work else {
            return Err(InputError::new("internal: align shard without tables"));
        };
        let lex = paths
            .get(2)
            .ok_or_else(|| InputError::new("internal: align shard without lexicon"))?;
        let batch: RecordBatch =
            crate::parquet_io::read(lex).map_err(|e| InputError::new(e.to_string()))?;
        Pronouncer::from_table(&batch)
    }

    /// Load the saved model if it was trained on exactly these inputs, else train one.
    fn load_or_train(
        &self,
        ctx: &Ctx<'_>,
        shards: &[PlannedShard],
        log: &dyn Fn(&str),
    ) -> Result<Arc<AcousticModel>, InputError> {
        let training: Vec<&PlannedShard> = shards
            .iter()
            .filter(|s| !s.inputs.contains_key(TEXTGRID))
            .collect();
        let key = training
            .first()
            .and_then(|s| s.inputs.get(MODEL_KEY))
            .cloned()
            .unwrap_or_default();
        let path = model_path(&ctx.build_dir);
        if let Ok(text) = std::fs::read_to_string(&path)
            && let Ok(m) = AcousticModel::from_json(&text)
            && m.training.key == key
        {
            log(&format!(
                "[align] using the acoustic model in {}",
                path.display()
            ));
            return Ok(Arc::new(m));
        }
        let Some(first) = training.first() else {
            return Err(InputError::new("internal: no recording to train on"));
        };
        let pron = Self::pronouncer(&first.work)?;
        let started = std::time::Instant::now();
        let inputs: Vec<(String, Result<RecordingInput, InputError>)> = training
            .par_iter()
            .map(|s| (s.id.clone(), Self::input(ctx, &s.id, &s.work, &pron)))
            .collect();
        let ok: Vec<Arc<RecordingInput>> = inputs
            .into_iter()
            .filter_map(|(_, r)| r.ok().map(Arc::new))
            .collect();
        let refs: Vec<&RecordingInput> = ok.iter().map(|a| a.as_ref()).collect();
        let frames: usize = refs
            .iter()
            .flat_map(|r| &r.sentences)
            .map(|s| s.frames.len())
            .sum();
        log(&format!(
            "[align] training the acoustic model from a flat start on {} sentences ({:.1} min of audio)",
            refs.iter().map(|r| r.sentences.len()).sum::<usize>(),
            frames as f64 / 6000.0
        ));
        let mut model = align::train_model(&refs, &ctx.config.align)
            .map_err(|e| InputError::new(format!("training the acoustic model: {e}")))?;
        model.training.key = key;
        log(&format!(
            "[align] trained: {} Gaussians in {:.1} s; saved to {}",
            model.gaussians(),
            started.elapsed().as_secs_f64(),
            path.display()
        ));
        write_atomic(&path, model.to_json().as_bytes())
            .map_err(|e| InputError::new(e.to_string()))?;
        let mut cache = self.inputs.lock().expect("inputs lock");
        for r in ok {
            cache.insert(r.recording_id.clone(), r);
        }
        Ok(Arc::new(model))
    }
}

impl Stage for AlignStage {
    fn name(&self) -> &'static str {
        "align"
    }
    fn version(&self) -> u32 {
        align::VERSION
    }
    fn table(&self) -> &'static TableDef {
        &ALIGNMENTS
    }
    fn upstream(&self) -> &'static [&'static str] {
        &["segment", "ingest", "lexicon"]
    }
    fn params(&self, config: &Config) -> serde_json::Value {
        to_json(&config.align)
    }
    fn plan(&self, ctx: &Ctx<'_>) -> Result<Plan, PipelineError> {
        let lexicon = upstream_manifest(ctx, self, &LexiconStage)?;
        let lex = lexicon
            .shards
            .get("all")
            .and_then(|e| Some((e.file.as_ref()?, e.blake3.clone()?)));
        let Some((lex_file, lex_hash)) = lex else {
            return Err(PipelineError::Other(
                "align needs the lexicon, whose build failed; see `gesture status`".into(),
            ));
        };
        let lex_path = ctx.table_dir(&LexiconStage).join(lex_file);
        let mut plan = per_sentences_and_recording(ctx, self)?;
        // The model's fingerprint: every recording it trains on, the lexicon, the params.
        let mut corpus = blake3::Hasher::new();
        corpus.update(lex_hash.as_bytes());
        corpus.update(to_json(&ctx.config.align).to_string().as_bytes());
        for s in &mut plan.shards {
            if let Work::Tables(paths) = &mut s.work {
                paths.push(lex_path.clone());
            }
            s.inputs.insert("lexicon".into(), lex_hash.clone());
            if let Some(tg) = Self::textgrid_file(ctx, &s.id) {
                let h = ctx
                    .hashes
                    .hash(&ctx.data_dir.join(&tg))
                    .unwrap_or_else(|e| format!("unreadable:{e}"));
                s.inputs.insert(TEXTGRID.into(), format!("{tg}:{h}"));
            } else {
                for (k, v) in &s.inputs {
                    corpus.update(format!("{}/{k}={v};", s.id).as_bytes());
                }
            }
        }
        let key = corpus.finalize().to_hex().to_string();
        for s in &mut plan.shards {
            if !s.inputs.contains_key(TEXTGRID) {
                s.inputs.insert(MODEL_KEY.into(), key.clone());
            }
        }
        Ok(plan)
    }
    fn prepare(
        &self,
        ctx: &Ctx<'_>,
        all: &[PlannedShard],
        todo: &[&PlannedShard],
        log: &dyn Fn(&str),
    ) {
        if todo.iter().all(|s| s.inputs.contains_key(TEXTGRID)) {
            return;
        }
        let model = self.load_or_train(ctx, all, log);
        *self.model.lock().expect("model lock") = Some(model);
    }
    fn run(&self, ctx: &Ctx<'_>, shard: &PlannedShard) -> Result<ShardOutput, InputError> {
        if let Some(rel) = Self::textgrid_file(ctx, &shard.id) {
            let tables = read_upstream(&shard.work)?;
            let bytes = std::fs::read(ctx.data_dir.join(&rel))
                .map_err(|e| InputError::new(format!("cannot read: {e}")).in_file(&rel))?;
            let tg = textgrid::parse(&bytes).map_err(|e| e.in_file(&rel))?;
            let pron = Self::pronouncer(&shard.work)?;
            return align::import_textgrid(&shard.id, &tables[0], &tg, &pron, &ctx.config.align)
                .map_err(|e| e.in_file(&rel));
        }
        let model = match self.model.lock().expect("model lock").as_ref() {
            Some(Ok(m)) => m.clone(),
            Some(Err(e)) => return Err(e.clone()),
            None => return Err(InputError::new("internal: align ran without a model")),
        };
        let cached = self.inputs.lock().expect("inputs lock").remove(&shard.id);
        let input = match cached {
            Some(i) => i,
            None => Arc::new(Self::input(
                ctx,
                &shard.id,
                &shard.work,
                &Self::pronouncer(&shard.work)?,
            )?),
        };
        align::alignments_table(&input, &model, &ctx.config.align)
    }
    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
        format!(
            "{} sentences aligned ({:.1} min), {} could not be aligned",
            get("sentences"),
            get("frames") / 6000.0,
            get("dropped")
        )
    }
}
