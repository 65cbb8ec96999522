//! The **sampled-data jitter margin** (Cervin, Lincoln, Eker, Arzen & Buttazzo 2004, "The
//! jitter margin and its application in the design of real-time control systems"): the
//! camera samples `y(kT)` and the setpoint computed from frame `k` takes effect at
//! `kT + tau0 + delta_k`, with `delta_k` anywhere in `[0, J]`, varying from frame to frame
//! (every frame processed: `latency.processing = "pipelined"`). Where the continuous margin
//! of [`super::jitter`] treats the delay as a continuous-time operator, this one keeps the
//! sampling and the hold.
//!
//! The argument (small gain). Against the nominal input (every update at `kT + tau0`), the
//! applied input differs by `w(t) = -sum_k (u_k - u_{k-1}) 1[kT + tau0 <= t < kT + tau0 +
//! delta'_k]`, where `delta'_k <= delta_k` is how long frame `k`'s update (or a newer one) is
//! late; an older arrival that comes after a newer one is ignored, as in the simulator. At
//! most `ceil(J/T)` of these pulses overlap, so by Cauchy-Schwarz
//! `||w||^2 <= K(J) ||u_k - u_{k-1}||^2`, with
//! `K(J) = J + 2 sum_{d >= 1} max(0, J - d T)` (`N^2 T` for `J = N T`, `J` for `J <= T`).
//! The loop from `w` back to the increments is `(1 - z^-1) C(z) / (1 + C(z) P(z))` after the
//! sampled plant response to `w`, whose gain from `L2` to `l2` at frequency `theta` is
//! `sqrt(Phi(theta))`, `Phi(theta) = (1/T) sum_k |G(i (theta + 2 pi k) / T)|^2` (the aliased
//! spectrum). The loop is therefore stable for every jitter `J` with
//! `K(J) * S < 1`, `S = sup_theta |e^{i theta} - 1|^2 |C / (1 + C P)|^2 Phi(theta)`.
//! For `J = N T` this is Cervin et al.'s condition
//! `|P_alias C / (1 + P_ZOH C)| < 1 / (N |e^{i theta} - 1|)`; for `J < T` it is sharper than
//! rounding `N` up to 1. Like the continuous margin it is sufficient, not necessary.
//!
//! `C(z)` is the outer law as a sampled controller ([`super::sampled::law_gains`]), `P(z)`
//! the zero-order-hold plant with the nominal delay (as in [`super::sampled`]), `G(s)` the
//! inner loop; `Phi` comes in closed form from the inner loop's controllability Gramian `X`
//! (`A X + X A^T + B B^T = 0`): `Phi(theta) = C X C^T + 2 Re C (e^{i theta} I - e^{AT})^-1
//! e^{AT} X C^T` (Poisson summation of `r(nT) = C e^{A nT} X C^T`). The simulator's rounding
//! of arrivals up to its physics step is not in it.

use super::error::{check_delay, positive_time, AnalysisError, Breakdown, Refusal, Result};
use super::jitter::golden_max;
use super::model::LoopModel;
use super::sampled::{law_gains, sampled_is_stable, split_delay, LawGains};
use super::ss::{switched_hold, StateSpace};
use nalgebra::{Complex, DMatrix, DVector};
use std::f64::consts::PI;

/// A sampled-data jitter margin and where it is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledJitterMargin {
    /// `J`, s.
    pub j_s: f64,
    /// Frequency of the supremum, rad/s (`theta / T`).
    pub w_rad_s: f64,
}

/// Most frequency points of the supremum search (a delay of many frames makes the loop
/// ripple in `theta`; the grid follows it, up to this bound).
pub const MAX_SAMPLED_JITTER_GRID: usize = 400_000;

/// The jitter `J` with `K(J) = bound` (`K` of the module docs, increasing in `J`).
pub fn jitter_for_bound(bound: f64, t: f64) -> f64 {
    if !bound.is_finite() {
        return f64::INFINITY;
    }
    // K(N T) = N^2 T; between N T and (N + 1) T, K(J) = (2N + 1) J - T N (N + 1).
    let n = (bound / t).sqrt().floor();
    (bound + t * n * (n + 1.0)) / (2.0 * n + 1.0)
}

/// `K(J)` of the module docs: the bound on the energy of the input deviation per unit energy
/// of the input increments.
pub fn pulse_energy_bound(j: f64, t: f64) -> f64 {
    let n = (j / t).floor();
    // J + 2 sum_{d=1}^{n} (J - d T)
    j + 2.0 * (n * j - t * n * (n + 1.0) / 2.0)
}

/// The frequency-response pieces of the sampled loop at one frame period and delay.
struct SampledLoop {
    ss: StateSpace,
    frames: usize,
    phi: DMatrix<f64>,
    gains: LawGains,
    /// The columns `G0`, `G1` (the hold's two parts) and `Phi X C^T` (`X` the Gramian): every
    /// response the loop needs at a frequency is `C (z I - Phi)^-1` of one of them.
    columns: DMatrix<Complex<f64>>,
    /// `C X C^T`.
    cxc: f64,
}

fn gramian(ss: &StateSpace) -> Result<DMatrix<f64>> {
    let n = ss.order();
    // (I (x) A + A (x) I) vec X = -vec(B B^T)
    let eye = DMatrix::<f64>::identity(n, n);
    let k = eye.kronecker(&ss.a) + ss.a.kronecker(&eye);
    let bb = &ss.b * ss.b.transpose();
    let rhs = DVector::from_iterator(n * n, bb.iter().map(|v| -v));
    let x = k
        .lu()
        .solve(&rhs)
        .ok_or(AnalysisError::InvalidInput(Refusal::SingularGramian))?;
    Ok(DMatrix::from_column_slice(n, n, x.as_slice()))
}

impl SampledLoop {
    fn new(model: &LoopModel, t: f64, tau0: f64) -> Result<Self> {
        let ss = model.inner.state_space()?;
        if ss.d.iter().any(|d| *d != 0.0) {
            return Err(AnalysisError::InvalidInput(Refusal::BiproperInnerLoop));
        }
        let eig = ss.a.clone().complex_eigenvalues();
        if eig.iter().any(|e| e.re >= 0.0) {
            return Err(AnalysisError::InvalidInput(Refusal::UnstableInnerLoop));
        }
        let (frames, delta) = split_delay(tau0, t);
        let (phi, g0, g1) = switched_hold(&ss.a, &ss.b, t, delta)?;
        let n = ss.order();
        let c = DMatrix::from_row_slice(1, n, ss.c.as_slice());
        let cx = &c * gramian(&ss)?;
        let cxc = (&cx * c.transpose())[(0, 0)];
        let pxc = &phi * cx.transpose();
        let columns = DMatrix::from_fn(n, 3, |i, j| {
            Complex::new([g0[(i, 0)], g1[(i, 0)], pxc[(i, 0)]][j], 0.0)
        });
        Ok(Self {
            gains: law_gains(model, t)?,
            ss,
            frames,
            phi,
            columns,
            cxc,
        })
    }

    /// `C (z I - Phi)^-1` of the three columns, from one factorisation.
    fn responses(&self, z: Complex<f64>) -> [Complex<f64>; 3] {
        let n = self.ss.order();
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { z } else { Complex::new(0.0, 0.0) };
            d - Complex::new(self.phi[(i, j)], 0.0)
        });
        match m.lu().solve(&self.columns) {
            Some(x) => std::array::from_fn(|j| (0..n).map(|i| x[(i, j)] * self.ss.c[i]).sum()),
            None => [Complex::new(f64::INFINITY, 0.0); 3],
        }
    }

    /// `Phi(theta)` from the responses at `z = e^{i theta}`:
    /// `C X C^T + 2 Re C (z I - Phi)^-1 Phi X C^T`.
    fn aliased_spectrum(&self, r: &[Complex<f64>; 3]) -> f64 {
        self.cxc + 2.0 * r[2].re
    }

    /// `|e^{i theta} - 1|^2 |C / (1 + C P)|^2 Phi(theta)`.
    fn gain(&self, theta: f64) -> f64 {
        let z = Complex::from_polar(1.0, theta);
        let r = self.responses(z);
        // the hold with the nominal delay: z^-m G0 + z^-(m+1) G1
        let zm = z.powi(-(self.frames as i32));
        let p = r[0] * zm + r[1] * (zm / z);
        let LawGains { g, nc, cc, bc } = self.gains;
        let k = if nc == 1 {
            Complex::new(g, 0.0) + cc * bc / (z - 1.0)
        } else {
            Complex::new(g, 0.0)
        };
        let h = k / (k * p + 1.0);
        (z - 1.0).norm_sqr() * h.norm_sqr() * self.aliased_spectrum(&r)
    }
}

/// The sampled-data jitter margin of the pipelined loop at frame period `t` around the
/// nominal delay `tau0`; `None` when the sampled loop is unstable at `tau0`.
pub fn sampled_jitter_margin(
    model: &LoopModel,
    t: f64,
    tau0: f64,
) -> Result<Option<SampledJitterMargin>> {
    positive_time("frame period", t)?;
    check_delay(tau0)?;
    if !sampled_is_stable(model, t, tau0)? {
        return Ok(None);
    }
    let lp = SampledLoop::new(model, t, tau0)?;
    // The loop ripples with period 2 pi / (frames + 1) in theta: 64 points per ripple, at
    // least 4,000 in all.
    let points = 64usize.saturating_mul(lp.frames + 2).max(4000);
    if points > MAX_SAMPLED_JITTER_GRID {
        return Err(AnalysisError::InvalidInput(Refusal::SampledJitterGrid {
            tau_s: tau0,
            frames: lp.frames,
            most: MAX_SAMPLED_JITTER_GRID,
        }));
    }
    let step = PI / points as f64;
    let f = |theta: f64| lp.gain(theta);
    let values: Vec<f64> = (1..=points).map(|i| f(i as f64 * step)).collect();
    if values.iter().any(|v| v.is_nan()) {
        return Err(AnalysisError::Numerical(Breakdown::SampledJitterNan {
            tau_s: tau0,
        }));
    }
    // Refine the largest local maxima (and the end points) by golden section.
    let mut peaks: Vec<usize> = (0..points)
        .filter(|&i| {
            let left = if i == 0 {
                f64::NEG_INFINITY
            } else {
                values[i - 1]
            };
            let right = values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
            values[i] >= left && values[i] >= right
        })
        .collect();
    peaks.sort_by(|a, b| values[*b].total_cmp(&values[*a]));
    peaks.truncate(20);
    let (mut sup, mut at) = (0.0f64, step);
    for i in peaks {
        let theta = (i + 1) as f64 * step;
        let (lo, hi) = ((theta - step).max(1e-12), (theta + step).min(PI));
        let (x, v) = golden_max(&f, lo, hi);
        for (x, v) in [(x, v), (theta, values[i])] {
            if v > sup {
                (sup, at) = (v, x);
            }
        }
    }
    Ok(Some(SampledJitterMargin {
        j_s: jitter_for_bound(1.0 / sup, t),
        w_rad_s: at / t,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The controllability Gramian solves `A X + X A^T + B B^T = 0`, and for a first-order
    /// lag `1 / (s + a)` it is `1 / (2 a)`; a two-state system with two inputs checks the
    /// Kronecker form (both `B B^T` and the sum of the two Kronecker products).
    #[test]
    fn the_gramian_solves_the_lyapunov_equation() {
        let lag = StateSpace::new(
            DMatrix::from_element(1, 1, -4.0),
            DMatrix::from_element(1, 1, 1.0),
            nalgebra::RowDVector::from_element(1, 1.0),
            nalgebra::RowDVector::from_element(1, 0.0),
        )
        .unwrap();
        assert!((gramian(&lag).unwrap()[(0, 0)] - 0.125).abs() < 1e-15);
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, -0.5, -3.0]);
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, -0.2, 2.0]);
        let ss = StateSpace::new(
            a.clone(),
            b.clone(),
            nalgebra::RowDVector::from_row_slice(&[1.0, 0.0]),
            nalgebra::RowDVector::from_row_slice(&[0.0, 0.0]),
        )
        .unwrap();
        let x = gramian(&ss).unwrap();
        let residual = &a * &x + &x * a.transpose() + &b * b.transpose();
        assert!(residual.norm() < 1e-12, "{residual}");
        assert!((&x - x.transpose()).norm() < 1e-12);
    }

    #[test]
    fn the_pulse_bound_and_its_inverse_agree() {
        let t = 0.04;
        for j in [0.001, 0.02, 0.04, 0.05, 0.12, 0.4, 1.3] {
            let k = pulse_energy_bound(j, t);
            assert!(
                (jitter_for_bound(k, t) - j).abs() < 1e-12 * j.max(1.0),
                "J {j}"
            );
        }
        // N T: N^2 T; below a frame: J itself
        assert!((pulse_energy_bound(3.0 * t, t) - 9.0 * t).abs() < 1e-15);
        assert_eq!(pulse_energy_bound(0.01, t), 0.01);
    }

    #[test]
    fn the_aliased_spectrum_matches_the_alias_sum() {
        // Phi(theta) in closed form against (1/T) sum_k |G(i (theta + 2 pi k) / T)|^2
        // summed directly (2 x 10^5 terms plus the 1/w^2 tail).
        let m = LoopModel::paper_reference();
        let t = 0.04;
        let lp = SampledLoop::new(&m, t, 0.1).unwrap();
        let cb: f64 = (0..lp.ss.order())
            .map(|i| lp.ss.c[i] * lp.ss.b[(i, 0)])
            .sum();
        for theta in [0.01, 0.7, 2.0, 3.1] {
            let closed = lp.aliased_spectrum(&lp.responses(Complex::from_polar(1.0, theta)));
            let kmax = 100_000i64;
            let mut sum = 0.0;
            for k in -kmax..=kmax {
                let w = (theta + 2.0 * PI * k as f64) / t;
                sum += lp.ss.freq(0, w).unwrap().norm_sqr();
            }
            // tail: |G|^2 ~ (CB / w)^2 beyond |k| = kmax, both sides
            let tail = 2.0 * (cb * t / (2.0 * PI)).powi(2) / (kmax as f64 + 0.5);
            let direct = (sum + tail) / t;
            assert!(
                (closed - direct).abs() < 1e-8 * direct,
                "theta {theta}: {closed} vs {direct}"
            );
        }
    }

    /// The supremum and its frequency are those of a 25 x finer scan of the gain, refined the
    /// same way: on a loop whose 10 frames of delay make the gain ripple in `theta`.
    #[test]
    fn the_margin_is_set_at_the_highest_ripple_of_a_finer_scan() {
        let (m, t, tau0) = (LoopModel::paper_reference(), 0.04, 0.41);
        let got = sampled_jitter_margin(&m, t, tau0).unwrap().unwrap();
        let lp = SampledLoop::new(&m, t, tau0).unwrap();
        assert_eq!(lp.frames, 10);
        let f = |theta: f64| lp.gain(theta);
        let n = 100_000;
        let step = PI / n as f64;
        let best = (1..=n)
            .map(|i| i as f64 * step)
            .max_by(|a, b| f(*a).total_cmp(&f(*b)))
            .unwrap();
        let (theta, sup) = golden_max(&f, best - step, (best + step).min(PI));
        // Off the grid's highest point: the refinement is what reaches the supremum.
        assert!(sup - f(best) > 1e-9 * sup, "{sup} {}", f(best));
        assert!(
            (got.w_rad_s * t - theta).abs() < 1e-6,
            "{got:?} theta {theta}"
        );
        let bound = pulse_energy_bound(got.j_s, t);
        assert!(
            (bound * sup - 1.0).abs() < 1e-10,
            "{got:?}: K(J) sup = {}",
            bound * sup
        );
    }

    /// The grid has 64 points per ripple of the delay's frames (plus two), at least 4,000: at
    /// most [`MAX_SAMPLED_JITTER_GRID`], which 6,248 frames reach exactly and 6,249 pass.
    #[test]
    fn the_grid_follows_the_frames_of_delay_up_to_its_bound() {
        // A slow loop (kp 0.1) stays stable over seconds of delay; frames of 1 ms.
        let (m, t) = (LoopModel::paper_reference().with_kp(0.1), 0.001);
        let frames = |tau0: f64| SampledLoop::new(&m, t, tau0).unwrap().frames;
        let refused = |tau0: f64| match sampled_jitter_margin(&m, t, tau0) {
            Err(AnalysisError::InvalidInput(Refusal::SampledJitterGrid {
                frames, most, ..
            })) => {
                assert_eq!(most, MAX_SAMPLED_JITTER_GRID);
                Some(frames)
            }
            Ok(Some(_)) => None,
            other => panic!("{tau0}: {other:?}"),
        };
        assert_eq!((frames(6.2495), refused(6.2495)), (6249, Some(6249)));
        assert_eq!((frames(6.2485), refused(6.2485)), (6248, None));
        assert_eq!((frames(3.2005), refused(3.2005)), (3200, None));
    }

    #[test]
    fn an_unstable_nominal_loop_has_no_margin() {
        let m = LoopModel::paper_reference();
        assert_eq!(sampled_jitter_margin(&m, 0.04, 1.5).unwrap(), None);
    }
}
