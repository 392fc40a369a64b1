//! Key names of the metadata written into every Parquet file and field.

/// Version of the dataset layout as a whole (directory structure, manifest
/// format, metadata keys). Each table also has its own schema version.
pub const FORMAT_VERSION: u32 = 1;

/// Parquet key-value metadata: the table this shard belongs to.
pub const META_TABLE: &str = "gesture.table";
/// Parquet key-value metadata: the table's schema version.
pub const META_SCHEMA_VERSION: &str = "gesture.schema_version";
/// Parquet key-value metadata: the dataset format version.
pub const META_FORMAT_VERSION: &str = "gesture.format_version";
/// Parquet key-value metadata: the stage that produced the shard.
pub const META_STAGE: &str = "gesture.stage";
/// Parquet key-value metadata: the code version of that stage.
pub const META_STAGE_VERSION: &str = "gesture.stage_version";
/// Parquet key-value metadata: blake3 of the stage's canonical params JSON.
pub const META_PARAMS_HASH: &str = "gesture.params_hash";

/// Arrow field metadata: the column's one-line description.
pub const FIELD_DOC_KEY: &str = "gesture.doc";
/// Arrow field metadata: the column's unit (empty when unitless).
pub const FIELD_UNIT_KEY: &str = "gesture.unit";
