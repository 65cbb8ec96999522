//! Closed-loop step responses with the exact dead time, and python-control-compatible step
//! metrics that also work on logged, irregularly sampled time series.
//!
//! Method: the delay-free part (outer controller state + inner loop) is discretised exactly
//! at step `h`, chosen so that `tau` is a whole number `m` of steps. Its inputs are the
//! delayed reference `r(t - tau)` and the delayed output `y(t - tau)`, which is known from
//! the buffer `m` steps back; over each step the delayed output is taken linear between its
//! samples (first-order hold). The only approximation is that interpolation: `y` is smooth
//! between grid points (its kinks fall on multiples of `tau`, which are grid points), so the
//! error is `O(h^2)`: against an independent DDE solution (scipy, fixtures) the paper loop
//! is off by at most 5e-8 / 7e-8 / 1.6e-7 at `h = 1 ms` for tau = 0.1 / 0.3 / 0.6 s, and by
//! four times that at `h = 2 ms`.

use super::error::{check_delay, finite, AnalysisError, Breakdown, Refusal, Result};
use super::model::LoopModel;
use super::ss::{foh, zoh};
use crate::model::LinearLaw;
use nalgebra::{DMatrix, DVector};

/// Default integration step, s.
pub const DEFAULT_STEP_H: f64 = 1e-3;

/// Response to a unit step of the reference at `t = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    /// Delay, s.
    pub tau: f64,
    /// Sample times, s (uniform, `k h`).
    pub t: Vec<f64>,
    /// Axis position.
    pub y: Vec<f64>,
    /// Closed-loop DC gain (the value the response settles to when stable).
    pub final_value: f64,
}

/// Augmented delay-free system with inputs `[r_d, y_d]` (delayed reference and output).
fn augmented(model: &LoopModel) -> Result<(DMatrix<f64>, DMatrix<f64>, DVector<f64>)> {
    let ss = model.inner.state_space()?;
    let n = ss.order();
    let s = model.error_scale;
    // u = kr r_d - kf y_d + ki xi ;  xi' = s (r_d - y_d)
    let (kr, kf, ki) = match model.outer {
        LinearLaw::Smith { .. } => return Err(AnalysisError::InvalidInput(Refusal::SmithStep)),
        LinearLaw::Paper { kp } => (kp * s, kp * s, None),
        LinearLaw::LookAt { kp } => (kp * s, kp * s - 1.0, None),
        LinearLaw::Pi { kp, ki_per_s } => (kp * s, kp * s, Some(ki_per_s)),
    };
    let na = n + usize::from(ki.is_some());
    let mut a = DMatrix::zeros(na, na);
    let mut b = DMatrix::zeros(na, 2);
    a.view_mut((0, 0), (n, n)).copy_from(&ss.a);
    for i in 0..n {
        b[(i, 0)] = ss.b[(i, 0)] * kr;
        b[(i, 1)] = -ss.b[(i, 0)] * kf;
    }
    if let Some(ki) = ki {
        for i in 0..n {
            a[(i, n)] = ss.b[(i, 0)] * ki;
        }
        b[(n, 0)] = s;
        b[(n, 1)] = -s;
    }
    let mut c = DVector::zeros(na);
    for i in 0..n {
        c[i] = ss.c[i];
    }
    Ok((a, b, c))
}

/// Most integration steps of one step response (the horizon over the step, or over the
/// delay when the delay is shorter than the step).
pub const MAX_STEP_RESPONSE_STEPS: f64 = 5e7;

/// Unit-step response up to `t_end` with nominal step `h` (reduced so that `tau / h` is an
/// integer).
pub fn step_response(model: &LoopModel, tau: f64, t_end: f64, h: f64) -> Result<StepResponse> {
    check_delay(tau)?;
    finite("step end time", t_end)?;
    finite("step size", h)?;
    if t_end <= 0.0 || h <= 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::StepHorizon {
            t_end_s: t_end,
            h_s: h,
        }));
    }
    let nsteps = (t_end / h).ceil();
    if nsteps > MAX_STEP_RESPONSE_STEPS {
        return Err(AnalysisError::InvalidInput(Refusal::StepCount {
            steps: nsteps,
        }));
    }
    let final_value = model.closed_loop_dc_gain()?;
    let (a, b, c) = augmented(model)?;
    let na = a.nrows();
    let mut x = DVector::<f64>::zeros(na);
    let mut t = Vec::new();
    let mut y = Vec::new();
    if tau == 0.0 {
        // algebraic loop closed exactly: y_d = y = c x; step input is piecewise constant
        let mut acl = a.clone();
        for i in 0..na {
            for j in 0..na {
                acl[(i, j)] += b[(i, 1)] * c[j];
            }
        }
        let br = b.columns(0, 1).into_owned();
        let (phi, gam) = zoh(&acl, &br, h)?;
        let n = nsteps as usize;
        for k in 0..=n {
            t.push(k as f64 * h);
            y.push(c.dot(&x));
            x = &phi * &x + gam.column(0);
        }
    } else if tau < h {
        (t, y) = short_delay_step(&a, &b, &c, tau, t_end, h)?;
    } else {
        let m = (tau / h).ceil().max(1.0);
        let h = tau / m;
        let n = (t_end / h).ceil();
        if n > MAX_STEP_RESPONSE_STEPS {
            return Err(AnalysisError::InvalidInput(Refusal::MethodOfSteps {
                tau_s: tau,
                steps: n,
                t_end_s: t_end,
                most: MAX_STEP_RESPONSE_STEPS,
            }));
        }
        let m = m as usize;
        let n = n as usize;
        let (phi, g0, g1) = foh(&a, &b, h)?;
        for k in 0..=n {
            t.push(k as f64 * h);
            y.push(c.dot(&x));
            if k == n {
                break;
            }
            // inputs at the ends of [t_k, t_{k+1}]: delayed step is 1 from t_m on (right limit)
            let r0 = if k >= m { 1.0 } else { 0.0 };
            let yd0 = if k >= m { y[k - m] } else { 0.0 };
            let yd1 = if k + 1 >= m { y[k + 1 - m] } else { 0.0 };
            let v0 = DVector::from_column_slice(&[r0, yd0]);
            let dv = DVector::from_column_slice(&[0.0, yd1 - yd0]);
            x = &phi * &x + &g0 * v0 + &g1 * dv;
        }
    }
    if y.iter().any(|v| !v.is_finite()) {
        return Err(AnalysisError::Numerical(Breakdown::StepOverflow));
    }
    Ok(StepResponse {
        tau,
        t,
        y,
        final_value,
    })
}

/// Step response for a delay shorter than the step `h`: the loop rests until `tau`, then
/// steps of `h` from `tau` on, the delayed output `y(t - tau)` interpolated between the last
/// two samples and the new one, which makes each step one linear solve (implicit in
/// `y_{k+1}`; second order, as the first-order hold itself). The method of steps would need
/// steps no longer than the delay: `t_end / tau` of them.
fn short_delay_step(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DVector<f64>,
    tau: f64,
    t_end: f64,
    h: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let na = a.nrows();
    let (phi, g0, g1) = foh(a, b, h)?;
    let alpha = tau / h;
    // x+ = Phi x + G0 v0 + G1 (v1 - v0), v = [r_d, y_d], r_d = 1 from tau on;
    // y_d(t_{k+1}) = alpha y_k + (1 - alpha) c x+
    let g1y = g1.column(1).into_owned();
    let mut lhs = DMatrix::<f64>::identity(na, na);
    for i in 0..na {
        for j in 0..na {
            lhs[(i, j)] -= (1.0 - alpha) * g1y[i] * c[j];
        }
    }
    let solve = lhs
        .try_inverse()
        .ok_or(AnalysisError::Numerical(Breakdown::SingularStepMatrix))?;
    let step_phi = &solve * &phi;
    // the part of G1 (v1 - v0) known before a step: r_d stays 1, y_d gains alpha y_k
    let from_step = &solve * g0.column(0);
    let from_yd0 = &solve * (g0.column(1) - &g1y);
    let from_y = &solve * &g1y * alpha;
    let n = ((t_end - tau) / h).ceil().max(0.0) as usize;
    let mut x = DVector::<f64>::zeros(na);
    let (mut t, mut y) = (vec![0.0], vec![0.0]);
    let (mut y_prev, mut y_now) = (0.0, 0.0);
    for k in 0..=n {
        t.push(tau + k as f64 * h);
        y.push(y_now);
        if k == n {
            break;
        }
        let yd0 = alpha * y_prev + (1.0 - alpha) * y_now;
        x = &step_phi * &x + &from_step + &from_yd0 * yd0 + &from_y * y_now;
        y_prev = y_now;
        y_now = c.dot(&x);
    }
    Ok((t, y))
}

/// Step responses for several delays.
pub fn step_responses(
    model: &LoopModel,
    taus: &[f64],
    t_end: f64,
    h: f64,
) -> Result<Vec<StepResponse>> {
    taus.iter()
        .map(|&tau| step_response(model, tau, t_end, h))
        .collect()
}

/// Step metrics with python-control `step_info` semantics (control 0.10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Time from first reaching `rise.0 * final` to first reaching `rise.1 * final`.
    pub rise_time: f64,
    /// Time of the first sample after the last one outside the band; `None` if the last
    /// sample is still outside (python-control gives NaN).
    pub settling_time: Option<f64>,
    /// Minimum after the rise (capped at the final value).
    pub settling_min: f64,
    /// Maximum after the rise (at least the final value).
    pub settling_max: f64,
    /// Overshoot, percent of the final value.
    pub overshoot: f64,
    /// Undershoot (opposite sign excursion), percent of the final value.
    pub undershoot: f64,
    /// Largest |y|.
    pub peak: f64,
    /// Time of that peak (first occurrence).
    pub peak_time: f64,
    /// The final value used.
    pub steady_state_value: f64,
}

/// [`step_info`]'s input: equally long, finite, ascending samples and sensible limits.
fn check_step_input(t: &[f64], y: &[f64], settling_threshold: f64, rise: (f64, f64)) -> Result<()> {
    if t.len() != y.len() || t.is_empty() {
        return Err(AnalysisError::InvalidInput(Refusal::StepInfoLengths {
            t_len: t.len(),
            y_len: y.len(),
        }));
    }
    for (&ti, &yi) in t.iter().zip(y) {
        finite("time sample", ti)?;
        finite("output sample", yi)?;
    }
    if t.windows(2).any(|w| w[1] < w[0]) {
        return Err(AnalysisError::InvalidInput(Refusal::TimeNotAscending));
    }
    finite("settling threshold", settling_threshold)?;
    finite("rise limit", rise.0)?;
    finite("rise limit", rise.1)?;
    if settling_threshold <= 0.0 || !(0.0..=1.0).contains(&rise.0) || rise.1 < rise.0 {
        return Err(AnalysisError::InvalidInput(Refusal::StepInfoLimits {
            threshold: settling_threshold,
            rise,
        }));
    }
    Ok(())
}

/// Step metrics of a time series (any spacing, ascending `t`), python-control semantics:
/// `final_value` defaults to the last sample; `settling_threshold` is relative to the final
/// value (0.02 = 2 % band); `rise` the fractions of the final value (0.1, 0.9).
pub fn step_info(
    t: &[f64],
    y: &[f64],
    final_value: Option<f64>,
    settling_threshold: f64,
    rise: (f64, f64),
) -> Result<StepInfo> {
    check_step_input(t, y, settling_threshold, rise)?;
    let inf = match final_value {
        Some(v) => finite("final value", v)?,
        None => y[y.len() - 1],
    };
    if inf == 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::ZeroFinalValue));
    }
    let sgn = inf.signum();
    let first = |lim: f64| y.iter().position(|&v| sgn * (v - lim * inf) >= 0.0);
    let (Some(lo), Some(hi)) = (first(rise.0), first(rise.1)) else {
        return Err(AnalysisError::InvalidInput(Refusal::NeverRises {
            fraction: rise.1,
            final_value: inf,
        }));
    };
    let rise_time = t[hi] - t[lo];
    let settled = match y
        .iter()
        .rposition(|&v| (v / inf - 1.0).abs() >= settling_threshold)
    {
        None => 0,
        Some(i) => i + 1,
    };
    let settling_time = t.get(settled).copied();
    let tail = &y[hi..];
    let settling_min = tail.iter().copied().fold(f64::INFINITY, f64::min).min(inf);
    let settling_max = tail
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .max(inf);
    let y_os = y.iter().map(|&v| sgn * v).fold(f64::NEG_INFINITY, f64::max);
    let dy = y_os.abs() - inf.abs();
    let overshoot = if dy > 0.0 {
        (100.0 * dy / inf).abs()
    } else {
        0.0
    };
    // first index of the minimum of sgn * y, as numpy argmin
    let mut us_i = 0;
    for (i, &v) in y.iter().enumerate() {
        if sgn * v < sgn * y[us_i] {
            us_i = i;
        }
    }
    let undershoot = if sgn * y[us_i] < 0.0 {
        -100.0 * y[us_i] / inf
    } else {
        0.0
    };
    let mut pk = 0;
    for (i, &v) in y.iter().enumerate() {
        if v.abs() > y[pk].abs() {
            pk = i;
        }
    }
    Ok(StepInfo {
        rise_time,
        settling_time,
        settling_min,
        settling_max,
        overshoot,
        undershoot,
        peak: y[pk].abs(),
        peak_time: t[pk],
        steady_state_value: inf,
    })
}

impl StepResponse {
    /// [`step_info`] with the model's DC gain as final value, 2 % band, 10-90 % rise.
    pub fn info(&self) -> Result<StepInfo> {
        step_info(&self.t, &self.y, Some(self.final_value), 0.02, (0.1, 0.9))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_delay_matches_closed_form() {
        // paper law with kp on a loop whose exact closed form we know: look_at kp=1 gives
        // y = Gcl r, so the response is the inner loop's own step response.
        let mut m = LoopModel::paper_reference();
        m.outer = LinearLaw::LookAt { kp: 1.0 };
        let r = step_response(&m, 0.0, 5.0, 0.01).unwrap();
        assert!((r.final_value - 1.0).abs() < 1e-15);
        // Gcl = (0.5 s + 2.5)/(s^2 + 1.5 s + 2.5): y = 1 - e^{-0.75 t}(cos wt + 0.25/w sin wt)
        let w = 1.9375f64.sqrt();
        for (t, y) in r.t.iter().zip(&r.y) {
            let want = 1.0 - (-0.75 * t).exp() * ((w * t).cos() + 0.25 / w * (w * t).sin());
            assert!((y - want).abs() < 1e-12, "t={t}: {y} vs {want}");
        }
    }

    #[test]
    fn delayed_response_is_zero_before_the_delay_and_converges_in_h() {
        let m = LoopModel::paper_reference();
        let a = step_response(&m, 0.3, 10.0, 2e-3).unwrap();
        let b = step_response(&m, 0.3, 10.0, 1e-3).unwrap();
        for k in 0..150 {
            assert_eq!(a.y[k], 0.0);
        }
        let err = (0..a.t.len())
            .map(|k| (a.y[k] - b.y[2 * k]).abs())
            .fold(0.0, f64::max);
        // O(h^2): the 2 ms run is within 1e-6 of the 1 ms run
        assert!(err < 1e-6, "{err}");
        let info = b.info().unwrap();
        assert!((info.overshoot - 45.7).abs() < 0.05, "{info:?}");
    }

    /// A delay shorter than the step: the interpolated steps against the method of steps
    /// at the delay itself (5x finer), on the times both have.
    #[test]
    fn a_short_delay_steps_as_the_method_of_steps_does() {
        let m = LoopModel::paper_reference();
        let tau = 2e-4;
        let short = step_response(&m, tau, 10.0, 1e-3).unwrap();
        let fine = step_response(&m, tau, 10.0, tau).unwrap();
        assert_eq!((short.t[0], short.y[0], short.y[1]), (0.0, 0.0, 0.0));
        let err = (1..short.t.len())
            .filter(|k| 1 + 5 * (k - 1) < fine.t.len())
            .map(|k| {
                let j = 1 + 5 * (k - 1);
                assert!((short.t[k] - fine.t[j]).abs() < 1e-9, "{k}");
                (short.y[k] - fine.y[j]).abs()
            })
            .fold(0.0, f64::max);
        assert!(err < 1e-6, "{err}");
    }

    #[test]
    fn step_info_semantics() {
        let t: Vec<f64> = (0..6).map(|k| k as f64).collect();
        let y = [0.0, 0.5, 1.2, 0.95, 1.01, 1.0];
        let s = step_info(&t, &y, None, 0.02, (0.1, 0.9)).unwrap();
        assert_eq!(s.rise_time, 1.0);
        assert_eq!(s.settling_time, Some(4.0));
        assert!((s.overshoot - 20.0).abs() < 1e-12);
        assert_eq!(s.peak_time, 2.0);
        assert_eq!(s.settling_min, 0.95);
        assert_eq!(s.undershoot, 0.0);
        let s = step_info(&t, &y, Some(1.15), 0.02, (0.1, 0.9)).unwrap();
        assert_eq!(s.settling_time, None);
        assert!(step_info(&t, &y, Some(1.5), 0.02, (0.1, 0.9)).is_err());
        assert!(step_info(&t, &y, Some(0.0), 0.02, (0.1, 0.9)).is_err());
        assert!(step_info(&t[..3], &y, None, 0.02, (0.1, 0.9)).is_err());
        assert!(step_info(&t, &[f64::NAN; 6], None, 0.02, (0.1, 0.9)).is_err());
        // irregular spacing (a logged run): the metrics read the time stamps themselves
        let t = [0.0, 0.1, 0.15, 0.4, 0.41, 2.0];
        let s = step_info(&t, &y, Some(1.0), 0.02, (0.1, 0.9)).unwrap();
        assert!((s.rise_time - 0.05).abs() < 1e-15);
        assert_eq!(s.settling_time, Some(0.41));
        assert_eq!(s.peak_time, 0.15);
        assert!(step_info(&[0.0, 1.0, 0.5, 2.0, 3.0, 4.0], &y, None, 0.02, (0.1, 0.9)).is_err());
    }
}
