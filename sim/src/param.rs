//! The parameters of the library's requests ([`crate::sweep::SweepSpec`],
//! [`crate::batch::BatchSpec`]) that an error can be about. The library names a parameter by
//! its field; a front end shows it the way its users give it (the CLI as a flag), so no library
//! message names a command-line flag.

/// A request parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// Worker threads of a sweep or a batch (`threads`).
    Threads,
    /// Runs of a batch (`runs`).
    Runs,
    /// A varied key of a sweep (`vary`).
    Vary,
    /// The boundary search of a sweep (`critical`).
    Critical,
    /// Tolerance of the boundary search (`critical.tol_s`).
    CriticalTolerance,
    /// Largest latency the boundary search scans (`critical.max_s`).
    CriticalMax,
    /// Growth rate above which a run counts as unstable (`critical.growth_threshold_per_s`).
    GrowthThreshold,
    /// The slice of a batch's runs this process runs (`shard`).
    Shard,
}

impl Param {
    /// The request field, e.g. `threads`, `critical.max_s`.
    pub fn field(self) -> &'static str {
        match self {
            Param::Threads => "threads",
            Param::Runs => "runs",
            Param::Vary => "vary",
            Param::Critical => "critical",
            Param::CriticalTolerance => "critical.tol_s",
            Param::CriticalMax => "critical.max_s",
            Param::GrowthThreshold => "critical.growth_threshold_per_s",
            Param::Shard => "shard",
        }
    }
}

/// A request parameter with a value that cannot be used; `message` reads after the
/// parameter's name ("must be at least 1"), or after the value as given when there is one
/// (`vary latency.tau_s=0:1:0: the step must be non-zero`).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    pub param: Param,
    /// The value as the user wrote it, when it was text (a `vary` entry, a shard).
    pub given: Option<String>,
    pub message: String,
}

impl ParamError {
    pub fn new(param: Param, message: impl Into<String>) -> Self {
        Self {
            param,
            given: None,
            message: message.into(),
        }
    }

    /// An error about the text `given` for `param`.
    pub fn given(param: Param, given: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            param,
            given: Some(given.into()),
            message: message.into(),
        }
    }

    /// The message with the parameter called `name` (a front end's name for it, e.g. a flag).
    pub fn shown_as(&self, name: &str) -> String {
        match &self.given {
            Some(g) => format!("{name} {g}: {}", self.message),
            None => format!("{name} {}", self.message),
        }
    }
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.shown_as(self.param.field()))
    }
}

impl std::error::Error for ParamError {}
