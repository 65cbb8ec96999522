//! A controller from another crate, used from a scenario file: registers the `dead_zone` law
//! (in `dead_zone.rs`) and runs `custom_law/dead_zone.toml`, which names it.
//!
//! ```sh
//! cargo run --release -p sim --example custom_law
//! ```

mod dead_zone;

use sim::control::LawRegistry;
use sim::engine::Loop;
use sim::scenario::ScenarioSource;
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_law/dead_zone.toml");
    let mut laws = LawRegistry::builtin();
    laws.register(dead_zone::DeadZoneKind)?;
    let laws = Arc::new(laws);
    let scenario = ScenarioSource::read(&path)?
        .with_law_registry(laws.clone())
        .build(&[])?;
    let source = sim::make_source(&scenario)?;
    let law = scenario.build_law(&laws)?;
    let (outcome, ()) = Loop::builder(scenario.clone(), source)
        .law(law)
        .build()?
        .run()?;
    let summary = sim::metrics::summarize(&scenario, &outcome);
    println!(
        "law {}: {} ({:?}), rms error {:.3} deg, final error {:.3} deg",
        scenario.outer.law.kind,
        if summary.stable { "stable" } else { "unstable" },
        summary.stability.verdict,
        summary.rms_error_deg,
        summary.final_error_deg
    );
    match scenario.loop_model(sim::scenario::AxisName::Pan) {
        Ok(_) => println!("the analysis has a linear model"),
        Err(e) => println!("analysis: {e}"),
    }
    Ok(())
}
