//! The linear model of one axis loop: inner PI + drive (PT1 or DC motor) closed into Gcl,
//! and the outer law acting on the delayed camera measurement.

use super::error::{check_delay, finite, AnalysisError, Refusal, Result, Uncovered};
use super::poly::Poly;
use super::ss::StateSpace;
use super::tf::Tf;
use crate::model::{
    Axes, AxisName, DcMotor, Drive, InnerLoop, LinearLaw, Outer, PixelToAngleKind, ZoomModeKind,
};
use nalgebra::{DMatrix, RowDVector};
use vision::camera::Intrinsics;

/// One axis loop. `error_scale` multiplies the measured error (zoom-dependent pixel-to-angle
/// calibration: `z / z_cal`, or 1 when the current focal length is used).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopModel {
    /// Inner loop.
    pub inner: InnerLoop,
    /// Outer law.
    pub outer: LinearLaw,
    /// Factor on the measured error, > 0.
    pub error_scale: f64,
}

fn positive(what: &'static str, v: f64) -> Result<f64> {
    finite(what, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(AnalysisError::InvalidInput(Refusal::NotPositive {
            what,
            unit: "",
            value: v,
        }))
    }
}

impl InnerLoop {
    /// Checks every parameter by the model's one check ([`InnerLoop::check`], the
    /// scenario's rules).
    pub fn validate(&self) -> Result<()> {
        self.check().map_err(AnalysisError::InnerLoop)
    }

    /// PI controller `Kc (Tc s + 1)/(Tc s)`.
    pub fn controller(&self) -> Tf {
        Tf {
            num: Poly::from_trusted(vec![self.kc, self.kc * self.tc_s]),
            den: Poly::from_trusted(vec![0.0, self.tc_s]),
        }
    }

    /// Drive from controller output to axis position, velocity feedback already closed.
    pub fn plant(&self) -> Result<Tf> {
        match self.drive {
            Drive::Pt1 { km, tm_s } => Tf::new(
                Poly::from_trusted(vec![km]),
                Poly::from_trusted(vec![1.0, tm_s]),
            ),
            Drive::DcMotor(m) => {
                let DcMotor {
                    r_ohm,
                    l_h,
                    ke_v_s_rad: ke,
                    kt_nm_a: kt,
                    j_kg_m2: j,
                    b_nm_s_rad: b,
                    gear_ratio: n,
                    kv,
                    ..
                } = m;
                // theta_load / V = Kt / (N s ((L s + R)(J s + b) + Kt Ke))
                let elec = Poly::from_trusted(vec![r_ohm, l_h]);
                let mech = Poly::from_trusted(vec![b, j]);
                let core = elec.mul(&mech).add(&Poly::constant(kt * ke));
                let pv = Tf::new(
                    Poly::constant(kt),
                    core.mul(&Poly::from_trusted(vec![0.0, n])),
                )?;
                // V = R e - kv s theta_load  =>  theta = Pv/(1 + kv s Pv) (R e)
                let vel = Tf::new(Poly::from_trusted(vec![0.0, kv]), Poly::constant(1.0))?;
                pv.feedback(&vel)
            }
        }
    }

    /// Inner closed loop `Gcl = R P / (1 + R P)` from setpoint to axis position.
    pub fn closed_loop(&self) -> Result<Tf> {
        self.validate()?;
        self.controller().series(&self.plant()?).feedback_unity()
    }

    /// State-space of Gcl in physical coordinates (better conditioned than a companion form
    /// when electrical and mechanical time constants differ by decades). States:
    /// PT1 `[y, int e]`; DC motor `[i, w_m, theta_m, int e]`.
    pub fn state_space(&self) -> Result<StateSpace> {
        self.validate()?;
        let (kc, tc) = (self.kc, self.tc_s);
        match self.drive {
            Drive::Pt1 { km, tm_s } => {
                // y' = (km kc (u - y + xi/tc) - y)/tm, xi' = u - y
                let a = DMatrix::from_row_slice(
                    2,
                    2,
                    &[-(km * kc + 1.0) / tm_s, km * kc / (tc * tm_s), -1.0, 0.0],
                );
                let b = DMatrix::from_row_slice(2, 1, &[km * kc / tm_s, 1.0]);
                StateSpace::new(
                    a,
                    b,
                    RowDVector::from_row_slice(&[1.0, 0.0]),
                    RowDVector::zeros(1),
                )
            }
            Drive::DcMotor(m) => {
                let DcMotor {
                    r_ohm,
                    l_h,
                    ke_v_s_rad: ke,
                    kt_nm_a: kt,
                    j_kg_m2: j,
                    b_nm_s_rad: b,
                    gear_ratio: n,
                    kv,
                    ..
                } = m;
                // V = kc (u - th/n + xi/tc) - kv w/n
                let a = DMatrix::from_row_slice(
                    4,
                    4,
                    &[
                        -r_ohm / l_h,
                        -(ke + kv / n) / l_h,
                        -kc / (n * l_h),
                        kc / (tc * l_h),
                        kt / j,
                        -b / j,
                        0.0,
                        0.0,
                        0.0,
                        1.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        -1.0 / n,
                        0.0,
                    ],
                );
                let bm = DMatrix::from_row_slice(4, 1, &[kc / l_h, 0.0, 0.0, 1.0]);
                StateSpace::new(
                    a,
                    bm,
                    RowDVector::from_row_slice(&[0.0, 0.0, 1.0 / n, 0.0]),
                    RowDVector::zeros(1),
                )
            }
        }
    }
}

impl LinearLaw {
    /// Checks the gains.
    pub fn validate(&self) -> Result<()> {
        match *self {
            LinearLaw::Paper { kp } | LinearLaw::LookAt { kp } => {
                finite("outer kp", kp)?;
            }
            LinearLaw::Pi { kp, ki_per_s } => {
                finite("outer kp", kp)?;
                finite("outer ki_per_s", ki_per_s)?;
            }
            LinearLaw::Smith {
                kp,
                ki_per_s,
                model_gain_factor,
                assumed_delay_s,
            } => {
                finite("outer kp", kp)?;
                finite("outer ki_per_s", ki_per_s)?;
                positive("smith model_gain_factor", model_gain_factor)?;
                if let Some(d) = assumed_delay_s {
                    check_delay(d)?;
                }
            }
        }
        Ok(())
    }
}

impl LoopModel {
    /// Validated model.
    pub fn new(inner: InnerLoop, outer: LinearLaw, error_scale: f64) -> Result<Self> {
        inner.validate()?;
        outer.validate()?;
        positive("error scale", error_scale)?;
        Ok(Self {
            inner,
            outer,
            error_scale,
        })
    }

    /// The paper's reference loop: Kc Km = 0.5 (Kc = 0.5, Km = 1), Tc = 0.2 s, Tm = 1 s, kp = 1.
    pub fn paper_reference() -> Self {
        Self {
            inner: InnerLoop {
                kc: 0.5,
                tc_s: 0.2,
                drive: Drive::Pt1 { km: 1.0, tm_s: 1.0 },
            },
            outer: LinearLaw::Paper { kp: 1.0 },
            error_scale: 1.0,
        }
    }

    /// The loop of one axis of a validated model, linearised at zoom `zoom`: output, rate,
    /// voltage and current limits are ignored. Pan and tilt use the outer law's linear form
    /// with the error scale of the pixel-to-angle conversion at that zoom; zoom uses the
    /// `look_at` structure with `outer.zoom.kp` (and is not covered when zoom control is off).
    pub fn of_axis(
        axes: &Axes,
        outer: &Outer,
        intrinsics: &Intrinsics,
        axis: AxisName,
        zoom: f64,
    ) -> Result<Self> {
        let inner = axes.get(axis).inner_loop();
        let (law, scale) = match axis {
            AxisName::Zoom => {
                if outer.zoom.mode == ZoomModeKind::Off {
                    return Err(AnalysisError::LoopNotCovered(Uncovered::ZoomOff));
                }
                // setpoint = zoom at capture + kz (desired - zoom at capture): look_at
                (LinearLaw::LookAt { kp: outer.zoom.kp }, 1.0)
            }
            AxisName::Pan | AxisName::Tilt => {
                // The law's kind says what its linear form is; one without any is not analysed.
                let law = outer.linear[(axis == AxisName::Tilt) as usize].ok_or_else(|| {
                    AnalysisError::LoopNotCovered(Uncovered::NoLinearModel {
                        law: outer.law.kind.clone(),
                    })
                })?;
                let scale = pixel_error_scale(outer, intrinsics, zoom)?;
                if outer.law.predictor.is_active() && scale != 1.0 {
                    return Err(AnalysisError::LoopNotCovered(
                        Uncovered::PredictorCalibrated,
                    ));
                }
                (law, scale)
            }
        };
        Self::new(inner, law, scale)
    }

    /// Same model with another outer gain `kp` (other parameters unchanged).
    pub fn with_kp(&self, kp: f64) -> Self {
        let mut m = self.clone();
        m.outer = match m.outer {
            LinearLaw::Paper { .. } => LinearLaw::Paper { kp },
            LinearLaw::LookAt { .. } => LinearLaw::LookAt { kp },
            LinearLaw::Pi { ki_per_s, .. } => LinearLaw::Pi { kp, ki_per_s },
            LinearLaw::Smith {
                ki_per_s,
                model_gain_factor,
                assumed_delay_s,
                ..
            } => LinearLaw::Smith {
                kp,
                ki_per_s,
                model_gain_factor,
                assumed_delay_s,
            },
        };
        m
    }

    /// Outer feedback path `Cf(s)` acting on the delayed axis position: the open loop is
    /// `Cf Gcl e^{-s tau}`. Paper `kp s`, look_at `kp s - 1`, PI `(kp + ki/s) s`.
    pub fn feedback_controller(&self) -> Tf {
        let s = self.error_scale;
        match self.outer {
            LinearLaw::Paper { kp } => Tf::gain(kp * s),
            LinearLaw::LookAt { kp } => Tf::gain(kp * s - 1.0),
            LinearLaw::Pi { kp, ki_per_s } => Tf {
                num: Poly::from_trusted(vec![ki_per_s * s, kp * s]),
                den: Poly::from_trusted(vec![0.0, 1.0]),
            },
            LinearLaw::Smith { .. } => self.smith_primary().scale(s),
        }
    }

    /// The Smith predictor's controller `C(s) = kp + ki/s` (unscaled); for other laws
    /// their proportional gain.
    pub fn smith_primary(&self) -> Tf {
        match self.outer {
            LinearLaw::Smith { kp, ki_per_s, .. } if ki_per_s != 0.0 => Tf {
                num: Poly::from_trusted(vec![ki_per_s, kp]),
                den: Poly::from_trusted(vec![0.0, 1.0]),
            },
            o => Tf::gain(o.kp()),
        }
    }

    /// Reference path `Cr(s)` acting on the delayed reference: `y/r = Cr Gcl e^{-s tau} /
    /// (1 + Cf Gcl e^{-s tau})`.
    pub fn reference_controller(&self) -> Tf {
        let s = self.error_scale;
        match self.outer {
            LinearLaw::Paper { kp } | LinearLaw::LookAt { kp } => Tf::gain(kp * s),
            LinearLaw::Pi { .. } | LinearLaw::Smith { .. } => self.feedback_controller(),
        }
    }

    /// Delay-free part `G0 = Cf Gcl` of the open loop `L = G0 e^{-s tau}`.
    ///
    /// For the Smith predictor with its model delay following the loop's (`tau_m = tau`),
    /// the characteristic `1 + k C Gcl + (s_e - k) C Gcl e^{-s tau}` is again of this form
    /// with `G0 = (s_e - k) C Gcl / (1 + k C Gcl)` (`s_e`: the error scale); it is zero for a
    /// matched model (`k = s_e`), whose characteristic has no delay. A fixed model delay is
    /// in [`super::smith`].
    pub fn open_loop(&self) -> Result<Tf> {
        let gcl = self.inner.closed_loop()?;
        if let LinearLaw::Smith {
            model_gain_factor: k,
            ..
        } = self.outer
        {
            // (s_e - k) Nc Ng / (Dc Dg + k Nc Ng), no common factor introduced
            let cg = self.smith_primary().series(&gcl);
            let num = cg.num.scale(self.error_scale - k);
            let den = cg.den.add(&cg.num.scale(k));
            return Tf::new(num, den);
        }
        Ok(self.feedback_controller().series(&gcl))
    }

    /// DC gain from reference to output of the closed loop (the step's final value):
    /// `Cr(0) Gcl(0) / (1 + Cf(0) Gcl(0))`, 1 with an integrating outer law.
    pub fn closed_loop_dc_gain(&self) -> Result<f64> {
        let gcl0 = self.inner.closed_loop()?.dc_gain();
        Ok(match self.outer {
            LinearLaw::Pi { ki_per_s, .. } | LinearLaw::Smith { ki_per_s, .. }
                if ki_per_s != 0.0 =>
            {
                1.0
            }
            LinearLaw::Smith { .. } => {
                // y/r = s C Gcl e^{-s tau} / (1 + k C Gcl + (s - k) C Gcl e^{-s tau}) at s = 0
                let c = self.smith_primary().dc_gain() * self.error_scale * gcl0;
                c / (1.0 + c)
            }
            _ => {
                let cr = self.reference_controller().dc_gain();
                let cf = self.feedback_controller().dc_gain();
                cr * gcl0 / (1.0 + cf * gcl0)
            }
        })
    }
}

/// Factor by which the measured angle exceeds the true one at zoom `zoom`: the ratio of the
/// focal length in use to the one the pixel error is divided by (small angles).
pub fn pixel_error_scale(outer: &Outer, k: &Intrinsics, zoom: f64) -> Result<f64> {
    finite("zoom", zoom)?;
    Ok(match outer.pixel_to_angle {
        PixelToAngleKind::CurrentFocal => 1.0,
        PixelToAngleKind::Calibrated => k.focal_px(zoom) / k.focal_px(outer.calibration_zoom),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn dc_inner() -> InnerLoop {
        InnerLoop {
            kc: 8.0,
            tc_s: 0.3,
            drive: Drive::DcMotor(DcMotor {
                kv: 0.5,
                ..DcMotor::default()
            }),
        }
    }

    #[test]
    fn state_space_matches_transfer_function() {
        for inner in [LoopModel::paper_reference().inner, dc_inner()] {
            let tf = inner.closed_loop().unwrap();
            let ss = inner.state_space().unwrap();
            for w in [0.01, 0.5, 3.0, 40.0, 900.0] {
                let a = tf.freq(w);
                let b = ss.freq(0, w).unwrap();
                assert!(
                    (a - b).norm() < 1e-9 * (1.0 + a.norm()),
                    "w={w}: {a} vs {b}"
                );
            }
            assert!((tf.dc_gain() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn laws_and_axis_names() {
        let m = LoopModel::paper_reference();
        assert!((m.closed_loop_dc_gain().unwrap() - 0.5).abs() < 1e-15);
        let mut la = m.clone();
        la.outer = LinearLaw::LookAt { kp: 1.0 };
        // kp = 1 look_at: no feedback at all, u = r
        assert!(la.open_loop().unwrap().num.is_zero());
        assert!((la.closed_loop_dc_gain().unwrap() - 1.0).abs() < 1e-15);
        let mut pi = m.clone();
        pi.outer = LinearLaw::Pi {
            kp: 0.5,
            ki_per_s: 0.2,
        };
        assert!(pi.open_loop().unwrap().dc_gain().is_infinite());
        assert_eq!("tilt".parse::<AxisName>(), Ok(AxisName::Tilt));
        assert_eq!(
            "roll".parse::<AxisName>().map_err(AnalysisError::from),
            Err(AnalysisError::UnknownAxis(crate::model::UnknownAxis(
                "roll".into()
            )))
        );
        assert!(LoopModel::new(m.inner, LinearLaw::Paper { kp: f64::NAN }, 1.0).is_err());
        assert!(LoopModel::new(m.inner, m.outer, 0.0).is_err());
        let mut bad = m.inner;
        bad.tc_s = -1.0;
        assert!(bad.closed_loop().is_err());
    }

    fn scenario(name: &str) -> Scenario {
        let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        Scenario::load(std::path::Path::new(&path), &[]).unwrap()
    }

    #[test]
    fn from_paper_scenario() {
        let sc = scenario("paper_step.toml");
        let m = sc.loop_model(AxisName::Pan).unwrap();
        assert_eq!(m, LoopModel::paper_reference());
        assert!(matches!(
            sc.loop_model(AxisName::Zoom),
            Err(AnalysisError::LoopNotCovered(_))
        ));
    }

    #[test]
    fn from_dc_motor_scenario() {
        let sc = scenario("evi_d70_dc_motor.toml");
        for axis in [AxisName::Pan, AxisName::Tilt] {
            let m = sc.loop_model(axis).unwrap();
            assert!(matches!(m.inner.drive, Drive::DcMotor { .. }));
            assert!((m.inner.closed_loop().unwrap().dc_gain() - 1.0).abs() < 1e-9);
        }
    }
}
