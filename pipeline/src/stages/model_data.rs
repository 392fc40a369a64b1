//! What every model fitting stage reads, planned and read in one place: the
//! train and dev splits' text features, audio features and DAE codes (one
//! input per recording), and the vectoriser's normalisation (audio_stats,
//! embedding_stats). The gesture network, its ablations and the ridge
//! baseline plan their shard with [`plan_model_data`] and read it back with
//! [`ModelData::read`]; the names they share are the constants below, so a
//! planner and its reader cannot disagree on one.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_nn::gesture::inputs::{extend, recording_rows};
use gesture_nn::gesture::windows::Sequences;
use gesture_text::layout::Group;
use gesture_text::questions::QuestionSet;
use gesture_text::vector::Vectoriser;

use super::audio_features::AudioFeatures;
use super::audio_stats::AudioStats;
use super::dae_codes::DaeCodes;
use super::embedding_stats::EmbeddingStats;
use super::ingest::Ingest;
use super::plan::{add_corpus_shard, add_split};
use super::text_features::TextFeatures;
use super::{Ctx, Family, Inputs, Plan, StageRef, TableIn};
use crate::error::PipelineError;

/// The input families of one split's tables, one member per recording.
#[derive(Debug, Clone)]
pub struct SplitTables {
    /// The split, as ingest labels recordings.
    pub split: &'static str,
    pub text: Family,
    pub audio: Family,
    pub codes: Family,
}

pub const TRAIN: SplitTables = SplitTables {
    split: "train",
    text: Family::named("text_features"),
    audio: Family::named("audio_features"),
    codes: Family::named("dae_codes"),
};

pub const DEV: SplitTables = SplitTables {
    split: "dev",
    text: Family::named("dev_text_features"),
    audio: Family::named("dev_audio_features"),
    codes: Family::named("dev_dae_codes"),
};

/// The vectoriser's normalisation.
pub const AUDIO_STATS: TableIn = TableIn("audio_stats");
pub const EMBEDDING_STATS: TableIn = TableIn("embedding_stats");

const TEXT: StageRef = StageRef::of::<TextFeatures>();
const AUDIO: StageRef = StageRef::of::<AudioFeatures>();
const CODES: StageRef = StageRef::of::<DaeCodes>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();

/// The stages a model fitting stage reads (its `UPSTREAM`).
pub const MODEL_UPSTREAM: &[StageRef] = &[
    TEXT,
    AUDIO,
    CODES,
    StageRef::of::<AudioStats>(),
    StageRef::of::<EmbeddingStats>(),
    RECORDINGS,
];

/// [`plan_model_data`] when the config asks for the model (`wanted`), else
/// nothing to build.
pub fn plan_model_data_if(ctx: &Ctx<'_>, me: &str, wanted: bool) -> Result<Plan, PipelineError> {
    if !wanted {
        return Ok(Plan::new(Vec::new()));
    }
    plan_model_data(ctx, me)
}

/// Stage `me`'s one shard over the train and dev splits.
pub fn plan_model_data(ctx: &Ctx<'_>, me: &str) -> Result<Plan, PipelineError> {
    let mut inputs = Inputs::default();
    add_corpus_shard(
        ctx,
        me,
        StageRef::of::<AudioStats>(),
        AUDIO_STATS,
        &mut inputs,
    )?;
    let embedding = StageRef::of::<EmbeddingStats>();
    add_corpus_shard(ctx, me, embedding, EMBEDDING_STATS, &mut inputs)?;
    for split in [TRAIN, DEV] {
        for (stage, family) in [
            (TEXT, &split.text),
            (AUDIO, &split.audio),
            (CODES, &split.codes),
        ] {
            add_split(
                ctx,
                me,
                (stage, RECORDINGS),
                split.split,
                family,
                &mut inputs,
            )?;
        }
    }
    Ok(Plan::one(inputs))
}

/// The vectoriser of input `groups` over the planned stats inputs.
pub fn vectoriser_of(inputs: &Inputs, groups: &[Group]) -> Result<Vectoriser, InputError> {
    Vectoriser::new(
        groups,
        QuestionSet::builtin(),
        &inputs.read(AUDIO_STATS)?,
        &inputs.read(EMBEDDING_STATS)?,
    )
}

/// One split as model rows: inputs and codes, frame by frame.
pub struct SplitRows {
    pub x: Sequences,
    pub codes: Sequences,
    /// Sentences left out because some frame has no code.
    pub without_codes: usize,
}

/// The train and dev rows of a planned model shard, vectorised.
pub struct ModelData {
    pub vectoriser: Vectoriser,
    pub train: SplitRows,
    pub dev: SplitRows,
}

impl ModelData {
    /// Read the shard planned by [`plan_model_data`] with input `groups`.
    pub fn read(inputs: &Inputs, groups: &[Group]) -> Result<Self, InputError> {
        let vectoriser = vectoriser_of(inputs, groups)?;
        Ok(ModelData {
            train: split_rows(inputs, &vectoriser, &TRAIN)?,
            dev: split_rows(inputs, &vectoriser, &DEV)?,
            vectoriser,
        })
    }
}

/// Every recording of `split` as model rows.
fn split_rows(
    inputs: &Inputs,
    v: &Vectoriser,
    split: &SplitTables,
) -> Result<SplitRows, InputError> {
    let (mut x, mut y) = (Sequences::new(v.width()), Sequences::new(0));
    let mut without = 0;
    let audio: BTreeMap<&str, _> = inputs.tables(&split.audio).into_iter().collect();
    let codes: BTreeMap<&str, _> = inputs.tables(&split.codes).into_iter().collect();
    for (id, text) in inputs.tables(&split.text) {
        let (Some(a), Some(c)) = (audio.get(id), codes.get(id)) else {
            continue;
        };
        let rows = recording_rows(v, &text.read()?, &a.read()?, Some(&c.read()?))
            .map_err(|e| e.in_file(&format!("text_features/{id}.parquet")))?;
        let codes = rows.codes.expect("codes were given");
        if y.width == 0 {
            y = Sequences::new(codes.width);
        }
        extend(&mut x, &rows.inputs);
        extend(&mut y, &codes);
        without += rows.without_codes;
    }
    Ok(SplitRows {
        x,
        codes: y,
        without_codes: without,
    })
}
