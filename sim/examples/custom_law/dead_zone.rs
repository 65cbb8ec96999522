//! A law written outside the `sim` crate: `look_at` with a dead zone. Errors smaller than
//! `dead_zone_deg` leave the setpoints alone, so the head does not chase pixel noise. It is
//! nonlinear, so it tells the analysis it has no linear model.

use sim::control::{Arrival, Law, LawContext, LawError, LawKind, LawOutput, LawSpec};

/// The law's state: its gain and the dead zone, rad.
pub struct DeadZone {
    kp: f64,
    dead_zone_rad: f64,
}

impl Law for DeadZone {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let Some(e) = a.error_rad else {
            return Ok(None);
        };
        if e[0].hypot(e[1]) < self.dead_zone_rad {
            return Ok(None);
        }
        let at = [a.pose_at_capture.pan, a.pose_at_capture.tilt];
        Ok(Some([at[0] + self.kp * e[0], at[1] + self.kp * e[1]]))
    }
}

/// The kind a scenario names with `law = "dead_zone"`.
pub struct DeadZoneKind;

impl LawKind for DeadZoneKind {
    fn name(&self) -> &'static str {
        "dead_zone"
    }
    fn summary(&self) -> &'static str {
        "look_at that ignores errors below [outer.params] dead_zone_deg"
    }
    fn build(&self, spec: &LawSpec, _ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Params {
            dead_zone_deg: f64,
        }
        let p: Params = sim::control::parse_params(&spec.params)?;
        if !(p.dead_zone_deg >= 0.0 && p.dead_zone_deg < 90.0) {
            return Err(LawError::new(
                "params.dead_zone_deg",
                format!("must be in [0, 90) degrees, got {}", p.dead_zone_deg),
            ));
        }
        Ok(Box::new(DeadZone {
            kp: spec.kp,
            dead_zone_rad: p.dead_zone_deg.to_radians(),
        }))
    }
}
