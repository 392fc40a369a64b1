//! The user lexicon file: `WORD PH1 PH2 ...` lines.

use std::collections::HashMap;

use super::g2p::fix_stress;
use super::phones::{is_vowel, split_stress};
use super::{LexiconError, Pronunciation};

/// Parse user lexicon text: one entry per line, the word then its ARPAbet
/// phones (stress digits optional), separated by spaces or tabs; blank
/// lines and lines starting with `;;;` or `#` are skipped; `WORD(2)` adds an
/// alternative (alternatives are ordered by that number, the plain word
/// first, then by line). Words are lower-cased. Vowels without a digit get
/// 0, or, where no vowel of the line has a digit, the first vowel gets 1.
pub(super) fn parse(
    text: &str,
    file: &str,
) -> Result<HashMap<String, Vec<Pronunciation>>, LexiconError> {
    let mut found: HashMap<String, Vec<(u32, usize, Pronunciation)>> = HashMap::new();
    for (n, line) in text.lines().enumerate() {
        let bad = |message: String| LexiconError::BadLine {
            file: file.to_string(),
            line: n + 1,
            message,
        };
        let line = line.trim_start_matches('\u{feff}').trim();
        if line.is_empty() || line.starts_with(";;;") || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split_whitespace();
        let Some(spelling) = fields.next() else {
            continue;
        };
        let (word, alt) = split_alternative(
            &spelling
                .to_lowercase()
                .replace(['\u{2019}', '\u{2018}'], "'"),
        )
        .ok_or_else(|| bad(format!("bad word {spelling:?}")))?;
        let mut pron = Pronunciation {
            phones: Vec::new(),
            stress: Vec::new(),
        };
        for symbol in fields {
            let (phone, stress) = split_stress(symbol)
                .map_err(|_| bad(format!("unknown phone symbol {symbol:?} for {spelling:?}")))?;
            if matches!(phone, "sil" | "sp") {
                return Err(bad(format!("{phone} is not a word's phone")));
            }
            pron.phones.push(phone);
            pron.stress.push(stress);
        }
        if pron.phones.is_empty() {
            return Err(bad(format!("no phones for {spelling:?}")));
        }
        let marked = pron
            .phones
            .iter()
            .zip(&pron.stress)
            .any(|(p, &s)| is_vowel(p) && s >= 0);
        if marked {
            pron.stress.iter_mut().zip(&pron.phones).for_each(|(s, p)| {
                if is_vowel(p) && *s < 0 {
                    *s = 0;
                }
            });
        } else {
            fix_stress(&pron.phones, &mut pron.stress);
        }
        found.entry(word).or_default().push((alt, n, pron));
    }
    Ok(found
        .into_iter()
        .map(|(word, mut prons)| {
            prons.sort_by_key(|(alt, line, _)| (*alt, *line));
            let mut out: Vec<Pronunciation> = Vec::new();
            for (_, _, p) in prons {
                if !out.contains(&p) {
                    out.push(p);
                }
            }
            (word, out)
        })
        .collect())
}

/// `read(2)` -> ("read", 2); `read` -> ("read", 0); `None` for an empty
/// word or a malformed suffix.
fn split_alternative(spelling: &str) -> Option<(String, u32)> {
    let (word, alt) = match spelling.strip_suffix(')').and_then(|s| s.rsplit_once('(')) {
        Some((word, n)) => (word, n.parse::<u32>().ok()?),
        None => (spelling, 0),
    };
    (!word.is_empty() && !word.contains(['(', ')'])).then(|| (word.to_string(), alt))
}
