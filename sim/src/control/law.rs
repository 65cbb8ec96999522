//! The outer law as a plugin: what a law is handed (its context, an arriving measurement),
//! what it answers (setpoints), its kind (name, constructor, linear form) and its errors.

use crate::model::{
    Axes, AxisName, Camera, InnerLoop, LawSpec, LinearLaw, Outer, PixelToAngleKind,
};
use vision::camera::{HeadPose, Intrinsics};
use vision::measurement::Measurement;

/// Inner-loop setpoints for the three axes (radians, radians, zoom factor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoints {
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
}

/// A bad law parameter: the field (inside `[outer]`) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {message}")]
pub struct LawError {
    pub field: String,
    pub message: String,
}

impl LawError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Deserializes a law's `[outer.params]` with the field path kept for the error (use
/// `#[serde(deny_unknown_fields)]` on `T` so that typos are caught).
pub fn parse_params<T: serde::de::DeserializeOwned>(params: &toml::Table) -> Result<T, LawError> {
    vision::registry::parse_params(params).map_err(|e| {
        let field = if e.field == "." {
            "params".to_string()
        } else {
            format!("params.{}", e.field)
        };
        LawError::new(field, e.message)
    })
}

/// What a law knows of the head for the whole run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawContext {
    /// Position range of pan and tilt, rad (a law with an integrator needs it for anti-windup).
    pub limits: [(f64, f64); 2],
    /// Initial pan and tilt, rad: the setpoints before the first measurement.
    pub initial: [f64; 2],
    /// Camera frame period, s.
    pub frame_period_s: f64,
    /// Physics step, s.
    pub dt_s: f64,
    /// Linear models of the pan and tilt loops (inner PI and drive), for laws that run an
    /// internal model or compensate the axes' own lag.
    pub axes: [InnerLoop; 2],
}

impl LawContext {
    /// What a law knows of a head: the pan and tilt axes' ranges, starting positions and
    /// inner loops, the camera's frame period and the physics step.
    pub fn of_head(axes: &Axes, camera: &Camera, dt_s: f64) -> Self {
        LawContext {
            limits: [(axes.pan.min, axes.pan.max), (axes.tilt.min, axes.tilt.max)],
            initial: [axes.pan.initial, axes.tilt.initial],
            frame_period_s: camera.frame_period_s(),
            dt_s,
            axes: [axes.pan.inner_loop(), axes.tilt.inner_loop()],
        }
    }
}

/// One measurement as it reaches the outer loop, after its dead-time.
#[derive(Debug, Clone, Copy)]
pub struct Arrival<'a> {
    /// Now (arrival), s.
    pub t_s: f64,
    /// Capture time of the frame, s.
    pub t_capture_s: f64,
    /// The frame's dead-time, s (`t_s - t_capture_s` up to the physics step).
    pub latency_s: f64,
    /// Head pose when the frame was captured.
    pub pose_at_capture: HeadPose,
    /// Head pose now.
    pub pose_now: HeadPose,
    /// `None` when the frame lost the target.
    pub measurement: Option<&'a Measurement>,
    /// Angular error of the target at capture `[pan, tilt]`, rad (pan positive right, tilt
    /// positive up), through the scenario's pixel-to-angle conversion; `None` when lost.
    pub error_rad: Option<[f64; 2]>,
}

/// An outer control law for pan and tilt.
pub trait Law: Send {
    /// A measurement arrived (or a frame that lost the target did): the new pan and tilt
    /// setpoints, or `None` to keep the ones in force. An error stops the run (a plugin that
    /// failed, e.g. a Python law that raised), as a vision stage's error does.
    fn update(&mut self, arrival: &Arrival) -> LawOutput;

    /// Called every physics step before the axes integrate, with the head's pose now: a law
    /// that acts between measurements (prediction, feedforward) returns new setpoints here.
    fn tick(&mut self, _t_s: f64, _pose: &HeadPose) -> LawOutput {
        Ok(None)
    }

    /// Back to the state it was built in (a new run), as a vision stage's `reset`.
    fn reset(&mut self) {}
}

/// What a law answers: new setpoints, none (keep those in force), or its failure.
pub type LawOutput = Result<Option<[f64; 2]>, LawError>;

impl<L: Law + ?Sized> Law for Box<L> {
    fn update(&mut self, arrival: &Arrival) -> LawOutput {
        (**self).update(arrival)
    }
    fn tick(&mut self, t_s: f64, pose: &HeadPose) -> LawOutput {
        (**self).tick(t_s, pose)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}

/// Angular error of the target seen in a measurement, radians (pan positive right, tilt
/// positive up), through the pixel-to-angle conversion the scenario chose.
pub fn angular_error(
    outer: &Outer,
    intrinsics: &Intrinsics,
    zoom_at_capture: f64,
    m: &Measurement,
) -> [f64; 2] {
    let f = match outer.pixel_to_angle {
        PixelToAngleKind::CurrentFocal => intrinsics.focal_px(zoom_at_capture),
        PixelToAngleKind::Calibrated => intrinsics.focal_px(outer.calibration_zoom),
    };
    [(m.err_x_px / f).atan(), -(m.err_y_px / f).atan()]
}

/// A kind of law: a name, a one-line description, and a constructor.
pub trait LawKind: Send + Sync {
    /// The `law` string in a scenario.
    fn name(&self) -> &'static str;
    /// One line for listings.
    fn summary(&self) -> &'static str;
    /// Builds the law for one run. Called once while the scenario is validated (so a bad
    /// parameter is reported with the file and line) and once per run.
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError>;
    /// The law's linear form on one axis for the frequency-domain analysis, from its spec
    /// alone (nothing is built), or `None` when it has none: the analysis then says so
    /// instead of guessing.
    fn linear_model(&self, _spec: &LawSpec, _axis: AxisName) -> Option<LinearLaw> {
        None
    }
    /// Whether `[outer.predictor]` may wrap the law (its measured target angle is the head's
    /// angle plus the error, which a constant-velocity filter can follow).
    fn takes_predictor(&self) -> bool {
        false
    }
}

impl<K: LawKind + ?Sized> LawKind for &K {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn summary(&self) -> &'static str {
        (**self).summary()
    }
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        (**self).build(spec, ctx)
    }
    fn linear_model(&self, spec: &LawSpec, axis: AxisName) -> Option<LinearLaw> {
        (**self).linear_model(spec, axis)
    }
    fn takes_predictor(&self) -> bool {
        (**self).takes_predictor()
    }
}

#[cfg(test)]
mod tests {
    use super::{Arrival, Law, LawOutput};
    use vision::camera::HeadPose;

    /// Counts what it is asked.
    #[derive(Default)]
    struct Counting {
        updates: u32,
        ticks: u32,
        resets: u32,
    }

    impl Law for Counting {
        fn update(&mut self, _: &Arrival) -> LawOutput {
            self.updates += 1;
            Ok(Some([1.0, 2.0]))
        }
        fn tick(&mut self, _: f64, _: &HeadPose) -> LawOutput {
            self.ticks += 1;
            Ok(Some([3.0, 4.0]))
        }
        fn reset(&mut self) {
            self.resets += 1;
        }
    }

    /// Asks a law everything once, as the loop does, through `L`'s own impl.
    fn ask<L: Law>(law: &mut L, arrival: &Arrival) -> [LawOutput; 2] {
        let out = [law.update(arrival), law.tick(0.5, &arrival.pose_now)];
        law.reset();
        out
    }

    /// A boxed law (how the loop holds every law) passes each call to the law inside,
    /// `reset` included: a new run of a batch starts the law afresh.
    #[test]
    fn a_boxed_law_passes_every_call_on() {
        let pose = HeadPose {
            pan: 0.1,
            tilt: 0.2,
            zoom: 1.0,
        };
        let arrival = Arrival {
            t_s: 1.0,
            t_capture_s: 0.9,
            latency_s: 0.1,
            pose_at_capture: pose,
            pose_now: pose,
            measurement: None,
            error_rad: None,
        };
        let mut boxed = Box::new(Counting::default());
        let [update, tick] = ask(&mut boxed, &arrival);
        assert_eq!((update, tick), (Ok(Some([1.0, 2.0])), Ok(Some([3.0, 4.0]))));
        assert_eq!((boxed.updates, boxed.ticks, boxed.resets), (1, 1, 1));
    }
}
