//! What a run keeps of its past, in memory that does not grow with its duration: a decimated
//! trace for the metrics and the stability verdict, frame statistics, and the recent head
//! poses a camera's exposure looks back on. Everything else goes to the observer (files).
//!
//! Decimation: a buffer keeps every `stride`-th sample; when it is full it drops every other
//! sample it holds and doubles the stride. Up to [`TRACE_CAPACITY`] samples (262 s at 1 kHz)
//! nothing is dropped, so results of shorter runs are exact; past it the verdict, the step
//! metrics and the latency quantiles are computed on evenly thinned samples (every 2nd, 4th,
//! ... step), while the RMS, maximum and final errors, the frame counters and the latency
//! mean and maximum stay exact (they are accumulated online).

use vision::head::PairPose;

/// Samples a decimated buffer holds at most (per field of the trace, per frame statistic).
pub const TRACE_CAPACITY: usize = 1 << 18;

/// The stride logic of a decimated buffer.
#[derive(Debug, Clone, Copy)]
struct Decimator {
    stride: u64,
    seen: u64,
}

impl Default for Decimator {
    fn default() -> Self {
        Self { stride: 1, seen: 0 }
    }
}

impl Decimator {
    /// For the next sample, with the buffer holding `len`: whether to halve the buffer first
    /// (keep every other sample it holds), and whether to keep the sample.
    fn offer(&mut self, len: usize) -> (bool, bool) {
        // The stride is a power of two: a mask instead of a division on every step.
        let i = self.seen;
        self.seen += 1;
        if i & (self.stride - 1) != 0 {
            return (false, false);
        }
        if len >= TRACE_CAPACITY {
            self.stride *= 2;
            return (true, i & (self.stride - 1) == 0);
        }
        (false, true)
    }

    /// Whether every sample offered was kept.
    fn exact(&self) -> bool {
        self.stride == 1
    }
}

fn keep_even<T>(v: &mut Vec<T>) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        i % 2 == 1
    });
}

/// One physics step as the metrics and the verdict need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceSample {
    pub t_s: f64,
    pub pan_rad: f64,
    pub tilt_rad: f64,
    pub target_pan_rad: f64,
    pub target_tilt_rad: f64,
    pub gaze_error_rad: f64,
    pub saturated: bool,
}

/// Per-step trace kept for metrics and the stability verdict (decimated past
/// [`TRACE_CAPACITY`] samples, see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub t_s: Vec<f64>,
    pub pan_rad: Vec<f64>,
    pub tilt_rad: Vec<f64>,
    pub target_pan_rad: Vec<f64>,
    pub target_tilt_rad: Vec<f64>,
    pub gaze_error_rad: Vec<f64>,
    pub saturated: Vec<bool>,
    decimator: Decimator,
    last: Option<TraceSample>,
}

impl Trace {
    pub fn push(&mut self, s: TraceSample) {
        self.last = Some(s);
        let (halve, keep) = self.decimator.offer(self.t_s.len());
        if halve {
            self.halve();
        }
        if keep {
            self.keep(s);
        }
    }

    fn keep(&mut self, s: TraceSample) {
        self.t_s.push(s.t_s);
        self.pan_rad.push(s.pan_rad);
        self.tilt_rad.push(s.tilt_rad);
        self.target_pan_rad.push(s.target_pan_rad);
        self.target_tilt_rad.push(s.target_tilt_rad);
        self.gaze_error_rad.push(s.gaze_error_rad);
        self.saturated.push(s.saturated);
    }

    fn halve(&mut self) {
        keep_even(&mut self.t_s);
        keep_even(&mut self.pan_rad);
        keep_even(&mut self.tilt_rad);
        keep_even(&mut self.target_pan_rad);
        keep_even(&mut self.target_tilt_rad);
        keep_even(&mut self.gaze_error_rad);
        keep_even(&mut self.saturated);
    }

    /// Ends the trace with the last sample pushed, if decimation skipped it (the final value
    /// of a step response is the run's last sample).
    pub fn finish(&mut self) {
        if let Some(s) = self.last {
            if self.t_s.last() != Some(&s.t_s) {
                self.keep(s);
            }
        }
    }

    /// Whether every step is in the trace (no decimation happened).
    pub fn is_exact(&self) -> bool {
        self.decimator.exact()
    }
}

/// The tracking error accumulated over every step (exact whatever the decimation).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ErrorStats {
    pub steps: u64,
    /// Sum of the squared gaze error, deg^2.
    pub sum_sq_deg2: f64,
    pub max_deg: f64,
    pub last_deg: Option<f64>,
}

impl ErrorStats {
    pub fn push(&mut self, gaze_error_rad: f64) {
        let e = gaze_error_rad.to_degrees();
        self.steps += 1;
        self.sum_sq_deg2 += e * e;
        self.max_deg = self.max_deg.max(e);
        self.last_deg = Some(e);
    }

    pub fn rms_deg(&self) -> f64 {
        (self.sum_sq_deg2 / self.steps.max(1) as f64).sqrt()
    }
}

/// A sample of values with its exact count, sum and maximum: quantiles come from the kept
/// (possibly decimated) values, the mean and the maximum from every value.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    pub kept: Vec<f64>,
    pub count: u64,
    pub sum: f64,
    pub max: f64,
    decimator: Decimator,
}

impl Sample {
    pub fn push(&mut self, v: f64) {
        self.max = if self.count == 0 { v } else { self.max.max(v) };
        self.count += 1;
        self.sum += v;
        let (halve, keep) = self.decimator.offer(self.kept.len());
        if halve {
            keep_even(&mut self.kept);
        }
        if keep {
            self.kept.push(v);
        }
    }

    /// Whether every value is kept.
    pub fn is_exact(&self) -> bool {
        self.decimator.exact()
    }
}

/// Stereo depth against the truth over the frames that measured one (exact, every frame).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DepthErrors {
    pub frames: u64,
    /// Sum of measured minus true depth, m.
    pub sum_m: f64,
    pub sum_sq_m2: f64,
    pub max_abs_m: f64,
    /// Largest error over its frame's disparity-quantisation bound `Z^2 * 0.5 px / (f B)`.
    pub max_over_bound: f64,
}

impl DepthErrors {
    /// A frame's measured and true depth and the bound its disparity quantisation sets.
    pub fn push(&mut self, measured_m: f64, true_m: f64, bound_m: f64) {
        let e = measured_m - true_m;
        if !e.is_finite() {
            return;
        }
        self.frames += 1;
        self.sum_m += e;
        self.sum_sq_m2 += e * e;
        self.max_abs_m = self.max_abs_m.max(e.abs());
        self.max_over_bound = self.max_over_bound.max(e.abs() / bound_m);
    }
}

/// A processed frame as the lost-target fraction of the verdict needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessedFrame {
    pub t_capture_s: f64,
    pub lost: bool,
}

/// Frame counters and latencies.
#[derive(Debug, Clone, Default)]
pub struct FrameStats {
    pub frames: u64,
    pub dropped: u64,
    /// Processed frames in which the target was not found.
    pub lost: u64,
    /// Arrivals older than a measurement already applied (out of order), ignored.
    pub stale: u64,
    /// Processed frames (decimated like the trace).
    pub processed: Vec<ProcessedFrame>,
    processed_decimator: Decimator,
    /// Latency of every processed frame, s.
    pub latencies_s: Sample,
    /// Wall-clock pipeline time of every processed frame, s (measured sources only).
    pub processing_s: Sample,
    /// Time the first measurement arrived, s.
    pub first_arrival_s: Option<f64>,
    /// Measured stereo depth against the truth.
    pub depth_errors: DepthErrors,
    /// A vergence head's depth from its vergence angle at each processed frame's capture,
    /// against the truth (the bound is the stereo depth's, to compare them).
    pub vergence_depth_errors: DepthErrors,
}

impl FrameStats {
    pub fn push_processed(&mut self, f: ProcessedFrame) {
        let (halve, keep) = self.processed_decimator.offer(self.processed.len());
        if halve {
            keep_even(&mut self.processed);
        }
        if keep {
            self.processed.push(f);
        }
    }

    /// Processed frames captured at or after `t`, and how many of them lost the target (of
    /// the kept ones: their ratio is the lost fraction, decimated or not).
    pub fn processed_since(&self, t: f64) -> (usize, usize) {
        let since = self.processed.iter().filter(|f| f.t_capture_s >= t);
        since.fold((0, 0), |(n, lost), f| (n + 1, lost + usize::from(f.lost)))
    }
}

/// The head poses of the last `capacity` physics steps, for a camera whose exposure looks
/// back in time (motion blur).
#[derive(Debug, Clone)]
pub struct PoseHistory {
    poses: std::collections::VecDeque<PairPose>,
    /// Step index of `poses[0]`.
    first_step: u64,
    capacity: usize,
}

impl PoseHistory {
    pub fn new(capacity: usize) -> Self {
        Self {
            poses: std::collections::VecDeque::with_capacity(capacity.min(1 << 16)),
            first_step: 0,
            capacity: capacity.max(1),
        }
    }

    /// Records the pose of the next step.
    pub fn push(&mut self, pose: PairPose) {
        if self.poses.len() == self.capacity {
            self.poses.pop_front();
            self.first_step += 1;
        }
        self.poses.push_back(pose);
    }

    /// Pose of step `step`, held at the oldest and newest ones kept.
    pub fn at_step(&self, step: u64) -> PairPose {
        let i = step.saturating_sub(self.first_step) as usize;
        self.poses[i.min(self.poses.len() - 1)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panned(pan: f64) -> PairPose {
        PairPose::shared(vision::camera::HeadPose {
            pan,
            ..Default::default()
        })
    }

    #[test]
    fn decimation_keeps_evenly_spaced_samples_within_capacity() {
        let mut s = Sample::default();
        let n = 3 * TRACE_CAPACITY as u64 + 5;
        for i in 0..n {
            s.push(i as f64);
        }
        assert!(s.kept.len() <= TRACE_CAPACITY);
        assert!(!s.is_exact());
        // every 4th value, from 0
        assert!(s.kept.iter().enumerate().all(|(k, v)| *v == (4 * k) as f64));
        assert_eq!(s.count, n);
        assert_eq!(s.max, (n - 1) as f64);
        assert_eq!(s.sum, (0..n).map(|i| i as f64).sum::<f64>());
    }

    #[test]
    fn short_samples_are_exact_and_the_trace_ends_on_its_last_step() {
        let mut tr = Trace::default();
        let sample = |i: usize| TraceSample {
            t_s: i as f64,
            pan_rad: 0.0,
            tilt_rad: 0.0,
            target_pan_rad: 0.0,
            target_tilt_rad: 0.0,
            gaze_error_rad: 0.0,
            saturated: false,
        };
        for i in 0..1000 {
            tr.push(sample(i));
        }
        tr.finish();
        assert!(tr.is_exact());
        assert_eq!(tr.t_s.len(), 1000);
        let mut long = Trace::default();
        for i in 0..=TRACE_CAPACITY {
            long.push(sample(i));
        }
        long.finish();
        assert!(!long.is_exact());
        assert_eq!(long.t_s.last(), Some(&(TRACE_CAPACITY as f64)));
        assert!(long.t_s.len() <= TRACE_CAPACITY + 1);
    }

    #[test]
    fn pose_history_forgets_old_steps() {
        let mut h = PoseHistory::new(3);
        for i in 0..10 {
            h.push(panned(i as f64));
        }
        assert_eq!(h.at_step(9).left.pan, 9.0);
        assert_eq!(h.at_step(7).left.pan, 7.0);
        assert_eq!(
            h.at_step(2).left.pan,
            7.0,
            "older steps are held at the oldest kept"
        );
        assert_eq!(h.at_step(20).left.pan, 9.0);
    }

    /// A trace sample whose every field is a different function of `i`.
    fn numbered(i: usize) -> TraceSample {
        let x = i as f64;
        TraceSample {
            t_s: x,
            pan_rad: 2.0 * x,
            tilt_rad: -x,
            target_pan_rad: x + 0.5,
            target_tilt_rad: x - 0.25,
            gaze_error_rad: 3.0 * x,
            saturated: i.is_multiple_of(3),
        }
    }

    #[test]
    fn a_decimated_trace_keeps_whole_samples_every_field_from_the_same_step() {
        let mut tr = Trace::default();
        let n = 3 * TRACE_CAPACITY + 6;
        for i in 0..n {
            tr.push(numbered(i));
        }
        tr.finish();
        // every 4th step, from 0, then the last one
        let k = tr.t_s.len();
        assert_eq!(k, (n - 1) / 4 + 2);
        for j in 0..k {
            let i = if j == k - 1 { n - 1 } else { 4 * j };
            let s = numbered(i);
            let got = TraceSample {
                t_s: tr.t_s[j],
                pan_rad: tr.pan_rad[j],
                tilt_rad: tr.tilt_rad[j],
                target_pan_rad: tr.target_pan_rad[j],
                target_tilt_rad: tr.target_tilt_rad[j],
                gaze_error_rad: tr.gaze_error_rad[j],
                saturated: tr.saturated[j],
            };
            assert_eq!(got, s, "kept sample {j}");
        }
        // a trace that ended on a kept step does not repeat it
        let mut even = Trace::default();
        for i in 0..=4 * TRACE_CAPACITY {
            even.push(numbered(i));
        }
        even.finish();
        assert_eq!(even.t_s.last(), Some(&((4 * TRACE_CAPACITY) as f64)));
        assert_ne!(even.t_s[even.t_s.len() - 2], even.t_s[even.t_s.len() - 1]);
    }

    #[test]
    fn error_statistics_are_exact_over_every_step() {
        let mut e = ErrorStats::default();
        assert_eq!(e.rms_deg(), 0.0, "no steps: no error");
        assert_eq!(e.last_deg, None);
        for d in [3.0f64, -4.0, 1.0, 0.0] {
            e.push(d.to_radians());
        }
        assert_eq!(e.steps, 4);
        // sqrt((9 + 16 + 1 + 0) / 4)
        assert!(
            (e.rms_deg() - 6.5f64.sqrt()).abs() < 1e-12,
            "{}",
            e.rms_deg()
        );
        assert!((e.max_deg - 3.0).abs() < 1e-12);
        assert_eq!(e.last_deg, Some(0.0));
    }

    #[test]
    fn a_sample_of_negative_values_has_a_negative_maximum() {
        let mut s = Sample::default();
        for v in [-3.0, -1.0, -2.0] {
            s.push(v);
        }
        assert_eq!((s.count, s.sum, s.max), (3, -6.0, -1.0));
        assert_eq!(s.kept, [-3.0, -1.0, -2.0]);
        assert!(s.is_exact());
    }

    #[test]
    fn processed_frames_count_from_a_capture_time_on_and_thin_like_the_trace() {
        let mut f = FrameStats::default();
        for k in 0..10 {
            f.push_processed(ProcessedFrame {
                t_capture_s: 0.1 * k as f64,
                lost: k % 4 == 1,
            });
        }
        // captured at or after 0.5 s: frames 5..9, of which 5 and 9 lost
        assert_eq!(f.processed_since(0.5), (5, 2));
        assert_eq!(f.processed_since(0.0), (10, 3));
        assert_eq!(f.processed_since(1.0), (0, 0));
        let mut long = FrameStats::default();
        for k in 0..2 * TRACE_CAPACITY - 1 {
            long.push_processed(ProcessedFrame {
                t_capture_s: k as f64,
                lost: k % 2 == 0,
            });
        }
        assert_eq!(long.processed.len(), TRACE_CAPACITY);
        // every other frame kept, from 0: each of them lost
        assert!(long
            .processed
            .iter()
            .enumerate()
            .all(|(j, p)| p.t_capture_s == (2 * j) as f64 && p.lost));
    }

    #[test]
    fn a_pose_history_holds_at_least_one_pose() {
        let mut h = PoseHistory::new(0);
        h.push(panned(1.0));
        h.push(panned(2.0));
        assert_eq!(h.at_step(0).left.pan, 2.0);
        assert_eq!(h.at_step(1).left.pan, 2.0);
        let mut h = PoseHistory::new(2);
        for i in 0..3 {
            h.push(panned(i as f64));
        }
        // steps 1 and 2 kept
        assert_eq!(
            [
                h.at_step(0).left.pan,
                h.at_step(1).left.pan,
                h.at_step(2).left.pan
            ],
            [1.0, 1.0, 2.0]
        );
    }
}
