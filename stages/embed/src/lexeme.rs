//! The lexical attributes spaCy's `tok2vec` hashes: NORM, PREFIX, SUFFIX,
//! SHAPE, IS_SPACE (spacy/lang/lex_attrs.py, spacy/vocab.pyx), with Python's
//! string predicates where they matter.

use std::collections::HashMap;

use super::hash::string_id;

/// spaCy's `BASE_NORMS` (spacy/lang/norm_exceptions.py, MIT): quote,
/// dash and currency variants mapped to one form. They live in spaCy's code,
/// not in the model folder, so they are copied here.
const BASE_NORMS: &[(&str, &str)] = &[
    ("'s", "'s"),
    ("'S", "'s"),
    ("’s", "'s"),
    ("’S", "'s"),
    ("’", "'"),
    ("‘", "'"),
    ("´", "'"),
    ("`", "'"),
    ("”", "\""),
    ("“", "\""),
    ("''", "\""),
    ("``", "\""),
    ("´´", "\""),
    ("„", "\""),
    ("»", "\""),
    ("«", "\""),
    ("‘‘", "\""),
    ("’’", "\""),
    ("？", "?"),
    ("！", "!"),
    ("，", ","),
    ("；", ";"),
    ("：", ":"),
    ("。", "."),
    ("।", "."),
    ("…", "..."),
    ("—", "-"),
    ("–", "-"),
    ("--", "-"),
    ("---", "-"),
    ("——", "-"),
    ("€", "$"),
    ("£", "$"),
    ("¥", "$"),
    ("฿", "$"),
    ("US$", "$"),
    ("C$", "$"),
    ("A$", "$"),
    ("₺", "$"),
    ("₹", "$"),
    ("৳", "$"),
    ("₩", "$"),
    ("Mex$", "$"),
    ("₣", "$"),
    ("E£", "$"),
];

/// A lexeme's NORM: the model's `lexeme_norm` table (keyed by string id),
/// then `BASE_NORMS`, then the lower-cased string, in spaCy's order.
#[derive(Debug, Clone, Default)]
pub struct Norms {
    /// From `vocab/lookups.bin`: string id of the word -> its norm.
    table: HashMap<u64, String>,
}

impl Norms {
    pub fn new(table: HashMap<u64, String>) -> Self {
        Norms { table }
    }

    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    pub fn norm(&self, orth: &str) -> String {
        if let Some(n) = self.table.get(&string_id(orth)) {
            return n.clone();
        }
        if let Some((_, n)) = BASE_NORMS.iter().find(|(k, _)| *k == orth) {
            return (*n).to_string();
        }
        orth.to_lowercase()
    }
}

/// The six hashed attributes of one token, as `doc.to_array` gives them.
pub fn features(orth: &str, norm: &str, whitespace: bool) -> [u64; 6] {
    [
        string_id(norm),
        string_id(prefix(orth)),
        string_id(suffix(orth)),
        string_id(&shape(orth)),
        u64::from(whitespace),
        u64::from(is_space(orth)),
    ]
}

/// `string[0]`: the first character.
fn prefix(s: &str) -> &str {
    s.char_indices().nth(1).map_or(s, |(i, _)| &s[..i])
}

/// `string[-3:]`: the last three characters.
fn suffix(s: &str) -> &str {
    let n = s.chars().count();
    if n <= 3 {
        return s;
    }
    let (i, _) = s.char_indices().nth(n - 3).expect("n > 3");
    &s[i..]
}

/// Python's `str.isspace()`: whitespace, which for Python also takes in the
/// information separators U+001C..U+001F.
pub fn py_isspace(c: char) -> bool {
    c.is_whitespace() || ('\u{1c}'..='\u{1f}').contains(&c)
}

fn is_space(s: &str) -> bool {
    !s.is_empty() && s.chars().all(py_isspace)
}

/// `word_shape`: letters as X / x, digits as d, other characters kept, runs
/// cut after four; "LONG" for 100 characters or more.
pub fn shape(text: &str) -> String {
    if text.chars().count() >= 100 {
        return "LONG".into();
    }
    let mut shape = String::with_capacity(text.len());
    let mut last = None;
    let mut seq = 0;
    for c in text.chars() {
        // Python's isalpha / isdigit; Rust's Unicode predicates agree on
        // letters and digits of every script we expect (they differ on rare
        // code points such as letter-like numerals).
        let s = if c.is_alphabetic() {
            if c.is_uppercase() { 'X' } else { 'x' }
        } else if c.is_numeric() {
            'd'
        } else {
            c
        };
        if Some(s) == last {
            seq += 1;
        } else {
            seq = 0;
            last = Some(s);
        }
        if seq < 4 {
            shape.push(s);
        }
    }
    shape
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_follow_spacy() {
        assert_eq!(shape("Hello"), "Xxxxx");
        assert_eq!(shape("Mississippi"), "Xxxxx");
        assert_eq!(shape("1984!"), "dddd!");
        assert_eq!(shape("U.S."), "X.X.");
        assert_eq!(prefix("éa"), "é");
        assert_eq!(suffix("naïve"), "ïve");
        assert_eq!(suffix("ok"), "ok");
        let n = Norms::default();
        assert_eq!(n.norm("£"), "$");
        assert_eq!(n.norm("ÜBER"), "über");
    }
}
