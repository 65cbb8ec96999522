//! Driving the closed loop from your own code: step it, stop at a time, look at its state.
//!
//! ```sh
//! cargo run --release -p sim --example step_loop
//! ```

use sim::engine::Loop;
use sim::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_step.toml");
    let scenario = Scenario::load(&path, &[])?;
    let source = sim::make_source(&scenario)?;
    let mut lp = Loop::new(scenario.clone(), source)?;

    // One step at a time until the first measurement arrives (after the dead-time).
    while lp.measurement_in_use().is_none() {
        lp.step()?;
    }
    let m = lp.measurement_in_use().expect("arrived");
    println!(
        "t = {:.3} s: first measurement (frame {}, captured at {:.3} s, latency {:.3} s, \
         error {:.1} px)",
        lp.time_s(),
        m.frame,
        m.t_capture_s,
        m.latency_s,
        m.err_x_px
    );

    // Stop at a time and read the state.
    lp.run_until(1.0)?;
    let pan = lp.axes()[0].state();
    println!(
        "t = {:.3} s: pan {:.4} deg (setpoint {:.4} deg, integral {:.4}), {} frames in flight, \
         {} captured",
        lp.time_s(),
        pan.position.to_degrees(),
        lp.setpoints().pan.to_degrees(),
        pan.integral,
        lp.delay_line().in_flight().count(),
        lp.frame_stats().frames
    );

    // Run to the end and summarize, as `avsim run` does.
    let (outcome, ()) = lp.run()?;
    let summary = sim::metrics::summarize(&scenario, &outcome);
    println!(
        "end: {} ({:?}), overshoot {:?} %, settling {:?} s",
        if summary.stable { "stable" } else { "unstable" },
        summary.stability.verdict,
        summary.overshoot_pct,
        summary.settling_time_s
    );
    Ok(())
}
