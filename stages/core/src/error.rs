//! Errors about input data, and the issues a stage reports without failing.
//!
//! Shared vocabulary of every folder; depends on nothing in the crate.

use std::fmt;

/// Something wrong with an input file: names the file and, where known, the
/// line or field, so a user can open the file at the right place.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct InputError {
    /// Path of the file, relative to the corpus folder.
    pub file: Option<String>,
    /// `line N[:col M]` or a field path such as `[0].alternatives[0].words[3]`.
    pub location: Option<String>,
    pub message: String,
}

impl InputError {
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            file: None,
            location: None,
            message: message.into(),
        }
    }

    pub fn at(location: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: None,
            location: Some(location.into()),
            message: message.into(),
        }
    }

    /// Attach the file name (keeps one already set by a nested reader).
    pub fn in_file(mut self, file: &str) -> Self {
        if self.file.is_none() {
            self.file = Some(file.to_string());
        }
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, &self.location) {
            (Some(file), Some(loc)) => write!(f, "{file}: {loc}: {}", self.message),
            (Some(file), None) => write!(f, "{file}: {}", self.message),
            (None, Some(loc)) => write!(f, "{loc}: {}", self.message),
            (None, None) => write!(f, "{}", self.message),
        }
    }
}

/// How bad an [`Issue`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The output was kept; something looked off.
    Warning,
    /// One item (e.g. a sentence) was left out of the output.
    Dropped,
    /// The whole shard produced no output.
    Error,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Warning => "warning",
            Severity::Dropped => "dropped",
            Severity::Error => "error",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "warning" => Some(Severity::Warning),
            "dropped" => Some(Severity::Dropped),
            "error" => Some(Severity::Error),
            _ => None,
        }
    }
}

/// A problem a stage reports about one shard or one item inside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    pub severity: Severity,
    /// Item inside the shard (e.g. a sentence id); `None` for the whole shard.
    pub item: Option<String>,
    pub error: InputError,
}

impl Issue {
    pub fn warning(error: InputError) -> Self {
        Self {
            severity: Severity::Warning,
            item: None,
            error,
        }
    }

    pub fn dropped(item: impl Into<String>, error: InputError) -> Self {
        Self {
            severity: Severity::Dropped,
            item: Some(item.into()),
            error,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_names_file_and_location() {
        let e = InputError::at("line 3", "expected a number").in_file("Motion/a.bvh");
        assert_eq!(e.to_string(), "Motion/a.bvh: line 3: expected a number");
        // An inner reader's file name wins over the outer one.
        let e = e.in_file("other");
        assert_eq!(e.file.as_deref(), Some("Motion/a.bvh"));
    }
}
