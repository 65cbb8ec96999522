//! Fuzz targets on the stable toolchain (issue 15, item 2), as proptest properties: the
//! scenario parser and validator on random TOML built from the schema's keys, `--set`
//! parsing, the latency-trace reader, the batch journal (`runs.jsonl`) and manifest
//! (`batch.json`) readers that `merge` and resume use, and the closed loop on random valid
//! scenarios. Each has a short budget in `cargo test`; `AVSIM_FUZZ_CASES=N` runs each for N
//! cases (RELIABILITY.md has the counts reached and the command). The external stage's
//! protocol readers are fuzzed in `vision/src/stages/external.rs` (`fuzz_external_*`).
//!
//! A failure found is kept as a regression case: proptest prints the minimal input; it is
//! added to the `regressions` test below (and fixed), not left in a file beside the test.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use sim::scenario::{Override, ScenarioSource};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn cases(default: u32) -> u32 {
    std::env::var("AVSIM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn runner(default: u32) -> TestRunner {
    TestRunner::new(Config {
        cases: cases(default),
        failure_persistence: None,
        // Shrinking a failure of the loop target can take long; the budget is per case.
        max_shrink_iters: 2000,
        ..Config::default()
    })
}

/// A scratch path; in memory (`/dev/shm`) where there is one, since the journal and manifest
/// targets write a file per case.
fn tmp(name: &str) -> PathBuf {
    let shm = Path::new("/dev/shm");
    let root = if shm.is_dir() {
        shm.to_path_buf()
    } else {
        PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
    };
    let dir = root.join(format!("avsim-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

// ---- random scenarios from the schema's keys ----

/// A valid base scenario (dotted keys), short so that the loop target runs fast.
fn base() -> Vec<(String, String)> {
    let mut kv: Vec<(String, String)> = [
        ("duration_s", "0.5"),
        ("dt_s", "0.002"),
        ("seed", "3"),
        ("outer.law", "\"look_at\""),
        ("outer.kp", "0.8"),
        ("latency.kind", "\"fixed\""),
        ("latency.tau_s", "0.05"),
        ("object.trajectory.kind", "\"circle\""),
        ("object.trajectory.centre_m", "[0.0, 5.0, 0.0]"),
        ("object.trajectory.radius_m", "1.0"),
        ("object.trajectory.period_s", "4.0"),
        ("log.plots", "false"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    for axis in ["pan", "tilt", "zoom"] {
        for (k, v) in [
            ("kc", "2.0"),
            ("tc_s", "0.3"),
            ("km", "1.0"),
            ("tm_s", "0.2"),
        ] {
            kv.push((format!("axes.{axis}.{k}"), v.to_string()));
        }
    }
    kv
}

/// Keys of the schema (and a few that are not), with the kind of value each takes.
const KEYS: &[(&str, Kind)] = {
    use Kind::*;
    &[
        ("duration_s", Float),
        ("dt_s", Float),
        ("seed", Int),
        ("name", Str),
        ("head.position_m", Vec3),
        ("axes.pan.kc", Float),
        ("axes.pan.tc_s", Float),
        ("axes.pan.drive", Enum(&["pt1", "dc_motor", "pt2"])),
        ("axes.pan.km", Float),
        ("axes.pan.tm_s", Float),
        ("axes.pan.u_max", Float),
        ("axes.pan.min", Float),
        ("axes.pan.max", Float),
        ("axes.pan.rate_max", Float),
        ("axes.pan.initial", Float),
        ("axes.pan.anti_windup", Bool),
        ("axes.pan.dc_motor.r_ohm", Float),
        ("axes.pan.dc_motor.l_h", Float),
        ("axes.pan.dc_motor.kt_nm_a", Float),
        ("axes.pan.dc_motor.ke_v_s_rad", Float),
        ("axes.pan.dc_motor.j_kg_m2", Float),
        ("axes.pan.dc_motor.b_nm_s_rad", Float),
        ("axes.pan.dc_motor.gear_ratio", Float),
        ("axes.pan.dc_motor.v_max", Float),
        ("axes.pan.dc_motor.i_max_a", Float),
        ("axes.pan.dc_motor.kv", Float),
        ("axes.tilt.kc", Float),
        ("axes.tilt.min", Float),
        ("axes.tilt.max", Float),
        ("axes.tilt.rate_max", Float),
        ("axes.zoom.min", Float),
        ("axes.zoom.max", Float),
        ("axes.zoom.initial", Float),
        ("outer.law", Enum(&["paper", "look_at", "pi", "pd"])),
        ("outer.kp", Float),
        ("outer.ki_per_s", Float),
        (
            "outer.pixel_to_angle",
            Enum(&["current_focal", "calibrated"]),
        ),
        ("outer.calibration_zoom", Float),
        ("outer.zoom.mode", Enum(&["off", "depth", "size"])),
        ("outer.zoom.kp", Float),
        ("outer.zoom.target_radius_px", Float),
        (
            "latency.kind",
            Enum(&["fixed", "trace", "lognormal", "uniform", "measured"]),
        ),
        ("latency.tau_s", Float),
        ("latency.sigma", Float),
        ("latency.min_s", Float),
        ("latency.max_s", Float),
        ("latency.path", TracePath),
        ("latency.scale", Float),
        ("latency.offset_s", Float),
        ("latency.processing", Enum(&["single_worker", "pipelined"])),
        ("camera.model", Enum(&["ideal", "rendered"])),
        ("camera.frame_rate_hz", Float),
        ("camera.width_px", Int),
        ("camera.height_px", Int),
        ("camera.hfov_deg", Float),
        ("camera.baseline_m", Float),
        ("camera.pixel_noise_px", Float),
        ("camera.k1", Float),
        ("object.radius_m", Float),
        (
            "object.trajectory.kind",
            Enum(&[
                "static",
                "linear",
                "circle",
                "sinusoid",
                "waypoints",
                "random_walk",
            ]),
        ),
        ("object.trajectory.position_m", Vec3),
        ("object.trajectory.velocity_m_s", Vec3),
        ("object.trajectory.amplitude_m", Vec3),
        ("object.trajectory.centre_m", Vec3),
        ("object.trajectory.radius_m", Float),
        ("object.trajectory.period_s", Float),
        ("object.trajectory.frequency_hz", Float),
        ("object.trajectory.phase_deg", Float),
        ("object.trajectory.pan_deg", Float),
        ("object.trajectory.distance_m", Float),
        ("object.trajectory.sigma_m_s", Float),
        ("object.trajectory.knot_interval_s", Float),
        ("object.trajectory.max_speed_m_s", Float),
        ("object.trajectory.points", Points),
        ("log.every_n_steps", Int),
        ("stability.growth_per_s", Float),
        ("stability.lost_fraction", Float),
        ("monte_carlo.runs", Int),
        (
            "monte_carlo.vary.\"outer.kp\".dist",
            Enum(&["uniform", "normal", "choice"]),
        ),
        ("monte_carlo.vary.\"outer.kp\".min", Float),
        ("monte_carlo.vary.\"outer.kp\".max", Float),
        ("monte_carlo.vary.\"outer.kp\".mean", Float),
        ("monte_carlo.vary.\"outer.kp\".std", Float),
        ("unknown_key", Float),
    ]
};

#[derive(Debug, Clone, Copy)]
enum Kind {
    Float,
    Int,
    Bool,
    Str,
    Vec3,
    Points,
    TracePath,
    Enum(&'static [&'static str]),
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        2 => 0.0..2.0f64,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![
            0.0, -0.0, 1e-300, 5e-324, 1e308, -1e308, f64::INFINITY, f64::NEG_INFINITY,
            f64::NAN, 1e-9, 1e9, 0.001, 1e6,
        ]),
    ]
}

fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

fn value(kind: Kind) -> BoxedStrategy<String> {
    match kind {
        Kind::Float => prop_oneof![
            9 => float().prop_map(toml_float),
            1 => Just("\"x\"".to_string()),
        ]
        .boxed(),
        Kind::Int => prop_oneof![0i64..100, Just(0i64), Just(-1), Just(i64::MAX), Just(16385),]
            .prop_map(|v| v.to_string())
            .boxed(),
        Kind::Bool => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        Kind::Str => "[a-z ]{0,8}".prop_map(|s| format!("{s:?}")).boxed(),
        Kind::Vec3 => prop_oneof![
            9 => (float(), float(), float()).prop_map(|(a, b, c)| format!(
                "[{}, {}, {}]",
                toml_float(a),
                toml_float(b),
                toml_float(c)
            )),
            1 => Just("[1.0, 2.0]".to_string()),
        ]
        .boxed(),
        Kind::Points => prop::collection::vec((float(), float(), float(), float()), 0..5)
            .prop_map(|pts| {
                let inner: Vec<String> = pts
                    .iter()
                    .map(|(t, x, y, z)| {
                        format!(
                            "[{}, {}, {}, {}]",
                            toml_float(*t),
                            toml_float(*x),
                            toml_float(*y),
                            toml_float(*z)
                        )
                    })
                    .collect();
                format!("[{}]", inner.join(", "))
            })
            .boxed(),
        Kind::TracePath => prop_oneof![
            Just(format!("{:?}", trace_file().display().to_string())),
            Just("\"/nonexistent/trace.csv\"".to_string()),
        ]
        .boxed(),
        Kind::Enum(names) => prop::sample::select(names.to_vec())
            .prop_map(|s| format!("\"{s}\""))
            .boxed(),
    }
}

fn trace_file() -> PathBuf {
    let p = tmp("trace.csv");
    if !p.exists() {
        let text: String = (0..400)
            .map(|i| format!("{}\n", 0.01 + (i % 7) as f64 * 0.02))
            .collect();
        std::fs::write(&p, format!("latency_s\n{text}")).unwrap();
    }
    p
}

/// One edit of the base: set a key to a value, or remove a key.
fn edit() -> impl Strategy<Value = (usize, Option<String>)> {
    (0..KEYS.len()).prop_flat_map(|i| {
        (
            Just(i),
            prop_oneof![9 => value(KEYS[i].1).prop_map(Some), 1 => Just(None)],
        )
    })
}

/// Applies the edits to the base and writes TOML with dotted keys (a key that is both a
/// value and a table makes malformed TOML, which the parser must refuse cleanly).
fn scenario_text(edits: &[(usize, Option<String>)]) -> String {
    let mut kv = base();
    for (i, v) in edits {
        let key = KEYS[*i].0;
        kv.retain(|(k, _)| k != key);
        if let Some(v) = v {
            kv.push((key.to_string(), v.clone()));
        }
    }
    let mut text = String::new();
    for (k, v) in kv {
        let _ = writeln!(text, "{k} = {v}");
    }
    text
}

/// The loop target's edits: numbers in ranges a user would plausibly write, so that most
/// cases are valid and run (the parser target covers the rest).
fn sane_edit() -> impl Strategy<Value = (String, String)> {
    let f = |lo: f64, hi: f64| (lo..hi).prop_map(|v| format!("{v:?}"));
    prop_oneof![
        (Just("axes.pan.kc"), f(0.01, 20.0)),
        (Just("axes.pan.tc_s"), f(0.01, 2.0)),
        (Just("axes.tilt.kc"), f(0.01, 20.0)),
        (Just("axes.pan.rate_max"), f(1.0, 500.0)),
        (Just("axes.pan.u_max"), f(0.1, 50.0)),
        (Just("axes.zoom.kc"), f(0.01, 5.0)),
        (Just("outer.kp"), f(0.01, 3.0)),
        (
            Just("outer.law"),
            prop::sample::select(vec!["\"paper\"", "\"look_at\"", "\"pi\""]).prop_map(String::from)
        ),
        (
            Just("outer.zoom.mode"),
            prop::sample::select(vec!["\"off\"", "\"depth\"", "\"size\""]).prop_map(String::from)
        ),
        (
            Just("outer.pixel_to_angle"),
            prop::sample::select(vec!["\"current_focal\"", "\"calibrated\""])
                .prop_map(String::from)
        ),
        (Just("latency.tau_s"), f(0.0, 1.5)),
        (
            Just("latency.processing"),
            prop::sample::select(vec!["\"single_worker\"", "\"pipelined\""]).prop_map(String::from)
        ),
        (Just("camera.frame_rate_hz"), f(5.0, 100.0)),
        (Just("camera.pixel_noise_px"), f(0.0, 3.0)),
        (Just("camera.hfov_deg"), f(5.0, 120.0)),
        (
            Just("dt_s"),
            prop::sample::select(vec!["0.001", "0.002", "0.005", "0.01"]).prop_map(String::from)
        ),
        (Just("duration_s"), f(0.05, 1.0)),
        (Just("object.trajectory.radius_m"), f(0.01, 10.0)),
        (Just("object.trajectory.period_s"), f(0.05, 20.0)),
        (
            Just("object.trajectory.centre_m"),
            (-5.0..5.0f64, -5.0..20.0f64, -3.0..3.0f64)
                .prop_map(|(a, b, c)| format!("[{a:?}, {b:?}, {c:?}]"))
        ),
        (
            Just("head.position_m"),
            (-1.0..1.0f64, -1.0..1.0f64, 0.0..2.0f64)
                .prop_map(|(a, b, c)| format!("[{a:?}, {b:?}, {c:?}]"))
        ),
    ]
    .prop_map(|(k, v)| (k.to_string(), v))
}

#[test]
fn fuzz_scenario_parser_and_validator() {
    trace_file();
    let mut r = runner(300);
    r.run(&prop::collection::vec(edit(), 0..6), |edits| {
        let text = scenario_text(&edits);
        match ScenarioSource::parse(Path::new("fuzz.toml"), text) {
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.toml:"), "{e}"),
            Ok(src) => match src.build(&[]) {
                Err(e) => {
                    let m = e.to_string();
                    prop_assert!(m.starts_with("fuzz.toml"), "{m}");
                }
                Ok(s) => {
                    // What validation lets through reaches the model finite and bounded.
                    prop_assert!(s.duration_s.is_finite() && s.dt_s > 0.0);
                    let reach = s.object.trajectory.reach_bound_m(s.duration_s);
                    prop_assert!(reach <= sim::trajectory::WORLD_LIMIT_M);
                    for t in [0.0, s.duration_s * 0.37, s.duration_s] {
                        let p = s.object.trajectory.position(t);
                        prop_assert!(p.coords.iter().all(|v| v.is_finite()), "{p:?} at {t}");
                    }
                }
            },
        }
        Ok(())
    })
    .unwrap();
}

/// `--set` texts built from key-like and value-like pieces.
fn set_text() -> impl Strategy<Value = String> {
    let key = prop_oneof![
        4 => prop::sample::select(KEYS.iter().map(|k| k.0).collect::<Vec<_>>()).prop_map(String::from),
        1 => "[a-z_.\\[\\]0-9\"]{0,30}",
        1 => (1usize..40).prop_map(|n| vec!["a"; n].join(".")),
        1 => Just("vision.stages[0].kind".to_string()),
        1 => Just("vision.stages".to_string()),
    ];
    let value = prop_oneof![
        4 => float().prop_map(toml_float),
        1 => "[ -~]{0,20}",
        1 => Just("[{kind=\"bogus\"}]".to_string()),
        1 => Just("{kind=\"static\",position_m=[0,5,0]}".to_string()),
    ];
    prop_oneof![
        9 => (key, value).prop_map(|(k, v)| format!("{k}={v}")),
        1 => "[ -~]{0,40}",
    ]
}

#[test]
fn fuzz_set_parsing() {
    let src = ScenarioSource::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_step.toml"),
    )
    .unwrap();
    let mut r = runner(300);
    r.run(&prop::collection::vec(set_text(), 1..3), |texts| {
        let mut overrides = Vec::new();
        for t in &texts {
            match t.parse::<Override>() {
                Ok(o) => overrides.push(o),
                Err(e) => {
                    prop_assert!(e.to_string().starts_with(&format!("override {t}")), "{e}");
                    return Ok(());
                }
            }
        }
        if let Err(e) = src.build(&overrides) {
            // Named: one of the overrides, or a line of the file.
            let m = e.to_string();
            prop_assert!(
                texts
                    .iter()
                    .any(|t| m.starts_with(&format!("override {t}")))
                    || m.contains("paper_step.toml"),
                "{m}"
            );
        }
        Ok(())
    })
    .unwrap();

    // The success path: `--set`s of the file's own numeric keys with values inside their
    // documented ranges (scenarios/reference.toml), in any spelling TOML allows for a
    // number, are accepted, and the resolved scenario holds each value (the last `--set` of
    // a key wins).
    let valid = prop_oneof![
        (Just("outer.kp"), 0.01..20.0f64),
        (Just("latency.tau_s"), 0.0..2.0f64),
        (Just("axes.pan.kc"), 0.01..10.0f64),
        (Just("axes.pan.tc_s"), 0.01..5.0f64),
        (Just("axes.tilt.km"), 0.01..5.0f64),
        (Just("axes.tilt.tm_s"), 0.01..5.0f64),
        (Just("duration_s"), 0.1..30.0f64),
    ];
    let spelled = (valid, 0..3usize).prop_map(|((key, v), how)| {
        let text = match how {
            0 => format!("{v:?}"),
            1 => format!("{v:e}"),
            _ => format!("+{v:?}"),
        };
        (key, v, format!("{key}={text}"))
    });
    let accepted = std::sync::atomic::AtomicUsize::new(0);
    let mut r = runner(300);
    r.run(&prop::collection::vec(spelled, 1..4), |sets| {
        let overrides: Vec<Override> = sets
            .iter()
            .map(|(_, _, t)| {
                t.parse()
                    .map_err(|e| TestCaseError::fail(format!("{t}: {e}")))
            })
            .collect::<Result<_, _>>()?;
        let s = src
            .build(&overrides)
            .map_err(|e| TestCaseError::fail(format!("{sets:?}: {e}")))?;
        let resolved = serde_json::to_value(&s.resolved).unwrap();
        for (key, v, text) in &sets {
            if sets.iter().rev().find(|(k, _, _)| k == key).map(|x| &x.2) != Some(text) {
                continue; // overridden by a later `--set` of the same key
            }
            let got = key
                .split('.')
                .try_fold(&resolved, |node, part| node.get(part))
                .and_then(|n| n.as_f64());
            prop_assert_eq!(got, Some(*v), "{} in {}", text, resolved);
        }
        accepted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    })
    .unwrap();
    assert_eq!(accepted.into_inner(), cases(300) as usize);
}

#[test]
fn fuzz_trace_reader() {
    let cell = prop_oneof![
        4 => (0.0..2.0f64).prop_map(|v| v.to_string()),
        1 => float().prop_map(|v| v.to_string()),
        1 => Just(String::new()),
        1 => Just("latency_s".to_string()),
        1 => Just("\"0.1\"".to_string()),
        1 => "[ -~]{0,6}",
        1 => prop::collection::vec(any::<u8>(), 0..8).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ];
    let line = prop::collection::vec(cell, 0..4).prop_map(|c| c.join(","));
    let mut r = runner(2000);
    r.run(
        &(prop::collection::vec(line, 0..12), any::<bool>()),
        |(lines, crlf)| {
            let text = lines.join(if crlf { "\r\n" } else { "\n" });
            match sim::latency::read_trace_from(text.as_bytes(), Path::new("t.csv")) {
                Ok(v) => {
                    prop_assert!(!v.is_empty());
                    prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
                }
                Err(e) => {
                    let m = e.to_string();
                    prop_assert!(m.contains("t.csv"), "{m}")
                }
            }
            Ok(())
        },
    )
    .unwrap();
}

fn record_line(run: u64) -> String {
    format!(
        "{{\"run\":{run},\"seed\":{},\"values\":{{\"outer.kp\":0.5}},\"stable\":true,\"verdict\":\"settled\",\"metrics\":null}}",
        run * 7
    )
}

#[test]
fn fuzz_journal_reader() {
    let piece = prop_oneof![
        6 => (0u64..12).prop_map(record_line),
        1 => (0u64..12, 0usize..80).prop_map(|(r, cut)| { let l = record_line(r); l[..cut.min(l.len())].to_string() }),
        1 => "[ -~]{0,30}",
        1 => Just(String::new()),
        1 => prop::collection::vec(any::<u8>(), 0..10).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        1 => Just("{\"run\":1e400}".to_string()),
    ];
    let path = tmp(&format!("runs-{}.jsonl", std::process::id()));
    let mut r = runner(1000);
    r.run(
        &(
            prop::collection::vec(piece, 0..8),
            any::<bool>(),
            0u64..6,
            6u64..13,
        ),
        |(lines, final_newline, lo, hi)| {
            let mut text = lines.join("\n");
            if final_newline {
                text.push('\n');
            }
            std::fs::write(&path, &text).unwrap();
            match sim::batch::journal::read(&path, Some(&(lo..hi))) {
                Ok(c) => {
                    prop_assert_eq!(c.complete_len + c.torn_bytes, text.len() as u64);
                    let mut runs: Vec<u64> = c.entries.iter().map(|e| e.record.run).collect();
                    prop_assert!(runs.iter().all(|r| (lo..hi).contains(r)));
                    runs.sort_unstable();
                    runs.dedup();
                    prop_assert_eq!(runs.len(), c.entries.len());
                }
                Err(e) => prop_assert!(e.to_string().contains("runs-"), "{e}"),
            }
            Ok(())
        },
    )
    .unwrap();
}

#[test]
fn fuzz_manifest_reader() {
    let field = prop_oneof![
        Just("\"format\": 1".to_string()),
        Just("\"scenario_name\": \"x\"".to_string()),
        Just("\"scenario_hash\": \"00ff\"".to_string()),
        Just("\"scenario_path\": \"a.toml\"".to_string()),
        Just("\"set\": []".to_string()),
        Just("\"seed\": 1".to_string()),
        (any::<u64>()).prop_map(|n| format!("\"runs\": {n}")),
        Just("\"shard\": {\"index\": 0, \"count\": 1}".to_string()),
        (any::<u64>()).prop_map(|n| format!("\"first_run\": {n}")),
        (any::<u64>()).prop_map(|n| format!("\"end_run\": {n}")),
        Just("\"avsim_version\": \"0.1.0\"".to_string()),
        Just("\"merged_from\": [\"a\"]".to_string()),
        "\"[a-z]{1,5}\": [0-9]{1,3}",
        "[ -~]{0,10}",
    ];
    let dir = tmp(&format!("manifest-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut r = runner(1000);
    r.run(&prop::collection::vec(field, 0..14), |fields| {
        let text = format!("{{{}}}", fields.join(", "));
        std::fs::write(dir.join("batch.json"), &text).unwrap();
        if let Err(e) = sim::batch::Manifest::read(&dir) {
            prop_assert!(e.to_string().contains("batch.json"), "{e}");
        }
        Ok(())
    })
    .unwrap();

    // The success path: every field of the manifest once, in any order, with any values of
    // their types (and an unknown field, which is ignored), reads back as exactly those values.
    type Fields = (u64, u64, (u64, u64), (u64, u64), String, Vec<String>, bool);
    let full = (
        any::<u64>(),
        any::<u64>(),
        (any::<u64>(), any::<u64>()),
        (any::<u64>(), 1u64..=u64::MAX),
        "[a-z_ ]{0,8}",
        prop::collection::vec("[a-z.=0-9]{0,10}", 0..3),
        any::<bool>(),
    )
        .prop_flat_map(|f: Fields| {
            let (runs, seed, (first, end), (index, count), ref name, ref set, merged) = f;
            let mut fields = vec![
                "\"format\": 1".to_string(),
                format!("\"scenario_name\": {}", serde_json::json!(name)),
                "\"scenario_hash\": \"00ff\"".to_string(),
                "\"scenario_path\": \"a.toml\"".to_string(),
                format!("\"set\": {}", serde_json::json!(set)),
                format!("\"seed\": {seed}"),
                format!("\"runs\": {runs}"),
                format!("\"shard\": {{\"index\": {index}, \"count\": {count}}}"),
                format!("\"first_run\": {first}"),
                format!("\"end_run\": {end}"),
                "\"avsim_version\": \"0.1.0\"".to_string(),
                "\"unknown_later_field\": [1, 2]".to_string(),
            ];
            if merged {
                fields.push("\"merged_from\": [\"a\", \"b/c\"]".to_string());
            }
            (Just(f), Just(fields).prop_shuffle())
        });
    let read_back = std::sync::atomic::AtomicUsize::new(0);
    let mut r = runner(300);
    r.run(&full, |(f, fields)| {
        let (runs, seed, (first, end), (index, count), name, set, merged) = f;
        std::fs::write(dir.join("batch.json"), format!("{{{}}}", fields.join(", "))).unwrap();
        let m = sim::batch::Manifest::read(&dir)
            .map_err(|e| TestCaseError::fail(e.to_string()))?
            .expect("batch.json exists");
        prop_assert_eq!((m.format, m.runs, m.seed), (1, runs, seed));
        prop_assert_eq!((m.first_run, m.end_run), (first, end));
        prop_assert_eq!((m.shard.index, m.shard.count), (index, count));
        prop_assert_eq!(&m.scenario_name, &name);
        prop_assert_eq!(&m.set, &set);
        prop_assert_eq!(&m.scenario_hash, "00ff");
        prop_assert_eq!(m.scenario_path, PathBuf::from("a.toml"));
        prop_assert_eq!(m.merged_from.len(), if merged { 2 } else { 0 });
        read_back.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    })
    .unwrap();
    assert_eq!(read_back.into_inner(), cases(300) as usize);
}

#[test]
fn fuzz_loop_on_random_valid_scenarios() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    // Cases that were valid scenarios and ran the loop, and the others (an edit made the
    // scenario invalid: such a case only exercises validation).
    let (ran, invalid) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let mut r = runner(24);
    r.run(&prop::collection::vec(sane_edit(), 0..8), |edits| {
        let mut kv = base();
        for (k, v) in &edits {
            kv.retain(|(key, _)| key != k);
            kv.push((k.clone(), v.clone()));
        }
        let text: String = kv.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
        let Ok(src) = ScenarioSource::parse(Path::new("loop.toml"), text) else {
            invalid.fetch_add(1, Relaxed);
            return Ok(());
        };
        let Ok(scenario) = src.build(&[]) else {
            invalid.fetch_add(1, Relaxed);
            return Ok(());
        };
        ran.fetch_add(1, Relaxed);
        match sim::evaluate::evaluate(&scenario) {
            Ok(o) => {
                let m = &o.metrics;
                if m.diverged_at_s.is_none() {
                    for v in m.values().iter().flatten() {
                        prop_assert!(v.is_finite(), "{:?}", m);
                    }
                }
            }
            Err(e) => prop_assert!(matches!(e, sim::SimError::NumericalBreakdown { .. }), "{e}"),
        }
        Ok(())
    })
    .unwrap();
    let (ran, invalid) = (ran.into_inner(), invalid.into_inner());
    eprintln!("fuzz_loop_on_random_valid_scenarios: {ran} cases ran the loop, {invalid} were invalid scenarios");
    assert_eq!(ran + invalid, cases(24) as usize);
    // `sane_edit` keeps every edit inside the schema's ranges, so nearly every case should be
    // a valid scenario (400 of 400 in a run of 400 cases): at least 95 %, or the target has
    // drifted into testing validation only.
    assert!(
        ran * 20 >= cases(24) as usize * 19,
        "only {ran} of {} cases were valid scenarios that ran the loop",
        ran + invalid
    );
}

/// Failures the fuzz targets found, kept as regression cases (each was fixed).
#[test]
fn regressions() {
    // fuzz_scenario_parser_and_validator: duration_s = 1e308 with a circle made
    // omega * t infinite and the position NaN; now such a run is refused by its step count,
    // and a circle whose angle over the run passes the bound by its period.
    let i = |name: &str| KEYS.iter().position(|k| k.0 == name).unwrap();
    let refused = |period: &str, duration: &str| {
        let text = scenario_text(&[
            (i("object.trajectory.period_s"), Some(period.into())),
            (i("duration_s"), Some(duration.into())),
        ]);
        ScenarioSource::parse(Path::new("fuzz.toml"), text)
            .unwrap()
            .build(&[])
            .unwrap_err()
            .to_string()
    };
    let e = refused("1.979284388197553", "1e308");
    assert!(
        e.contains("duration_s") && e.contains("at most 1e10"),
        "{e}"
    );
    let e = refused("1e-6", "1e6");
    assert!(
        e.contains("object.trajectory.period_s") && e.contains("the angle reaches"),
        "{e}"
    );
}
