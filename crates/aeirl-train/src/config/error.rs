//! The loader's error: one line naming the key and the file its value came from.

use std::fmt;

/// A config error, ready to print as one line.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The dotted key path of the offending value, when known.
    pub key: Option<String>,
    /// The file (or other source) the value came from, when known.
    pub source: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "config error")?;
        if let Some(key) = &self.key {
            write!(f, " at `{key}`")?;
        }
        if let Some(source) = &self.source {
            write!(f, " (from {source})")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    pub(crate) fn plain(message: impl Into<String>) -> Self {
        Self {
            key: None,
            source: None,
            message: message.into(),
        }
    }
}

/// `message` on one line (whitespace runs collapsed).
pub(crate) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
