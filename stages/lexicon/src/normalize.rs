//! Transcript token -> lexicon words (see the [module docs](super) for the
//! rule).

/// Normalise one transcript token as written into zero or more lexicon
/// words; `in_dict` says whether a word has a dictionary pronunciation (it
/// decides hyphenated compounds and forms such as `'cause`, `mr.`, `3-d`).
pub fn normalise(token: &str, in_dict: &dyn Fn(&str) -> bool) -> Vec<String> {
    let folded = fold(token);
    let mut out = Vec::new();
    normalise_into(&folded, in_dict, &mut out);
    out
}

/// Lower case, one apostrophe, no combining marks.
fn fold(token: &str) -> String {
    token
        .chars()
        .flat_map(char::to_lowercase)
        .filter(|c| !is_combining(*c))
        .map(|c| match c {
            '\u{2019}' | '\u{2018}' | '\u{02bc}' | '\u{2032}' | '`' | '\u{00b4}' => '\'',
            c => c,
        })
        .collect()
}

fn is_combining(c: char) -> bool {
    matches!(c, '\u{0300}'..='\u{036f}' | '\u{1ab0}'..='\u{1aff}' | '\u{1dc0}'..='\u{1dff}'
        | '\u{20d0}'..='\u{20ff}' | '\u{fe20}'..='\u{fe2f}')
}

/// Characters spoken as a word of their own.
fn symbol_word(c: char) -> Option<&'static str> {
    Some(match c {
        '&' => "and",
        '@' => "at",
        '+' => "plus",
        '%' => "percent",
        '$' => "dollars",
        '£' => "pounds",
        '€' => "euros",
        _ => return None,
    })
}

fn is_currency(c: char) -> bool {
    matches!(c, '$' | '£' | '€')
}

/// Characters that stay inside a piece; every other non-alphanumeric
/// character separates pieces (hyphens, slashes, dashes, colons ...), and
/// the symbols of [`symbol_word`] other than currencies are pieces of their
/// own.
fn stays_in_piece(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '\'' | '.' | ',' | '#') || is_currency(c)
}

fn normalise_into(s: &str, in_dict: &dyn Fn(&str) -> bool, out: &mut Vec<String>) {
    let t = trim(s, in_dict);
    if t.is_empty() {
        return;
    }
    let mut chars = t.chars();
    if let (Some(c), None) = (chars.next(), chars.next())
        && let Some(w) = symbol_word(c)
    {
        out.push(w.to_string());
        return;
    }
    if let Some(letters) = abbreviation(t) {
        let dotted = format!("{}.", t.trim_end_matches('.'));
        if in_dict(&dotted) {
            out.push(dotted);
        } else {
            for c in letters {
                let name = format!("{c}.");
                out.push(if in_dict(&name) { name } else { c.to_string() });
            }
        }
        return;
    }
    if in_dict(t) {
        out.push(t.to_string());
        return;
    }
    if t.chars().all(stays_in_piece) {
        normalise_piece(t, in_dict, out);
        return;
    }
    // Hyphenated (or slashed, dashed ...) and not in the dictionary: split.
    let mut piece = String::new();
    for c in t.chars() {
        if stays_in_piece(c) {
            piece.push(c);
            continue;
        }
        if !piece.is_empty() {
            normalise_into(&piece, in_dict, out);
            piece.clear();
        }
        if let Some(w) = symbol_word(c) {
            out.push(w.to_string());
        }
    }
    if !piece.is_empty() {
        normalise_into(&piece, in_dict, out);
    }
}

/// Single letters separated by periods ("u.s", "e.g."): the letters.
fn abbreviation(t: &str) -> Option<Vec<char>> {
    let parts: Vec<&str> = t.trim_end_matches('.').split('.').collect();
    let letters: Vec<char> = parts
        .iter()
        .filter_map(|p| {
            let mut chars = p.chars();
            match (chars.next(), chars.next()) {
                (Some(c), None) if c.is_alphabetic() => Some(c),
                _ => None,
            }
        })
        .collect();
    (parts.len() >= 2 && letters.len() == parts.len()).then_some(letters)
}

/// Strip leading and trailing punctuation. Kept at the start: currency
/// signs, `#` before a digit, `.` before a digit (".5"); at the end: `%`.
/// Apostrophes (and a final `.`) at the edges are kept only where that form
/// is in the dictionary ("'cause", "goin'", "mr.").
fn trim<'a>(s: &'a str, in_dict: &dyn Fn(&str) -> bool) -> &'a str {
    let chars: Vec<(usize, char)> = s.char_indices().collect();
    let next_is_digit = |k: usize| chars.get(k + 1).is_some_and(|(_, c)| c.is_ascii_digit());
    let keep_start = |k: usize, c: char| {
        c.is_alphanumeric()
            || is_currency(c)
            || symbol_word(c).is_some()
            || (matches!(c, '#' | '.') && next_is_digit(k))
    };
    let keep_end = |c: char| c.is_alphanumeric() || c == '%' || symbol_word(c).is_some();
    let Some(first) = chars.iter().position(|&(k, c)| keep_start(k, c)) else {
        return "";
    };
    let last = chars
        .iter()
        .rposition(|&(_, c)| keep_end(c))
        .filter(|&l| l >= first)
        .unwrap_or(first);
    let byte = |k: usize| chars.get(k).map_or(s.len(), |&(b, _)| b);
    let (mut start, mut end) = (byte(first), byte(last + 1));
    if first > 0 && chars[first - 1].1 == '\'' && in_dict(&s[byte(first - 1)..end]) {
        start = byte(first - 1);
    }
    if let Some(&(b, c)) = chars.get(last + 1)
        && (c == '\'' || c == '.')
        && !in_dict(&s[start..end])
        && in_dict(&s[start..b + 1])
    {
        end = b + 1;
    }
    &s[start..end]
}

/// A piece without separators: a number form, a dotted abbreviation, or a
/// word.
fn normalise_piece(p: &str, in_dict: &dyn Fn(&str) -> bool, out: &mut Vec<String>) {
    if in_dict(p) {
        out.push(p.to_string());
        return;
    }
    if p.chars().any(|c| c.is_ascii_digit()) {
        if let Some(words) = number_form(p) {
            out.extend(words);
            return;
        }
        // Mixed letters and digits ("mp3", "4x4"): runs of each.
        let mut run = String::new();
        let mut digits = false;
        for c in p.chars() {
            if !run.is_empty() && c.is_ascii_digit() != digits {
                normalise_into(&run, in_dict, out);
                run.clear();
            }
            digits = c.is_ascii_digit();
            run.push(c);
        }
        if !run.is_empty() && run != p {
            normalise_into(&run, in_dict, out);
        } else if !run.is_empty() {
            // A single run with digits that is no number form ("1,2"):
            // read the digit groups.
            for group in run.split(|c: char| !c.is_ascii_digit()) {
                if !group.is_empty() {
                    out.extend(number_form(group).unwrap_or_default());
                }
            }
        }
        return;
    }
    if p.contains(['.', ',', '#']) || p.chars().any(is_currency) {
        // Words run together with periods or commas ("end.the").
        for part in p.split(|c: char| matches!(c, '.' | ',' | '#') || is_currency(c)) {
            normalise_into(part, in_dict, out);
        }
        return;
    }
    out.push(p.to_string());
}

const ONES: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];
const TENS: [&str; 10] = [
    "", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
];
const SCALES: [&str; 7] = [
    "",
    "thousand",
    "million",
    "billion",
    "trillion",
    "quadrillion",
    "quintillion",
];

/// Spelt-out words of a number-like piece, or `None` if it is none of the
/// forms: currency `$5`, `$5.50`, `5€`, `$2m`; `#3`; ordinal `21st`;
/// plural `1990s`, `80's`; integer `42`, `1,000`, year `1990`; decimal
/// `3.5`, `.5`.
fn number_form(p: &str) -> Option<Vec<String>> {
    if let Some(c) = p.chars().next().filter(|&c| is_currency(c)) {
        return money(&p[c.len_utf8()..], c);
    }
    if let Some(c) = p.chars().next_back().filter(|&c| is_currency(c)) {
        return money(&p[..p.len() - c.len_utf8()], c);
    }
    if let Some(rest) = p.strip_prefix('#') {
        let mut words = vec!["number".to_string()];
        words.extend(number_form(rest)?);
        return Some(words);
    }
    for suffix in ["st", "nd", "rd", "th"] {
        if let Some(n) = p.strip_suffix(suffix) {
            let mut words = integer_words(n, false)?;
            let last = words.pop()?;
            words.push(ordinal(&last));
            return Some(words);
        }
    }
    if let Some(n) = p.strip_suffix("'s").or_else(|| p.strip_suffix('s')) {
        let mut words = integer_words(n.strip_prefix('\'').unwrap_or(n), true)?;
        let last = words.pop()?;
        words.push(plural(&last));
        return Some(words);
    }
    decimal_words(p, true)
}

/// `5`, `5.50`, `2m` with a currency sign.
fn money(amount: &str, sign: char) -> Option<Vec<String>> {
    let (one, many, cent, cents) = match sign {
        '£' => ("pound", "pounds", "penny", "pence"),
        '€' => ("euro", "euros", "cent", "cents"),
        _ => ("dollar", "dollars", "cent", "cents"),
    };
    for (suffix, scale) in [
        ("bn", "billion"),
        ("b", "billion"),
        ("m", "million"),
        ("k", "thousand"),
    ] {
        if let Some(n) = amount.strip_suffix(suffix) {
            let mut words = decimal_words(n, false)?;
            words.push(scale.to_string());
            words.push(many.to_string());
            return Some(words);
        }
    }
    if let Some((units, frac)) = amount.split_once('.')
        && frac.len() == 2
        && frac.bytes().all(|b| b.is_ascii_digit())
    {
        let mut words = integer_words(units, false)?;
        words.push(if units == "1" { one } else { many }.to_string());
        let c: u64 = frac.parse().ok()?;
        if c > 0 {
            words.push("and".to_string());
            words.extend(cardinal(c));
            words.push(if c == 1 { cent } else { cents }.to_string());
        }
        return Some(words);
    }
    let mut words = decimal_words(amount, false)?;
    words.push(if amount == "1" { one } else { many }.to_string());
    Some(words)
}

/// `42`, `1,000`, `1990` (a year where `years`), `3.5`, `.5`.
fn decimal_words(p: &str, years: bool) -> Option<Vec<String>> {
    let (int, frac) = match p.split_once('.') {
        Some((i, f)) => (i, Some(f)),
        None => (p, None),
    };
    let mut words = match (int.is_empty(), frac) {
        (true, Some(_)) => Vec::new(),
        _ => integer_words(int, years && frac.is_none())?,
    };
    if let Some(f) = frac {
        if f.is_empty() || !f.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        words.push("point".to_string());
        words.extend(f.bytes().map(|b| ONES[usize::from(b - b'0')].to_string()));
    }
    Some(words)
}

/// Digits with optional thousands commas; `years` reads 1100-1999 and
/// 2010-2099 (written without commas) as pairs. Leading zeros and strings
/// too long for the scale words are read digit by digit.
fn integer_words(s: &str, years: bool) -> Option<Vec<String>> {
    let groups: Vec<&str> = s.split(',').collect();
    let valid = groups.iter().enumerate().all(|(k, g)| {
        !g.is_empty()
            && g.bytes().all(|b| b.is_ascii_digit())
            && (groups.len() == 1 || if k == 0 { g.len() <= 3 } else { g.len() == 3 })
    });
    if !valid {
        return None;
    }
    let digits: String = groups.concat();
    let digit_by_digit = || {
        digits
            .bytes()
            .map(|b| ONES[usize::from(b - b'0')].to_string())
            .collect::<Vec<_>>()
    };
    if (digits.len() > 1 && digits.starts_with('0')) || digits.len() > 18 {
        return Some(digit_by_digit());
    }
    let n: u64 = digits.parse().ok()?;
    if years && groups.len() == 1 && ((1100..=1999).contains(&n) || (2010..=2099).contains(&n)) {
        let (hi, lo) = (n / 100, n % 100);
        let mut words = cardinal(hi);
        match lo {
            0 => words.push("hundred".to_string()),
            1..=9 => {
                words.push("oh".to_string());
                words.push(ONES[lo as usize].to_string());
            }
            _ => words.extend(cardinal(lo)),
        }
        return Some(words);
    }
    Some(cardinal(n))
}

/// English cardinal words (no "and"): 105 -> one hundred five.
fn cardinal(n: u64) -> Vec<String> {
    if n == 0 {
        return vec![ONES[0].to_string()];
    }
    let mut groups = Vec::new();
    let mut rest = n;
    while rest > 0 {
        groups.push(rest % 1000);
        rest /= 1000;
    }
    let mut words = Vec::new();
    for (scale, &g) in groups.iter().enumerate().rev() {
        if g == 0 {
            continue;
        }
        let (h, t) = (g / 100, g % 100);
        if h > 0 {
            words.push(ONES[h as usize].to_string());
            words.push("hundred".to_string());
        }
        if t >= 20 {
            words.push(TENS[(t / 10) as usize].to_string());
            if t % 10 > 0 {
                words.push(ONES[(t % 10) as usize].to_string());
            }
        } else if t > 0 {
            words.push(ONES[t as usize].to_string());
        }
        if scale > 0 {
            words.push(SCALES[scale].to_string());
        }
    }
    words
}

fn ordinal(word: &str) -> String {
    match word {
        "one" => "first".to_string(),
        "two" => "second".to_string(),
        "three" => "third".to_string(),
        "five" => "fifth".to_string(),
        "eight" => "eighth".to_string(),
        "nine" => "ninth".to_string(),
        "twelve" => "twelfth".to_string(),
        w => match w.strip_suffix('y') {
            Some(stem) => format!("{stem}ieth"),
            None => format!("{w}th"),
        },
    }
}

fn plural(word: &str) -> String {
    match word.strip_suffix('y') {
        Some(stem) => format!("{stem}ies"),
        None if word.ends_with('x') => format!("{word}es"),
        None => format!("{word}s"),
    }
}

#[cfg(test)]
mod tests;
