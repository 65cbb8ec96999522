//! Margins as a function of zoom and outer gain. Pixel errors become angles through a focal
//! length: calibrated once at zoom `z_cal`, a pixel error at zoom `z` reads `f(z)/f(z_cal) =
//! z / z_cal` times the true angle (focal length linear in zoom, small angles), so the
//! effective outer gain is `kp z / z_cal`; converted with the current focal length, the gain
//! does not depend on zoom.

use super::error::{check_delay, finite, AnalysisError, Refusal, Result};
use super::margins::{all_margins, critical_delay};
use super::model::LoopModel;

/// How the measured pixel error is turned into an angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PixelToAngle {
    /// One focal length, the one at zoom `z_cal`.
    CalibratedAt {
        /// Zoom (focal-length multiple) of the calibration.
        z_cal: f64,
    },
    /// The focal length of the current zoom: exact, zoom-independent loop gain.
    CurrentFocal,
}

impl PixelToAngle {
    /// Factor on the measured error at zoom `z`.
    pub fn error_scale(&self, z: f64) -> Result<f64> {
        finite("zoom", z)?;
        if z <= 0.0 {
            return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
                what: "zoom",
                unit: "",
                value: z,
            }));
        }
        match *self {
            PixelToAngle::CalibratedAt { z_cal } => {
                finite("calibration zoom", z_cal)?;
                if z_cal <= 0.0 {
                    return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
                        what: "calibration zoom",
                        unit: "",
                        value: z_cal,
                    }));
                }
                Ok(z / z_cal)
            }
            PixelToAngle::CurrentFocal => Ok(1.0),
        }
    }
}

/// One cell of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoomKpRow {
    /// Zoom.
    pub zoom: f64,
    /// Outer gain as configured.
    pub kp: f64,
    /// Factor on the measured error at this zoom.
    pub error_scale: f64,
    /// Gain margin at the analysed delay, dB (`None` = infinite).
    pub gain_margin_db: Option<f64>,
    /// Phase margin at the analysed delay, deg (`None` = infinite).
    pub phase_margin_deg: Option<f64>,
    /// Extra delay tolerated beyond the analysed one, s (0 if unstable; infinite if none).
    pub delay_margin_s: f64,
    /// Largest total delay for stability, s (`None` = any delay).
    pub critical_delay_s: Option<f64>,
    /// Closed-loop stable at the analysed delay.
    pub stable: bool,
}

/// The zoom x kp grid of margins.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoomKpTable {
    /// Delay the margins refer to, s.
    pub tau: f64,
    /// Rows, zoom-major in the order given.
    pub rows: Vec<ZoomKpRow>,
    /// Human-readable remarks (e.g. that zoom does not matter).
    pub notes: Vec<String>,
}

/// Margins of `model` (its kp replaced by each of `kps`, its error scale by the zoom's) at
/// delay `tau` for every zoom in `zooms`.
pub fn zoom_kp_table(
    model: &LoopModel,
    tau: f64,
    zooms: &[f64],
    kps: &[f64],
    mode: PixelToAngle,
) -> Result<ZoomKpTable> {
    check_delay(tau)?;
    let mut rows = Vec::with_capacity(zooms.len() * kps.len());
    for &z in zooms {
        let scale = mode.error_scale(z)?;
        for &kp in kps {
            finite("kp", kp)?;
            let mut m = model.with_kp(kp);
            m.error_scale = scale;
            let g0 = m.open_loop()?;
            let am = all_margins(&g0, tau)?;
            rows.push(ZoomKpRow {
                zoom: z,
                kp,
                error_scale: scale,
                gain_margin_db: am.gain_margin_db(),
                phase_margin_deg: am.phase_margin_deg,
                delay_margin_s: am.delay_margin_s,
                critical_delay_s: critical_delay(&g0)?,
                stable: am.stable,
            });
        }
    }
    let mut notes = Vec::new();
    match mode {
        PixelToAngle::CurrentFocal => notes.push(
            "pixel_to_angle = current_focal: the loop gain does not depend on zoom, rows differ \
             only in kp"
                .to_string(),
        ),
        PixelToAngle::CalibratedAt { z_cal } => notes.push(format!(
            "pixel_to_angle calibrated at zoom {z_cal}: effective gain kp * z / {z_cal}"
        )),
    }
    Ok(ZoomKpTable { tau, rows, notes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrated_gain_scales_with_zoom() {
        let m = LoopModel::paper_reference();
        let t = zoom_kp_table(
            &m,
            0.1,
            &[1.0, 2.0],
            &[0.5, 1.0],
            PixelToAngle::CalibratedAt { z_cal: 1.0 },
        )
        .unwrap();
        assert_eq!(t.rows.len(), 4);
        // zoom 2, kp 0.5 is the same loop as zoom 1, kp 1
        assert_eq!(t.rows[2].gain_margin_db, t.rows[1].gain_margin_db);
        assert_eq!(format!("{:.1}", t.rows[1].gain_margin_db.unwrap()), "27.8");
        // doubling the gain costs 6.02 dB of gain margin
        let d = t.rows[1].gain_margin_db.unwrap() - t.rows[3].gain_margin_db.unwrap();
        assert!((d - 20.0 * 2f64.log10()).abs() < 1e-9);
        let cf = zoom_kp_table(&m, 0.1, &[1.0, 4.0], &[1.0], PixelToAngle::CurrentFocal).unwrap();
        assert_eq!(cf.rows[0].gain_margin_db, cf.rows[1].gain_margin_db);
        assert!(cf.notes[0].contains("does not depend on zoom"));
        assert!(zoom_kp_table(&m, 0.1, &[0.0], &[1.0], PixelToAngle::CurrentFocal).is_err());
    }
}
