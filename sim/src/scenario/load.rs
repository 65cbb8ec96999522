//! Reading a scenario file, applying `--set dotted.key=value` overrides, and locating keys in
//! the original text so that errors can name their line.

use super::error::{Origin, ScenarioError};
use super::raw::ScenarioFile;
use crate::control::LawRegistry;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;
use toml_edit::{DocumentMut, ImDocument, Item, Value};
use vision::registry::Registry;

/// One `dotted.key=value` override. The value is parsed as a TOML value (`3`, `0.5`, `"pi"`,
/// `[1, 2, 0]`, `true`); anything that is not valid TOML is taken as a bare string, so
/// `--set outer.law=look_at` works without quotes.
#[derive(Debug, Clone)]
pub struct Override {
    pub key: String,
    pub value: Value,
    /// The text as the user wrote it, for error messages.
    pub text: String,
}

impl Override {
    /// An override from a key and an already-typed value (used by sweeps and Monte Carlo).
    pub fn new(key: &str, value: Value) -> Self {
        let text = format!("{key}={value}");
        Self {
            key: key.to_string(),
            value,
            text,
        }
    }
}

/// Longest `--set` key, bytes. The deepest key of the schema
/// (`monte_carlo.vary."axes.pan.dc_motor.r_ohm".max`) has 45.
pub const MAX_KEY_BYTES: usize = 256;

/// Most dotted segments in a `--set` key (the schema's deepest has 5; quoted segments count
/// as one).
pub const MAX_KEY_SEGMENTS: usize = 16;

/// Checks an override key's length and depth, so that nothing downstream (the TOML edit, the
/// document's text) grows with a user's key beyond a fixed size.
fn check_key_size(key: &str) -> Result<(), String> {
    if key.len() > MAX_KEY_BYTES {
        return Err(format!(
            "the key has {} bytes; at most {MAX_KEY_BYTES} are allowed",
            key.len()
        ));
    }
    let depth = segments(key).len();
    if depth > MAX_KEY_SEGMENTS {
        return Err(format!(
            "the key has {depth} dotted parts; at most {MAX_KEY_SEGMENTS} are allowed"
        ));
    }
    Ok(())
}

impl FromStr for Override {
    type Err = ScenarioError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = |message: &str| ScenarioError::BadOverride {
            text: text.to_string(),
            message: message.to_string(),
        };
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| bad("expected dotted.key=value"))?;
        let key = key.trim();
        check_key_size(key).map_err(|m| bad(&m))?;
        if key.is_empty() || key.split('.').any(|s| s.trim().is_empty()) {
            return Err(bad("the key must be a dotted path like axes.pan.kc"));
        }
        let value_text = value.trim();
        let value = value_text
            .parse::<Value>()
            .unwrap_or_else(|_| Value::from(value_text));
        Ok(Self {
            key: key.to_string(),
            value,
            text: text.to_string(),
        })
    }
}

/// A parsed scenario file that can be built many times with different overrides (sweeps and
/// Monte Carlo batches build one scenario per point from the same source).
#[derive(Debug, Clone)]
pub struct ScenarioSource {
    path: PathBuf,
    doc: DocumentMut,
    spans: ImDocument<String>,
    /// Stage kinds `[[vision.stages]]` may name: the built-in ones unless the caller added
    /// its own ([`Self::with_stage_registry`]).
    registry: Arc<Registry>,
    /// Law kinds `[outer] law` may name ([`Self::with_law_registry`]).
    laws: Arc<LawRegistry>,
}

/// One step of a dotted key: `stages[2]` is the table `stages`, element 2. A step in double
/// quotes is one key even with dots in it, as in TOML: `monte_carlo.vary."axes.pan.km".std`.
fn segments(key: &str) -> Vec<(&str, Option<usize>)> {
    fn segment(seg: &str) -> (&str, Option<usize>) {
        let seg = seg.trim();
        if let Some(inner) = seg.strip_prefix('"').and_then(|s| s.strip_suffix('"')) {
            return (inner, None);
        }
        match seg.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
            None => (seg, None),
        }
    }
    let mut out = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, ch) in key.char_indices() {
        match ch {
            '"' => quoted = !quoted,
            '.' if !quoted => {
                out.push(segment(&key[start..i]));
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(segment(&key[start..]));
    out
}

impl ScenarioSource {
    /// Reads and parses a scenario file (syntax only; the schema is checked by [`Self::build`]).
    pub fn read(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(path, text)
    }

    /// Parses scenario text that claims to come from `path`.
    pub fn parse(path: &Path, text: String) -> Result<Self, ScenarioError> {
        let spans = ImDocument::parse(text.clone()).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(&text, s.start)).unwrap_or((1, 1));
            ScenarioError::Syntax {
                path: path.to_path_buf(),
                line,
                column,
                message: e.message().to_string(),
            }
        })?;
        let doc = spans.clone().into_mut();
        Ok(Self {
            path: path.to_path_buf(),
            doc,
            spans,
            registry: Arc::new(Registry::builtin()),
            laws: Arc::new(LawRegistry::builtin()),
        })
    }

    /// Lets the scenario's `[[vision.stages]]` use stage kinds registered outside the vision
    /// crate (start from `Registry::builtin()` and `register` your own).
    pub fn with_stage_registry(mut self, registry: Arc<Registry>) -> Self {
        self.registry = registry;
        self
    }

    /// The stage kinds this source's scenarios may use.
    pub fn stage_registry(&self) -> &Arc<Registry> {
        &self.registry
    }

    /// Lets `[outer] law` name law kinds registered outside this crate (start from
    /// `LawRegistry::builtin()` and `register` your own).
    pub fn with_law_registry(mut self, laws: Arc<LawRegistry>) -> Self {
        self.laws = laws;
        self
    }

    /// The law kinds this source's scenarios may use.
    pub fn law_registry(&self) -> &Arc<LawRegistry> {
        &self.laws
    }

    /// The file this source was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file with `overrides` applied, as its raw types (not yet validated: see
    /// [`Self::build`] in `validate.rs`).
    pub(crate) fn raw_with(&self, overrides: &[Override]) -> Result<ScenarioFile, ScenarioError> {
        let mut doc = self.doc.clone();
        for o in overrides {
            drop_variant_keys(&mut doc, o, overrides);
            set_path(&mut doc, o)?;
        }
        inherit_camera_axes(&mut doc);
        let text = doc.to_string();
        let de = toml::Deserializer::new(&text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            let key = dotted_path(e.path());
            let message = e.inner().message().trim().to_string();
            self.invalid(overrides, &key, message)
        })
    }

    /// An `Invalid` error for `key`, located in the file or attributed to an override.
    pub(crate) fn invalid(
        &self,
        overrides: &[Override],
        key: &str,
        message: String,
    ) -> ScenarioError {
        let key = if key == "." {
            String::new()
        } else {
            key.to_string()
        };
        // An unknown key an override introduced is reported at its parent table
        // (`unknown field `x``): the override that names that parent's child `x` made it.
        let unknown = message
            .strip_prefix("unknown field `")
            .and_then(|m| m.split_once('`'))
            .map(|(name, _)| name);
        let from_override = overrides.iter().rev().find(|o| {
            key == o.key
                || key.starts_with(&format!("{}.", o.key))
                || key.starts_with(&format!("{}[", o.key))
                || (!key.is_empty() && o.key.starts_with(&format!("{key}.")))
                || unknown.is_some_and(|name| introduces(&o.key, &key, name))
        });
        let origin = match from_override {
            Some(o) => Origin::Override {
                text: o.text.clone(),
            },
            None => Origin::File {
                path: self.path.clone(),
                line: self.line_of(&key),
            },
        };
        ScenarioError::Invalid {
            origin,
            key: if key.is_empty() {
                "(top level)".into()
            } else {
                key
            },
            message,
        }
    }

    /// Line (1-based) of the deepest part of `key` present in the original file.
    fn line_of(&self, key: &str) -> Option<usize> {
        let text = self.spans.raw();
        let mut table = self.spans.as_table() as &dyn toml_edit::TableLike;
        let mut best = None;
        if key.is_empty() {
            return None;
        }
        for (name, index) in segments(key) {
            let Some((k, item)) = table.get_key_value(name) else {
                break;
            };
            best = k.span().or_else(|| item.span()).or(best);
            let item = match (item, index) {
                (Item::ArrayOfTables(a), Some(i)) => match a.get(i) {
                    Some(t) => {
                        best = t.span().or(best);
                        table = t;
                        continue;
                    }
                    None => break,
                },
                (item, _) => item,
            };
            match item.as_table_like() {
                Some(t) => table = t,
                None => break,
            }
        }
        best.map(|s| line_col(text, s.start).0)
    }
}

/// Whether the override key `o_key` names the child `name` of the table at `parent` (the
/// top level when `parent` is empty).
fn introduces(o_key: &str, parent: &str, name: &str) -> bool {
    let o = segments(o_key);
    let p = if parent.is_empty() {
        Vec::new()
    } else {
        segments(parent)
    };
    o.len() > p.len() && o.iter().zip(&p).all(|(a, b)| a.0 == b.0) && o[p.len()].0 == name
}

/// A serde path as a dotted key, with map keys that hold dots quoted as TOML quotes them
/// (`monte_carlo.vary."axes.pan.km".std`), so the key can be located in the file.
fn dotted_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        let text = match segment {
            Segment::Map { key } if key.contains('.') => format!("\"{key}\""),
            other => other.to_string(),
        };
        if !out.is_empty() && !matches!(segment, Segment::Seq { .. }) {
            out.push('.');
        }
        out.push_str(&text);
    }
    if out.is_empty() {
        ".".into()
    } else {
        out
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

/// Keys that belong to one variant of a `kind`-like switch. When an override changes the
/// switch, the file's keys of the old variant are dropped (unless overridden too), so that
/// `--set latency.kind=trace --set latency.path=run/frames.csv` works on a file written for
/// `kind = "fixed"`. `None`: every other key of the table belongs to the variant.
const VARIANT_KEYS: &[(&str, Option<&[&str]>)] = &[
    (
        "latency.kind",
        Some(&["tau_s", "sigma", "min_s", "max_s", "path"]),
    ),
    ("object.trajectory.kind", None),
    ("scene.background.kind", None),
    ("drive", Some(&["km", "tm_s", "dc_motor"])),
];

fn drop_variant_keys(doc: &mut DocumentMut, o: &Override, all: &[Override]) {
    let Some((table_key, switch)) = o.key.rsplit_once('.') else {
        return;
    };
    let Some((_, keys)) = VARIANT_KEYS
        .iter()
        .find(|(k, _)| *k == o.key || (!k.contains('.') && *k == switch))
    else {
        return;
    };
    let mut table: &mut dyn toml_edit::TableLike = doc.as_table_mut();
    for name in table_key.split('.') {
        match table.get_mut(name).and_then(Item::as_table_like_mut) {
            Some(t) => table = t,
            None => return,
        }
    }
    let names: Vec<String> = table.iter().map(|(k, _)| k.to_string()).collect();
    for name in names {
        let belongs = match keys {
            Some(keys) => keys.contains(&name.as_str()),
            None => name != switch,
        };
        let full = format!("{table_key}.{name}");
        if belongs && !all.iter().any(|x| x.key == full) {
            table.remove(&name);
        }
    }
}

/// The axis tables of an independent head's cameras: each `[cameras.SIDE.axes.AXIS]` is the
/// shared `[axes.AXIS]` with the camera's keys written over it (a camera that changes `drive`
/// drops the shared drive's keys it does not give itself). Done on the document, after the
/// overrides, so that `--set axes.pan.kc=2` reaches both cameras unless one sets its own.
fn inherit_camera_axes(doc: &mut DocumentMut) {
    let Some(shared) = doc.get("axes").and_then(Item::as_table_like) else {
        return;
    };
    let shared: Vec<(String, toml_edit::Table)> = ["pan", "tilt", "zoom"]
        .iter()
        .filter_map(|name| {
            let t = shared.get(name)?.as_table_like()?;
            let mut table = toml_edit::Table::new();
            for (k, v) in t.iter() {
                table.insert(k, v.clone());
            }
            Some((name.to_string(), table))
        })
        .collect();
    let Some(cameras) = doc.get_mut("cameras").and_then(Item::as_table_like_mut) else {
        return;
    };
    for side in ["left", "right"] {
        let Some(camera) = cameras.get_mut(side).and_then(Item::as_table_like_mut) else {
            continue;
        };
        let axes = camera
            .entry("axes")
            .or_insert_with(|| Item::Table(toml_edit::Table::new()));
        let Some(axes) = axes.as_table_like_mut() else {
            continue; // not a table: reported by the schema
        };
        for (name, base) in &shared {
            let own = axes
                .entry(name)
                .or_insert_with(|| Item::Table(toml_edit::Table::new()));
            let Some(own) = own.as_table_like_mut() else {
                continue;
            };
            let drive_changed = own.contains_key("drive");
            for (k, v) in base.iter() {
                let of_shared_drive = ["km", "tm_s", "dc_motor"].contains(&k);
                let own_or_dropped = own.contains_key(k) || (drive_changed && of_shared_drive);
                if !own_or_dropped {
                    own.insert(k, v.clone());
                }
            }
        }
    }
}

fn set_path(doc: &mut DocumentMut, o: &Override) -> Result<(), ScenarioError> {
    let bad = |message: String| ScenarioError::BadOverride {
        text: o.text.clone(),
        message,
    };
    // Overrides made in code (`Override::new`, sweeps, Monte Carlo) pass here too.
    check_key_size(&o.key).map_err(bad)?;
    let segs = segments(&o.key);
    let Some((last, parents)) = segs.split_last() else {
        return Err(bad("the key must be a dotted path like axes.pan.kc".into()));
    };
    let mut table: &mut dyn toml_edit::TableLike = doc.as_table_mut();
    for (i, (name, index)) in parents.iter().enumerate() {
        let so_far = || o.key.split('.').take(i + 1).collect::<Vec<_>>().join(".");
        let item = table
            .entry(name)
            .or_insert_with(|| Item::Table(toml_edit::Table::new()));
        let item = match index {
            Some(n) => match item {
                Item::ArrayOfTables(a) => {
                    let len = a.len();
                    a.get_mut(*n).ok_or_else(|| {
                        bad(format!(
                            "`{}` has {len} entries; index {n} is out of range",
                            so_far()
                        ))
                    })? as &mut dyn toml_edit::TableLike
                }
                _ => return Err(bad(format!("`{name}` is not an array of tables"))),
            },
            None => item
                .as_table_like_mut()
                .ok_or_else(|| bad(format!("`{}` is a value, not a table", so_far())))?,
        };
        table = item;
    }
    let Some(n) = last.1 else {
        table.insert(last.0, Item::Value(o.value.clone()));
        return Ok(());
    };
    // One element of an array value (`cameras.left.position_m[0]`: a Monte Carlo draw of one
    // coordinate), the array as written in the file.
    let array = table
        .get_mut(last.0)
        .and_then(|item| item.as_array_mut())
        .ok_or_else(|| {
            bad(format!(
                "`{}` is not an array written in the file: only an array value's element can \
                 be indexed",
                o.key.split('[').next().unwrap_or(&o.key)
            ))
        })?;
    let len = array.len();
    let element = array.get_mut(n).ok_or_else(|| {
        bad(format!(
            "`{}` has {len} elements; index {n} is out of range",
            last.0
        ))
    })?;
    *element = o.value.clone();
    Ok(())
}
