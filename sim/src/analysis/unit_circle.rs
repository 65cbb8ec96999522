//! Stability of the pipelined sampled loop with `m` whole frames of delay, in time that does
//! not grow with `m`.
//!
//! At one fractional delay `delta` the loop without its whole frames is
//! `K(z) = C_d(z) P(z)` (law `C_d(z) = g + cc bc / (z - 1)`, held plant
//! `P(z) = C (zI - Phi)^{-1} (G0 + G1 / z)`, [`super::sampled`]); `m` frames more multiply it
//! by `z^{-m}`. With `K = N / D` the closed loop's characteristic polynomial is
//! `p(z) = D(z) z^m + N(z)` of degree `deg D + m`: the lifted matrix' characteristic
//! polynomial, whose Schur decomposition costs `O(m^3)`.
//!
//! Here its roots inside a circle of radius `rho` are counted by the argument principle on
//! the upper half circle, `arg p = arg D + m theta + arg(1 + L)`, `L = K z^{-m}`:
//! * `arg D` changes by a closed form per root of `D`;
//! * `1 + L` can turn around 0 only where `|K| > 1` (elsewhere its real part is positive),
//!   and it crosses the negative real axis where `arg L = arg K - m theta` passes an odd
//!   multiple of `pi`, so over an interval with `|K| > 1` the crossings are the change of
//!   `floor((arg L - pi) / 2 pi)` between its ends, with `arg K` exact and continuous as
//!   the sum of its factors' phases.
//!
//! The crossover frequencies (`|K| = 1`) do not depend on `m` on the unit circle, so one
//! fractional delay is set up once (a few thousand factor evaluations) and then answers for
//! any `m` in a handful of operations; [`Circle::first_unstable_frames`] jumps from one
//! change of the count to the next. Roots of `N` and `D` are kept as offsets from `z = 1`
//! (`w = z - 1`, `D`'s from `expm1(lambda T)`), so a fast frame rate, whose roots crowd
//! around `z = 1`, keeps its precision.

use super::error::{AnalysisError, Breakdown, Result};
use super::law_gains::LawGains;
use super::poly::Poly;
use super::ss::{switched_hold, zoh, StateSpace};
use nalgebra::{Complex, DMatrix};
use std::f64::consts::{PI, TAU};

type C64 = Complex<f64>;

/// `K(z)` at one fractional delay: `gain * prod(z - zeros) / prod(z - poles)`, roots as
/// offsets `w = z - 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLoop {
    gain: f64,
    zeros: Vec<C64>,
    poles: Vec<C64>,
}

impl FrameLoop {
    /// The loop of `ss` under the sampled law `law` at frame period `t` with the measurement
    /// arriving `delta` (`0 <= delta < t`) after each capture.
    pub fn new(ss: &StateSpace, law: &LawGains, t: f64, delta: f64) -> Result<Self> {
        let n = ss.order();
        let (_, g0, g1) = switched_hold(&ss.a, &ss.b, t, delta)?;
        // Phi - I = A int_0^T e^{As} ds, without the cancellation of e^{AT} - I
        let (_, gamma) = zoh(&ss.a, &DMatrix::identity(n, n), t)?;
        let m = &ss.a * gamma;
        let b0 = &g0 + &g1;
        // adj(wI - M) = sum_k w^{n-1-k} S_k (Faddeev-LeVerrier), so
        // C adj(wI - M) (b0 + b1 w) has w^{n-1-k} C S_k b0 + w^{n-k} C S_k b1
        let mut num = vec![0.0; n + 1];
        let mut s = DMatrix::<f64>::identity(n, n);
        for k in 0..n {
            let cs = &ss.c * &s;
            num[n - 1 - k] += (&cs * &b0)[(0, 0)];
            num[n - k] += (&cs * &g0)[(0, 0)];
            let ms = &m * &s;
            let a_k = -ms.trace() / (k + 1) as f64;
            s = ms + DMatrix::identity(n, n) * a_k;
        }
        let mut numerator = Poly::new(num)?;
        let mut poles: Vec<C64> = vec![C64::new(-1.0, 0.0)]; // z = 0, from G1 / z
        for l in ss.a.complex_eigenvalues().iter() {
            poles.push(expm1(*l * t));
        }
        if law.nc == 1 {
            numerator = numerator.mul(&Poly::new(vec![law.cc * law.bc, law.g])?);
            poles.push(C64::new(0.0, 0.0));
        } else {
            numerator = numerator.scale(law.g);
        }
        let (gain, zeros) = match numerator.degree() {
            None => (0.0, Vec::new()),
            Some(_) => (numerator.leading(), numerator.roots()?),
        };
        if !gain.is_finite() || poles.iter().chain(&zeros).any(|w| !w.norm().is_finite()) {
            return Err(AnalysisError::Numerical(Breakdown::SampledRootsNotFinite));
        }
        Ok(Self { gain, zeros, poles })
    }

    /// Degree of `D`: the characteristic polynomial has `deg D + m` roots.
    pub fn poles_len(&self) -> usize {
        self.poles.len()
    }
}

/// `e^z - 1` without cancellation for small `z`.
fn expm1(z: C64) -> C64 {
    let (s, c) = z.im.sin_cos();
    let half = (0.5 * z.im).sin();
    C64::new(z.re.exp_m1() * c - 2.0 * half * half, z.re.exp() * s)
}

/// `e^{j theta} - 1` without cancellation.
fn unit_minus_one(theta: f64) -> C64 {
    let h = (0.5 * theta).sin();
    C64::new(-2.0 * h * h, theta.sin())
}

/// Where a root lies against the circle.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    Inside,
    Outside,
    /// Exactly at `z = 1` (the PI law's integrator on the unit circle).
    AtOne,
    /// Elsewhere on the circle.
    On,
}

#[derive(Debug, Clone, Copy)]
struct CRoot {
    w: C64,
    side: Side,
}

impl CRoot {
    fn new(w: C64) -> Self {
        // |1 + w|^2 - 1 = 2 Re w + |w|^2
        let gap = 2.0 * w.re + w.norm_sqr();
        let side = if w == C64::new(0.0, 0.0) {
            Side::AtOne
        } else if gap < 0.0 {
            Side::Inside
        } else if gap > 0.0 {
            Side::Outside
        } else {
            Side::On
        };
        Self { w, side }
    }

    /// `e^{j theta} - (1 + w)`.
    fn offset_to(&self, theta: f64) -> C64 {
        unit_minus_one(theta) - self.w
    }

    fn ln_distance(&self, theta: f64) -> f64 {
        self.offset_to(theta).norm().ln()
    }

    /// `arg(e^{j theta} - q)`, continuous in `theta` on `(0, pi]` (`theta = 0` is the limit
    /// from above for a root at `z = 1`).
    fn phase(&self, theta: f64) -> f64 {
        let v = self.offset_to(theta);
        match self.side {
            Side::AtOne => 0.5 * (theta + PI),
            Side::Inside | Side::On => theta + (v * C64::from_polar(1.0, -theta)).arg(),
            Side::Outside => {
                let q = C64::new(1.0, 0.0) + self.w;
                (-q).arg() + (-v / q).arg()
            }
        }
    }

    /// `d/dtheta arg(e^{j theta} - q) = Re(e^{j theta} / (e^{j theta} - q))`.
    fn phase_slope(&self, theta: f64) -> f64 {
        (C64::from_polar(1.0, theta) / self.offset_to(theta)).re
    }
}

/// An end of an interval on which `|K| > 1`.
#[derive(Debug, Clone, Copy)]
enum Edge {
    /// `theta = 0` (from above).
    Zero,
    /// A crossover `|K(e^{j theta})| = 1` with `arg K` there.
    Cross { theta: f64, phase: f64 },
    /// `theta = pi` (from below).
    Pi,
}

/// `K` on the circle of radius `rho`, set up for counting with any `m` (on the unit circle)
/// or the `m` it was built for (elsewhere).
#[derive(Debug, Clone)]
pub struct Circle {
    ln_gain: f64,
    gain_negative: bool,
    zeros: Vec<CRoot>,
    poles: Vec<CRoot>,
    intervals: Vec<(Edge, Edge)>,
    /// Change of `arg D` over `(0, pi]`.
    d_phase_change: f64,
    /// `arg K` at `0+` and at `pi`, and their slopes.
    phase0: f64,
    phase_pi: f64,
    slope0: f64,
    slope_pi: f64,
    /// `K(1)` (infinite with a pole at 1) and `K(-1)`, both real.
    k_one: f64,
    k_minus_one: f64,
    pole_at_one: bool,
}

/// The circle's grid of `theta` for the crossover search: uniform, geometric towards 0, and
/// geometric around each root's angle at the scale of its distance from the circle.
fn theta_grid(roots: &[CRoot]) -> Vec<f64> {
    let mut g: Vec<f64> = (0..=256).map(|i| PI * i as f64 / 256.0).collect();
    g.extend((1..=220).map(|k| PI * (-(k as f64) / 4.0).exp2()));
    for r in roots {
        let q = C64::new(1.0, 0.0) + r.w;
        let angle = q.im.atan2(q.re).abs();
        let gap = ((2.0 * r.w.re + r.w.norm_sqr()) / (1.0 + q.norm())).abs();
        if gap == 0.0 {
            continue;
        }
        let mut s = gap / 16.0;
        while s < 2.0 * PI {
            for x in [angle - s, angle + s] {
                if (0.0..=PI).contains(&x) {
                    g.push(x);
                }
            }
            s *= std::f64::consts::SQRT_2;
        }
        if angle <= PI {
            g.push(angle);
        }
    }
    g.sort_by(f64::total_cmp);
    g.dedup();
    g
}

impl Circle {
    /// `K` of `fl` on the circle `|z| = 1 + eta`, with `m` frames (`m` matters only off the
    /// unit circle, through the gain `rho^{-m}`).
    pub fn new(fl: &FrameLoop, eta: f64, m: u64) -> Result<Self> {
        let rho = 1.0 + eta;
        let scale = |w: &C64| CRoot::new((*w - eta) / rho);
        let zeros: Vec<CRoot> = fl.zeros.iter().map(scale).collect();
        let poles: Vec<CRoot> = fl.poles.iter().map(scale).collect();
        if poles.iter().any(|p| p.side == Side::On) {
            return Err(AnalysisError::Numerical(Breakdown::PoleOnCircle));
        }
        let excess = zeros.len() as f64 - poles.len() as f64 - m as f64;
        let ln_gain = if fl.gain == 0.0 {
            f64::NEG_INFINITY
        } else {
            fl.gain.abs().ln() + excess * eta.ln_1p()
        };
        let mut c = Self {
            ln_gain,
            gain_negative: fl.gain < 0.0,
            zeros,
            poles,
            intervals: Vec::new(),
            d_phase_change: 0.0,
            phase0: 0.0,
            phase_pi: 0.0,
            slope0: 0.0,
            slope_pi: 0.0,
            k_one: 0.0,
            k_minus_one: 0.0,
            pole_at_one: false,
        };
        c.pole_at_one = c.poles.iter().any(|p| p.side == Side::AtOne);
        c.d_phase_change = c.poles.iter().map(|p| p.phase(PI) - p.phase(0.0)).sum();
        c.phase0 = c.phase(0.0);
        c.phase_pi = c.phase(PI);
        c.slope0 = c.slope(0.0);
        c.slope_pi = c.slope(PI);
        c.k_one = c.real_value(0.0);
        c.k_minus_one = c.real_value(PI);
        c.intervals = c.above_one_intervals()?;
        Ok(c)
    }

    /// `ln |K(e^{j theta})|`.
    fn ln_mag(&self, theta: f64) -> f64 {
        let z: f64 = self.zeros.iter().map(|r| r.ln_distance(theta)).sum();
        let p: f64 = self.poles.iter().map(|r| r.ln_distance(theta)).sum();
        self.ln_gain + z - p
    }

    /// `arg K(e^{j theta})`, continuous on `(0, pi]`.
    fn phase(&self, theta: f64) -> f64 {
        let z: f64 = self.zeros.iter().map(|r| r.phase(theta)).sum();
        let p: f64 = self.poles.iter().map(|r| r.phase(theta)).sum();
        (if self.gain_negative { PI } else { 0.0 }) + z - p
    }

    fn slope(&self, theta: f64) -> f64 {
        let z: f64 = self.zeros.iter().map(|r| r.phase_slope(theta)).sum();
        let p: f64 = self
            .poles
            .iter()
            .filter(|r| theta > 0.0 || r.side != Side::AtOne)
            .map(|r| r.phase_slope(theta))
            .sum();
        z - p
    }

    /// `K` at `z = 1` (`theta = 0`) or `z = -1` (`theta = pi`), real; infinite at a pole.
    fn real_value(&self, theta: f64) -> f64 {
        let mag = self.ln_mag(theta).exp();
        let sign = if (self.phase(theta) / PI).round().rem_euclid(2.0) == 0.0 {
            1.0
        } else {
            -1.0
        };
        sign * mag
    }

    /// The intervals of `[0, pi]` on which `|K| > 1`, their inner ends refined to the last
    /// bit by bisection of `ln |K|`.
    fn above_one_intervals(&self) -> Result<Vec<(Edge, Edge)>> {
        let roots: Vec<CRoot> = self.zeros.iter().chain(&self.poles).copied().collect();
        let grid = theta_grid(&roots);
        let values: Vec<f64> = grid.iter().map(|&th| self.ln_mag(th)).collect();
        if values.iter().any(|v| v.is_nan()) {
            return Err(AnalysisError::Numerical(Breakdown::SampledGainNan));
        }
        let mut out = Vec::new();
        let mut open = (values[0] > 0.0).then_some(Edge::Zero);
        for i in 1..grid.len() {
            let (a, b) = (values[i - 1] > 0.0, values[i] > 0.0);
            if a == b {
                continue;
            }
            let theta = self.crossover(grid[i - 1], grid[i]);
            let edge = Edge::Cross {
                theta,
                phase: self.phase(theta),
            };
            match open.take() {
                Some(start) => out.push((start, edge)),
                None => open = Some(edge),
            }
        }
        if let Some(start) = open {
            out.push((start, Edge::Pi));
        }
        Ok(out)
    }

    /// Bisection of `ln |K| = 0` between grid points of different sign.
    fn crossover(&self, mut a: f64, mut b: f64) -> f64 {
        let above_at_a = self.ln_mag(a) > 0.0;
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b {
                break;
            }
            if (self.ln_mag(mid) > 0.0) == above_at_a {
                a = mid;
            } else {
                b = mid;
            }
        }
        0.5 * (a + b)
    }

    /// `floor((arg L - pi) / 2 pi)` and `Arg(1 + L)` approaching an end `theta in {0, pi}`
    /// from inside, where `L = K e^{-j m theta}` is real; `None` on a root of `p` there.
    fn real_end(&self, l: f64, phase: f64, slope: f64, from_above: bool) -> Option<(f64, f64)> {
        let x = (phase - PI) / TAU;
        if 1.0 + l > 0.0 {
            return Some((x.floor(), 0.0));
        }
        if 1.0 + l == 0.0 || slope == 0.0 {
            return None;
        }
        // on the negative real axis: near the end, arg L lies above or below the odd
        // multiple of pi it reaches there, as its slope says
        let j = x.round();
        let above = (slope > 0.0) == from_above;
        Some(if above { (j, -PI) } else { (j - 1.0, PI) })
    }

    /// Roots of `p(z) = D(z) z^m + N(z)` inside the circle; `None` if one lies on it (to
    /// rounding).
    pub fn roots_inside(&self, m: u64) -> Option<u64> {
        let mf = m as f64;
        let (f0, arg0) = if self.pole_at_one {
            let x = (self.phase0 - PI) / TAU;
            (x.floor(), (C64::from_polar(1.0, self.phase0)).arg())
        } else {
            self.real_end(self.k_one, self.phase0, self.slope0 - mf, true)?
        };
        let l_pi = if m.is_multiple_of(2) {
            self.k_minus_one
        } else {
            -self.k_minus_one
        };
        let (f_pi, arg_pi) =
            self.real_end(l_pi, self.phase_pi - mf * PI, self.slope_pi - mf, false)?;
        let floor_at = |e: &Edge| match *e {
            Edge::Zero => f0,
            Edge::Pi => f_pi,
            Edge::Cross { theta, phase } => ((phase - mf * theta - PI) / TAU).floor(),
        };
        let crossings: f64 = self
            .intervals
            .iter()
            .map(|(a, b)| floor_at(b) - floor_at(a))
            .sum();
        let change = self.d_phase_change + mf * PI + (arg_pi - arg0) + TAU * crossings;
        let w = change / PI;
        let r = w.round();
        ((w - r).abs() < 0.25 && r >= 0.0).then_some(r as u64)
    }

    /// Every root of `p` strictly inside.
    pub fn all_inside(&self, m: u64) -> bool {
        self.roots_inside(m) == Some(self.poles.len() as u64 + m)
    }

    /// The next `m' > m` at which the count can change (one early, so none is skipped).
    fn next_change(&self, m: u64) -> u64 {
        let mf = m as f64;
        let mut next = f64::INFINITY;
        let mut consider = |theta: f64, phase: f64| {
            if theta > 0.0 {
                let f = ((phase - mf * theta - PI) / TAU).floor();
                next = next.min(((phase - PI - TAU * f) / theta).floor() + 1.0);
            }
        };
        for (a, b) in &self.intervals {
            for e in [a, b] {
                match *e {
                    Edge::Cross { theta, phase } => consider(theta, phase),
                    Edge::Pi => consider(PI, self.phase_pi),
                    Edge::Zero => {}
                }
            }
        }
        if self.k_minus_one.abs() >= 1.0 {
            next = next.min(mf + 1.0);
        }
        // the side rules at 0 and pi change where the slope of arg L changes sign
        for s in [self.slope0, self.slope_pi] {
            if s > mf {
                next = next.min(s.floor() + 1.0);
            }
        }
        let next = (next - 1.0).max(mf + 1.0);
        if next >= u64::MAX as f64 {
            u64::MAX
        } else {
            next as u64
        }
    }

    /// The smallest `m` in `from..=to` with a root on or outside the unit circle, or `None`;
    /// at most `budget` counts (an error past it: the count changes too often to follow).
    pub fn first_unstable_frames(&self, from: u64, to: u64, budget: u64) -> Result<Option<u64>> {
        let mut m = from;
        for _ in 0..budget {
            if m > to {
                return Ok(None);
            }
            if !self.all_inside(m) {
                return Ok(Some(m));
            }
            m = self.next_change(m);
        }
        Err(AnalysisError::Numerical(Breakdown::StabilityChanges {
            budget,
            frames: to,
        }))
    }
}

/// Spectral radius of the closed loop with `m` frames: the smallest `rho` whose circle holds
/// every root of `p`, by bisection of the count on `ln rho` (to 1e-13 relative).
pub fn spectral_radius(fl: &FrameLoop, m: u64) -> Result<f64> {
    let all = fl.poles_len() as u64 + m;
    let holds = |ln_rho: f64| -> Result<bool> {
        let c = Circle::new(fl, ln_rho.exp_m1(), m)?;
        Ok(c.roots_inside(m) == Some(all))
    };
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    while !holds(hi)? {
        hi *= 2.0;
        if hi > 1e3 {
            return Err(AnalysisError::Numerical(Breakdown::RadiusOverflow));
        }
    }
    while holds(lo)? {
        lo *= 2.0;
        if lo < -700.0 {
            return Ok(0.0);
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hi - lo <= 1e-13 || mid <= lo || mid >= hi {
            break;
        }
        // a root on the circle tested counts as outside it
        if holds(mid).unwrap_or(false) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi.exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::model::LoopModel;
    use crate::analysis::sampled::{law_gains, sampled_closed_loop_matrix, split_delay};
    use crate::model::{InnerLoop, LinearLaw};
    use crate::scenario::Drive;
    use rand::{Rng, SeedableRng};

    fn frame_loop(model: &LoopModel, t: f64, delta: f64) -> FrameLoop {
        let ss = model.inner.state_space().unwrap();
        FrameLoop::new(&ss, &law_gains(model, t).unwrap(), t, delta).unwrap()
    }

    fn random_model(rng: &mut impl Rng) -> LoopModel {
        let inner = InnerLoop {
            kc: rng.random_range(0.05..5.0),
            tc_s: rng.random_range(0.05..3.0),
            drive: Drive::Pt1 {
                km: rng.random_range(0.1..3.0),
                tm_s: rng.random_range(0.05..3.0),
            },
        };
        let kp = rng.random_range(0.1..4.0);
        let outer = match rng.random_range(0..3) {
            0 => LinearLaw::Paper { kp },
            1 => LinearLaw::LookAt { kp: kp + 1.0 },
            _ => LinearLaw::Pi {
                kp,
                ki_per_s: rng.random_range(0.0..2.0),
            },
        };
        LoopModel::new(inner, outer, 1.0).unwrap()
    }

    /// The count agrees with the Schur decomposition of the lifted matrix, the reference it
    /// replaces, wherever the radius is not within 1e-6 of 1 (a verdict there is rounding).
    #[test]
    fn the_count_agrees_with_the_lifted_eigenvalues() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut checked, mut unstable) = (0, 0);
        for _ in 0..300 {
            let model = random_model(&mut rng);
            let t = [0.04, 0.1, 0.01, 1.0 / 30.0][rng.random_range(0..4)];
            let tau = rng.random_range(0.0..40.0) * t;
            let (m, delta) = split_delay(tau, t);
            let f = sampled_closed_loop_matrix(&model, t, tau).unwrap();
            let rho = crate::analysis::ss::spectral_radius(&f).unwrap();
            let fl = frame_loop(&model, t, delta);
            let c = Circle::new(&fl, 0.0, m as u64).unwrap();
            if (rho - 1.0).abs() > 1e-6 {
                assert_eq!(
                    c.all_inside(m as u64),
                    rho < 1.0,
                    "{model:?} t {t} tau {tau} rho {rho}"
                );
                checked += 1;
                unstable += usize::from(rho >= 1.0);
            }
            let r = spectral_radius(&fl, m as u64).unwrap();
            assert!(
                (r - rho).abs() < 1e-7 * rho.max(1.0),
                "{model:?} t {t} tau {tau}: {r} vs {rho}"
            );
        }
        assert!(
            checked > 250 && unstable > 30 && checked - unstable > 30,
            "{checked} {unstable}"
        );
    }

    /// The margin's scan by the count against the scan it replaced (a Schur decomposition of
    /// the lifted matrix at every `T / 20`, then bisection), on random loops whose limit lies
    /// within the lifted matrix' 64 states.
    #[test]
    fn the_delay_margin_is_the_lifted_scans() {
        use crate::analysis::sampled::{bisect_delay, sampled_delay_margin};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut compared = 0;
        while compared < 20 {
            let model = random_model(&mut rng);
            let t = [0.04, 0.1, 1.0 / 30.0][rng.random_range(0..3)];
            let lifted_unstable = |tau: f64| -> crate::analysis::Result<bool> {
                let f = sampled_closed_loop_matrix(&model, t, tau)?;
                Ok(crate::analysis::ss::spectral_radius(&f)? >= 1.0)
            };
            let Ok(Some(new)) = sampled_delay_margin(&model, t) else {
                continue;
            };
            if new == 0.0 || new > 50.0 * t {
                continue;
            }
            let step = t / 20.0;
            let mut k = 1;
            while !lifted_unstable(k as f64 * step).unwrap() {
                k += 1;
            }
            let old =
                bisect_delay((k - 1) as f64 * step, k as f64 * step, &lifted_unstable).unwrap();
            assert!((new - old).abs() < 1e-6, "{model:?} t {t}: {new} vs {old}");
            compared += 1;
        }
    }

    /// A DC motor drive (four states, a fast electrical pole) and a high frame rate.
    #[test]
    fn a_dc_motor_at_a_high_frame_rate_agrees_too() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/evi_d70_dc_motor.toml"
        );
        let sc = crate::scenario::Scenario::load(std::path::Path::new(path), &[]).unwrap();
        let model = sc.loop_model(crate::scenario::AxisName::Pan).unwrap();
        for (t, tau) in [(0.04, 0.3), (0.001, 0.0305), (0.002, 0.1), (0.01, 0.5)] {
            let (m, delta) = split_delay(tau, t);
            let f = sampled_closed_loop_matrix(&model, t, tau).unwrap();
            let rho = crate::analysis::ss::spectral_radius(&f).unwrap();
            let fl = frame_loop(&model, t, delta);
            let r = spectral_radius(&fl, m as u64).unwrap();
            assert!((r - rho).abs() < 1e-7, "t {t} tau {tau}: {r} vs {rho}");
        }
    }
}
