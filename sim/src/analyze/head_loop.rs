//! Which of a head's loops an analysis looks at (`avsim analyze --camera`, `--axis vergence`):
//! one camera of an independent head (its own axes), a vergence head's version or vergence
//! loop, and what the one-axis linear model leaves out of how the head couples its axes.

use super::request::{AnalyzeRequest, HeadLoopLabel, RequestError, RequestInput};
use crate::analysis::error::AnalysisError;
use crate::model::{HeadLayout, ZoomModeKind};
use crate::scenario::Scenario;

/// The cameras `--camera` names.
pub const CAMERAS: [&str; 2] = ["left", "right"];

/// The axis name of a vergence head's vergence loop.
pub const VERGENCE_AXIS: &str = "vergence";

/// One loop of a head, ready for [`AnalyzeRequest`]: the scenario with that loop's axes as its
/// `axes`, the axis to analyse on it, and how the report names it.
#[derive(Debug, Clone)]
pub struct HeadLoop {
    pub scenario: Scenario,
    /// The axis of `scenario` analysed (`pan` for the vergence loop).
    pub axis: String,
    label: Option<HeadLoopLabel>,
}

impl HeadLoop {
    /// Names the request's report after this loop (camera, axis) and adds its notes.
    pub fn label<'a>(&self, mut request: AnalyzeRequest<'a>) -> AnalyzeRequest<'a> {
        request.head_loop = self.label.clone();
        request
    }
}

fn refuse(input: RequestInput, message: String) -> RequestError {
    RequestError {
        input,
        error: AnalysisError::NotOnThisHead(message),
    }
}

/// The loop of camera `camera` (`left` by default) and axis `axis` of `sc`'s head.
pub fn head_loop(
    sc: &Scenario,
    camera: Option<&str>,
    axis: &str,
) -> Result<HeadLoop, RequestError> {
    let index = match camera {
        None => 0,
        Some(name) => CAMERAS.iter().position(|c| *c == name).ok_or_else(|| {
            refuse(
                RequestInput::Camera,
                format!("unknown camera `{name}` (known cameras: left, right)"),
            )
        })?,
    };
    let vergence = axis == VERGENCE_AXIS;
    let head_kind = match sc.layout {
        HeadLayout::Shared => "shared",
        HeadLayout::Independent(_) => "independent",
        HeadLayout::Vergence { .. } => "vergence",
    };
    if vergence && !matches!(sc.layout, HeadLayout::Vergence { .. }) {
        return Err(refuse(
            RequestInput::Axis,
            format!(
                "axis `vergence` is a vergence head's loop (head.kind = \"vergence\"); this head \
                 is {head_kind} (known axes: pan, tilt, zoom)"
            ),
        ));
    }
    let mut scenario = sc.clone();
    let mut notes = Vec::new();
    let camera_name = CAMERAS[index];
    let mut label_axis = None;
    match &sc.layout {
        HeadLayout::Shared => {
            if camera.is_some() {
                notes.push(
                    "a shared head's two cameras move as one: --camera left and right analyse \
                     the same loop"
                        .to_string(),
                );
            }
        }
        HeadLayout::Independent(units) => {
            scenario.axes = units[index].axes.clone();
            notes.push(format!(
                "camera {camera_name}: its own axes ([cameras.{camera_name}.axes] over [axes.*]) \
                 and its own law on its own image; the other camera's loop does not enter it"
            ));
        }
        HeadLayout::Vergence { .. } => {
            if vergence {
                scenario.axes = sc.law_axes(1);
                label_axis = Some(VERGENCE_AXIS);
            }
            notes.extend(vergence_notes(axis, camera.is_some()));
        }
    }
    if !sc.layout.is_shared() && sc.outer.zoom.mode == ZoomModeKind::Depth {
        notes.push(
            "zoom = depth follows the pair's stereo depth, which both cameras' poses set: the \
             analysis holds the zoom at its initial value and ignores that coupling (the zoom \
             x kp table gives the margins at other zooms)"
                .to_string(),
        );
    }
    let two_cameras = !sc.layout.is_shared();
    let label = (two_cameras || camera.is_some()).then(|| HeadLoopLabel {
        camera: two_cameras.then_some(camera_name),
        axis: label_axis,
        notes,
    });
    Ok(HeadLoop {
        scenario,
        axis: if vergence { "pan".into() } else { axis.into() },
        label,
    })
}

/// What the one-axis model of a vergence head's loop `axis` leaves out (`camera_named`: the
/// user asked for a camera, which changes nothing on this head).
fn vergence_notes(axis: &str, camera_named: bool) -> Vec<String> {
    let own = match axis {
        VERGENCE_AXIS => {
            "vergence: the half-vergence loop, (pan_left - pan_right) / 2, driven by half the \
             real images' disparity through the scenario's law and the pan axis model; the two \
             pans are alike, so version and vergence decouple exactly in the linear model \
             (ignored: each pan's limits, which act on version plus or minus half-vergence)"
        }
        "pan" => {
            "pan of a vergence head: the version loop, (pan_left + pan_right) / 2 on the \
             cyclopean error (--axis vergence for the vergence loop)"
        }
        "tilt" => {
            "tilt of a vergence head: the bar's one tilt, driven by the cyclopean error (the \
             mean of the two images' rows)"
        }
        _ => "zoom of a vergence head: one zoom for both cameras",
    };
    let mut notes = vec![own.to_string()];
    if camera_named {
        notes.push(
            "a vergence head's cameras share the tilt and the zoom and their pans are alike: \
             --camera left and right analyse the same loops"
                .to_string(),
        );
    }
    notes
}
