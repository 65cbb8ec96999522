//! `law = "smith"`: a Smith predictor around the outer controller `C(s) = kp + ki/s`
//! (`ki = outer.ki_per_s`, 0 by default: the paper's proportional law).
//!
//! The law runs an internal model of each axis loop, `ym = k Gcl(s) u` (the scenario's own
//! inner PI loop and drive, discretised exactly with a zero-order hold over the physics step,
//! driven by the setpoint the law commands), and feeds the controller the corrected error
//!
//! ```text
//! e'(t) = e(t_capture) + ym(t - tau_m) - ym(t)
//! ```
//!
//! With a matched model (`k = 1`, `tau_m` = the measurement's dead-time) `e(t_capture) =
//! r - y(t - tau)` and `ym(t - tau_m) = y(t - tau)`, so `e' = r - ym(t) = r - y(t)`: the delay
//! leaves the characteristic equation `1 + k C Gcl (1 - e^{-s tau_m}) + C Gcl e^{-s tau} = 0`.
//!
//! Parameters (`[outer.params]`):
//! * `model_gain_factor` (default 1, > 0): `k`, the model's gain relative to the axis loop;
//! * `assumed_delay_s` (default: none, i.e. each measurement's own dead-time, known exactly
//!   in the simulator; a number: a fixed model delay `tau_m`, rounded up to whole physics
//!   steps as the delay line does).
//!
//! Simplifications: the model is linear (the axes' rate and position limits are not in it);
//! the setpoints it is driven with are clamped into the axis ranges exactly as the outer loop
//! clamps them.

use super::anti_windup::pi_step;
use super::law::{parse_params, Arrival, Law, LawContext, LawError, LawKind, LawOutput};
use crate::model::LawSpec;
use crate::model::{AxisName, InnerLoop, LinearLaw};
use nalgebra::{DMatrix, DVector, RowDVector};
use serde::Deserialize;
use std::collections::VecDeque;
use vision::camera::HeadPose;

/// `[outer.params]` of `law = "smith"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmithParams {
    #[serde(default = "one")]
    pub model_gain_factor: f64,
    #[serde(default)]
    pub assumed_delay_s: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// Most model outputs kept per axis for the delayed look-up (a dead-time longer than this
/// many physics steps reads the oldest one kept).
pub const MAX_MODEL_HISTORY: usize = 1 << 22;

/// One axis' internal model: `x+ = Phi x + Gamma u`, `ym = k C x`.
#[derive(Debug, Clone)]
struct InnerLoopModel {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    c: RowDVector<f64>,
    x: DVector<f64>,
    gain: f64,
    /// `ym` at steps `first..first + len`.
    history: VecDeque<f64>,
    first: u64,
    /// Most outputs kept ([`MAX_MODEL_HISTORY`]; a test's own, smaller).
    cap: usize,
}

impl InnerLoopModel {
    fn new(inner: &InnerLoop, dt: f64, gain: f64, u0: f64) -> Result<Self, String> {
        let ss = inner.state_space().map_err(|e| e.to_string())?;
        let (phi, gamma) = ss.zoh(dt).map_err(|e| e.to_string())?;
        // at rest at u0: x = -A^-1 B u0
        let x =
            ss.a.clone()
                .lu()
                .solve(&(-&ss.b * u0))
                .ok_or("the axis loop has a pole at the origin")?
                .column(0)
                .into_owned();
        let mut me = Self {
            phi,
            gamma: gamma.column(0).into_owned(),
            c: ss.c.clone(),
            x,
            gain,
            history: VecDeque::new(),
            first: 0,
            cap: MAX_MODEL_HISTORY,
        };
        let y = me.output();
        me.history.push_back(y);
        Ok(me)
    }

    fn output(&self) -> f64 {
        self.gain * (&self.c * &self.x)[0]
    }

    /// Output at step `n`: the oldest kept before it (the model rests before the run), the
    /// newest after it.
    fn at(&self, n: u64) -> f64 {
        let i = n.saturating_sub(self.first) as usize;
        self.history
            .get(i.min(self.history.len() - 1))
            .copied()
            .unwrap_or(0.0)
    }

    fn step(&mut self, u: f64) {
        self.x = &self.phi * &self.x + &self.gamma * u;
        let y = self.output();
        self.history.push_back(y);
        if self.history.len() > self.cap {
            self.history.pop_front();
            self.first += 1;
        }
    }

    /// Forgets outputs before step `n`.
    fn forget_before(&mut self, n: u64) {
        while self.first < n && self.history.len() > 1 {
            self.history.pop_front();
            self.first += 1;
        }
    }
}

/// The Smith predictor law.
pub struct Smith {
    pub kp: f64,
    pub ki_per_s: f64,
    pub params: SmithParams,
    period_s: f64,
    dt_s: f64,
    limits: [(f64, f64); 2],
    integral: [f64; 2],
    models: [InnerLoopModel; 2],
    /// Setpoints commanded (held over the physics step).
    out: [f64; 2],
    /// Physics steps the model has been advanced.
    steps: u64,
    /// The models and setpoints the law was built with, for [`Law::reset`].
    start: ([InnerLoopModel; 2], [f64; 2]),
}

impl Smith {
    pub fn new(spec: &LawSpec, ctx: &LawContext) -> Result<Self, LawError> {
        let params: SmithParams = parse_params(&spec.params)?;
        let k = params.model_gain_factor;
        if !(k > 0.0 && k.is_finite()) {
            return Err(LawError::new(
                "params.model_gain_factor",
                format!("must be a finite number > 0, got {}", crate::fmt::short(k)),
            ));
        }
        if let Some(d) = params.assumed_delay_s {
            if !(0.0..=1e4).contains(&d) {
                return Err(LawError::new(
                    "params.assumed_delay_s",
                    format!(
                        "must be a number in [0, 1e4] s, got {}",
                        crate::fmt::short(d)
                    ),
                ));
            }
        }
        let model = |i: usize| {
            InnerLoopModel::new(&ctx.axes[i], ctx.dt_s, k, ctx.initial[i]).map_err(|m| {
                LawError::new(
                    "law",
                    format!("the Smith predictor cannot model the axis loop: {m}"),
                )
            })
        };
        let models = [model(0)?, model(1)?];
        Ok(Self {
            kp: spec.kp,
            ki_per_s: spec.ki_per_s,
            params,
            period_s: ctx.frame_period_s,
            dt_s: ctx.dt_s,
            limits: ctx.limits,
            integral: [0.0; 2],
            models: models.clone(),
            out: ctx.initial,
            steps: 0,
            start: (models, ctx.initial),
        })
    }
}

impl Law for Smith {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let Some(e) = a.error_rad else {
            return Ok(None);
        };
        let now = self.steps;
        let back = match self.params.assumed_delay_s {
            None => ((a.t_s - a.t_capture_s) / self.dt_s).round().max(0.0) as u64,
            Some(d) => (d / self.dt_s - 1e-9).ceil().max(0.0) as u64,
        };
        let then = now.saturating_sub(back);
        for (axis, e) in e.into_iter().enumerate() {
            let m = &mut self.models[axis];
            let corrected = e + m.at(then) - m.output();
            // a later arrival never looks further back than this capture (stale ones are
            // dropped before the law) when the delay is the measurement's own
            if self.params.assumed_delay_s.is_none() {
                m.forget_before(then);
            } else {
                m.forget_before(then.saturating_sub(1));
            }
            let gains = (self.kp, self.ki_per_s, self.period_s);
            self.out[axis] = pi_step(
                &mut self.integral[axis],
                corrected,
                gains,
                self.limits[axis],
            );
        }
        Ok(Some(self.out))
    }

    fn reset(&mut self) {
        self.integral = [0.0; 2];
        (self.models, self.out) = self.start.clone();
        self.steps = 0;
    }

    fn tick(&mut self, _t_s: f64, _pose: &HeadPose) -> LawOutput {
        // the setpoints in force over [t, t + dt] drive the model to t + dt
        for axis in 0..2 {
            self.models[axis].step(self.out[axis]);
        }
        self.steps += 1;
        Ok(None)
    }
}

pub(super) struct SmithKind;

impl LawKind for SmithKind {
    fn name(&self) -> &'static str {
        "smith"
    }
    fn summary(&self) -> &'static str {
        "Smith predictor: kp * error + ki * sum, corrected by an internal model of the axis loop"
    }
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        Ok(Box::new(Smith::new(spec, ctx)?))
    }
    fn linear_model(&self, spec: &LawSpec, _axis: AxisName) -> Option<LinearLaw> {
        // a spec whose parameters do not parse is refused when it is built
        let params: SmithParams = parse_params(&spec.params).ok()?;
        Some(LinearLaw::Smith {
            kp: spec.kp,
            ki_per_s: spec.ki_per_s,
            model_gain_factor: params.model_gain_factor,
            assumed_delay_s: params.assumed_delay_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{parse_params, InnerLoopModel, SmithParams};
    use crate::model::{Drive, InnerLoop};

    /// The paper's axis loop (`Kc Km = 0.5`, `Tc = 0.2 s`, `Tm = 1 s`) as a model of gain 2,
    /// at rest at 0.3 rad.
    fn model() -> InnerLoopModel {
        let inner = InnerLoop {
            kc: 0.5,
            tc_s: 0.2,
            drive: Drive::Pt1 { km: 1.0, tm_s: 1.0 },
        };
        InnerLoopModel::new(&inner, 1e-3, 2.0, 0.3).unwrap()
    }

    /// The outputs of steps `0..=n` driven by a setpoint that moves every step.
    fn driven(m: &mut InnerLoopModel, n: u64) -> Vec<f64> {
        for k in 0..n {
            m.step(0.3 + 0.01 * (k % 7) as f64);
        }
        (0..=n).map(|k| m.at(k)).collect()
    }

    /// The axis loop has unit DC gain, so a model of gain `k` at rest at `u0` reads `k u0`, and
    /// stays there while the setpoint does (to 1e-12: the ZOH matrices are rounded).
    #[test]
    fn the_model_rests_at_its_gain_times_the_setpoint() {
        let mut m = model();
        assert!((m.output() - 0.6).abs() < 1e-12, "{}", m.output());
        for _ in 0..1000 {
            m.step(0.3);
        }
        assert!((m.output() - 0.6).abs() < 1e-12, "{}", m.output());
    }

    /// Forgetting the outputs before a step keeps that step's and the later ones; a step
    /// before reads the oldest kept, a step after the newest.
    #[test]
    fn forgetting_keeps_the_outputs_from_that_step_on() {
        let mut m = model();
        let all = driven(&mut m, 100);
        assert_ne!(all[59], all[60]);
        m.forget_before(60);
        assert_eq!((m.first, m.history.len()), (60, 41));
        for k in 0..=100u64 {
            assert_eq!(m.at(k), all[k.max(60) as usize], "step {k}");
        }
        assert_eq!(m.at(1000), all[100]);
        // and never the newest: it is the model's state now
        m.forget_before(1000);
        assert_eq!((m.first, m.history.len()), (100, 1));
    }

    /// Past its cap the history drops its oldest output at each step: the newest `cap` are
    /// those of a model without one.
    #[test]
    fn the_history_keeps_its_newest_outputs_up_to_its_cap() {
        let all = driven(&mut model(), 20);
        let mut m = model();
        m.cap = 8;
        driven(&mut m, 20);
        assert_eq!((m.first, m.history.len()), (13, 8));
        for k in 13..=20u64 {
            assert_eq!(m.at(k), all[k as usize], "step {k}");
        }
    }

    /// `[outer.params]` left out: the model is the axis loop itself (`k = 1`), the delay each
    /// measurement's own.
    #[test]
    fn the_params_default_to_a_matched_model() {
        let p: SmithParams = parse_params(&toml::Table::new()).unwrap();
        assert_eq!((p.model_gain_factor, p.assumed_delay_s), (1.0, None));
    }
}
