//! The package's exception types: which of them a failure raises is the CLI's exit code in
//! Python (a scenario or other input: 2; a run-time failure: 1).

use pyo3::exceptions::{PyRuntimeError, PyValueError};

pyo3::create_exception!(
    _avsim,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be used: malformed TOML, an unknown key, a value out of range, or a \
     bad override. The message is the CLI's; the attributes `file`, `line`, `column`, `key` and \
     `override` say where (each None when it does not apply)."
);
pyo3::create_exception!(
    _avsim,
    InputError,
    PyValueError,
    "Bad input that is not a scenario key: an argument out of range, a law the run cannot use \
     (the CLI's exit code 2)."
);
pyo3::create_exception!(
    _avsim,
    SimulationError,
    PyRuntimeError,
    "A run-time failure: I/O, a numerical breakdown with the time and state that went bad (the \
     CLI's exit code 1)."
);
