//! Seamless Interaction transcripts (the GENEA 2026 challenge's data):
//! `transcript/NAME.jsonl`, one JSON object per line, one line per
//! utterance: `{"words": [{"word", "start", "end", "score"}], "start",
//! "end", "transcript"}`, times in seconds from the file's start (the form
//! `facebookresearch/seamless_interaction` loads into `metadata:transcript`).
//! Each line becomes a segment; `score` and the utterance's own times are
//! not used. A line without `words` but with `transcript` text gives its
//! words untimed.

use serde_json::Value;

use super::{Segment, Transcript, TranscriptFormat, Word};
use gesture_core::error::InputError;

pub(super) fn parse(text: &str) -> Result<Transcript, InputError> {
    let mut segments = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).map_err(|e| {
            InputError::at(format!("line {line_no}"), format!("malformed JSON: {e}"))
        })?;
        segments.push(utterance(&v, &format!("line {line_no}"))?);
    }
    Ok(Transcript {
        format: TranscriptFormat::SeamlessJsonl,
        segments,
    })
}

/// The key under which a take's `.json` (the dataset's downloads put
/// `NAME.json` beside `NAME.wav` and `NAME.npz`) holds the same utterances.
const TAKE_KEY: &str = "metadata:transcript";

/// Whether `v` is a take's `.json` with its transcript.
pub(super) fn is_take(v: &Value) -> bool {
    v.get(TAKE_KEY).is_some_and(Value::is_array)
}

/// A take's `.json`: `{"id", "metadata:transcript": [utterance, ...], ...}`.
pub(super) fn parse_take(v: &Value) -> Result<Transcript, InputError> {
    let segments = v[TAKE_KEY]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
        .map(|(k, u)| utterance(u, &format!("{TAKE_KEY}[{k}]")))
        .collect::<Result<_, _>>()?;
    Ok(Transcript {
        format: TranscriptFormat::SeamlessJsonl,
        segments,
    })
}

/// One utterance object at `place` (a line or a field path, for errors).
fn utterance(v: &Value, place: &str) -> Result<Segment, InputError> {
    let at = |field: &str| format!("{place}: {field}");
    let mut words = Vec::new();
    match v.get("words") {
        Some(Value::Array(list)) => {
            for (k, w) in list.iter().enumerate() {
                let path = format!("words[{k}]");
                let word = w.get("word").and_then(Value::as_str).ok_or_else(|| {
                    InputError::at(at(&format!("{path}.word")), "missing or not a string")
                })?;
                let time = |key: &str| -> Result<Option<f64>, InputError> {
                    match w.get(key) {
                        None | Some(Value::Null) => Ok(None),
                        Some(t) => {
                            t.as_f64()
                                .filter(|x| x.is_finite())
                                .map(Some)
                                .ok_or_else(|| {
                                    InputError::at(at(&format!("{path}.{key}")), "not a number")
                                })
                        }
                    }
                };
                words.push(Word {
                    word: word.to_string(),
                    start_s: time("start")?,
                    end_s: time("end")?,
                    location: at(&path),
                });
            }
        }
        Some(_) => return Err(InputError::at(at("words"), "not a list")),
        None => {
            let text = v.get("transcript").and_then(Value::as_str).ok_or_else(|| {
                InputError::at(
                    place,
                    "neither \"words\" nor \"transcript\": not a Seamless Interaction utterance",
                )
            })?;
            words.extend(text.split_whitespace().map(|w| Word {
                word: w.to_string(),
                start_s: None,
                end_s: None,
                location: at("transcript"),
            }));
        }
    }
    Ok(Segment { words })
}

#[cfg(test)]
mod tests {
    use super::super::{TranscriptFormat, parse};

    #[test]
    fn one_segment_per_line_with_word_times() {
        let j = br#"{"words": [{"word": "That's", "start": 0.995, "end": 1.175, "score": 0.7}, {"word": "interesting.", "start": 1.195, "end": 1.575, "score": 0.833}], "start": 0.995, "end": 1.575, "transcript": "That's interesting."}

{"words": [{"word": "Yeah.", "start": 3.1, "end": 3.4, "score": 0.9}], "start": 3.1, "end": 3.4, "transcript": "Yeah."}
{"transcript": "no times here"}
"#;
        let t = parse("transcript/V00_S0038_I00000125_P0060.jsonl", j).unwrap();
        assert_eq!(t.format, TranscriptFormat::SeamlessJsonl);
        assert_eq!(t.segments.len(), 3);
        let w = &t.segments[0].words;
        assert_eq!(
            (w[1].word.as_str(), w[1].start_s, w[1].end_s),
            ("interesting.", Some(1.195), Some(1.575))
        );
        assert_eq!(t.segments[2].words.len(), 3);
        assert_eq!(t.segments[2].words[0].start_s, None);
        let e = parse(
            "x.jsonl",
            b"{\"words\": [{\"word\": \"a\", \"start\": \"soon\"}]}\n",
        )
        .unwrap_err();
        assert_eq!(e.file.as_deref(), Some("x.jsonl"));
        assert!(e.to_string().contains("line 1: words[0].start"), "{e}");
        let e = parse("x.jsonl", b"{}\n{\"words\": [\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1") && e.contains("neither"), "{e}");
        // A take's .json holds the same utterances under metadata:transcript.
        let take = br#"{"id": "V00_S0038_I00000125_P0060", "metadata:transcript": [{"words": [{"word": "Nice.", "start": 24.355, "end": 24.635, "score": 0.514}], "start": 24.355, "end": 24.635, "transcript": "Nice."}], "metadata:vad": [{"start": 24.21, "end": 24.75}]}"#;
        let t = parse("V00_S0038_I00000125_P0060.json", take).unwrap();
        assert_eq!(t.format, TranscriptFormat::SeamlessJsonl);
        assert_eq!(t.segments[0].words[0].start_s, Some(24.355));
        let e = parse("t.json", br#"{"metadata:transcript": [{"words": 3}]}"#).unwrap_err();
        assert!(
            e.to_string().contains("metadata:transcript[0]: words"),
            "{e}"
        );
    }
}
