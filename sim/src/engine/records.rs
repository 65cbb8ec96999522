//! What a run reports as it goes: one [`StepRecord`] per logged physics step
//! (`timeseries.csv`), one [`FrameRecord`] per camera frame (`frames.csv`), handed to an
//! [`Observer`].

use crate::source::{FrameTruth, MeasurementSource};
use crate::SimError;
use nalgebra::Point3;
use vision::camera::HeadPose;

/// One physics step as logged (`timeseries.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub t_s: f64,
    pub pan_rad: f64,
    pub tilt_rad: f64,
    pub zoom: f64,
    /// True bearings of the object from the head.
    pub target_pan_rad: f64,
    pub target_tilt_rad: f64,
    pub pan_setpoint_rad: f64,
    pub tilt_setpoint_rad: f64,
    pub zoom_setpoint: f64,
    /// Measured pixel error of the measurement in use (NaN before the first one, or when the
    /// last frame lost the target).
    pub err_x_px: f64,
    pub err_y_px: f64,
    /// Latency of the measurement in use (NaN before the first one).
    pub latency_s: f64,
    pub measurement_ok: bool,
    /// Angle between the gaze and the direction to the object, rad.
    pub gaze_error_rad: f64,
    /// Stereo depth of the measurement in use, m (NaN when none).
    pub depth_m: f64,
    /// Some axis limit was active during this step.
    pub saturated: bool,
    /// Each camera's own, left then right, for a head whose cameras move apart (the fields
    /// above are then the left camera's); `None` for a shared head.
    pub cameras: Option<[CameraStep; 2]>,
    /// A vergence head's depth from its vergence angle now (the fixation point's depth in the
    /// left camera; NaN while the optical axes do not meet ahead); `None` for the other heads.
    pub vergence_depth_m: Option<f64>,
}

/// One camera's part of a logged step (`timeseries.csv`'s `left_*` and `right_*` columns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraStep {
    pub pan_rad: f64,
    pub tilt_rad: f64,
    pub zoom: f64,
    /// True bearings of the object from the camera's mount, in the mount's frame.
    pub target_pan_rad: f64,
    pub target_tilt_rad: f64,
    pub pan_setpoint_rad: f64,
    pub tilt_setpoint_rad: f64,
    pub zoom_setpoint: f64,
    /// The pixel error in this camera's image of the measurement in use (NaN when none).
    pub err_x_px: f64,
    pub err_y_px: f64,
    /// Angle between this camera's optical axis and the direction to the object, rad.
    pub gaze_error_rad: f64,
    pub saturated: bool,
}

/// One camera frame as logged (`frames.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    pub frame: u64,
    pub t_capture_s: f64,
    /// Dropped because the single vision worker was busy.
    pub dropped: bool,
    /// Latency used for the frame (`tau_k`), s; NaN when dropped.
    pub latency_s: f64,
    /// Wall-clock pipeline time `L_k`, s, when measured; NaN otherwise.
    pub processing_s: f64,
    pub found: bool,
    pub err_x_px: f64,
    pub err_y_px: f64,
    pub depth_m: f64,
    pub truth: FrameTruth,
    pub stage_times_s: Vec<(String, f64)>,
    /// Head pose at the capture (for observers that draw what the head saw); the left
    /// camera's for a head whose cameras move apart.
    pub pose: HeadPose,
    /// Each camera's own, left then right, for a head whose cameras move apart; `None` for a
    /// shared head.
    pub cameras: Option<[CameraFrame; 2]>,
    /// A vergence head's depth from its vergence angle at the capture, as
    /// [`StepRecord::vergence_depth_m`].
    pub vergence_depth_m: Option<f64>,
    /// The measured target centre in the world, m (triangulated in the left camera the
    /// measurement was made in, then through its pose; NaN when none).
    pub target_world_m: Point3<f64>,
    /// The object's centre at the capture, world m.
    pub object_world_m: Point3<f64>,
}

/// One camera's part of a frame (`frames.csv`'s `left_*` and `right_*` columns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    pub pose: HeadPose,
    /// Measured pixel error in this camera's image (NaN when dropped or not found there).
    pub err_x_px: f64,
    pub err_y_px: f64,
    /// True pixel error of the object centre in this camera's image (NaN outside it).
    pub truth_err_x_px: f64,
    pub truth_err_y_px: f64,
}

/// Receives the run as it happens: the CLI writes files, batches keep nothing, an animation
/// draws frames. `frame` also gets the measurement source, so an observer can look at what the
/// source saw (the rendered images and the pipeline's state, for a rendered camera).
pub trait Observer {
    fn step(&mut self, _record: &StepRecord) -> Result<(), SimError> {
        Ok(())
    }
    /// Whether [`Observer::frame`] looks at the source's images
    /// ([`MeasurementSource::last_view`]): then the loop has the source complete each processed
    /// frame first (a rendered camera draws on demand only what the pipeline reads; for a
    /// dropped frame, the last processed one it still shows). Asked before each frame, so an
    /// observer that looks at some frames only says yes for those. The default, yes, is right
    /// for any observer; one that never looks says no.
    fn reads_frames(&self) -> bool {
        true
    }
    fn frame(
        &mut self,
        _record: &FrameRecord,
        _source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        Ok(())
    }
}

/// An observer that keeps nothing.
impl Observer for () {
    fn reads_frames(&self) -> bool {
        false
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        (**self).step(record)
    }
    fn reads_frames(&self) -> bool {
        (**self).reads_frames()
    }
    fn frame(
        &mut self,
        record: &FrameRecord,
        source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        (**self).frame(record, source)
    }
}

impl<O: Observer + ?Sized> Observer for Box<O> {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        (**self).step(record)
    }
    fn reads_frames(&self) -> bool {
        (**self).reads_frames()
    }
    fn frame(
        &mut self,
        record: &FrameRecord,
        source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        (**self).frame(record, source)
    }
}

/// Two observers, both told everything (first `A`, then `B`).
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        self.0.step(record)?;
        self.1.step(record)
    }
    fn reads_frames(&self) -> bool {
        self.0.reads_frames() || self.1.reads_frames()
    }
    fn frame(
        &mut self,
        record: &FrameRecord,
        source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        self.0.frame(record, source)?;
        self.1.frame(record, source)
    }
}

/// An optional observer (`None` keeps nothing).
impl<O: Observer> Observer for Option<O> {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        match self {
            Some(o) => o.step(record),
            None => Ok(()),
        }
    }
    fn reads_frames(&self) -> bool {
        self.as_ref().is_some_and(|o| o.reads_frames())
    }
    fn frame(
        &mut self,
        record: &FrameRecord,
        source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        match self {
            Some(o) => o.frame(record, source),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Observer;

    /// An observer that says whether it reads frames as told.
    struct Reads(bool);

    impl Observer for Reads {
        fn reads_frames(&self) -> bool {
            self.0
        }
    }

    /// One that leaves `reads_frames` to the trait.
    struct TraitDefault;

    impl Observer for TraitDefault {}

    /// Whether the loop completes a frame for its observer: yes by default (right for any
    /// observer), no for `()`, and for the wrappers what is inside says (either of a pair,
    /// nothing for `None`).
    #[test]
    fn the_wrappers_read_frames_when_what_they_hold_does() {
        assert!(TraitDefault.reads_frames());
        assert!(!().reads_frames());
        for inner in [false, true] {
            assert_eq!((&mut Reads(inner)).reads_frames(), inner);
            assert_eq!(Box::new(Reads(inner)).reads_frames(), inner);
            let boxed: Box<dyn Observer> = Box::new(Reads(inner));
            assert_eq!(boxed.reads_frames(), inner);
            assert_eq!(Some(Reads(inner)).reads_frames(), inner);
            for other in [false, true] {
                assert_eq!((Reads(inner), Reads(other)).reads_frames(), inner || other);
            }
        }
        assert!(!None::<Reads>.reads_frames());
    }
}
