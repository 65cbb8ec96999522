//! Numbers in messages a person reads (`sim::fmt`): every layer (the model's checks, the
//! scenario, the engine, the analysis, the CLI) formats user numbers with it.

/// A number for a message: as written when moderate (`0.25`, `-3`, `12000`), in exponent form
/// when very large or very small (`1e300`, `-2.5e-7`), so that `1e300` is not printed as 301
/// digits; `NaN`, `inf` and `-inf` as such.
pub fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// [`short`] as a `Display` value, for `format!("{}", Short(v))` inside longer messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Short(pub f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&short(self.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moderate_numbers_as_written_extreme_ones_in_exponent_form() {
        for (v, want) in [
            (0.0, "0"),
            (0.25, "0.25"),
            (-3.0, "-3"),
            (12000.0, "12000"),
            (1e-4, "0.0001"),
            (1e300, "1e300"),
            (-1e300, "-1e300"),
            (-2.5e-7, "-2.5e-7"),
            (1e6, "1e6"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (f64::MAX, "1.7976931348623157e308"),
        ] {
            assert_eq!(short(v), want, "{v}");
            assert_eq!(Short(v).to_string(), want);
        }
    }
}
