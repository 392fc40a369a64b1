//! pocketsphinx JSON: one object per utterance, `{"b": begin, "d": duration,
//! "t": text, "w": [{"b", "d", "p", "t"}]}`, one object per line when there
//! are several. Word times are `b` to `b + d` seconds; alternative
//! pronunciation markers (`and(2)`) are stripped and filler tokens (`<sil>`,
//! `<s>`, `[NOISE]`, `++UM++`) are left out.

use serde_json::Value;

use super::{Segment, Transcript, TranscriptFormat, Word};
use gesture_core::error::InputError;

pub(super) fn is_sphinx(v: &Value) -> bool {
    v.get("w").is_some_and(Value::is_array) && v.get("t").is_some()
}

pub(super) fn looks_like_jsonl(text: &str) -> bool {
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    lines.clone().count() >= 2 && lines.all(|l| l.starts_with('{'))
}

pub(super) fn parse_jsonl(text: &str) -> Result<Transcript, InputError> {
    let mut values = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).map_err(|e| {
            InputError::at(
                format!("line {}:{}", i + 1, e.column()),
                format!("malformed JSON: {e}"),
            )
        })?;
        if !is_sphinx(&v) {
            return Err(InputError::at(
                format!("line {}", i + 1),
                "expected a pocketsphinx utterance {\"t\", \"w\": [...]}",
            ));
        }
        values.push((Some(i + 1), v));
    }
    parse_values(&values)
}

/// `values`: each utterance with the line it was read from (None: the file is one value).
pub(super) fn parse_values(values: &[(Option<usize>, Value)]) -> Result<Transcript, InputError> {
    let mut segments = Vec::new();
    for (line, v) in values {
        let prefix = line.map(|l| format!("line {l}: ")).unwrap_or_default();
        let mut words = Vec::new();
        for (k, w) in v["w"].as_array().into_iter().flatten().enumerate() {
            let path = format!("{prefix}w[{k}]");
            let t = w
                .get("t")
                .and_then(Value::as_str)
                .ok_or_else(|| InputError::at(format!("{path}.t"), "missing or not a string"))?;
            if t.starts_with(['<', '[', '+']) {
                continue;
            }
            let num = |key: &str| {
                w.get(key)
                    .and_then(Value::as_f64)
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        InputError::at(format!("{path}.{key}"), "missing or not a number")
                    })
            };
            let (b, d) = (num("b")?, num("d")?);
            let word = match t.find('(') {
                Some(i) if t.ends_with(')') => &t[..i],
                _ => t,
            };
            words.push(Word {
                word: word.to_string(),
                start_s: Some(b),
                // b + d in binary floating point gives 3.4400000000000004; the
                // file's times have 10 ms resolution, so 1 us rounding is exact.
                end_s: Some(((b + d) * 1e6).round() / 1e6),
                location: path,
            });
        }
        segments.push(Segment { words });
    }
    Ok(Transcript {
        format: TranscriptFormat::Pocketsphinx,
        segments,
    })
}

#[cfg(test)]
mod tests {
    use super::super::parse;

    #[test]
    fn strips_variants_and_fillers_and_reads_several_lines() {
        let j = "{\"b\":0,\"d\":1,\"t\":\"and so\",\"w\":[{\"b\":0.0,\"d\":0.2,\"t\":\"<sil>\"},{\"b\":0.2,\"d\":0.17,\"t\":\"and(2)\"}]}\n{\"b\":1,\"d\":1,\"t\":\"so\",\"w\":[{\"b\":1.0,\"d\":0.3,\"t\":\"so\"}]}\n";
        let t = parse("u.json", j.as_bytes()).unwrap();
        assert_eq!(t.segments.len(), 2);
        assert_eq!(t.segments[0].words.len(), 1);
        assert_eq!(t.segments[0].words[0].word, "and");
        assert!((t.segments[0].words[0].end_s.unwrap() - 0.37).abs() < 1e-12);
        let bad =
            "{\"t\":\"a\",\"w\":[]}\n{\"t\":\"a\",\"w\":[{\"t\":\"x\",\"b\":\"no\",\"d\":1}]}\n";
        let e = parse("u.json", bad.as_bytes()).unwrap_err();
        assert_eq!(e.location.as_deref(), Some("line 2: w[0].b"));
    }
}
