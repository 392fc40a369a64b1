//! The current phone's acoustic-class questions (paper Table 1: 57 binary
//! features): HTS's English label questions over the 41-symbol phone set,
//! read from `data/phone_questions.toml` (compiled in). Owns parsing that
//! file, checking it, and answering a phone's questions; the file's comment
//! says where the phonetic features and the rule language come from.

use std::collections::BTreeMap;

use serde::Deserialize;

use gesture_core::error::InputError;
use gesture_lexicon::{PHONES, phone_index};

/// The question set this build ships (`data/phone_questions.toml`).
pub const BUILTIN: &str = include_str!("../../../data/phone_questions.toml");
const BUILTIN_NAME: &str = "data/phone_questions.toml";

/// One yes/no question about the current phone.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Question {
    /// HTS's name without the `C-` prefix, e.g. `Voiced_Stop`.
    pub name: String,
    pub doc: String,
    /// Alternatives of clauses over the phonetic features (file comment).
    pub rule: Vec<String>,
    /// The phones that answer yes.
    pub members: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    phones: BTreeMap<String, BTreeMap<String, String>>,
    question: Vec<Question>,
}

/// The questions, and for each phone of [`PHONES`] its answers as bits.
#[derive(Debug, Clone)]
pub struct QuestionSet {
    pub questions: Vec<Question>,
    /// Phonetic features of every phone, as the file gives them.
    pub features: BTreeMap<String, BTreeMap<String, String>>,
    answers: Vec<Vec<bool>>,
}

impl QuestionSet {
    /// The compiled-in question set.
    pub fn builtin() -> Self {
        Self::parse(BUILTIN, BUILTIN_NAME)
            .expect("data/phone_questions.toml is checked by its tests")
    }

    /// Parse a question file; `file` names it in errors. Every member must
    /// be a phone of [`PHONES`], names unique.
    pub fn parse(text: &str, file: &str) -> Result<Self, InputError> {
        let f: File =
            toml::from_str(text).map_err(|e| InputError::new(e.to_string()).in_file(file))?;
        let mut answers = vec![vec![false; f.question.len()]; PHONES.len()];
        for (q, question) in f.question.iter().enumerate() {
            if f.question[..q].iter().any(|o| o.name == question.name) {
                return Err(
                    InputError::at(format!("question {}", question.name), "defined twice")
                        .in_file(file),
                );
            }
            for m in &question.members {
                let p = phone_index(m).ok_or_else(|| {
                    InputError::at(
                        format!("question {}.members", question.name),
                        format!("{m:?} is not a phone of the 41-symbol set"),
                    )
                    .in_file(file)
                })?;
                answers[p][q] = true;
            }
        }
        Ok(Self {
            questions: f.question,
            features: f.phones,
            answers,
        })
    }

    pub fn len(&self) -> usize {
        self.questions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.questions.is_empty()
    }

    /// The answers for phone `phone` (an index into [`PHONES`]), in question order.
    pub fn answers(&self, phone: usize) -> &[bool] {
        &self.answers[phone]
    }

    /// The members `question`'s rule selects from the features, in [`PHONES`] order.
    pub fn derived_members(&self, question: &Question) -> Result<Vec<String>, InputError> {
        let mut out = Vec::new();
        for p in PHONES {
            let f = self
                .features
                .get(p)
                .ok_or_else(|| InputError::at("phones", format!("no features for phone {p}")))?;
            let mut any = false;
            for alt in &question.rule {
                if satisfies(f, alt)
                    .map_err(|e| InputError::at(format!("question {}.rule", question.name), e))?
                {
                    any = true;
                }
            }
            if any {
                out.push(p.to_string());
            }
        }
        Ok(out)
    }
}

/// Whether features `f` satisfy every clause of `alternative`
/// (`feature=a|b` or `feature!=a|b`, separated by spaces).
fn satisfies(f: &BTreeMap<String, String>, alternative: &str) -> Result<bool, String> {
    for clause in alternative.split_whitespace() {
        let (key, values, negated) = match clause.split_once("!=") {
            Some((k, v)) => (k, v, true),
            None => match clause.split_once('=') {
                Some((k, v)) => (k, v, false),
                None => return Err(format!("clause {clause:?} is not feature=value")),
            },
        };
        let value = f
            .get(key)
            .ok_or_else(|| format!("clause {clause:?}: no feature {key:?}"))?;
        if values.split('|').any(|v| v == value) == negated {
            return Ok(false);
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn member(set: &QuestionSet, q: &str, p: &str) -> bool {
        let q = set.questions.iter().position(|x| x.name == q).unwrap();
        set.answers(phone_index(p).unwrap())[q]
    }

    #[test]
    fn the_file_has_htss_57_questions_and_its_members_follow_from_the_rules() {
        let set = QuestionSet::builtin();
        assert_eq!(set.len(), 57);
        assert_eq!(set.questions[0].name, "Vowel");
        assert_eq!(set.questions[56].name, "Back_Fricative");
        for q in &set.questions {
            assert_eq!(set.derived_members(q).unwrap(), q.members, "{}", q.name);
            assert!(!q.members.is_empty() && !q.doc.is_empty(), "{}", q.name);
        }
    }

    #[test]
    fn memberships_a_phonetician_expects() {
        let set = QuestionSet::builtin();
        let yes = [
            ("Vowel", "AA"),
            ("Stop", "P"),
            ("Voiced_Stop", "B"),
            ("Unvoiced_Stop", "K"),
            ("Nasal", "NG"),
            ("Fricative", "SH"),
            ("Positive_Strident", "S"),
            ("Negative_Strident", "TH"),
            ("High_Vowel", "IY"),
            ("Front_Vowel", "IY"),
            ("Long_Vowel", "IY"),
            ("Rounded_Vowel", "UW"),
            ("Back_Vowel", "UW"),
            ("Low_Vowel", "AE"),
            ("Dipthong_Vowel", "OY"),
            ("Fronting_Vowel", "AY"),
            ("Liquid", "L"),
            ("Glide", "W"),
            ("Glide", "Y"),
            ("Coronal_Consonant", "T"),
            ("Coronal_Consonant", "SH"),
            ("Anterior_Consonant", "M"),
            ("Non_Anterior", "K"),
            ("Lenis_Consonant", "Z"),
            ("Fortis_Consonant", "F"),
            ("Front_Stop", "P"),
            ("Back_Stop", "G"),
            ("Voiced_Fricative", "ZH"),
            ("Continuent", "S"),
            ("No_Continuent", "CH"),
        ];
        let no = [
            ("Vowel", "T"),
            ("Consonant", "IY"),
            ("Stop", "S"),
            ("Nasal", "L"),
            ("Voiced_Consonant", "P"),
            ("Rounded_Vowel", "IY"),
            ("High_Vowel", "AA"),
            ("Coronal_Consonant", "K"),
            ("Coronal_Consonant", "Y"),
            ("Glide", "L"),
            ("Fortis_Consonant", "B"),
            ("Positive_Strident", "F"),
        ];
        for (q, p) in yes {
            assert!(member(&set, q, p), "{p} should be {q}");
        }
        for (q, p) in no {
            assert!(!member(&set, q, p), "{p} should not be {q}");
        }
        // Silence answers no to everything; every speech phone to something.
        for p in ["sil", "sp"] {
            assert!(set.answers(phone_index(p).unwrap()).iter().all(|b| !b));
        }
        for p in &PHONES[..39] {
            assert!(
                set.answers(phone_index(p).unwrap()).iter().any(|b| *b),
                "{p}"
            );
        }
    }

    /// The features in the file are Festival's radio phone set (where
    /// Festival is installed; `make test` installs it).
    #[test]
    fn the_features_are_festivals_radio_phone_set() {
        let path = "/usr/share/festival/radio_phones.scm";
        let Ok(scm) = std::fs::read_to_string(path) else {
            gesture_test_support::skipped(
                "the_features_are_festivals_radio_phone_set",
                &format!("{path} absent (Debian package festival; `make test` installs it)"),
            );
            return;
        };
        let names = [
            "vc", "vlng", "vheight", "vfront", "vrnd", "ctype", "cplace", "cvox",
        ];
        let mut festival = BTreeMap::new();
        for line in scm.lines() {
            let line = line.split(";;").next().unwrap_or("").trim();
            let Some(body) = line.strip_prefix('(').and_then(|l| l.strip_suffix(')')) else {
                continue;
            };
            let cols: Vec<&str> = body.split_whitespace().collect();
            if cols.len() == 9 && (cols[1] == "+" || cols[1] == "-") {
                festival.insert(cols[0].to_string(), cols[1..].to_vec());
            }
        }
        let set = QuestionSet::builtin();
        for p in PHONES {
            let radio = if p == "sil" || p == "sp" {
                "pau".to_string()
            } else {
                p.to_lowercase()
            };
            let theirs = &festival[&radio];
            let ours = &set.features[p];
            for (k, v) in names.iter().zip(theirs) {
                assert_eq!(&ours[*k], v, "{p}.{k}");
            }
        }
    }

    #[test]
    fn a_bad_file_is_refused_naming_the_question() {
        let bad = BUILTIN.replacen("members = [\"AA\"", "members = [\"XX\", \"AA\"", 1);
        let e = QuestionSet::parse(&bad, "q.toml").unwrap_err().to_string();
        assert!(e.contains("q.toml") && e.contains("XX"), "{e}");
    }
}
