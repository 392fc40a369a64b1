//! Which split (train | dev | test) a recording belongs to.

use gesture_core::error::InputError;
use serde::{Deserialize, Serialize};

/// Rules, applied in order: a recording from one of `test_subsets` (the
/// release's `Test_data/`) is test; then an id matching a `test` pattern is
/// test; then one matching a `dev` pattern is dev; the rest is train.
/// Patterns are ids with `*` (any run of characters) and `?` (one character).
/// The default follows the audio baseline: Recording_001 is dev.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SplitRules {
    pub test_subsets: Vec<String>,
    pub test: Vec<String>,
    pub dev: Vec<String>,
}

impl Default for SplitRules {
    fn default() -> Self {
        Self {
            test_subsets: vec!["Test_data".into()],
            test: vec!["TestSeq*".into()],
            dev: vec!["Recording_001".into()],
        }
    }
}

impl SplitRules {
    pub fn assign(&self, id: &str, subset: Option<&str>) -> &'static str {
        if subset.is_some_and(|s| self.test_subsets.iter().any(|t| t == s))
            || self.test.iter().any(|p| glob_match(p, id))
        {
            "test"
        } else if self.dev.iter().any(|p| glob_match(p, id)) {
            "dev"
        } else {
            "train"
        }
    }
}

/// `*` and `?` wildcard match over characters.
pub fn glob_match(pattern: &str, text: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let t: Vec<char> = text.chars().collect();
    // Iterative matcher with backtracking to the last star: O(len(p) * len(t)).
    let (mut pi, mut ti) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ti < t.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == t[ti]) {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ti));
            pi += 1;
        } else if let Some((sp, st)) = star {
            pi = sp + 1;
            ti = st + 1;
            star = Some((sp, st + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

/// The splits listed in BEAT2's `train_test_split.csv` (`path` names it in
/// errors): a header naming the columns `id` and `type`, then one recording
/// per line. `type` `train` is train, `val` dev, `test` test, and
/// `additional` (BEAT2's extra takes, which PantoMatrix's loaders leave out
/// unless asked) train. A listed split wins over the [`SplitRules`]; a
/// recording the file does not list takes the rules'.
pub fn parse_split_csv(
    path: &str,
    text: &str,
) -> Result<std::collections::BTreeMap<String, &'static str>, InputError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| InputError::new("empty: expected a header line `id,type`").in_file(path))?;
    let names: Vec<String> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"').to_ascii_lowercase())
        .collect();
    let column = |n: &str| {
        names.iter().position(|c| c == n).ok_or_else(|| {
            InputError::new(format!(
                "line 1: no column '{n}' in the header (has: {})",
                names.join(", ")
            ))
            .in_file(path)
        })
    };
    let (id_col, type_col) = (column("id")?, column("type")?);
    let mut out = std::collections::BTreeMap::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line
            .split(',')
            .map(|c| c.trim().trim_matches('"'))
            .collect();
        let at = |c: usize| {
            cells.get(c).copied().ok_or_else(|| {
                InputError::new(format!(
                    "line {}: {} values, the header names {}",
                    i + 1,
                    cells.len(),
                    names.len()
                ))
                .in_file(path)
            })
        };
        let split = match at(type_col)? {
            "train" | "additional" => "train",
            "val" => "dev",
            "test" => "test",
            other => {
                return Err(InputError::new(format!(
                    "line {}: type '{other}': expected train, val, test or additional",
                    i + 1
                ))
                .in_file(path));
            }
        };
        out.insert(at(id_col)?.to_string(), split);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beat2_split_file_maps_its_types() {
        let text = "id,type\n2_scott_0_1_1,train\n2_scott_0_2_2,val\n\n2_scott_0_3_3,test\n2_scott_0_4_4,additional\n";
        let m = parse_split_csv("train_test_split.csv", text).unwrap();
        assert_eq!(m["2_scott_0_1_1"], "train");
        assert_eq!(m["2_scott_0_2_2"], "dev");
        assert_eq!(m["2_scott_0_3_3"], "test");
        assert_eq!(m["2_scott_0_4_4"], "train");
        let e = parse_split_csv("s.csv", "id,type\na,train\nb,holdout\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv") && e.contains("line 3") && e.contains("holdout"),
            "{e}"
        );
        let e = parse_split_csv("s.csv", "name,type\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column 'id'"), "{e}");
        let e = parse_split_csv("s.csv", "type,id\ntrain\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: 1 values"), "{e}");
    }

    #[test]
    fn default_rules_follow_the_baseline() {
        let r = SplitRules::default();
        assert_eq!(r.assign("Recording_001", None), "dev");
        assert_eq!(r.assign("Recording_002", None), "train");
        assert_eq!(r.assign("TestSeq001", None), "test");
        assert_eq!(r.assign("Recording_005", Some("Test_data")), "test");
    }

    #[test]
    fn globs() {
        assert!(glob_match("Rec*_00?", "Recording_003"));
        assert!(glob_match("*", ""));
        assert!(!glob_match("Rec*_00?", "Recording_0031"));
        assert!(glob_match("a*b*c", "aXXbYYc"));
        assert!(!glob_match("a*b*c", "aXXbYY"));
    }
}
