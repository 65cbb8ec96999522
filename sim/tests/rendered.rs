//! Rendered frames through the real vision pipeline: accuracy against the renderer's truth,
//! measured latency end to end and its bit-for-bit replay, lost targets, distractors, depth
//! zoom, and instability at the latency the loop analysis predicts.
//!
//! What a test asserts about the loop's behaviour runs on a deterministic latency (`fixed`, or
//! a `trace` written by the test), so it holds at any load: the pipeline's wall-clock time is
//! measured and recorded, but it is not the dead-time. One test runs the shipped measured
//! latency, and asserts only what holds on any machine (tau = scale L + offset per frame, every
//! captured frame processed or dropped, the bit-for-bit replay).

use nalgebra::Point3;
use sim::engine::{run, RunOutcome};
use sim::output::RunWriter;
use sim::scenario::{Override, Scenario, ScenarioSource};
use sim::source::rendered::RenderedPipelineSource;
use sim::source::{Capture, MeasurementSource};
use std::path::{Path, PathBuf};
use vision::camera::HeadPose;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("avsim-rendered-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sets(list: &[&str]) -> Vec<Override> {
    list.iter().map(|s| s.parse().unwrap()).collect()
}

/// The shipped rendered scenario, with extra TOML appended and overrides, on a fixed latency
/// of 21 ms (the scenario's 20 ms offset plus about what its pipeline measures on an idle
/// machine): deterministic, whatever the load.
fn track(extra: &str, overrides: &[&str]) -> Scenario {
    let mut all = vec!["latency.kind=fixed", "latency.tau_s=0.021"];
    all.extend_from_slice(overrides);
    track_as_shipped(extra, &all)
}

/// The shipped rendered scenario as it is (measured latency), with extra TOML and overrides.
fn track_as_shipped(extra: &str, overrides: &[&str]) -> Scenario {
    let path = repo("scenarios/rendered_track.toml");
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    ScenarioSource::parse(&path, text)
        .unwrap()
        .build(&sets(overrides))
        .unwrap()
}

fn run_to(scenario: &Scenario, dir: &Path) -> RunOutcome {
    let source = sim::make_source(scenario).unwrap();
    let w = RunWriter::create(dir, scenario).unwrap();
    let (outcome, w) = run(scenario, source, w).unwrap();
    let summary = sim::metrics::summarize(scenario, &outcome);
    w.finish(scenario, &outcome, &summary).unwrap();
    outcome
}

#[test]
fn pixel_error_and_depth_on_noisy_rendered_frames() {
    let mut scenario = track("", &["scene.sensor.noise_sigma=3.0"]);
    // Unrelated frames: no ROI tracking between them.
    scenario.vision_stages = vision::pipeline::default_specs(false);
    let mut src = RenderedPipelineSource::new(&scenario).unwrap();
    let rig = scenario.camera.rig;
    let (mut e2, mut n, mut dd2) = (0.0, 0, 0.0);
    let mut k = 0;
    for zoom in [1.0, 2.5] {
        for (x, y, z) in [
            (0.0, 6.0, 1.2),
            (0.4, 5.0, 1.0),
            (-0.5, 7.0, 1.5),
            (0.25, 4.0, 1.35),
        ] {
            let object = Point3::new(x, y, z);
            let pose = vision::head::PairPose::shared(HeadPose {
                pan: 0.02,
                tilt: -0.01,
                zoom,
            });
            let object_at = move |_t: f64| object;
            let pose_at = move |_t: f64| pose;
            let capture = Capture {
                frame: k,
                t_s: k as f64 * 0.04,
                object,
                pose,
                object_at: &object_at,
                pose_at: &pose_at,
            };
            k += 1;
            let obs = src.observe(&capture).unwrap();
            let t = src.last_truth;
            let (Some(tl), Some(tr)) = (t.left.centroid_px, t.right.centroid_px) else {
                continue;
            };
            if !(t.left.fully_in_view && t.right.fully_in_view) {
                continue;
            }
            let m = obs.measurement.expect("target in view is found");
            let r = m.right_px.expect("matched");
            e2 += (m.left_px - tl).norm_squared() + (r - tr).norm_squared();
            n += 2;
            // Depth: the error a disparity error dd makes is dZ = Z^2 / (f T) dd. Integer
            // disparities (quantisation, dd = 0.5 px) bound it; sub-pixel matching does better.
            let f = rig.intrinsics.focal_px(zoom);
            let z_true = t.depth_m.unwrap();
            let bound = z_true * z_true / (f * rig.baseline_m) * 0.5;
            let z = m.depth_m().unwrap();
            assert!(
                (z - z_true).abs() <= bound,
                "Z {z} vs {z_true}, bound {bound}"
            );
            dd2 += (m.disparity_px.unwrap() - t.disparity_px.unwrap()).powi(2);
            assert!(obs.processing_s.unwrap() > 0.0);
            assert!(obs.stage_times_s.iter().any(|(s, _)| s == "stereo"));
        }
    }
    assert!(n >= 12, "enough frames with the ball wholly in view: {n}");
    let rms = (e2 / n as f64).sqrt();
    let rms_dd = (dd2 / (n / 2) as f64).sqrt();
    eprintln!("pixel error RMS {rms:.3} px, disparity error RMS {rms_dd:.3} px over {n} points");
    assert!(rms <= 0.3, "pixel error RMS {rms}");
    assert!(rms_dd <= 0.3, "disparity error RMS {rms_dd}");
}

#[test]
fn measured_latency_is_recorded_and_a_trace_run_replays_it_bit_for_bit() {
    let a = tmp("measured");
    let scenario = track_as_shipped(
        "",
        &[
            "duration_s=2.0",
            "latency.scale=3.0",
            "latency.offset_s=0.01",
        ],
    );
    let out = run_to(&scenario, &a);
    // How many frames one worker processes depends on the machine's speed and load; that
    // every captured frame is either processed (and timed) or dropped does not, nor that the
    // first one (the worker idle at t = 0) is processed.
    assert_eq!(out.frames.frames, 51, "2 s at 25 frames/s");
    assert!(out.frames.processing_s.count >= 1);
    assert_eq!(
        out.frames.processing_s.count + out.frames.dropped,
        out.frames.frames
    );
    let frames = std::fs::read_to_string(a.join("frames.csv")).unwrap();
    let mut lines = frames.lines();
    let header: Vec<_> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (lat, proc_, dropped) = (col("latency_s"), col("processing_s"), col("dropped"));
    let mut processed = 0;
    for l in lines {
        let c: Vec<_> = l.split(',').collect();
        if c[dropped] == "1" {
            continue;
        }
        let l_k: f64 = c[proc_].parse().unwrap();
        let tau: f64 = c[lat].parse().unwrap();
        assert_eq!(
            tau.to_bits(),
            (3.0 * l_k + 0.01).to_bits(),
            "tau = scale L + offset"
        );
        processed += 1;
    }
    let stages = std::fs::read_to_string(a.join("stages.csv")).unwrap();
    assert_eq!(
        stages.lines().filter(|l| l.contains(",segment,")).count(),
        processed
    );

    let b = tmp("replay");
    let trace = a.join("frames.csv");
    let replay = track_as_shipped(
        "",
        &[
            "duration_s=2.0",
            "latency.kind=trace",
            &format!("latency.path=\"{}\"", trace.display()),
        ],
    );
    run_to(&replay, &b);
    let ta = std::fs::read(a.join("timeseries.csv")).unwrap();
    let tb = std::fs::read(b.join("timeseries.csv")).unwrap();
    assert!(
        ta == tb,
        "timeseries.csv differs between the measured run and its replay"
    );
}

#[test]
fn occlusion_loses_the_target_counts_it_and_tracking_recovers() {
    // The ball crosses behind a box: lost frames, then found again by the full-frame search.
    let extra = r#"
[[scene.distractors]]
shape = "box"
position_m = [0.0, 4.0, 1.2]
size_m = [0.45, 0.2, 0.6]
colour = [150, 120, 90]
"#;
    let scenario = track(
        extra,
        &[
            "duration_s=3.0",
            "object.trajectory={kind = \"linear\", position_m = [-0.9, 6.0, 1.2], velocity_m_s = [0.6, 0.0, 0.0]}",
            "axes.pan.initial=-8.5",
        ],
    );
    let out = run_to(&scenario, &tmp("occlusion"));
    assert!(out.frames.lost >= 3, "lost {} frames", out.frames.lost);
    let last_lost = out
        .frames
        .processed
        .iter()
        .filter(|f| f.lost)
        .map(|f| f.t_capture_s)
        .next_back()
        .unwrap();
    assert!(
        last_lost < 2.5,
        "found again after the box, last loss at {last_lost} s"
    );
    let tail = &out.trace.gaze_error_rad[out.trace.gaze_error_rad.len() - 300..];
    assert!(
        tail.iter().all(|e| e.to_degrees() < 3.0),
        "tracking again at the end"
    );
}

#[test]
fn a_same_coloured_distractor_and_a_target_leaving_the_view_never_panic() {
    // Same red, bigger, nearer, 25 deg to the right: it comes into view as the head follows the
    // target right; `nearest` selection with the ROI keeps the target.
    let extra = r#"
[[scene.distractors]]
shape = "sphere"
position_m = [2.33, 5.0, 1.0]
radius_m = 0.2
colour = [210, 40, 30]
"#;
    let s = track(extra, &["duration_s=4.0"]);
    let out = run_to(&s, &tmp("distractor"));
    let rms = (out.trace.gaze_error_rad.iter().map(|e| e * e).sum::<f64>()
        / out.trace.gaze_error_rad.len() as f64)
        .sqrt();
    assert!(
        rms.to_degrees() < 3.0,
        "stayed on the target, rms {}",
        rms.to_degrees()
    );
    // The distractor is a real threat: without the ROI, picking the largest blob follows it.
    let mut naive = s.clone();
    naive.vision_stages = vision::pipeline::default_specs(false);
    for st in &mut naive.vision_stages {
        if st.kind == "select" {
            st.params
                .insert("by".into(), toml::Value::String("largest".into()));
        }
    }
    let out = run_to(&naive, &tmp("distractor_naive"));
    let worst = out
        .trace
        .gaze_error_rad
        .iter()
        .fold(0.0f64, |a, e| a.max(*e));
    assert!(
        worst.to_degrees() > 10.0,
        "largest-blob tracker jumped to the distractor: {}",
        worst.to_degrees()
    );

    // A target too fast for a rate-limited head leaves the view: lost frames, no error.
    let s = track(
        "",
        &[
            "duration_s=2.0",
            "axes.pan.rate_max=5.0",
            "object.trajectory={kind = \"linear\", position_m = [0.0, 6.0, 1.2], velocity_m_s = [6.0, 0.0, 0.0]}",
        ],
    );
    let out = run_to(&s, &tmp("leaving"));
    assert!(out.frames.lost > 10, "lost {}", out.frames.lost);
}

#[test]
fn zoom_follows_the_stereo_depth() {
    let s = track("", &["duration_s=4.0"]);
    let dir = tmp("zoom");
    run_to(&s, &dir);
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let last: Vec<f64> = ts
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap_or(f64::NAN))
        .collect();
    let (zoom, depth) = (last[3], last[14]);
    // Desired zoom: target_radius_px * Z / (R f_wide); the zoom axis lags it (kp 0.3, PT1).
    let want = 20.0 * depth / (0.12 * s.camera.rig.intrinsics.focal_wide_px);
    assert!(
        zoom > 1.1 && (zoom - want).abs() < 0.35 * want,
        "zoom {zoom}, desired {want}"
    );
    assert!(zoom <= 18.0);
}

/// Delay margin of the paper's loop `kp Gcl(s) e^{-s tau}` (Gcl: PI + PT1 inner loop), from the
/// exact frequency response: `tau_max = min over gain crossovers of PM / w_gc`.
fn paper_delay_margin(kc_km: f64, tc: f64, tm: f64, kp: f64) -> f64 {
    let gcl = |w: f64| {
        // R P = Kc Km (1 + Tc s) / (Tc s (1 + Tm s)); Gcl = RP / (1 + RP).
        let s = nalgebra::Complex::new(0.0, w);
        let rp = kc_km * (1.0 + tc * s) / (tc * s * (1.0 + tm * s));
        kp * rp / (1.0 + rp)
    };
    let mut best = f64::INFINITY;
    let mut prev = gcl(1e-3).norm() - 1.0;
    let mut w = 1e-3;
    while w < 100.0 {
        let w2 = w * 1.001;
        let cur = gcl(w2).norm() - 1.0;
        if prev.signum() != cur.signum() {
            let pm = std::f64::consts::PI + gcl(w2).arg();
            best = best.min(pm / w2);
        }
        prev = cur;
        w = w2;
    }
    best
}

#[test]
fn a_rendered_run_becomes_unstable_near_the_predicted_latency() {
    // The paper's loop (Kc Km = 0.5, Tc = 0.2 s, Tm = 1 s, kp = 1): PM 98 deg at 1.73 rad/s,
    // tau_max = 0.9897 s (python-control/scipy: tests/fixtures/analysis/margins.json,
    // `paper_tau0.0` delay_margin_s). Rendered 320x240 frames through the default pipeline,
    // every frame processed (pipelined), each frame's latency from a recorded trace, not the
    // wall clock: the run is deterministic.
    let margins: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/fixtures/analysis/margins.json")).unwrap(),
    )
    .unwrap();
    let fixture_margin = margins["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "paper_tau0.0")
        .unwrap()["exact"]["delay_margin_s"]
        .as_f64()
        .unwrap();
    let tau_max = paper_delay_margin(0.5, 0.2, 1.0, 1.0);
    assert!((tau_max - fixture_margin).abs() < 1e-3, "tau_max {tau_max}");
    // What the analysis justifies: at 25 frames/s the measurement is sampled and held, which
    // adds between 0 and one frame period T = 0.04 s of delay (T/2 on average; the crossover
    // 1.73 rad/s is far below the Nyquist 78 rad/s), so the sampled loop's limit lies in
    // [tau_max - T, tau_max] = [0.95, 0.99] s. The trace jitters +-5 % around its mean. At
    // 0.9 tau_max (0.89 s, >= 6 % inside the limit) the swings must decay (rate < 0) and the
    // verdict be stable; at 1.1 tau_max (1.09 s, >= 10 % beyond) they must grow (rate > 0)
    // and the verdict be unstable. (The 60 s verdict calls growth only past 0.02/s, reached
    // near 1.05 tau_max; the boundary itself is located by `avsim sweep --critical`,
    // tests/sweep_cli.rs.)
    let dir = tmp("traces");
    let run_at = |factor: f64| {
        let aim = factor * tau_max;
        // A deterministic stand-in for a measured trace: an equidistributed +-5 % jitter.
        let text: String = (0..1600)
            .map(|k| {
                let u = (k as f64 * 0.618_033_988_749_895).fract();
                format!("{}\n", aim * (1.0 + 0.1 * (u - 0.5)))
            })
            .collect();
        let trace = dir.join(format!("trace_{factor}.csv"));
        std::fs::write(&trace, text).unwrap();
        let o = sets(&[
            "camera.model=rendered",
            "camera.width_px=320",
            "camera.height_px=240",
            "latency.kind=trace",
            &format!("latency.path={}", trace.display()),
            "duration_s=60.0",
            "log.plots=false",
        ]);
        let s = Scenario::load(&repo("scenarios/paper_step.toml"), &o).unwrap();
        let out = run_to(&s, &tmp(&format!("run_{factor}")));
        let summary = sim::metrics::summarize(&s, &out);
        eprintln!(
            "tau = {factor} tau_max: stable {} ({:?}), growth {:.4}/s",
            summary.stable, summary.stability.verdict, summary.stability.growth_rate_per_s
        );
        (summary.stable, summary.stability.growth_rate_per_s)
    };
    let (stable, growth) = run_at(0.9);
    assert!(
        stable && growth < 0.0,
        "0.9 tau_max: stable {stable}, growth {growth}"
    );
    let (stable, growth) = run_at(1.1);
    assert!(
        !stable && growth > 0.0,
        "1.1 tau_max: stable {stable}, growth {growth}"
    );
}
