//! The phone set: CMUdict's 39 stress-free ARPAbet phones plus `sil` and `sp`.

use super::LexiconError;

/// The paper's 41-symbol phone set: the 39 stress-free CMUdict ARPAbet phones
/// in alphabetical order, then `sil` (silence) and `sp` (short pause).
pub const PHONES: [&str; 41] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH", "sil", "sp",
];

/// Number of ARPAbet phones (the first entries of [`PHONES`], before `sil`, `sp`).
pub const ARPABET_COUNT: usize = 39;

const VOWELS: [&str; 15] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW",
];

/// Index of a stress-free symbol in [`PHONES`] (exact spelling, e.g. `"AH"`,
/// `"sil"`).
pub fn phone_index(phone: &str) -> Option<usize> {
    PHONES.iter().position(|p| *p == phone)
}

/// Whether a stress-free (or stress-marked) ARPAbet symbol is a vowel.
pub fn is_vowel(phone: &str) -> bool {
    let base = phone.trim_end_matches(['0', '1', '2']);
    VOWELS.contains(&base)
}

/// Split an ARPAbet symbol into its stress-free phone and stress digit:
/// `"AH0"` -> `("AH", 0)`, `"T"` -> `("T", -1)`. A vowel written without a
/// digit also gives -1 (no stress mark). Letter case is ignored for the 39
/// ARPAbet phones; `sil` and `sp` are accepted as they are spelt in
/// [`PHONES`]. Unknown symbols, digits other than 0-2 and digits on
/// consonants are errors.
pub fn split_stress(symbol: &str) -> Result<(&'static str, i8), LexiconError> {
    let unknown = || LexiconError::UnknownPhone(symbol.to_string());
    if let Some(i) = phone_index(symbol) {
        return Ok((PHONES[i], -1));
    }
    let (base, stress) = match symbol.as_bytes().last() {
        Some(&d @ b'0'..=b'9') => (&symbol[..symbol.len() - 1], (d - b'0') as i8),
        _ => (symbol, -1),
    };
    let upper = base.to_ascii_uppercase();
    let i = PHONES[..ARPABET_COUNT]
        .iter()
        .position(|p| *p == upper)
        .ok_or_else(unknown)?;
    let phone = PHONES[i];
    if stress >= 0 && (stress > 2 || !is_vowel(phone)) {
        return Err(unknown());
    }
    Ok((phone, stress))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phone_set_is_41_unique_symbols_in_order() {
        let mut sorted = PHONES[..ARPABET_COUNT].to_vec();
        sorted.sort_unstable();
        assert_eq!(sorted, PHONES[..ARPABET_COUNT]);
        let mut all = PHONES.to_vec();
        all.dedup();
        assert_eq!(all.len(), 41);
        assert_eq!(&PHONES[39..], &["sil", "sp"]);
        assert_eq!(phone_index("AA"), Some(0));
        assert_eq!(phone_index("sp"), Some(40));
        assert_eq!(phone_index("AH0"), None);
        assert_eq!(VOWELS.len(), 15);
        assert!(VOWELS.iter().all(|v| phone_index(v).is_some()));
    }

    #[test]
    fn every_cmudict_phone_is_in_the_set() {
        let dict = arpabet::load_cmudict();
        let mut entries = 0;
        for word in dict.keys() {
            let phones = dict.get_polyphone_str(word).unwrap_or_default();
            assert!(!phones.is_empty(), "{word} has no phones");
            for symbol in phones {
                let (phone, stress) =
                    split_stress(symbol).unwrap_or_else(|e| panic!("{word}: {e}"));
                assert!(phone_index(phone).is_some_and(|i| i < ARPABET_COUNT));
                assert_eq!(is_vowel(phone), stress >= 0, "{word}: {symbol}");
            }
            entries += 1;
        }
        assert!(entries > 130_000, "only {entries} CMUdict entries");
    }

    #[test]
    fn split_stress_forms() {
        assert_eq!(split_stress("AH0").unwrap(), ("AH", 0));
        assert_eq!(split_stress("ey1").unwrap(), ("EY", 1));
        assert_eq!(split_stress("IY2").unwrap(), ("IY", 2));
        assert_eq!(split_stress("T").unwrap(), ("T", -1));
        assert_eq!(split_stress("AH").unwrap(), ("AH", -1));
        assert_eq!(split_stress("sil").unwrap(), ("sil", -1));
        for bad in ["", "X", "AH3", "T1", "AX0", "0", "ÄH0", "sp1", "AH00"] {
            assert!(
                matches!(split_stress(bad), Err(LexiconError::UnknownPhone(_))),
                "{bad:?}"
            );
        }
        assert!(is_vowel("ER") && is_vowel("ER0") && !is_vowel("R") && !is_vowel("sil"));
    }
}
