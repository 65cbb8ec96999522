//! Property test of `analyze` (issue #25): over random accepted inputs (gains, time
//! constants, delays, frame rates, Pade orders, both processing modes, the four laws) the
//! analysis answers, or refuses its input up front; it never fails numerically, and it
//! answers in bounded time. The cases come from a seeded generator, so a failure names a
//! case that reproduces.
//!
//! The time bound is generous (10 s a case, for what takes well under 1 s on a 2-core
//! machine): it catches a return of costs that grow with the delay in frames (minutes), not
//! a loaded machine.

use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use sim::analysis::AnalysisError;
use sim::analyze::{analyze, AnalyzeOptions};
use sim::scenario::{AxisName, Override, Scenario};
use std::time::{Duration, Instant};

const CASES: usize = 60;
const GENEROUS: Duration = Duration::from_secs(10);

fn log_uniform(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..hi.ln())).exp()
}

/// One random case: the overrides on `paper_step.toml` and the analysis options.
fn case(rng: &mut impl Rng) -> (Vec<String>, AnalyzeOptions) {
    let mut sets = vec![
        format!("axes.pan.kc={}", log_uniform(rng, 0.05, 5.0)),
        format!("axes.pan.tc_s={}", log_uniform(rng, 0.05, 3.0)),
        format!("axes.pan.km={}", log_uniform(rng, 0.1, 3.0)),
        format!("axes.pan.tm_s={}", log_uniform(rng, 0.05, 3.0)),
        format!("outer.kp={}", log_uniform(rng, 0.1, 5.0)),
    ];
    let law = ["paper", "look_at", "pi", "smith"][rng.random_range(0..4)];
    sets.push(format!("outer.law={law}"));
    if law == "pi" || law == "smith" {
        sets.push(format!("outer.ki_per_s={}", log_uniform(rng, 0.01, 3.0)));
    }
    if law == "smith" {
        sets.push(format!(
            "outer.params.model_gain_factor={}",
            log_uniform(rng, 0.5, 2.0)
        ));
    }
    let fps: f64 = [10.0, 25.0, 60.0, 200.0, 1000.0][rng.random_range(0..5)];
    sets.push(format!("camera.frame_rate_hz={fps}"));
    sets.push(format!("dt_s={}", (1.0 / fps).min(0.001)));
    let processing = ["pipelined", "single_worker"][rng.random_range(0..2)];
    sets.push(format!("latency.processing={processing}"));
    let delays = (0..rng.random_range(1..3))
        .map(|_| {
            if rng.random_bool(0.1) {
                0.0
            } else {
                log_uniform(rng, 1e-6, 30.0)
            }
        })
        .collect();
    let opts = AnalyzeOptions {
        axis: AxisName::Pan,
        delays,
        pade_order: rng.random_range(1..=20),
        latency: None,
    };
    (sets, opts)
}

/// What became of one case.
enum Outcome {
    Answered,
    Refused,
}

fn run_case(i: usize, sets: &[String], opts: &AnalyzeOptions) -> Outcome {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper_step.toml");
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    let Ok(sc) = Scenario::load(std::path::Path::new(path), &overrides) else {
        return Outcome::Refused;
    };
    let start = Instant::now();
    let result = analyze(&sc, opts);
    let took = start.elapsed();
    assert!(took < GENEROUS, "case {i} took {took:?}: {sets:?} {opts:?}");
    match result {
        Ok(_) => Outcome::Answered,
        Err(AnalysisError::Numerical(m)) => {
            panic!("case {i}: numerical failure `{m}` on {sets:?} {opts:?}")
        }
        Err(_) => Outcome::Refused,
    }
}

/// The cases are drawn in order from one seed, then run in parallel (each is independent).
#[test]
fn analyze_answers_or_refuses_its_input_in_bounded_time() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(25);
    let cases: Vec<_> = (0..CASES).map(|_| case(&mut rng)).collect();
    let outcomes: Vec<Outcome> = cases
        .par_iter()
        .enumerate()
        .map(|(i, (sets, opts))| run_case(i, sets, opts))
        .collect();
    let answered = outcomes
        .iter()
        .filter(|o| matches!(o, Outcome::Answered))
        .count();
    assert!(
        answered >= CASES * 3 / 4,
        "{answered} answered, {} refused",
        CASES - answered
    );
}
