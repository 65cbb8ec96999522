//! Numbers as messages print them: a user's 1e300 reads as `1e300`, not as 301 digits.

/// A number for a message: plain when moderate, else in scientific notation.
pub fn short(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
