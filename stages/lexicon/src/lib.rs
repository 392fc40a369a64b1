//! Pronunciation lexicon: transcript tokens to words to phones.
//!
//! # Normalisation ([`normalise`])
//!
//! One transcript token as written becomes zero or more lexicon words:
//!
//! - Lower case (Unicode-aware); curly apostrophes, `` ` `` and `´` become
//!   `'`; combining marks are dropped.
//! - Leading and trailing punctuation is stripped; word-internal apostrophes
//!   stay (`it's`). An edge apostrophe or final `.` stays where that form is
//!   in the dictionary and the bare form is not (`'cause`, `goin'`, `mr.`).
//!   Kept at the edges: currency signs, `%`, `&`, `@`, `+`, and `#` or `.`
//!   before a digit. A token of punctuation only gives no word.
//! - A token that is in the dictionary as it stands is one word
//!   (`twenty-one`, `3-d`, `o'clock`); otherwise it is split at hyphens,
//!   dashes, slashes, colons and any other punctuation (`human-like` ->
//!   `human like`, `10:30` -> `ten thirty`); `&` -> and, `@` -> at,
//!   `+` -> plus, `%` -> percent.
//! - Single letters separated by periods are an abbreviation: the dotted
//!   form if the dictionary has it (`p.m.`), else read letter by letter as
//!   CMUdict's letter names (`U.S.` -> `u. s.`).
//! - Numbers are spelt out in American English, without "and": cardinals
//!   (`42` -> forty two, `1,000` -> one thousand, `105` -> one hundred five),
//!   decimals digit by digit after "point" (`3.5`, `.5`), ordinals (`1st`,
//!   `2nd`, `3rd`, `21st` -> twenty first), years 1100-1999 and 2010-2099
//!   as pairs (`1990` -> nineteen ninety, `1905` -> nineteen oh five, `1900`
//!   -> nineteen hundred, `2010` -> twenty ten) while `2005` -> two thousand
//!   five, plurals (`1990s` -> nineteen nineties, `'80s` -> eighties),
//!   money (`$5` -> five dollars, `$1` -> one dollar, `$5.50` -> five dollars
//!   and fifty cents, `$2m` -> two million dollars, also `£`, `€`), `#3` ->
//!   number three. Numbers with leading zeros (`007`) or more than 18 digits
//!   are read digit by digit; mixed tokens are split into letter and digit
//!   runs (`mp3` -> mp three).
//! - Fillers keep their spelling (`um`, `uh`, `hmm`, `mm` are ordinary
//!   words); every common filler has a pronunciation, from CMUdict or the
//!   built-in table [`FILLERS`].
//!
//! # Sources ([`Lexicon::lookup`])
//!
//! The first that has the (lower-cased) word wins: the user lexicon
//! ([`Source::User`]), CMUdict 0.7b with all its alternatives in its order
//! ([`Source::Cmudict`]), the built-in filler table ([`Source::Builtin`]);
//! then the same three for the word with accents folded (`café` -> `cafe`);
//! then the letter-to-sound model ([`Source::G2p`], one pronunciation),
//! which reads short words without a vowel letter (`bbc`, `nhs`) letter by
//! letter.
//!
//! # Letter-to-sound ([`G2p`])
//!
//! After Festival/flite's letter-to-sound rules:
//!
//! 1. Each training word's letters are aligned to its phones by hard EM
//!    (Viterbi) with dynamic programming: every letter emits nothing, one
//!    phone or a phone pair (`x` -> K S, `u` -> Y UW). The first pass scores
//!    mappings by a hand-written table of plausible ones per letter (all
//!    others stay possible with a small weight); four more passes re-estimate
//!    P(unit | letter) from the counts of the previous alignment.
//! 2. Each letter's output (nothing, a phone, or a pair, vowels with their
//!    stress digit) is predicted from its letter context with a back-off
//!    model: counts are kept for windows from 4 letters either side down to
//!    the letter alone (word boundaries marked), in levels (4,4); (4,3)+(3,4);
//!    (3,3); (3,2)+(2,3); (2,2); (2,1)+(1,2); (1,1); (1,0)+(0,1); (0,0). The
//!    widest level with a context seen in training decides: its most
//!    frequent output wins, counts of a level's two windows summed, ties to
//!    the smallest unit code, so the model is deterministic and independent
//!    of the training order. Contexts of one-window levels that decide as
//!    their narrower contexts would are then dropped (predictions unchanged,
//!    40% less memory).
//! 3. A prediction with no vowel gets `AH1` before its last phone; exactly
//!    one vowel keeps primary stress (later ones become secondary; with none
//!    the first vowel becomes primary). Accented Latin letters are folded
//!    (é -> e); a word with letters or digits but none of a-z gets `AH1`.
//!
//! Trained on 90% of CMUdict's plain words (a-z and apostrophes, no
//! alternatives; split by an FNV-1a hash of the word) and tested on 3,000
//! held-out words (test `tests::held_out_phone_error_rate`), the phone error
//! rate is 8.9% without stress and 12.7% with stress (61% of words entirely
//! right). Training on all 124k plain CMUdict words takes about 1.1 s in
//! release mode and keeps 1.8M contexts (about 35 MB).

mod align;
pub mod alignment;
mod cmudict;
mod g2p;
mod letters;
mod normalize;
mod per;
mod phones;
pub mod pronouncer;
pub mod sentences;
mod user;

#[cfg(test)]
mod tests;

use std::collections::HashMap;

use gesture_core::error::InputError;

pub use cmudict::{FILLERS, cmudict_g2p, training_pairs};
pub use g2p::G2p;
pub use normalize::normalise;
pub use per::{phone_error_rate, phone_error_rate_with_stress};
pub use phones::{ARPABET_COUNT, PHONES, is_vowel, phone_index, split_stress};

/// One pronunciation: stress-free phones of [`PHONES`] and, for each, its
/// stress (-1 for consonants, 0/1/2 for vowels).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pronunciation {
    pub phones: Vec<&'static str>,
    pub stress: Vec<i8>,
}

/// Where a word's pronunciations came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    User,
    Cmudict,
    Builtin,
    G2p,
}

impl Source {
    pub fn as_str(&self) -> &'static str {
        match self {
            Source::User => "user",
            Source::Cmudict => "cmudict",
            Source::Builtin => "builtin",
            Source::G2p => "g2p",
        }
    }
}

/// A word's pronunciations.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The word looked up, lower-cased.
    pub word: String,
    pub prons: Vec<Pronunciation>,
    pub source: Source,
}

/// Why a lexicon cannot be built or a phone symbol not read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LexiconError {
    #[error("{file}: line {line}: {message}")]
    BadLine {
        file: String,
        line: usize,
        message: String,
    },
    #[error("unknown phone symbol {0:?}")]
    UnknownPhone(String),
}

impl From<LexiconError> for InputError {
    fn from(e: LexiconError) -> Self {
        match e {
            LexiconError::BadLine {
                file,
                line,
                message,
            } => InputError::at(format!("line {line}"), message).in_file(&file),
            e @ LexiconError::UnknownPhone(_) => InputError::new(e.to_string()),
        }
    }
}

/// CMUdict plus an optional user lexicon, with the G2P model behind them.
#[derive(Debug, Clone, Default)]
pub struct Lexicon {
    user: HashMap<String, Vec<Pronunciation>>,
}

impl Lexicon {
    /// CMUdict plus optional user lexicon `(text, file name)`: one entry a
    /// line, `WORD PH1 PH2 ...` in ARPAbet with or without stress digits,
    /// whitespace separated, `;;;` or `#` comment lines, `WORD(2)` for
    /// alternatives. User entries replace CMUdict's for that word. A bad
    /// line is a [`LexiconError::BadLine`] naming the file and `line N`.
    pub fn new(user: Option<(&str, &str)>) -> Result<Self, LexiconError> {
        let user = match user {
            Some((text, file)) => user::parse(text, file)?,
            None => HashMap::new(),
        };
        Ok(Self { user })
    }

    /// Whether the word has a dictionary pronunciation (user, CMUdict or
    /// built-in), i.e. [`Lexicon::lookup`] would not need the G2P model.
    pub fn contains(&self, word: &str) -> bool {
        let word = word.to_lowercase();
        self.user.contains_key(&word)
            || cmudict::contains(&word)
            || cmudict::filler(&word).is_some()
    }

    /// Pronunciations of a normalised word, from the first source that has
    /// it (see the [module docs](self)). The G2P model is trained on CMUdict
    /// on the first call that needs it. `prons` is empty only for a word
    /// with no letter or digit.
    pub fn lookup(&self, word: &str) -> Entry {
        let word = word.to_lowercase();
        let folded: String = letters::fold_letters(&word)
            .into_iter()
            .map(|c| {
                if c == letters::APOSTROPHE {
                    '\''
                } else {
                    char::from(b'a' + c - 1)
                }
            })
            .collect();
        let found = self.dictionary(&word).or_else(|| self.dictionary(&folded));
        if let Some((prons, source)) = found {
            return Entry {
                word,
                prons,
                source,
            };
        }
        let pron = cmudict::spell_out(&word).unwrap_or_else(|| cmudict_g2p().predict(&word));
        let prons = if pron.phones.is_empty() {
            Vec::new()
        } else {
            vec![pron]
        };
        Entry {
            word,
            prons,
            source: Source::G2p,
        }
    }

    fn dictionary(&self, word: &str) -> Option<(Vec<Pronunciation>, Source)> {
        if word.is_empty() {
            return None;
        }
        if let Some(prons) = self.user.get(word) {
            return Some((prons.clone(), Source::User));
        }
        if let Some(prons) = cmudict::prons(word) {
            return Some((prons, Source::Cmudict));
        }
        cmudict::filler(word).map(|p| (vec![p], Source::Builtin))
    }
}
