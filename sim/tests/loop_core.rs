//! The steppable loop: stepping it by hand gives the same run as running it through; a law
//! from outside the crate runs from a scenario file; the built-in laws are plugins like it.

#[path = "../examples/custom_law/dead_zone.rs"]
mod dead_zone;

use sim::control::LawRegistry;
use sim::engine::{FrameRecord, Loop, Observer, StepRecord};
use sim::scenario::{Override, Scenario, ScenarioSource};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use vision::camera::Eye;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn load(path: &str, sets: &[&str]) -> Scenario {
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::load(&repo(path), &overrides).unwrap()
}

/// Keeps every logged step and frame.
#[derive(Default)]
struct Keep {
    steps: Vec<StepRecord>,
    frames: Vec<FrameRecord>,
}

impl Observer for Keep {
    fn step(&mut self, r: &StepRecord) -> Result<(), SimError> {
        self.steps.push(*r);
        Ok(())
    }
    fn frame(&mut self, r: &FrameRecord, _: &dyn MeasurementSource) -> Result<(), SimError> {
        self.frames.push(r.clone());
        Ok(())
    }
}

/// The same records, bit for bit (NaN cells included, which `==` would call different).
fn assert_same(a: &Keep, b: &Keep) {
    assert_eq!(a.steps.len(), b.steps.len());
    assert_eq!(format!("{:?}", a.steps), format!("{:?}", b.steps));
    assert_eq!(format!("{:?}", a.frames), format!("{:?}", b.frames));
}

fn run_through(sc: &Scenario) -> Keep {
    run_with(sc, &LawRegistry::builtin())
}

/// Runs `sc` with its law built from `laws` (a registry holding the test's own kinds).
fn run_with(sc: &Scenario, laws: &LawRegistry) -> Keep {
    let lp = Loop::builder(sc.clone(), sim::make_source(sc).unwrap())
        .law(sc.build_law(laws).unwrap())
        .observer(Keep::default())
        .build();
    lp.unwrap().run().unwrap().1
}

#[test]
fn stepping_by_hand_and_stopping_at_times_gives_the_same_run() {
    let sc = load("scenarios/evi_d70_circle.toml", &["duration_s=4"]);
    let whole = run_through(&sc);
    let mut lp =
        Loop::with_observer(sc.clone(), sim::make_source(&sc).unwrap(), Keep::default()).unwrap();
    lp.run_until(1.0).unwrap();
    assert_eq!(lp.step_index(), 1000);
    assert!((lp.time_s() - 1.0).abs() < 1e-12);
    assert_eq!(lp.total_steps(), 4000);
    assert!(!lp.finished());
    // the trace holds every step run so far (steps 0..999)
    assert_eq!(lp.trace().t_s.len(), 1000);
    assert_eq!(lp.trace().t_s.last(), Some(&0.999));
    // The state now is the pose the next logged step will show.
    let pose = lp.pose();
    assert!(lp.step().unwrap());
    assert_eq!(lp.observer().steps.last().unwrap().pan_rad, pose.pan);
    lp.run_until(2.5).unwrap();
    let in_use = *lp
        .measurement_in_use()
        .expect("measurements arrive by 2.5 s");
    assert!(in_use.t_capture_s < 2.5 && in_use.latency_s > 0.0);
    assert!(lp.frame_stats().frames > 50);
    while lp.step().unwrap() {}
    assert!(lp.finished());
    assert!(!lp.step().unwrap(), "a finished loop stays finished");
    let (_, kept) = lp.into_outcome();
    assert_same(&kept, &whole);
}

#[test]
fn every_built_in_law_is_a_registered_plugin() {
    assert_eq!(
        LawRegistry::builtin().names(),
        vec!["paper", "look_at", "pi", "smith"]
    );
    let o: Vec<Override> = vec!["outer.law=chase".parse().unwrap()];
    let err = Scenario::load(&repo("scenarios/paper_step.toml"), &o)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("override outer.law") && err.contains("known laws: paper, look_at, pi, smith"),
        "{err}"
    );
}

#[test]
fn a_custom_law_runs_from_a_scenario_file() {
    let mut laws = LawRegistry::builtin();
    laws.register(dead_zone::DeadZoneKind).unwrap();
    let laws = Arc::new(laws);
    let path = repo("sim/examples/custom_law/dead_zone.toml");
    let source = ScenarioSource::read(&path)
        .unwrap()
        .with_law_registry(laws.clone());
    let build = |sets: &[&str]| {
        let o: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
        source.build(&o)
    };
    // With no dead zone it is `look_at`, bit for bit.
    let zero = build(&["outer.params.dead_zone_deg=0"]).unwrap();
    let look_at = build(&["outer.law=look_at", "outer.params={}"]).unwrap();
    let (a, b) = (run_with(&zero, &laws), run_through(&look_at));
    assert_same(&a, &b);
    // With one, the head stops inside it: the last error is below the zone, and larger than
    // look_at's (which keeps closing in).
    let zoned = build(&[]).unwrap();
    let (outcome, ()) = Loop::builder(zoned.clone(), sim::make_source(&zoned).unwrap())
        .law(zoned.build_law(&laws).unwrap())
        .build()
        .unwrap()
        .run()
        .unwrap();
    let s = sim::metrics::summarize(&zoned, &outcome);
    let last_look_at = b.steps.last().unwrap().gaze_error_rad.to_degrees();
    assert!(s.final_error_deg < 0.5 + 1e-6, "{}", s.final_error_deg);
    assert!(
        s.final_error_deg > last_look_at,
        "{} vs {last_look_at}",
        s.final_error_deg
    );
    // It has no linear model, and the analysis says so.
    let err = zoned
        .loop_model(sim::scenario::AxisName::Pan)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("dead_zone") && err.contains("no linear model"),
        "{err}"
    );
    // A bad parameter is reported against the file's line.
    let bad = build(&["outer.params.dead_zone_deg=-1"])
        .unwrap_err()
        .to_string();
    assert!(
        bad.contains("outer.params.dead_zone_deg") && bad.contains("[0, 90)"),
        "{bad}"
    );
    let unknown = build(&["outer.params.zone=1"]).unwrap_err().to_string();
    assert!(unknown.contains("outer.params"), "{unknown}");
    // Without the registration the law is unknown, and the known ones are listed.
    let plain = ScenarioSource::read(&path).unwrap().build(&[]).unwrap_err();
    let plain = plain.to_string();
    assert!(
        plain.contains("unknown law `dead_zone`") && plain.contains("look_at"),
        "{plain}"
    );
}

/// The scenario's (ideal) camera with an exposure that looks back `lookback_s`, as a
/// motion-blurred camera does: the loop must keep that much pose history.
fn looking_back(sc: &Scenario, lookback_s: f64) -> Box<dyn MeasurementSource> {
    Box::new(sim::source::WithLookback::new(
        sim::make_source(sc).unwrap(),
        lookback_s,
    ))
}

#[test]
fn the_loop_keeps_the_poses_an_exposure_looks_back_on() {
    let sc = load(
        "scenarios/paper_step.toml",
        &["duration_s=2", "log.every_n_steps=1"],
    );
    let mut lp = Loop::with_observer(sc.clone(), looking_back(&sc, 0.05), Keep::default()).unwrap();
    lp.run_until(1.0).unwrap();
    let now = lp.step_index();
    let steps = &lp.observer().steps;
    // every pose of the last 0.05 s (50 steps) is the one the step recorded
    for back in [1u64, 7, 30, 50] {
        let k = now - back;
        let t = k as f64 * sc.dt_s;
        assert_eq!(
            lp.pose_at(t).pan.to_bits(),
            steps[k as usize].pan_rad.to_bits(),
            "{back} steps back"
        );
    }
}

#[test]
fn an_exposure_beyond_the_pose_history_bound_is_refused() {
    use sim::engine::MAX_POSE_HISTORY;
    // dt = 0.5 s: the step counts are exact, so the bound itself is tested
    let sc = load(
        "scenarios/paper_step.toml",
        &["dt_s=0.5", "duration_s=2", "camera.frame_rate_hz=1"],
    );
    let at_bound = (MAX_POSE_HISTORY - 2) as f64 * 0.5; // ceil(l / dt) + 2 = the bound
    assert!(Loop::new(sc.clone(), looking_back(&sc, at_bound)).is_ok());
    for over in [at_bound + 0.5, 1e9, f64::NAN] {
        match Loop::new(sc.clone(), looking_back(&sc, over)) {
            Err(e @ SimError::ExposureTooLong { .. }) => {
                assert!(e.to_string().contains("at most"), "{e}")
            }
            Err(e) => panic!("lookback {over}: {e}"),
            Ok(_) => panic!("lookback {over} accepted"),
        }
    }
}

/// A law that answers its first measurement with a setpoint that is not a number.
struct NotANumber;

impl sim::control::Law for NotANumber {
    fn update(&mut self, _: &sim::control::Arrival) -> sim::control::LawOutput {
        Ok(Some([f64::NAN, 0.0]))
    }
}

struct NotANumberKind;

impl sim::control::LawKind for NotANumberKind {
    fn name(&self) -> &'static str {
        "not_a_number"
    }
    fn summary(&self) -> &'static str {
        "answers with NaN (a numerical breakdown, for the test)"
    }
    fn build(
        &self,
        _: &sim::control::LawSpec,
        _: &sim::control::LawContext,
    ) -> Result<Box<dyn sim::control::Law>, sim::control::LawError> {
        Ok(Box::new(NotANumber))
    }
}

#[test]
fn a_numerical_breakdown_stops_at_the_step_that_went_bad() {
    let mut laws = LawRegistry::builtin();
    laws.register(NotANumberKind).unwrap();
    let laws = Arc::new(laws);
    let sc = ScenarioSource::read(&repo("scenarios/paper_step.toml"))
        .unwrap()
        .with_law_registry(laws.clone())
        .build(&["outer.law=not_a_number".parse().unwrap()])
        .unwrap();
    let mut lp = Loop::builder(sc.clone(), sim::make_source(&sc).unwrap())
        .law(sc.build_law(&laws).unwrap())
        .build()
        .unwrap();
    let err = loop {
        match lp.step() {
            Ok(true) => continue,
            Ok(false) => panic!("the run ended without a breakdown"),
            Err(e) => break e,
        }
    };
    // The first measurement (captured at 0, 0.1 s latency) arrives at step 100; the pan axis
    // integrates the NaN setpoint in that step, so its state at 0.101 s is what went bad.
    match err {
        SimError::NumericalBreakdown { t_s, state } => {
            assert!((t_s - 0.101).abs() < 1e-12, "{t_s}");
            assert!(state.starts_with("pan axis"), "{state}");
        }
        e => panic!("{e}"),
    }
    assert_eq!(lp.step_index(), 100);
}

#[test]
fn every_nth_step_is_logged_and_the_last_one_always() {
    let sc = load(
        "scenarios/paper_step.toml",
        &["duration_s=1.0", "log.every_n_steps=7"],
    );
    let kept = run_through(&sc);
    // steps 0, 7, ..., 994, and the last one, 1000, which is off the grid
    let want: Vec<u64> = (0..=1000).step_by(7).chain([1000]).collect();
    let got: Vec<f64> = kept.steps.iter().map(|r| r.t_s).collect();
    assert_eq!(got.len(), want.len());
    for (t, k) in got.iter().zip(&want) {
        assert!((t - *k as f64 * 1e-3).abs() < 1e-12, "{t} vs step {k}");
    }
}

/// What a source saw of each capture: the frame, the pose `pose_at` gave for a time before
/// it, and whether it reported the target found.
#[derive(Default)]
struct Seen {
    looked_back: Vec<(f64, f64)>,
    found: Vec<(u64, bool)>,
}

/// The scenario's camera, asking `Capture::pose_at` for the pose `back_s` before each
/// capture and losing every second frame it processes.
struct Probing {
    inner: Box<dyn MeasurementSource>,
    back_s: f64,
    seen: std::sync::Arc<std::sync::Mutex<Seen>>,
}

impl MeasurementSource for Probing {
    fn name(&self) -> &str {
        "probing"
    }
    fn observe(
        &mut self,
        capture: &sim::source::Capture,
    ) -> Result<sim::source::Observation, SimError> {
        let mut obs = self.inner.observe(capture)?;
        let mut seen = self.seen.lock().unwrap();
        let back = capture.t_s - self.back_s;
        seen.looked_back
            .push((back, (capture.pose_at)(back).left.pan));
        if seen.found.len() % 2 == 1 {
            obs.measurement = None;
        }
        let found = obs.measurement.is_some();
        seen.found.push((capture.frame, found));
        Ok(obs)
    }
    fn lookback_s(&self) -> f64 {
        self.back_s
    }
}

#[test]
fn frame_counts_records_and_looked_back_poses_are_what_the_source_saw() {
    // One worker, 0.1 s latency at 25 frames/s: two of every three frames are dropped.
    let sc = load(
        "scenarios/paper_step.toml",
        &[
            "duration_s=2",
            "log.every_n_steps=1",
            "latency.processing=\"single_worker\"",
        ],
    );
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Seen::default()));
    // 10.5 steps back: the step the pose belongs to is unambiguous
    let source = Probing {
        inner: sim::make_source(&sc).unwrap(),
        back_s: 0.0105,
        seen: seen.clone(),
    };
    let lp = Loop::with_observer(sc.clone(), Box::new(source), Keep::default()).unwrap();
    let (outcome, kept) = lp.run().unwrap();
    let seen = seen.lock().unwrap();
    let stats = &outcome.frames;
    let dropped = kept.frames.iter().filter(|r| r.dropped).count() as u64;
    let lost = seen.found.iter().filter(|(_, f)| !f).count() as u64;
    assert_eq!(stats.frames, kept.frames.len() as u64);
    assert_eq!(stats.frames, 51); // 0, 0.04, ..., 2.0 s
    assert_eq!(dropped, 34);
    assert_eq!(stats.dropped, dropped);
    assert_eq!(seen.found.len() as u64, stats.frames - dropped);
    assert_eq!(lost, 8);
    assert_eq!(stats.lost, lost);
    // each processed frame's record says what the source reported
    let processed: Vec<(u64, bool)> = kept
        .frames
        .iter()
        .filter(|r| !r.dropped)
        .map(|r| (r.frame, r.found))
        .collect();
    assert_eq!(processed, seen.found);
    // and the pose it was given for 10.5 steps before the capture is the one logged at step
    // capture - 11 (captures before 0.0105 s get the first pose)
    for (t, pan) in &seen.looked_back {
        let k = (t / sc.dt_s).floor().max(0.0) as usize;
        assert_eq!(
            pan.to_bits(),
            kept.steps[k].pan_rad.to_bits(),
            "pose at {t}"
        );
    }
    assert!(seen.looked_back.iter().any(|(_, pan)| *pan != 0.0));
}

/// Refuses the `n`-th step record, or every frame record.
struct Refusing {
    at_step: Option<usize>,
    steps: usize,
}

impl Observer for Refusing {
    fn step(&mut self, _: &StepRecord) -> Result<(), SimError> {
        self.steps += 1;
        match self.at_step {
            Some(n) if self.steps == n => Err(SimError::Observer("step refused".into())),
            _ => Ok(()),
        }
    }
    fn frame(&mut self, _: &FrameRecord, _: &dyn MeasurementSource) -> Result<(), SimError> {
        match self.at_step {
            None => Err(SimError::Observer("frame refused".into())),
            Some(_) => Ok(()),
        }
    }
}

#[test]
fn composed_observers_are_each_told_every_record_and_an_error_stops_the_run() {
    let sc = load(
        "scenarios/paper_step.toml",
        &["duration_s=0.5", "log.every_n_steps=1"],
    );
    let whole = run_through(&sc);
    let mut by_ref = Keep::default();
    let composed = (
        &mut by_ref,
        (
            Box::new(Keep::default()),
            (Some(Keep::default()), None::<Keep>),
        ),
    );
    let lp = Loop::with_observer(sc.clone(), sim::make_source(&sc).unwrap(), composed).unwrap();
    let (_, (_, (boxed, (some, _)))) = lp.run().unwrap();
    assert_same(&whole, &boxed);
    assert_same(&whole, some.as_ref().unwrap());
    assert_same(&whole, &by_ref);
    // the first observer's error stops the run before the second one hears of that record
    for (at_step, message) in [(Some(20), "step refused"), (None, "frame refused")] {
        let refusing = Refusing { at_step, steps: 0 };
        let mut after = Keep::default();
        let lp = Loop::with_observer(
            sc.clone(),
            sim::make_source(&sc).unwrap(),
            (Box::new(refusing), Some(&mut after)),
        )
        .unwrap();
        match lp.run() {
            Err(SimError::Observer(m)) => assert_eq!(m.to_string(), message),
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("the run went on past {message}"),
        }
        let told = (after.steps.len(), after.frames.len());
        match at_step {
            Some(n) => assert_eq!(told.0, n - 1, "{message}"),
            None => assert_eq!(told.1, 0, "{message}"),
        }
    }
}

/// A law's answers to a fixed sequence of arrivals and steps (the measured error a sine).
fn answers(law: &mut dyn sim::control::Law) -> Vec<Option<[f64; 2]>> {
    use vision::camera::HeadPose;
    let pose = HeadPose {
        pan: 0.01,
        tilt: -0.02,
        zoom: 1.0,
    };
    let mut out = Vec::new();
    for k in 0..200u32 {
        let t = f64::from(k) * 0.01;
        out.push(law.tick(t, &pose).unwrap());
        if k % 4 == 0 {
            let arrival = sim::control::Arrival {
                t_s: t,
                t_capture_s: (t - 0.1).max(0.0),
                latency_s: 0.1,
                pose_at_capture: pose,
                pose_now: pose,
                measurement: None,
                error_rad: Some([0.1 * (3.0 * t).sin(), 0.05 * (2.0 * t).cos()]),
            };
            out.push(law.update(&arrival).unwrap());
        }
    }
    out
}

#[test]
fn a_reset_law_answers_as_a_freshly_built_one() {
    let laws = LawRegistry::builtin();
    for (path, sets) in [
        (
            "scenarios/paper_step.toml",
            &["outer.law=pi", "outer.ki_per_s=0.5"][..],
        ),
        ("scenarios/paper_smith.toml", &[][..]),
        ("scenarios/evi_d70_circle_predict.toml", &[][..]),
    ] {
        let sc = load(path, sets);
        let mut law = sc.build_law(&laws).unwrap();
        let first = answers(law.as_mut());
        let fresh = answers(sc.build_law(&laws).unwrap().as_mut());
        assert_eq!(
            first, fresh,
            "{path}: the same law built twice answers alike"
        );
        law.reset();
        let again = answers(law.as_mut());
        assert_eq!(first, again, "{path}: after reset");
    }
}

/// A logged step is `saturated` while an axis is at a limit: a turn of 20 deg onto a still
/// target saturates the pan axis's 100 deg/s from the first frame's arrival (40 ms) to about
/// 0.12 s, and the loop stays off the limit once the camera has closed in (fixed latency:
/// nothing depends on the machine).
#[test]
fn a_step_is_saturated_while_the_axis_slews_at_its_rate_limit_and_not_after() {
    let bearing = 20f64.to_radians();
    let at = format!(
        "object.trajectory.position_m=[{}, {}, 1.2]",
        3.0 * bearing.sin(),
        3.0 * bearing.cos()
    );
    let sc = load(
        "scenarios/evi_d70_circle.toml",
        &[
            "object.trajectory.kind=static",
            &at,
            "latency.kind=fixed",
            "latency.tau_s=0.04",
            "duration_s=4",
        ],
    );
    let steps = run_through(&sc).steps;
    let during = |a: f64, b: f64| {
        let s: Vec<_> = steps.iter().filter(|s| s.t_s >= a && s.t_s < b).collect();
        let n = s.iter().filter(|s| s.saturated).count();
        (n, s.len())
    };
    let (slewing, of) = during(0.05, 0.1);
    assert!(
        slewing == of && of >= 40,
        "{slewing} of {of} steps saturated"
    );
    let (settled, of) = during(0.5, 4.0);
    assert_eq!(settled, 0, "{settled} of {of} steps saturated once close");
    let last = steps.last().unwrap();
    assert!(
        (last.pan_rad - bearing).abs() < 5e-3,
        "{} rad",
        last.pan_rad
    );
}

/// A shared head's two cameras are one: either eye's axes and setpoints are the head's (the
/// public `camera_*` calls take either eye for any head).
#[test]
fn a_shared_heads_cameras_both_have_the_heads_axes_and_setpoints() {
    let sc = load(
        "scenarios/evi_d70_circle.toml",
        &["latency.kind=fixed", "latency.tau_s=0.04", "duration_s=1"],
    );
    let mut lp = Loop::new(sc.clone(), sim::make_source(&sc).unwrap()).unwrap();
    lp.run_until(1.0).unwrap();
    let sp = lp.setpoints();
    assert!(sp.pan != 0.0 && sp.tilt != 0.0, "{sp:?}");
    for eye in [Eye::Left, Eye::Right] {
        assert_eq!(lp.camera_setpoints(eye), sp, "{eye:?}");
        let positions = lp.camera_axes(eye).each_ref().map(|a| a.position());
        assert_eq!(
            positions,
            lp.axes().each_ref().map(|a| a.position()),
            "{eye:?}"
        );
    }
}
