//! Letter-to-phone alignment of a pronouncing dictionary by hard EM, the
//! first step of training [`super::G2p`].

use super::letters::{APOSTROPHE, encode_phone, fold_letters};
use super::phones::{ARPABET_COUNT, PHONES, is_vowel, split_stress};

/// Letters a..z and the apostrophe (codes 1..=27).
const LETTER_CODES: usize = 27;

/// Alignment units (stress-free): 0 epsilon, 1 + p one phone, 1 + 39 +
/// 39 p + q a phone pair.
const PAIR_BASE: usize = 1 + ARPABET_COUNT;
const ALIGN_UNITS: usize = PAIR_BASE + ARPABET_COUNT * ARPABET_COUNT;

/// Hard-EM iterations of the letter-to-phone alignment.
const EM_ITERATIONS: usize = 5;

/// Prior plausible mappings per letter for the first alignment pass, as
/// stress-free phones and `A+B` pairs; every other phone or pair stays
/// possible with a small weight, and epsilon is allowed everywhere.
const ALLOWABLES: [(u8, &str); 27] = [
    (
        b'a',
        "AA AE AH AO AW AY EH ER EY IH IY OW UH UW W Y+AH Y+UW W+AH EY+AH",
    ),
    (b'b', "B P"),
    (b'c', "K CH S SH Z T+S K+S"),
    (b'd', "D T JH"),
    (
        b'e',
        "AA AE AH AO AW AY EH ER EY IH IY OW UH UW Y Y+UW Y+AH IY+AH",
    ),
    (b'f', "F V"),
    (b'g', "G JH ZH K F NG"),
    (b'h', "HH"),
    (
        b'i',
        "AA AE AH AO AW AY EH ER EY IH IY OW UH UW Y Y+AH AY+AH IY+AH",
    ),
    (b'j', "JH Y HH ZH"),
    (b'k', "K"),
    (b'l', "L AH+L"),
    (b'm', "M AH+M"),
    (b'n', "N NG AH+N"),
    (
        b'o',
        "AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW W W+AH W+AA",
    ),
    (b'p', "P F"),
    (b'q', "K K+W"),
    (b'r', "R ER"),
    (b's', "S Z SH ZH"),
    (b't', "T D TH DH CH SH"),
    (
        b'u',
        "AA AE AH AO AW AY EH ER EY IH IY OW UH UW W Y+UW Y+AH Y+UH Y+ER W+IH W+EH W+AA W+AH",
    ),
    (b'v', "V F"),
    (b'w', "W V HH UW"),
    (b'x', "Z K+S G+Z K+SH"),
    (b'y', "Y IY IH AY AH ER EH"),
    (b'z', "Z S ZH T+S"),
    (b'\'', ""),
];

/// A training word: letter codes, stress-free phone indices, stress marks.
pub(super) struct Sample {
    pub(super) letters: Vec<u8>,
    pub(super) phones: Vec<u8>,
    pub(super) stress: Vec<i8>,
}

pub(super) fn sample(word: &str, phones: &[&str]) -> Option<Sample> {
    let letters = fold_letters(word);
    let mut idx = Vec::with_capacity(phones.len());
    let mut stress = Vec::with_capacity(phones.len());
    for symbol in phones {
        let (p, s) = split_stress(symbol).ok()?;
        let i = PHONES[..ARPABET_COUNT].iter().position(|q| *q == p)?;
        idx.push(i as u8);
        stress.push(if is_vowel(p) { s.max(0) } else { -1 });
    }
    let ok = !letters.is_empty() && !idx.is_empty() && idx.len() <= 2 * letters.len();
    ok.then_some(Sample {
        letters,
        phones: idx,
        stress,
    })
}

/// Hard-EM (Viterbi) alignment of every sample; `None` where a word cannot
/// be aligned.
pub(super) fn align_all(samples: &[Sample]) -> Vec<Option<Vec<u16>>> {
    let prior = prior_table();
    let mut logp: Vec<f64> = prior.iter().map(|p| p.ln()).collect();
    let mut alignments = Vec::new();
    for iteration in 0..EM_ITERATIONS {
        alignments = samples
            .iter()
            .map(|s| viterbi(&s.letters, &s.phones, &logp))
            .collect();
        if iteration + 1 == EM_ITERATIONS {
            break;
        }
        let mut counts = vec![0u32; LETTER_CODES * ALIGN_UNITS];
        for (s, a) in samples.iter().zip(&alignments) {
            if let Some(a) = a {
                for (&l, &u) in s.letters.iter().zip(a) {
                    counts[usize::from(l - 1) * ALIGN_UNITS + usize::from(u)] += 1;
                }
            }
        }
        // Re-estimate P(unit | letter), smoothed towards the prior.
        const LAMBDA: f64 = 1.0;
        for l in 0..LETTER_CODES {
            let row = l * ALIGN_UNITS..(l + 1) * ALIGN_UNITS;
            let total: f64 = counts[row.clone()].iter().map(|&c| f64::from(c)).sum();
            for k in row {
                logp[k] = ((f64::from(counts[k]) + LAMBDA * prior[k]) / (total + LAMBDA)).ln();
            }
        }
    }
    alignments
}

/// Normalised prior P(unit | letter) from [`ALLOWABLES`].
fn prior_table() -> Vec<f64> {
    let mut prior = vec![0.0; LETTER_CODES * ALIGN_UNITS];
    for (letter, allowed) in ALLOWABLES {
        let code = match letter {
            b'\'' => APOSTROPHE,
            b => b - b'a' + 1,
        };
        let row = &mut prior[usize::from(code - 1) * ALIGN_UNITS..][..ALIGN_UNITS];
        row[0] = 1.0;
        row[1..PAIR_BASE].fill(1e-3);
        row[PAIR_BASE..].fill(1e-5);
        for item in allowed.split_whitespace() {
            let unit = match item.split_once('+') {
                Some((a, b)) => pair_unit(phone_idx(a), phone_idx(b)),
                None => 1 + phone_idx(item),
            };
            row[unit] = 1.0;
        }
        let sum: f64 = row.iter().sum();
        row.iter_mut().for_each(|p| *p /= sum);
    }
    prior
}

fn phone_idx(p: &str) -> usize {
    PHONES[..ARPABET_COUNT]
        .iter()
        .position(|q| *q == p)
        .unwrap_or(0)
}

fn pair_unit(a: usize, b: usize) -> usize {
    PAIR_BASE + a * ARPABET_COUNT + b
}

/// Best alignment of letters to phones: one alignment unit per letter.
fn viterbi(letters: &[u8], phones: &[u8], logp: &[f64]) -> Option<Vec<u16>> {
    let (n, m) = (letters.len(), phones.len());
    let width = m + 1;
    let mut score = vec![f64::NEG_INFINITY; (n + 1) * width];
    let mut back = vec![0u8; (n + 1) * width];
    score[0] = 0.0;
    for i in 1..=n {
        let row = &logp[usize::from(letters[i - 1] - 1) * ALIGN_UNITS..][..ALIGN_UNITS];
        for j in 0..=m {
            let mut best = score[(i - 1) * width + j] + row[0];
            let mut step = 0u8;
            if j >= 1 {
                let s = score[(i - 1) * width + j - 1] + row[1 + usize::from(phones[j - 1])];
                if s > best {
                    best = s;
                    step = 1;
                }
            }
            if j >= 2 {
                let unit = pair_unit(usize::from(phones[j - 2]), usize::from(phones[j - 1]));
                let s = score[(i - 1) * width + j - 2] + row[unit];
                if s > best {
                    best = s;
                    step = 2;
                }
            }
            score[i * width + j] = best;
            back[i * width + j] = step;
        }
    }
    if score[n * width + m] == f64::NEG_INFINITY {
        return None;
    }
    let mut units = vec![0u16; n];
    let mut j = m;
    for i in (1..=n).rev() {
        units[i - 1] = match back[i * width + j] {
            0 => 0,
            1 => {
                j -= 1;
                (1 + usize::from(phones[j])) as u16
            }
            _ => {
                j -= 2;
                pair_unit(usize::from(phones[j]), usize::from(phones[j + 1])) as u16
            }
        };
    }
    Some(units)
}

/// Output units (with stress) of each letter of an aligned sample: 0 for
/// epsilon, else `first << 8 | second` phone codes (second 0 for one phone).
pub(super) fn output_units(s: &Sample, alignment: &[u16]) -> Vec<u16> {
    let mut j = 0;
    alignment
        .iter()
        .map(|&a| {
            let a = usize::from(a);
            let take = match a {
                0 => 0,
                a if a < PAIR_BASE => 1,
                _ => 2,
            };
            let mut unit = 0u16;
            for k in j..j + take {
                unit = (unit << 8) | encode_phone(s.phones[k], s.stress[k]);
            }
            if take == 1 {
                unit <<= 8;
            }
            j += take;
            unit
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allowables_name_real_phones() {
        for (letter, allowed) in ALLOWABLES {
            for item in allowed.split(['+', ' ']).filter(|s| !s.is_empty()) {
                assert!(
                    PHONES[..ARPABET_COUNT].contains(&item),
                    "{}: {item}",
                    letter as char
                );
            }
        }
    }

    #[test]
    fn aligns_x_to_a_pair_and_silent_e_to_nothing() {
        let samples: Vec<Sample> = [
            ("box", vec!["B", "AA1", "K", "S"]),
            ("make", vec!["M", "EY1", "K"]),
            ("tax", vec!["T", "AE1", "K", "S"]),
            ("take", vec!["T", "EY1", "K"]),
        ]
        .iter()
        .filter_map(|(w, p)| sample(w, p))
        .collect();
        let alignments = align_all(&samples);
        let k_s = pair_unit(phone_idx("K"), phone_idx("S")) as u16;
        assert_eq!(alignments[0].as_deref(), Some(&[7, 1, k_s][..]));
        assert_eq!(alignments[1].as_deref().map(|a| a[3]), Some(0));
        assert!(sample("w", &["D", "AH1", "B", "AH0", "L", "Y", "UW0"]).is_none());
    }
}
