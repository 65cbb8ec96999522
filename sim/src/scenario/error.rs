//! Scenario errors: each names the file (or the `--set` override), the line and the key.

use std::fmt;
use std::path::PathBuf;

/// Where a bad value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A line of the scenario file (1-based), when the key is in the file.
    File { path: PathBuf, line: Option<usize> },
    /// A `--set` override (or a Monte Carlo / sweep value applied by the same path).
    Override { text: String },
}

/// How a message names an override: the library says `override KEY=VALUE`; a front end
/// passes its own word for it (the CLI `--set`) to [`ScenarioError::worded`].
pub const OVERRIDE_WORD: &str = "override";

impl Origin {
    fn describe(&self, override_word: &str) -> String {
        match self {
            Origin::File {
                path,
                line: Some(l),
            } => format!("{}:{l}", path.display()),
            Origin::File { path, line: None } => path.display().to_string(),
            Origin::Override { text } => format!("{override_word} {text}"),
        }
    }
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe(OVERRIDE_WORD))
    }
}

/// Everything that can be wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{}: cannot read scenario", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}:{column}: malformed TOML: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{origin}: `{key}`: {message}")]
    Invalid {
        origin: Origin,
        key: String,
        message: String,
    },
    #[error("override {text}: {message}")]
    BadOverride { text: String, message: String },
}

impl ScenarioError {
    /// Whether the message names an override (the only part a front end words its own way).
    pub fn names_an_override(&self) -> bool {
        matches!(
            self,
            ScenarioError::BadOverride { .. }
                | ScenarioError::Invalid {
                    origin: Origin::Override { .. },
                    ..
                }
        )
    }

    /// The message with overrides named by `override_word` (the CLI's `--set`).
    pub fn worded(&self, override_word: &str) -> String {
        match self {
            ScenarioError::Invalid {
                origin,
                key,
                message,
            } => format!("{}: `{key}`: {message}", origin.describe(override_word)),
            ScenarioError::BadOverride { text, message } => {
                format!("{override_word} {text}: {message}")
            }
            other => other.to_string(),
        }
    }

    /// The dotted key the error is about, when there is one.
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}
