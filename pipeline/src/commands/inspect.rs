//! `gesture inspect`: schema, row count and first rows of a table or file.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use arrow_array::RecordBatch;
use arrow_array::{
    Array, BooleanArray, FixedSizeListArray, Float32Array, Float64Array, Int8Array, Int16Array,
    Int32Array, Int64Array, LargeStringArray, ListArray, StringArray, StructArray, UInt8Array,
    UInt16Array, UInt32Array, UInt64Array,
};
use arrow_select::concat::concat_batches;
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
        let _ = writeln!(out, "\nfirst {have} rows:\n{}", text_table(&batch));
    }
    Ok(out)
}

/// The batch as a text table (`| cell |` rows between `+---+` rules), each
/// cell cut to a readable width. Written here rather than taken from
/// arrow's pretty printer: that one comes with arrow-cast and arrow-ord,
/// over two minutes of a clean release build on two cores, for this one
/// command.
fn text_table(batch: &RecordBatch) -> String {
    const WIDTH: usize = 60;
    let cut = |s: String| {
        if s.chars().count() > WIDTH {
            format!("{}...", s.chars().take(WIDTH - 3).collect::<String>())
        } else {
            s
        }
    };
    let header: Vec<String> = batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    let rows: Vec<Vec<String>> = (0..batch.num_rows())
        .map(|r| {
            batch
                .columns()
                .iter()
                .map(|c| cut(cell(c.as_ref(), r)))
                .collect()
        })
        .collect();
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let rule: String = widths.iter().fold("+".to_string(), |mut s, w| {
        s.push_str(&"-".repeat(w + 2));
        s.push('+');
        s
    });
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .fold("|".to_string(), |mut s, (c, w)| {
                let pad = w - c.chars().count();
                let _ = write!(s, " {c}{} |", " ".repeat(pad));
                s
            })
    };
    let mut out = format!("{rule}\n{}\n{rule}\n", line(&header));
    for r in &rows {
        let _ = writeln!(out, "{}", line(r));
    }
    out.push_str(&rule);
    out
}

/// One value as text: strings as they are, numbers as Rust prints them
/// (floats with their shortest round-trip digits), lists in brackets,
/// structs as `{field: value, ...}`, nulls as `null`.
fn cell(col: &dyn Array, i: usize) -> String {
    if col.is_null(i) {
        return "null".into();
    }
    let any = col.as_any();
    macro_rules! scalar {
        ($($t:ty),*) => {$(
            if let Some(a) = any.downcast_ref::<$t>() {
                return format!("{:?}", a.value(i));
            }
        )*};
    }
    if let Some(a) = any.downcast_ref::<StringArray>() {
        return a.value(i).to_string();
    }
    if let Some(a) = any.downcast_ref::<LargeStringArray>() {
        return a.value(i).to_string();
    }
    scalar!(
        Float32Array,
        Float64Array,
        Int8Array,
        Int16Array,
        Int32Array,
        Int64Array,
        UInt8Array,
        UInt16Array,
        UInt32Array,
        UInt64Array,
        BooleanArray
    );
    let list = |values: &dyn Array| {
        let items: Vec<String> = (0..values.len()).map(|j| cell(values, j)).collect();
        format!("[{}]", items.join(", "))
    };
    if let Some(a) = any.downcast_ref::<ListArray>() {
        return list(a.value(i).as_ref());
    }
    if let Some(a) = any.downcast_ref::<FixedSizeListArray>() {
        return list(a.value(i).as_ref());
    }
    if let Some(a) = any.downcast_ref::<StructArray>() {
        let fields: Vec<String> = a
            .fields()
            .iter()
            .zip(a.columns())
            .map(|(f, c)| format!("{}: {}", f.name(), cell(c.as_ref(), i)))
            .collect();
        return format!("{{{}}}", fields.join(", "));
    }
    format!("<{}>", col.data_type())
}

fn short_type(t: &arrow_schema::DataType) -> String {
    use arrow_schema::DataType::*;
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
    use gesture_text::layout::{Group, layout};
    use gesture_text::questions::QuestionSet;
    let dims = layout(
        &config.model.inputs,
        &QuestionSet::builtin(),
        gesture_embed::WIDTH,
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
