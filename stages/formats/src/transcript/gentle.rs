//! Gentle aligner JSON: `{"transcript": "...", "words": [{"word", "case",
//! "start", "end", "startOffset", "endOffset"}]}`. Words that Gentle could
//! not align (`case` other than `success`) are kept, untimed. The written
//! form (with punctuation) is taken from the transcript at the word's offsets.

use serde_json::Value;

use super::{Segment, Transcript, TranscriptFormat, Word};
use gesture_core::error::InputError;

pub(super) fn is_gentle(v: &Value) -> bool {
    v.get("words").is_some_and(Value::is_array)
}

pub(super) fn parse(v: &Value) -> Result<Transcript, InputError> {
    let transcript: Option<Vec<char>> = v
        .get("transcript")
        .and_then(Value::as_str)
        .map(|s| s.chars().collect());
    let mut words = Vec::new();
    for (k, w) in v["words"].as_array().into_iter().flatten().enumerate() {
        let path = format!("words[{k}]");
        let bare = w
            .get("word")
            .and_then(Value::as_str)
            .ok_or_else(|| InputError::at(format!("{path}.word"), "missing or not a string"))?;
        let written = match (&transcript, w.get("startOffset").and_then(Value::as_u64)) {
            (Some(chars), Some(start)) if (start as usize) < chars.len() => chars[start as usize..]
                .iter()
                .take_while(|c| !c.is_whitespace())
                .collect(),
            _ => bare.to_string(),
        };
        let aligned = w.get("case").and_then(Value::as_str) == Some("success");
        let time = |key: &str| -> Result<Option<f64>, InputError> {
            if !aligned {
                return Ok(None);
            }
            w.get(key)
                .and_then(Value::as_f64)
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| {
                    InputError::at(
                        format!("{path}.{key}"),
                        "aligned word without a numeric time",
                    )
                })
        };
        words.push(Word {
            word: written,
            start_s: time("start")?,
            end_s: time("end")?,
            location: path,
        });
    }
    Ok(Transcript {
        format: TranscriptFormat::Gentle,
        segments: vec![Segment { words }],
    })
}

#[cfg(test)]
mod tests {
    use super::super::parse;

    #[test]
    fn keeps_punctuation_from_the_transcript_and_unaligned_words_untimed() {
        let j = br#"{"transcript":"Nice to meet you, all.","words":[
          {"word":"Nice","case":"success","start":0.13,"end":0.43,"startOffset":0,"endOffset":4},
          {"word":"you","case":"success","start":0.76,"end":0.93,"startOffset":13,"endOffset":16},
          {"word":"all","case":"not-found-in-audio","startOffset":18,"endOffset":21}]}"#;
        let t = parse("g.json", j).unwrap();
        let w = &t.segments[0].words;
        assert_eq!(w[1].word, "you,");
        assert_eq!(w[2].word, "all.");
        assert_eq!(w[2].start_s, None);
        assert_eq!(w[0].start_s, Some(0.13));
    }
}
