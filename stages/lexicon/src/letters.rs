//! Letter and phone codes shared by the letter-to-phone alignment
//! ([`super::align`]) and the letter-to-sound rules ([`super::g2p`]).

use super::phones::PHONES;

/// Letter codes: 1..=26 for a..z, 27 for the apostrophe, 28 for the word
/// boundary (0 is unused so that a packed context never starts with zeros
/// that could collide).
pub(crate) const APOSTROPHE: u8 = 27;

/// Lower-case, fold accents and keep a..z and the apostrophe as letter codes.
pub(crate) fn fold_letters(word: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(word.len());
    for c in word.chars().flat_map(char::to_lowercase) {
        let folded: &str = match c {
            'a'..='z' => {
                out.push(c as u8 - b'a' + 1);
                continue;
            }
            '\'' | '\u{2019}' | '\u{2018}' | '\u{02bc}' => {
                out.push(APOSTROPHE);
                continue;
            }
            'à' | 'á' | 'â' | 'ã' | 'ä' | 'å' | 'ā' | 'ă' | 'ą' => "a",
            'ç' | 'ć' | 'č' => "c",
            'ď' | 'đ' => "d",
            'è' | 'é' | 'ê' | 'ë' | 'ē' | 'ė' | 'ę' | 'ě' => "e",
            'ğ' => "g",
            'ì' | 'í' | 'î' | 'ï' | 'ī' | 'į' | 'ı' => "i",
            'ł' | 'ľ' | 'ĺ' => "l",
            'ñ' | 'ń' | 'ň' => "n",
            'ò' | 'ó' | 'ô' | 'õ' | 'ö' | 'ø' | 'ō' | 'ő' => "o",
            'ř' => "r",
            'ś' | 'š' | 'ş' => "s",
            'ť' | 'ţ' => "t",
            'ù' | 'ú' | 'û' | 'ü' | 'ū' | 'ů' | 'ű' => "u",
            'ý' | 'ÿ' => "y",
            'ź' | 'ż' | 'ž' => "z",
            'ß' => "ss",
            'æ' => "ae",
            'œ' => "oe",
            'þ' => "th",
            'ð' => "dh",
            _ => continue,
        };
        out.extend(folded.bytes().map(|b| b - b'a' + 1));
    }
    out
}

/// Phone code: 1 + 4 * phone index + (stress + 1).
pub(crate) fn encode_phone(phone: u8, stress: i8) -> u16 {
    1 + 4 * u16::from(phone) + (stress + 1) as u16
}

pub(crate) fn decode_phone(code: u8) -> (&'static str, i8) {
    let v = code - 1;
    (PHONES[usize::from(v / 4)], (v % 4) as i8 - 1)
}
