//! Tests of the lexicon as a whole: G2P accuracy on held-out CMUdict words,
//! out-of-dictionary words, sources, the user lexicon and the demo corpus.

use std::time::Instant;

use super::cmudict::is_plain_word;
use super::*;

/// A stable hash for the held-out split (FNV-1a).
fn fnv1a(s: &str) -> u64 {
    gesture_core::rng::seed_of(s, 0)
}

fn symbols(p: &Pronunciation) -> Vec<String> {
    p.phones
        .iter()
        .zip(&p.stress)
        .map(|(ph, &s)| {
            if s >= 0 {
                format!("{ph}{s}")
            } else {
                ph.to_string()
            }
        })
        .collect()
}

fn is_held_out(word: &str) -> bool {
    fnv1a(word).is_multiple_of(10)
}

#[test]
fn held_out_phone_error_rate() {
    let mut train: Vec<(&str, Vec<&str>)> = Vec::new();
    let mut test: Vec<(u64, &str, Vec<&str>)> = Vec::new();
    for (word, phones) in training_pairs() {
        if is_held_out(word) {
            test.push((fnv1a(word), word, phones));
        } else {
            train.push((word, phones));
        }
    }
    assert!(train.len() > 100_000, "{} training words", train.len());
    let given = train.len();
    test.sort_unstable();
    test.truncate(3000);
    let start = Instant::now();
    let model = G2p::train(train);
    let trained = start.elapsed();
    let start = Instant::now();
    let predicted: Vec<Vec<String>> = test
        .iter()
        .map(|(_, w, _)| symbols(&model.predict(w)))
        .collect();
    let predicting = start.elapsed();
    let pairs: Vec<(Vec<&str>, Vec<&str>)> = predicted
        .iter()
        .zip(&test)
        .map(|(p, (_, _, r))| (p.iter().map(String::as_str).collect(), r.clone()))
        .collect();
    let per = phone_error_rate(&pairs);
    let per_stress = phone_error_rate_with_stress(&pairs);
    let words_right = pairs
        .iter()
        .filter(|(p, r)| phone_error_rate(&[(p.clone(), r.clone())]) == 0.0)
        .count();
    println!(
        "G2P held out: {} words, PER {:.1}% stress-free, {:.1}% with stress, \
         {:.1}% words right (stress-free); trained on {} words ({} aligned) in {:.2?}, \
         predicted in {:.2?}; {model:?}",
        pairs.len(),
        100.0 * per,
        100.0 * per_stress,
        100.0 * words_right as f64 / pairs.len() as f64,
        given,
        model.trained_words(),
        trained,
        predicting,
    );
    // Measured 8.9% stress-free (12.7% with stress).
    assert!(per <= 0.12, "stress-free PER {per}");
    assert!(
        per_stress >= per && per_stress <= 0.15,
        "PER with stress {per_stress}"
    );
}

#[test]
fn error_rate_counts_edits_over_reference_length() {
    let pairs = vec![
        (vec!["K", "AE1", "T"], vec!["K", "AE0", "T"]),
        (vec!["D", "AO1"], vec!["D", "AO1", "G"]),
    ];
    assert_eq!(phone_error_rate(&pairs), 1.0 / 6.0);
    assert_eq!(phone_error_rate_with_stress(&pairs), 2.0 / 6.0);
    assert_eq!(phone_error_rate(&[]), 0.0);
    assert_eq!(phone_error_rate(&[(vec!["A"], vec![])]), 0.0);
}

#[test]
fn training_is_deterministic_and_order_free() {
    let pairs: Vec<(&str, Vec<&str>)> = training_pairs()
        .filter(|(w, _)| fnv1a(w) % 20 == 1)
        .collect();
    let mut sorted = pairs.clone();
    sorted.sort();
    let mut reversed = sorted.clone();
    reversed.reverse();
    let a = G2p::train(sorted);
    let b = G2p::train(reversed);
    for (w, _) in pairs.iter().take(500).chain(&[("zoomcall", vec![])]) {
        assert_eq!(a.predict(w), b.predict(w), "{w}");
    }
}

#[test]
fn pruning_keeps_predictions() {
    let pairs: Vec<(&str, Vec<&str>)> = training_pairs()
        .filter(|(w, _)| fnv1a(w) % 10 == 3)
        .collect();
    let full = G2p::train_unpruned(pairs.clone());
    let pruned = G2p::train(pairs);
    println!("{full:?} -> {pruned:?}");
    let mut checked = 0;
    for (w, _) in training_pairs().filter(|(w, _)| fnv1a(w) % 50 == 7) {
        assert_eq!(full.predict(w), pruned.predict(w), "{w}");
        checked += 1;
    }
    assert!(checked > 2000);
}

#[test]
fn out_of_dictionary_words_sound_plausible() {
    let lexicon = Lexicon::new(None).unwrap();
    let start = Instant::now();
    let model = cmudict_g2p();
    println!(
        "CMUdict G2P ready after {:.2?} (trained here or by another test): {model:?}",
        start.elapsed()
    );
    for word in [
        "gesticulator",
        "nectec",
        "bilstm",
        "autoencoder",
        "zoomcall",
        "savitzky",
    ] {
        assert!(!lexicon.contains(word), "{word} is in CMUdict");
        let p = model.predict(word);
        println!("{word}: {}", symbols(&p).join(" "));
        assert!(p.phones.len() >= 4, "{word}: {p:?}");
        assert!(p.phones.iter().any(|ph| is_vowel(ph)), "{word}: {p:?}");
        assert_eq!(
            p.stress.iter().filter(|&&s| s == 1).count(),
            1,
            "{word}: {p:?}"
        );
        assert_eq!(lexicon.lookup(word).source, Source::G2p);
        assert_eq!(lexicon.lookup(word).prons, vec![p]);
    }
    let p = model.predict("nectec");
    assert_eq!(p.phones[0], "N");
    assert_eq!(&p.phones[..4], &["N", "EH", "K", "T"]);
    assert_eq!(model.predict("zoomcall").phones[..3], ["Z", "UW", "M"]);
    assert_eq!(model.predict("bilstm").phones[..3], ["B", "IH", "L"]);
}

#[test]
fn g2p_never_panics_and_is_never_empty_for_letters() {
    let model = cmudict_g2p();
    for word in [
        "",
        "'",
        "-",
        "日本",
        "٣",
        "x",
        "b",
        "zzz",
        "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
        "ÉCOLE",
        "straße",
        "n't",
        "q'q",
        "🙂",
    ] {
        let p = model.predict(word);
        assert_eq!(p.phones.len(), p.stress.len());
        let has_letter = word.chars().any(char::is_alphanumeric);
        assert_eq!(!p.phones.is_empty(), has_letter, "{word:?}: {p:?}");
        if has_letter {
            assert!(p.phones.iter().any(|ph| is_vowel(ph)), "{word:?}: {p:?}");
        }
        for (ph, &s) in p.phones.iter().zip(&p.stress) {
            assert!(phone_index(ph).is_some_and(|i| i < ARPABET_COUNT));
            assert_eq!(is_vowel(ph), s >= 0, "{word:?}: {p:?}");
        }
    }
    assert_eq!(model.predict("ÉCOLE"), model.predict("ecole"));
}

proptest::proptest! {
    #[test]
    fn g2p_any_unicode(word in "\\PC{0,16}") {
        let p = cmudict_g2p().predict(&word);
        proptest::prop_assert_eq!(p.phones.len(), p.stress.len());
        if word.chars().any(char::is_alphanumeric) {
            proptest::prop_assert!(p.phones.iter().any(|ph| is_vowel(ph)));
        }
    }
}

#[test]
fn cmudict_alternatives_in_order() {
    let lexicon = Lexicon::new(None).unwrap();
    let read = lexicon.lookup("read");
    assert_eq!(read.source, Source::Cmudict);
    assert_eq!(read.word, "read");
    let phones: Vec<Vec<&str>> = read.prons.iter().map(|p| p.phones.clone()).collect();
    assert_eq!(phones, vec![vec!["R", "EH", "D"], vec!["R", "IY", "D"]]);
    assert_eq!(read.prons[0].stress, vec![-1, 1, -1]);
    let the = lexicon.lookup("The");
    assert_eq!(the.prons.len(), 3);
    assert_eq!(symbols(&the.prons[2]), ["DH", "IY0"]);
    assert!(lexicon.contains("hello") && lexicon.contains("HELLO"));
    assert!(!lexicon.contains("read(1)") && !lexicon.contains(""));
    assert_eq!(lexicon.lookup("café").source, Source::Cmudict);
    let in_dict = |w: &str| lexicon.contains(w);
    assert_eq!(normalise("U.S.", &in_dict), ["u.", "s."]);
    assert_eq!(symbols(&lexicon.lookup("u.").prons[0]), ["Y", "UW1"]);
    assert_eq!(normalise("p.m.", &in_dict), ["p.m."]);
    assert_eq!(normalise("Mr.", &in_dict), ["mr"]);
    assert_eq!(normalise("no.", &in_dict), ["no"]);
}

#[test]
fn fillers_have_pronunciations() {
    let lexicon = Lexicon::new(None).unwrap();
    for (word, source) in [
        ("um", Source::Cmudict),
        ("uh", Source::Cmudict),
        ("hmm", Source::Cmudict),
        ("mhm", Source::Cmudict),
        ("mm", Source::Builtin),
        ("uhm", Source::Builtin),
        ("mmm", Source::Builtin),
        ("hmmm", Source::Builtin),
    ] {
        let entry = lexicon.lookup(word);
        assert_eq!(entry.source, source, "{word}");
        assert!(
            !entry.prons.is_empty() && !entry.prons[0].phones.is_empty(),
            "{word}"
        );
        assert!(lexicon.contains(word), "{word}");
    }
    assert_eq!(symbols(&lexicon.lookup("mm").prons[0]), ["M"]);
    assert_eq!(symbols(&lexicon.lookup("uhm").prons[0]), ["AH1", "M"]);
    for (word, _) in FILLERS {
        assert!(
            !super::cmudict::contains(word),
            "{word} is in CMUdict: drop it from FILLERS"
        );
    }
    let user = Lexicon::new(Some(("hmm HH M\n", "user.dict"))).unwrap();
    assert_eq!(user.lookup("hmm").source, Source::User);
    assert_eq!(symbols(&user.lookup("hmm").prons[0]), ["HH", "M"]);
}

#[test]
fn spelt_out_acronyms() {
    let lexicon = Lexicon::new(None).unwrap();
    let e = lexicon.lookup("nhsbt");
    assert_eq!(e.source, Source::G2p);
    assert_eq!(
        symbols(&e.prons[0]),
        ["EH2", "N", "EY2", "CH", "EH2", "S", "B", "IY2", "T", "IY1"]
    );
}

#[test]
fn user_lexicon_overrides_cmudict() {
    let text = "\u{feff};;; project words\n\
                # more comments\n\
                \n\
                READ  R IY1 D\n\
                read(2)\tR EH1 D\n\
                gesticulator jh eh s t ih k y ah l ey t er\n\
                bilstm B IH0 L EH1 S T IY0 EH2 M\n";
    let lexicon = Lexicon::new(Some((text, "words.dict"))).unwrap();
    let read = lexicon.lookup("read");
    assert_eq!(read.source, Source::User);
    assert_eq!(read.prons.len(), 2);
    assert_eq!(symbols(&read.prons[0]), ["R", "IY1", "D"]);
    assert_eq!(symbols(&read.prons[1]), ["R", "EH1", "D"]);
    let g = lexicon.lookup("Gesticulator");
    assert_eq!(g.source, Source::User);
    assert_eq!(
        g.prons[0].stress,
        vec![-1, 1, -1, -1, 0, -1, -1, 0, -1, 0, -1, 0]
    );
    assert!(lexicon.contains("bilstm"));
    assert_eq!(lexicon.lookup("bilstm").prons[0].phones.len(), 9);
    assert_eq!(lexicon.lookup("write").source, Source::Cmudict);
    assert_eq!(
        normalise("BiLSTM-based", &|w| lexicon.contains(w)),
        ["bilstm", "based"]
    );
}

#[test]
fn bad_user_lines_name_file_and_line() {
    for (text, line, needle) in [
        ("ok OW1 K EY1\nbad B AX0 D\n", 2, "\"AX0\""),
        ("# c\n\nlonely\n", 3, "no phones"),
        ("t1 T1\n", 1, "\"T1\""),
        ("w(x) W\n", 1, "bad word"),
        ("pause sil\n", 1, "sil"),
    ] {
        let err = Lexicon::new(Some((text, "my.dict"))).unwrap_err();
        let LexiconError::BadLine { file, line: at, .. } = &err else {
            panic!("{err:?}");
        };
        assert_eq!((file.as_str(), *at), ("my.dict", line), "{text:?}");
        let shown = err.to_string();
        assert!(
            shown.starts_with(&format!("my.dict: line {line}: ")),
            "{shown}"
        );
        assert!(shown.contains(needle), "{shown}");
        let input: InputError = err.into();
        assert_eq!(input.to_string(), shown);
        assert_eq!(
            input.location.as_deref(),
            Some(format!("line {line}").as_str())
        );
    }
}

#[test]
fn every_demo_word_has_a_pronunciation() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/demo/texts.txt");
    let text = std::fs::read_to_string(path).unwrap();
    let lexicon = Lexicon::new(None).unwrap();
    let in_dict = |w: &str| lexicon.contains(w);
    let mut words = std::collections::BTreeSet::new();
    let mut tokens = 0;
    for line in text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
    {
        for token in line.split_whitespace() {
            tokens += 1;
            words.extend(normalise(token, &in_dict));
        }
    }
    let mut counts = [0usize; 4];
    let mut from_g2p = Vec::new();
    for w in &words {
        let entry = lexicon.lookup(w);
        assert!(
            entry.prons.first().is_some_and(|p| !p.phones.is_empty()),
            "{w}: {entry:?}"
        );
        counts[entry.source as usize] += 1;
        if entry.source == Source::G2p {
            from_g2p.push(format!("{w} [{}]", symbols(&entry.prons[0]).join(" ")));
        }
    }
    println!(
        "demo corpus: {tokens} tokens, {} distinct words: {} user, {} cmudict, {} builtin, {} g2p: {}",
        words.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        from_g2p.join(", ")
    );
    assert!(words.len() > 300);
    assert!(
        words
            .iter()
            .all(|w| is_plain_word(w) || lexicon.contains(w)),
        "{words:?}"
    );
}
