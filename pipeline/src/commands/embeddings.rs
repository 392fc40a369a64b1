//! `gesture embed`: the tokens and vectors of one text, printed or written
//! (the spaCy model is found and loaded by [`crate::stages::spacy_model`]).

use std::path::Path;
use std::time::Instant;

use gesture_embed::WIDTH;

use crate::error::PipelineError;
use crate::stages::spacy_model::load_spacy;

/// `gesture embed`: the tokens and vectors of each text, printed (one line
/// per token) or written as a Parquet table; returns the line to print.
pub fn embed_texts(
    model_dir: &Path,
    texts: &[String],
    output: Option<&Path>,
) -> Result<String, PipelineError> {
    let t0 = Instant::now();
    let model = load_spacy(model_dir)?;
    let loaded = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    // One share of the texts per thread (each cut into spaCy-sized network
    // batches by embed_batch, with one tokenizer cache per share). A doc's
    // numbers do not depend on its batch.
    let docs: Vec<_> = {
        use rayon::prelude::*;
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let share = refs.len().div_ceil(rayon::current_num_threads()).max(1);
        refs.par_chunks(share)
            .flat_map_iter(|b| model.embed_batch(b))
            .collect()
    };
    let secs = t1.elapsed().as_secs_f64();
    let tokens: usize = docs.iter().map(|d| d.tokens.len()).sum();
    let timing = format!(
        "{} texts, {tokens} tokens in {secs:.3} s ({:.0} tokens/s; model loaded in {loaded:.2} s)",
        texts.len(),
        tokens as f64 / secs.max(1e-9)
    );
    match output {
        Some(path) => {
            write_tokens(path, texts, &docs)?;
            Ok(format!("{timing} -> {}", path.display()))
        }
        None => {
            let mut out = String::new();
            for (text, doc) in texts.iter().zip(&docs) {
                for (i, t) in doc.tokens.iter().enumerate() {
                    let v = &doc.tensor[i * WIDTH..(i + 1) * WIDTH];
                    let head: Vec<String> = v[..6].iter().map(|x| format!("{x:.4}")).collect();
                    out.push_str(&format!(
                        "{}\t{}\t{}\t[{} ...]\n",
                        t.char_start(text),
                        t.text(text),
                        model.norm(text, t),
                        head.join(", ")
                    ));
                }
            }
            out.push_str(&timing);
            Ok(out)
        }
    }
}

fn write_tokens(
    path: &Path,
    texts: &[String],
    docs: &[gesture_embed::SpacyDoc],
) -> Result<(), PipelineError> {
    use arrow_array::ArrayRef;
    use arrow_array::builder::{Float32Builder, Int32Builder, ListBuilder, StringBuilder};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let (mut text_i, mut tok_i, mut idx) = (
        Int32Builder::new(),
        Int32Builder::new(),
        Int32Builder::new(),
    );
    let mut tok = StringBuilder::new();
    let mut vec = ListBuilder::new(Float32Builder::new());
    for (n, (text, doc)) in texts.iter().zip(docs).enumerate() {
        for (i, t) in doc.tokens.iter().enumerate() {
            text_i.append_value(n as i32);
            tok_i.append_value(i as i32);
            idx.append_value(t.char_start(text) as i32);
            tok.append_value(t.text(text));
            vec.values()
                .append_slice(&doc.tensor[i * WIDTH..(i + 1) * WIDTH]);
            vec.append(true);
        }
    }
    let schema = Arc::new(Schema::new(vec![
        Field::new("text_index", DataType::Int32, false),
        Field::new("token_index", DataType::Int32, false),
        Field::new("idx", DataType::Int32, false),
        Field::new("token", DataType::Utf8, false),
        Field::new(
            "vector",
            DataType::List(Arc::new(Field::new("item", DataType::Float32, true))),
            false,
        ),
    ]));
    let cols: Vec<ArrayRef> = vec![
        Arc::new(text_i.finish()),
        Arc::new(tok_i.finish()),
        Arc::new(idx.finish()),
        Arc::new(tok.finish()),
        Arc::new(vec.finish()),
    ];
    let batch = arrow_array::RecordBatch::try_new(schema, cols)
        .map_err(|e| PipelineError::Other(format!("internal: embed table: {e}")))?;
    let bytes =
        crate::engine::parquet_io::encode(&batch, &[]).map_err(|m| PipelineError::Parquet {
            path: path.to_path_buf(),
            message: m,
        })?;
    crate::engine::fsutil::write_atomic(path, &bytes)?;
    Ok(())
}
