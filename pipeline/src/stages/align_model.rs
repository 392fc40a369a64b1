//! Stage `align_model`: fit the aligner's acoustic model on the corpus
//! (every recording `align` will force-align, with the lexicon) -> artifact
//! `acoustic_model` (`<build>/align_model/acoustic_model/`).
//!
//! The model depends on the whole corpus, so the stage has one shard whose
//! inputs are every training recording's sentences and recordings shards,
//! the lexicon and the params; `align` applies it per recording.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_align::checkpoint::{Phase, TrainCheckpoint};
use gesture_align::model::AcousticModel;
use gesture_align::train::TrainError;
use gesture_align::{AlignParams, RecordingInput};
use gesture_core::InputError;
use gesture_stages::tables::lexicon_table::Pronouncer;
use gesture_stages::tables::segment;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::ingest::Ingest;
use super::lexicon::LexiconStage;
use super::plan::{add_corpus_shard, per_recording, recording_audio};
use super::segment::Segment;
use super::{
    ArtifactDef, ArtifactOutput, Ctx, Family, FitWork, Inputs, Output, Plan, PlannedShard,
    StageDef, StageRef, TableIn,
};

/// The lexicon's one shard, input of the aligner's stages.
pub const LEXICON_IN: TableIn = TableIn("lexicon");
/// The training recordings' shards: each [`per_recording`] shard's inputs
/// (`plan::SENTENCES`, `plan::RECORDINGS`) as members `<name>/<id>`.
const SENTENCES_OF: Family = Family::named("sentences");
const RECORDINGS_OF: Family = Family::named("recordings");
use crate::engine::config::Config;
use crate::engine::fit::{Artifact, read_file};
use crate::engine::inputs::TableRef;
use crate::error::PipelineError;

#[derive(Default)]
pub struct AlignModel;

pub const ACOUSTIC_MODEL: ArtifactDef = ArtifactDef {
    name: "acoustic_model",
    version: 1,
    doc: "The forced aligner's GMM-HMM acoustic model (acoustic_model.json: features, phones, states, \
          training summary), the params that built it (config.json) and one line per training round \
          (training_log.json: phase, round, Gaussians)",
};

/// The fit's checkpoint in its work folder (the trainer's state after the
/// last finished round) and the training log up to it, saved before it.
const CHECKPOINT: &str = "checkpoint.json";
const LOG: &str = "training_log.json";

/// One row of the training log: no wall-clock time, so the artifact stays byte-identical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct LogRow {
    phase: Phase,
    round: usize,
    gaussians: usize,
}

/// The checkpoint an interrupted fit of the same key left, with the log up
/// to its round; None when there is none or it does not fit together.
fn load_checkpoint(work: &FitWork<'_>) -> Option<(TrainCheckpoint, Vec<LogRow>)> {
    let text = String::from_utf8(work.load(CHECKPOINT)?).ok()?;
    let ck = TrainCheckpoint::from_json(&text).ok()?;
    let mut log: Vec<LogRow> = serde_json::from_slice(&work.load(LOG)?).ok()?;
    // The log is saved first: it may hold one round more than the checkpoint.
    let end = log
        .iter()
        .position(|r| r.phase == ck.phase && r.round == ck.rounds_done)?;
    log.truncate(end + 1);
    Some((ck, log))
}

impl LogRow {
    fn of(ck: &TrainCheckpoint) -> Self {
        LogRow {
            phase: ck.phase,
            round: ck.rounds_done,
            gaussians: ck.model.gaussians(),
        }
    }
}

/// Train, checkpointing after every round into the fit's work folder, and
/// resuming from the checkpoint an interrupted fit of the same key left;
/// from the start when the trainer refuses that checkpoint.
fn train_resumably(
    refs: &[&RecordingInput],
    params: &AlignParams,
    work: &FitWork<'_>,
) -> Result<(AcousticModel, Vec<LogRow>), InputError> {
    let resume = load_checkpoint(work);
    if let Some((ck, _)) = &resume {
        (work.log)(&format!(
            "[{}] resuming from the checkpoint after {:?} round {}",
            AlignModel::NAME,
            ck.phase,
            ck.rounds_done
        ));
    }
    match train_from(refs, params, work, resume)? {
        Err(TrainError::Checkpoint(why)) => {
            (work.log)(&format!(
                "[{}] checkpoint not usable ({why}); training from the start",
                AlignModel::NAME
            ));
            train_from(refs, params, work, None)?
        }
        trained => trained,
    }
    .map_err(|e| InputError::new(format!("training the acoustic model: {e}")))
}

/// The trained model and its log, or why the trainer stopped.
type Trained = Result<(AcousticModel, Vec<LogRow>), TrainError>;

/// Train from `resume` (or a flat start), saving the log and then the
/// checkpoint after every round; Err when a checkpoint cannot be written.
fn train_from(
    refs: &[&RecordingInput],
    params: &AlignParams,
    work: &FitWork<'_>,
    resume: Option<(TrainCheckpoint, Vec<LogRow>)>,
) -> Result<Trained, InputError> {
    let (resume, mut log) = match resume {
        Some((ck, log)) => (Some(ck), log),
        None => (None, Vec::new()),
    };
    let mut failed: Option<InputError> = None;
    let mut on_round = |ck: &TrainCheckpoint| {
        log.push(LogRow::of(ck));
        let log_json = serde_json::to_vec(&log).expect("log serialises");
        let saved = work
            .save(LOG, &log_json)
            .and_then(|()| work.save(CHECKPOINT, ck.to_json().as_bytes()));
        if let Err(e) = saved {
            failed.get_or_insert(e);
        }
    };
    let trained = gesture_align::train_model_resumable(refs, params, resume, &mut on_round);
    match failed {
        Some(e) => Err(e),
        None => Ok(trained.map(|m| (m, log))),
    }
}

/// JSON lines: one object per row, each on its own line.
fn json_lines<T: Serialize>(rows: &[T]) -> Vec<u8> {
    let mut out = Vec::new();
    for r in rows {
        out.extend(serde_json::to_vec(r).expect("row serialises"));
        out.push(b'\n');
    }
    out
}

/// The model file inside the artifact folder.
pub const MODEL_FILE: &str = "acoustic_model.json";

/// The acoustic model of an `acoustic_model` artifact folder.
impl Artifact for AcousticModel {
    fn load(dir: &Path) -> Result<Self, InputError> {
        let file = dir.join(MODEL_FILE);
        let text = String::from_utf8(read_file(dir, MODEL_FILE)?)
            .map_err(|e| InputError::new(format!("{}: {e}", file.display())))?;
        AcousticModel::from_json(&text)
            .map_err(|e| InputError::new(format!("{}: {e}", file.display())))
    }
}

/// Where `gesture run` puts the acoustic model of build folder `build`.
pub fn model_dir(build: &Path) -> PathBuf {
    build.join(AlignModel::NAME).join(ACOUSTIC_MODEL.name)
}

const SENTENCES: StageRef = StageRef::of::<Segment>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();
const LEXICON: StageRef = StageRef::of::<LexiconStage>();

/// The corpus TextGrid imported for recording `id` instead of aligning it, if any.
pub fn textgrid_file(ctx: &Ctx<'_>, params: &AlignParams, id: &str) -> Option<String> {
    let dir = &params.import_textgrids;
    if dir.is_empty() {
        return None;
    }
    let rel = format!("{}/{id}.TextGrid", dir.trim_end_matches('/'));
    ctx.has_corpus_file(&rel).then_some(rel)
}

/// Add the lexicon's one shard as input `lexicon`, or say that it failed.
pub fn add_lexicon(ctx: &Ctx<'_>, me: &str, inputs: &mut Inputs) -> Result<(), PipelineError> {
    add_corpus_shard(ctx, me, LEXICON, LEXICON_IN, inputs)
}

/// The aligner's input for one recording: its sentences, pronounced, and its audio's features.
pub fn recording_input(
    ctx: &Ctx<'_>,
    id: &str,
    sentences: TableRef<'_>,
    recordings: TableRef<'_>,
    pron: &Pronouncer,
    params: &AlignParams,
) -> Result<RecordingInput, InputError> {
    let (file, samples, rate) = recording_audio(ctx, &recordings.read()?)?;
    let rows = segment::sentence_words(&sentences.read()?)?;
    gesture_align::recording_input(id, &rows, &samples, rate, pron, params)
        .map_err(|e| e.in_file(&file))
}

impl StageDef for AlignModel {
    type Params = AlignParams;
    const NAME: &'static str = "align_model";
    const VERSION: u32 = gesture_align::VERSION;
    const OUTPUT: Output = Output::Artifact(&ACOUSTIC_MODEL);
    const FITTED: bool = true;
    const UPSTREAM: &'static [StageRef] = &[SENTENCES, RECORDINGS, LEXICON];

    fn params(config: &Config) -> AlignParams {
        config.align.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, params: &AlignParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_lexicon(ctx, Self::NAME, &mut inputs)?;
        let mut training = 0;
        for s in per_recording(ctx, Self::NAME, SENTENCES, RECORDINGS)?.shards {
            if textgrid_file(ctx, params, &s.id).is_some() {
                continue;
            }
            // The recording's SENTENCES and RECORDINGS inputs become members
            // `<name>/<id>` of SENTENCES_OF and RECORDINGS_OF.
            inputs.absorb(&s.inputs, |name| format!("{name}/{}", s.id));
            training += 1;
        }
        if training == 0 {
            return Ok(Plan::default());
        }
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        ctx: &Ctx<'_>,
        params: &AlignParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let pron = Pronouncer::from_table(&shard.inputs.read(LEXICON_IN)?)?;
        let recordings: BTreeMap<&str, TableRef<'_>> =
            shard.inputs.tables(&RECORDINGS_OF).into_iter().collect();
        let started = std::time::Instant::now();
        let ok: Vec<RecordingInput> = shard
            .inputs
            .tables(&SENTENCES_OF)
            .par_iter()
            .filter_map(|(id, sentences)| {
                let rec = recordings.get(id)?;
                // A recording that cannot be read fails in `align`, with the reason.
                recording_input(ctx, id, *sentences, *rec, &pron, params).ok()
            })
            .collect();
        let refs: Vec<&RecordingInput> = ok.iter().collect();
        let sentences: usize = refs.iter().map(|r| r.sentences.len()).sum();
        let frames: usize = refs
            .iter()
            .flat_map(|r| &r.sentences)
            .map(|s| s.frames.len())
            .sum();
        let features_s = started.elapsed().as_secs_f64();
        let training_started = std::time::Instant::now();
        (work.log)(&format!(
            "[{}] training the acoustic model from a flat start on {sentences} sentences ({:.1} min of audio)",
            Self::NAME,
            frames as f64 / 6000.0
        ));
        let (mut model, log) = train_resumably(&refs, params, work)?;
        model.training.key = work.key.to_string();
        let mut files = BTreeMap::new();
        files.insert(MODEL_FILE.to_string(), model.to_json().into_bytes());
        let config =
            serde_json::json!({ "align": params, "sentences": sentences, "frames": frames });
        let mut config = serde_json::to_vec_pretty(&config).expect("config serialises");
        config.push(b'\n');
        files.insert("config.json".to_string(), config);
        files.insert(LOG.to_string(), json_lines(&log));
        let stats = BTreeMap::from([
            ("gaussians".to_string(), model.gaussians() as f64),
            ("sentences".to_string(), sentences as f64),
            ("frames".to_string(), frames as f64),
        ]);
        // `training_s` is the EM rounds alone; the features apart.
        let mut out = ArtifactOutput::timed(files, stats, "training_s", training_started);
        out.timings.insert("features_s".to_string(), features_s);
        Ok(out)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
        if get("sentences") == 0.0 {
            return "no acoustic model needed (every recording imports its TextGrid)".into();
        }
        format!(
            "acoustic model of {} Gaussians from {} sentences ({:.1} min)",
            get("gaussians"),
            get("sentences"),
            get("frames") / 6000.0
        )
    }
}
