//! `report.html` of `run`, `analyze`, `sweep` and `batch`: it exists, parses as HTML5
//! without errors, loads nothing from elsewhere (no script, no external or file reference:
//! every `src`/`href` is a fragment or a `data:` URI), has the expected sections with
//! inline SVG plots, escapes what it shows, and gives the command re-quoted. Every PNG plot
//! has its SVG beside it.

mod common;

use common::{avsim, out_dir, stderr};
use scraper::{Html, Selector};
use std::path::Path;

fn sel(s: &str) -> Selector {
    Selector::parse(s).expect("a valid selector")
}

/// Parses `dir/report.html` and checks what every page must satisfy.
fn check_page(dir: &Path, sections: &[&str], min_figures: usize) -> Html {
    let path = dir.join("report.html");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    assert!(
        text.starts_with("<!DOCTYPE html>"),
        "{path:?} has no doctype"
    );
    let doc = Html::parse_document(&text);
    assert!(
        doc.errors.is_empty(),
        "{path:?}: HTML5 parse errors {:?}",
        doc.errors
    );
    for tag in [
        "script",
        "link",
        "iframe",
        "object",
        "embed",
        "base",
        "img[src^='http']",
    ] {
        assert_eq!(doc.select(&sel(tag)).count(), 0, "{path:?} has <{tag}>");
    }
    let mut refs = 0;
    for el in doc.select(&sel("*")) {
        for (name, value) in el.value().attrs() {
            let v = value.trim().to_ascii_lowercase();
            if matches!(
                name,
                "src" | "href" | "action" | "formaction" | "poster" | "srcset" | "data"
            ) {
                refs += 1;
                assert!(
                    v.starts_with('#') || v.starts_with("data:"),
                    "{path:?}: <{} {name}=\"{value}\"> refers to another resource",
                    el.value().name()
                );
            }
            assert!(!name.starts_with("on"), "{path:?}: event handler {name}");
            if name == "style" {
                assert!(!v.contains("url("), "{path:?}: style with url()");
            }
        }
    }
    assert!(refs > 0, "the table of contents links to the sections");
    for style in doc.select(&sel("style")) {
        let css = style.text().collect::<String>();
        assert!(!css.contains("url(") && !css.contains("@import"), "{css}");
    }
    for id in sections {
        assert_eq!(
            doc.select(&sel(&format!("section#{id}"))).count(),
            1,
            "{path:?} lacks section {id}"
        );
        assert_eq!(
            doc.select(&sel(&format!("nav a[href='#{id}']"))).count(),
            1,
            "{path:?}: no contents link to {id}"
        );
    }
    let figures = doc.select(&sel("section#plots figure svg")).count();
    assert!(
        figures >= min_figures,
        "{path:?}: {figures} inline SVG plots, want {min_figures}"
    );
    for svg in doc.select(&sel("figure svg")) {
        // a plot with axes and a legend: lines and text
        assert!(svg.select(&sel("polyline")).count() > 0);
        assert!(svg.select(&sel("text")).count() > 5);
    }
    // every PNG has its SVG
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "png") {
            assert!(
                p.with_extension("svg").is_file(),
                "{p:?} has no SVG beside it"
            );
        }
    }
    doc
}

fn reproduce(doc: &Html) -> String {
    doc.select(&sel("section#reproduce pre"))
        .map(|e| e.text().collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}

fn ok(args: &[&str]) {
    let o = avsim(args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
}

#[test]
fn run_report_shows_the_summary_plots_scenario_and_the_command_re_quoted() {
    let dir = out_dir("report_run");
    let d = dir.to_str().unwrap();
    ok(&[
        "run",
        "scenarios/paper_step.toml",
        "--out",
        d,
        "--set",
        "name=step <b>&amp; 'quoted'",
    ]);
    let doc = check_page(
        &dir,
        &["summary", "plots", "scenario", "files", "reproduce"],
        2,
    );
    // what the page shows is text, escaped: no <b> element, the name as given
    assert_eq!(doc.select(&sel("body b")).count(), 0);
    let h1: String = doc.select(&sel("h1")).next().unwrap().text().collect();
    assert_eq!(h1, "avsim run: step <b>&amp; 'quoted'");
    let cmd = reproduce(&doc);
    assert!(
        cmd.contains(&format!(
            "avsim run scenarios/paper_step.toml --out {d} --set 'name=step <b>&amp; '\\''quoted'\\'''"
        )),
        "{cmd}"
    );
    // the resolved scenario, collapsed
    let details: String = doc
        .select(&sel("section#scenario details pre"))
        .next()
        .expect("a collapsible scenario")
        .text()
        .collect();
    assert!(details.contains("duration_s = 30"), "{details}");
    assert!(doc
        .select(&sel("section#scenario details[open]"))
        .next()
        .is_none());
    // the summary figures agree with summary.json
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let table: String = doc
        .select(&sel("section#summary table"))
        .next()
        .unwrap()
        .text()
        .collect();
    let rms = format!("{:.4} deg", summary["rms_error_deg"].as_f64().unwrap());
    assert!(table.contains(&rms), "{rms} not in {table}");
    // the same command again gives the same page, byte for byte
    let first = std::fs::read(dir.join("report.html")).unwrap();
    ok(&[
        "run",
        "scenarios/paper_step.toml",
        "--out",
        d,
        "--set",
        "name=step <b>&amp; 'quoted'",
    ]);
    assert!(std::fs::read(dir.join("report.html")).unwrap() == first);
    // no plots asked for: the page says so and has none
    let bare = out_dir("report_run_no_plots");
    ok(&[
        "run",
        "scenarios/paper_step.toml",
        "--out",
        bare.to_str().unwrap(),
        "--set",
        "log.plots=false",
    ]);
    let doc = check_page(&bare, &["summary", "plots", "scenario", "reproduce"], 0);
    assert_eq!(doc.select(&sel("svg")).count(), 0);
}

#[test]
fn analyze_report_has_bode_step_and_zoom_kp() {
    let dir = out_dir("report_analyze");
    ok(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0.1",
        "--delay",
        "0.6",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let doc = check_page(
        &dir,
        &["summary", "zoom-kp", "plots", "scenario", "reproduce"],
        4,
    );
    let text: String = doc
        .select(&sel("section#summary"))
        .next()
        .unwrap()
        .text()
        .collect();
    // the paper's margins at 0.1 s and 0.6 s, and the exact delay margin
    for want in ["27.81", "88.29", "3.74", "38.67", "0.9897 s"] {
        assert!(text.contains(want), "{want} not in the summary");
    }
    // the Bode plots mark both crossovers in their legends
    let bode = doc
        .select(&sel("section#plots figure"))
        .find(|f| f.text().any(|t| t.contains("bode_tau0.6.svg")))
        .expect("the Bode figure at 0.6 s");
    let legend: String = bode.text().collect();
    assert!(
        legend.contains("PM 38.7 deg") && legend.contains("GM 3.74 dB"),
        "{legend}"
    );
    assert!(doc.select(&sel("section#zoom-kp tbody tr")).count() >= 4);
    assert!(reproduce(&doc).contains("avsim analyze scenarios/paper_step.toml --delay 0.1"));
}

#[test]
fn sweep_report_shades_the_unstable_points_and_marks_the_limits() {
    let dir = out_dir("report_sweep");
    ok(&[
        "sweep",
        "scenarios/paper_step.toml",
        "--vary",
        "latency.tau_s=0.9:1.2:0.1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let doc = check_page(
        &dir,
        &["summary", "plots", "points", "scenario", "reproduce"],
        1,
    );
    let fig: String = doc
        .select(&sel("section#plots figure"))
        .next()
        .unwrap()
        .text()
        .collect();
    for want in [
        "continuous margin 0.990 s",
        "sampled margin (pipelined) 0.970 s",
        "unstable (simulated verdict)",
        "latency tau [s]",
    ] {
        assert!(fig.contains(want), "{want} not in the sweep plot");
    }
    // the points table: one row per point, the unstable ones marked bad
    let rows = doc.select(&sel("section#points tbody tr")).count();
    assert_eq!(rows, 4);
    assert!(doc.select(&sel("section#points td.bad")).count() > 0);
    // the shading is filled with the unstable colour
    assert!(std::fs::read_to_string(dir.join("sweep.svg"))
        .unwrap()
        .contains("fill=\"#E63C3C\""));
}

#[test]
fn batch_report_has_intervals_and_histograms() {
    let dir = out_dir("report_batch");
    ok(&[
        "batch",
        "tests/fixtures/batch_small.toml",
        "--runs",
        "8",
        "--threads",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let doc = check_page(&dir, &["summary", "plots", "scenario", "reproduce"], 1);
    let summary: String = doc
        .select(&sel("section#summary"))
        .next()
        .unwrap()
        .text()
        .collect();
    assert!(summary.contains("Wilson 95 % interval"));
    assert!(summary.contains("95 % CI of the mean"));
    let fig: String = doc
        .select(&sel("section#plots figure"))
        .next()
        .unwrap()
        .text()
        .collect();
    assert!(fig.contains("95 % CI of the mean ["), "{fig}");
    assert!(fig.contains("runs [count]"));
    assert!(reproduce(&doc).contains("avsim batch tests/fixtures/batch_small.toml --runs 8"));
}
