//! Letter-to-sound rules learnt from a pronouncing dictionary, after
//! Festival/flite: letters are aligned to phones by hard EM, then each
//! letter's output is predicted from its letter context by a back-off
//! context model. See the [module docs](super) for the method and its
//! measured error rate.

use std::fmt;

use super::Pronunciation;
use super::align::{Sample, align_all, output_units, sample};
use super::letters::{APOSTROPHE, decode_phone, fold_letters};
use super::phones::is_vowel;

/// The word boundary's letter code (after the apostrophe's).
const BOUNDARY: u8 = 28;

/// Context windows (letters left, letters right), grouped in back-off
/// levels from the widest down: at predict time the first level with any
/// seen context decides, the counts of its windows summed.
const LEVELS: &[&[(u8, u8)]] = &[
    &[(4, 4)],
    &[(4, 3), (3, 4)],
    &[(3, 3)],
    &[(3, 2), (2, 3)],
    &[(2, 2)],
    &[(2, 1), (1, 2)],
    &[(1, 1)],
    &[(1, 0), (0, 1)],
    &[(0, 0)],
];

/// Letter-to-sound model trained on (word, phones-with-stress) pairs.
pub struct G2p {
    /// Packed contexts, sorted.
    keys: Vec<u64>,
    /// `units[starts[k]..starts[k + 1]]` are the (unit, count) seen in
    /// context `keys[k]`.
    starts: Vec<u32>,
    units: Vec<(u16, u32)>,
    /// Words actually used in training (aligned).
    trained_words: usize,
}

impl fmt::Debug for G2p {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("G2p")
            .field("trained_words", &self.trained_words)
            .field("contexts", &self.keys.len())
            .field("counts", &self.units.len())
            .finish()
    }
}

impl G2p {
    /// Train on (word, phones) pairs, phones as ARPAbet with stress digits
    /// (e.g. `("read", vec!["R", "EH1", "D"])`). Pairs whose phones are not
    /// ARPAbet, whose word has no letter, or that cannot be aligned (more
    /// than two phones per letter) are left out. The result does not depend
    /// on the order of the pairs.
    pub fn train<'a>(pairs: impl IntoIterator<Item = (&'a str, Vec<&'a str>)>) -> G2p {
        Self::train_unpruned(pairs).pruned()
    }

    /// [`G2p::train`] without [`G2p::pruned`] (same predictions, about twice
    /// the memory).
    pub(super) fn train_unpruned<'a>(
        pairs: impl IntoIterator<Item = (&'a str, Vec<&'a str>)>,
    ) -> G2p {
        let samples: Vec<Sample> = pairs
            .into_iter()
            .filter_map(|(word, phones)| sample(word, &phones))
            .collect();
        let alignments = align_all(&samples);
        let mut aligned: Vec<(&Sample, Vec<u16>)> = Vec::new();
        for (s, alignment) in samples.iter().zip(&alignments) {
            if let Some(alignment) = alignment {
                aligned.push((s, output_units(s, alignment)));
            }
        }
        // One window at a time, in key order, so the keys come out sorted
        // and the scratch vector stays small.
        let mut windows: Vec<(u8, u8)> = LEVELS.iter().flat_map(|w| w.iter().copied()).collect();
        windows.sort_unstable();
        let (mut keys, mut starts, mut units) = (Vec::new(), Vec::new(), Vec::new());
        let mut items: Vec<u64> = Vec::new();
        for (l, r) in windows {
            items.clear();
            for (s, outputs) in &aligned {
                for (i, &unit) in outputs.iter().enumerate() {
                    items.push((context_letters(&s.letters, i, l, r) << 16) | u64::from(unit));
                }
            }
            items.sort_unstable();
            for &item in &items {
                let key = window_bits(l, r) | (item >> 16);
                let unit = (item & 0xffff) as u16;
                if keys.last() != Some(&key) {
                    keys.push(key);
                    starts.push(units.len() as u32);
                    units.push((unit, 1u32));
                    continue;
                }
                match units.last_mut() {
                    Some((u, c)) if *u == unit => *c += 1,
                    _ => units.push((unit, 1)),
                }
            }
        }
        starts.push(units.len() as u32);
        let trained_words = aligned.len();
        G2p {
            keys,
            starts,
            units,
            trained_words,
        }
    }

    /// Number of training words that were aligned and used.
    pub fn trained_words(&self) -> usize {
        self.trained_words
    }

    /// Predict a pronunciation. Letters are lower-cased and common accented
    /// Latin letters folded (é -> e, ß -> ss); other characters are ignored.
    /// Any word with a letter or digit gets a pronunciation with at least one
    /// vowel and exactly one primary stress (a word with none of a-z gets the
    /// placeholder `AH1`); a word without letters or digits gets an empty one.
    pub fn predict(&self, word: &str) -> Pronunciation {
        let letters = fold_letters(word);
        let mut phones: Vec<&'static str> = Vec::new();
        let mut stress: Vec<i8> = Vec::new();
        if letters.iter().any(|&c| c < APOSTROPHE) {
            for i in 0..letters.len() {
                let unit = self.unit_at(&letters, i);
                for code in [unit >> 8, unit & 0xff] {
                    if code != 0 {
                        let (p, s) = decode_phone(code as u8);
                        phones.push(p);
                        stress.push(s);
                    }
                }
            }
        } else if !word.chars().any(char::is_alphanumeric) {
            return Pronunciation { phones, stress };
        }
        if !phones.iter().any(|p| is_vowel(p)) {
            let at = phones.len().saturating_sub(1);
            phones.insert(at, "AH");
            stress.insert(at, 1);
        }
        fix_stress(&phones, &mut stress);
        Pronunciation { phones, stress }
    }

    /// The most frequent output unit of the widest seen context.
    fn unit_at(&self, letters: &[u8], i: usize) -> u16 {
        self.decide(letters, i, 0).unwrap_or(0)
    }

    /// The decision of the first level from `from` on with a seen context.
    fn decide(&self, letters: &[u8], i: usize, from: usize) -> Option<u16> {
        let mut summed: Vec<(u16, u32)> = Vec::new();
        for level in &LEVELS[from..] {
            summed.clear();
            for &(l, r) in *level {
                let key = context_key(letters, i, l, r);
                if let Ok(k) = self.keys.binary_search(&key) {
                    for &(unit, count) in self.counts(k) {
                        match summed.iter_mut().find(|(u, _)| *u == unit) {
                            Some((_, c)) => *c += count,
                            None => summed.push((unit, count)),
                        }
                    }
                }
            }
            if let Some(unit) = most_frequent(&summed) {
                return Some(unit);
            }
        }
        None
    }

    fn counts(&self, k: usize) -> &[(u16, u32)] {
        &self.units[self.starts[k] as usize..self.starts[k + 1] as usize]
    }

    /// Drop the contexts of one-window levels whose most frequent unit is
    /// what the narrower levels decide for them anyway. Predictions do not
    /// change: a context's narrower contexts are part of it, so its
    /// fall-back decision is fixed, and each dropped context was checked
    /// against the full table.
    fn pruned(self) -> G2p {
        let mut keep = vec![true; self.keys.len()];
        for (level, windows) in LEVELS.iter().enumerate().take(LEVELS.len() - 1) {
            let &[(l, r)] = *windows else { continue };
            let lo = self.keys.partition_point(|&k| k < window_bits(l, r));
            let hi = self
                .keys
                .partition_point(|&k| k < window_bits(l, r) + (1 << 46));
            for (k, kept) in keep.iter_mut().enumerate().take(hi).skip(lo) {
                let (letters, i) = unpack(self.keys[k], l, r);
                if self.decide(&letters, i, level + 1) == most_frequent(self.counts(k)) {
                    *kept = false;
                }
            }
        }
        let (mut keys, mut starts, mut units) = (Vec::new(), Vec::new(), Vec::new());
        for (k, _) in keep.iter().enumerate().filter(|(_, kept)| **kept) {
            keys.push(self.keys[k]);
            starts.push(units.len() as u32);
            units.extend_from_slice(self.counts(k));
        }
        starts.push(units.len() as u32);
        G2p {
            keys,
            starts,
            units,
            trained_words: self.trained_words,
        }
    }
}

/// Highest count; ties to the smallest unit code.
fn most_frequent(counts: &[(u16, u32)]) -> Option<u16> {
    counts
        .iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|&(unit, _)| unit)
}

/// The letters of a context key of window (l, r) as a word, and the
/// position of its centre letter.
fn unpack(key: u64, l: u8, r: u8) -> (Vec<u8>, usize) {
    let (l, r) = (usize::from(l), usize::from(r));
    let mut letters = vec![0u8; l + 1 + r];
    let mut rest = key;
    for d in (1..=r).rev() {
        letters[l + d] = (rest & 31) as u8;
        rest >>= 5;
    }
    for d in (1..=l).rev() {
        letters[l - d] = (rest & 31) as u8;
        rest >>= 5;
    }
    letters[l] = (rest & 31) as u8;
    (letters, l)
}

/// Exactly one primary stress: later primaries become secondary; with none,
/// the first vowel becomes primary. Vowels without a mark become 0.
pub(super) fn fix_stress(phones: &[&str], stress: &mut [i8]) {
    let mut primary = false;
    for (p, s) in phones.iter().zip(stress.iter_mut()) {
        if !is_vowel(p) {
            *s = -1;
        } else if *s == 1 {
            if primary {
                *s = 2;
            }
            primary = true;
        } else if *s < 0 {
            *s = 0;
        }
    }
    if !primary && let Some(i) = phones.iter().position(|p| is_vowel(p)) {
        stress[i] = 1;
    }
}

/// Pack the letter at `i` with `l` letters to its left and `r` to its right
/// (word boundary code outside the word), 5 bits a letter (45 bits at most).
fn context_letters(letters: &[u8], i: usize, l: u8, r: u8) -> u64 {
    let at = |k: isize| -> u64 {
        usize::try_from(k)
            .ok()
            .and_then(|k| letters.get(k))
            .map_or(u64::from(BOUNDARY), |&c| u64::from(c))
    };
    let i = i as isize;
    let mut key = at(i);
    for d in 1..=isize::from(l) {
        key = (key << 5) | at(i - d);
    }
    for d in 1..=isize::from(r) {
        key = (key << 5) | at(i + d);
    }
    key
}

/// The window's bits above the letters in a context key.
fn window_bits(l: u8, r: u8) -> u64 {
    (u64::from(l) << 49) | (u64::from(r) << 46)
}

fn context_key(letters: &[u8], i: usize, l: u8, r: u8) -> u64 {
    window_bits(l, r) | context_letters(letters, i, l, r)
}
