//! Rule 4 of the segment stage: a transcript without sentence punctuation
//! cut into sentences by its pauses and a longest length.

use super::WordRef;

/// Default of [`super::SegmentParams::pause_s`], s: chosen on the BEAT2 take's MFA
/// TextGrid (README, "Sentences without punctuation").
pub const DEFAULT_PAUSE_S: f64 = 0.3;
/// Default of [`super::SegmentParams::max_sentence_s`], s.
pub const DEFAULT_MAX_SENTENCE_S: f64 = 10.0;

/// At its default a key is left out of the params' JSON, and so of the
/// stage's fingerprint: builds made before rule 4 keep their keys.
pub(super) fn is_default_pause(v: &f64) -> bool {
    *v == DEFAULT_PAUSE_S
}

pub(super) fn is_default_max_sentence(v: &f64) -> bool {
    *v == DEFAULT_MAX_SENTENCE_S
}

/// The pause before word `i` of `words` (from the end of word `i - 1` to its
/// start), s; None when either of the two is untimed.
fn pause_before(ws: &[WordRef], words: &[usize], i: usize) -> Option<f64> {
    let start = ws[words[i]].start_s?;
    let end = ws[*words.get(i.checked_sub(1)?)?].end_s?;
    Some(start - end)
}

/// `words` cut before every word that follows a pause of at least `pause_s`.
pub(super) fn split_at_pauses(ws: &[WordRef], words: Vec<usize>, pause_s: f64) -> Vec<Vec<usize>> {
    let mut runs: Vec<Vec<usize>> = Vec::new();
    for i in 0..words.len() {
        let cut = i == 0 || pause_before(ws, &words, i).is_some_and(|p| p >= pause_s);
        if cut {
            runs.push(Vec::new());
        }
        runs.last_mut().expect("a run").push(words[i]);
    }
    runs
}

/// `words` into `out`, cut at its longest pause (to the millisecond; among
/// equals the one nearest its middle word) while it lasts longer than `max_s`; a run without a timed
/// pause inside stays whole.
pub(super) fn cap_length(ws: &[WordRef], words: Vec<usize>, max_s: f64, out: &mut Vec<Vec<usize>>) {
    let start = words.iter().find_map(|&i| ws[i].start_s);
    let end = words.iter().rev().find_map(|&i| ws[i].end_s);
    let long = matches!((start, end), (Some(a), Some(b)) if b - a > max_s);
    let middle = words.len() as f64 / 2.0;
    let cut = (1..words.len())
        .filter_map(|i| pause_before(ws, &words, i).map(|p| (i, p)))
        // Pauses compared to the millisecond, so that equal pauses in a
        // transcript's times tie whatever their float rounding.
        .map(|(i, p)| (i, (p * 1000.0).round() as i64))
        .max_by(|(i, p), (j, q)| {
            p.cmp(q).then_with(|| {
                (*j as f64 - middle)
                    .abs()
                    .total_cmp(&(*i as f64 - middle).abs())
            })
        });
    match cut {
        Some((i, _)) if long => {
            let mut words = words;
            let rest = words.split_off(i);
            cap_length(ws, words, max_s, out);
            cap_length(ws, rest, max_s, out);
        }
        _ => out.push(words),
    }
}
