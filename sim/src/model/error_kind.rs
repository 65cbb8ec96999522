//! What caused an error, as every error of the crate answers it: the user's input (a scenario,
//! a request, a flag: the CLI exits 2) or the run itself (I/O, a numerical breakdown, a
//! thread that would not start: it exits 1).

/// Whether an error is the input's fault or the run's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a scenario key, a request argument, a flag.
    Input,
    /// A failure while working: I/O, a numerical breakdown, the operating system.
    Runtime,
}
