//! The line-based transcript forms: TSV, TextGrid words tier, plain text.

use super::{Segment, Transcript, TranscriptFormat, Word};
use crate::textgrid;
use gesture_core::error::InputError;

/// `start end word` per line, separated by tabs or spaces; an optional
/// header line (`start\tend\tword`) is skipped. A word may contain spaces
/// when the separator is a tab.
pub(super) fn parse_tsv(text: &str) -> Result<Transcript, InputError> {
    let mut words = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        let fields: Vec<&str> = if l.contains('\t') {
            l.splitn(3, '\t').map(str::trim).collect()
        } else {
            l.splitn(3, char::is_whitespace).map(str::trim).collect()
        };
        let loc = format!("line {line_no}");
        if fields.len() < 3 || fields[2].is_empty() {
            return Err(InputError::at(loc, "expected 'start end word'"));
        }
        let (start, end) = match (fields[0].parse::<f64>(), fields[1].parse::<f64>()) {
            (Ok(a), Ok(b)) if a.is_finite() && b.is_finite() => (a, b),
            _ if words.is_empty() && fields[0].parse::<f64>().is_err() && i == 0 => continue,
            _ => {
                return Err(InputError::at(
                    loc,
                    format!(
                        "expected start and end times in seconds, found '{}' '{}'",
                        fields[0], fields[1]
                    ),
                ));
            }
        };
        words.push(Word {
            word: fields[2].to_string(),
            start_s: Some(start),
            end_s: Some(end),
            location: loc,
        });
    }
    Ok(Transcript {
        format: TranscriptFormat::Tsv,
        segments: vec![Segment { words }],
    })
}

/// The non-silent intervals of the `words` tier (or of the first interval
/// tier when none is called `words`/`word`).
pub(super) fn parse_textgrid(bytes: &[u8]) -> Result<Transcript, InputError> {
    let tg = textgrid::parse(bytes)?;
    let tier = tg
        .tier("words")
        .or_else(|| tg.tier("word"))
        .filter(|t| t.kind == textgrid::TierKind::Interval)
        .or_else(|| {
            tg.tiers
                .iter()
                .find(|t| t.kind == textgrid::TierKind::Interval)
        })
        .ok_or_else(|| InputError::new("TextGrid has no interval tier to read words from"))?;
    let words = tier
        .items
        .iter()
        .enumerate()
        .filter(|(_, iv)| !textgrid::is_silence(&iv.text))
        .map(|(k, iv)| Word {
            word: iv.text.trim().to_string(),
            start_s: Some(iv.xmin),
            end_s: Some(iv.xmax),
            location: format!("tier \"{}\" interval {}", tier.name, k + 1),
        })
        .collect();
    Ok(Transcript {
        format: TranscriptFormat::TextGrid,
        segments: vec![Segment { words }],
    })
}

/// Whitespace-separated words, no times; the whole file is one segment.
pub(super) fn parse_plain(text: &str) -> Transcript {
    let words = text
        .lines()
        .enumerate()
        .flat_map(|(i, l)| {
            l.split_whitespace().map(move |w| Word {
                word: w.to_string(),
                start_s: None,
                end_s: None,
                location: format!("line {}", i + 1),
            })
        })
        .collect();
    Transcript {
        format: TranscriptFormat::Text,
        segments: vec![Segment { words }],
    }
}

#[cfg(test)]
mod tests {
    use super::super::parse;

    #[test]
    fn tsv_with_header_tabs_and_spaces() {
        let t = parse(
            "a.tsv",
            b"start\tend\tword\n0.13\t0.43\tNice\n0.43 0.54 to\n",
        )
        .unwrap();
        let w = &t.segments[0].words;
        assert_eq!(w.len(), 2);
        assert_eq!(
            (w[1].word.as_str(), w[1].start_s, w[1].end_s),
            ("to", Some(0.43), Some(0.54))
        );
        let e = parse("a.tsv", b"0.1 0.2 a\n0.3 x b\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.tsv: line 2: expected start and end times in seconds, found '0.3' 'x'"
        );
        let e = parse("a.tsv", b"0.1 0.2\n").unwrap_err();
        assert_eq!(e.location.as_deref(), Some("line 1"));
    }

    #[test]
    fn textgrid_words_skip_silences() {
        let tg = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n2\n<exists>\n1\n\"IntervalTier\"\n\"words\"\n0\n2\n3\n0\n0.5\n\"sil\"\n0.5\n1.2\n\"hello\"\n1.2\n2\n\"world.\"\n";
        let t = parse("a.TextGrid", tg.as_bytes()).unwrap();
        let w = &t.segments[0].words;
        assert_eq!(w.len(), 2);
        assert_eq!(w[1].word, "world.");
        assert_eq!(w[0].start_s, Some(0.5));
    }

    #[test]
    fn plain_text_is_untimed() {
        let t = parse("a.txt", "Hello world.\nSecond line?".as_bytes()).unwrap();
        assert_eq!(t.words().count(), 4);
        assert!(t.words().all(|w| w.start_s.is_none()));
    }
}
