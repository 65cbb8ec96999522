//! The built-in laws. Each acts per axis on the angular error `e` of the delayed measurement:
//! * `paper`: `u = kp e`, the paper's Fig. 2 (it leaves a steady-state error);
//! * `look_at`: `u = y(t_capture) + kp e`, the head angle at capture plus the error;
//! * `pi`: `u = kp e + ki sum(e T_frame)`, integrating only while `u` is inside the axis range.

use super::anti_windup::pi_step;
use super::law::{Arrival, Law, LawContext, LawError, LawKind, LawOutput};
use crate::model::LawSpec;
use crate::model::{AxisName, LinearLaw};

/// The built-in kinds in registration order.
pub(super) const BUILTIN: &[&dyn LawKind] =
    &[&PaperKind, &LookAtKind, &PiKind, &super::smith::SmithKind];

/// The velocity lag `T` of each axis loop, `Gcl(s) = 1 - T s + ...`: a ramp of rate `v` is
/// followed `v T` behind; a setpoint led by `v T` removes it.
pub fn velocity_lag_s(ctx: &LawContext) -> Result<[f64; 2], LawError> {
    let mut out = [0.0; 2];
    for (o, inner) in out.iter_mut().zip(&ctx.axes) {
        let g = inner
            .closed_loop()
            .map_err(|e| LawError::new("predictor", format!("axis model: {e}")))?;
        let (n, d) = (g.num.coeffs(), g.den.coeffs());
        let c = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        if c(n, 0) == 0.0 || c(d, 0) == 0.0 {
            return Err(LawError::new(
                "predictor",
                "the axis loop has no finite DC gain; give lead_s",
            ));
        }
        *o = c(d, 1) / c(d, 0) - c(n, 1) / c(n, 0);
    }
    Ok(out)
}

/// Wraps a law in its predictor when `[outer.predictor]` names one.
fn predicted<L: Law + 'static>(
    law: L,
    spec: &LawSpec,
    ctx: &LawContext,
    mode: super::predictor::Feedforward,
) -> Result<Box<dyn Law>, LawError> {
    if !spec.predictor.is_active() {
        return Ok(Box::new(law));
    }
    let lead = match spec.predictor.lead_s {
        Some(l) => [l, l],
        None => velocity_lag_s(ctx)?,
    };
    // plus half a physics step: the setpoint is held over each step, which lags a ramp by dt/2
    let lead = lead.map(|l| l + 0.5 * ctx.dt_s);
    let mut spec_lead = spec.predictor;
    spec_lead.lead_s = None;
    Ok(Box::new(super::Predicted::new(law, spec_lead, mode, lead)))
}

/// Refuses `[outer.params]` and `ki_per_s` for laws that take neither.
fn plain(spec: &LawSpec) -> Result<(), LawError> {
    if let Some(key) = spec.params.keys().next() {
        return Err(LawError::new(
            format!("params.{key}"),
            format!("law `{}` takes no parameters; remove it", spec.kind),
        ));
    }
    if spec.ki_per_s != 0.0 {
        return Err(LawError::new(
            "ki_per_s",
            "applies only to law = \"pi\"; remove it or set law = \"pi\"",
        ));
    }
    Ok(())
}

/// `u = kp e`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paper {
    pub kp: f64,
}

impl Law for Paper {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        Ok(a.error_rad.map(|e| e.map(|e| self.kp * e)))
    }
}

/// `u = y(t_capture) + kp e`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookAt {
    pub kp: f64,
}

impl Law for LookAt {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let at = [a.pose_at_capture.pan, a.pose_at_capture.tilt];
        Ok(a.error_rad
            .map(|e| [at[0] + self.kp * e[0], at[1] + self.kp * e[1]]))
    }
}

/// `u = kp e + ki sum(e T_frame)` with conditional integration (anti-windup): the integral
/// grows only while the output is inside the axis range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi {
    pub kp: f64,
    pub ki_per_s: f64,
    /// Integration step: the frame period, s.
    pub period_s: f64,
    pub limits: [(f64, f64); 2],
    pub integral: [f64; 2],
}

impl Law for Pi {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let Some(e) = a.error_rad else {
            return Ok(None);
        };
        let gains = (self.kp, self.ki_per_s, self.period_s);
        Ok(Some(std::array::from_fn(|axis| {
            pi_step(&mut self.integral[axis], e[axis], gains, self.limits[axis])
        })))
    }

    fn reset(&mut self) {
        self.integral = [0.0; 2];
    }
}

struct PaperKind;
struct LookAtKind;
struct PiKind;

impl LawKind for PaperKind {
    fn name(&self) -> &'static str {
        "paper"
    }
    fn summary(&self) -> &'static str {
        "setpoint = kp * delayed error (the paper's Fig. 2)"
    }
    fn build(&self, spec: &LawSpec, _ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        plain(spec)?;
        Ok(Box::new(Paper { kp: spec.kp }))
    }
    fn linear_model(&self, spec: &LawSpec, _axis: AxisName) -> Option<LinearLaw> {
        Some(LinearLaw::Paper { kp: spec.kp })
    }
}

impl LawKind for LookAtKind {
    fn name(&self) -> &'static str {
        "look_at"
    }
    fn summary(&self) -> &'static str {
        "setpoint = head angle at capture + kp * delayed error"
    }
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        plain(spec)?;
        predicted(
            LookAt { kp: spec.kp },
            spec,
            ctx,
            super::predictor::Feedforward::SinceCapture,
        )
    }
    fn linear_model(&self, spec: &LawSpec, _axis: AxisName) -> Option<LinearLaw> {
        // a predictor acts outside the feedback loop (`predictor`'s module docs)
        Some(LinearLaw::LookAt { kp: spec.kp })
    }
    fn takes_predictor(&self) -> bool {
        true
    }
}

impl LawKind for PiKind {
    fn name(&self) -> &'static str {
        "pi"
    }
    fn summary(&self) -> &'static str {
        "setpoint = kp * error + ki * sum(error * frame period), with anti-windup"
    }
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        if let Some(key) = spec.params.keys().next() {
            return Err(LawError::new(
                format!("params.{key}"),
                "law `pi` takes no parameters beyond kp and ki_per_s; remove it",
            ));
        }
        predicted(
            Pi {
                kp: spec.kp,
                ki_per_s: spec.ki_per_s,
                period_s: ctx.frame_period_s,
                limits: ctx.limits,
                integral: [0.0; 2],
            },
            spec,
            ctx,
            super::predictor::Feedforward::Integrated,
        )
    }
    fn linear_model(&self, spec: &LawSpec, _axis: AxisName) -> Option<LinearLaw> {
        Some(LinearLaw::Pi {
            kp: spec.kp,
            ki_per_s: spec.ki_per_s,
        })
    }
    fn takes_predictor(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vision::camera::HeadPose;

    fn arrival(e: Option<[f64; 2]>, at_capture: HeadPose, now: HeadPose) -> Arrival<'static> {
        Arrival {
            t_s: 1.0,
            t_capture_s: 0.9,
            latency_s: 0.1,
            pose_at_capture: at_capture,
            pose_now: now,
            measurement: None,
            error_rad: e,
        }
    }

    fn still() -> HeadPose {
        HeadPose {
            pan: 0.0,
            tilt: 0.0,
            zoom: 1.0,
        }
    }

    #[test]
    fn pi_integrates_the_error_over_frame_periods() {
        let mut pi = Pi {
            kp: 0.5,
            ki_per_s: 2.0,
            period_s: 0.04,
            limits: [(-10.0, 10.0); 2],
            integral: [0.0; 2],
        };
        // A constant error e: after n arrivals u = kp e + ki n T e.
        let e = [0.1, -0.2];
        for n in 1..=10 {
            let u = pi
                .update(&arrival(Some(e), still(), still()))
                .unwrap()
                .unwrap();
            for axis in 0..2 {
                let want = 0.5 * e[axis] + 2.0 * n as f64 * 0.04 * e[axis];
                assert!((u[axis] - want).abs() < 1e-12, "n {n}: {u:?}");
            }
        }
        // A lost frame changes nothing.
        assert_eq!(pi.update(&arrival(None, still(), still())), Ok(None));
        assert!((pi.integral[0] - 10.0 * 0.04 * 0.1).abs() < 1e-12);
    }

    #[test]
    fn pi_stops_integrating_while_the_output_is_held_at_a_limit() {
        let mut pi = Pi {
            kp: 1.0,
            ki_per_s: 10.0,
            period_s: 0.1,
            limits: [(-1.0, 1.0); 2],
            integral: [0.0; 2],
        };
        // e = 0.5: u_free = 0.5 + 10 * 0.1 n 0.5 = 0.5 (1 + n): passes 1 at n = 2, is held
        // there, and the integral stays at its n = 1 value 0.05.
        for _ in 0..5 {
            pi.update(&arrival(Some([0.5, 0.0]), still(), still()))
                .unwrap();
        }
        assert!((pi.integral[0] - 0.05).abs() < 1e-12, "{:?}", pi.integral);
        let u = pi
            .update(&arrival(Some([-0.5, 0.0]), still(), still()))
            .unwrap()
            .unwrap();
        // back inside: -0.5 + 10 (0.05 - 0.05) = -0.5, no wound-up integral to unwind.
        assert!((u[0] + 0.5).abs() < 1e-12, "{u:?}");
    }

    #[test]
    fn paper_and_look_at_are_proportional_and_look_at_starts_from_the_capture_pose() {
        let at_capture = HeadPose {
            pan: 0.3,
            tilt: -0.2,
            zoom: 1.0,
        };
        let now = HeadPose {
            pan: -0.4,
            tilt: 0.6,
            zoom: 1.0,
        };
        let a = arrival(Some([0.1, 0.05]), at_capture, now);
        let u = Paper { kp: 2.0 }.update(&a).unwrap().unwrap();
        assert_eq!(u, [0.2, 0.1]);
        let u = LookAt { kp: 2.0 }.update(&a).unwrap().unwrap();
        assert!(
            (u[0] - 0.5).abs() < 1e-12 && (u[1] + 0.1).abs() < 1e-12,
            "{u:?}"
        );
        assert_eq!(
            LookAt { kp: 2.0 }.update(&arrival(None, at_capture, now)),
            Ok(None)
        );
    }

    /// The paper's axes, 25 frames/s, 1 ms steps, +-1 rad.
    fn context() -> LawContext {
        let axis = crate::analysis::InnerLoop {
            kc: 0.5,
            tc_s: 0.2,
            drive: crate::analysis::Drive::Pt1 { km: 1.0, tm_s: 1.0 },
        };
        LawContext {
            limits: [(-1.0, 1.0); 2],
            initial: [0.0; 2],
            frame_period_s: 0.04,
            dt_s: 1e-3,
            axes: [axis, axis],
        }
    }

    #[test]
    fn each_built_in_law_gives_the_analysis_its_own_linear_model() {
        let (mut spec, ctx) = (LawSpec::new("pi", 0.8), context());
        spec.ki_per_s = 0.3;
        PiKind.build(&spec, &ctx).unwrap();
        assert_eq!(
            PiKind.linear_model(&spec, AxisName::Tilt),
            Some(LinearLaw::Pi {
                kp: 0.8,
                ki_per_s: 0.3
            })
        );
        assert_eq!(
            PaperKind.linear_model(&LawSpec::new("paper", 0.8), AxisName::Pan),
            Some(LinearLaw::Paper { kp: 0.8 })
        );
        assert_eq!(
            LookAtKind.linear_model(&LawSpec::new("look_at", 0.8), AxisName::Pan),
            Some(LinearLaw::LookAt { kp: 0.8 })
        );
    }

    #[test]
    fn laws_without_parameters_refuse_params_and_an_integral_gain() {
        let ctx = context();
        for kind in [&PaperKind as &dyn LawKind, &LookAtKind] {
            let mut spec = LawSpec::new(kind.name(), 1.0);
            spec.params.insert("gain".into(), toml::Value::Float(2.0));
            let e = kind.build(&spec, &ctx).err().unwrap();
            assert_eq!(e.field, "params.gain");
            assert!(e.message.contains("takes no parameters"), "{}", e.message);
            let mut spec = LawSpec::new(kind.name(), 1.0);
            spec.ki_per_s = 0.5;
            let e = kind.build(&spec, &ctx).err().unwrap();
            assert_eq!(e.field, "ki_per_s");
            assert!(e.message.contains("law = \"pi\""), "{}", e.message);
        }
    }

    #[test]
    fn the_velocity_lag_of_the_paper_axis_is_its_integral_time_over_the_loop_gain() {
        // Gcl = (1 + Tc s) / (1 + (Tc + Tc/(Kc Km)) s + Tc Tm/(Kc Km) s^2): the lag is
        // d1 - n1 = Tc / (Kc Km) = 0.4 s
        let lag = velocity_lag_s(&context()).unwrap();
        for l in lag {
            assert!((l - 0.4).abs() < 1e-12, "{lag:?}");
        }
    }
}
