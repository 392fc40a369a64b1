//! `gesture inspect`: schema, row count and first rows of a table or file.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray};
use arrow::compute::concat_batches;
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use arrow::util::display::{ArrayFormatter, FormatOptions};
use arrow::util::pretty::pretty_format_batches;
use gesture_schemas::{FIELD_DOC_KEY, FIELD_UNIT_KEY};

use crate::engine::config::Config;
use crate::engine::parquet_io;
use crate::error::PipelineError;
use crate::stages::registry::pipeline;

/// Resolve `target`: a Parquet file, a table folder, a table name in
/// `build` (`sentences`), or `<stage>/_failures`.
pub fn resolve(target: &str, build: &Path) -> Result<PathBuf, PipelineError> {
    let p = Path::new(target);
    if p.exists() {
        return Ok(p.to_path_buf());
    }
    let mut candidates = Vec::new();
    let graph = pipeline(&Config::default());
    for stage in graph.stages() {
        let dir = build.join(stage.name());
        let table = matches!(stage.output(), crate::stages::Output::Table(_));
        if table && (target == stage.output().name() || target == stage.name()) {
            candidates.push(dir.join(stage.output().name()));
        }
        if target == format!("{}/_failures", stage.name())
            || target == format!("{}_failures", stage.name())
        {
            candidates.push(dir.join("_failures"));
        }
    }
    if let Some(dir) = candidates.into_iter().find(|d| d.exists()) {
        return Ok(dir);
    }
    let known: Vec<String> = graph
        .stages()
        .filter(|s| matches!(s.output(), crate::stages::Output::Table(_)))
        .flat_map(|s| {
            [
                s.output().name().to_string(),
                format!("{}/_failures", s.name()),
            ]
        })
        .collect();
    Err(PipelineError::Other(format!(
        "'{target}' is neither a file nor a built table in {}; tables: {}",
        build.display(),
        known.join(", ")
    )))
}

/// Parquet files of a table folder (or the file itself), sorted.
fn parquet_files(path: &Path) -> Result<Vec<PathBuf>, PipelineError> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(PipelineError::io(path))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    Ok(files)
}

pub fn inspect(path: &Path, head: usize) -> Result<String, PipelineError> {
    let files = parquet_files(path)?;
    let mut out = String::new();
    let Some(first) = files.first() else {
        let _ = writeln!(out, "{}: no Parquet files", path.display());
        return Ok(out);
    };
    let info = parquet_io::file_info(first)?;
    let (kv, schema) = (info.key_values, info.schema);
    let mut rows = 0i64;
    for f in &files {
        rows += parquet_io::file_info(f)?.rows;
    }
    let _ = writeln!(out, "{}", path.display());
    let meta: Vec<String> = kv
        .iter()
        .filter(|(k, _)| k.starts_with("gesture."))
        .map(|(k, v)| format!("{}={}", k.trim_start_matches("gesture."), v))
        .collect();
    let _ = writeln!(out, "  {}", meta.join("  "));
    let _ = writeln!(out, "  {} file(s), {rows} rows\n\ncolumns:", files.len());
    for f in schema.fields() {
        let doc = f
            .metadata()
            .get(FIELD_DOC_KEY)
            .map(String::as_str)
            .unwrap_or("");
        let unit = f
            .metadata()
            .get(FIELD_UNIT_KEY)
            .map(|u| format!(" [{u}]"))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "  {:<22} {:<12} {doc}{unit}",
            f.name(),
            short_type(f.data_type())
        );
    }
    if head > 0 {
        let mut batches = Vec::new();
        let mut have = 0;
        for f in &files {
            if have >= head {
                break;
            }
            let b = parquet_io::read(f)?;
            let take = (head - have).min(b.num_rows());
            have += take;
            batches.push(b.slice(0, take));
        }
        let batch =
            concat_batches(&schema, &batches).map_err(|e| PipelineError::Other(e.to_string()))?;
        let table = pretty_format_batches(&[truncated_cells(&batch)?])
            .map_err(|e| PipelineError::Other(e.to_string()))?;
        let _ = writeln!(out, "\nfirst {have} rows:\n{table}");
    }
    Ok(out)
}

/// The batch as text columns, each cell cut to a readable width.
fn truncated_cells(batch: &RecordBatch) -> Result<RecordBatch, PipelineError> {
    const WIDTH: usize = 60;
    let opts = FormatOptions::default().with_null("null");
    let mut fields = Vec::new();
    let mut columns: Vec<ArrayRef> = Vec::new();
    for (f, col) in batch.schema().fields().iter().zip(batch.columns()) {
        let fmt = ArrayFormatter::try_new(col.as_ref(), &opts)
            .map_err(|e| PipelineError::Other(e.to_string()))?;
        let cells: Vec<String> = (0..col.len())
            .map(|i| {
                let s = fmt.value(i).to_string();
                if s.chars().count() > WIDTH {
                    format!("{}...", s.chars().take(WIDTH - 3).collect::<String>())
                } else {
                    s
                }
            })
            .collect();
        fields.push(Field::new(f.name(), DataType::Utf8, false));
        columns.push(Arc::new(StringArray::from(cells)));
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns)
        .map_err(|e| PipelineError::Other(e.to_string()))
}

fn short_type(t: &arrow::datatypes::DataType) -> String {
    use arrow::datatypes::DataType::*;
    match t {
        List(f) => format!("List<{}>", short_type(f.data_type())),
        FixedSizeList(f, n) => format!("{}[{n}]", short_type(f.data_type())),
        Struct(fs) => format!(
            "Struct<{}>",
            fs.iter()
                .map(|f| f.name().as_str())
                .collect::<Vec<_>>()
                .join(",")
        ),
        other => format!("{other}"),
    }
}

/// The model's input vector under `config`: one line per dimension (index,
/// group, name), then the width of each group.
pub fn layout(config: &crate::engine::config::Config) -> String {
    use gesture_stages::text::layout::{Group, layout};
    use gesture_stages::text::questions::QuestionSet;
    let dims = layout(
        &config.model.inputs,
        &QuestionSet::builtin(),
        gesture_stages::embed::WIDTH,
        config.audio_features.numcep,
    );
    let mut out = String::from("index\tgroup\tname\n");
    for (i, d) in dims.iter().enumerate() {
        out.push_str(&format!("{i}\t{}\t{}\n", d.group.name(), d.name));
    }
    let text = dims.iter().filter(|d| d.group != Group::Audio).count();
    out.push_str(&format!(
        "{} dimensions: {text} text + {} audio (",
        dims.len(),
        dims.len() - text
    ));
    let groups: Vec<String> = Group::ALL
        .iter()
        .filter_map(|g| {
            let n = dims.iter().filter(|d| d.group == *g).count();
            (n > 0).then(|| format!("{} {n}", g.name()))
        })
        .collect();
    out.push_str(&groups.join(", "));
    out.push_str(")\n");
    out
}
