//! One sentence's linguistic features per frame (paper Table 1), from its
//! word and phone tiers: the current phone and its quinphone context, the
//! frame's place in its phone, and where its phone, syllable, word and
//! phrase stand in the units above them. Owns these definitions; the
//! columns are in `tables::text_features`, the vectors in [`super::vector`].
//!
//! Choices the paper leaves open:
//! - A frame belongs to the phone whose interval `[start, end)` holds its
//!   instant; an instant on a boundary (within 1 us) belongs to the phone
//!   that starts there. Instants before or after the tier are silence
//!   (`sil`, the context continuing into the tier as if a `sil` phone led
//!   or trailed it): a transcript span can start a little before the
//!   sentence's first aligned phone.
//! - Begin / middle / end of an element among `n` (frames in a phone, phones
//!   in a syllable, ...): the first is B, the last E, the others M; a lone
//!   element is B (it starts its unit), two are B then E.
//! - Quinphone context runs over the sentence's phone tier, silences
//!   included, across word boundaries; beyond its edges it is `sil`.
//! - Phrases: a new phrase starts after a word whose transcript text ends in
//!   `,` `;` `:` or a dash (or is followed by such a punctuation-only
//!   token), and after a pause (`sp` rows between two words) of at least
//!   `phrase_pause_s`.
//! - Silence frames (`sil`, `sp`) have their own phone, context and frame
//!   position, and no word, syllable or phrase: their positions are None
//!   (zeros in the vector) and their word embedding zeros.

use crate::syllables::syllabify;
use gesture_lexicon::alignment::{Aligned, is_silence_label};
use gesture_lexicon::phone_index;

/// Index of `sil` in [`PHONES`](gesture_lexicon::PHONES), the context beyond a sentence's edges.
pub const SIL: usize = 39;

/// Instants this close before a phone's start count as inside it, s.
const BOUNDARY_TOLERANCE_S: f64 = 1e-6;

/// Characters that end a phrase when they end a word.
const PHRASE_PUNCTUATION: [char; 6] = [',', ';', ':', '-', '\u{2013}', '\u{2014}'];

/// Begin / middle / end of an element in its unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bme {
    B,
    M,
    E,
}

impl Bme {
    pub const ALL: [Bme; 3] = [Bme::B, Bme::M, Bme::E];

    /// Element `i` of `n` (see the module docs).
    pub fn of(i: usize, n: usize) -> Self {
        if i == 0 {
            Bme::B
        } else if i + 1 >= n {
            Bme::E
        } else {
            Bme::M
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Bme::B => "B",
            Bme::M => "M",
            Bme::E => "E",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|b| b.as_str() == s)
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// The seven position features, in vector order.
pub const POSITIONS: [&str; 7] = [
    "phone_in_syllable",
    "syllable_in_word",
    "syllable_in_phrase",
    "word_in_phrase",
    "syllable_in_sentence",
    "word_in_sentence",
    "phrase_in_sentence",
];

/// One sentence as the features need it.
pub struct SentenceText<'a> {
    /// First recording frame and frame count (sentences.frame_start, frame_count).
    pub first_frame: i64,
    pub frames: usize,
    pub fps: f64,
    pub words: &'a [Aligned],
    pub phones: &'a [Aligned],
    /// The transcript's words as written (sentences.words), for punctuation.
    pub written: &'a [String],
}

/// The features of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameText {
    /// Index of the phone in the sentence's phone tier; None for an instant
    /// before or after the tier (silence).
    pub phone_row: Option<usize>,
    /// The phone and its context (two before, one before, one after, two
    /// after), indices into [`PHONES`](gesture_lexicon::PHONES).
    pub phone: usize,
    pub context: [usize; 4],
    pub in_phone: Bme,
    /// The word (index in the word tier), its transcript word
    /// (sentences.words), syllable and phrase (indices in the sentence);
    /// None in silence.
    pub word_row: Option<usize>,
    pub token: Option<i32>,
    pub syllable: Option<usize>,
    pub phrase: Option<usize>,
    /// Lexical stress of the syllable's vowel.
    pub stress: Option<i32>,
    /// [`POSITIONS`], None in silence.
    pub positions: Option<[Bme; 7]>,
}

/// Where a phone of a word stands.
#[derive(Debug, Clone, Copy)]
struct PhonePlace {
    word: usize,
    syllable: usize,
    phrase: usize,
    positions: [Bme; 7],
    stress: Option<i32>,
}

/// The frames of `s`, or why its tiers cannot give them.
pub fn sentence_frames(
    s: &SentenceText<'_>,
    phrase_pause_s: f64,
) -> Result<Vec<FrameText>, String> {
    if s.phones.is_empty() {
        return Err("the alignment has no phones".into());
    }
    let ids: Vec<usize> = s
        .phones
        .iter()
        .enumerate()
        .map(|(i, p)| {
            phone_index(&p.label)
                .ok_or_else(|| format!("phone row {i}: {:?} is not in the 41-symbol set", p.label))
        })
        .collect::<Result<_, _>>()?;
    let places = phone_places(s, phrase_pause_s);
    let at = |i: isize| {
        usize::try_from(i)
            .ok()
            .and_then(|i| ids.get(i).copied())
            .unwrap_or(SIL)
    };
    // The phone of every frame (tier index; -1 before the tier, n after
    // it: silence), then each frame's place in its phone's run.
    let n = s.phones.len();
    let mut rows: Vec<isize> = Vec::with_capacity(s.frames);
    let mut i = 0;
    for k in 0..s.frames {
        let t = (s.first_frame + k as i64) as f64 / s.fps;
        while i < n && t >= s.phones[i].end_s - BOUNDARY_TOLERANCE_S {
            i += 1;
        }
        let before = i == 0 && t < s.phones[0].start_s - BOUNDARY_TOLERANCE_S;
        rows.push(if before { -1 } else { i as isize });
    }
    let mut out = Vec::with_capacity(s.frames);
    let mut k = 0;
    while k < rows.len() {
        let run = rows[k..].iter().take_while(|&&r| r == rows[k]).count();
        let p = rows[k];
        let inside = usize::try_from(p).ok().filter(|&p| p < n);
        let place = inside.and_then(|p| places[p]);
        for j in 0..run {
            out.push(FrameText {
                phone_row: inside,
                phone: inside.map_or(SIL, |p| ids[p]),
                context: [at(p - 2), at(p - 1), at(p + 1), at(p + 2)],
                in_phone: Bme::of(j, run),
                word_row: place.map(|q| q.word),
                token: place.and_then(|q| s.words[q.word].token),
                syllable: place.map(|q| q.syllable),
                phrase: place.map(|q| q.phrase),
                stress: place.and_then(|q| q.stress),
                positions: place.map(|q| q.positions),
            });
        }
        k += run;
    }
    Ok(out)
}

/// The phrase index of every spoken word (word-tier index -> phrase), None for silences.
pub fn phrases(words: &[Aligned], written: &[String], phrase_pause_s: f64) -> Vec<Option<usize>> {
    let spoken: Vec<usize> = (0..words.len())
        .filter(|&w| !is_silence_label(&words[w].label))
        .collect();
    let mut out = vec![None; words.len()];
    let mut phrase = 0;
    for (j, &w) in spoken.iter().enumerate() {
        out[w] = Some(phrase);
        let Some(&next) = spoken.get(j + 1) else {
            break;
        };
        let pause: f64 = words[w + 1..next].iter().map(|x| x.end_s - x.start_s).sum();
        let punctuated = match (words[w].token, words[next].token) {
            (Some(a), Some(b)) if b > a => (a..b).any(|t| ends_phrase(written, t)),
            (Some(_), Some(_)) => false,
            (Some(a), None) => ends_phrase(written, a),
            (None, _) => false,
        };
        if punctuated || pause >= phrase_pause_s - BOUNDARY_TOLERANCE_S {
            phrase += 1;
        }
    }
    out
}

fn ends_phrase(written: &[String], token: i32) -> bool {
    usize::try_from(token)
        .ok()
        .and_then(|t| written.get(t))
        .is_some_and(|w| w.trim_end().ends_with(PHRASE_PUNCTUATION))
}

/// Where every phone of the tier stands (None for silences and for phones
/// of no word).
fn phone_places(s: &SentenceText<'_>, phrase_pause_s: f64) -> Vec<Option<PhonePlace>> {
    let phrase = phrases(s.words, s.written, phrase_pause_s);
    let spoken: Vec<usize> = (0..s.words.len())
        .filter(|&w| phrase[w].is_some())
        .collect();
    // Each spoken word's phones (tier indices) and syllables (ranges over them).
    let word_phones: Vec<Vec<usize>> = spoken
        .iter()
        .map(|&w| {
            (0..s.phones.len())
                .filter(|&p| s.phones[p].word_index == Some(w as i32))
                .collect()
        })
        .collect();
    let word_syllables: Vec<Vec<std::ops::Range<usize>>> = word_phones
        .iter()
        .map(|ps| {
            let labels: Vec<&str> = ps.iter().map(|&p| s.phones[p].label.as_str()).collect();
            syllabify(&labels)
        })
        .collect();
    let phrases = spoken.last().and_then(|&w| phrase[w]).map_or(0, |p| p + 1);
    let mut words_in = vec![0; phrases];
    let mut syllables_in = vec![0; phrases];
    for (j, &w) in spoken.iter().enumerate() {
        let ph = phrase[w].unwrap_or(0);
        words_in[ph] += 1;
        syllables_in[ph] += word_syllables[j].len();
    }
    let total_syllables: usize = word_syllables.iter().map(Vec::len).sum();
    let mut out = vec![None; s.phones.len()];
    let (mut syl_in_sentence, mut word_in_phrase, mut syl_in_phrase) = (0, 0, 0);
    let mut current_phrase = 0;
    for (j, &w) in spoken.iter().enumerate() {
        let ph = phrase[w].unwrap_or(0);
        if ph != current_phrase {
            current_phrase = ph;
            word_in_phrase = 0;
            syl_in_phrase = 0;
        }
        let syls = &word_syllables[j];
        for (si, range) in syls.iter().enumerate() {
            let stress = range
                .clone()
                .find_map(|q| s.phones[word_phones[j][q]].stress);
            for (pi, q) in range.clone().enumerate() {
                out[word_phones[j][q]] = Some(PhonePlace {
                    word: w,
                    syllable: syl_in_sentence,
                    phrase: ph,
                    positions: [
                        Bme::of(pi, range.len()),
                        Bme::of(si, syls.len()),
                        Bme::of(syl_in_phrase, syllables_in[ph]),
                        Bme::of(word_in_phrase, words_in[ph]),
                        Bme::of(syl_in_sentence, total_syllables),
                        Bme::of(j, spoken.len()),
                        Bme::of(ph, phrases),
                    ],
                    stress,
                });
            }
            syl_in_sentence += 1;
            syl_in_phrase += 1;
        }
        word_in_phrase += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_lexicon::PHONES;

    fn a(label: &str, start_s: f64, end_s: f64, word: Option<i32>, token: Option<i32>) -> Aligned {
        Aligned {
            label: label.into(),
            start_s,
            end_s,
            word_index: word,
            token,
            stress: gesture_lexicon::is_vowel(label).then_some(1),
        }
    }

    /// "Well, I think so." with a 300 ms pause after "I".
    fn sentence() -> (Vec<Aligned>, Vec<Aligned>, Vec<String>) {
        let words = vec![
            a("sil", 0.0, 0.5, None, None),
            a("well", 0.5, 0.8, None, Some(0)),
            a("i", 0.8, 1.0, None, Some(1)),
            a("sp", 1.0, 1.3, None, None),
            a("think", 1.3, 1.6, None, Some(2)),
            a("so", 1.6, 1.9, None, Some(3)),
            a("sil", 1.9, 2.5, None, None),
        ];
        let p = |l, s, e, w| a(l, s, e, w, None);
        let phones = vec![
            p("sil", 0.0, 0.5, None),
            p("W", 0.5, 0.6, Some(1)),
            p("EH", 0.6, 0.7, Some(1)),
            p("L", 0.7, 0.8, Some(1)),
            p("AY", 0.8, 1.0, Some(2)),
            p("sp", 1.0, 1.3, None),
            p("TH", 1.3, 1.35, Some(4)),
            p("IH", 1.35, 1.45, Some(4)),
            p("NG", 1.45, 1.5, Some(4)),
            p("K", 1.5, 1.6, Some(4)),
            p("S", 1.6, 1.75, Some(5)),
            p("OW", 1.75, 1.9, Some(5)),
            p("sil", 1.9, 2.5, None),
        ];
        let written = ["Well,", "I", "think", "so."].map(String::from).to_vec();
        (words, phones, written)
    }

    fn frames(pause: f64) -> Vec<FrameText> {
        let (words, phones, written) = sentence();
        let s = SentenceText {
            first_frame: 8,
            frames: 24,
            fps: 20.0,
            words: &words,
            phones: &phones,
            written: &written,
        };
        sentence_frames(&s, pause).unwrap()
    }

    fn name(f: &FrameText) -> &'static str {
        PHONES[f.phone]
    }

    #[test]
    fn phrases_split_at_commas_and_at_long_pauses_only() {
        let (words, _, written) = sentence();
        let ph = |p| phrases(&words, &written, p);
        // "Well," | "I" | (300 ms) "think so."
        assert_eq!(
            ph(0.15),
            [None, Some(0), Some(1), None, Some(2), Some(2), None]
        );
        // The pause is shorter than 0.5 s: only the comma splits.
        assert_eq!(
            ph(0.5),
            [None, Some(0), Some(1), None, Some(1), Some(1), None]
        );
        // A dash token between words also ends a phrase; no punctuation, no split.
        let dashed = ["well", "\u{2014}", "i", "think", "so"]
            .map(String::from)
            .to_vec();
        let mut w2 = words.clone();
        for (w, t) in [(1, 0), (2, 2), (4, 3), (5, 4)] {
            w2[w].token = Some(t);
        }
        assert_eq!(
            phrases(&w2, &dashed, 0.5),
            [None, Some(0), Some(1), None, Some(1), Some(1), None]
        );
        let plain = ["well", "i", "think", "so"].map(String::from).to_vec();
        assert_eq!(
            phrases(&words, &plain, 0.5),
            [None, Some(0), Some(0), None, Some(0), Some(0), None]
        );
    }

    #[test]
    fn frames_take_the_phone_holding_their_instant_with_its_run_position_and_context() {
        let f = frames(0.15);
        assert_eq!(f.len(), 24);
        // Frame k is at (8 + k) / 20 s: 0.40 0.45 in sil, 0.50 0.55 in W, ...
        let names: Vec<&str> = f.iter().map(name).collect();
        assert_eq!(
            names,
            [
                "sil", "sil", "W", "W", "EH", "EH", "L", "L", "AY", "AY", "AY", "AY", "sp", "sp",
                "sp", "sp", "sp", "sp", "TH", "IH", "IH", "NG", "K", "K"
            ]
        );
        let pos: String = f.iter().map(|x| x.in_phone.as_str()).collect();
        // Runs of 2 are B E; AY's 4 frames B M M E; one-frame phones B.
        assert_eq!(pos, "BEBEBEBEBMMEBMMMMEBBEBBE");
        // 0.80 s is on the L | AY boundary: AY.
        assert_eq!(name(&f[8]), "AY");
        let ctx = |k: usize| f[k].context.map(|c| PHONES[c]);
        assert_eq!(ctx(8), ["EH", "L", "sp", "TH"]);
        assert_eq!(ctx(0), ["sil", "sil", "W", "EH"]);
        assert_eq!(ctx(2), ["sil", "sil", "EH", "L"]);
    }

    #[test]
    fn word_syllable_and_phrase_positions_and_silence_frames() {
        let f = frames(0.15);
        // Silence: no word, syllable, phrase or positions.
        for k in [0, 1, 12, 17] {
            assert!(f[k].word_row.is_none() && f[k].positions.is_none() && f[k].token.is_none());
        }
        // TH of "think": first phone of its syllable, the word's only
        // syllable, first of phrase 2 ("think so"), the third of four
        // syllables and words, in the last of three phrases.
        let th = &f[18];
        use Bme::*;
        assert_eq!(th.positions, Some([B, B, B, B, M, M, E]));
        assert_eq!(
            (th.word_row, th.token, th.syllable, th.phrase),
            (Some(4), Some(2), Some(2), Some(2))
        );
        assert_eq!(th.stress, Some(1));
        // K ends the syllable; "well" (W) starts everything.
        assert_eq!(f[22].positions.unwrap()[0], E);
        assert_eq!(f[2].positions, Some([B, B, B, B, B, B, B]));
        // With a 0.5 s pause threshold "I think so" is one phrase.
        let g = frames(0.5);
        assert_eq!(g[18].positions, Some([B, B, M, M, M, M, E]));
        assert_eq!(g[8].positions, Some([B, B, B, B, M, M, E]));
    }

    #[test]
    fn instants_before_the_tier_are_silence_leading_into_it() {
        let (words, phones, written) = sentence();
        let s = SentenceText {
            first_frame: 8,
            frames: 4,
            fps: 20.0,
            words: &words[1..],
            phones: &phones[1..],
            written: &written,
        };
        // Word and phone tiers without their leading silence: word_index
        // values still point into the full tier, so shift them.
        let words: Vec<Aligned> = s.words.to_vec();
        let phones: Vec<Aligned> = s
            .phones
            .iter()
            .map(|p| Aligned {
                word_index: p.word_index.map(|w| w - 1),
                ..p.clone()
            })
            .collect();
        let s = SentenceText {
            words: &words,
            phones: &phones,
            ..s
        };
        let f = sentence_frames(&s, 0.15).unwrap();
        let names: Vec<&str> = f.iter().map(name).collect();
        assert_eq!(names, ["sil", "sil", "W", "W"]);
        assert_eq!(f[0].phone_row, None);
        assert_eq!(f[0].context.map(|c| PHONES[c]), ["sil", "sil", "W", "EH"]);
        assert_eq!(f[2].context.map(|c| PHONES[c]), ["sil", "sil", "EH", "L"]);
        assert!(f[0].positions.is_none() && f[2].positions.is_some());
    }

    #[test]
    fn sil_is_the_edge_context_and_bme_is_defined_for_every_count() {
        assert_eq!(PHONES[SIL], "sil");
        assert_eq!(Bme::of(0, 1), Bme::B);
        assert_eq!((Bme::of(0, 2), Bme::of(1, 2)), (Bme::B, Bme::E));
        assert_eq!((Bme::of(1, 3), Bme::of(2, 3)), (Bme::M, Bme::E));
        assert!(Bme::ALL.iter().all(|b| Bme::parse(b.as_str()) == Some(*b)));
    }
}
