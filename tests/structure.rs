//! The workspace's structure as rules a test can hold (issue 21):
//! * no cycle between modules: inside every module, its own file and its child modules (each
//!   with everything below it) import one another along a DAG; a `pub use` re-export is
//!   followed to where the item lives;
//! * no function over 100 lines outside tests and data tables.
//!
//! The sources are read as text: comments, strings and `#[cfg(test)]` items are blanked, then
//! every `use` tree and every `crate::` / `super::` / `self::` / child-module path is resolved
//! to the module file it names. Cross-crate paths need no check (cargo refuses crate cycles).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The crates' module roots: (crate directory of sources, root file).
const CRATES: &[(&str, &str)] = &[
    ("sim/src", "lib.rs"),
    ("vision/src", "lib.rs"),
    ("src", "main.rs"),
    ("python/src", "lib.rs"),
];

/// Longest function body allowed, lines from `fn` to its closing brace.
const MAX_FUNCTION_LINES: usize = 100;

/// Files that are data tables, not logic (glyph bitmaps).
const DATA_TABLES: &[&str] = &["sim/src/animation/font.rs"];

/// Source text with comments, string and char literals replaced by spaces (line breaks kept),
/// and `#[cfg(test)]` items blanked.
fn code_of(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out: Vec<char> = Vec::with_capacity(b.len());
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.extend(['/', '*'].map(blank));
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.extend(['*', '/'].map(blank));
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if let Some(end) = raw_string_end(&b, i) {
            out.extend(b[i..end].iter().map(|&c| blank(c)));
            i = end;
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                let step = if b[i] == '\\' { 2 } else { 1 };
                for k in 0..step {
                    out.push(blank(*b.get(i + k).unwrap_or(&' ')));
                }
                i += step;
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' && is_char_literal(&b, i) {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '\'' {
                let step = if b[i] == '\\' { 2 } else { 1 };
                out.extend(std::iter::repeat_n(' ', step));
                i += step;
            }
            out.push(' ');
            i += 1;
        } else {
            out.push(c);
            i += 1;
        }
    }
    let code: String = out.into_iter().collect();
    blank_test_items(&code)
}

/// End of a raw string literal (`r"..."`, `r#"..."#`, `br"..."`) starting at `i`.
fn raw_string_end(b: &[char], i: usize) -> Option<usize> {
    let prev_ident = i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_');
    if prev_ident {
        return None;
    }
    let mut j = i;
    if b.get(j) == Some(&'b') {
        j += 1;
    }
    if b.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = b[j..].iter().take_while(|&&c| c == '#').count();
    j += hashes;
    if b.get(j) != Some(&'"') {
        return None;
    }
    j += 1;
    while j < b.len() {
        if b[j] == '"'
            && b[j + 1..]
                .iter()
                .take(hashes)
                .filter(|&&c| c == '#')
                .count()
                == hashes
        {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(b.len())
}

/// Whether the `'` at `i` opens a char literal (not a lifetime or a label).
fn is_char_literal(b: &[char], i: usize) -> bool {
    matches!(
        (b.get(i + 1), b.get(i + 2)),
        (Some('\\'), _) | (Some(_), Some('\''))
    )
}

/// Blanks every item under `#[cfg(test)]` (a `mod tests { ... }`, a test-only fn or use).
fn blank_test_items(code: &str) -> String {
    let mut b: Vec<char> = code.chars().collect();
    let marker: Vec<char> = "#[cfg(test)]".chars().collect();
    let mut i = 0;
    while i + marker.len() <= b.len() {
        if b[i..i + marker.len()] != marker[..] {
            i += 1;
            continue;
        }
        let start = i;
        let mut j = i + marker.len();
        while j < b.len() && b[j] != '{' && b[j] != ';' {
            j += 1;
        }
        let end = if b.get(j) == Some(&'{') {
            matching_brace(&b, j).map_or(b.len(), |e| e + 1)
        } else {
            (j + 1).min(b.len())
        };
        for c in &mut b[start..end] {
            if *c != '\n' {
                *c = ' ';
            }
        }
        i = end;
    }
    b.into_iter().collect()
}

/// Index of the `}` that closes the `{` at `open`.
fn matching_brace(b: &[char], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (k, &c) in b.iter().enumerate().skip(open) {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(k);
                }
            }
            _ => {}
        }
    }
    None
}

/// One crate's modules: module path (`["scenario", "load"]`) -> file, and each file's code.
struct Crate {
    name: String,
    modules: BTreeMap<Vec<String>, PathBuf>,
    code: BTreeMap<Vec<String>, String>,
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rs_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

impl Crate {
    fn read(src: &str, root_file: &str) -> Self {
        let dir = Path::new(ROOT).join(src);
        let mut files = Vec::new();
        rs_files(&dir, &mut files);
        let mut modules = BTreeMap::new();
        let mut code = BTreeMap::new();
        for file in files {
            let rel = file.strip_prefix(&dir).unwrap();
            let mut parts: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            let last = parts.pop().unwrap();
            if rel == Path::new(root_file) {
                // the crate root: the empty path
            } else if last != "mod.rs" {
                parts.push(last.trim_end_matches(".rs").to_string());
            }
            let text = std::fs::read_to_string(&file).unwrap();
            code.insert(parts.clone(), code_of(&text));
            modules.insert(parts, file);
        }
        Self {
            name: src.to_string(),
            modules,
            code,
        }
    }

    /// The deepest module a path names, with the item name after it when there is one.
    fn resolve(&self, path: &[String]) -> Option<(Vec<String>, Option<String>)> {
        (0..=path.len()).rev().find_map(|n| {
            let m = path[..n].to_vec();
            self.modules
                .contains_key(&m)
                .then(|| (m, path.get(n).cloned()))
        })
    }

    /// Follows `pub use` re-exports: the module where `item` of `module` is defined.
    fn owner(&self, module: &[String], item: Option<&str>, exports: &Exports) -> Vec<String> {
        let mut at = module.to_vec();
        let mut item = item.map(str::to_string);
        for _ in 0..8 {
            let Some(name) = item.clone() else { break };
            match exports.get(&(at.clone(), name)) {
                Some((target, target_item)) => {
                    at = target.clone();
                    item = target_item.clone();
                }
                None => break,
            }
        }
        at
    }
}

type Exports = BTreeMap<(Vec<String>, String), (Vec<String>, Option<String>)>;

/// Every path a file's code names, as absolute segments, with whether it is a `pub use`.
fn paths_of(
    module: &[String],
    code: &str,
    children: &BTreeSet<String>,
) -> Vec<(Vec<String>, bool)> {
    let mut out = Vec::new();
    let tokens = tokenize(code);
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i].as_str();
        if t == "use" {
            let is_pub = i > 0 && (tokens[i - 1] == "pub" || tokens[i - 1] == ")");
            let end = (i..tokens.len())
                .find(|&k| tokens[k] == ";")
                .unwrap_or(tokens.len());
            for p in expand_use(&tokens[i + 1..end]) {
                if let Some(abs) = absolute(module, &p, children) {
                    out.push((abs, is_pub));
                }
            }
            i = end;
            continue;
        }
        let starts_path = (t == "crate" || t == "super" || t == "self" || children.contains(t))
            && tokens.get(i + 1).is_some_and(|n| n == "::")
            && (i == 0 || tokens[i - 1] != "::");
        if starts_path {
            let mut p = vec![t.to_string()];
            let mut k = i + 1;
            while tokens.get(k).is_some_and(|n| n == "::")
                && tokens.get(k + 1).is_some_and(|n| is_ident(n))
            {
                p.push(tokens[k + 1].clone());
                k += 2;
            }
            if let Some(abs) = absolute(module, &p, children) {
                out.push((abs, false));
            }
            i = k;
            continue;
        }
        i += 1;
    }
    out
}

fn is_ident(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
}

/// Identifiers, `::` and single punctuation characters.
fn tokenize(code: &str) -> Vec<String> {
    let b: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_alphanumeric() || c == '_' {
            let s = i;
            while i < b.len() && (b[i].is_alphanumeric() || b[i] == '_') {
                i += 1;
            }
            out.push(b[s..i].iter().collect());
        } else if c == ':' && b.get(i + 1) == Some(&':') {
            out.push("::".into());
            i += 2;
        } else {
            if !c.is_whitespace() {
                out.push(c.to_string());
            }
            i += 1;
        }
    }
    out
}

/// The paths of a `use` tree (`a::{b, c::d as e, *}` -> `a::b`, `a::c::d`, `a::*`).
fn expand_use(tokens: &[String]) -> Vec<Vec<String>> {
    fn tree(t: &[String], i: &mut usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
        let mut p = prefix;
        while *i < t.len() {
            match t[*i].as_str() {
                "::" => *i += 1,
                "{" => {
                    *i += 1;
                    loop {
                        tree(t, i, p.clone(), out);
                        match t.get(*i).map(String::as_str) {
                            Some(",") => *i += 1,
                            Some("}") => {
                                *i += 1;
                                return;
                            }
                            _ => return,
                        }
                        if t.get(*i).is_some_and(|x| x == "}") {
                            *i += 1;
                            return;
                        }
                    }
                }
                "," | "}" => break,
                "as" => *i += 2,
                "*" => {
                    *i += 1;
                }
                name => {
                    p.push(name.to_string());
                    *i += 1;
                }
            }
        }
        out.push(p);
    }
    let mut out = Vec::new();
    let mut i = 0;
    tree(tokens, &mut i, Vec::new(), &mut out);
    out
}

/// A path made absolute from `module`, or `None` when it leaves the crate.
fn absolute(module: &[String], p: &[String], children: &BTreeSet<String>) -> Option<Vec<String>> {
    let (mut base, rest) = match p.first().map(String::as_str) {
        Some("crate") => (Vec::new(), &p[1..]),
        Some("self") => (module.to_vec(), &p[1..]),
        Some("super") => {
            let mut base = module.to_vec();
            let mut k = 0;
            while p.get(k).is_some_and(|s| s == "super") {
                base.pop();
                k += 1;
            }
            (base, &p[k..])
        }
        Some(first) if children.contains(first) => (module.to_vec(), p),
        _ => return None,
    };
    base.extend(rest.iter().cloned());
    Some(base)
}

/// Module -> the modules its code refers to (re-exports followed).
fn module_edges(krate: &Crate) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let children_of = |m: &Vec<String>| -> BTreeSet<String> {
        krate
            .modules
            .keys()
            .filter(|k| k.len() == m.len() + 1 && k.starts_with(m))
            .map(|k| k.last().unwrap().clone())
            .collect()
    };
    let mut raw = BTreeMap::new();
    let mut exports: Exports = BTreeMap::new();
    for (m, code) in &krate.code {
        let paths = paths_of(m, code, &children_of(m));
        for (p, is_pub) in &paths {
            if let (true, Some((target, item))) = (*is_pub, krate.resolve(p)) {
                if let (Some(name), true) = (p.last(), &target != m) {
                    exports.insert((m.clone(), name.clone()), (target, item));
                }
            }
        }
        raw.insert(m.clone(), paths);
    }
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, paths) in raw {
        let set = edges.entry(m.clone()).or_default();
        for (p, _) in paths {
            if let Some((target, item)) = krate.resolve(&p) {
                let owner = krate.owner(&target, item.as_deref(), &exports);
                if owner != m {
                    set.insert(owner);
                }
            }
        }
    }
    edges
}

/// Cycles among the parts of every module: its own file and each child's subtree.
fn cycles(krate: &Crate) -> Vec<String> {
    let edges = module_edges(krate);
    let mut found = Vec::new();
    for parent in krate.modules.keys() {
        let kids: Vec<&Vec<String>> = krate
            .modules
            .keys()
            .filter(|k| k.len() == parent.len() + 1 && k.starts_with(parent))
            .collect();
        if kids.is_empty() {
            continue;
        }
        // part of `m` under `parent`: 0 = the parent's own file, i + 1 = kid i's subtree
        let part = |m: &Vec<String>| -> Option<usize> {
            if m == parent {
                return Some(0);
            }
            kids.iter().position(|k| m.starts_with(k)).map(|i| i + 1)
        };
        let n = kids.len() + 1;
        let mut adj = vec![BTreeSet::new(); n];
        for (from, tos) in &edges {
            let Some(a) = part(from) else { continue };
            for to in tos {
                if let Some(b) = part(to) {
                    if a != b {
                        adj[a].insert(b);
                    }
                }
            }
        }
        let name = |i: usize| -> String {
            let m = if i == 0 { parent } else { kids[i - 1] };
            format!("{}::{}", krate.name, m.join("::"))
        };
        if let Some(cycle) = find_cycle(&adj) {
            let names: Vec<String> = cycle.into_iter().map(name).collect();
            found.push(names.join(" -> "));
        }
    }
    found
}

/// One cycle of a directed graph, if it has any (iterative colouring DFS).
fn find_cycle(adj: &[BTreeSet<usize>]) -> Option<Vec<usize>> {
    let n = adj.len();
    let mut colour = vec![0u8; n];
    let mut parent = vec![usize::MAX; n];
    for start in 0..n {
        if colour[start] != 0 {
            continue;
        }
        let mut stack = vec![(start, adj[start].iter().copied().collect::<Vec<_>>())];
        colour[start] = 1;
        while let Some((v, rest)) = stack.last_mut() {
            let v = *v;
            match rest.pop() {
                Some(w) if colour[w] == 1 => {
                    let mut cycle = vec![w];
                    let mut x = v;
                    while x != w {
                        cycle.push(x);
                        x = parent[x];
                    }
                    cycle.push(w);
                    cycle.reverse();
                    return Some(cycle);
                }
                Some(w) if colour[w] == 0 => {
                    colour[w] = 1;
                    parent[w] = v;
                    stack.push((w, adj[w].iter().copied().collect()));
                }
                Some(_) => {}
                None => {
                    colour[v] = 2;
                    stack.pop();
                }
            }
        }
    }
    None
}

#[test]
fn no_module_imports_in_a_circle() {
    let mut all = Vec::new();
    for (src, root) in CRATES {
        all.extend(cycles(&Crate::read(src, root)));
    }
    assert!(all.is_empty(), "module cycles:\n{}", all.join("\n"));
}

/// Functions longer than the limit, `file:line name (lines)`.
fn long_functions(file: &Path, code: &str) -> Vec<String> {
    let b: Vec<char> = code.chars().collect();
    let line_at = |k: usize| b[..k].iter().filter(|&&c| c == '\n').count() + 1;
    let tokens_fn: Vec<usize> = (0..b.len().saturating_sub(3))
        .filter(|&k| {
            b[k..k + 3] == ['f', 'n', ' ']
                && (k == 0 || !(b[k - 1].is_alphanumeric() || b[k - 1] == '_'))
        })
        .collect();
    let mut out = Vec::new();
    for k in tokens_fn {
        let mut j = k;
        while j < b.len() && b[j] != '{' && b[j] != ';' {
            j += 1;
        }
        if b.get(j) != Some(&'{') {
            continue;
        }
        let Some(end) = matching_brace(&b, j) else {
            continue;
        };
        let lines = line_at(end) - line_at(k) + 1;
        if lines > MAX_FUNCTION_LINES {
            let name: String = b[k + 3..]
                .iter()
                .take_while(|c| c.is_alphanumeric() || **c == '_')
                .collect();
            out.push(format!(
                "{}:{} {name} ({lines} lines)",
                file.display(),
                line_at(k)
            ));
        }
    }
    out
}

#[test]
fn no_function_is_over_100_lines() {
    let mut files = Vec::new();
    for dir in [
        "sim/src",
        "sim/examples",
        "sim/benches",
        "vision/src",
        "src",
        "python/src",
    ] {
        let dir = Path::new(ROOT).join(dir);
        if dir.is_dir() {
            rs_files(&dir, &mut files);
        }
    }
    let mut long = Vec::new();
    for file in files {
        let rel = file.strip_prefix(ROOT).unwrap();
        if DATA_TABLES.iter().any(|t| rel == Path::new(t)) {
            continue;
        }
        let code = code_of(&std::fs::read_to_string(&file).unwrap());
        long.extend(long_functions(rel, &code));
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines:\n{}",
        long.join("\n")
    );
}

/// The reader itself, on a small text whose answer is known.
#[test]
fn the_reader_sees_paths_and_skips_comments_strings_and_tests() {
    let text = r##"
use crate::a::{b::C, d};
// use crate::z::Y;
fn f() { let s = "crate::q::W"; let r = r#"crate::q::V"#; let c = '"'; crate::e::F::new(); kid::g(); }
#[cfg(test)]
mod tests { use crate::t::T; }
"##;
    let code = code_of(text);
    let kids: BTreeSet<String> = ["kid".to_string()].into();
    let got: Vec<String> = paths_of(&["m".to_string()], &code, &kids)
        .into_iter()
        .map(|(p, _)| p.join("::"))
        .collect();
    assert_eq!(got, ["a::b::C", "a::d", "e::F::new", "m::kid::g"]);
    let mut adj = vec![BTreeSet::new(); 3];
    adj[0].insert(1);
    adj[1].insert(2);
    assert_eq!(find_cycle(&adj), None);
    adj[2].insert(0);
    assert_eq!(find_cycle(&adj).map(|c| c.len()), Some(4));
}
