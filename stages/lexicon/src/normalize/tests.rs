use super::*;

fn dict(w: &str) -> bool {
    matches!(
        w,
        "twenty-one" | "'cause" | "mr." | "3-d" | "o'clock" | "u" | "s." | "hello" | "p.m."
    )
}

fn n(token: &str) -> Vec<String> {
    normalise(token, &dict)
}

fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(str::to_string).collect()
}

#[test]
fn punctuation_and_case() {
    assert_eq!(n("Hello,"), words("hello"));
    assert_eq!(n("(World)!"), words("world"));
    assert_eq!(n("\"Quoted.\""), words("quoted"));
    assert_eq!(n("um..."), words("um"));
    assert_eq!(n("ÉCOLE"), words("école"));
    assert_eq!(n("ÅNGSTRÖM;"), words("ångström"));
    for empty in [
        "", "  ", ",", "...", "--", "—", "'", "\"'\"", "?!", "()", "#",
    ] {
        assert!(n(empty).is_empty(), "{empty:?} gave {:?}", n(empty));
    }
}

#[test]
fn apostrophes() {
    assert_eq!(n("it's"), words("it's"));
    assert_eq!(n("It’s"), words("it's"));
    assert_eq!(n("don't,"), words("don't"));
    assert_eq!(n("'cause"), words("'cause"));
    assert_eq!(n("'hello'"), words("hello"));
    assert_eq!(n("students'"), words("students"));
    assert_eq!(n("O’CLOCK"), words("o'clock"));
}

#[test]
fn hyphens_and_separators() {
    assert_eq!(n("twenty-one"), words("twenty-one"));
    assert_eq!(n("Twenty-Two"), words("twenty two"));
    assert_eq!(n("human-like"), words("human like"));
    assert_eq!(n("3-D"), words("3-d"));
    assert_eq!(n("and/or"), words("and or"));
    assert_eq!(n("well—maybe"), words("well maybe"));
    assert_eq!(n("covid-19"), words("covid nineteen"));
    assert_eq!(n("at&t"), words("at and t"));
}

#[test]
fn abbreviations() {
    assert_eq!(n("U.S."), words("u s."));
    assert_eq!(n("u.s"), words("u s."));
    assert_eq!(n("P.M."), words("p.m."));
    assert_eq!(n("p.m"), words("p.m."));
    assert_eq!(n("Mr."), words("mr."));
    assert_eq!(n("no."), words("no"));
    assert_eq!(n("e.g.,"), words("e g"));
}

#[test]
fn symbols() {
    assert_eq!(n("&"), words("and"));
    assert_eq!(n("50%"), words("fifty percent"));
    assert_eq!(n("%"), words("percent"));
    assert_eq!(n("$5"), words("five dollars"));
    assert_eq!(n("$1"), words("one dollar"));
    assert_eq!(n("$5.50"), words("five dollars and fifty cents"));
    assert_eq!(n("$1.01"), words("one dollar and one cent"));
    assert_eq!(n("$2m"), words("two million dollars"));
    assert_eq!(n("£3"), words("three pounds"));
    assert_eq!(n("20€"), words("twenty euros"));
    assert_eq!(n("#1"), words("number one"));
    assert_eq!(n("$"), words("dollars"));
}

#[test]
fn cardinals_and_decimals() {
    assert_eq!(n("0"), words("zero"));
    assert_eq!(n("7"), words("seven"));
    assert_eq!(n("13"), words("thirteen"));
    assert_eq!(n("42"), words("forty two"));
    assert_eq!(n("40,"), words("forty"));
    assert_eq!(n("100"), words("one hundred"));
    assert_eq!(n("105"), words("one hundred five"));
    assert_eq!(n("999"), words("nine hundred ninety nine"));
    assert_eq!(n("1,000"), words("one thousand"));
    assert_eq!(n("1000"), words("one thousand"));
    assert_eq!(
        n("1,234,567"),
        words("one million two hundred thirty four thousand five hundred sixty seven")
    );
    assert_eq!(n("3000"), words("three thousand"));
    assert_eq!(n("3.5"), words("three point five"));
    assert_eq!(n("3.14."), words("three point one four"));
    assert_eq!(n(".5"), words("point five"));
    assert_eq!(n("007"), words("zero zero seven"));
    assert_eq!(n("1,2"), words("one two"));
    assert_eq!(n("10:30"), words("ten thirty"));
    assert_eq!(n("mp3"), words("mp three"));
    assert_eq!(
        n("18446744073709551615"),
        words(
            "one eight four four six seven four four zero seven three seven zero nine five five one six one five"
        )
    );
    assert_eq!(n("999999999999999999").len(), 29);
}

#[test]
fn ordinals_and_years() {
    assert_eq!(n("1st"), words("first"));
    assert_eq!(n("2nd"), words("second"));
    assert_eq!(n("3rd"), words("third"));
    assert_eq!(n("4th"), words("fourth"));
    assert_eq!(n("12th"), words("twelfth"));
    assert_eq!(n("20th"), words("twentieth"));
    assert_eq!(n("21st"), words("twenty first"));
    assert_eq!(n("100th"), words("one hundredth"));
    assert_eq!(n("1990"), words("nineteen ninety"));
    assert_eq!(n("1905"), words("nineteen oh five"));
    assert_eq!(n("1900"), words("nineteen hundred"));
    assert_eq!(n("1100"), words("eleven hundred"));
    assert_eq!(n("2005"), words("two thousand five"));
    assert_eq!(n("2000"), words("two thousand"));
    assert_eq!(n("2010"), words("twenty ten"));
    assert_eq!(n("2024"), words("twenty twenty four"));
    assert_eq!(n("1990s"), words("nineteen nineties"));
    assert_eq!(n("1990's"), words("nineteen nineties"));
    assert_eq!(n("1900s"), words("nineteen hundreds"));
    assert_eq!(n("’80s"), words("eighties"));
    assert_eq!(n("2000s"), words("two thousands"));
    assert_eq!(n("6s"), words("sixes"));
}

proptest::proptest! {
    #[test]
    fn never_panics_and_gives_clean_words(token in "\\PC{0,12}") {
        for w in normalise(&token, &dict) {
            proptest::prop_assert!(!w.is_empty());
            proptest::prop_assert!(w.chars().any(char::is_alphanumeric), "{w:?}");
            proptest::prop_assert!(!w.chars().any(char::is_whitespace), "{w:?}");
            proptest::prop_assert_eq!(w.to_lowercase(), w.clone());
        }
    }

    #[test]
    fn ascii_number_like_tokens(token in "[-$#.,'%&0-9a-z]{0,10}") {
        for w in normalise(&token, &dict) {
            proptest::prop_assert!(w.chars().any(char::is_alphanumeric), "{w:?}");
        }
    }
}
