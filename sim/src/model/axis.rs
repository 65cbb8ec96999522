//! The head's axes: names, the inner PI loop and the drive it closes around, limits.

use serde::Serialize;

/// Which axis of the head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisName {
    Pan,
    Tilt,
    Zoom,
}

impl AxisName {
    pub const ALL: [AxisName; 3] = [AxisName::Pan, AxisName::Tilt, AxisName::Zoom];

    pub fn as_str(self) -> &'static str {
        match self {
            AxisName::Pan => "pan",
            AxisName::Tilt => "tilt",
            AxisName::Zoom => "zoom",
        }
    }
}

/// A name that is not an axis.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown axis `{0}` (known axes: pan, tilt, zoom)")]
pub struct UnknownAxis(pub String);

impl std::str::FromStr for AxisName {
    type Err = UnknownAxis;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        AxisName::ALL
            .into_iter()
            .find(|a| a.as_str() == s)
            .ok_or_else(|| UnknownAxis(s.to_string()))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axes {
    pub pan: Axis,
    pub tilt: Axis,
    pub zoom: Axis,
}

impl Axes {
    pub fn get(&self, name: AxisName) -> &Axis {
        match name {
            AxisName::Pan => &self.pan,
            AxisName::Tilt => &self.tilt,
            AxisName::Zoom => &self.zoom,
        }
    }
}

/// One axis in SI units: radians for pan/tilt, the zoom factor for zoom.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    /// PI gain `Kc`.
    pub kc: f64,
    /// PI integral time `Tc`, s.
    pub tc_s: f64,
    pub drive: Drive,
    /// Controller output limit (+-).
    pub u_max: f64,
    /// Conditional integration while the output or the axis is at a limit.
    pub anti_windup: bool,
    /// Position range.
    pub min: f64,
    pub max: f64,
    /// Rate limit, units per second.
    pub rate_max: f64,
    /// Starting position.
    pub initial: f64,
}

impl Default for Axis {
    /// The paper's axis: `Kc = 0.5`, `Tc = 0.2 s` around `P(s) = 1 / (1 + s)`, no limits,
    /// starting at 0.
    fn default() -> Self {
        Self {
            kc: 0.5,
            tc_s: 0.2,
            drive: Drive::default(),
            u_max: f64::INFINITY,
            anti_windup: true,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
            rate_max: f64::INFINITY,
            initial: 0.0,
        }
    }
}

/// The process an axis controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Drive {
    /// `P(s) = Km / (1 + Tm s)`.
    Pt1 { km: f64, tm_s: f64 },
    /// Armature-controlled DC motor with gearbox.
    DcMotor(DcMotor),
}

impl Default for Drive {
    /// The paper's process, `Km = 1`, `Tm = 1 s`.
    fn default() -> Self {
        Drive::Pt1 { km: 1.0, tm_s: 1.0 }
    }
}

/// Armature-controlled DC motor with gearbox and load-velocity feedback `kv`:
/// `L di/dt = V - R i - Ke w_m`, `J dw_m/dt = Kt i - b w_m`, load angle `theta_m / N`,
/// `V = Kc (e + (1/Tc) int e) - kv w_load`, voltage limited to `v_max`, current to `i_max_a`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DcMotor {
    /// Armature resistance, ohm.
    pub r_ohm: f64,
    /// Armature inductance, H.
    pub l_h: f64,
    /// Torque constant, N m/A.
    pub kt_nm_a: f64,
    /// Back-EMF constant, V s/rad.
    pub ke_v_s_rad: f64,
    /// Rotor + reflected inertia, kg m^2.
    pub j_kg_m2: f64,
    /// Viscous friction, N m s/rad (motor side).
    pub b_nm_s_rad: f64,
    /// Gear ratio (motor turns per load turn), > 0.
    pub gear_ratio: f64,
    /// Voltage limit, V (infinite: none).
    pub v_max: f64,
    /// Current limit, A (infinite: none).
    pub i_max_a: f64,
    /// Load-velocity feedback gain, V s/rad.
    pub kv: f64,
}

/// A motor parameter out of its range: the field and what is valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    pub field: &'static str,
    pub message: String,
}

impl DcMotor {
    /// The one range check of a motor (scenario validation and the analysis both use it).
    pub fn check(&self) -> std::result::Result<(), FieldError> {
        let fail = |field, what: &str, v: f64| {
            Err(FieldError {
                field,
                message: format!("must be {what}, got {}", super::fmt::short(v)),
            })
        };
        for (field, v) in [
            ("r_ohm", self.r_ohm),
            ("l_h", self.l_h),
            ("kt_nm_a", self.kt_nm_a),
            ("ke_v_s_rad", self.ke_v_s_rad),
            ("j_kg_m2", self.j_kg_m2),
            ("gear_ratio", self.gear_ratio),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return fail(field, "a finite number > 0", v);
            }
        }
        for (field, v) in [("b_nm_s_rad", self.b_nm_s_rad), ("kv", self.kv)] {
            if !(v >= 0.0 && v.is_finite()) {
                return fail(field, "a finite number >= 0", v);
            }
        }
        for (field, v) in [("v_max", self.v_max), ("i_max_a", self.i_max_a)] {
            if v.is_nan() || v <= 0.0 {
                return fail(field, "> 0 (or left out for no limit)", v);
            }
        }
        Ok(())
    }
}

impl Default for DcMotor {
    /// A small gearmotor (the one of `scenarios/evi_d70_dc_motor.toml`'s pan axis scale),
    /// without voltage or current limits.
    fn default() -> Self {
        Self {
            r_ohm: 2.0,
            l_h: 2e-3,
            kt_nm_a: 0.05,
            ke_v_s_rad: 0.05,
            j_kg_m2: 2e-5,
            b_nm_s_rad: 1e-5,
            gear_ratio: 50.0,
            v_max: f64::INFINITY,
            i_max_a: f64::INFINITY,
            kv: 0.0,
        }
    }
}

/// Inner position loop: PI `Kc (1 + Tc s)/(Tc s)` around the drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerLoop {
    /// Proportional gain.
    pub kc: f64,
    /// Integral time, s.
    pub tc_s: f64,
    /// Actuator.
    pub drive: Drive,
}

impl InnerLoop {
    /// The one range check of an inner loop, which the scenario's validation and the analysis
    /// both use: `kc`, `tc_s` and a PT1 drive's `km`, `tm_s` finite and > 0, a DC motor by
    /// [`DcMotor::check`] (its fields named `dc_motor.FIELD`).
    pub fn check(&self) -> std::result::Result<(), FieldError> {
        let positive = |field, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(FieldError {
                    field,
                    message: format!("must be a finite number > 0, got {}", super::fmt::short(v)),
                })
            }
        };
        positive("kc", self.kc)?;
        positive("tc_s", self.tc_s)?;
        match &self.drive {
            Drive::Pt1 { km, tm_s } => {
                positive("km", *km)?;
                positive("tm_s", *tm_s)
            }
            Drive::DcMotor(m) => m.check().map_err(|e| FieldError {
                field: motor_field(e.field),
                message: e.message,
            }),
        }
    }
}

/// A motor field's name inside an axis (`dc_motor.FIELD`).
fn motor_field(field: &'static str) -> &'static str {
    match field {
        "r_ohm" => "dc_motor.r_ohm",
        "l_h" => "dc_motor.l_h",
        "kt_nm_a" => "dc_motor.kt_nm_a",
        "ke_v_s_rad" => "dc_motor.ke_v_s_rad",
        "j_kg_m2" => "dc_motor.j_kg_m2",
        "gear_ratio" => "dc_motor.gear_ratio",
        "b_nm_s_rad" => "dc_motor.b_nm_s_rad",
        "kv" => "dc_motor.kv",
        "v_max" => "dc_motor.v_max",
        "i_max_a" => "dc_motor.i_max_a",
        _ => "dc_motor",
    }
}

impl Axis {
    /// The axis' inner loop (PI and drive), what the analysis and the laws model.
    pub fn inner_loop(&self) -> InnerLoop {
        InnerLoop {
            kc: self.kc,
            tc_s: self.tc_s,
            drive: self.drive,
        }
    }
}
