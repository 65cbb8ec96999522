//! Target-motion prediction with velocity feedforward (`[outer.predictor]`, Corke & Good
//! 1996), for the `look_at` and `pi` laws.
//!
//! Per axis the target's angle at capture is the head's angle at capture plus the measured
//! angular error (the head's own motion taken out), `z_k = y(t_k) + e_k`. A filter with a
//! constant-velocity model (an alpha-beta filter, or a Kalman filter with white acceleration
//! noise) estimates the target's angle `x_k` and rate `v_k` at the capture times `t_k`, which
//! are irregular (dropped and lost frames). The law then sees the filtered error at capture
//! `x_k - y(t_k)` instead of the raw one, and the setpoint gets the velocity feedforward
//!
//! * `look_at`: `u(t) = law(x_k - y(t_k)) + v_k (h + (t - t_a) + T_lead)`, where `t_a` is the
//!   arrival, `h` the prediction horizon (`horizon = "latency"`: the measurement's own
//!   dead-time `t_a - t_k`, so `h + (t - t_a)` is the time since capture; or a fixed time), and
//!   `T_lead` the velocity lag of the axis loop (`Gcl(s) ~ 1 - T_lead s`, from the axis model,
//!   or `lead_s`) plus half a physics step (the setpoint is held over each step): a
//!   constant-velocity target is followed with zero steady lag;
//! * `pi`: `u(t) = law(x_k - y(t_k)) + integral of v dt + v_k (h + T_lead)`: the law's integrator holds
//!   the position, the feedforward integrates the estimated rate (its own integral would
//!   otherwise have to ramp on a steady error).
//!
//! Between arrivals the feedforward is updated every physics step (`Law::tick`). While the
//! target is lost the estimate coasts at its last rate for at most `max(1 s, 4 x the last
//! interval between arrivals)` past the last arrival, then holds.
//!
//! In the linear analysis the measured target angle is `y + (r - y) = r` (when the pixel error
//! is converted at the current focal length), so the predictor and the feedforward act on the
//! reference only, outside the feedback loop: the closed loop's margins are those of the law
//! without predictor.

use super::law::{Arrival, Law, LawOutput};
use crate::model::{Horizon, PredictorKind, PredictorSpec};
use vision::camera::HeadPose;

/// One axis' constant-velocity estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    kind: PredictorKind,
    /// Angle, rate.
    x: [f64; 2],
    /// Covariance (Kalman only).
    p: [[f64; 2]; 2],
    t_last: f64,
    n: u32,
}

/// Prior standard deviation of the rate before the second measurement, rad/s (large: the
/// second measurement sets the rate, as a two-point start).
const RATE_PRIOR_SIGMA: f64 = 100.0;

impl Filter {
    pub fn new(kind: PredictorKind) -> Self {
        Self {
            kind,
            x: [0.0; 2],
            p: [[0.0; 2]; 2],
            t_last: 0.0,
            n: 0,
        }
    }

    /// Estimated angle and rate at the last measurement, `None` before the first.
    pub fn estimate(&self) -> Option<[f64; 2]> {
        (self.n > 0).then_some(self.x)
    }

    /// Takes in the target angle `z` seen at time `t` and returns the estimate (angle, rate)
    /// after it; a measurement not after the last one is ignored (the estimate stays).
    pub fn update(&mut self, t: f64, z: f64) -> [f64; 2] {
        if self.n > 0 && t <= self.t_last {
            return self.x;
        }
        match self.kind {
            PredictorKind::None => {
                self.x = [z, 0.0];
            }
            PredictorKind::AlphaBeta { alpha, beta } => {
                if self.n == 0 {
                    self.x = [z, 0.0];
                } else if self.n == 1 {
                    let h = t - self.t_last;
                    self.x = [z, (z - self.x[0]) / h];
                } else {
                    let h = t - self.t_last;
                    let pred = self.x[0] + self.x[1] * h;
                    let r = z - pred;
                    self.x = [pred + alpha * r, self.x[1] + beta * r / h];
                }
            }
            PredictorKind::Kalman {
                accel_sigma_rad_s2: q,
                meas_sigma_rad: rs,
            } => {
                let r = rs * rs;
                if self.n == 0 {
                    self.x = [z, 0.0];
                    self.p = [[r, 0.0], [0.0, RATE_PRIOR_SIGMA * RATE_PRIOR_SIGMA]];
                } else {
                    let h = t - self.t_last;
                    // predict: F = [[1, h], [0, 1]], Q = q^2 [[h^4/4, h^3/2], [h^3/2, h^2]]
                    let [x0, x1] = self.x;
                    let xp = [x0 + h * x1, x1];
                    let p = self.p;
                    let q2 = q * q;
                    let p00 =
                        p[0][0] + h * (p[1][0] + p[0][1]) + h * h * p[1][1] + q2 * h.powi(4) / 4.0;
                    let p01 = p[0][1] + h * p[1][1] + q2 * h.powi(3) / 2.0;
                    let p11 = p[1][1] + q2 * h * h;
                    // update with H = [1, 0]
                    let s = p00 + r;
                    let k = [p00 / s, p01 / s];
                    let res = z - xp[0];
                    self.x = [xp[0] + k[0] * res, xp[1] + k[1] * res];
                    self.p = [
                        [(1.0 - k[0]) * p00, (1.0 - k[0]) * p01],
                        [(1.0 - k[0]) * p01, p11 - k[1] * p01],
                    ];
                }
            }
        }
        self.t_last = t;
        self.n = self.n.saturating_add(1);
        self.x
    }
}

/// How the base law's output is combined with the feedforward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedforward {
    /// The law's output is an absolute angle that follows the head (`look_at`): add the
    /// predicted motion since capture.
    SinceCapture,
    /// The law's output holds the position through its integrator (`pi`): add the integral
    /// of the estimated rate.
    Integrated,
}

/// A law (`look_at`, `pi`) behind a predictor.
pub struct Predicted<L: Law> {
    base: L,
    spec: PredictorSpec,
    mode: Feedforward,
    filters: [Filter; 2],
    lead_s: [f64; 2],
    /// Arrival time, base output, estimated rate, horizon at the last arrival that had a target.
    last: Option<(f64, [f64; 2], [f64; 2], f64)>,
    /// Interval between the last two arrivals with a target, s.
    interval_s: f64,
    /// Integral of the estimated rate (`Integrated`), and the time it is taken at.
    integrated: [f64; 2],
    t_integrated: Option<f64>,
}

impl<L: Law> Predicted<L> {
    /// `lead_s`: the velocity lead per axis (the axis loops' velocity lag unless the spec
    /// gives one).
    pub fn new(base: L, spec: PredictorSpec, mode: Feedforward, lead_s: [f64; 2]) -> Self {
        Self {
            base,
            spec,
            mode,
            filters: [Filter::new(spec.kind), Filter::new(spec.kind)],
            lead_s: spec.lead_s.map_or(lead_s, |l| [l, l]),
            last: None,
            interval_s: 0.0,
            integrated: [0.0; 2],
            t_integrated: None,
        }
    }

    /// How long past the last arrival the estimate keeps coasting, s.
    fn coast_s(&self) -> f64 {
        (4.0 * self.interval_s).max(1.0)
    }

    fn output(&self, t: f64) -> Option<[f64; 2]> {
        let (t_a, out, v, h) = self.last?;
        let since = (t - t_a).clamp(0.0, self.coast_s());
        Some(std::array::from_fn(|i| match self.mode {
            Feedforward::SinceCapture => out[i] + v[i] * (h + since + self.lead_s[i]),
            Feedforward::Integrated => out[i] + self.integrated[i] + v[i] * (h + self.lead_s[i]),
        }))
    }

    fn integrate_to(&mut self, t: f64) {
        if let (Some(t0), Some((t_a, _, v, _))) = (self.t_integrated, self.last) {
            // the rate acts only while the estimate coasts
            let end = t.min(t_a + self.coast_s());
            if end > t0 {
                for (acc, v) in self.integrated.iter_mut().zip(v) {
                    *acc += v * (end - t0);
                }
            }
        }
        self.t_integrated = Some(t);
    }
}

impl<L: Law> Law for Predicted<L> {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let Some(e) = a.error_rad else {
            return Ok(self.base.update(a)?.or(self.output(a.t_s)));
        };
        self.integrate_to(a.t_s);
        let at = [a.pose_at_capture.pan, a.pose_at_capture.tilt];
        let est: [[f64; 2]; 2] =
            std::array::from_fn(|i| self.filters[i].update(a.t_capture_s, at[i] + e[i]));
        let filtered = Arrival {
            error_rad: Some([est[0][0] - at[0], est[1][0] - at[1]]),
            ..*a
        };
        let Some(out) = self.base.update(&filtered)? else {
            return Ok(None);
        };
        let h = match self.spec.horizon {
            Horizon::Latency => (a.t_s - a.t_capture_s).max(0.0),
            Horizon::Fixed(h) => h,
        };
        if let Some((t_prev, ..)) = self.last {
            self.interval_s = a.t_s - t_prev;
        }
        self.last = Some((a.t_s, out, [est[0][1], est[1][1]], h));
        Ok(self.output(a.t_s))
    }

    fn tick(&mut self, t_s: f64, pose: &HeadPose) -> LawOutput {
        let base = self.base.tick(t_s, pose)?;
        if self.last.is_none() {
            return Ok(base);
        }
        self.integrate_to(t_s);
        Ok(self.output(t_s))
    }

    fn reset(&mut self) {
        self.base.reset();
        self.filters = [Filter::new(self.spec.kind), Filter::new(self.spec.kind)];
        self.last = None;
        self.interval_s = 0.0;
        self.integrated = [0.0; 2];
        self.t_integrated = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::builtin::LookAt;

    fn run(kind: PredictorKind, times: &[f64], f: impl Fn(f64) -> f64) -> [f64; 2] {
        let mut flt = Filter::new(kind);
        for &t in times {
            flt.update(t, f(t));
        }
        flt.estimate().unwrap()
    }

    #[test]
    fn constant_velocity_is_estimated_exactly() {
        // irregular capture times (dropped frames)
        let times: Vec<f64> = (0..200)
            .filter(|k| k % 7 != 3)
            .map(|k| k as f64 * 0.04)
            .collect();
        let target = |t: f64| 0.3 + 0.5 * t;
        let t_end = *times.last().unwrap();
        for kind in [
            PredictorKind::AlphaBeta {
                alpha: 0.5,
                beta: 0.2,
            },
            PredictorKind::Kalman {
                accel_sigma_rad_s2: 0.5,
                meas_sigma_rad: 1e-3,
            },
        ] {
            let [x, v] = run(kind, &times, target);
            assert!((x - target(t_end)).abs() < 1e-9, "{kind:?}: x {x}");
            assert!((v - 0.5).abs() < 1e-9, "{kind:?}: v {v}");
        }
    }

    const ALPHA_BETA: PredictorKind = PredictorKind::AlphaBeta {
        alpha: 0.5,
        beta: 0.2,
    };

    fn assert_close(got: [f64; 2], want: [f64; 2], tol: f64) {
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - w).abs() <= tol * (1.0 + w.abs()),
                "{got:?} != {want:?}"
            );
        }
    }

    #[test]
    fn the_first_measurement_is_taken_at_any_time_and_later_ones_only_if_after_it() {
        let kalman = PredictorKind::Kalman {
            accel_sigma_rad_s2: 1.0,
            meas_sigma_rad: 1e-3,
        };
        for kind in [PredictorKind::None, ALPHA_BETA, kalman] {
            let mut f = Filter::new(kind);
            assert_eq!(f.estimate(), None, "{kind:?}");
            // a first capture at t = 0 (the filter's initial t_last) counts
            f.update(0.0, 0.25);
            assert_eq!(f.estimate(), Some([0.25, 0.0]), "{kind:?}");
            let after_one = f.clone();
            // neither the same time again nor an earlier one changes anything
            f.update(0.0, 0.5);
            f.update(-0.1, 0.5);
            assert_eq!(f, after_one, "{kind:?}");
        }
    }

    #[test]
    fn no_prediction_takes_the_measurement_as_it_is() {
        let mut f = Filter::new(PredictorKind::None);
        f.update(1.0, 0.25);
        f.update(1.5, -0.75);
        assert_eq!(f.estimate(), Some([-0.75, 0.0]));
    }

    #[test]
    fn alpha_beta_follows_its_update_rule_step_by_step() {
        // worked by hand (alpha 0.5, beta 0.2), irregular intervals 0.1, 0.2, 0.1 from t = 1:
        // the second point sets the two-point rate (2 - 1) / 0.1 = 10 (from a first angle
        // that is not 0, so that a sum in place of the difference shows); then at 1.3 the
        // prediction 4 misses z = 3 by -1: x = 4 - 0.5 = 3.5, v = 10 - 0.2 / 0.2 = 9; at 1.4
        // the prediction 4.4 misses 3.5 by -0.9: x = 3.95, v = 9 - 0.2 * 0.9 / 0.1 = 7.2
        let mut f = Filter::new(ALPHA_BETA);
        let mut seen = Vec::new();
        for (t, z) in [(1.0, 1.0), (1.1, 2.0), (1.3, 3.0), (1.4, 3.5)] {
            f.update(t, z);
            seen.push(f.estimate().unwrap());
        }
        let want = [[1.0, 0.0], [2.0, 10.0], [3.5, 9.0], [3.95, 7.2]];
        for (got, want) in seen.into_iter().zip(want) {
            assert_close(got, want, 1e-12);
        }
    }

    const STILL: HeadPose = HeadPose {
        pan: 0.0,
        tilt: 0.0,
        zoom: 1.0,
    };

    /// `look_at` (kp 1) behind the two-point rate, after a target moving at 0.1 rad/s in pan
    /// was seen at 0 and 0.5 s by a still head with no latency: the law's output is 0.05
    /// rad and the rate 0.1 rad/s; arrivals 0.5 s apart coast for max(1 s, 4 x 0.5 s) = 2 s.
    fn after_two_arrivals(mode: Feedforward, horizon_s: f64, lead_s: f64) -> Predicted<LookAt> {
        let spec = PredictorSpec {
            kind: ALPHA_BETA,
            horizon: Horizon::Fixed(horizon_s),
            lead_s: Some(lead_s),
        };
        let mut law = Predicted::new(LookAt { kp: 1.0 }, spec, mode, [0.0; 2]);
        for t in [0.0, 0.5] {
            law.update(&arrival(t, 0.0, 0.1 * t)).unwrap();
        }
        law
    }

    /// An arrival at `t` (captured then) with the head at pan `head_pan` and the pan error
    /// `e_pan`.
    fn arrival(t: f64, head_pan: f64, e_pan: f64) -> Arrival<'static> {
        let head = HeadPose {
            pan: head_pan,
            ..STILL
        };
        Arrival {
            t_s: t,
            t_capture_s: t,
            latency_s: 0.0,
            pose_at_capture: head,
            pose_now: head,
            measurement: None,
            error_rad: Some([e_pan, 0.0]),
        }
    }

    /// The pan setpoint of `law` ticked at each time in turn, against the wanted values.
    fn assert_ticks(law: &mut Predicted<LookAt>, want: &[(f64, f64)]) {
        for &(t, want) in want {
            let got = law.tick(t, &STILL).unwrap().unwrap()[0];
            assert!((got - want).abs() < 1e-12, "at {t} s: {got} (want {want})");
        }
    }

    #[test]
    fn the_estimate_coasts_for_four_intervals_between_arrivals_then_holds() {
        // no horizon, no lead: the setpoint is 0.05 + 0.1 (t - 0.5) while it coasts, to 0.25
        // rad at 2.5 s, and holds there
        let mut law = after_two_arrivals(Feedforward::SinceCapture, 0.0, 0.0);
        let want = [
            (1.0, 0.1),
            (2.0, 0.2),
            (2.5, 0.25),
            (3.0, 0.25),
            (9.0, 0.25),
        ];
        assert_ticks(&mut law, &want);
    }

    #[test]
    fn the_law_sees_the_filtered_error_at_capture() {
        // At 1 s the head has turned to pan 0.3 and sees the target at -0.1 from it (z = 0.2);
        // the prediction 0.1 misses by 0.1, so alpha-beta (0.5, 0.2) estimates 0.15 at 0.14
        // rad/s. `look_at` gets the filtered error 0.15 - 0.3 and sets 0.3 - 0.15 = 0.15 (not
        // 0.2, as from the raw error), then coasts at the new rate.
        let mut law = after_two_arrivals(Feedforward::SinceCapture, 0.0, 0.0);
        let out = law.update(&arrival(1.0, 0.3, -0.1)).unwrap().unwrap()[0];
        assert!((out - 0.15).abs() < 1e-12, "{out}");
        assert_ticks(&mut law, &[(1.5, 0.15 + 0.14 * 0.5)]);
    }

    #[test]
    fn the_integrated_feedforward_adds_the_rates_integral_and_its_lead() {
        // `pi`'s form: output + integral of v since the last arrival (while it coasts) +
        // v (h + lead), with h = 0.1 s and lead 0.2 s: 0.05 + 0.1 (t - 0.5) + 0.03 up to 2.5 s
        let mut law = after_two_arrivals(Feedforward::Integrated, 0.1, 0.2);
        let want = [(1.0, 0.13), (2.0, 0.23), (3.0, 0.28), (9.0, 0.28)];
        assert_ticks(&mut law, &want);
        // the since-capture form takes the same horizon and lead: 0.05 + 0.1 (h + since + lead)
        let mut law = after_two_arrivals(Feedforward::SinceCapture, 0.1, 0.2);
        assert_ticks(&mut law, &[(1.0, 0.13), (9.0, 0.28)]);
    }

    /// The textbook Kalman filter in matrix form (nalgebra), beside the filter's expanded
    /// scalar arithmetic.
    fn kalman_reference(q: f64, rs: f64, points: &[(f64, f64)]) -> Vec<[f64; 2]> {
        use nalgebra::{Matrix1x2, Matrix2, Vector2};
        let (t0, z0) = points[0];
        let mut x = Vector2::new(z0, 0.0);
        let mut p = Matrix2::new(rs * rs, 0.0, 0.0, RATE_PRIOR_SIGMA * RATE_PRIOR_SIGMA);
        let mut t_last = t0;
        let hm = Matrix1x2::new(1.0, 0.0);
        let mut out = vec![[x[0], x[1]]];
        for &(t, z) in &points[1..] {
            let h = t - t_last;
            let f = Matrix2::new(1.0, h, 0.0, 1.0);
            let g = Vector2::new(h * h / 2.0, h);
            x = f * x;
            p = f * p * f.transpose() + g * g.transpose() * (q * q);
            let s = (hm * p * hm.transpose())[0] + rs * rs;
            let k = p * hm.transpose() / s;
            x += k * (z - x[0]);
            p = (Matrix2::identity() - k * hm) * p;
            t_last = t;
            out.push([x[0], x[1]]);
        }
        out
    }

    #[test]
    fn kalman_matches_the_matrix_form_on_irregular_noisy_captures() {
        // a start away from t = 0, intervals from 0.03 to 0.17 s, a target that accelerates
        // and measurements off it by a few mrad: every state differs from the two-point start
        let mut t = 0.7;
        let points: Vec<(f64, f64)> = (0..12)
            .map(|k| {
                t += 0.03 + 0.035 * ((k * k) % 5) as f64;
                (
                    t,
                    0.2 + 0.4 * t - 0.3 * t * t + 0.004 * ((k * 7) % 3) as f64,
                )
            })
            .collect();
        for (q, rs) in [(0.5, 0.01), (20.0, 0.002)] {
            let mut f = Filter::new(PredictorKind::Kalman {
                accel_sigma_rad_s2: q,
                meas_sigma_rad: rs,
            });
            for (&(t, z), want) in points.iter().zip(kalman_reference(q, rs, &points)) {
                f.update(t, z);
                // the two forms round differently: 1e-9 relative is far above that and far
                // below any change of the model (a prior, a noise or an interval)
                assert_close(f.estimate().unwrap(), want, 1e-9);
            }
        }
    }

    #[test]
    fn kalman_steady_gain_matches_riccati() {
        // regular sampling: the gain converges to the discrete algebraic Riccati solution
        // (scalar check: the steady position variance p satisfies the filter's fixed point)
        let (q, r, h) = (2.0, 0.01, 0.04);
        let mut f = Filter::new(PredictorKind::Kalman {
            accel_sigma_rad_s2: q,
            meas_sigma_rad: r,
        });
        for k in 0..2000 {
            f.update(k as f64 * h, 0.0);
        }
        let p1 = f.p;
        f.update(2000.0 * h, 0.0);
        for (row1, row) in p1.iter().zip(&f.p) {
            for (a, b) in row1.iter().zip(row) {
                assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()));
            }
        }
        // the filtered position variance is below the measurement's
        assert!(f.p[0][0] < r * r);
    }
}
