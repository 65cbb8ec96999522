//! Mean-square stability with i.i.d. delays (`sim::analysis::random::mean_square`) against a
//! Monte Carlo simulation of the same loop, written here independently of the analysis'
//! transition matrices: the inner loop integrated with RK4 at 1 ms, a single vision worker
//! (a frame at `k T` is processed only if the previous measurement has arrived), each
//! processed frame drawing its delay, the setpoint `-kp y(capture)` applied at the arrival.
//! The second moment of the state across realisations decays on the stable side of the
//! boundary and grows on the unstable side, at the rate `ln(rho)` per processed frame that the
//! analysis gives (and that its exact second-moment recursion shows over the same frames).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sim::analysis::random::{mean_square, LatencyDistribution};
use sim::analysis::LoopModel;
use sim::scenario::ProcessingKind;

const T: f64 = 0.04;
const DT: f64 = 0.001;
/// Realisations per Monte Carlo estimate: enough for the sample mean square to follow the
/// mean near the boundary (see the last assertion).
const RUNS: usize = 2000;

fn uniform(lo: f64, hi: f64) -> LatencyDistribution {
    LatencyDistribution::Uniform {
        min_s: lo,
        max_s: hi,
    }
}

fn ms_radius(m: &LoopModel, d: &LatencyDistribution) -> f64 {
    mean_square(m, ProcessingKind::SingleWorker, T, DT, d)
        .unwrap()
        .unwrap()
        .spectral_radius
}

/// Mean of `|x|^2 + u^2` over realisations after each of `frames` processed frames.
fn monte_carlo(m: &LoopModel, lo: f64, hi: f64, runs: usize, frames: usize) -> Vec<f64> {
    let ss = m.inner.state_space().unwrap();
    let kp = match m.outer {
        sim::analysis::LinearLaw::Paper { kp } => kp,
        _ => unreachable!(),
    };
    let n = ss.order();
    assert!(n <= 8);
    let steps_per_frame = (T / DT).round() as u64;
    let per_run: Vec<Vec<f64>> = (0..runs)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + r as u64);
            // plain arrays: no allocation per RK4 step
            let a: Vec<Vec<f64>> = (0..n)
                .map(|i| (0..n).map(|j| ss.a[(i, j)]).collect())
                .collect();
            let bv: Vec<f64> = (0..n).map(|i| ss.b[(i, 0)]).collect();
            let deriv = |x: &[f64; 8], u: f64| {
                let mut d = [0.0; 8];
                for i in 0..n {
                    d[i] = bv[i] * u + (0..n).map(|j| a[i][j] * x[j]).sum::<f64>();
                }
                d
            };
            let axpy = |x: &[f64; 8], k: &[f64; 8], h: f64| {
                let mut y = *x;
                for i in 0..n {
                    y[i] += h * k[i];
                }
                y
            };
            let mut x = [0.0f64; 8];
            x[0] = 1.0;
            let mut u = 0.0;
            let mut out = Vec::with_capacity(frames);
            let mut step: u64 = 0;
            for _ in 0..frames {
                // capture at `step` (a frame time), delay rounded up to the step as the
                // simulator does
                let tau: f64 = rng.random_range(lo..hi);
                let d = (tau / DT - 1e-9).ceil() as u64;
                let y = (0..n).map(|i| ss.c[i] * x[i]).sum::<f64>();
                let u_new = -kp * y;
                // next processed capture: first frame time at or after the arrival
                let next = (step + d)
                    .div_ceil(steps_per_frame)
                    .max(step / steps_per_frame + 1)
                    * steps_per_frame;
                let arrival = step + d;
                while step < next {
                    if step == arrival {
                        u = u_new;
                    }
                    let h = DT;
                    let k1 = deriv(&x, u);
                    let k2 = deriv(&axpy(&x, &k1, h / 2.0), u);
                    let k3 = deriv(&axpy(&x, &k2, h / 2.0), u);
                    let k4 = deriv(&axpy(&x, &k3, h), u);
                    for i in 0..n {
                        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                    }
                    step += 1;
                }
                if arrival == next {
                    u = u_new;
                }
                out.push(x.iter().map(|v| v * v).sum::<f64>() + u * u);
            }
            out
        })
        .collect();
    (0..frames)
        .map(|k| per_run.iter().map(|v| v[k]).sum::<f64>() / runs as f64)
        .collect()
}

/// `E[|z_j|^2]` of the analysis' state `z = [x, u]` after each of `frames` processed frames,
/// from the second-moment recursion `P_{j+1} = sum_i p_i F_i P_j F_i^T` started where the
/// Monte Carlo starts (`x = e_0`, `u = 0`).
fn second_moment(m: &LoopModel, lo: f64, hi: f64, frames: usize) -> Vec<f64> {
    use sim::analysis::random::interval;
    use sim::analysis::timing::single_worker_interval_matrix;
    let bins = uniform(lo, hi).binned(DT).unwrap();
    let fs: Vec<(nalgebra::DMatrix<f64>, f64)> = bins
        .iter()
        .map(|&(tau, p)| {
            let iv = interval(ProcessingKind::SingleWorker, T, tau).unwrap();
            (single_worker_interval_matrix(m, T, iv).unwrap(), p)
        })
        .collect();
    let dim = fs[0].0.nrows();
    let mut p = nalgebra::DMatrix::<f64>::zeros(dim, dim);
    p[(0, 0)] = 1.0;
    (0..frames)
        .map(|_| {
            p = fs
                .iter()
                .fold(nalgebra::DMatrix::zeros(dim, dim), |acc, (f, w)| {
                    acc + f * &p * f.transpose() * *w
                });
            p.trace()
        })
        .collect()
}

#[test]
fn mean_square_verdict_agrees_with_monte_carlo_on_both_sides_of_the_boundary() {
    let m = LoopModel::paper_reference();
    // the boundary in the upper end of a uniform delay on [0.3, b]
    let lo = 0.3;
    let (mut a, mut b) = (0.8, 1.5);
    assert!(ms_radius(&m, &uniform(lo, a)) < 1.0 && ms_radius(&m, &uniform(lo, b)) > 1.0);
    while b - a > 1e-4 {
        let mid = 0.5 * (a + b);
        if ms_radius(&m, &uniform(lo, mid)) < 1.0 {
            a = mid;
        } else {
            b = mid;
        }
    }
    let boundary = 0.5 * (a + b);
    for (hi, want_stable) in [(boundary - 0.08, true), (boundary + 0.08, false)] {
        let rho = ms_radius(&m, &uniform(lo, hi));
        assert_eq!(rho < 1.0, want_stable, "hi {hi}: rho {rho}");
        let frames = 200;
        // growth per frame of the mean square over the second half (transients gone)
        let (k1, k2) = (frames / 2, frames - 1);
        let rate = |v: &[f64]| (v[k2] / v[k1]).ln() / (k2 - k1) as f64;
        // The window is far enough out: the exact second moment grows there at ln(rho).
        let exact = rate(&second_moment(&m, lo, hi, frames));
        assert!(
            (exact - rho.ln()).abs() < 0.02 * rho.ln().abs(),
            "recursion {exact} vs ln rho {}",
            rho.ln()
        );
        let growth = rate(&monte_carlo(&m, lo, hi, RUNS, frames));
        eprintln!(
            "upper delay {hi:.4} s (boundary {boundary:.4}): rho {rho:.5} (ln {:.5}), \
             recursion {exact:.5}, Monte Carlo growth per frame {growth:.5}",
            rho.ln()
        );
        assert_eq!(
            growth < 0.0,
            want_stable,
            "hi {hi}: MC growth {growth}, rho {rho}"
        );
        // A sample mean of the square near the boundary is carried by few long-delay paths:
        // with 300 runs the rates were -0.006 / +0.006 against ln rho = -0.020 / +0.018, with
        // 1,000 -0.014 / +0.020, with 2,000 -0.016 / +0.018 (the seeds are fixed).
        assert!(
            (growth - rho.ln()).abs() < 0.35 * rho.ln().abs(),
            "MC {growth} vs analysis {}",
            rho.ln()
        );
    }
}
