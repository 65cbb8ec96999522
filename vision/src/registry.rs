//! Stage kinds by name: what `kind = "..."` in a `[[vision.stages]]` table refers to.
//!
//! Shape borrowed from ripgrep's flag definitions: every kind is a unit struct behind one
//! trait ([`StageKind`]), the built-in ones are gathered in a `const` slice
//! ([`crate::stages::BUILTIN`]) in registration order, and a [`Registry`] keeps that order in a
//! `Vec` (never a hash map) so listings and error messages are stable. Code outside this crate
//! adds its own kinds with [`Registry::register`] and uses them from a scenario like any other.

use crate::stage::Stage;
pub use crate::stage_kind::{parse_params, StageKind, StageParamError};

/// Errors of building a pipeline from its configuration. Each names the stage by index and kind
/// and lists the known kinds, so a typo can be fixed from the message alone.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    #[error(
        "vision.stages[{index}]: unknown stage kind `{kind}`; known kinds: {}",
        known.join(", ")
    )]
    UnknownKind {
        index: usize,
        kind: String,
        known: Vec<String>,
    },
    #[error(
        "vision.stages[{index}] (kind = \"{kind}\"): `{field}`: {message} (known kinds: {})",
        known.join(", ")
    )]
    BadParameter {
        index: usize,
        kind: String,
        field: String,
        message: String,
        known: Vec<String>,
    },
    #[error("vision.stages is empty: a pipeline needs at least one stage (known kinds: {})", known.join(", "))]
    Empty { known: Vec<String> },
    #[error("stage kind `{0}` is registered twice")]
    DuplicateKind(String),
}

impl ConfigError {
    /// Index of the stage the error is about.
    pub fn index(&self) -> Option<usize> {
        match self {
            ConfigError::UnknownKind { index, .. } | ConfigError::BadParameter { index, .. } => {
                Some(*index)
            }
            _ => None,
        }
    }

    /// Field inside the stage table, for bad parameters.
    pub fn field(&self) -> Option<&str> {
        match self {
            ConfigError::BadParameter { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// Known stage kinds in registration order.
pub struct Registry {
    kinds: Vec<Box<dyn StageKind>>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.kinds.iter().map(|k| k.name()))
            .finish()
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::builtin()
    }
}

impl Registry {
    /// No kinds at all.
    pub fn empty() -> Self {
        Self { kinds: Vec::new() }
    }

    /// The kinds this crate ships ([`crate::stages::BUILTIN`]).
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        for k in crate::stages::BUILTIN {
            r.kinds.push(Box::new(*k));
        }
        r
    }

    /// Adds a kind after the existing ones; a name may be registered once.
    pub fn register(&mut self, kind: Box<dyn StageKind>) -> Result<(), ConfigError> {
        if self.get(kind.name()).is_some() {
            return Err(ConfigError::DuplicateKind(kind.name().to_string()));
        }
        self.kinds.push(kind);
        Ok(())
    }

    /// Builder form of [`Self::register`].
    pub fn with(mut self, kind: impl StageKind + 'static) -> Result<Self, ConfigError> {
        self.register(Box::new(kind))?;
        Ok(self)
    }

    pub fn get(&self, name: &str) -> Option<&dyn StageKind> {
        self.kinds
            .iter()
            .find(|k| k.name() == name)
            .map(|k| k.as_ref())
    }

    /// Kind names in registration order.
    pub fn names(&self) -> Vec<String> {
        self.kinds.iter().map(|k| k.name().to_string()).collect()
    }

    /// `(name, summary)` in registration order.
    pub fn list(&self) -> impl Iterator<Item = (&'static str, &'static str)> + '_ {
        self.kinds.iter().map(|k| (k.name(), k.summary()))
    }

    /// Builds stage `index` of kind `kind` from its parameters.
    pub fn build(
        &self,
        index: usize,
        kind: &str,
        params: &toml::Table,
    ) -> Result<Box<dyn Stage>, ConfigError> {
        let Some(k) = self.get(kind) else {
            return Err(ConfigError::UnknownKind {
                index,
                kind: kind.to_string(),
                known: self.names(),
            });
        };
        k.build(params).map_err(|e| ConfigError::BadParameter {
            index,
            kind: kind.to_string(),
            field: e.field,
            message: e.message,
            known: self.names(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_stage_is_listed_with_a_line_that_says_what_it_does() {
        let r = Registry::builtin();
        let listed: Vec<(&str, &str)> = r.list().collect();
        assert_eq!(
            listed
                .iter()
                .map(|(n, _)| n.to_string())
                .collect::<Vec<_>>(),
            r.names()
        );
        let mut seen = std::collections::HashSet::new();
        for (name, summary) in &listed {
            assert!(
                summary.len() >= 20 && !summary.contains('\n') && seen.insert(*summary),
                "{name}: {summary:?}"
            );
        }
        let (_, external) = listed.iter().find(|(n, _)| *n == "external").unwrap();
        assert!(external.contains("child process"), "{external}");
    }
}
