//! Every table of the dataset. Times are seconds from the start of the
//! recording's audio; frame indices are on the shared [`crate::FrameGrid`].

use std::sync::Arc;

use arrow_schema::{DataType, Field, Fields};

use crate::column::{ColumnDef, TableDef, TableStatus};

fn utf8() -> DataType {
    DataType::Utf8
}
fn i32_() -> DataType {
    DataType::Int32
}
fn i64_() -> DataType {
    DataType::Int64
}
fn f32_() -> DataType {
    DataType::Float32
}
fn f64_() -> DataType {
    DataType::Float64
}
fn bool_() -> DataType {
    DataType::Boolean
}
fn list_of(item: DataType) -> DataType {
    DataType::List(Arc::new(Field::new("item", item, true)))
}
fn fixed_f32(n: i32) -> DataType {
    DataType::FixedSizeList(Arc::new(Field::new("item", DataType::Float32, false)), n)
}
fn list_utf8() -> DataType {
    list_of(DataType::Utf8)
}
fn list_i32() -> DataType {
    list_of(DataType::Int32)
}
fn list_f32() -> DataType {
    list_of(DataType::Float32)
}
fn f32x3() -> DataType {
    fixed_f32(3)
}

/// Struct type of one transcript word in `recordings.words`.
pub(crate) fn transcript_word_type() -> DataType {
    DataType::Struct(Fields::from(vec![
        Field::new("segment", DataType::Int32, false),
        Field::new("word", DataType::Utf8, false),
        Field::new("start_s", DataType::Float64, true),
        Field::new("end_s", DataType::Float64, true),
        Field::new("time_error", DataType::Utf8, true),
    ]))
}
fn transcript_words() -> DataType {
    list_of(transcript_word_type())
}

/// Struct type of one word in `sentences.words`.
pub(crate) fn sentence_word_type() -> DataType {
    DataType::Struct(Fields::from(vec![
        Field::new("word", DataType::Utf8, false),
        Field::new("start_s", DataType::Float64, true),
        Field::new("end_s", DataType::Float64, true),
    ]))
}
fn sentence_words() -> DataType {
    list_of(sentence_word_type())
}

const fn col(
    name: &'static str,
    data_type: fn() -> DataType,
    nullable: bool,
    unit: &'static str,
    doc: &'static str,
) -> ColumnDef {
    ColumnDef {
        name,
        data_type,
        nullable,
        unit,
        doc,
    }
}

const RECORDING_ID: ColumnDef = col(
    "recording_id",
    utf8,
    false,
    "",
    "Recording name: the audio file's stem, e.g. Recording_001 or TestSeq001",
);
const SENTENCE_ID: ColumnDef = col(
    "sentence_id",
    utf8,
    false,
    "",
    "Sentence key: <recording_id>_s<index, 4 digits>, e.g. Recording_001_s0007",
);
const FRAME: ColumnDef = col(
    "frame",
    i32_,
    false,
    "frames @ fps",
    "Frame index within the sentence, 0-based; recording frame = sentences.frame_start + frame",
);
const FRAME_TIME: ColumnDef = col(
    "time_s",
    f64_,
    false,
    "s",
    "Time of the frame from the start of the recording: (frame_start + frame) / fps",
);

mod corpus;
mod features;
mod motion;

pub use corpus::{ALIGNMENTS, FAILURES, LEXICON, RECORDINGS, SENTENCES};
pub use features::{AUDIO_FEATURES, AUDIO_STATS, EMBEDDING_STATS, TEXT_FEATURES, WORD_EMBEDDINGS};
pub use motion::{DAE_CODES, METRICS, MOTION, MOTION_STATS, PREDICTIONS, TRAINING_LOG};

/// Every table, in pipeline order.
pub fn all_tables() -> &'static [TableDef] {
    &[
        RECORDINGS,
        SENTENCES,
        LEXICON,
        ALIGNMENTS,
        WORD_EMBEDDINGS,
        EMBEDDING_STATS,
        AUDIO_FEATURES,
        AUDIO_STATS,
        TEXT_FEATURES,
        MOTION,
        MOTION_STATS,
        DAE_CODES,
        PREDICTIONS,
        TRAINING_LOG,
        METRICS,
        FAILURES,
    ]
}

/// A table by name.
pub fn table(name: &str) -> Option<&'static TableDef> {
    all_tables().iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_builds_a_schema_with_documented_unique_columns() {
        for t in all_tables() {
            let schema = t.schema();
            assert_eq!(schema.fields().len(), t.columns.len(), "{}", t.name);
            let mut names: Vec<_> = t.columns.iter().map(|c| c.name).collect();
            names.sort();
            names.dedup();
            assert_eq!(
                names.len(),
                t.columns.len(),
                "duplicate column in {}",
                t.name
            );
            for c in t.columns {
                assert!(!c.doc.is_empty(), "{}.{} has no doc", t.name, c.name);
            }
        }
    }

    #[test]
    fn frame_tables_have_an_explicit_frame_index_and_time() {
        for t in all_tables().iter().filter(|t| t.grain.contains("frame)")) {
            assert!(t.column_index("frame").is_some(), "{}", t.name);
            assert!(t.column_index("time_s").is_some(), "{}", t.name);
        }
    }

    #[test]
    fn tables_are_found_by_name() {
        assert_eq!(table("sentences").unwrap().stage, "segment");
        assert!(table("nope").is_none());
    }
}
