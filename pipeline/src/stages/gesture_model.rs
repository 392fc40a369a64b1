//! Stage `model`: fit the gesture model (paper 2.4) on the train split's
//! text and audio features and DAE codes, model selection on dev ->
//! artifact `gesture` (`<build>/model/gesture/`: config.json, weights.json,
//! training_log.parquet).
//!
//! One shard over the corpus: inputs `<table>/<id>` and `dev_<table>/<id>`
//! for text_features, audio_features and dae_codes, plus audio_stats and
//! embedding_stats (the vectoriser's normalisation). Each epoch
//! checkpoints into the fit's work folder; a killed fit resumes from its
//! last epoch and ends with the same bytes as an uninterrupted one.

use std::collections::BTreeMap;

use gesture_stages::InputError;
use gesture_stages::gesture::inputs::{extend, recording_rows};
use gesture_stages::gesture::windows::Sequences;
use gesture_stages::gesture::{self, FitData, FitError, GestureParams};
use gesture_stages::models::train::{Checkpoint, TrainError};
use gesture_stages::text::questions::QuestionSet;
use gesture_stages::text::vector::Vectoriser;

use super::audio_features::AudioFeatures;
use super::audio_stats::AudioStats;
use super::dae_codes::DaeCodes;
use super::dae_model::{CHECKPOINT, FitHooks, model_files};
use super::embedding_stats::EmbeddingStats;
use super::ingest::Ingest;
use super::plan::{add_corpus_shard, add_split};
use super::text_features::TextFeatures;
use super::{
    ArtifactDef, ArtifactOutput, Ctx, FitWork, Inputs, Output, Plan, PlannedShard, StageDef,
    StageRef,
};
use crate::config::Config;
use crate::error::PipelineError;

pub struct GestureModelStage;

pub const GESTURE_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "gesture",
    version: 1,
    doc: "The gesture model: config.json (network shape, input groups, the codes' standardisation, \
          the BatchNorm's inference statistics, params), weights.json (named tensors) and \
          training_log.parquet (the training_log table)",
};

const TEXT: StageRef = StageRef::of::<TextFeatures>();
const AUDIO: StageRef = StageRef::of::<AudioFeatures>();
const CODES: StageRef = StageRef::of::<DaeCodes>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();

/// The tables each split reads, by input prefix.
const TABLES: [(StageRef, &str); 3] = [
    (TEXT, "text_features"),
    (AUDIO, "audio_features"),
    (CODES, "dae_codes"),
];

/// The vectoriser of `params`' input groups over the planned stats inputs.
pub fn vectoriser(inputs: &Inputs, params: &GestureParams) -> Result<Vectoriser, InputError> {
    Vectoriser::new(
        &params.inputs,
        QuestionSet::builtin(),
        &inputs.read("audio_stats")?,
        &inputs.read("embedding_stats")?,
    )
}

/// Every recording of a split (input prefix `pre`: "" or "dev_") as model rows.
fn split_rows(
    inputs: &Inputs,
    v: &Vectoriser,
    pre: &str,
) -> Result<(Sequences, Sequences, usize), InputError> {
    let (mut x, mut y) = (Sequences::new(v.width()), Sequences::new(0));
    let mut without = 0;
    let audio: BTreeMap<&str, _> = inputs
        .tables(&format!("{pre}audio_features"))
        .into_iter()
        .collect();
    let codes: BTreeMap<&str, _> = inputs
        .tables(&format!("{pre}dae_codes"))
        .into_iter()
        .collect();
    for (id, text) in inputs.tables(&format!("{pre}text_features")) {
        let (Some(a), Some(c)) = (audio.get(id), codes.get(id)) else {
            continue;
        };
        let read = super::inputs::read_shard;
        let rows = recording_rows(v, &read(text)?, &read(a)?, Some(&read(c)?))
            .map_err(|e| e.in_file(&format!("text_features/{id}.parquet")))?;
        let codes = rows.codes.expect("codes were given");
        if y.width == 0 {
            y = Sequences::new(codes.width);
        }
        extend(&mut x, &rows.inputs);
        extend(&mut y, &codes);
        without += rows.without_codes;
    }
    Ok((x, y, without))
}

impl StageDef for GestureModelStage {
    type Params = GestureParams;
    const NAME: &'static str = "model";
    const VERSION: u32 = gesture::VERSION;
    const OUTPUT: Output = Output::Artifact(&GESTURE_ARTIFACT);
    const UPSTREAM: &'static [StageRef] = &[
        TEXT,
        AUDIO,
        CODES,
        StageRef::of::<AudioStats>(),
        StageRef::of::<EmbeddingStats>(),
        RECORDINGS,
    ];

    fn params(config: &Config) -> GestureParams {
        config.model.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &GestureParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_corpus_shard(
            ctx,
            Self::NAME,
            StageRef::of::<AudioStats>(),
            "audio_stats",
            &mut inputs,
        )?;
        add_corpus_shard(
            ctx,
            Self::NAME,
            StageRef::of::<EmbeddingStats>(),
            "embedding_stats",
            &mut inputs,
        )?;
        for (stage, table) in TABLES {
            let pair = (stage, RECORDINGS);
            add_split(ctx, Self::NAME, pair, "train", table, &mut inputs)?;
            add_split(
                ctx,
                Self::NAME,
                pair,
                "dev",
                &format!("dev_{table}"),
                &mut inputs,
            )?;
        }
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        _ctx: &Ctx<'_>,
        params: &GestureParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = std::time::Instant::now();
        let v = vectoriser(&shard.inputs, params)?;
        let (train_x, train_codes, dropped) = split_rows(&shard.inputs, &v, "")?;
        let (dev_x, dev_codes, _) = split_rows(&shard.inputs, &v, "dev_")?;
        let (train_frames, dev_frames) = (train_x.rows(), dev_x.rows());
        let resume = work
            .load(CHECKPOINT)
            .and_then(|b| Checkpoint::from_bytes(&b).ok());
        if let Some(ck) = &resume {
            (work.log)(&format!(
                "[{}] resuming from the checkpoint after epoch {}",
                Self::NAME,
                ck.epochs_done
            ));
        }
        (work.log)(&format!(
            "[{}] training on {train_frames} frames ({dev_frames} dev), {} inputs per frame",
            Self::NAME,
            v.width()
        ));
        let data = || FitData {
            train_x: train_x.clone(),
            train_codes: train_codes.clone(),
            dev_x: dev_x.clone(),
            dev_codes: dev_codes.clone(),
        };
        let mut hooks = FitHooks::new(work, Self::NAME, "model");
        let fitted = match gesture::fit(data(), params, resume, &mut hooks) {
            Err(FitError::Train(e @ TrainError::Checkpoint(_))) => {
                (work.log)(&format!("[{}] {e}; training from the start", Self::NAME));
                gesture::fit(data(), params, None, &mut hooks)
            }
            other => other,
        };
        let (model, log) = fitted.map_err(|e| match e {
            FitError::Input(e) => e,
            FitError::Train(e) => InputError::new(format!("training the gesture model: {e}")),
        })?;
        let fingerprints = shard.inputs.fingerprints();
        let config = serde_json::json!({
            "model": model,
            "params": params,
            "audio_stats": fingerprints.get("audio_stats"),
            "embedding_stats": fingerprints.get("embedding_stats"),
            "layout": v.layout().iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
            "train_frames": train_frames,
            "dev_frames": dev_frames,
        });
        let files = model_files(&config, &model.weights, "gesture", &log)?;
        let mut stats = BTreeMap::from([
            ("train_frames".to_string(), train_frames as f64),
            ("epochs".to_string(), log.len() as f64),
            ("sentences_without_codes".to_string(), dropped as f64),
        ]);
        if let Some(v) = log.iter().rev().find(|r| r.best).and_then(|r| r.val_loss) {
            stats.insert("dev_loss".to_string(), v);
        }
        stats.insert("train_mse".to_string(), model.train_mse);
        if let Some(v) = model.dev_mean_baseline {
            stats.insert("dev_mean_baseline".to_string(), v);
        }
        let timings = BTreeMap::from([("training_s".to_string(), started.elapsed().as_secs_f64())]);
        Ok(ArtifactOutput {
            files,
            issues: Vec::new(),
            stats,
            timings,
        })
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(f64::NAN);
        format!(
            "gesture model trained on {} frames over {} epochs, dev MSE {:.4} (standardised codes; \
             the train mean scores {:.4}; on training frames the model scores {:.4})",
            get("train_frames"),
            get("epochs"),
            get("dev_loss"),
            get("dev_mean_baseline"),
            get("train_mse")
        )
    }
}
