//! Reading the feature columns of per-frame tables, and running statistics
//! over them (shared by motion, audio features and their stats stages).
//!
//! Knows column shapes only, not any stage's schema or rules.

use arrow_array::RecordBatch;
use arrow_array::{Array, Float32Array, ListArray};

use crate::error::InputError;

/// A `List<Float32>` column as row-major values, with its width (every row
/// must have the same length). `field` names the column in errors.
/// Column `name` of `batch` (a `table` batch) as array type `T`; the
/// error names `table.name`.
pub fn column<'a, T: 'static>(
    batch: &'a RecordBatch,
    table: &str,
    name: &str,
) -> Result<&'a T, InputError> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| InputError::at(format!("{table}.{name}"), "missing column or wrong type"))
}

pub fn float_list(
    batch: &RecordBatch,
    column: &str,
    field: &str,
) -> Result<(Vec<f32>, usize), InputError> {
    let list = batch
        .column_by_name(column)
        .and_then(|c| c.as_any().downcast_ref::<ListArray>())
        .ok_or_else(|| InputError::at(field, "missing, or not a list column"))?;
    let values = list
        .values()
        .as_any()
        .downcast_ref::<Float32Array>()
        .ok_or_else(|| InputError::at(field, "values are not Float32"))?;
    let offsets = list.value_offsets();
    let width = if list.is_empty() {
        0
    } else {
        (offsets[1] - offsets[0]) as usize
    };
    let mut out = Vec::with_capacity(list.len() * width);
    for r in 0..list.len() {
        let (a, b) = (offsets[r] as usize, offsets[r + 1] as usize);
        if b - a != width {
            return Err(InputError::at(
                format!("{field} row {r}"),
                format!("{} values, the first row has {width}", b - a),
            ));
        }
        out.extend_from_slice(&values.values()[a..b]);
    }
    Ok((out, width))
}

/// The `sentence_id` and `frame` columns of a per-frame table (`table`
/// names it in errors): the key rows of different per-frame tables match by.
pub fn frame_keys(
    batch: &RecordBatch,
    table: &str,
) -> Result<(arrow_array::StringArray, arrow_array::Int32Array), InputError> {
    let s = batch
        .column_by_name("sentence_id")
        .and_then(|c| {
            c.as_any()
                .downcast_ref::<arrow_array::StringArray>()
                .cloned()
        })
        .ok_or_else(|| InputError::at(format!("{table}.sentence_id"), "missing column"))?;
    let f = batch
        .column_by_name("frame")
        .and_then(|c| {
            c.as_any()
                .downcast_ref::<arrow_array::Int32Array>()
                .cloned()
        })
        .ok_or_else(|| InputError::at(format!("{table}.frame"), "missing column"))?;
    Ok((s, f))
}

/// Per-dimension mean and population standard deviation, accumulated row by row.
#[derive(Debug, Clone)]
pub struct MeanStd {
    sum: Vec<f64>,
    sq: Vec<f64>,
    rows: i64,
}

impl MeanStd {
    pub fn new(dims: usize) -> Self {
        Self {
            sum: vec![0.0; dims],
            sq: vec![0.0; dims],
            rows: 0,
        }
    }

    pub fn dims(&self) -> usize {
        self.sum.len()
    }

    /// Add one row (`dims` values).
    pub fn add(&mut self, row: impl IntoIterator<Item = f64>) {
        for ((s, q), v) in self.sum.iter_mut().zip(&mut self.sq).zip(row) {
            *s += v;
            *q += v * v;
        }
        self.rows += 1;
    }

    /// (mean, std, rows); zeros when no row was added.
    pub fn finish(&self) -> (Vec<f64>, Vec<f64>, i64) {
        let n = self.rows.max(1) as f64;
        let mean: Vec<f64> = self.sum.iter().map(|s| s / n).collect();
        let std = self
            .sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| (q / n - m * m).max(0.0).sqrt())
            .collect();
        (mean, std, self.rows)
    }
}

/// A stats table (`feature`, `dim`, `mean`, `std`, `frames`: the columns of
/// audio_stats and embedding_stats) from an accumulator, `names[d]` naming
/// dimension `d` as (feature, dim within it).
pub fn stats_batch(
    schema: arrow_schema::SchemaRef,
    acc: &MeanStd,
    names: impl Fn(usize) -> (String, i32),
) -> Result<RecordBatch, InputError> {
    use arrow_array::{ArrayRef, Float64Array, Int32Array, Int64Array, StringArray};
    use std::sync::Arc;
    let (mean, std, n) = acc.finish();
    let (feature, dim): (Vec<String>, Vec<i32>) = (0..acc.dims()).map(names).unzip();
    let columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(feature)),
        Arc::new(Int32Array::from(dim)),
        Arc::new(Float64Array::from(mean)),
        Arc::new(Float64Array::from(std)),
        Arc::new(Int64Array::from(vec![n; acc.dims()])),
    ];
    RecordBatch::try_new(schema, columns)
        .map_err(|e| InputError::new(format!("internal: stats batch: {e}")))
}

/// Row-major `values`, `width` per row, as the `List<Float32>` column
/// `column` of `schema` (its item field, so the batch matches the schema).
pub fn float_list_column(
    schema: &arrow_schema::Schema,
    column: &str,
    values: Vec<f32>,
    width: usize,
) -> ListArray {
    let item = match schema
        .field_with_name(column)
        .map(|f| f.data_type().clone())
    {
        Ok(arrow_schema::DataType::List(f)) => f,
        _ => std::sync::Arc::new(arrow_schema::Field::new(
            "item",
            arrow_schema::DataType::Float32,
            true,
        )),
    };
    let rows = values.len() / width.max(1);
    let offsets = arrow_buffer::OffsetBuffer::from_lengths(std::iter::repeat_n(width, rows));
    ListArray::new(
        item,
        offsets,
        std::sync::Arc::new(Float32Array::from(values)),
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_population_std() {
        let mut m = MeanStd::new(2);
        for r in [[1.0, 10.0], [3.0, 10.0]] {
            m.add(r);
        }
        assert_eq!(m.finish(), (vec![2.0, 10.0], vec![1.0, 0.0], 2));
        assert_eq!(MeanStd::new(1).finish(), (vec![0.0], vec![0.0], 0));
    }
}
