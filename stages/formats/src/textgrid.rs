//! Praat TextGrid reader: the long and the short text forms, UTF-8 or
//! UTF-16 (with BOM), as Praat, praatio and the Montreal Forced Aligner write
//! them.
//!
//! Both forms are the same sequence of values; the long form only adds
//! labels (`xmin =`, `intervals [3]:`). Like Praat itself, the reader keeps
//! the quoted strings, numbers and `<exists>` flags and skips the rest.

use gesture_core::error::InputError;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TierKind {
    /// `IntervalTier`: labelled spans.
    Interval,
    /// `TextTier`: labelled instants (xmin == xmax).
    Point,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Interval {
    pub xmin: f64,
    pub xmax: f64,
    pub text: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Tier {
    pub name: String,
    pub kind: TierKind,
    pub xmin: f64,
    pub xmax: f64,
    pub items: Vec<Interval>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TextGrid {
    pub xmin: f64,
    pub xmax: f64,
    pub tiers: Vec<Tier>,
}

impl TextGrid {
    /// A tier by name, ignoring case.
    pub fn tier(&self, name: &str) -> Option<&Tier> {
        self.tiers
            .iter()
            .find(|t| t.name.eq_ignore_ascii_case(name))
    }
}

/// Labels that mean "no word here" in the aligners' output.
pub fn is_silence(label: &str) -> bool {
    let l = label.trim();
    l.is_empty()
        || ["sil", "sp", "spn", "<sil>", "<sp>", "#", "<p:>", "<eps>"]
            .iter()
            .any(|s| l.eq_ignore_ascii_case(s))
}

/// Text of a TextGrid file in any of Praat's encodings.
pub fn decode(bytes: &[u8]) -> Result<String, InputError> {
    let utf16 = |be: bool| {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| {
                if be {
                    u16::from_be_bytes([c[0], c[1]])
                } else {
                    u16::from_le_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|_| InputError::new("invalid UTF-16 text"))
    };
    match bytes {
        [0xff, 0xfe, ..] => utf16(false),
        [0xfe, 0xff, ..] => utf16(true),
        _ => {
            let b = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
            String::from_utf8(b.to_vec()).map_err(|e| {
                let line = b[..e.utf8_error().valid_up_to()]
                    .iter()
                    .filter(|&&c| c == b'\n')
                    .count()
                    + 1;
                InputError::at(
                    format!("line {line}"),
                    "not valid UTF-8 (nor UTF-16 with a BOM)",
                )
            })
        }
    }
}

/// A label as a Praat string literal (inner quotes doubled).
fn quoted(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
}

/// The long text form, as Praat and the Montreal Forced Aligner write it.
/// Numbers are printed in their shortest exact form, so `parse(write_long(tg)) == tg`.
pub fn write_long(tg: &TextGrid) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = write!(
        s,
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = {} \nxmax = {} \ntiers? <exists> \nsize = {} \nitem []: \n",
        tg.xmin,
        tg.xmax,
        tg.tiers.len()
    );
    for (i, t) in tg.tiers.iter().enumerate() {
        let (class, items) = match t.kind {
            TierKind::Interval => ("IntervalTier", "intervals"),
            TierKind::Point => ("TextTier", "points"),
        };
        let _ = write!(
            s,
            "    item [{}]:\n        class = \"{class}\" \n        name = {} \n        xmin = {} \n        xmax = {} \n        {items}: size = {} \n",
            i + 1,
            quoted(&t.name),
            t.xmin,
            t.xmax,
            t.items.len()
        );
        for (k, iv) in t.items.iter().enumerate() {
            match t.kind {
                TierKind::Interval => {
                    let _ = write!(
                        s,
                        "        intervals [{}]:\n            xmin = {} \n            xmax = {} \n            text = {} \n",
                        k + 1,
                        iv.xmin,
                        iv.xmax,
                        quoted(&iv.text)
                    );
                }
                TierKind::Point => {
                    let _ = write!(
                        s,
                        "        points [{}]:\n            number = {} \n            mark = {} \n",
                        k + 1,
                        iv.xmin,
                        quoted(&iv.text)
                    );
                }
            }
        }
    }
    s
}

/// The short text form (values only, one per line).
pub fn write_short(tg: &TextGrid) -> String {
    let mut lines = vec![
        "File type = \"ooTextFile\"".to_string(),
        "Object class = \"TextGrid\"".to_string(),
        String::new(),
        tg.xmin.to_string(),
        tg.xmax.to_string(),
        "<exists>".to_string(),
        tg.tiers.len().to_string(),
    ];
    for t in &tg.tiers {
        let class = match t.kind {
            TierKind::Interval => "\"IntervalTier\"",
            TierKind::Point => "\"TextTier\"",
        };
        lines.extend([
            class.to_string(),
            quoted(&t.name),
            t.xmin.to_string(),
            t.xmax.to_string(),
            t.items.len().to_string(),
        ]);
        for iv in &t.items {
            lines.push(iv.xmin.to_string());
            if t.kind == TierKind::Interval {
                lines.push(iv.xmax.to_string());
            }
            lines.push(quoted(&iv.text));
        }
    }
    lines.join("\n") + "\n"
}

/// Parse a TextGrid file.
pub fn parse(bytes: &[u8]) -> Result<TextGrid, InputError> {
    let text = decode(bytes)?;
    let mut t = Tokens::new(&text);
    let file_type = t.string("File type = \"ooTextFile\"")?;
    if file_type != "ooTextFile" {
        return Err(t.error_here(format!(
            "expected \"ooTextFile\", found \"{file_type}\" (binary TextGrids are not supported)"
        )));
    }
    let class = t.string("Object class = \"TextGrid\"")?;
    if class != "TextGrid" {
        return Err(t.error_here(format!("expected \"TextGrid\", found \"{class}\"")));
    }
    let xmin = t.number("xmin")?;
    let xmax = t.number("xmax")?;
    let mut tiers = Vec::new();
    if t.flag("<exists> or <absent>")? {
        let n = t.count("the number of tiers")?;
        for _ in 0..n {
            tiers.push(tier(&mut t)?);
        }
    }
    Ok(TextGrid { xmin, xmax, tiers })
}

fn tier(t: &mut Tokens<'_>) -> Result<Tier, InputError> {
    let class = t.string("a tier class")?;
    let kind = match class.as_str() {
        "IntervalTier" => TierKind::Interval,
        "TextTier" => TierKind::Point,
        other => return Err(t.error_here(format!("unknown tier class \"{other}\""))),
    };
    let name = t.string("a tier name")?;
    let xmin = t.number("tier xmin")?;
    let xmax = t.number("tier xmax")?;
    let n = t.count("the number of intervals or points")?;
    let mut items = Vec::with_capacity(n);
    for _ in 0..n {
        let item = match kind {
            TierKind::Interval => {
                let a = t.number("interval xmin")?;
                let b = t.number("interval xmax")?;
                if b < a {
                    return Err(t.error_here(format!("interval ends ({b}) before it starts ({a})")));
                }
                Interval {
                    xmin: a,
                    xmax: b,
                    text: t.string("interval text")?,
                }
            }
            TierKind::Point => {
                let a = t.number("point time")?;
                Interval {
                    xmin: a,
                    xmax: a,
                    text: t.string("point mark")?,
                }
            }
        };
        items.push(item);
    }
    Ok(Tier {
        name,
        kind,
        xmin,
        xmax,
        items,
    })
}

#[derive(Debug, PartialEq)]
enum Tok {
    Str(String),
    Num(f64),
    Flag(bool),
}

struct Tokens<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            chars: text.chars().peekable(),
            line: 1,
        }
    }

    fn error_here(&self, msg: String) -> InputError {
        InputError::at(format!("line {}", self.line), msg)
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.chars.next();
        if c == Some('\n') {
            self.line += 1;
        }
        c
    }

    fn next_token(&mut self) -> Result<Option<Tok>, InputError> {
        while let Some(&c) = self.chars.peek() {
            match c {
                '"' => {
                    self.bump();
                    let mut s = String::new();
                    loop {
                        match self.bump() {
                            Some('"') if self.chars.peek() == Some(&'"') => {
                                self.bump();
                                s.push('"');
                            }
                            Some('"') => return Ok(Some(Tok::Str(s))),
                            Some(ch) => s.push(ch),
                            None => {
                                return Err(
                                    self.error_here("file ends inside a quoted string".into())
                                );
                            }
                        }
                    }
                }
                '<' => {
                    let mut s = String::new();
                    while let Some(ch) = self.bump() {
                        s.push(ch);
                        if ch == '>' || ch == '\n' {
                            break;
                        }
                    }
                    return match s.as_str() {
                        "<exists>" => Ok(Some(Tok::Flag(true))),
                        "<absent>" => Ok(Some(Tok::Flag(false))),
                        _ => Err(self.error_here(format!("unknown flag '{}'", s.trim()))),
                    };
                }
                '[' => {
                    // Long-form indices such as `item [2]:`.
                    while let Some(ch) = self.bump() {
                        if ch == ']' || ch == '\n' {
                            break;
                        }
                    }
                }
                '!' => {
                    while let Some(ch) = self.bump() {
                        if ch == '\n' {
                            break;
                        }
                    }
                }
                c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                    let mut s = String::new();
                    while let Some(&ch) = self.chars.peek() {
                        if ch.is_whitespace() || ch == '"' {
                            break;
                        }
                        s.push(ch);
                        self.bump();
                    }
                    return s
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .map(|x| Some(Tok::Num(x)))
                        .ok_or_else(|| self.error_here(format!("expected a number, found '{s}'")));
                }
                _ => {
                    self.bump();
                }
            }
        }
        Ok(None)
    }

    fn want(&mut self, what: &str) -> Result<Tok, InputError> {
        self.next_token()?
            .ok_or_else(|| self.error_here(format!("file ends early: expected {what}")))
    }

    fn string(&mut self, what: &str) -> Result<String, InputError> {
        match self.want(what)? {
            Tok::Str(s) => Ok(s),
            other => Err(self.error_here(format!("expected {what}, found {other:?}"))),
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, InputError> {
        match self.want(what)? {
            Tok::Num(x) => Ok(x),
            other => Err(self.error_here(format!("expected {what} (a number), found {other:?}"))),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, InputError> {
        let x = self.number(what)?;
        if x < 0.0 || x.fract() != 0.0 || x > 1e8 {
            return Err(self.error_here(format!("expected {what}, found {x}")));
        }
        Ok(x as usize)
    }

    fn flag(&mut self, what: &str) -> Result<bool, InputError> {
        match self.want(what)? {
            Tok::Flag(b) => Ok(b),
            other => Err(self.error_here(format!("expected {what}, found {other:?}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LONG: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0 \nxmax = 1.5 \ntiers? <exists> \nsize = 2 \nitem []: \n    item [1]:\n        class = \"IntervalTier\" \n        name = \"words\" \n        xmin = 0 \n        xmax = 1.5 \n        intervals: size = 2 \n        intervals [1]:\n            xmin = 0 \n            xmax = 0.5 \n            text = \"\" \n        intervals [2]:\n            xmin = 0.5 \n            xmax = 1.5 \n            text = \"say \"\"hi\"\"\" \n    item [2]:\n        class = \"TextTier\" \n        name = \"marks\" \n        xmin = 0 \n        xmax = 1.5 \n        points: size = 1 \n        points [1]:\n            number = 0.7 \n            mark = \"x\" \n";

    const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1.5\n<exists>\n2\n\"IntervalTier\"\n\"words\"\n0\n1.5\n2\n0\n0.5\n\"\"\n0.5\n1.5\n\"say \"\"hi\"\"\"\n\"TextTier\"\n\"marks\"\n0\n1.5\n1\n0.7\n\"x\"\n";

    #[test]
    fn long_and_short_forms_read_the_same() {
        let a = parse(LONG.as_bytes()).unwrap();
        let b = parse(SHORT.as_bytes()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.tiers.len(), 2);
        let w = a.tier("WORDS").unwrap();
        assert_eq!(w.items[1].text, "say \"hi\"");
        assert_eq!(a.tiers[1].kind, TierKind::Point);
        assert_eq!(a.tiers[1].items[0].xmin, 0.7);
    }

    #[test]
    fn both_written_forms_read_back_identically() {
        let tg = parse(LONG.as_bytes()).unwrap();
        assert_eq!(parse(write_long(&tg).as_bytes()).unwrap(), tg);
        assert_eq!(parse(write_short(&tg).as_bytes()).unwrap(), tg);
        assert!(write_long(&tg).contains("text = \"say \"\"hi\"\"\" "));
    }

    #[test]
    fn utf16_with_bom_is_read() {
        let mut bytes = vec![0xff, 0xfe];
        for u in SHORT.encode_utf16() {
            bytes.extend_from_slice(&u.to_le_bytes());
        }
        assert_eq!(parse(&bytes).unwrap(), parse(SHORT.as_bytes()).unwrap());
    }

    #[test]
    fn malformed_files_name_the_line() {
        let bad = LONG.replace("xmax = 0.5", "xmax = zero");
        let e = parse(bad.as_bytes()).unwrap_err();
        // The bare word is skipped like a label; the next value is then misplaced.
        assert_eq!(e.location.as_deref(), Some("line 18"), "{e}");
        assert!(e.message.contains("expected interval xmax"), "{e}");
        let cut = &SHORT[..SHORT.len() - 10];
        assert!(
            parse(cut.as_bytes())
                .unwrap_err()
                .message
                .contains("file ends")
        );
        assert!(parse(b"").is_err());
    }

    #[test]
    fn silence_labels() {
        for s in ["", " ", "sil", "SP", "spn", "<sil>"] {
            assert!(is_silence(s), "{s:?}");
        }
        assert!(!is_silence("hello"));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1000))]
        #[test]
        fn never_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..300)) {
            let _ = parse(&bytes);
        }

        #[test]
        fn never_panics_on_mutated_files(cut in 0usize..LONG.len(), junk in "[ -~\\n]{0,8}") {
            let s = format!("{}{junk}{}", &LONG[..cut], &LONG[cut..]);
            let _ = parse(s.as_bytes());
            let _ = parse(&s.as_bytes()[..cut]);
        }
    }
}
