//! The one place where a raw scenario file becomes a [`Scenario`]: ranges checked, units
//! converted to SI, defaults resolved.

use super::load::{Override, ScenarioSource};
use super::raw::{self, AxisFile, DriveKind, LatencyKind, ScenarioFile, TrajectoryFile};
use super::*;
use crate::fmt::short;
use crate::model::log::{Log, StabilityRules, MAX_EYE_WIDTH_PX, MIN_EYE_WIDTH_PX};
use crate::model::timebase::MAX_STEPS;
use crate::model::{CameraUnit, HeadLayout, Horizon, InnerLoop, PredictorKind, PredictorSpec};
use crate::trajectory::{omega_from_period, Trajectory, WORLD_LIMIT_M};
use nalgebra::{Point3, Vector3};
use vision::camera::{Intrinsics, StereoRig};

impl ScenarioSource {
    /// Applies overrides and validates.
    pub fn build(&self, overrides: &[Override]) -> Result<Scenario> {
        self.build_with(overrides, true)
    }

    /// [`Self::build`], optionally without trying every `[monte_carlo]` key on the scenario:
    /// that check builds the scenario once per key, so a batch does it once, not per run (and
    /// the check itself builds without it).
    pub(crate) fn build_with(
        &self,
        overrides: &[Override],
        check_monte_carlo_keys: bool,
    ) -> Result<Scenario> {
        let raw = self.raw_with(overrides)?;
        validate(raw, self, overrides, check_monte_carlo_keys)
    }
}

/// Collects the context needed to turn a bad value into a located error.
struct Checker<'a> {
    source: &'a ScenarioSource,
    overrides: &'a [Override],
}

type Result<T> = std::result::Result<T, ScenarioError>;

impl Checker<'_> {
    /// Whether a `--set` gave `key` itself.
    fn overridden(&self, key: &str) -> bool {
        self.overrides.iter().any(|o| o.key == key)
    }

    fn fail<T>(&self, key: &str, message: impl Into<String>) -> Result<T> {
        Err(self.source.invalid(self.overrides, key, message.into()))
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            self.fail(key, format!("must be a finite number, got {}", short(v)))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            self.fail(
                key,
                format!("must be a finite number > 0, got {}", short(v)),
            )
        }
    }

    /// Positive, infinity allowed (limits default to "none").
    fn positive_or_inf(&self, key: &str, v: f64) -> Result<f64> {
        if v > 0.0 {
            Ok(v)
        } else {
            self.fail(
                key,
                format!("must be > 0 (or left out for no limit), got {}", short(v)),
            )
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<f64> {
        if v >= 0.0 && v.is_finite() {
            Ok(v)
        } else {
            self.fail(
                key,
                format!("must be a finite number >= 0, got {}", short(v)),
            )
        }
    }

    fn required<T: Copy>(&self, key: &str, v: Option<T>, why: &str) -> Result<T> {
        match v {
            Some(v) => Ok(v),
            None => self.fail(key, format!("is required {why}")),
        }
    }

    fn absent<T>(&self, key: &str, v: &Option<T>, why: &str) -> Result<()> {
        match v {
            Some(_) => self.fail(key, format!("does not apply {why}; remove it")),
            None => Ok(()),
        }
    }

    fn point(&self, key: &str, p: [f64; 3]) -> Result<Point3<f64>> {
        for (i, v) in p.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *v)?;
        }
        Ok(Point3::from(p))
    }
}

pub(super) fn validate(
    raw: ScenarioFile,
    source: &ScenarioSource,
    overrides: &[Override],
    check_monte_carlo_keys: bool,
) -> Result<Scenario> {
    let c = Checker { source, overrides };
    let (duration_s, dt_s) = time_grid(&c, &raw)?;
    let camera = camera(&c, &raw.camera, dt_s)?;
    let axes = Axes {
        pan: axis(&c, "axes.pan", &raw.axes.pan, AxisName::Pan)?,
        tilt: axis(&c, "axes.tilt", &raw.axes.tilt, AxisName::Tilt)?,
        zoom: axis(&c, "axes.zoom", &raw.axes.zoom, AxisName::Zoom)?,
    };
    let outer = outer(&c, &raw.outer, &axes, &camera, dt_s)?;
    let layout = head_layout(&c, &raw)?;
    let latency = latency(&c, &raw.latency, source.path())?;
    trace_length(&c, &latency, duration_s, dt_s, camera.frame_period_s())?;
    let head_position_m = c.point("head.position_m", raw.head.position_m)?;
    let object = Object {
        radius_m: c.positive("object.radius_m", raw.object.radius_m)?,
        trajectory: trajectory(
            &c,
            &raw.object.trajectory,
            head_position_m,
            duration_s,
            raw.seed,
        )?,
    };
    let mut rig = camera.rig;
    rig.head_position = head_position_m;
    let head = layout.head(&rig);
    let (scene, vision_stages) = rendering(&c, &raw, &camera, &latency, object.radius_m, &head)?;
    check_log(&c, &raw)?;
    check_stability(&c, &raw)?;
    let monte_carlo = match &raw.monte_carlo {
        Some(f) => Some(monte_carlo(&c, f, check_monte_carlo_keys)?),
        None => None,
    };
    let name = raw.name.clone().unwrap_or_else(|| {
        source
            .path()
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into())
    });
    let hash = format!(
        "{:016x}",
        fnv1a(serde_json::to_string(&raw).unwrap_or_default().as_bytes())
    );
    Ok(Scenario {
        name,
        duration_s,
        dt_s,
        seed: raw.seed,
        head_position_m,
        axes,
        layout,
        outer,
        latency,
        camera,
        scene,
        vision_stages,
        stage_registry: source.stage_registry().clone(),
        object,
        log: Log {
            every_n_steps: raw.log.every_n_steps,
            plots: raw.log.plots,
            animation: raw.log.animation,
            animation_every_n_frames: raw.log.animation_every_n_frames,
            animation_width_px: raw.log.animation_width_px,
            animation_max_frames: raw.log.animation_max_frames,
        },
        stability: StabilityRules {
            growth_per_s: raw.stability.growth_per_s,
            settle_tol_rad: raw.stability.settle_tol_deg.to_radians(),
            saturation_fraction: raw.stability.saturation_fraction,
            lost_fraction: raw.stability.lost_fraction,
        },
        monte_carlo,
        hash,
        resolved: raw,
        source_path: source.path().to_path_buf(),
    })
}

/// `duration_s` and `dt_s`: positive, the step no longer than the run, and not more than
/// [`MAX_STEPS`] steps (blaming the key a `--set` changed).
fn time_grid(c: &Checker, raw: &ScenarioFile) -> Result<(f64, f64)> {
    let duration_s = c.positive("duration_s", raw.duration_s)?;
    let dt_s = c.positive("dt_s", raw.dt_s)?;
    if dt_s > duration_s {
        return c.fail(
            "dt_s",
            format!("must not exceed duration_s ({duration_s} s), got {dt_s}"),
        );
    }
    let steps = (duration_s / dt_s).round();
    if steps > MAX_STEPS as f64 {
        // Blame the one of the two that a `--set` changed, if only one was.
        let key = if c.overridden("dt_s") && !c.overridden("duration_s") {
            "dt_s"
        } else {
            "duration_s"
        };
        return c.fail(
            key,
            format!(
                "the run would take {steps:e} physics steps (duration_s / dt_s = {duration_s:e} \
                 s / {dt_s:e} s); at most {MAX_STEPS:e} are allowed: shorten duration_s or raise \
                 dt_s"
            ),
        );
    }
    Ok((duration_s, dt_s))
}

/// The `[log]` table: intervals of at least 1, an animation width the renderer supports and
/// a frame budget in range.
fn check_log(c: &Checker, raw: &ScenarioFile) -> Result<()> {
    if raw.log.every_n_steps == 0 {
        return c.fail("log.every_n_steps", "must be >= 1, got 0");
    }
    if raw.log.animation_every_n_frames == 0 {
        return c.fail("log.animation_every_n_frames", "must be >= 1, got 0");
    }
    let w = raw.log.animation_width_px;
    if !(MIN_EYE_WIDTH_PX..=MAX_EYE_WIDTH_PX).contains(&w) {
        return c.fail(
            "log.animation_width_px",
            format!(
                "must be in {}..={}, got {w}",
                MIN_EYE_WIDTH_PX, MAX_EYE_WIDTH_PX
            ),
        );
    }
    animation_max_frames(c, raw.log.animation_max_frames)?;
    Ok(())
}

/// The `[stability]` rules: positive thresholds, fractions in `[0, 1]`.
fn check_stability(c: &Checker, raw: &ScenarioFile) -> Result<()> {
    let s = &raw.stability;
    c.positive("stability.growth_per_s", s.growth_per_s)?;
    c.positive("stability.settle_tol_deg", s.settle_tol_deg)?;
    for (key, v) in [
        ("stability.saturation_fraction", s.saturation_fraction),
        ("stability.lost_fraction", s.lost_fraction),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return c.fail(key, format!("must be in [0, 1], got {v}"));
        }
    }
    Ok(())
}

/// `log.animation_max_frames` is in `1..=MAX_ANIMATION_MAX_FRAMES`.
fn animation_max_frames(c: &Checker, m: u32) -> Result<u32> {
    let max = crate::model::log::MAX_ANIMATION_MAX_FRAMES;
    if (1..=max).contains(&m) {
        Ok(m)
    } else {
        c.fail(
            "log.animation_max_frames",
            format!("must be in 1..={max}, got {m}"),
        )
    }
}

/// FNV-1a, 64 bit: a hash that is stable across Rust versions and platforms.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn camera(c: &Checker, f: &raw::CameraFile, dt_s: f64) -> Result<Camera> {
    let frame_rate_hz = c.positive("camera.frame_rate_hz", f.frame_rate_hz)?;
    if 1.0 / frame_rate_hz < dt_s * (1.0 - 1e-9) {
        return c.fail(
            "dt_s",
            format!(
                "the physics step ({dt_s} s) must not exceed the frame period \
                 (1/{frame_rate_hz} Hz = {} s); lower dt_s or camera.frame_rate_hz",
                1.0 / frame_rate_hz
            ),
        );
    }
    for (key, v) in [
        ("camera.width_px", f.width_px),
        ("camera.height_px", f.height_px),
    ] {
        if !(1..=16384).contains(&v) {
            return c.fail(key, format!("must be in 1..=16384 pixels, got {v}"));
        }
    }
    let hfov = c.positive("camera.hfov_deg", f.hfov_deg)?;
    if hfov >= 179.0 {
        return c.fail(
            "camera.hfov_deg",
            format!("must be below 179 degrees for a pinhole camera, got {hfov}"),
        );
    }
    let mut intrinsics = Intrinsics::from_hfov(f.width_px, f.height_px, hfov.to_radians());
    intrinsics.k1 = c.finite("camera.k1", f.k1)?;
    intrinsics.k2 = c.finite("camera.k2", f.k2)?;
    Ok(Camera {
        model: f.model,
        render: f.render,
        frame_rate_hz,
        rig: StereoRig {
            intrinsics,
            baseline_m: c.positive("camera.baseline_m", f.baseline_m)?,
            head_position: Point3::origin(),
        },
        pixel_noise_px: c.non_negative("camera.pixel_noise_px", f.pixel_noise_px)?,
    })
}

/// The renderer's scene and the vision stages: checked here so that a bad stage parameter is
/// reported with its file line before the run starts.
fn rendering(
    c: &Checker,
    raw: &ScenarioFile,
    camera: &Camera,
    latency: &Latency,
    object_radius_m: f64,
    head: &vision::head::Head,
) -> Result<(SceneConfig, Vec<vision::pipeline::StageSpec>)> {
    use vision::pipeline::default_specs;
    let rendered = camera.model == CameraModelKind::Rendered;
    if !rendered && !raw.vision.stages.is_empty() {
        return c.fail(
            "vision.stages",
            "applies only to camera.model = \"rendered\" (the ideal camera has no images)",
        );
    }
    if !rendered && matches!(latency.source, LatencySource::Measured) {
        return c.fail(
            "latency.kind",
            "\"measured\" times the vision pipeline on rendered frames: it needs \
             camera.model = \"rendered\"",
        );
    }
    let mut scene = raw.scene.clone();
    match scene.target.radius_m {
        Some(r) if r != object_radius_m => {
            return c.fail(
                "scene.target.radius_m",
                format!(
                    "differs from object.radius_m ({object_radius_m} m); set object.radius_m only, \
                     got {r}"
                ),
            )
        }
        _ => scene.target.radius_m = Some(object_radius_m),
    }
    // Always checked (a typo should not wait for `model = "rendered"`); against the camera and
    // the head too when the camera is rendered.
    let checked = if rendered {
        let k = &camera.rig.intrinsics;
        for (key, v) in [("camera.k1", k.k1), ("camera.k2", k.k2)] {
            if v != 0.0 {
                return c.fail(
                    key,
                    format!(
                        "must be 0 with camera.model = \"rendered\" (lens distortion is not \
                         rendered yet), got {v}"
                    ),
                );
            }
        }
        scene.validate_for(head)
    } else {
        scene.validate()
    };
    if let Err(e) = checked {
        return match e {
            SceneError::InvalidScene { field, message } => c.fail(&field, message),
            SceneError::UnsupportedCamera(refusal) => c.fail("camera", refusal.to_string()),
        };
    }
    let stages = if raw.vision.stages.is_empty() {
        let mut stages = default_specs(true);
        if !head.is_rectified() {
            stages.insert(0, rectify_spec());
        }
        stages
    } else {
        raw.vision.stages.clone()
    };
    if rendered && !head.is_rectified() && !stages.iter().any(|s| s.kind == RECTIFY) {
        return c.fail(
            "vision.stages",
            format!(
                "has no `kind = \"{RECTIFY}\"` stage: the two cameras of a {} head point \
                 apart, so the stages need their pair rectified (list it first)",
                match head {
                    vision::head::Head::Vergence { .. } => "vergence",
                    _ => "independent",
                }
            ),
        );
    }
    if rendered {
        check_stages(c, &stages, camera)?;
    }
    Ok((scene, stages))
}

/// The stage kind that rectifies a pair from its cameras' poses.
const RECTIFY: &str = "rectify";

fn rectify_spec() -> vision::pipeline::StageSpec {
    vision::pipeline::StageSpec {
        kind: RECTIFY.into(),
        name: None,
        params: toml::Table::new(),
    }
}

/// Builds the vision pipeline once for a rendered camera, so that an unknown stage kind or a
/// bad stage parameter is reported at its key.
fn check_stages(
    c: &Checker,
    stages: &[vision::pipeline::StageSpec],
    camera: &Camera,
) -> Result<()> {
    use vision::pipeline::Pipeline;
    use vision::registry::ConfigError;
    let model = vision::stage::CameraModel {
        intrinsics: camera.rig.intrinsics,
        baseline_m: camera.rig.baseline_m,
    };
    if let Err(e) = Pipeline::build(stages, c.source.stage_registry(), model) {
        let (key, message) = match &e {
            ConfigError::UnknownKind { index, kind, known } => (
                format!("vision.stages[{index}].kind"),
                format!(
                    "unknown stage kind `{kind}`; known kinds: {}",
                    known.join(", ")
                ),
            ),
            ConfigError::BadParameter {
                index,
                kind,
                field,
                message,
                known,
            } => (
                if field == "." {
                    format!("vision.stages[{index}]")
                } else {
                    format!("vision.stages[{index}].{field}")
                },
                format!(
                    "{message} (stage kind \"{kind}\"; known kinds: {})",
                    known.join(", ")
                ),
            ),
            other => ("vision.stages".into(), other.to_string()),
        };
        return c.fail(&key, message);
    }
    Ok(())
}

/// `[head] kind` and, for an independent head, `[cameras.left]` and `[cameras.right]`.
fn head_layout(c: &Checker, raw: &ScenarioFile) -> Result<HeadLayout> {
    if raw.head.pose_error.is_some() && raw.head.kind != raw::HeadKind::Vergence {
        return c.fail(
            "head.pose_error",
            "applies only to head.kind = \"vergence\" (an independent head's cameras have \
             [cameras.left.pose_error] and [cameras.right.pose_error])",
        );
    }
    let independent = "head.kind = \"independent\"";
    let (raw::HeadKind::Independent, Some(cameras)) = (raw.head.kind, &raw.cameras) else {
        return match raw.head.kind {
            raw::HeadKind::Shared | raw::HeadKind::Vergence if raw.cameras.is_some() => c.fail(
                "cameras",
                format!(
                    "applies only to {independent} (a shared or vergence head's cameras are \
                     `camera`, moved by `axes`)"
                ),
            ),
            raw::HeadKind::Shared => Ok(HeadLayout::Shared),
            raw::HeadKind::Vergence => Ok(HeadLayout::Vergence {
                pose_error: match &raw.head.pose_error {
                    None => crate::model::PoseError::default(),
                    Some(e) => pose_error(c, "head.pose_error", e)?,
                },
            }),
            raw::HeadKind::Independent => c.fail(
                "cameras",
                format!(
                    "is required for {independent}: [cameras.left] and [cameras.right], each \
                     with position_m"
                ),
            ),
        };
    };
    let unit = |side: &str, f: &raw::CameraMountFile| -> Result<CameraUnit> {
        let key = |field: &str| format!("cameras.{side}.{field}");
        let position = c.point(&key("position_m"), f.position_m)?;
        if position.coords.norm() > WORLD_LIMIT_M {
            return c.fail(
                &key("position_m"),
                format!("must lie within {WORLD_LIMIT_M:e} m of the world origin, got {position}"),
            );
        }
        let angle =
            |field: &str, deg: f64| -> Result<f64> { Ok(c.finite(&key(field), deg)?.to_radians()) };
        let axes = |name: &str, f: &AxisFile, axis_name| {
            axis(c, &key(&format!("axes.{name}")), f, axis_name)
        };
        let pose_error = match &f.pose_error {
            None => crate::model::PoseError::default(),
            Some(e) => pose_error(c, &key("pose_error"), e)?,
        };
        Ok(CameraUnit {
            pose_error,
            mount: vision::head::Mount {
                position,
                yaw_rad: angle("yaw_deg", f.yaw_deg)?,
                pitch_rad: angle("pitch_deg", f.pitch_deg)?,
                roll_rad: angle("roll_deg", f.roll_deg)?,
            },
            axes: Axes {
                pan: axes("pan", &f.axes.pan, AxisName::Pan)?,
                tilt: axes("tilt", &f.axes.tilt, AxisName::Tilt)?,
                zoom: axes("zoom", &f.axes.zoom, AxisName::Zoom)?,
            },
        })
    };
    let left = unit("left", &cameras.left)?;
    let right = unit("right", &cameras.right)?;
    if left.mount.position == right.mount.position {
        return c.fail(
            "cameras.right.position_m",
            format!(
                "is the left camera's position ({}): two cameras at one point have no baseline",
                left.mount.position
            ),
        );
    }
    Ok(HeadLayout::Independent(Box::new([left, right])))
}

/// `[cameras.SIDE.pose_error]` (`table` is its key): what the software gets wrong of the pose.
fn pose_error(c: &Checker, table: &str, e: &raw::PoseErrorFile) -> Result<crate::model::PoseError> {
    let key = |field: &str| format!("{table}.{field}");
    let offset = c.point(&key("position_m"), e.position_m)?.coords;
    if offset.norm() > 1.0 {
        return c.fail(
            &key("position_m"),
            format!("must be within 1 m (a calibration error), got {offset:?}"),
        );
    }
    let small_angle = |field: &str, deg: f64| -> Result<f64> {
        let deg = c.finite(&key(field), deg)?;
        if deg.abs() > 10.0 {
            return c.fail(
                &key(field),
                format!("must lie in [-10, 10] degrees (a calibration error), got {deg}"),
            );
        }
        Ok(deg.to_radians())
    };
    let step = c.non_negative(&key("encoder_step_deg"), e.encoder_step_deg)?;
    if step > 10.0 {
        return c.fail(
            &key("encoder_step_deg"),
            format!("must lie in [0, 10] degrees, got {step}"),
        );
    }
    Ok(crate::model::PoseError {
        position_m: offset,
        yaw_rad: small_angle("yaw_deg", e.yaw_deg)?,
        pitch_rad: small_angle("pitch_deg", e.pitch_deg)?,
        roll_rad: small_angle("roll_deg", e.roll_deg)?,
        encoder_step_rad: step.to_radians(),
    })
}

fn axis(c: &Checker, key: &str, f: &AxisFile, name: AxisName) -> Result<Axis> {
    let k = |field: &str| format!("{key}.{field}");
    let drive = match f.drive {
        DriveKind::Pt1 => {
            let why = "for drive = \"pt1\"";
            let km = c.required(&k("km"), f.km, why)?;
            let tm = c.required(&k("tm_s"), f.tm_s, why)?;
            c.absent(&k("dc_motor"), &f.dc_motor, "to drive = \"pt1\"")?;
            Drive::Pt1 { km, tm_s: tm }
        }
        DriveKind::DcMotor => {
            let why = "to drive = \"dc_motor\" (it uses the [dc_motor] table)";
            c.absent(&k("km"), &f.km, why)?;
            c.absent(&k("tm_s"), &f.tm_s, why)?;
            let Some(m) = &f.dc_motor else {
                return c.fail(
                    &k("dc_motor"),
                    "is required for drive = \"dc_motor\": a table with r_ohm, l_h, kt_nm_a, \
                     ke_v_s_rad, j_kg_m2, b_nm_s_rad",
                );
            };
            let motor = DcMotor {
                r_ohm: m.r_ohm,
                l_h: m.l_h,
                kt_nm_a: m.kt_nm_a,
                ke_v_s_rad: m.ke_v_s_rad,
                j_kg_m2: m.j_kg_m2,
                b_nm_s_rad: m.b_nm_s_rad,
                gear_ratio: m.gear_ratio,
                v_max: m.v_max,
                i_max_a: m.i_max_a,
                kv: m.kv,
            };
            Drive::DcMotor(motor)
        }
    };
    // the gains, time constants and motor by the model's one check
    let (kc, tc_s) = (f.kc, f.tc_s);
    let inner = InnerLoop { kc, tc_s, drive };
    if let Err(e) = inner.check() {
        return c.fail(&k(e.field), e.message);
    }
    let u_max = c.positive_or_inf(&k("u_max"), f.u_max)?;
    // Pan and tilt are written in degrees; zoom is a unitless factor with the optics' range.
    let (to_si, default_min, default_max, default_initial): (f64, f64, f64, f64) = match name {
        AxisName::Pan | AxisName::Tilt => (
            std::f64::consts::PI / 180.0,
            f64::NEG_INFINITY,
            f64::INFINITY,
            0.0,
        ),
        AxisName::Zoom => (1.0, 1.0, 18.0, 1.0),
    };
    let pick = |v: f64, default: f64| {
        if v.is_infinite() && name == AxisName::Zoom {
            default
        } else {
            v
        }
    };
    let min = pick(f.min, default_min);
    let max = pick(f.max, default_max);
    if f.min.is_nan() || f.max.is_nan() || min >= max {
        return c.fail(
            &k("min"),
            format!("must be below max ({}), got {}", f.max, f.min),
        );
    }
    if name == AxisName::Zoom && min <= 0.0 {
        return c.fail(&k("min"), format!("the zoom factor must be > 0, got {min}"));
    }
    let rate_max = c.positive_or_inf(&k("rate_max"), f.rate_max)?;
    let initial = match f.initial {
        Some(v) => c.finite(&k("initial"), v)?,
        None => default_initial.clamp(min, max),
    };
    if !(min..=max).contains(&initial) {
        return c.fail(
            &k("initial"),
            format!("must lie in [min, max] = [{min}, {max}], got {initial}"),
        );
    }
    Ok(Axis {
        kc,
        tc_s,
        drive,
        u_max,
        anti_windup: f.anti_windup,
        min: min * to_si,
        max: max * to_si,
        rate_max: rate_max * to_si,
        initial: initial * to_si,
    })
}

fn predictor(c: &Checker, f: Option<&raw::PredictorFile>) -> Result<PredictorSpec> {
    use raw::PredictorKindFile as K;
    let Some(f) = f else {
        return Ok(PredictorSpec::default());
    };
    let why = format!(
        "to kind = {}",
        serde_json::to_string(&f.kind).unwrap_or_default()
    );
    let only = |key: &str, v: &Option<f64>, applies: bool| -> Result<()> {
        if applies {
            Ok(())
        } else {
            c.absent(&format!("outer.predictor.{key}"), v, &why)
        }
    };
    only("alpha", &f.alpha, f.kind == K::AlphaBeta)?;
    only("beta", &f.beta, f.kind == K::AlphaBeta)?;
    only(
        "accel_sigma_deg_s2",
        &f.accel_sigma_deg_s2,
        f.kind == K::Kalman,
    )?;
    only("meas_sigma_deg", &f.meas_sigma_deg, f.kind == K::Kalman)?;
    let kind = predictor_kind(c, f)?;
    let horizon = match &f.horizon {
        None => Horizon::Latency,
        Some(raw::HorizonFile::Word(w)) if w == "latency" => Horizon::Latency,
        Some(raw::HorizonFile::Word(w)) => {
            return c.fail(
                "outer.predictor.horizon",
                format!("must be \"latency\" or a time in s >= 0, got \"{w}\""),
            )
        }
        Some(raw::HorizonFile::Seconds(h)) => {
            if !(*h >= 0.0 && *h <= 1e4) {
                return c.fail(
                    "outer.predictor.horizon",
                    format!("must be \"latency\" or a time in [0, 1e4] s, got {h}"),
                );
            }
            Horizon::Fixed(*h)
        }
    };
    let lead_s = match f.lead_s {
        Some(l) => {
            if !(l.is_finite() && l.abs() <= 1e4) {
                return c.fail(
                    "outer.predictor.lead_s",
                    format!("must be a finite time in [-1e4, 1e4] s, got {l}"),
                );
            }
            Some(l)
        }
        None => None,
    };
    if f.kind == K::None {
        only("horizon", &f.horizon.as_ref().map(|_| 0.0), false)?;
        only("lead_s", &f.lead_s, false)?;
    }
    Ok(PredictorSpec {
        kind,
        horizon,
        lead_s,
    })
}

/// The predictor's filter: its gains in range (an alpha-beta filter must be stable), the
/// Kalman filter's noise levels in SI units.
fn predictor_kind(c: &Checker, f: &raw::PredictorFile) -> Result<PredictorKind> {
    use raw::PredictorKindFile as K;
    let kind = match f.kind {
        K::None => PredictorKind::None,
        K::AlphaBeta => {
            let alpha = f.alpha.unwrap_or(0.5);
            if !(alpha > 0.0 && alpha <= 1.0) {
                return c.fail(
                    "outer.predictor.alpha",
                    format!("must lie in (0, 1], got {alpha}"),
                );
            }
            let beta = f.beta.unwrap_or(0.2);
            let hi = 4.0 - 2.0 * alpha;
            if !(beta > 0.0 && beta < hi) {
                return c.fail(
                    "outer.predictor.beta",
                    format!(
                        "must lie in (0, 4 - 2 alpha) = (0, {hi}) for a stable filter, got {beta}"
                    ),
                );
            }
            PredictorKind::AlphaBeta { alpha, beta }
        }
        K::Kalman => PredictorKind::Kalman {
            accel_sigma_rad_s2: c
                .non_negative(
                    "outer.predictor.accel_sigma_deg_s2",
                    f.accel_sigma_deg_s2.unwrap_or(20.0),
                )?
                .to_radians(),
            meas_sigma_rad: c
                .positive(
                    "outer.predictor.meas_sigma_deg",
                    f.meas_sigma_deg.unwrap_or(0.05),
                )?
                .to_radians(),
        },
    };
    Ok(kind)
}

fn outer(
    c: &Checker,
    f: &raw::OuterFile,
    axes: &Axes,
    camera: &Camera,
    dt_s: f64,
) -> Result<Outer> {
    let law = crate::control::LawSpec {
        kind: f.law.clone(),
        kp: c.positive("outer.kp", f.kp)?,
        ki_per_s: c.non_negative("outer.ki_per_s", f.ki_per_s)?,
        params: f.params.clone().unwrap_or_default(),
        predictor: predictor(c, f.predictor.as_ref())?,
    };
    // Built once here so that a bad law or parameter is reported against the file.
    let laws = c.source.law_registry();
    if let Err(e) = laws.build(
        &law,
        &crate::control::LawContext::of_head(axes, camera, dt_s),
    ) {
        return c.fail(&format!("outer.{}", e.field), e.message);
    }
    let kind = laws.get(&law.kind);
    if law.predictor.is_active() && !kind.is_some_and(|k| k.takes_predictor()) {
        let takers: Vec<String> = laws
            .list()
            .filter(|(name, _)| laws.get(name).is_some_and(|k| k.takes_predictor()))
            .map(|(name, _)| format!("\"{name}\""))
            .collect();
        return c.fail(
            "outer.predictor.kind",
            format!(
                "a predictor works with law = {}, not \"{}\"; remove [outer.predictor] or set \
                 kind = \"none\"",
                takers.join(" or "),
                law.kind
            ),
        );
    }
    let linear =
        [AxisName::Pan, AxisName::Tilt].map(|a| kind.and_then(|k| k.linear_model(&law, a)));
    Ok(Outer {
        linear,
        law,
        pixel_to_angle: f.pixel_to_angle,
        calibration_zoom: c.positive("outer.calibration_zoom", f.calibration_zoom)?,
        zoom: ZoomLaw {
            mode: f.zoom.mode,
            kp: c.positive("outer.zoom.kp", f.zoom.kp)?,
            target_radius_px: c.positive("outer.zoom.target_radius_px", f.zoom.target_radius_px)?,
        },
    })
}

fn latency(c: &Checker, f: &raw::LatencyFile, scenario_path: &std::path::Path) -> Result<Latency> {
    let kind_name = serde_json::to_string(&f.kind).unwrap_or_default();
    let why = format!("to kind = {kind_name}");
    let only = |key: &str, v: &Option<f64>, applies: bool| -> Result<()> {
        if applies {
            Ok(())
        } else {
            c.absent(key, v, &why)
        }
    };
    let k = f.kind;
    only(
        "latency.tau_s",
        &f.tau_s,
        matches!(k, LatencyKind::Fixed | LatencyKind::Lognormal),
    )?;
    only("latency.sigma", &f.sigma, k == LatencyKind::Lognormal)?;
    only("latency.min_s", &f.min_s, k == LatencyKind::Uniform)?;
    only("latency.max_s", &f.max_s, k == LatencyKind::Uniform)?;
    if k != LatencyKind::Trace && f.path.is_some() {
        return c.fail("latency.path", format!("does not apply {why}; remove it"));
    }
    let source = match k {
        LatencyKind::Fixed => LatencySource::Fixed {
            tau_s: c.non_negative(
                "latency.tau_s",
                c.required("latency.tau_s", f.tau_s, "for kind = \"fixed\"")?,
            )?,
        },
        LatencyKind::Lognormal => LatencySource::Lognormal {
            median_s: c.positive(
                "latency.tau_s",
                c.required(
                    "latency.tau_s",
                    f.tau_s,
                    "(the median) for kind = \"lognormal\"",
                )?,
            )?,
            sigma: c.positive(
                "latency.sigma",
                c.required("latency.sigma", f.sigma, "for kind = \"lognormal\"")?,
            )?,
        },
        LatencyKind::Uniform => {
            let why = "for kind = \"uniform\"";
            let min_s =
                c.non_negative("latency.min_s", c.required("latency.min_s", f.min_s, why)?)?;
            let max_s =
                c.non_negative("latency.max_s", c.required("latency.max_s", f.max_s, why)?)?;
            if max_s < min_s {
                return c.fail(
                    "latency.max_s",
                    format!("must be >= min_s ({min_s}), got {max_s}"),
                );
            }
            LatencySource::Uniform { min_s, max_s }
        }
        LatencyKind::Trace => {
            let Some(p) = &f.path else {
                return c.fail(
                    "latency.path",
                    "is required for kind = \"trace\": a CSV with a latency_s column \
                     (e.g. a timeseries.csv or latency.csv written by `avsim run`)",
                );
            };
            let path = scenario_path
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join(p);
            let values_s = super::trace::read_trace(&path)
                .or_else(|e| c.fail("latency.path", e.to_string()))?;
            LatencySource::Trace { path, values_s }
        }
        LatencyKind::Measured => LatencySource::Measured,
    };
    Ok(Latency {
        source,
        scale: c.non_negative("latency.scale", f.scale)?,
        offset_s: c.non_negative("latency.offset_s", f.offset_s)?,
        processing: f.processing,
    })
}

/// A latency trace must hold a value for every frame the run processes, known before the
/// run starts (`model::trace_values_needed`): a short trace is bad input, reported before
/// anything is written.
fn trace_length(
    c: &Checker,
    latency: &Latency,
    duration_s: f64,
    dt_s: f64,
    frame_period_s: f64,
) -> Result<()> {
    let LatencySource::Trace { path, values_s } = &latency.source else {
        return Ok(());
    };
    let steps = (duration_s / dt_s).round() as u64;
    match crate::model::trace_values_needed(
        values_s,
        steps,
        dt_s,
        frame_period_s,
        latency.processing,
    ) {
        Ok(_) => Ok(()),
        Err(needed) => {
            let how = match latency.processing {
                ProcessingKind::Pipelined => "one per frame, pipelined".to_string(),
                ProcessingKind::SingleWorker => format!(
                    "one per processed frame of the single worker; it runs out at the \
                     {needed}th"
                ),
            };
            c.fail(
                "latency.path",
                format!(
                    "latency trace {} has {} values; this run (duration_s = {duration_s} s at \
                     {} frames/s) needs {}{needed} ({how})",
                    path.display(),
                    values_s.len(),
                    1.0 / frame_period_s,
                    if latency.processing == ProcessingKind::SingleWorker {
                        "at least "
                    } else {
                        ""
                    },
                ),
            )
        }
    }
}

fn trajectory(
    c: &Checker,
    f: &TrajectoryFile,
    head: Point3<f64>,
    duration_s: f64,
    seed: u64,
) -> Result<Trajectory> {
    // Finite coordinates (checked above): the norm is a number, at worst inf.
    if head.coords.norm() > WORLD_LIMIT_M {
        return c.fail(
            "head.position_m",
            format!("must lie within {WORLD_LIMIT_M:e} m of the world origin, got {head}"),
        );
    }
    let trajectory = trajectory_of(c, f, head, duration_s, seed)?;
    check_trajectory_bounds(c, &trajectory, duration_s)?;
    Ok(trajectory)
}

/// `object.trajectory.<field>`, the key of a trajectory parameter.
fn trajectory_key(field: &str) -> String {
    format!("object.trajectory.{field}")
}

/// The trajectory the file describes, each parameter checked and converted to SI.
fn trajectory_of(
    c: &Checker,
    f: &TrajectoryFile,
    head: Point3<f64>,
    duration_s: f64,
    seed: u64,
) -> Result<Trajectory> {
    use crate::trajectory::MAX_FREQUENCY_HZ;
    let key = trajectory_key;
    Ok(match f {
        TrajectoryFile::Static {
            position_m,
            pan_deg,
            tilt_deg,
            distance_m,
        } => static_trajectory(c, head, *position_m, *pan_deg, *tilt_deg, *distance_m)?,
        TrajectoryFile::Linear {
            position_m,
            velocity_m_s,
        } => Trajectory::Linear {
            start: c.point(&key("position_m"), *position_m)?,
            velocity: c.point(&key("velocity_m_s"), *velocity_m_s)?.coords,
        },
        TrajectoryFile::Circle {
            centre_m,
            radius_m,
            period_s,
            phase_deg,
        } => Trajectory::Circle {
            centre: c.point(&key("centre_m"), *centre_m)?,
            radius: c.positive(&key("radius_m"), *radius_m)?,
            omega_rad_s: omega_from_period({
                let p = c.positive(&key("period_s"), *period_s)?;
                if p < 1.0 / MAX_FREQUENCY_HZ {
                    return c.fail(
                        &key("period_s"),
                        format!("must be >= {} s, got {p}", 1.0 / MAX_FREQUENCY_HZ),
                    );
                }
                p
            }),
            phase_rad: c.finite(&key("phase_deg"), *phase_deg)?.to_radians(),
        },
        TrajectoryFile::Sinusoid {
            position_m,
            amplitude_m,
            frequency_hz,
            phase_deg,
        } => Trajectory::Sinusoid {
            centre: c.point(&key("position_m"), *position_m)?,
            amplitude: c.point(&key("amplitude_m"), *amplitude_m)?.coords,
            omega_rad_s: std::f64::consts::TAU * {
                let hz = c.non_negative(&key("frequency_hz"), *frequency_hz)?;
                if hz > MAX_FREQUENCY_HZ {
                    return c.fail(
                        &key("frequency_hz"),
                        format!("must be in [0, {MAX_FREQUENCY_HZ}] Hz, got {hz}"),
                    );
                }
                hz
            },
            phase_rad: c.finite(&key("phase_deg"), *phase_deg)?.to_radians(),
        },
        TrajectoryFile::Waypoints { points } => waypoints(c, points)?,
        TrajectoryFile::RandomWalk {
            position_m,
            sigma_m_s,
            knot_interval_s,
            max_speed_m_s,
            axes_mask,
        } => {
            let knot_s = knot_interval(c, *knot_interval_s, duration_s)?;
            Trajectory::random_walk(
                c.point(&key("position_m"), *position_m)?,
                c.non_negative(&key("sigma_m_s"), *sigma_m_s)?,
                knot_s,
                c.positive_or_inf(&key("max_speed_m_s"), *max_speed_m_s)?,
                c.point(&key("axes_mask"), *axes_mask)?.coords,
                duration_s,
                seed,
            )
        }
    })
}

/// A static target: given either as a position or as a direction and distance from the head.
fn static_trajectory(
    c: &Checker,
    head: Point3<f64>,
    position_m: Option<[f64; 3]>,
    pan_deg: Option<f64>,
    tilt_deg: Option<f64>,
    distance_m: Option<f64>,
) -> Result<Trajectory> {
    let key = trajectory_key;
    Ok(match (position_m, pan_deg, distance_m) {
        (Some(p), None, None) if tilt_deg.is_none() => Trajectory::Static {
            position: c.point(&key("position_m"), p)?,
        },
        (None, Some(pan), Some(d)) => {
            let pan = c.finite(&key("pan_deg"), pan)?.to_radians();
            let tilt = c
                .finite(&key("tilt_deg"), tilt_deg.unwrap_or(0.0))?
                .to_radians();
            let d = c.positive(&key("distance_m"), d)?;
            let dir = Vector3::new(pan.sin() * tilt.cos(), pan.cos() * tilt.cos(), tilt.sin());
            Trajectory::Static {
                position: head + dir * d,
            }
        }
        _ => {
            return c.fail(
                "object.trajectory",
                "a static trajectory takes either position_m = [x, y, z] or \
                 pan_deg, distance_m (and optionally tilt_deg), not both or neither",
            )
        }
    })
}

/// Waypoints: at least two, finite, at increasing times.
fn waypoints(c: &Checker, points: &[[f64; 4]]) -> Result<Trajectory> {
    let key = trajectory_key;
    if points.len() < 2 {
        return c.fail(
            &key("points"),
            format!(
                "needs at least 2 points [t_s, x, y, z], got {}",
                points.len()
            ),
        );
    }
    let mut pts = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let k = format!("{}[{i}]", key("points"));
        for v in p {
            c.finite(&k, *v)?;
        }
        if let Some((t_prev, _)) = pts.last() {
            if p[0] <= *t_prev {
                return c.fail(&k, format!("times must increase: {} after {t_prev}", p[0]));
            }
        }
        pts.push((p[0], Point3::new(p[1], p[2], p[3])));
    }
    Ok(Trajectory::waypoints(&pts))
}

/// A random walk's knot interval: positive, and few enough knots over the run.
fn knot_interval(c: &Checker, knot_interval_s: f64, duration_s: f64) -> Result<f64> {
    use crate::trajectory::MAX_KNOTS;
    let key = trajectory_key;
    let knot_s = c.positive(&key("knot_interval_s"), knot_interval_s)?;
    let knots = Trajectory::random_walk_knots(duration_s, knot_s);
    // Positive over positive: a number, at worst inf.
    if knots > MAX_KNOTS as f64 {
        return c.fail(
            &key("knot_interval_s"),
            format!(
                "gives {knots:e} knots over duration_s = {duration_s} s; at most \
                 {MAX_KNOTS} are allowed (knot_interval_s >= {:e} s for this duration)",
                duration_s / (MAX_KNOTS - 2) as f64
            ),
        );
    }
    Ok(knot_s)
}

/// What the run can ask of the trajectory stays in bounds: a circle's or sinusoid's angle,
/// and every position.
fn check_trajectory_bounds(c: &Checker, trajectory: &Trajectory, duration_s: f64) -> Result<()> {
    use crate::trajectory::WORLD_LIMIT_M;
    let key = trajectory_key;
    // A circle's or sinusoid's angle over the run, reported at the key that sets its rate.
    if let Trajectory::Circle {
        omega_rad_s,
        phase_rad,
        ..
    }
    | Trajectory::Sinusoid {
        omega_rad_s,
        phase_rad,
        ..
    } = trajectory
    {
        if !crate::trajectory::angle_ok(*omega_rad_s, *phase_rad, duration_s) {
            let rate = if matches!(trajectory, Trajectory::Circle { .. }) {
                "period_s"
            } else {
                "frequency_hz"
            };
            return c.fail(
                &key(rate),
                format!(
                    "with duration_s = {duration_s} s the angle reaches {:e} rad; at most {:e} \
                     (omega * duration_s + |phase|)",
                    omega_rad_s.abs() * duration_s + phase_rad.abs(),
                    crate::trajectory::MAX_ANGLE_RAD
                ),
            );
        }
    }
    // Every position the run can ask for is finite and within the world bound (a huge
    // velocity, amplitude or walk diffusion would otherwise reach the loop as inf or NaN).
    let reach = trajectory.reach_bound_m(duration_s);
    // `reach_bound_m` is never NaN (inf when anything is not a number).
    if reach > WORLD_LIMIT_M {
        return c.fail(
            "object.trajectory",
            format!(
                "reaches {reach:e} m from the world origin within duration_s = {duration_s} s; \
                 every position must stay within {WORLD_LIMIT_M:e} m"
            ),
        );
    }
    Ok(())
}

/// The `[monte_carlo]` table: distribution parameters checked here; each key, when asked,
/// tried on the scenario with the values its distribution can reach (the ends of a uniform,
/// the centre of the others, every choice), so that an unknown key or a value the key does
/// not take is an error now, naming the key, rather than in run 137 of a batch.
fn monte_carlo(
    c: &Checker,
    f: &raw::MonteCarloFile,
    check_keys: bool,
) -> Result<super::monte_carlo::MonteCarlo> {
    use super::monte_carlo::MonteCarlo;
    if let Some(runs) = f.runs {
        let max = super::monte_carlo::MAX_RUNS;
        if runs == 0 || runs > max {
            return c.fail(
                "monte_carlo.runs",
                format!("must be >= 1 and <= {max} (the limit of runs per batch), got {runs}"),
            );
        }
    }
    let mut vary = Vec::with_capacity(f.vary.len());
    for (key, d) in &f.vary {
        let k = |field: &str| {
            if field.is_empty() {
                format!("monte_carlo.vary.\"{key}\"")
            } else {
                format!("monte_carlo.vary.\"{key}\".{field}")
            }
        };
        let trimmed = key.trim();
        if trimmed.is_empty() || trimmed.split('.').any(|s| s.trim().is_empty()) {
            return c.fail(
                &k(""),
                "the key must be a dotted scenario path like axes.pan.km",
            );
        }
        if trimmed == "monte_carlo" || trimmed.starts_with("monte_carlo.") {
            return c.fail(&k(""), "the Monte Carlo table cannot draw its own keys");
        }
        if trimmed == "seed" && f.vary_seed {
            return c.fail(
                &k(""),
                "seed is already derived per run (monte_carlo.vary_seed = true); set \
                 vary_seed = false to draw it from a distribution",
            );
        }
        let dist = distribution(c, key, d)?;
        vary.push((trimmed.to_string(), dist));
    }
    // Probed only once every distribution's own parameters are checked: a probe builds the
    // scenario, which checks the whole table again, and a bad `max` of one key must be
    // reported at that key, not at the key whose probe happened to run first.
    if check_keys {
        probe_keys(c, f, &vary)?;
    }
    Ok(MonteCarlo {
        runs: f.runs,
        vary_seed: f.vary_seed,
        vary,
    })
}

/// One key's distribution, its parameters checked: a draw must be a finite number (and a
/// lognormal's a positive one).
fn distribution(
    c: &Checker,
    key: &str,
    d: &raw::DistFile,
) -> Result<super::monte_carlo::Distribution> {
    use super::monte_carlo::Distribution;
    use raw::DistFile;
    let k = |field: &str| {
        if field.is_empty() {
            format!("monte_carlo.vary.\"{key}\"")
        } else {
            format!("monte_carlo.vary.\"{key}\".{field}")
        }
    };
    Ok(match d {
        DistFile::Uniform { min, max } => {
            let min = c.finite(&k("min"), *min)?;
            let max = c.finite(&k("max"), *max)?;
            if max < min {
                return c.fail(&k("max"), format!("must be >= min ({min}), got {max}"));
            }
            // a draw is min + (max - min) u: the width must be a number too
            if !(max - min).is_finite() {
                return c.fail(
                    &k("max"),
                    format!("max - min must be a finite number, got {max:e} - {min:e}"),
                );
            }
            Distribution::Uniform { min, max }
        }
        // Draws beyond 10 standard deviations have a probability below 1e-23: the range
        // up to there must hold finite values (and, for a lognormal, positive ones).
        DistFile::Normal { mean, std } => {
            let mean = c.finite(&k("mean"), *mean)?;
            let std = c.non_negative(&k("std"), *std)?;
            if !(mean.abs() + 10.0 * std).is_finite() {
                return c.fail(
                    &k("std"),
                    format!("is too large: mean +- 10 std must be finite, got std {std}"),
                );
            }
            Distribution::Normal { mean, std }
        }
        DistFile::Lognormal { median, sigma } => {
            let median = c.positive(&k("median"), *median)?;
            let sigma = c.non_negative(&k("sigma"), *sigma)?;
            let (lo, hi) = (
                median * (-10.0 * sigma).exp(),
                median * (10.0 * sigma).exp(),
            );
            if !(hi.is_finite() && lo > 0.0) {
                return c.fail(
                    &k("sigma"),
                    format!(
                        "is too large for median {median}: median * exp(+-10 sigma) must be \
                         finite and > 0, got sigma {sigma}"
                    ),
                );
            }
            Distribution::Lognormal { median, sigma }
        }
        DistFile::Choice { values, weights } => choice(c, key, values, weights.as_deref())?,
    })
}

/// A choice among values: at least one, weights (when given) one per value, non-negative,
/// not all zero, with a finite sum; each value one a scenario key can take.
fn choice(
    c: &Checker,
    key: &str,
    values: &[toml::Value],
    weights: Option<&[f64]>,
) -> Result<super::monte_carlo::Distribution> {
    use super::monte_carlo::Distribution;
    let k = |field: &str| {
        if field.is_empty() {
            format!("monte_carlo.vary.\"{key}\"")
        } else {
            format!("monte_carlo.vary.\"{key}\".{field}")
        }
    };
    if values.is_empty() {
        return c.fail(&k("values"), "needs at least one value");
    }
    let weights = match weights {
        None => vec![1.0; values.len()],
        Some(w) => {
            if w.len() != values.len() {
                return c.fail(
                    &k("weights"),
                    format!(
                        "has {} weights for {} values; give one per value",
                        w.len(),
                        values.len()
                    ),
                );
            }
            for (i, x) in w.iter().enumerate() {
                c.non_negative(&format!("{}[{i}]", k("weights")), *x)?;
            }
            let sum = w.iter().sum::<f64>();
            if sum == 0.0 {
                return c.fail(&k("weights"), "must not all be zero");
            }
            // each weight is finite, their sum may not be (2 x 1.8e308)
            if !sum.is_finite() {
                return c.fail(
                    &k("weights"),
                    format!("must sum to a finite number, got {sum}"),
                );
            }
            w.to_vec()
        }
    };
    let mut converted = Vec::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        // toml::Value displays as TOML text, which toml_edit reads back.
        match v.to_string().parse::<toml_edit::Value>().ok() {
            Some(v) => converted.push(v),
            None => {
                return c.fail(
                    &format!("{}[{i}]", k("values")),
                    "is not a value a scenario key can take",
                )
            }
        }
    }
    let cumulative = weights
        .iter()
        .scan(0.0, |acc, w| {
            *acc += w;
            Some(*acc)
        })
        .collect();
    Ok(Distribution::Choice {
        values: converted,
        cumulative,
    })
}

/// Tries every key of the table on the scenario with the values its distribution can reach.
fn probe_keys(
    c: &Checker,
    f: &raw::MonteCarloFile,
    vary: &[(String, super::monte_carlo::Distribution)],
) -> Result<()> {
    // `vary` holds one entry per key of the table, in the table's order.
    for (key, (trimmed, dist)) in f.vary.keys().zip(vary) {
        let k = |_: &str| format!("monte_carlo.vary.\"{key}\"");
        let trimmed = trimmed.as_str();
        for probe in dist.probes() {
            let mut o = c.overrides.to_vec();
            o.push(Override::new(trimmed, probe.clone()));
            if let Err(e) = c.source.build_with(&o, false) {
                let why = match &e {
                    ScenarioError::Invalid { key, message, .. } => {
                        format!("`{key}` {message}")
                    }
                    ScenarioError::BadOverride { message, .. } => message.clone(),
                    other => other.to_string(),
                };
                return c.fail(
                    &k(""),
                    format!("cannot be drawn for this scenario: with {trimmed} = {probe}: {why}"),
                );
            }
        }
    }
    Ok(())
}
