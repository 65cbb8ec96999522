//! `--vary KEY=SPEC`: the values one scenario key takes in a sweep.
//!
//! `SPEC` is either an inclusive range `start:stop:step` of numbers or a comma-separated list
//! of values (`0.5,1,2`, `paper,look_at`). Each value is a TOML value as in `--set`, so a list
//! may hold numbers, strings, booleans or arrays (`[0,0,1],[0,0,2]`: the list is split only at
//! commas outside brackets, braces and quotes). Range values are computed as `start + i * step`
//! (never accumulated) and rounded to the decimals written in `start` and `step`, so that
//! `0:1.2:0.05` gives `0.15`, not `0.15000000000000002`, in files; a range of integers
//! (`1:5:1`) gives integer values, as integer keys need.

use super::error::SweepError;
use toml_edit::Value;

/// Most values one `--vary` may produce (a typo like `0:1:1e-9` should fail, not fill the disk).
pub const MAX_VALUES: usize = 100_000;

/// Most points one sweep may have: the product of the `--vary` lists' lengths and the number
/// of scenario files (each point is a scenario built and kept until the sweep is written).
pub const MAX_POINTS: u64 = 100_000;

/// Most physics steps one sweep may take over all its points (a sweep of many long points
/// should fail at once, not run for years).
pub const MAX_SWEEP_STEPS: u64 = 1_000_000_000_000;

/// Checks the grid's size before anything is built: the product of the lists' lengths times
/// the files, at most [`MAX_POINTS`]; the error names every factor.
pub fn check_grid(vary: &[Vary], files: usize) -> Result<u64, SweepError> {
    let points = vary.iter().fold(files as u128, |n, v| {
        n.saturating_mul(v.values.len() as u128)
    });
    if points <= u128::from(MAX_POINTS) {
        return Ok(points as u64);
    }
    let mut factors: Vec<String> = vary
        .iter()
        .map(|v| format!("{} ({} values)", v.key, v.values.len()))
        .collect();
    factors.push(format!(
        "{files} scenario file{}",
        if files == 1 { "" } else { "s" }
    ));
    Err(crate::param::ParamError::new(
        crate::param::Param::Vary,
        format!(
            "values make a grid of {:e} points ({}), more than the limit of {MAX_POINTS} \
             points per sweep: vary fewer keys or fewer values",
            points as f64,
            factors.join(" x ")
        ),
    )
    .into())
}

/// Checks the physics steps of all of a sweep's points (each `duration_s / dt_s`), at most
/// [`MAX_SWEEP_STEPS`], before any point runs.
pub fn check_steps(steps: impl Iterator<Item = u64>) -> Result<(), SweepError> {
    let (mut total, mut points, mut most) = (0u128, 0u64, 0u64);
    for s in steps {
        total += u128::from(s);
        points += 1;
        most = most.max(s);
    }
    if total <= u128::from(MAX_SWEEP_STEPS) {
        return Ok(());
    }
    Err(crate::param::ParamError::new(
        crate::param::Param::Vary,
        format!(
            "points would take {:e} physics steps in all ({points} points of up to {most:e} \
             steps, duration_s / dt_s), more than the limit of {:e} steps per sweep: fewer \
             points, a shorter duration_s or a larger dt_s",
            total as f64, MAX_SWEEP_STEPS as f64
        ),
    )
    .into())
}

/// One varied key and its values, in the order they are swept.
#[derive(Debug, Clone)]
pub struct Vary {
    pub key: String,
    pub values: Vec<Value>,
}

impl Vary {
    /// Whether every value is a number (the key can be plotted on an axis).
    pub fn numeric(&self) -> bool {
        self.values.iter().all(|v| as_f64(v).is_some())
    }
}

/// A TOML value as a number, if it is one.
pub fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f.value()),
        Value::Integer(i) => Some(*i.value() as f64),
        _ => None,
    }
}

/// A value as written in CSV cells and JSON keys: TOML text without decoration, strings
/// unquoted.
pub fn display(v: &Value) -> String {
    match v {
        Value::String(s) => s.value().clone(),
        other => other.clone().decorated("", "").to_string(),
    }
}

/// A value as JSON.
pub fn to_json(v: &Value) -> serde_json::Value {
    match v {
        Value::String(s) => s.value().clone().into(),
        Value::Integer(i) => (*i.value()).into(),
        Value::Float(f) => serde_json::Number::from_f64(*f.value())
            .map(serde_json::Value::Number)
            .unwrap_or(serde_json::Value::Null),
        Value::Boolean(b) => (*b.value()).into(),
        other => display(other).into(),
    }
}

/// Digits after the decimal point as written (`0.05` -> 2, `1e-3` -> 3, `2` -> 0).
fn decimals(text: &str) -> Option<u32> {
    let t = text.trim().to_ascii_lowercase();
    let (mantissa, exp) = match t.split_once('e') {
        Some((m, e)) => (m.to_string(), e.parse::<i32>().ok()?),
        None => (t.clone(), 0),
    };
    let frac = mantissa.split_once('.').map_or(0, |(_, f)| f.len() as i32);
    u32::try_from((frac - exp).max(0)).ok()
}

fn is_integer_text(text: &str) -> bool {
    let t = text.trim();
    !t.is_empty()
        && t.trim_start_matches(['-', '+'])
            .chars()
            .all(|c| c.is_ascii_digit())
}

/// Splits a list at the commas outside `[...]`, `{...}` and quoted strings.
pub fn split_list(spec: &str) -> Vec<&str> {
    let (mut items, mut depth, mut quote, mut start) = (Vec::new(), 0usize, None, 0);
    let mut chars = spec.char_indices();
    while let Some((i, c)) = chars.next() {
        match (quote, c) {
            (Some('"'), '\\') => {
                chars.next();
            }
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth = depth.saturating_sub(1),
            (None, ',') if depth == 0 => {
                items.push(&spec[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&spec[start..]);
    items
}

fn parse_value(text: &str) -> Value {
    let t = text.trim();
    t.parse::<Value>().unwrap_or_else(|_| Value::from(t))
}

impl std::str::FromStr for Vary {
    type Err = SweepError;

    fn from_str(text: &str) -> Result<Self, SweepError> {
        let bad = |message: String| -> SweepError {
            crate::param::ParamError::given(crate::param::Param::Vary, text, message).into()
        };
        let (key, spec) = text
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=start:stop:step or KEY=v1,v2,...".into()))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|s| s.trim().is_empty()) {
            return Err(bad(
                "the key must be a dotted path like latency.tau_s".into()
            ));
        }
        let spec = spec.trim();
        if spec.is_empty() {
            return Err(bad("no values given".into()));
        }
        let parts: Vec<&str> = spec.split(':').collect();
        let items = split_list(spec);
        let values = if parts.len() == 3 && parts.iter().all(|p| p.trim().parse::<f64>().is_ok()) {
            range(parts[0], parts[1], parts[2]).map_err(bad)?
        } else if parts.len() > 1 && items.len() == 1 && !spec.starts_with(['"', '[', '{']) {
            return Err(bad(format!(
                "`{spec}` is neither start:stop:step (three numbers) nor a list v1,v2,..."
            )));
        } else {
            items
                .into_iter()
                .map(|item| {
                    if item.trim().is_empty() {
                        Err(bad("empty item in the list".into()))
                    } else {
                        Ok(parse_value(item))
                    }
                })
                .collect::<Result<Vec<_>, _>>()?
        };
        if values.len() > MAX_VALUES {
            return Err(bad(format!(
                "{} values; at most {MAX_VALUES} per varied key",
                values.len()
            )));
        }
        Ok(Vary {
            key: key.to_string(),
            values,
        })
    }
}

fn range(start_t: &str, stop_t: &str, step_t: &str) -> Result<Vec<Value>, String> {
    let num = |t: &str| t.trim().parse::<f64>().unwrap_or(f64::NAN);
    let (start, stop, step) = (num(start_t), num(stop_t), num(step_t));
    if !(start.is_finite() && stop.is_finite() && step.is_finite()) {
        return Err("start, stop and step must be finite numbers".into());
    }
    if step == 0.0 || (stop - start) * step < 0.0 {
        return Err(format!(
            "step {step} does not lead from {start} to {stop} (it must be non-zero, with \
             the sign of stop - start)"
        ));
    }
    let span = (stop - start) / step;
    if span > MAX_VALUES as f64 {
        return Err(format!(
            "{} values; at most {MAX_VALUES} per varied key",
            span.floor() + 1.0
        ));
    }
    // Inclusive: a stop that is a whole number of steps away (to rounding) is included.
    let n = (span + 1e-9).floor() as usize + 1;
    let integers = is_integer_text(start_t) && is_integer_text(step_t);
    let places = decimals(start_t)
        .zip(decimals(step_t))
        .map(|(a, b)| a.max(b))
        .filter(|p| *p <= 15);
    Ok((0..n)
        .map(|i| {
            let v = start + i as f64 * step;
            if integers {
                Value::from(v.round() as i64)
            } else {
                let v = match places {
                    Some(p) => format!("{v:.*}", p as usize).parse().unwrap_or(v),
                    None => v,
                };
                Value::from(v)
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floats(v: &Vary) -> Vec<f64> {
        v.values.iter().map(|v| as_f64(v).unwrap()).collect()
    }

    #[test]
    fn inclusive_range_with_clean_decimals() {
        let v: Vary = "latency.tau_s=0:1.2:0.05".parse().unwrap();
        assert_eq!(v.key, "latency.tau_s");
        let f = floats(&v);
        assert_eq!(f.len(), 25);
        assert_eq!(f[3], 0.15);
        assert_eq!(f[24], 1.2);
        assert!(matches!(v.values[0], Value::Float(_)));
        let v: Vary = "x=0.1:0.35:0.1".parse().unwrap();
        assert_eq!(floats(&v), vec![0.1, 0.2, 0.3]);
        let v: Vary = "x=1:0:-0.25".parse().unwrap();
        assert_eq!(floats(&v), vec![1.0, 0.75, 0.5, 0.25, 0.0]);
    }

    #[test]
    fn integer_ranges_stay_integers() {
        let v: Vary = "log.every_n_steps=1:5:2".parse().unwrap();
        assert!(v.values.iter().all(|v| matches!(v, Value::Integer(_))));
        assert_eq!(floats(&v), vec![1.0, 3.0, 5.0]);
    }

    #[test]
    fn lists_of_numbers_and_words() {
        let v: Vary = "outer.kp=0.5,1,2".parse().unwrap();
        assert_eq!(floats(&v), vec![0.5, 1.0, 2.0]);
        let v: Vary = "outer.law=paper, look_at".parse().unwrap();
        assert_eq!(display(&v.values[1]), "look_at");
        assert!(!v.numeric());
        let v: Vary = "outer.kp=3".parse().unwrap();
        assert_eq!(floats(&v), vec![3.0]);
    }

    #[test]
    fn arrays_are_split_at_the_top_level_only() {
        let v: Vary = "head.position_m=[0,0,1],[0,0,2]".parse().unwrap();
        assert_eq!(v.values.len(), 2);
        assert!(v.values.iter().all(|v| matches!(v, Value::Array(_))));
        assert_eq!(display(&v.values[1]), "[0,0,2]");
        let v: Vary = "head.position_m=[0, 0, 1.5]".parse().unwrap();
        assert_eq!(v.values.len(), 1);
        let v: Vary = r#"name="a,b",'c,[d',"e\",f""#.parse().unwrap();
        let words: Vec<String> = v.values.iter().map(display).collect();
        assert_eq!(words, ["a,b", "c,[d", "e\",f"]);
        assert_eq!(
            split_list("{a = [1, 2]}, [[1, 2], [3]], x"),
            ["{a = [1, 2]}", " [[1, 2], [3]]", " x"]
        );
        assert!("x=[0,0,1],,[1]".parse::<Vary>().is_err());
    }

    #[test]
    fn bad_specs_are_refused_with_the_text() {
        for bad in [
            "latency.tau_s",
            "=1,2",
            "a..b=1",
            "x=",
            "x=0:1:0",
            "x=0:1:-0.1",
            "x=0:1e9:1e-3",
            "x=1,,2",
            "x=0:1",
        ] {
            let e = bad.parse::<Vary>().unwrap_err();
            assert!(e.to_string().contains(bad), "{bad}: {e}");
        }
    }
}
