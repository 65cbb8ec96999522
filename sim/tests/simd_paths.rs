//! Every vector kernel of the renderer compared with its scalar twin on every SIMD level this
//! build and CPU have; prints which paths it covered (a test without the harness, so that its
//! output shows in a plain `cargo test`).

use sim::render::simd::coverage_line;
use sim::render::simd_check::{check_all, KERNELS};

fn main() {
    let checks = check_all();
    let mut failed = 0;
    for c in &checks {
        match &c.result {
            Ok(n) => println!(
                "simd_paths: {} {} twin: {n} cases bit-identical to scalar",
                c.kernel,
                c.level.name()
            ),
            Err(e) => {
                failed += 1;
                println!("simd_paths: FAILED {e}");
            }
        }
    }
    let twins: usize = KERNELS
        .iter()
        .map(|(_, t, _)| t.iter().filter(|l| l.is_available()).count())
        .sum();
    assert_eq!(checks.len(), twins, "every twin this CPU can run");
    println!("SIMD paths tested: {}", coverage_line());
    if failed > 0 {
        eprintln!("simd_paths: {failed} comparison(s) failed");
        std::process::exit(1);
    }
}
