//! Word transcripts in the forms corpora come with.
//!
//! | form | file | times |
//! |---|---|---|
//! | Google Speech-to-Text JSON (GENEA 2020 / Trinity) | `.json`: a list of results, or `{"results": [...]}` | per word |
//! | pocketsphinx JSON | `.json`: objects `{"b","d","t","w":[...]}`, one per line | per word |
//! | Gentle JSON | `.json`: `{"transcript", "words": [{"word","start","end","case"}]}` | per aligned word |
//! | TSV | `.tsv`: `start<TAB>end<TAB>word` lines (GENEA 2023 style) | per word |
//! | Praat TextGrid | `.TextGrid`: the `words` tier (or the first interval tier) | per word |
//! | Seamless Interaction (GENEA 2026) | `.jsonl`: `{"words": [{"word","start","end"}], ...}` per line; a take's `.json`: the same under `metadata:transcript` | per word |
//! | plain text | `.txt` | none |
//!
//! Every parser returns the same [`Transcript`]: segments of words, in order,
//! with optional times. Errors name the line or the JSON field.

mod gentle;
mod google;
mod seamless;
mod sphinx;
mod text;

use gesture_core::error::InputError;

/// One transcript word, as written (punctuation kept).
#[derive(Debug, Clone, PartialEq)]
pub struct Word {
    pub word: String,
    pub start_s: Option<f64>,
    pub end_s: Option<f64>,
    /// Where the word is in the file: a JSON field path or `line N`.
    pub location: String,
}

/// A run of words the transcript groups together (a Google STT result).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Segment {
    pub words: Vec<Word>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TranscriptFormat {
    GoogleStt,
    Pocketsphinx,
    Gentle,
    Tsv,
    TextGrid,
    Text,
    SeamlessJsonl,
}

impl TranscriptFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::GoogleStt => "google_stt_json",
            Self::Pocketsphinx => "pocketsphinx_json",
            Self::Gentle => "gentle_json",
            Self::Tsv => "tsv",
            Self::TextGrid => "textgrid",
            Self::Text => "text",
            Self::SeamlessJsonl => "seamless_jsonl",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Transcript {
    pub format: TranscriptFormat,
    pub segments: Vec<Segment>,
}

impl Transcript {
    pub fn words(&self) -> impl Iterator<Item = &Word> {
        self.segments.iter().flat_map(|s| s.words.iter())
    }
}

/// File extensions that hold transcripts, in the order a generic-layout
/// corpus prefers them when a recording has several.
pub const TRANSCRIPT_EXTENSIONS: &[&str] = &["json", "tsv", "textgrid", "txt", "jsonl"];

/// Parse a transcript; the form follows from the extension and, for JSON,
/// from the content.
pub fn parse(file_name: &str, bytes: &[u8]) -> Result<Transcript, InputError> {
    let ext = file_name
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .unwrap_or_default();
    let result = match ext.as_str() {
        "json" => parse_json(&utf8(bytes)?),
        "tsv" => text::parse_tsv(&utf8(bytes)?),
        "textgrid" => text::parse_textgrid(bytes),
        "txt" => Ok(text::parse_plain(&utf8(bytes)?)),
        "jsonl" => seamless::parse(&utf8(bytes)?),
        _ => Err(InputError::new(format!(
            "not a transcript: expected .json, .jsonl, .tsv, .TextGrid or .txt, got '.{ext}'"
        ))),
    };
    result.map_err(|e| e.in_file(file_name))
}

fn utf8(bytes: &[u8]) -> Result<String, InputError> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        let upto = &bytes[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        InputError::at(format!("line {line}"), "not valid UTF-8 text")
    })
}

fn parse_json(text: &str) -> Result<Transcript, InputError> {
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        // pocketsphinx writes one JSON object per line.
        Err(_) if sphinx::looks_like_jsonl(text) => return sphinx::parse_jsonl(text),
        Err(e) => return Err(json_error(&e)),
    };
    if google::is_google(&value) {
        google::parse(&value)
    } else if sphinx::is_sphinx(&value) {
        sphinx::parse_values(&[(None, value)])
    } else if gentle::is_gentle(&value) {
        gentle::parse(&value)
    } else if seamless::is_take(&value) {
        seamless::parse_take(&value)
    } else {
        Err(InputError::new(
            "unknown JSON transcript form: expected Google Speech-to-Text results \
             (a list of {\"alternatives\": [...]} or {\"results\": [...]}), pocketsphinx \
             ({\"t\", \"w\": [...]}), Gentle ({\"words\": [...]}) or a Seamless Interaction \
             take ({\"metadata:transcript\": [...]})",
        ))
    }
}

fn json_error(e: &serde_json::Error) -> InputError {
    let msg = e.to_string();
    let msg = msg
        .rsplit_once(" at line ")
        .map(|(m, _)| m.to_string())
        .unwrap_or(msg);
    InputError::at(
        format!("line {}:{}", e.line(), e.column()),
        format!("malformed JSON: {msg}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn form_follows_extension_and_content() {
        let g = br#"[{"alternatives":[{"transcript":"hi","words":[{"start_time":"0s","end_time":"0.5s","word":"hi."}]}]}]"#;
        assert_eq!(
            parse("a.json", g).unwrap().format,
            TranscriptFormat::GoogleStt
        );
        let s = br#"{"b":0.0,"d":1.0,"p":1.0,"t":"hi","w":[{"b":0.1,"d":0.2,"p":1,"t":"hi(2)"}]}"#;
        assert_eq!(
            parse("a.json", s).unwrap().format,
            TranscriptFormat::Pocketsphinx
        );
        let gentle_json = br#"{"transcript":"hi","words":[{"word":"hi","case":"success","start":0.1,"end":0.3}]}"#;
        assert_eq!(
            parse("a.json", gentle_json).unwrap().format,
            TranscriptFormat::Gentle
        );
        assert_eq!(
            parse("a.txt", b"hello there").unwrap().format,
            TranscriptFormat::Text
        );
        assert!(
            parse("a.doc", b"x")
                .unwrap_err()
                .to_string()
                .contains("not a transcript")
        );
    }

    #[test]
    fn malformed_json_names_file_and_line() {
        let e = parse(
            "Transcripts/Recording_002.json",
            b"[{\"alternatives\":\n[{]}]",
        )
        .unwrap_err();
        assert_eq!(e.file.as_deref(), Some("Transcripts/Recording_002.json"));
        assert_eq!(e.location.as_deref(), Some("line 2:3"));
        assert!(e.message.starts_with("malformed JSON"), "{e}");
        let e = parse("x.json", br#"{"foo": 1}"#).unwrap_err();
        assert!(e.message.contains("unknown JSON transcript form"));
    }

    #[test]
    fn invalid_utf8_names_the_line() {
        let e = parse("a.txt", b"ok\nbad \xff here").unwrap_err();
        assert_eq!(e.location.as_deref(), Some("line 2"));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1000))]
        #[test]
        fn never_panics_on_arbitrary_bytes_in_any_form(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..300)) {
            for name in ["a.json", "a.jsonl", "a.tsv", "a.TextGrid", "a.txt"] {
                let _ = parse(name, &bytes);
            }
        }

        #[test]
        fn never_panics_on_mutated_google_json(cut in 0usize..170, junk in "[ -~]{0,6}") {
            let j = r#"[{"alternatives":[{"transcript":"hi","words":[{"start_time":"0s","end_time":"0.5s","word":"hi."},{"startTime":{"seconds":1},"endTime":"2s","word":"yo"}]}]}]"#;
            let cut = cut.min(j.len());
            let s = format!("{}{junk}{}", &j[..cut], &j[cut..]);
            let _ = parse("a.json", s.as_bytes());
        }
    }
}
