//! CMUdict 0.7b (compiled in by the `arpabet` crate), the built-in filler
//! table, and the letter-to-sound model trained on CMUdict.

use std::sync::OnceLock;

use super::Pronunciation;
use super::g2p::{G2p, fix_stress};
use super::phones::split_stress;

/// Alternatives of one word are keys `word`, `word(1)`, `word(2)` ...; a
/// gap ends the list, so this bounds the look-ups.
const MAX_ALTERNATIVES: usize = 9;

/// Built-in pronunciations of fillers and backchannels that CMUdict 0.7b
/// lacks (used only when neither the user lexicon nor CMUdict has the word).
/// CMUdict itself has `hmm` (HH AH0 M), `hm`, `mhm`, `um`, `umm`, `uh`,
/// `uhh`, `uh-huh`, `ah`, `oh`, `er`.
pub const FILLERS: [(&str, &str); 10] = [
    ("hmmm", "HH M"),
    ("mm", "M"),
    ("mmm", "M"),
    ("mmhmm", "M HH M"),
    ("mm-hmm", "M HH M"),
    ("mhmm", "M HH M"),
    ("uhm", "AH1 M"),
    ("erm", "ER1 M"),
    ("ehm", "EH1 M"),
    ("shh", "SH"),
];

/// CMUdict's pronunciations of a (lower-case) word, base entry first then
/// `(1)`, `(2)` ...; `None` if CMUdict lacks it. Keys with `(` are not
/// words and give `None`.
pub(super) fn prons(word: &str) -> Option<Vec<Pronunciation>> {
    if word.contains('(') {
        return None;
    }
    let dict = arpabet::load_cmudict();
    let mut out = vec![to_pron(&dict.get_polyphone_str(word)?)];
    for k in 1..=MAX_ALTERNATIVES {
        match dict.get_polyphone_str(&format!("{word}({k})")) {
            Some(p) => out.push(to_pron(&p)),
            None => break,
        }
    }
    Some(out)
}

/// Whether CMUdict has the word (not an alternative key).
pub(super) fn contains(word: &str) -> bool {
    !word.contains('(') && arpabet::load_cmudict().get_polyphone_ref(word).is_some()
}

fn to_pron(symbols: &[&'static str]) -> Pronunciation {
    let mut pron = Pronunciation {
        phones: Vec::with_capacity(symbols.len()),
        stress: Vec::with_capacity(symbols.len()),
    };
    for symbol in symbols {
        // CMUdict 0.7b has only the 39 phones (a test checks it); anything
        // else is skipped rather than trusted.
        if let Ok((phone, stress)) = split_stress(symbol) {
            pron.phones.push(phone);
            pron.stress.push(stress);
        }
    }
    pron
}

/// The built-in pronunciation of a filler.
pub(super) fn filler(word: &str) -> Option<Pronunciation> {
    let (_, phones) = FILLERS.iter().find(|(w, _)| *w == word)?;
    let symbols: Vec<&'static str> = phones.split_whitespace().collect();
    Some(to_pron(&symbols))
}

/// A word of a..z and apostrophes only: what the G2P model trains on.
pub(super) fn is_plain_word(word: &str) -> bool {
    !word.is_empty() && word.bytes().all(|b| b.is_ascii_lowercase() || b == b'\'')
}

/// Every plain CMUdict word (no alternatives, no punctuation or digits)
/// with its phones.
pub fn training_pairs() -> impl Iterator<Item = (&'static str, Vec<&'static str>)> {
    let dict = arpabet::load_cmudict();
    dict.keys()
        .filter(|w| is_plain_word(w))
        .filter_map(move |w| Some((w.as_str(), dict.get_polyphone_str(w)?)))
}

/// The G2P model trained on the whole of CMUdict, trained on first use
/// (a few seconds) and shared by every [`super::Lexicon`] and thread.
pub fn cmudict_g2p() -> &'static G2p {
    static MODEL: OnceLock<G2p> = OnceLock::new();
    MODEL.get_or_init(|| G2p::train(training_pairs()))
}

/// Letter-by-letter reading of a short word with no vowel letter ("bbc",
/// "nhs"), from CMUdict's letter names; stress on the last letter.
pub(super) fn spell_out(word: &str) -> Option<Pronunciation> {
    let short = (2..=5).contains(&word.len());
    if !short
        || !word
            .bytes()
            .all(|b| b.is_ascii_lowercase() && !b"aeiouy".contains(&b))
    {
        return None;
    }
    let mut pron = Pronunciation {
        phones: Vec::new(),
        stress: Vec::new(),
    };
    for c in word.chars() {
        let name = prons(&format!("{c}.")).or_else(|| prons(&c.to_string()))?;
        let first = name.into_iter().next()?;
        pron.phones.extend(first.phones);
        pron.stress
            .extend(first.stress.iter().map(|&s| if s == 1 { 2 } else { s }));
    }
    if let Some(last) = pron.stress.iter().rposition(|&s| s == 2) {
        pron.stress[last] = 1;
    }
    fix_stress(&pron.phones, &mut pron.stress);
    Some(pron)
}
