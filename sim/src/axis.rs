//! One head axis: the inner PI position loop around its drive (the paper's PT1 process or a
//! physical DC motor), with output, rate and position limits and anti-windup, integrated with
//! fixed-step RK4 while the setpoint is held. An axis without limits on a PT1 drive is linear,
//! and its RK4 step is applied as the matrix it amounts to ([`LinearStep`]).

use crate::model::{Axis, DcMotor, Drive};

/// Continuous state of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState {
    /// Position (rad, or the zoom factor).
    pub position: f64,
    /// Integral of the position error, `integral(e dt)`.
    pub integral: f64,
    /// Motor speed (rad/s at the motor), DC motor only.
    pub motor_speed: f64,
    /// Armature current (A), DC motor only.
    pub current: f64,
}

impl AxisState {
    fn add_scaled(&self, d: &AxisState, h: f64) -> AxisState {
        AxisState {
            position: self.position + h * d.position,
            integral: self.integral + h * d.integral,
            motor_speed: self.motor_speed + h * d.motor_speed,
            current: self.current + h * d.current,
        }
    }

    /// True when every component is a finite number.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite()
            && self.integral.is_finite()
            && self.motor_speed.is_finite()
            && self.current.is_finite()
    }
}

/// An axis model: its configuration and current state.
#[derive(Debug, Clone)]
pub struct AxisModel {
    config: Axis,
    state: AxisState,
    /// Whether a limit (output, rate, current or position) was active in the last step.
    saturated: bool,
    /// Set for an axis that is linear (a PT1 drive without limits): its RK4 step as a matrix,
    /// for the step size last used.
    linear: Option<LinearStep>,
    /// The setpoint at which the current state is known to be at rest (its derivative is
    /// zero): stepping with it again leaves the state as it is, with no evaluation.
    rest_setpoint: Option<f64>,
}

/// One RK4 step of a linear axis with the setpoint held, `x+ = M x + N setpoint` over the
/// state (position, integral). RK4 applied to a linear time-invariant system is this map
/// exactly; evaluating it as a matrix costs a few multiply-adds instead of four derivative
/// evaluations (results agree with the stage-by-stage evaluation to rounding, ~1e-16 relative).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LinearStep {
    dt: f64,
    m: [[f64; 2]; 2],
    n: [f64; 2],
}

impl LinearStep {
    fn apply(&self, s: &AxisState, setpoint: f64) -> AxisState {
        let [[m00, m01], [m10, m11]] = self.m;
        AxisState {
            position: m00 * s.position + m01 * s.integral + self.n[0] * setpoint,
            integral: m10 * s.position + m11 * s.integral + self.n[1] * setpoint,
            ..*s
        }
    }
}

/// Result of evaluating the axis dynamics at one state.
struct Derivative {
    d: AxisState,
    saturated: bool,
}

impl AxisModel {
    pub fn new(config: &Axis) -> Self {
        Self {
            config: config.clone(),
            state: AxisState {
                position: config.initial,
                // Bumpless start: a PT1 axis needs u = y / Km to hold its initial position.
                integral: match &config.drive {
                    Drive::Pt1 { km, .. } => config.initial * config.tc_s / (config.kc * km),
                    Drive::DcMotor(_) => 0.0,
                },
                ..AxisState::default()
            },
            saturated: false,
            linear: None,
            rest_setpoint: None,
        }
    }

    /// Whether the axis is linear: a PT1 drive with no output, rate or position limit (the
    /// paper's axis). Such an axis never saturates.
    fn is_linear(&self) -> bool {
        let c = &self.config;
        matches!(c.drive, Drive::Pt1 { .. })
            && c.u_max == f64::INFINITY
            && c.rate_max == f64::INFINITY
            && c.min == f64::NEG_INFINITY
            && c.max == f64::INFINITY
    }

    /// The RK4 step of a linear axis for step size `dt`, built by stepping the unit states.
    fn linear_step(&mut self, dt: f64) -> Option<LinearStep> {
        if self.linear.is_some_and(|l| l.dt == dt) {
            return self.linear;
        }
        if !self.is_linear() {
            return None;
        }
        let step_from = |position: f64, integral: f64, setpoint: f64| {
            let s = AxisState {
                position,
                integral,
                ..AxisState::default()
            };
            self.rk4(&s, &self.derivative(&s, setpoint), setpoint, dt).0
        };
        let col_p = step_from(1.0, 0.0, 0.0);
        let col_i = step_from(0.0, 1.0, 0.0);
        let input = step_from(0.0, 0.0, 1.0);
        self.linear = Some(LinearStep {
            dt,
            m: [
                [col_p.position, col_i.position],
                [col_p.integral, col_i.integral],
            ],
            n: [input.position, input.integral],
        });
        self.linear
    }

    pub fn state(&self) -> &AxisState {
        &self.state
    }

    pub fn position(&self) -> f64 {
        self.state.position
    }

    /// Whether a limit was active during the last step.
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// Clamps `rate` into the axis' rate limit and stops motion into a position limit.
    fn limit_rate(&self, position: f64, rate: f64) -> (f64, bool) {
        let c = &self.config;
        let mut r = rate.clamp(-c.rate_max, c.rate_max);
        let mut hit = r != rate;
        if (position >= c.max && r > 0.0) || (position <= c.min && r < 0.0) {
            r = 0.0;
            hit = true;
        }
        (r, hit)
    }

    fn derivative(&self, s: &AxisState, setpoint: f64) -> Derivative {
        let c = &self.config;
        let e = setpoint - s.position;
        let (u_free, u_limit) = match &c.drive {
            Drive::Pt1 { .. } => (c.kc * (e + s.integral / c.tc_s), c.u_max),
            Drive::DcMotor(m) => (
                c.kc * (e + s.integral / c.tc_s) - m.kv * s.motor_speed / m.gear_ratio,
                c.u_max.min(m.v_max),
            ),
        };
        let u = u_free.clamp(-u_limit, u_limit);
        let mut saturated = u != u_free;
        let mut d = AxisState::default();
        match &c.drive {
            Drive::Pt1 { km, tm_s } => {
                let (rate, hit) = self.limit_rate(s.position, (km * u - s.position) / tm_s);
                saturated |= hit;
                d.position = rate;
            }
            Drive::DcMotor(m) => {
                let (di, dw, hit) = dc_motor_rates(m, s, u, c.rate_max);
                saturated |= hit;
                d.current = di;
                d.motor_speed = dw;
                let (rate, hit) = self.limit_rate(s.position, s.motor_speed / m.gear_ratio);
                saturated |= hit;
                d.position = rate;
            }
        }
        // Conditional integration: do not wind up while a limit holds the output back and the
        // error would push further into it.
        let pushing = u_free.signum() == e.signum();
        d.integral = if c.anti_windup && saturated && pushing {
            0.0
        } else {
            e
        };
        Derivative { d, saturated }
    }

    /// One classic RK4 step from `s` (whose derivative is `k1`) with the setpoint held,
    /// without the hard limits: the next state and whether a limit was active in a stage.
    fn rk4(&self, s: &AxisState, k1: &Derivative, setpoint: f64, dt: f64) -> (AxisState, bool) {
        let k2 = self.derivative(&s.add_scaled(&k1.d, 0.5 * dt), setpoint);
        let k3 = self.derivative(&s.add_scaled(&k2.d, 0.5 * dt), setpoint);
        let k4 = self.derivative(&s.add_scaled(&k3.d, dt), setpoint);
        let mut next = *s;
        for (k, w) in [(&k1.d, 1.0), (&k2.d, 2.0), (&k3.d, 2.0), (&k4.d, 1.0)] {
            next = next.add_scaled(k, w * dt / 6.0);
        }
        let saturated = k1.saturated || k2.saturated || k3.saturated || k4.saturated;
        (next, saturated)
    }

    /// Advances the axis by `dt` with the setpoint held (classic RK4), then enforces the hard
    /// position, rate and current limits.
    pub fn step(&mut self, setpoint: f64, dt: f64) {
        if self.rest_setpoint == Some(setpoint) {
            return;
        }
        let s = self.state;
        let k1 = self.derivative(&s, setpoint);
        let mut next = s;
        let at_rest = k1.d == AxisState::default();
        if at_rest {
            // At rest on its setpoint: every RK4 stage sees the same state, nothing moves
            // (the common case of an axis the outer loop leaves alone, e.g. zoom off).
            self.saturated = k1.saturated;
        } else if let Some(linear) = self.linear_step(dt) {
            next = linear.apply(&s, setpoint);
            self.saturated = false;
        } else {
            (next, self.saturated) = self.rk4(&s, &k1, setpoint, dt);
        }
        let c = &self.config;
        next.position = next.position.clamp(c.min, c.max);
        if let Drive::DcMotor(m) = &c.drive {
            next.current = next.current.clamp(-m.i_max_a, m.i_max_a);
            let w_max = c.rate_max * m.gear_ratio;
            next.motor_speed = next.motor_speed.clamp(-w_max, w_max);
            let at_limit = (next.position >= c.max && next.motor_speed > 0.0)
                || (next.position <= c.min && next.motor_speed < 0.0);
            if at_limit {
                next.motor_speed = 0.0;
            }
        }
        self.rest_setpoint = (at_rest && next == s).then_some(setpoint);
        self.state = next;
    }
}

/// Armature current and motor-speed derivatives with the drive's current limit and the load
/// rate limit applied (a limit stops the derivative that pushes further into it).
fn dc_motor_rates(m: &DcMotor, s: &AxisState, volts: f64, rate_max: f64) -> (f64, f64, bool) {
    let mut hit = false;
    let mut di = (volts - m.r_ohm * s.current - m.ke_v_s_rad * s.motor_speed) / m.l_h;
    if (s.current >= m.i_max_a && di > 0.0) || (s.current <= -m.i_max_a && di < 0.0) {
        di = 0.0;
        hit = true;
    }
    let mut dw = (m.kt_nm_a * s.current - m.b_nm_s_rad * s.motor_speed) / m.j_kg_m2;
    let w_max = rate_max * m.gear_ratio;
    if (s.motor_speed >= w_max && dw > 0.0) || (s.motor_speed <= -w_max && dw < 0.0) {
        dw = 0.0;
        hit = true;
    }
    (di, dw, hit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    fn pt1_axis(kc: f64, tc: f64, km: f64, tm: f64) -> Axis {
        Axis {
            kc,
            tc_s: tc,
            drive: Drive::Pt1 { km, tm_s: tm },
            ..Axis::default()
        }
    }

    /// Analytic unit-step response of Gcl = K(1 + Tc s) / (Tc Tm s^2 + Tc (1 + K) s + K),
    /// K = Kc Km, by partial fractions over the (possibly complex) poles.
    fn analytic_step(k: f64, tc: f64, tm: f64, t: f64) -> f64 {
        let (a, b, c) = (tc * tm, tc * (1.0 + k), k);
        let disc = Complex::new(b * b - 4.0 * a * c, 0.0).sqrt();
        let p1 = (-b + disc) / (2.0 * a);
        let p2 = (-b - disc) / (2.0 * a);
        // Y(s) = K (1 + Tc s) / (a s (s - p1)(s - p2)); residues at p1 and p2.
        let num = |s: Complex<f64>| (Complex::new(1.0, 0.0) + s * tc) * k / a;
        let r1 = num(p1) / (p1 * (p1 - p2));
        let r2 = num(p2) / (p2 * (p2 - p1));
        (Complex::new(1.0, 0.0) + r1 * (p1 * t).exp() + r2 * (p2 * t).exp()).re
    }

    #[test]
    fn pt1_pi_step_matches_the_analytic_response() {
        for (kc, tc, km, tm) in [
            (0.5, 0.2, 1.0, 1.0),
            (2.0, 0.5, 1.5, 0.3),
            (0.1, 1.0, 1.0, 2.0),
        ] {
            let mut axis = AxisModel::new(&pt1_axis(kc, tc, km, tm));
            let dt = 1e-3;
            let mut worst: f64 = 0.0;
            for n in 1..=5000 {
                axis.step(1.0, dt);
                let t = n as f64 * dt;
                worst = worst.max((axis.position() - analytic_step(kc * km, tc, tm, t)).abs());
            }
            // RK4 at 1 ms on poles of order 1/s: global error ~ (dt p)^4, far below 1e-9.
            assert!(worst < 1e-9, "kc={kc} tc={tc}: worst error {worst}");
        }
    }

    #[test]
    fn a_linear_axis_steps_as_the_stage_by_stage_rk4_does() {
        let cfg = pt1_axis(0.5, 0.2, 1.0, 1.0);
        let mut fast = AxisModel::new(&cfg);
        let mut staged = AxisModel::new(&cfg);
        assert!(fast.is_linear());
        let dt = 1e-3;
        for n in 0..3000 {
            let setpoint = if n < 1500 { 0.17 } else { -0.05 };
            fast.step(setpoint, dt);
            // The general path, as a bounded axis takes it.
            let s = staged.state;
            let k1 = staged.derivative(&s, setpoint);
            staged.state = staged.rk4(&s, &k1, setpoint, dt).0;
            let (a, b) = (fast.state(), staged.state());
            for (x, y) in [(a.position, b.position), (a.integral, b.integral)] {
                // Same arithmetic up to the order of the sums: rounding, ~1e-16 of the step's
                // size per step, accumulated over the run (measured: 2.4e-15 at worst).
                assert!(
                    (x - y).abs() <= 1e-13 * y.abs().max(0.17),
                    "step {n}: {x} vs {y}"
                );
            }
        }
        assert!(!fast.saturated());
    }

    #[test]
    fn an_axis_at_rest_stays_bit_for_bit_where_it_is() {
        let mut cfg = pt1_axis(0.5, 0.2, 1.0, 1.0);
        cfg.initial = 1.0;
        let mut axis = AxisModel::new(&cfg);
        let start = *axis.state();
        for _ in 0..100 {
            axis.step(1.0, 1e-3);
        }
        assert_eq!(*axis.state(), start);
        axis.step(1.5, 1e-3);
        assert!(axis.position() > 1.0, "a new setpoint moves it again");
    }

    #[test]
    fn rate_and_position_limits_hold_and_anti_windup_stops_the_integral() {
        let mut cfg = pt1_axis(5.0, 0.2, 1.0, 0.1);
        cfg.rate_max = 1.0;
        cfg.max = 0.5;
        let mut axis = AxisModel::new(&cfg);
        let dt = 1e-3;
        let mut last = 0.0;
        for _ in 0..2000 {
            axis.step(2.0, dt);
            let p = axis.position();
            assert!(p - last <= 1.0 * dt + 1e-12);
            assert!(p <= 0.5);
            last = p;
        }
        assert!(axis.saturated());
        // With anti-windup the integral stops growing once the axis is held at its limit.
        let i1 = axis.state().integral;
        axis.step(2.0, dt);
        assert!((axis.state().integral - i1).abs() < 1e-12);
    }

    #[test]
    fn dc_motor_closes_to_position() {
        let m = DcMotor {
            r_ohm: 2.0,
            l_h: 1e-3,
            kt_nm_a: 0.05,
            ke_v_s_rad: 0.05,
            j_kg_m2: 1e-5,
            b_nm_s_rad: 1e-5,
            gear_ratio: 50.0,
            v_max: 12.0,
            i_max_a: 1.5,
            kv: 3.0,
        };
        let cfg = Axis {
            kc: 40.0,
            tc_s: 0.5,
            drive: Drive::DcMotor(m),
            u_max: f64::INFINITY,
            anti_windup: true,
            min: -3.0,
            max: 3.0,
            rate_max: 2.0,
            initial: 0.0,
        };
        let mut axis = AxisModel::new(&cfg);
        for _ in 0..30000 {
            axis.step(0.5, 1e-4);
            assert!(axis.state().current.abs() <= 1.5 + 1e-12);
        }
        assert!((axis.position() - 0.5).abs() < 1e-3, "{}", axis.position());
    }
}
