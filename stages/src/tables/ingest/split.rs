//! Which split (train | dev | test) a recording belongs to.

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

#[cfg(test)]
mod tests {
    use super::*;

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
