//! The model's input vector per frame: the vectoriser that turns
//! `text_features` and `audio_features` rows into a row-major matrix in
//! [`super::layout`]'s order, continuous features z-normalised with
//! training-split statistics. Owns the normalisation rule.

use std::collections::HashMap;

use arrow_array::RecordBatch;
use arrow_array::{Array, BooleanArray, Float64Array, Int32Array, ListArray, StringArray};

use crate::features::{Bme, POSITIONS};
use crate::layout::{AUDIO_SCALARS, CONTEXT, Dim, Group, layout};
use crate::questions::QuestionSet;
use gesture_core::columns::{float_list, frame_keys};
use gesture_core::error::InputError;
use gesture_lexicon::{PHONES, phone_index};

/// Per-dimension `(mean, 1 / std)`; a std below 1e-8 (a constant
/// dimension) divides by 1.
#[derive(Debug, Clone, PartialEq)]
struct Norm(Vec<(f32, f32)>);

impl Norm {
    /// The rows of a stats table (`feature`, `dim`, `mean`, `std`) for `features`, in that order.
    fn from_stats(stats: &RecordBatch, table: &str, features: &[&str]) -> Result<Self, InputError> {
        let col = |name: &str| {
            stats
                .column_by_name(name)
                .ok_or_else(|| InputError::at(format!("{table}.{name}"), "missing column"))
        };
        let feature = col("feature")?
            .as_any()
            .downcast_ref::<StringArray>()
            .ok_or_else(|| InputError::at(format!("{table}.feature"), "not a string column"))?;
        let dim = col("dim")?
            .as_any()
            .downcast_ref::<Int32Array>()
            .ok_or_else(|| InputError::at(format!("{table}.dim"), "not an Int32 column"))?;
        let f64s = |name: &str| {
            col(name)?
                .as_any()
                .downcast_ref::<Float64Array>()
                .cloned()
                .ok_or_else(|| InputError::at(format!("{table}.{name}"), "not a Float64 column"))
        };
        let (mean, std) = (f64s("mean")?, f64s("std")?);
        let mut out = Vec::new();
        for f in features {
            let mut rows: Vec<(i32, usize)> = (0..stats.num_rows())
                .filter(|&r| feature.value(r) == *f)
                .map(|r| (dim.value(r), r))
                .collect();
            rows.sort_unstable();
            if rows.is_empty() {
                return Err(InputError::at(table, format!("no statistics for {f}")));
            }
            for (_, r) in rows {
                let s = std.value(r);
                let inv = if s < 1e-8 { 1.0 } else { 1.0 / s };
                out.push((mean.value(r) as f32, inv as f32));
            }
        }
        Ok(Self(out))
    }
}

/// Turns per-frame table rows into the model's input matrix.
#[derive(Debug, Clone)]
pub struct Vectoriser {
    groups: Vec<Group>,
    questions: QuestionSet,
    embedding: Norm,
    audio: Norm,
    numcep: usize,
}

impl Vectoriser {
    /// `audio_stats` and `embedding_stats` are the training split's statistics.
    pub fn new(
        groups: &[Group],
        questions: QuestionSet,
        audio_stats: &RecordBatch,
        embedding_stats: &RecordBatch,
    ) -> Result<Self, InputError> {
        let mut mfcc_and_scalars = vec!["mfcc"];
        mfcc_and_scalars.extend(AUDIO_SCALARS);
        let audio = Norm::from_stats(audio_stats, "audio_stats", &mfcc_and_scalars)?;
        let embedding = Norm::from_stats(embedding_stats, "embedding_stats", &["embedding"])?;
        let numcep = audio.0.len() - AUDIO_SCALARS.len();
        let groups = Group::ALL
            .into_iter()
            .filter(|g| groups.contains(g))
            .collect();
        Ok(Self {
            groups,
            questions,
            embedding,
            audio,
            numcep,
        })
    }

    pub fn layout(&self) -> Vec<Dim> {
        layout(
            &self.groups,
            &self.questions,
            self.embedding.0.len(),
            self.numcep,
        )
    }

    pub fn width(&self) -> usize {
        self.layout().len()
    }

    /// One row per row of `text` (a text_features batch), `width()` values
    /// each, row-major; each row's audio is the `audio` (audio_features) row
    /// of the same sentence and frame, which must exist.
    pub fn matrix(&self, text: &RecordBatch, audio: &RecordBatch) -> Result<Vec<f32>, InputError> {
        let t = TextColumns::of(text)?;
        let (tsid, tframe) = frame_keys(text, "text_features")?;
        let (asid, aframe) = frame_keys(audio, "audio_features")?;
        let audio_row: HashMap<(&str, i32), usize> = (0..audio.num_rows())
            .map(|r| ((asid.value(r), aframe.value(r)), r))
            .collect();
        let (mfcc, numcep) = float_list(audio, "mfcc", "audio_features.mfcc")?;
        let scalars: Vec<&arrow_array::Float32Array> = AUDIO_SCALARS
            .iter()
            .map(|s| {
                audio
                    .column_by_name(s)
                    .and_then(|c| c.as_any().downcast_ref::<arrow_array::Float32Array>())
                    .ok_or_else(|| InputError::at(format!("audio_features.{s}"), "missing column"))
            })
            .collect::<Result<_, _>>()?;
        let uses_audio = self.groups.contains(&Group::Audio);
        if uses_audio && audio.num_rows() > 0 && numcep != self.numcep {
            return Err(InputError::at(
                "audio_features.mfcc",
                format!("{numcep} MFCCs where audio_stats has {}", self.numcep),
            ));
        }
        let width = self.width();
        let mut out = vec![0.0f32; text.num_rows() * width];
        for (r, row) in out.chunks_exact_mut(width).enumerate() {
            let mut at = 0;
            for g in &self.groups {
                match g {
                    Group::Phone => {
                        row[at + t.phone(r)?] = 1.0;
                        at += PHONES.len();
                    }
                    Group::FramePosition => {
                        row[at + t.bme(&t.frame_in_phone, r, "frame_in_phone")?.index()] = 1.0;
                        at += 3;
                    }
                    Group::Questions => {
                        let q = t.questions.value(r);
                        let q = q.as_any().downcast_ref::<BooleanArray>().ok_or_else(|| {
                            InputError::at("text_features.questions", "not a list of booleans")
                        })?;
                        if q.len() != self.questions.len() {
                            return Err(InputError::at(
                                format!("text_features.questions row {r}"),
                                format!(
                                    "{} answers for {} questions",
                                    q.len(),
                                    self.questions.len()
                                ),
                            ));
                        }
                        for (i, b) in q.iter().enumerate() {
                            row[at + i] = if b == Some(true) { 1.0 } else { 0.0 };
                        }
                        at += q.len();
                    }
                    Group::Context => {
                        for c in &t.context {
                            row[at + t.phone_in(c, r)?] = 1.0;
                            at += PHONES.len();
                        }
                    }
                    Group::Embedding => {
                        let n = self.embedding.0.len();
                        if !t.word_index.is_null(r) {
                            let v = t.embedding.value(r);
                            let v = v
                                .as_any()
                                .downcast_ref::<arrow_array::Float32Array>()
                                .filter(|v| v.len() == n)
                                .ok_or_else(|| {
                                    InputError::at(
                                        format!("text_features.embedding row {r}"),
                                        format!("expected {n} Float32 values"),
                                    )
                                })?;
                            for (d, (m, inv)) in self.embedding.0.iter().enumerate() {
                                row[at + d] = (v.value(d) - m) * inv;
                            }
                        }
                        at += n;
                    }
                    Group::Structure => {
                        for c in &t.positions {
                            if !c.is_null(r) {
                                row[at + t.bme(c, r, "positions")?.index()] = 1.0;
                            }
                            at += 3;
                        }
                    }
                    Group::Stress => {
                        if !t.stress.is_null(r) {
                            let k = t.stress.value(r);
                            if !(0..3).contains(&k) {
                                return Err(InputError::at(
                                    format!("text_features.stress row {r}"),
                                    format!("{k} is not a stress of 0, 1 or 2"),
                                ));
                            }
                            row[at + k as usize] = 1.0;
                        }
                        at += 3;
                    }
                    Group::Audio => {
                        let a = *audio_row
                            .get(&(tsid.value(r), tframe.value(r)))
                            .ok_or_else(|| {
                                InputError::new(format!(
                                    "{} frame {} has text features but no audio_features row",
                                    tsid.value(r),
                                    tframe.value(r)
                                ))
                            })?;
                        let values = mfcc[a * numcep..(a + 1) * numcep]
                            .iter()
                            .copied()
                            .chain(scalars.iter().map(|c| c.value(a)));
                        for (d, (x, (m, inv))) in values.zip(&self.audio.0).enumerate() {
                            row[at + d] = (x - m) * inv;
                        }
                        at += self.audio.0.len();
                    }
                }
            }
            debug_assert_eq!(at, width);
        }
        Ok(out)
    }
}

/// The text_features columns the vectoriser reads.
struct TextColumns {
    phone: StringArray,
    frame_in_phone: StringArray,
    context: Vec<StringArray>,
    questions: ListArray,
    word_index: Int32Array,
    embedding: ListArray,
    positions: Vec<StringArray>,
    stress: Int32Array,
}

impl TextColumns {
    fn of(b: &RecordBatch) -> Result<Self, InputError> {
        fn get<T: Clone + 'static>(b: &RecordBatch, name: &str) -> Result<T, InputError> {
            b.column_by_name(name)
                .and_then(|c| c.as_any().downcast_ref::<T>().cloned())
                .ok_or_else(|| {
                    InputError::at(
                        format!("text_features.{name}"),
                        "missing column or wrong type",
                    )
                })
        }
        Ok(Self {
            phone: get(b, "phone")?,
            frame_in_phone: get(b, "frame_in_phone")?,
            context: CONTEXT
                .iter()
                .map(|c| get(b, c))
                .collect::<Result<_, _>>()?,
            questions: get(b, "questions")?,
            word_index: get(b, "word_index")?,
            embedding: get(b, "embedding")?,
            positions: POSITIONS
                .iter()
                .map(|c| get(b, c))
                .collect::<Result<_, _>>()?,
            stress: get(b, "stress")?,
        })
    }

    fn phone(&self, r: usize) -> Result<usize, InputError> {
        self.phone_in(&self.phone, r)
    }

    fn phone_in(&self, c: &StringArray, r: usize) -> Result<usize, InputError> {
        phone_index(c.value(r)).ok_or_else(|| {
            InputError::at(
                format!("text_features row {r}"),
                format!("{:?} is not a phone of the 41-symbol set", c.value(r)),
            )
        })
    }

    fn bme(&self, c: &StringArray, r: usize, what: &str) -> Result<Bme, InputError> {
        Bme::parse(c.value(r)).ok_or_else(|| {
            InputError::at(
                format!("text_features.{what} row {r}"),
                format!("{:?} is not B, M or E", c.value(r)),
            )
        })
    }
}

#[cfg(test)]
mod tests;
