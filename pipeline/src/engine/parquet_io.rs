//! Parquet encoding and decoding of shards.

use std::fs::File;
use std::path::Path;

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use arrow_select::concat::concat_batches;
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};

use crate::error::PipelineError;

/// zstd level: level 3 is zstd's own default, a good size/speed balance.
const ZSTD_LEVEL: i32 = 3;

/// Encode `batch` as one Parquet file (zstd, column-chunk
/// statistics) carrying `metadata` as key-value metadata. Deterministic:
/// the same batch and metadata give the same bytes.
pub fn encode(batch: &RecordBatch, metadata: &[(&str, String)]) -> Result<Vec<u8>, String> {
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(ZSTD_LEVEL).map_err(|e| e.to_string())?,
        ))
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.to_string(), v.clone()))
                .collect(),
        ))
        .build();
    let mut buf = Vec::new();
    let mut w =
        ArrowWriter::try_new(&mut buf, batch.schema(), Some(props)).map_err(|e| e.to_string())?;
    w.write(batch).map_err(|e| e.to_string())?;
    w.close().map_err(|e| e.to_string())?;
    Ok(buf)
}

/// Read a whole Parquet file into one batch.
pub fn read(path: &Path) -> Result<RecordBatch, PipelineError> {
    let err = |m: String| PipelineError::Parquet {
        path: path.to_path_buf(),
        message: m,
    };
    let f = File::open(path).map_err(PipelineError::io(path))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| err(e.to_string()))?;
    let schema: SchemaRef = builder.schema().clone();
    let reader = builder.build().map_err(|e| err(e.to_string()))?;
    let batches: Vec<RecordBatch> = reader
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    concat_batches(&schema, &batches).map_err(|e| err(e.to_string()))
}

/// What a Parquet footer says about its file.
pub struct FileInfo {
    pub key_values: Vec<(String, String)>,
    pub rows: i64,
    pub schema: SchemaRef,
}

/// Key-value metadata, row count and schema of a Parquet file, without reading data.
pub fn file_info(path: &Path) -> Result<FileInfo, PipelineError> {
    let err = |m: String| PipelineError::Parquet {
        path: path.to_path_buf(),
        message: m,
    };
    let f = File::open(path).map_err(PipelineError::io(path))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| err(e.to_string()))?;
    let md = builder.metadata().file_metadata();
    let kv = md
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    Ok(FileInfo {
        key_values: kv,
        rows: md.num_rows(),
        schema: builder.schema().clone(),
    })
}
