//! Behaviour pinned against expectations written from the model, not from the code's output
//! (issue 15, item 5): each test here was made to catch a deliberate mutation that the rest
//! of the suite let through (table in RELIABILITY.md, "Mutation testing").

use sim::engine::{FrameRecord, Loop, Observer, StepRecord};
use sim::scenario::{Override, Scenario};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn load(path: &str, sets: &[&str]) -> Scenario {
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::load(&repo(path), &overrides).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("avsim-pinned-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Keeps every frame record.
#[derive(Default)]
struct Frames(Vec<FrameRecord>);

impl Observer for Frames {
    fn step(&mut self, _: &StepRecord) -> Result<(), SimError> {
        Ok(())
    }
    fn frame(&mut self, r: &FrameRecord, _: &dyn MeasurementSource) -> Result<(), SimError> {
        self.0.push(r.clone());
        Ok(())
    }
}

fn looped(sc: &Scenario) -> Loop<Frames> {
    Loop::with_observer(sc.clone(), sim::make_source(sc).unwrap(), Frames::default()).unwrap()
}

/// `look_at`: `u = y(t_capture) + kp atan(e_px / f)`. On a moving target with a 60 ms
/// lognormal latency the head moves between capture and arrival, so the pose at capture and
/// the pose at arrival differ; every arrival's setpoints are checked against the frame's
/// record (its pose and pixel error at capture), which the loop wrote when it captured it.
#[test]
fn look_at_setpoints_start_from_the_pose_at_capture_of_each_arriving_frame() {
    let sc = load("scenarios/evi_d70_circle.toml", &["duration_s=3"]);
    assert_eq!(sc.outer.law.kind, "look_at");
    let kp = sc.outer.law.kp;
    let k = sc.camera.rig.intrinsics;
    let mut lp = looped(&sc);
    let mut last = None;
    let (mut checked, mut moved) = (0, 0.0f64);
    while lp.step().unwrap() {
        let Some(in_use) = lp.measurement_in_use().copied() else {
            continue;
        };
        if last == Some(in_use.frame) || !in_use.ok {
            last = Some(in_use.frame);
            continue;
        }
        last = Some(in_use.frame);
        let rec = &lp.observer().0[in_use.frame as usize];
        assert_eq!(rec.frame, in_use.frame);
        let f = k.focal_px(rec.pose.zoom);
        let want_pan = rec.pose.pan + kp * (rec.err_x_px / f).atan();
        let want_tilt = rec.pose.tilt - kp * (rec.err_y_px / f).atan();
        let sp = lp.setpoints();
        assert!(
            (sp.pan - want_pan).abs() < 1e-12 && (sp.tilt - want_tilt).abs() < 1e-12,
            "frame {}: setpoints {sp:?}, want pan {want_pan} tilt {want_tilt}",
            in_use.frame
        );
        moved = moved.max((lp.pose().pan - rec.pose.pan).abs());
        checked += 1;
    }
    assert!(checked > 30, "only {checked} arrivals checked");
    // The test means something only if the head moved between capture and arrival.
    assert!(
        moved > 1e-3,
        "the head moved at most {moved} rad during a latency"
    );
}

/// Pipelined frames at 25 Hz (every 40 ms, dt 1 ms) with latencies alternating 0.5 s and
/// 0.1 s: odd frame 2k+1 arrives at step 80k + 140, before even frame 2k (80k + 500). The
/// rule: an arrival older than a measurement already applied is ignored (counted `stale`).
/// A frame is stale exactly when a later-captured frame arrived strictly before it (same
/// step: the earlier capture is delivered first), counted here from the trace alone.
#[test]
fn an_arrival_older_than_the_measurement_in_use_is_ignored() {
    let dir = tmp("stale");
    let trace = dir.join("trace.csv");
    let taus: Vec<f64> = (0..60)
        .map(|i| if i % 2 == 0 { 0.5 } else { 0.1 })
        .collect();
    let text: String = taus.iter().map(|t| format!("{t}\n")).collect();
    std::fs::write(&trace, text).unwrap();
    let sc = load(
        "scenarios/paper_step.toml",
        &[
            "duration_s=2",
            "latency.kind=trace",
            &format!("latency.path={}", trace.display()),
        ],
    );
    let last_step = 2000u64;
    // (capture step, arrival step) of the frames that arrive within the run.
    let frames: Vec<(u64, u64)> = (0..=50u64)
        .map(|i| (40 * i, 40 * i + (taus[i as usize] * 1000.0).round() as u64))
        .filter(|(_, a)| *a <= last_step)
        .collect();
    let stale_want = frames
        .iter()
        .filter(|(c, a)| frames.iter().any(|(c2, a2)| c2 > c && a2 < a))
        .count() as u64;
    assert_eq!(stale_want, 19, "every even frame with 80k + 500 <= 2000");
    let mut lp = looped(&sc);
    let mut in_use_frames = Vec::new();
    while lp.step().unwrap() {
        if let Some(u) = lp.measurement_in_use() {
            if in_use_frames.last() != Some(&u.frame) {
                in_use_frames.push(u.frame);
            }
        }
    }
    assert_eq!(lp.frame_stats().stale, stale_want);
    // The measurement in use never goes back to an older frame: frame 1 arrives first (step
    // 140), so frame 0 (step 500) and every later even frame are never applied.
    assert!(
        in_use_frames.windows(2).all(|w| w[0] < w[1]),
        "{in_use_frames:?}"
    );
    assert_eq!(in_use_frames[0], 1);
    assert!(
        in_use_frames.iter().all(|f| f % 2 == 1),
        "{in_use_frames:?}"
    );
}

/// Routh-Hurwitz: whether the polynomial (highest power first) has a root in the right half
/// plane (a sign change in the first column; no zero-pivot handling, not needed here).
fn routh_unstable(p: &[f64]) -> bool {
    let n = p.len();
    let mut rows: Vec<Vec<f64>> = vec![
        p.iter().step_by(2).copied().collect(),
        p.iter().skip(1).step_by(2).copied().collect(),
    ];
    while rows.len() < n {
        let (a, b) = (&rows[rows.len() - 2], &rows[rows.len() - 1]);
        let next: Vec<f64> = (0..a.len().saturating_sub(1))
            .map(|j| {
                let b_j1 = b.get(j + 1).copied().unwrap_or(0.0);
                (b[0] * a[j + 1] - a[0] * b_j1) / b[0]
            })
            .collect();
        if next.is_empty() {
            break;
        }
        rows.push(next);
    }
    rows.windows(2)
        .any(|w| w[0][0].signum() != w[1][0].signum())
}

/// A pan axis whose inner loop is unstable by itself: DC motor (R 1, L 0.1, Kt = Ke = 1,
/// J 1, b 0, gear 1) under PI Kc 50, Tc 0.05 s. theta/V = Kt / (s ((Ls + R) J s + Kt Ke)),
/// so the closed inner loop is 0.1 Tc s^4 + Tc s^3 + Tc s^2 + Kc Tc s + Kc: Routh gives a
/// negative pivot, growth from any start. No axis limits: the angle grows past the
/// divergence limit (1e6 rad) and the run must stop there with verdict `diverged`, not run
/// on into inf (a numerical breakdown) or to the end.
#[test]
fn a_diverging_axis_stops_the_run_just_past_the_divergence_limit() {
    let (kc, tc) = (50.0, 0.05);
    assert!(routh_unstable(&[0.1 * tc, tc, tc, kc * tc, kc]));
    assert!(
        !routh_unstable(&[1.0, 3.0, 3.0, 1.0]),
        "(s + 1)^3 is stable"
    );
    let sc = load(
        "scenarios/paper_step.toml",
        &[
            "duration_s=10",
            "axes.pan.drive=dc_motor",
            "axes.pan.kc=50",
            "axes.pan.tc_s=0.05",
            "axes.pan.dc_motor={r_ohm=1.0,l_h=0.1,kt_nm_a=1.0,ke_v_s_rad=1.0,j_kg_m2=1.0,\
             b_nm_s_rad=0.0,gear_ratio=1.0}",
        ],
    );
    let mut lp = looped(&sc);
    while lp.step().unwrap() {}
    let pan = lp.pose().pan.abs();
    let t_end = lp.time_s();
    let (outcome, _) = lp.into_outcome();
    let at = outcome.diverged_at_s.expect("the run diverged");
    assert!(at < 10.0 && (at - t_end).abs() < 1e-9, "{at} vs {t_end}");
    // Stopped at the first step past the limit: beyond it, and not by a huge factor (the
    // growth per 1 ms step is far below 10x).
    assert!(
        pan > sim::engine::DIVERGENCE_LIMIT && pan < 10.0 * sim::engine::DIVERGENCE_LIMIT,
        "pan {pan}"
    );
    let v = sim::stability::judge(&outcome, &sc.stability);
    assert_eq!(v.verdict, sim::stability::VerdictKind::Diverged);
    assert!(!v.stable);
}

/// The PI law on the paper's loop and bearing step: the outer loop has an integrator, so the
/// steady-state error of a step is zero (final value 1 of the step), where `paper`
/// (`u = kp e`) settles at kp Gcl(0) / (1 + kp Gcl(0)) = 0.5 of it. kp 1, ki 0.5/s: the
/// remaining error after 30 s is < 0.5 % (the slowest closed-loop pole decays within
/// ~12 s to the 2 % band: settling time 12 s).
#[test]
fn the_pi_law_removes_the_steady_state_error_of_a_step() {
    let run = |sets: &[&str]| {
        let sc = load("scenarios/paper_step.toml", sets);
        let (outcome, _) = looped(&sc).run().unwrap();
        sim::metrics::summarize(&sc, &outcome)
    };
    let pi = run(&["outer.law=pi", "outer.kp=1", "outer.ki_per_s=0.5"]);
    let f = pi.final_value_fraction.unwrap();
    assert!((f - 1.0).abs() < 5e-3, "pi: final value {f} of the step");
    let paper = run(&[]);
    let f = paper.final_value_fraction.unwrap();
    assert!((f - 0.5).abs() < 1e-3, "paper: final value {f} of the step");
}
