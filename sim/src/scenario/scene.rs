//! The `[scene]` table of a scenario: what the synthetic cameras see.
//!
//! Every field has a default, so an empty `[scene]` (or none at all) renders a red ball in a
//! textured room lit from above and behind the camera. Lengths are metres, angles in the file are
//! degrees (suffix `_deg`), colours are 8-bit sRGB triples as they should appear at full light.
//! World frame as in [`vision::camera`]: `+X` right, `+Y` forward, `+Z` up.

//!
//! The table is part of the scenario; [`crate::render`] draws what it describes. Its checks live
//! here so that a scenario is validated without the renderer.

use crate::fmt::Short;
use serde::{Deserialize, Serialize};
use vision::head::Head;

/// Largest side of a texture or backdrop image, pixels (the renderer's fixed-point sampler
/// is exact up to this size).
pub const MAX_SIDE: usize = 16_384;

/// Most distractors a scene may hold (the renderer keeps its objects in a fixed array).
pub const MAX_DISTRACTORS: usize = 32;

/// A `[scene]` table the renderer cannot draw.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// A field of the `[scene]` table is out of range; `field` is its full path, e.g.
    /// `scene.target.radius_m`.
    #[error("{field} {message}")]
    InvalidScene {
        /// Dotted path of the offending field.
        field: String,
        /// What is wrong with it, including the value found.
        message: String,
    },
    /// The camera cannot be rendered with this renderer.
    #[error("camera: {0}")]
    UnsupportedCamera(CameraRefusal),
}

/// Why the renderer cannot draw for a camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraRefusal {
    /// An image without pixels.
    #[error("image size must be at least 1x1, got {width}x{height}")]
    NoPixels { width: u32, height: u32 },
    /// Radial distortion, which the renderer does not draw.
    #[error("lens distortion is not rendered yet (k1 = {}, k2 = {}); use k1 = k2 = 0", Short(*k1), Short(*k2))]
    Distortion { k1: f64, k2: f64 },
    /// A focal length that is not positive, or a parameter that is not finite.
    #[error(
        "focal length must be > 0 and all parameters finite, got focal length {} px, principal \
         point ({}, {}) px, baseline {} m, head at [{}, {}, {}] m",
        Short(*focal_px), Short(*cx), Short(*cy), Short(*baseline_m), Short(head[0]),
        Short(head[1]), Short(head[2])
    )]
    Parameters {
        focal_px: f64,
        cx: f64,
        cy: f64,
        baseline_m: f64,
        /// Where the cameras' axes are, world metres.
        head: [f64; 3],
    },
}

impl SceneError {
    /// Error for the field at `field`: `message` should read after the field name.
    pub(crate) fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidScene {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// An 8-bit RGB colour, `[r, g, b]`.
pub type Rgb8 = [u8; 3];

/// Everything the renderer needs besides the camera and the object/head trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// The tracked sphere. Default: see [`TargetConfig`].
    pub target: TargetConfig,
    /// One directional light plus ambient. Default: see [`LightConfig`].
    pub light: LightConfig,
    /// What lies behind the objects. Default: a textured room, see [`RoomConfig`].
    pub background: BackgroundConfig,
    /// Other objects that may occlude or be confused with the target. Default: none.
    pub distractors: Vec<Distractor>,
    /// Sensor noise and exposure. Default: see [`SensorConfig`].
    pub sensor: SensorConfig,
    /// Analytic coverage (anti-aliasing) at object edges; `false` samples pixel centres only.
    /// Default `true`.
    pub antialias: bool,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            target: TargetConfig::default(),
            light: LightConfig::default(),
            background: BackgroundConfig::default(),
            distractors: Vec::new(),
            sensor: SensorConfig::default(),
            antialias: true,
        }
    }
}

/// The tracked object: a uniformly coloured, matte sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetConfig {
    /// Radius, metres. Default: the scenario's `object.radius_m` (which it must equal if both
    /// are given), or [`DEFAULT_TARGET_RADIUS_M`] for a scene used on its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    /// Albedo as an sRGB colour. Default `[210, 40, 30]` (a red ball).
    pub colour: Rgb8,
}

/// Target radius of a scene that does not say, metres.
pub const DEFAULT_TARGET_RADIUS_M: f64 = 0.1;

impl TargetConfig {
    /// The radius in use, metres.
    pub fn radius(&self) -> f64 {
        self.radius_m.unwrap_or(DEFAULT_TARGET_RADIUS_M)
    }
}

impl Default for TargetConfig {
    fn default() -> Self {
        Self {
            radius_m: None,
            colour: [210, 40, 30],
        }
    }
}

/// A directional light (like a window or a ceiling panel far away) plus ambient light.
///
/// A surface of albedo `a` with normal `n` shows `a * (ambient + intensity * max(0, -n.d))`
/// where `d` is the unit `direction`. Room faces also get 35 % of the directional term when turned
/// away from it (light bounced around the room), so no wall is left in ambient alone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightConfig {
    /// Direction in which the light travels, world frame (need not be unit). Default
    /// `[0.35, 0.6, -1.0]`: from above, behind and left of a camera looking along `+Y`.
    pub direction: [f64; 3],
    /// Ambient term. Default 0.35.
    pub ambient: f64,
    /// Directional term. Default 0.75.
    pub intensity: f64,
}

impl Default for LightConfig {
    fn default() -> Self {
        Self {
            direction: [0.35, 0.6, -1.0],
            ambient: 0.35,
            intensity: 0.75,
        }
    }
}

/// The background, chosen by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BackgroundConfig {
    /// `kind = "room"`: an axis-aligned box room with procedural textures (the default).
    Room(RoomConfig),
    /// `kind = "image"`: a picture at infinity straight ahead (`+Y`), e.g. a landscape.
    Image(ImageBackdropConfig),
    /// `kind = "plain"`: one flat colour, for calibration and tests.
    Plain(PlainConfig),
}

impl Default for BackgroundConfig {
    fn default() -> Self {
        Self::Room(RoomConfig::default())
    }
}

/// A room: floor (tiles), four walls (plaster, skirting, a door, a window, pictures), ceiling
/// (with light panels). The room is a backdrop: it never hides an object, even one outside it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoomConfig {
    /// Inner size along X, Y, Z, metres. Default `[10, 16, 4]`.
    pub size_m: [f64; 3],
    /// Centre of the room box, world metres; the cameras must be inside. Default `[0, 5, 1]`:
    /// floor at `z = -1`, ceiling at `z = 3`, walls at `x = +-5`, `y = -3` and `y = 13`, so a
    /// head at the origin or at eye height (`z = 1.2`) both fit.
    pub centre_m: [f64; 3],
    /// Texture resolution, texels per metre. Default 64.
    pub texels_per_m: f64,
    /// Seed of the procedural textures (the room's look, not the sensor noise). Default 1.
    pub texture_seed: u64,
}

impl Default for RoomConfig {
    fn default() -> Self {
        Self {
            size_m: [10.0, 16.0, 4.0],
            centre_m: [0.0, 5.0, 1.0],
            texels_per_m: 64.0,
            texture_seed: 1,
        }
    }
}

/// A picture at infinity: it has zero disparity and only rotation moves it in the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageBackdropConfig {
    /// PNG file, relative to the directory the renderer resolves against (the working directory
    /// by default); must lie under `assets/`. Default `assets/backdrop.png` (made by
    /// `cargo run --release -p sim --example make_backdrop`).
    pub path: String,
    /// Horizontal angle the picture spans, degrees, centred on `+Y`; its vertical span follows
    /// from the picture's aspect ratio. Directions outside it show the nearest border colour.
    /// Default 100.
    pub hfov_deg: f64,
}

impl Default for ImageBackdropConfig {
    fn default() -> Self {
        Self {
            path: "assets/backdrop.png".to_owned(),
            hfov_deg: 100.0,
        }
    }
}

/// A uniform background colour (not lit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlainConfig {
    /// Default `[128, 128, 128]`.
    pub colour: Rgb8,
}

impl Default for PlainConfig {
    fn default() -> Self {
        Self {
            colour: [128, 128, 128],
        }
    }
}

/// A static object that is not the target, chosen by `shape`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Distractor {
    /// `shape = "sphere"`.
    Sphere(SphereDistractor),
    /// `shape = "box"`.
    Box(BoxDistractor),
}

/// A matte sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SphereDistractor {
    /// Centre, world metres. Default `[0.6, 3, -0.4]`.
    pub position_m: [f64; 3],
    /// Radius, metres. Default 0.1.
    pub radius_m: f64,
    /// Albedo. Default `[60, 110, 200]` (blue).
    pub colour: Rgb8,
}

impl Default for SphereDistractor {
    fn default() -> Self {
        Self {
            position_m: [0.6, 3.0, -0.4],
            radius_m: 0.1,
            colour: [60, 110, 200],
        }
    }
}

/// A matte box standing upright, turned about the vertical by `yaw_deg`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxDistractor {
    /// Centre, world metres. Default `[-1.2, 4, -0.8]`.
    pub position_m: [f64; 3],
    /// Edge lengths along its own X, Y, Z before the yaw, metres. Default `[0.6, 0.6, 0.8]`.
    pub size_m: [f64; 3],
    /// Rotation about `+Z`, degrees, positive turning `+X` toward `+Y`. Default 0.
    pub yaw_deg: f64,
    /// Albedo. Default `[150, 120, 90]` (cardboard).
    pub colour: Rgb8,
}

impl Default for BoxDistractor {
    fn default() -> Self {
        Self {
            position_m: [-1.2, 4.0, -0.8],
            size_m: [0.6, 0.6, 0.8],
            yaw_deg: 0.0,
            colour: [150, 120, 90],
        }
    }
}

/// The sensor: read noise and exposure (motion blur).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Standard deviation of the per-pixel, per-channel Gaussian noise, in 8-bit digital numbers
    /// (rounded to integers), at most 50; 0 turns it off. Seeded by (seed, frame index):
    /// reproducible. Default 2.
    pub noise_sigma: f64,
    /// Exposure time, seconds, ending at the capture instant (so the image is on average
    /// `exposure_s / 2` old when captured, as with a real shutter); 0 = instantaneous.
    /// Default 0.
    pub exposure_s: f64,
    /// Sub-frames averaged across the exposure for motion blur (1 = none); the render cost grows
    /// linearly with it. Default 1.
    pub blur_samples: u32,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            noise_sigma: 2.0,
            exposure_s: 0.0,
            blur_samples: 1,
        }
    }
}

impl SensorConfig {
    /// Instants at which to sample object and head for a frame captured at `t_capture_s`:
    /// `blur_samples` instants evenly spread (midpoint rule) over the exposure that ends then.
    /// With one sample (no blur) that is the capture instant itself.
    pub fn sample_times(&self, t_capture_s: f64) -> impl Iterator<Item = f64> {
        let n = self.blur_samples.max(1);
        let exposure = if n == 1 { 0.0 } else { self.exposure_s };
        (0..n).map(move |i| t_capture_s - exposure * (1.0 - (i as f64 + 0.5) / n as f64))
    }
}

/// Largest number of motion-blur sub-frames accepted.
pub const MAX_BLUR_SAMPLES: u32 = 64;

fn positive(field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::field(
            field,
            format!("must be > 0, got {}", crate::fmt::short(v)),
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::field(
            field,
            format!("must be >= 0, got {}", crate::fmt::short(v)),
        ))
    }
}

fn finite3(field: &str, v: &[f64; 3]) -> Result<(), SceneError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(SceneError::field(
            field,
            format!("must be finite, got {v:?}"),
        ))
    }
}

fn positive3(field: &str, v: &[f64; 3]) -> Result<(), SceneError> {
    if v.iter().all(|x| x.is_finite() && *x > 0.0) {
        Ok(())
    } else {
        Err(SceneError::field(
            field,
            format!("must have 3 entries > 0, got {v:?}"),
        ))
    }
}

impl SceneConfig {
    /// Checks every range the renderer relies on; the error names the field, e.g.
    /// `scene.target.radius_m must be > 0, got -1`. Checks that need the camera (cameras inside
    /// the room) happen in [`Self::validate_for`].
    pub fn validate(&self) -> Result<(), SceneError> {
        positive("scene.target.radius_m", self.target.radius())?;
        validate_light(&self.light)?;
        match &self.background {
            BackgroundConfig::Room(r) => validate_room(r)?,
            BackgroundConfig::Image(im) => {
                validate_asset_path("scene.background.path", &im.path)?;
                let h = im.hfov_deg;
                if !(h.is_finite() && h > 0.0 && h < 180.0) {
                    return Err(SceneError::field(
                        "scene.background.hfov_deg",
                        format!("must be in (0, 180), got {h}"),
                    ));
                }
            }
            BackgroundConfig::Plain(_) => {}
        }
        validate_distractors(&self.distractors)?;
        validate_sensor(&self.sensor)
    }
}

/// The light: a finite, non-zero direction and non-negative levels.
fn validate_light(l: &LightConfig) -> Result<(), SceneError> {
    finite3("scene.light.direction", &l.direction)?;
    if l.direction.iter().map(|x| x * x).sum::<f64>() < 1e-18 {
        return Err(SceneError::field(
            "scene.light.direction",
            format!("must not be zero, got {:?}", l.direction),
        ));
    }
    non_negative("scene.light.ambient", l.ambient)?;
    non_negative("scene.light.intensity", l.intensity)
}

/// The room: its size and centre, and a texel density whose textures fit in memory.
fn validate_room(r: &RoomConfig) -> Result<(), SceneError> {
    positive3("scene.background.size_m", &r.size_m)?;
    finite3("scene.background.centre_m", &r.centre_m)?;
    let tpm = r.texels_per_m;
    if !(tpm.is_finite() && (4.0..=512.0).contains(&tpm)) {
        return Err(SceneError::field(
            "scene.background.texels_per_m",
            format!("must be in [4, 512], got {tpm}"),
        ));
    }
    let side = r.size_m.iter().fold(0f64, |a, &b| a.max(b)) * tpm;
    if side > MAX_SIDE as f64 {
        return Err(SceneError::field(
            "scene.background.texels_per_m",
            format!(
                "gives {side:.0} texels along the longest side (size_m {:?}), more \
                 than {MAX_SIDE}: lower it",
                r.size_m
            ),
        ));
    }
    let texels = (r.size_m[0] * r.size_m[1] * tpm * tpm)
        .max((r.size_m[0].max(r.size_m[1])) * r.size_m[2] * tpm * tpm);
    if texels > MAX_FACE_TEXELS {
        return Err(SceneError::field(
            "scene.background.texels_per_m",
            format!(
                "gives {texels:.0} texels on the largest face (size_m {:?}), more \
                 than {MAX_FACE_TEXELS:.0}: lower it",
                r.size_m
            ),
        ));
    }
    Ok(())
}

/// The distractors: not too many, each with a finite pose and a positive size.
fn validate_distractors(distractors: &[Distractor]) -> Result<(), SceneError> {
    if distractors.len() > MAX_DISTRACTORS {
        return Err(SceneError::field(
            "scene.distractors",
            format!(
                "may hold at most {} objects, got {}",
                MAX_DISTRACTORS,
                distractors.len()
            ),
        ));
    }
    for (i, d) in distractors.iter().enumerate() {
        let p = format!("scene.distractors[{i}]");
        match d {
            Distractor::Sphere(s) => {
                finite3(&format!("{p}.position_m"), &s.position_m)?;
                positive(&format!("{p}.radius_m"), s.radius_m)?;
            }
            Distractor::Box(b) => {
                finite3(&format!("{p}.position_m"), &b.position_m)?;
                positive3(&format!("{p}.size_m"), &b.size_m)?;
                if !b.yaw_deg.is_finite() {
                    return Err(SceneError::field(
                        format!("{p}.yaw_deg"),
                        format!("must be finite, got {}", b.yaw_deg),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The sensor: noise, exposure and blur sample count in range.
fn validate_sensor(s: &SensorConfig) -> Result<(), SceneError> {
    non_negative("scene.sensor.noise_sigma", s.noise_sigma)?;
    if s.noise_sigma > 50.0 {
        return Err(SceneError::field(
            "scene.sensor.noise_sigma",
            format!("must be <= 50, got {}", s.noise_sigma),
        ));
    }
    non_negative("scene.sensor.exposure_s", s.exposure_s)?;
    if !(1..=MAX_BLUR_SAMPLES).contains(&s.blur_samples) {
        return Err(SceneError::field(
            "scene.sensor.blur_samples",
            format!("must be in [1, {MAX_BLUR_SAMPLES}], got {}", s.blur_samples),
        ));
    }
    Ok(())
}

impl SceneConfig {
    /// [`Self::validate`] plus what the renderer needs of the camera: an image of at least one
    /// pixel, no lens distortion (not rendered yet), finite parameters, and both optical centres
    /// inside the room (at least 1 cm from every face).
    pub fn validate_for(&self, head: &Head) -> Result<(), SceneError> {
        self.validate()?;
        let k = head.intrinsics();
        // Where the cameras' axes are, and how far from there an optical centre can swing.
        let (position, reach) = match head {
            Head::Shared(rig) => (rig.head_position, 0.5 * rig.baseline_m),
            Head::Vergence {
                mount, baseline_m, ..
            } => (mount.position, 0.5 * baseline_m),
            Head::Independent { left, right, .. } => {
                let mid = head.centre();
                (mid, 0.5 * (left.position - right.position).norm())
            }
        };
        if k.width == 0 || k.height == 0 {
            return Err(SceneError::UnsupportedCamera(CameraRefusal::NoPixels {
                width: k.width,
                height: k.height,
            }));
        }
        if k.k1 != 0.0 || k.k2 != 0.0 {
            return Err(SceneError::UnsupportedCamera(CameraRefusal::Distortion {
                k1: k.k1,
                k2: k.k2,
            }));
        }
        let finite = [k.focal_wide_px, k.cx, k.cy, reach]
            .iter()
            .chain(position.iter())
            .all(|x| x.is_finite());
        if !finite || k.focal_wide_px <= 0.0 || reach < 0.0 {
            return Err(SceneError::UnsupportedCamera(CameraRefusal::Parameters {
                focal_px: k.focal_wide_px,
                cx: k.cx,
                cy: k.cy,
                baseline_m: 2.0 * reach,
                head: [position.x, position.y, position.z],
            }));
        }
        if let BackgroundConfig::Room(r) = &self.background {
            // The optical centres stay within baseline / 2 of the head whatever the pose.
            let margin = reach + 0.01;
            let inside = (0..3).all(|i| {
                let (c, h) = (r.centre_m[i], 0.5 * r.size_m[i]);
                let p = position[i];
                p > c - h + margin && p < c + h - margin
            });
            if !inside {
                return Err(SceneError::field(
                    "scene.background.centre_m",
                    format!(
                        "puts the cameras outside the room: the head at {:?} must be at least \
                         {margin:.3} m inside the box of size {:?} centred at {:?}",
                        position.coords.as_slice(),
                        r.size_m,
                        r.centre_m
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Upper bound on one room face's texture, texels (16 M texels = 64 MiB; its levels take as
/// much again three times over).
const MAX_FACE_TEXELS: f64 = 16.0 * 1024.0 * 1024.0;

/// Backdrop paths stay inside the project's `assets/` folder: relative, no `..`.
fn validate_asset_path(field: &str, path: &str) -> Result<(), SceneError> {
    use std::path::{Component, Path};
    let p = Path::new(path);
    let mut comps = p.components();
    let under_assets = matches!(comps.next(), Some(Component::Normal(c)) if c == "assets");
    let clean = p.components().all(|c| matches!(c, Component::Normal(_)));
    if !under_assets || !clean || p.components().count() < 2 {
        return Err(SceneError::field(
            field,
            format!("must be a relative path under assets/ without `..`, got {path:?}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<SceneConfig, toml::de::Error> {
        toml::from_str(s)
    }

    #[test]
    fn empty_table_gives_the_defaults_and_they_validate() {
        let c = parse("").unwrap();
        assert_eq!(c, SceneConfig::default());
        c.validate().unwrap();
    }

    #[test]
    fn defaults_roundtrip_through_toml() {
        let c = SceneConfig {
            distractors: vec![
                Distractor::Sphere(SphereDistractor::default()),
                Distractor::Box(BoxDistractor::default()),
            ],
            ..SceneConfig::default()
        };
        let s = toml::to_string(&c).unwrap();
        assert_eq!(parse(&s).unwrap(), c);
    }

    #[test]
    fn kinds_and_shapes_parse() {
        let c = parse(
            r#"
            antialias = false
            [target]
            radius_m = 0.2
            [background]
            kind = "image"
            path = "assets/x.png"
            [[distractors]]
            shape = "box"
            size_m = [1, 2, 3]
            [[distractors]]
            shape = "sphere"
            colour = [1, 2, 3]
            "#,
        )
        .unwrap();
        assert!(!c.antialias);
        assert_eq!(c.target.radius(), 0.2);
        assert!(matches!(c.background, BackgroundConfig::Image(ref i) if i.path == "assets/x.png"));
        assert!(matches!(c.distractors[0], Distractor::Box(b) if b.size_m == [1.0, 2.0, 3.0]));
        assert!(matches!(c.distractors[1], Distractor::Sphere(s) if s.colour == [1, 2, 3]));
        c.validate().unwrap();
    }

    #[test]
    fn unknown_fields_are_rejected_at_every_level() {
        for bad in [
            "colour = 1",
            "[target]\nradius = 1",
            "[background]\nkind = \"room\"\nsize = [1, 2, 3]",
            "[background]\nkind = \"plain\"\ncolor = [1, 2, 3]",
            "[background]\nkind = \"forest\"",
            "[[distractors]]\nshape = \"sphere\"\nsize_m = 1",
            "[[distractors]]\nshape = \"box\"\nradius_m = 1",
            "[sensor]\nnoise = 1",
        ] {
            assert!(parse(bad).is_err(), "accepted: {bad}");
        }
    }

    #[test]
    fn validation_names_the_field_and_the_value() {
        let mut c = SceneConfig::default();
        c.target.radius_m = Some(-1.0);
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "scene.target.radius_m must be > 0, got -1"
        );

        let c = SceneConfig {
            distractors: vec![
                Distractor::Box(BoxDistractor::default()),
                Distractor::Sphere(SphereDistractor {
                    radius_m: 0.0,
                    ..Default::default()
                }),
            ],
            ..SceneConfig::default()
        };
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "scene.distractors[1].radius_m must be > 0, got 0"
        );

        type Mutation = fn(&mut SceneConfig);
        let cases: Vec<(Mutation, &str)> = vec![
            (|c| c.light.direction = [0.0; 3], "scene.light.direction"),
            (|c| c.light.ambient = f64::NAN, "scene.light.ambient"),
            (|c| c.sensor.blur_samples = 0, "scene.sensor.blur_samples"),
            (|c| c.sensor.exposure_s = -0.01, "scene.sensor.exposure_s"),
            (|c| c.sensor.noise_sigma = 51.0, "scene.sensor.noise_sigma"),
            (
                |c| {
                    c.background = BackgroundConfig::Room(RoomConfig {
                        size_m: [1.0, 0.0, 1.0],
                        ..Default::default()
                    })
                },
                "scene.background.size_m",
            ),
            (
                |c| {
                    c.background = BackgroundConfig::Room(RoomConfig {
                        texels_per_m: 500.0,
                        size_m: [100.0, 100.0, 3.0],
                        ..Default::default()
                    })
                },
                "scene.background.texels_per_m",
            ),
            (
                // Few texels in all, but too many along one side for the sampler.
                |c| {
                    c.background = BackgroundConfig::Room(RoomConfig {
                        texels_per_m: 100.0,
                        size_m: [200.0, 1.0, 1.0],
                        ..Default::default()
                    })
                },
                "scene.background.texels_per_m",
            ),
            (
                |c| {
                    c.background = BackgroundConfig::Image(ImageBackdropConfig {
                        path: "assets/../secret.png".into(),
                        ..Default::default()
                    })
                },
                "scene.background.path",
            ),
            (
                |c| {
                    c.background = BackgroundConfig::Image(ImageBackdropConfig {
                        path: "/etc/x.png".into(),
                        ..Default::default()
                    })
                },
                "scene.background.path",
            ),
        ];
        for (mutate, field) in cases {
            let mut c = SceneConfig::default();
            mutate(&mut c);
            let msg = c.validate().unwrap_err().to_string();
            assert!(msg.starts_with(field), "{msg} should name {field}");
        }
    }

    #[test]
    fn sample_times_cover_the_exposure_ending_at_the_capture() {
        let s = SensorConfig {
            exposure_s: 0.02,
            blur_samples: 4,
            ..Default::default()
        };
        let t: Vec<f64> = s.sample_times(1.0).collect();
        assert_eq!(t.len(), 4);
        assert!((t[0] - (1.0 - 0.0175)).abs() < 1e-12);
        assert!((t[3] - (1.0 - 0.0025)).abs() < 1e-12);
        assert!(
            (t.iter().sum::<f64>() / 4.0 - 0.99).abs() < 1e-12,
            "mean at mid-exposure"
        );
        let one: Vec<f64> = SensorConfig::default().sample_times(2.5).collect();
        assert_eq!(one, vec![2.5]);
    }
}
