//! Syllables of a pronunciation by the maximal onset principle: every vowel
//! is a nucleus, and the consonants between two nuclei go to the second
//! syllable's onset as far as English allows (the longest legal onset), the
//! rest to the first one's coda. Owns the table of legal onsets and the
//! split; stress comes with the phones (the lexicon's, via the alignment).

use std::ops::Range;

use gesture_lexicon::is_vowel;

/// Consonant clusters English allows at the start of a syllable (stress-free
/// ARPAbet), besides every single consonant but NG. From the phonotactics of
/// General American onsets: stop or fricative + liquid or glide, S + stop,
/// nasal, liquid or glide, and S + voiceless stop + liquid or glide. No
/// N + Y: American English has none ("opinion" is o.pin.ion).
const CLUSTERS: &[&[&str]] = &[
    &["P", "R"],
    &["P", "L"],
    &["P", "Y"],
    &["B", "R"],
    &["B", "L"],
    &["B", "Y"],
    &["T", "R"],
    &["T", "W"],
    &["D", "R"],
    &["D", "W"],
    &["K", "R"],
    &["K", "L"],
    &["K", "W"],
    &["K", "Y"],
    &["G", "R"],
    &["G", "L"],
    &["G", "W"],
    &["F", "R"],
    &["F", "L"],
    &["F", "Y"],
    &["V", "Y"],
    &["TH", "R"],
    &["TH", "W"],
    &["SH", "R"],
    &["HH", "Y"],
    &["HH", "W"],
    &["M", "Y"],
    &["S", "P"],
    &["S", "T"],
    &["S", "K"],
    &["S", "M"],
    &["S", "N"],
    &["S", "L"],
    &["S", "W"],
    &["S", "F"],
    &["S", "P", "R"],
    &["S", "P", "L"],
    &["S", "P", "Y"],
    &["S", "T", "R"],
    &["S", "K", "R"],
    &["S", "K", "L"],
    &["S", "K", "W"],
    &["S", "K", "Y"],
];

/// Whether `phones` (consonants) may begin an English syllable; the empty onset may.
pub fn legal_onset(phones: &[&str]) -> bool {
    match phones {
        [] => true,
        [one] => *one != "NG",
        many => CLUSTERS.contains(&many),
    }
}

/// The syllables of one word's stress-free phones, as ranges of phone
/// indices that tile `0..phones.len()`. A word without a vowel ("hmm",
/// "sh") is one syllable; an empty word has none.
pub fn syllabify(phones: &[&str]) -> Vec<Range<usize>> {
    let nuclei: Vec<usize> = (0..phones.len()).filter(|&i| is_vowel(phones[i])).collect();
    if nuclei.is_empty() {
        // One syllable of every phone (or none for an empty word).
        return std::iter::once(0..phones.len())
            .filter(|r| !r.is_empty())
            .collect();
    }
    let mut starts = vec![0];
    for pair in nuclei.windows(2) {
        let cluster = &phones[pair[0] + 1..pair[1]];
        let k = (0..=cluster.len())
            .find(|&k| legal_onset(&cluster[k..]))
            .unwrap_or(cluster.len());
        starts.push(pair[0] + 1 + k);
    }
    let mut out: Vec<Range<usize>> = starts.windows(2).map(|w| w[0]..w[1]).collect();
    out.push(starts[starts.len() - 1]..phones.len());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_lexicon::Lexicon;

    /// `word`'s first dictionary pronunciation, syllables joined by " . ".
    fn split(lex: &Lexicon, word: &str) -> String {
        let e = lex.lookup(word);
        let phones = &e.prons[0].phones;
        syllabify(phones)
            .into_iter()
            .map(|r| phones[r].join(" "))
            .collect::<Vec<_>>()
            .join(" . ")
    }

    #[test]
    fn words_split_where_the_maximal_onset_principle_puts_their_boundaries() {
        let lex = Lexicon::new(None).unwrap();
        // (word, syllables of CMUdict's first pronunciation)
        let cases = [
            (
                "extraordinary",
                "EH K . S T R AH . AO R . D AH . N EH . R IY",
            ),
            ("strengths", "S T R EH NG K TH S"),
            ("sir", "S ER"),
            ("every", "EH . V ER . IY"),
            ("rhythm", "R IH . DH AH M"),
            ("naturally", "N AE . CH ER . AH . L IY"),
            ("a", "AH"),
            ("cat", "K AE T"),
            ("table", "T EY . B AH L"),
            ("water", "W AO . T ER"),
            ("window", "W IH N . D OW"),
            ("apple", "AE . P AH L"),
            ("banana", "B AH . N AE . N AH"),
            ("computer", "K AH M . P Y UW . T ER"),
            ("instrument", "IH N . S T R AH . M AH N T"),
            ("explain", "IH K . S P L EY N"),
            ("children", "CH IH L . D R AH N"),
            ("congress", "K AA NG . G R AH S"),
            ("singer", "S IH NG . ER"),
            ("abstract", "AE B . S T R AE K T"),
            ("athlete", "AE TH . L IY T"),
            ("monster", "M AA N . S T ER"),
            ("pumpkin", "P AH M P . K IH N"),
            ("language", "L AE NG . G W AH JH"),
            ("happy", "HH AE . P IY"),
            ("hello", "HH AH . L OW"),
            ("opinion", "AH . P IH N . Y AH N"),
            ("gesture", "JH EH S . CH ER"),
            ("beautiful", "B Y UW . T AH . F AH L"),
            ("university", "Y UW . N AH . V ER . S AH . T IY"),
            ("squirrel", "S K W ER . AH L"),
            ("splendid", "S P L EH N . D IH D"),
            ("twelfths", "T W EH L F TH S"),
            ("idea", "AY . D IY . AH"),
            ("actually", "AE K . CH UW . AH . L IY"),
        ];
        let mut wrong = Vec::new();
        for (w, want) in cases {
            let got = split(&lex, w);
            if got != want {
                wrong.push(format!("{w}: got {got:?}, want {want:?}"));
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }

    #[test]
    fn syllables_tile_the_word_and_count_its_vowels() {
        assert_eq!(syllabify(&[]), Vec::<Range<usize>>::new());
        let hmm = syllabify(&["HH", "M"]);
        assert!(hmm.len() == 1 && hmm[0] == (0..2));
        assert_eq!(syllabify(&["AH", "AH"]), vec![0..1, 1..2]);
        // "ng" never begins a syllable; an illegal cluster splits.
        assert_eq!(syllabify(&["S", "IH", "NG", "ER"]), vec![0..3, 3..4]);
        assert_eq!(syllabify(&["AE", "T", "L", "AE"]), vec![0..2, 2..4]);
        assert!(legal_onset(&["S", "T", "R"]) && !legal_onset(&["T", "L"]));
    }
}
