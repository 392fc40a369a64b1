//! One recording's model inputs and targets as sentences: the vectoriser's
//! rows of its text and audio features, and (for training) the DAE codes of
//! the same frames, matched by sentence and frame.

use std::collections::HashMap;

use arrow_array::RecordBatch;

use super::windows::Sequences;
use gesture_core::columns::{float_list, frame_keys};
use gesture_core::error::InputError;
use gesture_text::vector::Vectoriser;

/// A recording's sentences: their ids and input rows, and their codes when given.
pub struct RecordingRows {
    pub sentence_ids: Vec<String>,
    pub inputs: Sequences,
    pub codes: Option<Sequences>,
    /// Sentences left out because some frame has no code (their motion was dropped).
    pub without_codes: usize,
}

/// The rows of `text` (text_features) vectorised with `audio`
/// (audio_features), grouped by sentence; with `codes` (dae_codes), each
/// frame's code, sentences lacking any left out.
pub fn recording_rows(
    vectoriser: &Vectoriser,
    text: &RecordBatch,
    audio: &RecordBatch,
    codes: Option<&RecordBatch>,
) -> Result<RecordingRows, InputError> {
    let width = vectoriser.width();
    let matrix = vectoriser.matrix(text, audio)?;
    let (sid, frame) = frame_keys(text, "text_features")?;
    let code_rows = match codes {
        Some(c) => {
            let (values, w) = float_list(c, "code", "dae_codes.code")?;
            let (csid, cframe) = frame_keys(c, "dae_codes")?;
            let at: HashMap<(String, i32), usize> = (0..c.num_rows())
                .map(|r| ((csid.value(r).to_string(), cframe.value(r)), r))
                .collect();
            Some((values, w, at))
        }
        None => None,
    };
    let mut out = RecordingRows {
        sentence_ids: Vec::new(),
        inputs: Sequences::new(width),
        codes: code_rows.as_ref().map(|(_, w, _)| Sequences::new(*w)),
        without_codes: 0,
    };
    let mut r = 0;
    while r < text.num_rows() {
        let id = sid.value(r);
        let end = (r..text.num_rows())
            .find(|&k| sid.value(k) != id)
            .unwrap_or(text.num_rows());
        if let (Some((values, w, at)), Some(seq)) = (&code_rows, out.codes.as_mut()) {
            let rows: Option<Vec<usize>> = (r..end)
                .map(|k| at.get(&(id.to_string(), frame.value(k))).copied())
                .collect();
            let Some(rows) = rows else {
                out.without_codes += 1;
                r = end;
                continue;
            };
            let mut c = Vec::with_capacity(rows.len() * w);
            for row in rows {
                c.extend_from_slice(&values[row * w..(row + 1) * w]);
            }
            seq.push(&c);
        }
        out.inputs.push(&matrix[r * width..end * width]);
        out.sentence_ids.push(id.to_string());
        r = end;
    }
    Ok(out)
}

/// Append `more` to `all` (same width).
pub fn extend(all: &mut Sequences, more: &Sequences) {
    for s in &more.sentences {
        all.push(&more.values[s.start * more.width..s.end * more.width]);
    }
}
