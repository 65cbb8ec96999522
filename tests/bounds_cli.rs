//! Issue 15, item 1: every input family reaches the model bounded, and a bad one exits 2
//! before any work, with the message naming where the value came from (the `--set` text, the
//! file and line, or the flag).

mod common;

use common::{avsim, out_dir, repo, stderr};
use std::process::Output;

fn run_with(sets: &[&str], name: &str) -> (Output, std::path::PathBuf) {
    let out = out_dir(name).join("out");
    let mut args = vec![
        "run",
        "scenarios/paper_step.toml",
        "--out",
        out.to_str().unwrap(),
    ];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    (avsim(&args), out)
}

/// Exit 2, nothing written, and every `needle` in the message.
fn refused(o: &Output, out: &std::path::Path, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    assert!(!out.exists(), "bad input wrote {}", out.display());
}

#[test]
fn random_walk_knots_are_limited_before_any_is_built() {
    for (i, knot) in ["1e-9", "1e-17", "1e-300", "5e-324"].iter().enumerate() {
        let set = format!(
            "object.trajectory={{kind=\"random_walk\",position_m=[0,5,0],sigma_m_s=0.4,knot_interval_s={knot}}}"
        );
        let (o, out) = run_with(&[&set], &format!("knots_{i}"));
        refused(
            &o,
            &out,
            &[
                &format!("--set {set}"),
                "object.trajectory.knot_interval_s",
                "at most 1000000",
            ],
        );
    }
    // At the limit's edge the walk is built and moves: 30 s / 3.0e-5 s = 999,999.something
    // knots, +2 > limit; 3.1e-5 s fits.
    let set = "object.trajectory={kind=\"random_walk\",position_m=[0,5,0],sigma_m_s=0.4,knot_interval_s=3.1e-5}";
    let (o, _) = run_with(&[set, "duration_s=30", "log.plots=false"], "knots_ok");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn trajectories_that_leave_the_finite_world_are_refused() {
    let cases = [
        (
            "object.trajectory={kind=\"sinusoid\",position_m=[0,5,0],amplitude_m=[1,0,0],frequency_hz=1e308}",
            "object.trajectory.frequency_hz",
            "must be in [0, 1000000] Hz",
        ),
        (
            "object.trajectory={kind=\"circle\",centre_m=[0,5,0],radius_m=1,period_s=5e-324}",
            "object.trajectory.period_s",
            "must be >= 0.000001 s",
        ),
        (
            "object.trajectory={kind=\"linear\",position_m=[0,5,0],velocity_m_s=[1e308,0,0]}",
            "`object.trajectory`",
            "every position must stay within 1e6 m",
        ),
        (
            "object.trajectory={kind=\"linear\",position_m=[0,5,0],velocity_m_s=[4e4,0,0]}",
            "`object.trajectory`",
            "reaches 1.2",
        ),
        (
            "object.trajectory={kind=\"random_walk\",position_m=[0,5,0],sigma_m_s=1e300}",
            "`object.trajectory`",
            "within 1e6 m",
        ),
        (
            "object.trajectory={kind=\"waypoints\",points=[[0,0,5,0],[1e-300,1,5,0]]}",
            "`object.trajectory`",
            "within 1e6 m",
        ),
        (
            "object.trajectory={kind=\"static\",pan_deg=10,distance_m=1e308}",
            "`object.trajectory`",
            "within 1e6 m",
        ),
        ("head.position_m=[1e300,0,0]", "`head.position_m`", "within 1e6 m"),
    ];
    for (i, (set, key, why)) in cases.iter().enumerate() {
        let (o, out) = run_with(&[set], &format!("world_{i}"));
        refused(&o, &out, &[&format!("--set {set}"), key, why]);
    }
}

#[test]
fn set_keys_are_bounded_in_length_and_depth_and_errors_name_the_set() {
    for depth in [17, 1_000, 10_000] {
        let key = vec!["a"; depth].join(".");
        let set = format!("{key}=1");
        let t = std::time::Instant::now();
        let (o, out) = run_with(&[&set], &format!("deep_{depth}"));
        let why = if key.len() > 256 {
            "at most 256 are allowed"
        } else {
            "at most 16 are allowed"
        };
        refused(&o, &out, &["--set a.a.a", why]);
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
    }
    // A new key under the top level or a table is blamed on the --set, not the file.
    for set in [
        "nonsense_key=1",
        "axes.pan.nonsense=1",
        "axes.pan.nonsense.deeper=1",
    ] {
        let (o, out) = run_with(&[set], &format!("unknown_{}", set.len()));
        refused(
            &o,
            &out,
            &[&format!("--set {set}"), "unknown field `nonsense"],
        );
    }
}

#[test]
fn a_set_of_the_stage_list_is_blamed_on_the_set() {
    let out = out_dir("stages_set").join("out");
    let set = "vision.stages=[{kind=\"bogus\"}]";
    let o = avsim(&[
        "run",
        "scenarios/rendered_track.toml",
        "--out",
        out.to_str().unwrap(),
        "--set",
        set,
    ]);
    refused(
        &o,
        &out,
        &[
            &format!("--set {set}"),
            "vision.stages[0].kind",
            "unknown stage kind `bogus`",
        ],
    );
}

#[test]
fn a_monte_carlo_parameter_error_is_blamed_on_its_own_key() {
    let text = std::fs::read_to_string(repo("scenarios/monte_carlo_motors.toml")).unwrap();
    let header = "[monte_carlo.vary.\"axes.pan.dc_motor.r_ohm\"]";
    let at = text.find(header).expect("the r_ohm table");
    let max_at = at + text[at..].find("max = ").unwrap();
    let line_end = max_at + text[max_at..].find('\n').unwrap();
    let bad = format!("{}max = -5.0{}", &text[..max_at], &text[line_end..]);
    let line = bad[..max_at].matches('\n').count() + 1;
    let dir = out_dir("mc_blame");
    let path = dir.join("motors.toml");
    std::fs::write(&path, bad).unwrap();
    let out = dir.join("out");
    let o = avsim(&[
        "batch",
        path.to_str().unwrap(),
        "--runs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    refused(
        &o,
        &out,
        &[
            &format!("motors.toml:{line}:"),
            "`monte_carlo.vary.\"axes.pan.dc_motor.r_ohm\".max`",
            "must be >= min (2), got -5",
        ],
    );
    assert!(!stderr(&o).contains("b_nm_s_rad"), "{}", stderr(&o));
    // The same value given by --set is blamed on the --set.
    let set = "monte_carlo.vary.\"axes.pan.dc_motor.r_ohm\".max=-5";
    let o = avsim(&[
        "batch",
        "scenarios/monte_carlo_motors.toml",
        "--runs",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--set",
        set,
    ]);
    refused(
        &o,
        &out,
        &[&format!("--set {set}"), "must be >= min (2), got -5"],
    );
}

#[test]
fn critical_max_is_bounded_and_named() {
    let out = out_dir("critical_max").join("out");
    let o = avsim(&[
        "sweep",
        "scenarios/paper_step.toml",
        "--critical",
        "--critical-max",
        "1e300",
        "--out",
        out.to_str().unwrap(),
    ]);
    refused(&o, &out, &["--critical-max", "up to 1e6, got 1e300"]);
    assert!(!stderr(&o).contains("--set"), "{}", stderr(&o));
}

fn trace_run(
    trace: &std::path::Path,
    processing: &str,
    name: &str,
) -> (Output, std::path::PathBuf) {
    let path = format!("latency.path=\"{}\"", trace.display());
    let proc = format!("latency.processing=\"{processing}\"");
    run_with(
        &[
            "latency.kind=trace",
            &path,
            &proc,
            "duration_s=4",
            "log.plots=false",
        ],
        name,
    )
}

#[test]
fn a_trace_needs_one_value_per_processed_frame_known_before_the_run() {
    // Latencies from 0.01 to 0.29 s, irregular, so the single worker drops a varying
    // number of frames; the count the run needs is computed from the trace alone.
    let values: Vec<f64> = (0..200)
        .map(|i| 0.01 + ((i * 37) % 29) as f64 * 0.01)
        .collect();
    let dir = out_dir("trace_len");
    for (processing, kind) in [
        ("single_worker", sim::scenario::ProcessingKind::SingleWorker),
        ("pipelined", sim::scenario::ProcessingKind::Pipelined),
    ] {
        let needed =
            sim::latency::trace_values_needed(&values, 4000, 0.001, 0.04, kind).unwrap() as usize;
        // 4 s at 25 fps: 101 frames captured (0 ..= 4 s); the single worker processes fewer.
        match kind {
            sim::scenario::ProcessingKind::Pipelined => assert_eq!(needed, 101),
            _ => assert!(needed < 60, "{needed}"),
        }
        let write = |n: usize, file: &str| {
            let p = dir.join(file);
            let text: String = values[..n].iter().map(|v| format!("{v}\n")).collect();
            std::fs::write(&p, format!("latency_s\n{text}")).unwrap();
            p
        };
        // Exactly enough: the run draws every value (each processed frame has one).
        let exact = write(needed, &format!("{processing}_exact.csv"));
        let (o, out) = trace_run(&exact, processing, &format!("trace_exact_{processing}"));
        assert!(o.status.success(), "{}", stderr(&o));
        let frames = std::fs::read_to_string(out.join("frames.csv")).unwrap();
        let header: Vec<&str> = frames.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "latency_s").unwrap();
        let drawn: Vec<f64> = frames
            .lines()
            .skip(1)
            .filter_map(|l| l.split(',').nth(col).filter(|c| !c.is_empty()))
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!(drawn, values[..needed], "{processing}");
        // One fewer: bad input before anything is written.
        let short = write(needed - 1, &format!("{processing}_short.csv"));
        let (o, out) = trace_run(&short, processing, &format!("trace_short_{processing}"));
        refused(
            &o,
            &out,
            &[
                "latency.path",
                &format!("has {} values", needed - 1),
                &format!(
                    "needs {}",
                    if processing == "pipelined" {
                        ""
                    } else {
                        "at least "
                    }
                ),
            ],
        );
    }
}

#[test]
fn trace_files_are_read_with_bounds() {
    // No newline in sight: refused after one line's limit, not read into memory.
    let t = std::time::Instant::now();
    let (o, out) = trace_run(std::path::Path::new("/dev/zero"), "pipelined", "trace_zero");
    refused(
        &o,
        &out,
        &["latency.path", "/dev/zero", "longer than 65536 bytes"],
    );
    assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
    // A quoted CSV header and cells are read as CSV (the csv crate), with line numbers.
    let dir = out_dir("trace_csv");
    let p = dir.join("quoted.csv");
    std::fs::write(&p, "\"frame\",\"latency_s\"\n0,\"0.05\"\n1,oops\n").unwrap();
    let (o, out) = trace_run(&p, "pipelined", "trace_quoted");
    refused(&o, &out, &["quoted.csv:3: `oops` is not a number"]);
    let p = dir.join("negative.csv");
    std::fs::write(&p, "0.05\n-1\n").unwrap();
    let (o, out) = trace_run(&p, "pipelined", "trace_negative");
    refused(
        &o,
        &out,
        &["negative.csv:2: latency must be a finite number >= 0, got -1"],
    );
}

// ---- Issue 24, item 1: products of counts, each bounded before anything is built or run.

/// The limit is reached before any work: well under the generous bound below on any machine
/// (what it catches is a 60 GB allocation, or a sweep or batch that runs).
const PROMPT: std::time::Duration = std::time::Duration::from_secs(30);

#[test]
fn a_sweep_grid_past_its_point_limit_exits_2_at_once_naming_the_factors() {
    let out = out_dir("grid_limit").join("out");
    let t = std::time::Instant::now();
    let o = avsim(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--vary",
        "outer.kp=1:50000:1",
        "--vary",
        "latency.tau_s=0:49999:1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(t.elapsed() < PROMPT, "{:?}", t.elapsed());
    refused(
        &o,
        &out,
        &[
            "--vary",
            "2.5e9 points",
            "outer.kp (50000 values) x latency.tau_s (50000 values) x 1 scenario file",
            "limit of 100000 points per sweep",
        ],
    );
    // two files double the grid: 2 x 50001 values > 100000
    let o = avsim(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "scenarios/paper_step.toml",
        "--vary",
        "outer.kp=0:50000:1",
        "--out",
        out.to_str().unwrap(),
    ]);
    refused(&o, &out, &["1.00002e5 points", "x 2 scenario files"]);
}

#[test]
fn sweep_points_times_their_steps_past_the_limit_exit_2() {
    // 200 points of 1e10 steps each (duration_s / dt_s, each run within its own limit)
    let out = out_dir("sweep_steps_limit").join("out");
    let t = std::time::Instant::now();
    let o = avsim(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--set",
        "duration_s=1e7",
        "--vary",
        "outer.kp=1:200:1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(t.elapsed() < PROMPT, "{:?}", t.elapsed());
    refused(
        &o,
        &out,
        &[
            "--vary",
            "2e12 physics steps",
            "200 points of up to 1e10 steps",
            "limit of 1e12 steps per sweep",
        ],
    );
}

#[test]
fn batch_runs_times_their_steps_past_the_limit_exit_2() {
    let out = out_dir("batch_steps_limit").join("out");
    let t = std::time::Instant::now();
    let o = avsim(&[
        "batch",
        "tests/fixtures/batch_small.toml",
        "--runs",
        "1000",
        "--set",
        "duration_s=1e7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(t.elapsed() < PROMPT, "{:?}", t.elapsed());
    refused(
        &o,
        &out,
        &[
            "--runs",
            "1000 runs of 1e10 physics steps each",
            "limit of 1e12 per batch process",
        ],
    );
}
