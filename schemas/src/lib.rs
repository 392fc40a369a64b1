//! The on-disk dataset format.
//!
//! Every table is a directory of Parquet shards (one shard per recording,
//! zstd, row-group statistics) plus `_manifest.json`. This crate is the single
//! source of truth for what each table holds: its Arrow schema, version, grain,
//! and a one-line doc plus unit for every column. The column docs travel with
//! the data: they are attached to the Arrow fields as metadata
//! (`gesture.doc`, `gesture.unit`), so pyarrow, polars and DuckDB users see
//! them too.

mod column;
mod frame_grid;
mod markdown;
mod metadata;
mod tables;

pub use column::{ColumnDef, TableDef, TableStatus};
pub use frame_grid::FrameGrid;
pub use markdown::{table_markdown, tables_markdown};
pub use metadata::{
    FIELD_DOC_KEY, FIELD_UNIT_KEY, FORMAT_VERSION, META_FORMAT_VERSION, META_PARAMS_HASH,
    META_SCHEMA_VERSION, META_STAGE, META_STAGE_VERSION, META_TABLE,
};
pub use tables::{
    ALIGNMENTS, AUDIO_FEATURES, AUDIO_STATS, DAE_CODES, EMBEDDING_STATS, FAILURES, LEXICON,
    METRICS, MOTION, MOTION_STATS, PREDICTIONS, RECORDINGS, SENTENCES, TEXT_FEATURES, TRAINING_LOG,
    WORD_EMBEDDINGS, all_tables, table,
};
