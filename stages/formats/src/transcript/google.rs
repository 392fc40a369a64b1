//! Google Speech-to-Text JSON, as the GENEA 2020 / Trinity corpus ships it.
//!
//! A list of results (or `{"results": [...]}`), each
//! `{"alternatives": [{"transcript", "confidence", "words": [{"start_time":
//! "0.400s", "end_time": "0.800s", "word": "deep"}]}]}`. Only
//! `alternatives[0]` is read. Times are absolute; they may be strings with an
//! `s` suffix (`"6s"`), numbers, or `{seconds, nanos}` objects, under
//! snake_case or camelCase keys. An alternative without `words` is taken
//! from its `transcript`, untimed.

use serde_json::Value;

use super::{Segment, Transcript, TranscriptFormat, Word};
use gesture_core::error::InputError;

fn results(v: &Value) -> Option<(&Vec<Value>, &'static str)> {
    match v {
        Value::Array(a) => Some((a, "")),
        Value::Object(o) => o
            .get("results")
            .and_then(Value::as_array)
            .map(|a| (a, "results")),
        _ => None,
    }
}

pub(super) fn is_google(v: &Value) -> bool {
    results(v).is_some_and(|(a, _)| {
        a.iter()
            .all(|r| r.get("alternatives").is_some_and(Value::is_array))
    })
}

pub(super) fn parse(v: &Value) -> Result<Transcript, InputError> {
    let (list, prefix) = results(v).expect("checked by is_google");
    let mut segments = Vec::with_capacity(list.len());
    for (i, result) in list.iter().enumerate() {
        let path = format!("{prefix}[{i}].alternatives[0]");
        let alt = match result["alternatives"].as_array().and_then(|a| a.first()) {
            Some(alt) => alt,
            None => {
                // An empty result: keep its place so segment indices match the file.
                segments.push(Segment::default());
                continue;
            }
        };
        let mut words = Vec::new();
        match alt.get("words") {
            Some(Value::Array(ws)) => {
                for (k, w) in ws.iter().enumerate() {
                    words.push(word(w, &format!("{path}.words[{k}]"))?);
                }
            }
            Some(_) => {
                return Err(InputError::at(
                    format!("{path}.words"),
                    "expected a list of words",
                ));
            }
            None => {
                let text = alt.get("transcript").and_then(Value::as_str).unwrap_or("");
                for (k, t) in text.split_whitespace().enumerate() {
                    words.push(Word {
                        word: t.to_string(),
                        start_s: None,
                        end_s: None,
                        location: format!("{path}.transcript (word {k})"),
                    });
                }
            }
        }
        segments.push(Segment { words });
    }
    Ok(Transcript {
        format: TranscriptFormat::GoogleStt,
        segments,
    })
}

fn word(w: &Value, path: &str) -> Result<Word, InputError> {
    let text = w
        .get("word")
        .and_then(Value::as_str)
        .ok_or_else(|| InputError::at(format!("{path}.word"), "missing or not a string"))?;
    let start = time(w, path, &["start_time", "startTime"])?;
    let end = time(w, path, &["end_time", "endTime"])?;
    Ok(Word {
        word: text.to_string(),
        start_s: Some(start),
        end_s: Some(end),
        location: path.to_string(),
    })
}

fn time(w: &Value, path: &str, keys: &[&str; 2]) -> Result<f64, InputError> {
    let (key, v) = keys
        .iter()
        .find_map(|k| w.get(*k).map(|v| (*k, v)))
        .ok_or_else(|| InputError::at(format!("{path}.{}", keys[0]), "missing word time"))?;
    let field = format!("{path}.{key}");
    let secs = match v {
        Value::String(s) => parse_duration(s),
        Value::Number(n) => n.as_f64(),
        // protobuf Duration as a message: either member may be absent (= 0).
        Value::Object(o) => {
            let part = |k: &str| match o.get(k) {
                None => Some(0.0),
                Some(Value::Number(n)) => n.as_f64(),
                Some(Value::String(s)) => s.parse().ok(),
                Some(_) => None,
            };
            match (part("seconds"), part("nanos")) {
                (Some(s), Some(n)) => Some(s + n * 1e-9),
                _ => None,
            }
        }
        _ => None,
    };
    secs.filter(|s| s.is_finite()).ok_or_else(|| {
        InputError::at(
            field,
            format!("expected a time such as \"1.5s\", found {v}"),
        )
    })
}

/// "1.500s", "6s", "0.4" -> seconds.
fn parse_duration(s: &str) -> Option<f64> {
    let s = s.trim();
    s.strip_suffix('s').unwrap_or(s).trim().parse().ok()
}

#[cfg(test)]
mod tests {
    use super::super::parse as parse_file;

    #[test]
    fn reads_every_time_form_and_keeps_punctuation() {
        let j = br#"{"results":[
          {"alternatives":[{"transcript":"Hello there.","words":[
            {"startTime":"0s","endTime":"0.400s","word":"Hello"},
            {"start_time":{"seconds":"1","nanos":500000000},"end_time":{"nanos":900000000, "seconds": 1},"word":"there."}]}]},
          {"alternatives":[]},
          {"alternatives":[{"transcript":"untimed words here"}]}]}"#;
        let t = parse_file("a.json", j).unwrap();
        assert_eq!(t.segments.len(), 3);
        let w = &t.segments[0].words;
        assert_eq!(w[0].start_s, Some(0.0));
        assert_eq!(w[0].end_s, Some(0.4));
        assert_eq!(w[1].word, "there.");
        assert_eq!(w[1].start_s, Some(1.5));
        assert!((w[1].end_s.unwrap() - 1.9).abs() < 1e-12);
        assert!(t.segments[1].words.is_empty());
        assert_eq!(t.segments[2].words.len(), 3);
        assert_eq!(t.segments[2].words[0].start_s, None);
    }

    #[test]
    fn bad_fields_are_named_by_path() {
        let j = br#"[{"alternatives":[{"words":[{"start_time":"0s","end_time":"1s","word":"a"},{"start_time":"x","end_time":"1s","word":"b"}]}]}]"#;
        let e = parse_file("t.json", j).unwrap_err();
        assert_eq!(
            e.location.as_deref(),
            Some("[0].alternatives[0].words[1].start_time")
        );
        let j = br#"[{"alternatives":[{"words":[{"end_time":"1s","word":"a"}]}]}]"#;
        let e = parse_file("t.json", j).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.json: [0].alternatives[0].words[0].start_time: missing word time"
        );
    }
}
