//! Alignments and Praat TextGrids: a recording's alignments written as a
//! TextGrid (tiers `words` and `phones`, as MFA writes them), a tier's time
//! spans for scoring, and alignments imported from an existing TextGrid
//! instead of aligning. Owns no aligner state: it converts between the
//! `alignments` table's rows and TextGrid tiers only.

use std::collections::BTreeMap;

use arrow_array::RecordBatch;

use super::{
    AlignParams, Aligned, FILLER_LABEL, SentenceAlignment, is_silence_label, score, table,
    timed_rows, window,
};
use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;
use gesture_formats::textgrid::{self, Interval, TextGrid, Tier, TierKind};
use gesture_lexicon::pronouncer::Pronouncer;
use gesture_lexicon::sentences::sentence_words;

/// A recording's alignments as a TextGrid with tiers `words` and `phones`
/// (silences as empty intervals in `words`, as MFA writes them, and
/// untranscribed speech as `spn`).
pub fn to_textgrid(sentences: &[SentenceAlignment], duration_s: f64) -> TextGrid {
    let tier = |name: &str, pick: &dyn Fn(&SentenceAlignment) -> &Vec<Aligned>, blank_sil: bool| {
        let mut intervals: Vec<Interval> = Vec::new();
        let mut at = 0.0;
        for s in sentences {
            for a in pick(s) {
                if a.start_s > at + 1e-9 {
                    intervals.push(Interval {
                        xmin: at,
                        xmax: a.start_s,
                        text: String::new(),
                    });
                }
                // Untranscribed speech keeps its `spn` (MFA's label).
                let silent = a.token.is_none() && a.word_index.is_none() && a.label != FILLER_LABEL;
                intervals.push(Interval {
                    xmin: a.start_s,
                    xmax: a.end_s,
                    text: if blank_sil && silent {
                        String::new()
                    } else {
                        a.label.clone()
                    },
                });
                at = a.end_s;
            }
        }
        let end = duration_s.max(at);
        if end > at + 1e-9 {
            intervals.push(Interval {
                xmin: at,
                xmax: end,
                text: String::new(),
            });
        }
        Tier {
            name: name.to_string(),
            kind: TierKind::Interval,
            xmin: 0.0,
            xmax: end,
            items: intervals,
        }
    };
    let words = tier("words", &|s| &s.words, true);
    let phones = tier("phones", &|s| &s.phones, false);
    TextGrid {
        xmin: 0.0,
        xmax: words.xmax,
        tiers: vec![words, phones],
    }
}

/// Time spans of a TextGrid tier without its silences, for [`score`].
pub fn tier_spans(tg: &TextGrid, name: &str, strip_stress: bool) -> Vec<score::Span> {
    tg.tier(name)
        .map(|t| {
            t.items
                .iter()
                .filter(|i| !textgrid::is_silence(&i.text))
                .map(|i| score::Span {
                    label: if strip_stress {
                        i.text.trim_end_matches(['0', '1', '2']).to_uppercase()
                    } else {
                        i.text.to_lowercase()
                    },
                    start: i.xmin,
                    end: i.xmax,
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Alignments taken from an existing TextGrid (e.g. MFA's output, tiers
/// `words` and `phones`) instead of aligning: each interval goes to the
/// sentence whose window holds its midpoint; silences become `sil` at the
/// window's edges and `sp` between words; phone stress digits split off.
pub fn import_textgrid(
    recording_id: &str,
    sentences: &RecordBatch,
    tg: &TextGrid,
    pron: &Pronouncer,
    p: &AlignParams,
) -> Result<ShardOutput, InputError> {
    let tier = |name: &str| {
        tg.tier(name)
            .filter(|t| t.kind == TierKind::Interval)
            .ok_or_else(|| InputError::new(format!("no interval tier named {name:?}")))
    };
    let (wt, pt) = (tier("words")?, tier("phones")?);
    let rows = sentence_words(sentences)?;
    let timed = timed_rows(&rows);
    let mut issues = Vec::new();
    let mut done = Vec::new();
    let inside = |i: &Interval, lo: f64, hi: f64| {
        let mid = (i.xmin + i.xmax) / 2.0;
        mid >= lo && mid < hi
    };
    for (k, &(r, _, _)) in timed.iter().enumerate() {
        let (lo, hi) = window(&timed, k, p.pad_s);
        let id = &rows[r].sentence_id;
        let expected = pron.sentence_words(&rows[r].words);
        let mut words: Vec<Aligned> = Vec::new();
        let spoken: Vec<&Interval> = wt
            .items
            .iter()
            .filter(|i| inside(i, lo, hi) && !textgrid::is_silence(&i.text))
            .collect();
        if spoken.is_empty() {
            issues.push(Issue::dropped(
                id,
                InputError::new(format!(
                    "the TextGrid has no words in {lo:.2}-{hi:.2} s; not imported"
                )),
            ));
            continue;
        }
        // Labels normalised like the aligner's words ("45" -> "forty five").
        let normalised: Vec<Vec<String>> = spoken
            .iter()
            .map(|i| gesture_lexicon::normalise(&i.text, &|w| !pron.prons(w).is_empty()))
            .collect();
        let tokens_match = normalised.iter().map(Vec::len).sum::<usize>() == expected.len();
        if !tokens_match {
            issues.push(Issue::warning(InputError::new(format!(
                "{id}: the TextGrid has {} words where the transcript has {}; tokens left null",
                spoken.len(),
                expected.len()
            ))));
        }
        let (first, last) = (spoken[0].xmin, spoken[spoken.len() - 1].xmax);
        let silence_label = |i: &Interval| {
            if i.xmax <= first || i.xmin >= last {
                "sil"
            } else {
                "sp"
            }
        };
        let (mut n_spoken, mut n_word) = (0, 0);
        for i in wt.items.iter().filter(|i| inside(i, lo, hi)) {
            let silent = textgrid::is_silence(&i.text);
            let label = if silent {
                silence_label(i).to_string()
            } else {
                let n = &normalised[n_spoken];
                if n.is_empty() {
                    i.text.to_lowercase()
                } else {
                    n.join(" ")
                }
            };
            words.push(Aligned {
                label,
                start_s: i.xmin,
                end_s: i.xmax,
                word_index: None,
                token: (!silent && tokens_match).then(|| expected[n_word].1 as i32),
                stress: None,
            });
            if !silent {
                n_word += normalised[n_spoken].len();
                n_spoken += 1;
            }
        }
        let mut phones = Vec::new();
        for i in pt.items.iter().filter(|i| inside(i, lo, hi)) {
            let mid = (i.xmin + i.xmax) / 2.0;
            if textgrid::is_silence(&i.text) {
                phones.push(Aligned {
                    label: silence_label(i).to_string(),
                    start_s: i.xmin,
                    end_s: i.xmax,
                    word_index: None,
                    token: None,
                    stress: None,
                });
                continue;
            }
            let (phone, stress) =
                gesture_lexicon::split_stress(&i.text.to_uppercase()).map_err(|e| {
                    InputError::at(
                        format!("phones interval {:.3}-{:.3} s", i.xmin, i.xmax),
                        e.to_string(),
                    )
                })?;
            let wi = words
                .iter()
                .position(|w| !is_silence_label(&w.label) && w.start_s <= mid && mid < w.end_s);
            phones.push(Aligned {
                label: phone.to_string(),
                start_s: i.xmin,
                end_s: i.xmax,
                word_index: wi.map(|w| w as i32),
                token: None,
                stress: (stress >= 0).then_some(i32::from(stress)),
            });
        }
        done.push(SentenceAlignment {
            sentence_id: id.clone(),
            words,
            phones,
            transcript_cost: 0.0,
            untranscribed_s: 0.0,
            speech_in_silence_s: 0.0,
            heard_speech_s: 0.0,
            shuffled_cost: None,
        });
    }
    for r in rows.iter().filter(|r| r.span.is_none()) {
        issues.push(Issue::dropped(
            &r.sentence_id,
            InputError::new("the transcript has no word times for this sentence; not imported"),
        ));
    }
    let mut stats = BTreeMap::new();
    stats.insert("sentences".into(), done.len() as f64);
    stats.insert("imported".into(), done.len() as f64);
    stats.insert("dropped".into(), (rows.len() - done.len()) as f64);
    let batch = table(recording_id, &done)?;
    Ok(ShardOutput::new(batch, issues, stats))
}
