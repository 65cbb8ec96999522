//! `report.html`: one self-contained page per result of `run`, `sweep`, `batch` and
//! `analyze`, written next to the result's other files.
//!
//! Built in two steps, "compute a value, then render it": each command's module ([`run`],
//! [`sweep`], [`batch`], [`analyze`]) turns its typed result into a [`Page`] (sections of
//! paragraphs, tables, figures, collapsible blocks and commands); [`Page::render`] turns a
//! page into HTML, escaping every piece of text it inserts. The only markup inserted as is
//! is the SVG of a figure, which comes from [`crate::plot`] (plotters escapes its text) and
//! is checked to be one `<svg>` element without scripts or external references.
//!
//! The page needs nothing but itself: CSS in a `<style>` element, plots as inline SVG, no
//! JavaScript, no network, no link to another file. `animation.gif` (drawn by a later
//! `--animate`) is embedded as a `data:` URI when it exists and is at most
//! [`ANIMATION_EMBED_MAX`] bytes; a larger one is named, not linked, so the page stays one
//! file (see `docs/reports.md`).

pub mod analyze;
pub mod batch;
pub mod run;
pub mod sweep;

use crate::plot::Figure;
use crate::SimError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// File name of the page in a result directory.
pub const FILE_NAME: &str = "report.html";

/// Largest `animation.gif` embedded in the page, bytes (its base64 is 4/3 of that).
pub const ANIMATION_EMBED_MAX: u64 = 8 * 1024 * 1024;

/// A whole page.
#[derive(Debug, Clone, PartialEq)]
pub struct Page {
    /// `<title>` and the heading.
    pub title: String,
    /// A line under the heading (command, scenario).
    pub subtitle: String,
    pub sections: Vec<Section>,
}

/// A section with a heading and an `id` (the table of contents links to it).
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub id: String,
    pub heading: String,
    pub blocks: Vec<Block>,
}

impl Section {
    pub fn new(id: &str, heading: &str, blocks: Vec<Block>) -> Self {
        Self {
            id: id.into(),
            heading: heading.into(),
            blocks,
        }
    }
}

/// The content of a section.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A paragraph of plain text.
    Text(String),
    /// A bulleted list of plain text.
    List(Vec<String>),
    Table(Table),
    /// A figure: inline SVG with a caption and the names of its files.
    Figure(FigureBlock),
    /// Preformatted text (a scenario, a command).
    Code(String),
    /// A collapsible block: `<details>` with a summary line, closed by default.
    Details {
        summary: String,
        body: Vec<Block>,
    },
    /// An embedded image (`data:` URI), e.g. the animation.
    Image {
        alt: String,
        mime: &'static str,
        data: Vec<u8>,
    },
}

/// A table: a header row and rows of cells, numbers right-aligned.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub caption: Option<String>,
    pub header: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

/// One table cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub text: String,
    pub kind: CellKind,
}

/// How a cell is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    Text,
    /// Right-aligned, tabular figures.
    Number,
    /// A verdict that is fine (green).
    Good,
    /// A verdict that is not (red).
    Bad,
}

impl Cell {
    pub fn text(t: impl Into<String>) -> Self {
        Self {
            text: t.into(),
            kind: CellKind::Text,
        }
    }
    pub fn num(t: impl Into<String>) -> Self {
        Self {
            text: t.into(),
            kind: CellKind::Number,
        }
    }
    /// "yes" (good) or "no" (bad).
    pub fn yes_no(b: bool) -> Self {
        Self::verdict(if b { "yes" } else { "no" }, b)
    }
    pub fn verdict(t: impl Into<String>, good: bool) -> Self {
        Self {
            text: t.into(),
            kind: if good { CellKind::Good } else { CellKind::Bad },
        }
    }
}

/// A figure as placed on a page.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureBlock {
    pub caption: String,
    /// One `<svg>` element, checked by [`FigureBlock::new`].
    svg: String,
    /// Names of the figure's files in the result directory (PNG, SVG).
    pub files: Vec<String>,
}

/// Why an SVG cannot go into a page.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SvgError {
    #[error("not a single <svg> element")]
    NotSvg,
    #[error("it holds {0}, which a self-contained page does not allow")]
    Forbidden(&'static str),
}

impl FigureBlock {
    /// Checks `svg`: one `<svg>` element (an XML prolog is dropped), no script, no foreign
    /// object, no reference to another resource.
    pub fn new(caption: String, svg: &str, files: Vec<String>) -> Result<Self, SvgError> {
        let mut s = svg.trim();
        if s.starts_with("<?xml") {
            s = s.split_once("?>").map_or("", |(_, rest)| rest).trim();
        }
        if !s.starts_with("<svg") || !s.ends_with("</svg>") || s.matches("<svg").count() != 1 {
            return Err(SvgError::NotSvg);
        }
        let lower = s.to_ascii_lowercase();
        for (needle, what) in [
            ("<script", "a script"),
            ("<foreignobject", "a foreign object"),
            ("<image", "an image reference"),
            ("href=", "a link"),
            (" on", "an event handler"),
            ("url(", "a url()"),
        ] {
            let hit = if needle == " on" {
                has_event_attribute(&lower)
            } else {
                lower.contains(needle)
            };
            if hit {
                return Err(SvgError::Forbidden(what));
            }
        }
        Ok(Self {
            caption,
            svg: s.to_string(),
            files,
        })
    }

    /// From what [`crate::plot::draw`] wrote: the SVG text and the two file names.
    pub fn from_figure(caption: impl Into<String>, f: &Figure) -> Result<Self, SvgError> {
        let name = |p: &Path| {
            p.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        };
        Self::new(
            caption.into(),
            &f.svg,
            vec![name(&f.png), name(&f.svg_path)],
        )
    }

    pub fn svg(&self) -> &str {
        &self.svg
    }
}

/// Whether `lower` has an attribute like ` onload=` (an event handler).
fn has_event_attribute(lower: &str) -> bool {
    lower.match_indices(" on").any(|(i, _)| {
        let rest = &lower[i + 3..];
        let n = rest.bytes().take_while(u8::is_ascii_lowercase).count();
        n > 0 && rest[n..].trim_start().starts_with('=')
    })
}

/// Escapes text for HTML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            // control characters other than tab and line breaks are parse errors in HTML
            c if c.is_control() && !matches!(c, '\n' | '\t') => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// Quotes one argument for a POSIX shell: as is when it holds only safe characters, else in
/// single quotes (a single quote inside written `'\''`).
pub fn shell_quote(arg: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%^".contains(c);
    if !arg.is_empty() && arg.chars().all(safe) {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', "'\\''"))
    }
}

/// The command line a result was made with.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Invocation {
    /// The arguments after the program name.
    pub args: Vec<String>,
    /// The working directory the relative paths in `args` refer to.
    pub cwd: Option<PathBuf>,
}

impl Invocation {
    /// `argv` as given to the process: the program name first (replaced by `avsim` in the
    /// page), then the arguments.
    pub fn from_argv(argv: impl IntoIterator<Item = String>, cwd: Option<PathBuf>) -> Self {
        Self {
            args: argv.into_iter().skip(1).collect(),
            cwd,
        }
    }

    /// `avsim ARGS...`, each argument re-quoted for a POSIX shell; `None` if not recorded.
    pub fn shell(&self) -> Option<String> {
        if self.args.is_empty() {
            return None;
        }
        let mut s = String::from("avsim");
        for a in &self.args {
            s.push(' ');
            s.push_str(&shell_quote(a));
        }
        Some(s)
    }

    /// `cd DIR && avsim ...` when the directory is known.
    pub fn shell_in_dir(&self) -> Option<String> {
        let cmd = self.shell()?;
        Some(match &self.cwd {
            Some(d) => format!("cd {} && {cmd}", shell_quote(&d.to_string_lossy())),
            None => cmd,
        })
    }

    /// Flattened for storage: `[cwd or "", args...]`.
    pub fn into_args(self) -> Vec<String> {
        let mut v = vec![self
            .cwd
            .map_or(String::new(), |d| d.to_string_lossy().into_owned())];
        v.extend(self.args);
        v
    }

    /// The inverse of [`Invocation::into_args`].
    pub fn from_stored(stored: &[String]) -> Self {
        match stored.split_first() {
            None => Self::default(),
            Some((cwd, args)) => Self {
                args: args.to_vec(),
                cwd: (!cwd.is_empty()).then(|| PathBuf::from(cwd)),
            },
        }
    }
}

/// The "Reproduce" section: the command given, re-quoted, and further commands with what
/// they do.
/// The "Scenario" section of a single-scenario page: where it came from and the resolved
/// scenario, collapsed.
pub fn resolved_scenario_section(scenario: &crate::scenario::Scenario) -> Section {
    Section::new(
        "scenario",
        "Scenario",
        vec![
            Block::Text(format!(
                "From {}, with the --set overrides applied and every default filled in.",
                scenario.source_path.display()
            )),
            Block::Details {
                summary: "resolved scenario (TOML)".into(),
                body: vec![Block::Code(scenario_text(&scenario.resolved))],
            },
        ],
    )
}

pub fn commands_section(inv: &Invocation, extra: Vec<(String, String)>) -> Section {
    let mut blocks = Vec::new();
    match inv.shell_in_dir() {
        Some(cmd) => {
            blocks.push(Block::Text(
                "The command that made this result (arguments re-quoted for a POSIX shell):".into(),
            ));
            blocks.push(Block::Code(cmd));
        }
        None => blocks.push(Block::Text(
            "The command line was not recorded (the result was made through the library).".into(),
        )),
    }
    for (what, cmd) in extra {
        blocks.push(Block::Text(what));
        blocks.push(Block::Code(cmd));
    }
    Section {
        id: "reproduce".into(),
        heading: "Reproduce".into(),
        blocks,
    }
}

/// A scenario as TOML text (JSON if it has no TOML form).
pub fn scenario_text<T: serde::Serialize>(value: &T) -> String {
    match toml::to_string_pretty(value) {
        Ok(t) => t,
        Err(_) => serde_json::to_string_pretty(value).unwrap_or_default(),
    }
}

/// The figures as blocks; one that cannot be placed becomes a sentence saying why.
pub fn figure_blocks(figures: &[(String, &Figure)]) -> Vec<Block> {
    figures
        .iter()
        .map(
            |(caption, f)| match FigureBlock::from_figure(caption.clone(), f) {
                Ok(b) => Block::Figure(b),
                Err(e) => Block::Text(format!("{}: not shown ({e})", f.svg_path.display())),
            },
        )
        .collect()
}

/// The animation block if the run drew one into `dir` ([`crate::animation::written_in`]):
/// embedded when small enough, else named (see the module docs).
pub fn animation_block(dir: &Path) -> Option<Block> {
    let name = crate::animation::written_in(dir)?;
    let path = dir.join(name);
    let len = std::fs::metadata(&path).ok()?.len();
    if len > ANIMATION_EMBED_MAX {
        return Some(Block::Text(format!(
            "{name} ({:.1} MB) is beside this page; it is larger than the {} MB embedded here.",
            len as f64 / 1e6,
            ANIMATION_EMBED_MAX / (1024 * 1024)
        )));
    }
    let data = std::fs::read(&path).ok()?;
    if !data.starts_with(b"GIF8") {
        return Some(Block::Text(format!(
            "{name} is beside this page but is not a GIF; not embedded."
        )));
    }
    Some(Block::Image {
        alt: format!("animation of the run ({name})"),
        mime: "image/gif",
        data,
    })
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(A[(n >> 18) as usize & 63] as char);
        out.push(A[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;\
margin:0 auto;max-width:1400px;padding:0 1.5rem 3rem;color:#1a1a1a;line-height:1.45}\
header{border-bottom:1px solid #ccc;margin-bottom:1rem}\
h1{font-size:1.6rem;margin:1.2rem 0 .2rem}h2{font-size:1.25rem;margin-top:2rem;\
border-bottom:1px solid #eee}.sub{color:#555;margin:.2rem 0 .6rem}\
nav a{margin-right:1rem}\
table{border-collapse:collapse;margin:.6rem 0 1rem;font-size:.92rem}\
caption{text-align:left;font-weight:600;padding:.2rem 0}\
th,td{border:1px solid #ddd;padding:.25rem .55rem;text-align:left;vertical-align:top}\
th{background:#f4f4f4}td.num{text-align:right;font-variant-numeric:tabular-nums;\
white-space:nowrap}td.good{color:#1b7a1b;font-weight:600}td.bad{color:#b81d1d;\
font-weight:600}\
figure{margin:1rem 0 2rem}figure svg{max-width:100%;height:auto;display:block;\
border:1px solid #eee}figcaption{color:#444;font-size:.92rem;margin-top:.3rem}\
pre{background:#f6f6f6;border:1px solid #e2e2e2;padding:.6rem .8rem;overflow-x:auto;\
font-size:.85rem;white-space:pre-wrap;word-break:break-all}\
details{margin:.5rem 0}summary{cursor:pointer;font-weight:600}\
footer{margin-top:3rem;color:#777;font-size:.85rem}\
img.anim{max-width:100%;image-rendering:pixelated;border:1px solid #eee}";

impl Page {
    /// The HTML document.
    pub fn render(&self) -> String {
        let mut h = String::with_capacity(64 * 1024);
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<header>\n\
             <h1>{}</h1>\n<p class=\"sub\">{}</p>\n<nav>",
            escape(&self.title),
            escape(&self.title),
            escape(&self.subtitle)
        );
        for s in &self.sections {
            let _ = write!(
                h,
                "<a href=\"#{}\">{}</a>",
                escape(&s.id),
                escape(&s.heading)
            );
        }
        h.push_str("</nav>\n</header>\n<main>\n");
        for s in &self.sections {
            let _ = writeln!(
                h,
                "<section id=\"{}\">\n<h2>{}</h2>",
                escape(&s.id),
                escape(&s.heading)
            );
            for b in &s.blocks {
                render_block(&mut h, b);
            }
            h.push_str("</section>\n");
        }
        let _ = write!(
            h,
            "</main>\n<footer>Written by avsim {}. This page is self-contained: plots are \
             inline SVG, nothing is loaded from elsewhere.</footer>\n</body>\n</html>\n",
            escape(env!("CARGO_PKG_VERSION"))
        );
        h
    }
}

fn render_block(h: &mut String, b: &Block) {
    match b {
        Block::Text(t) => {
            let _ = writeln!(h, "<p>{}</p>", escape(t));
        }
        Block::List(items) => {
            h.push_str("<ul>\n");
            for i in items {
                let _ = writeln!(h, "<li>{}</li>", escape(i));
            }
            h.push_str("</ul>\n");
        }
        Block::Code(t) => {
            let _ = writeln!(h, "<pre><code>{}</code></pre>", escape(t));
        }
        Block::Table(t) => render_table(h, t),
        Block::Figure(f) => {
            let _ = writeln!(
                h,
                "<figure>\n{}\n<figcaption>{}{}</figcaption>\n</figure>",
                f.svg,
                escape(&f.caption),
                if f.files.is_empty() {
                    String::new()
                } else {
                    format!(" (files: {})", escape(&f.files.join(", ")))
                }
            );
        }
        Block::Details { summary, body } => {
            let _ = writeln!(h, "<details>\n<summary>{}</summary>", escape(summary));
            for b in body {
                render_block(h, b);
            }
            h.push_str("</details>\n");
        }
        Block::Image { alt, mime, data } => {
            let _ = writeln!(
                h,
                "<p><img class=\"anim\" alt=\"{}\" src=\"data:{};base64,{}\"></p>",
                escape(alt),
                escape(mime),
                base64(data)
            );
        }
    }
}

fn render_table(h: &mut String, t: &Table) {
    h.push_str("<table>\n");
    if let Some(c) = &t.caption {
        let _ = writeln!(h, "<caption>{}</caption>", escape(c));
    }
    if !t.header.is_empty() {
        h.push_str("<thead><tr>");
        for c in &t.header {
            let _ = write!(h, "<th>{}</th>", escape(c));
        }
        h.push_str("</tr></thead>\n");
    }
    h.push_str("<tbody>\n");
    for row in &t.rows {
        h.push_str("<tr>");
        for c in row {
            let class = match c.kind {
                CellKind::Text => "",
                CellKind::Number => " class=\"num\"",
                CellKind::Good => " class=\"good\"",
                CellKind::Bad => " class=\"bad\"",
            };
            let _ = write!(h, "<td{class}>{}</td>", escape(&c.text));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table>\n");
}

/// Writes `dir/report.html` (to a temporary name, then renamed) and returns its path.
pub fn write(dir: &Path, page: &Page) -> Result<PathBuf, SimError> {
    let path = dir.join(FILE_NAME);
    crate::atomic::write(&path, page.render())?;
    Ok(path)
}

/// A two-column table of name and value.
pub fn key_values(caption: Option<&str>, rows: Vec<(&str, Cell)>) -> Table {
    Table {
        caption: caption.map(str::to_string),
        header: vec!["quantity".into(), "value".into()],
        rows: rows
            .into_iter()
            .map(|(k, v)| vec![Cell::text(k), v])
            .collect(),
    }
}

/// `v` with `prec` decimals and a unit, or `-`.
pub fn fmt_opt(v: Option<f64>, prec: usize, unit: &str) -> String {
    match v {
        Some(v) if v.is_finite() => {
            if unit.is_empty() {
                format!("{v:.prec$}")
            } else {
                format!("{v:.prec$} {unit}")
            }
        }
        Some(v) if v.is_infinite() => "infinite".into(),
        _ => "-".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_quotes_and_control_characters() {
        assert_eq!(
            escape("<a href=\"x\">Tom & 'Jerry'</a>\u{1}"),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; &#39;Jerry&#39;&lt;/a&gt;\u{FFFD}"
        );
        assert_eq!(escape("line\nnext\ttab"), "line\nnext\ttab");
    }

    #[test]
    fn shell_quoting_round_trips_through_a_posix_shell_s_rules() {
        assert_eq!(shell_quote("scenarios/a.toml"), "scenarios/a.toml");
        assert_eq!(
            shell_quote("latency.tau_s=0:1.2:0.05"),
            "latency.tau_s=0:1.2:0.05"
        );
        assert_eq!(
            shell_quote("head.position_m=[0,0,1.5]"),
            "'head.position_m=[0,0,1.5]'"
        );
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("a b"), "'a b'");
        let inv = Invocation::from_argv(
            [
                "/x/target/release/avsim",
                "run",
                "my file.toml",
                "--set",
                "name=a;b",
            ]
            .map(String::from),
            Some(PathBuf::from("/work/dir")),
        );
        assert_eq!(
            inv.shell().unwrap(),
            "avsim run 'my file.toml' --set 'name=a;b'"
        );
        assert_eq!(
            inv.shell_in_dir().unwrap(),
            "cd /work/dir && avsim run 'my file.toml' --set 'name=a;b'"
        );
        assert_eq!(Invocation::from_stored(&inv.clone().into_args()), inv);
        assert_eq!(Invocation::from_stored(&[]).shell(), None);
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn figures_refuse_scripts_links_and_other_markup() {
        let ok = "<svg width=\"10\" height=\"10\" xmlns=\"http://www.w3.org/2000/svg\">\n<text>on top</text></svg>";
        assert!(FigureBlock::new("c".into(), ok, vec![]).is_ok());
        let prolog = format!("<?xml version=\"1.0\"?>\n{ok}");
        assert_eq!(
            FigureBlock::new("c".into(), &prolog, vec![]).unwrap().svg(),
            ok
        );
        for bad in [
            "<svg><script>alert(1)</script></svg>",
            "<svg><image href=\"http://x/y.png\"/></svg>",
            "<svg><a xlink:href=\"x\">a</a></svg>",
            "<svg onload=\"x()\"></svg>",
            "<div></div>",
            "<svg></svg><svg></svg>",
        ] {
            assert!(FigureBlock::new("c".into(), bad, vec![]).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_page_escapes_everything_it_inserts() {
        let page = Page {
            title: "<run> & co".into(),
            subtitle: "\"quoted\"".into(),
            sections: vec![Section {
                id: "s\"x".into(),
                heading: "<h>".into(),
                blocks: vec![
                    Block::Text("<script>alert(1)</script>".into()),
                    Block::Table(Table {
                        caption: Some("<c>".into()),
                        header: vec!["<th>".into()],
                        rows: vec![vec![Cell::num("1 < 2")]],
                    }),
                    Block::Details {
                        summary: "<s>".into(),
                        body: vec![Block::Code("a = \"<b>\"".into())],
                    },
                    Block::List(vec!["<li>".into()]),
                ],
            }],
        };
        let html = page.render();
        assert!(!html.contains("<script"), "{html}");
        assert!(!html.contains("<run>") && !html.contains("<h>") && !html.contains("<c>"));
        assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
        assert!(html.contains("<section id=\"s&quot;x\">"));
        assert!(html.contains("<td class=\"num\">1 &lt; 2</td>"));
        assert!(html.starts_with("<!DOCTYPE html>"));
    }

    #[test]
    fn a_small_animation_is_embedded_and_a_missing_one_is_left_out() {
        let dir = std::env::temp_dir().join(format!("avsim-anim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let _ = std::fs::remove_file(dir.join("animation.gif"));
        assert!(animation_block(&dir).is_none());
        // the smallest valid GIF: a 1x1 image
        let gif: &[u8] = b"GIF89a\x01\x00\x01\x00\x80\x00\x00\x00\x00\x00\xff\xff\xff!\xf9\x04\x01\x00\x00\x00\x00,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02D\x01\x00;";
        std::fs::write(dir.join("animation.gif"), gif).unwrap();
        let b = animation_block(&dir).unwrap();
        let mut html = String::new();
        render_block(&mut html, &b);
        assert!(html.contains(&format!("src=\"data:image/gif;base64,{}\"", base64(gif))));
        std::fs::write(dir.join("animation.gif"), b"not a gif").unwrap();
        assert!(matches!(animation_block(&dir), Some(Block::Text(_))));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
