//! What a stage kind is: a name, a description, a constructor from the stage's parameters,
//! and the error a bad parameter gives. The registry ([`crate::registry`]) holds kinds by
//! name; the stages ([`crate::stages`]) implement them.

use crate::stage::Stage;
use serde::de::DeserializeOwned;

/// A bad parameter of one stage: which field and what is wrong. The registry adds the stage's
/// index and kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {message}")]
pub struct StageParamError {
    /// Dotted path of the field inside the stage table (`.` for the table itself).
    pub field: String,
    pub message: String,
}

impl StageParamError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Deserializes a stage's parameters with the field path kept for the error (use
/// `#[serde(deny_unknown_fields)]` on `T` so that typos are caught).
pub fn parse_params<T: DeserializeOwned>(params: &toml::Table) -> Result<T, StageParamError> {
    let value = toml::Value::Table(params.clone());
    serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().to_string();
        let mut field = e.path().to_string();
        // Unknown fields are reported against the table; name the field itself.
        if field == "." {
            if let Some(name) = message
                .strip_prefix("unknown field `")
                .and_then(|rest| rest.split('`').next())
            {
                field = name.to_string();
            }
        }
        StageParamError { field, message }
    })
}

/// A kind of stage: a name, a one-line description, and a constructor from parameters.
pub trait StageKind: Send + Sync {
    /// The `kind` string in a scenario.
    fn name(&self) -> &'static str;
    /// One line for listings.
    fn summary(&self) -> &'static str;
    /// Builds a stage from its table (everything but `kind` and `name`).
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError>;
}

impl<K: StageKind + ?Sized> StageKind for &K {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn summary(&self) -> &'static str {
        (**self).summary()
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        (**self).build(params)
    }
}
