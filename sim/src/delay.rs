//! The dead-time: frames wait in a delay line until capture time + latency, behind a vision
//! worker that is either single (drops frames while busy) or pipelined.

pub use crate::model::latency_steps;
use crate::model::ProcessingKind;
use crate::SimError;
use std::collections::VecDeque;
use vision::measurement::Measurement;

/// A processed frame waiting for its arrival.
#[derive(Debug, Clone)]
pub struct InFlight {
    pub frame: u64,
    pub capture_step: u64,
    pub arrival_step: u64,
    pub latency_s: f64,
    /// Head pose when the frame was captured (the `look_at` law needs it).
    pub pose_at_capture: vision::head::PairPose,
    pub measurement: Option<Measurement>,
}

/// Frames in flight, ordered by arrival (ties by capture), plus the worker's busy state.
#[derive(Debug, Clone)]
pub struct DelayLine {
    processing: ProcessingKind,
    busy_until_step: u64,
    queue: VecDeque<InFlight>,
}

/// Most frames a delay line holds in flight (a latency of this many frame periods, pipelined):
/// past it the run is refused rather than its memory growing with the latency.
pub const MAX_IN_FLIGHT: usize = 1 << 16;

impl DelayLine {
    pub fn new(processing: ProcessingKind) -> Self {
        Self {
            processing,
            busy_until_step: 0,
            queue: VecDeque::new(),
        }
    }

    /// Whether a frame captured at `step` would find the worker busy (and be dropped).
    pub fn busy(&self, step: u64) -> bool {
        self.processing == ProcessingKind::SingleWorker && step < self.busy_until_step
    }

    /// Queues a processed frame; a single worker stays busy until it arrives. A frame that
    /// would arrive after `last_step` (the run's end) is not kept: it can never act.
    pub fn push(&mut self, item: InFlight, last_step: u64) -> Result<(), SimError> {
        self.busy_until_step = self.busy_until_step.max(item.arrival_step);
        if item.arrival_step > last_step {
            return Ok(());
        }
        if self.queue.len() >= MAX_IN_FLIGHT {
            return Err(SimError::TooManyInFlight {
                max: MAX_IN_FLIGHT,
                frame: item.frame,
                latency_s: item.latency_s,
            });
        }
        let key = (item.arrival_step, item.capture_step);
        let at = self
            .queue
            .partition_point(|q| (q.arrival_step, q.capture_step) <= key);
        self.queue.insert(at, item);
        Ok(())
    }

    /// Removes and returns the next frame whose arrival step has come.
    pub fn pop_arrived(&mut self, step: u64) -> Option<InFlight> {
        match self.queue.front() {
            Some(q) if q.arrival_step <= step => self.queue.pop_front(),
            _ => None,
        }
    }

    /// Frames in flight, in arrival order.
    pub fn in_flight(&self) -> impl Iterator<Item = &InFlight> {
        self.queue.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(capture_step: u64, arrival_step: u64) -> InFlight {
        InFlight {
            frame: capture_step,
            capture_step,
            arrival_step,
            latency_s: 0.0,
            pose_at_capture: vision::head::PairPose::default(),
            measurement: None,
        }
    }

    #[test]
    fn single_worker_is_busy_until_arrival_and_pipelined_never() {
        let mut single = DelayLine::new(ProcessingKind::SingleWorker);
        single.push(item(0, 100), u64::MAX).unwrap();
        assert!(single.busy(40) && single.busy(99) && !single.busy(100));
        let mut piped = DelayLine::new(ProcessingKind::Pipelined);
        piped.push(item(0, 100), u64::MAX).unwrap();
        assert!(!piped.busy(40));
    }

    #[test]
    fn frames_come_out_in_arrival_order() {
        let mut line = DelayLine::new(ProcessingKind::Pipelined);
        line.push(item(0, 90), u64::MAX).unwrap();
        line.push(item(40, 60), u64::MAX).unwrap();
        line.push(item(80, 60), u64::MAX).unwrap();
        assert!(line.pop_arrived(59).is_none());
        let order: Vec<u64> = std::iter::from_fn(|| line.pop_arrived(90))
            .map(|i| i.capture_step)
            .collect();
        assert_eq!(order, vec![40, 80, 0]);
    }

    #[test]
    fn a_frame_arriving_at_the_last_step_is_kept_and_one_after_it_is_not() {
        let mut line = DelayLine::new(ProcessingKind::Pipelined);
        line.push(item(0, 1000), 1000).unwrap();
        line.push(item(40, 1001), 1000).unwrap();
        assert_eq!(
            line.in_flight().count(),
            1,
            "the frame after the end is not kept"
        );
        assert_eq!(line.pop_arrived(1000).map(|i| i.capture_step), Some(0));
        // a frame that is not kept still keeps a single worker busy until its arrival
        let mut single = DelayLine::new(ProcessingKind::SingleWorker);
        single.push(item(0, 1500), 1000).unwrap();
        assert!(single.busy(1000) && single.in_flight().next().is_none());
    }

    #[test]
    fn latency_in_steps_rounds_up_but_not_exact_multiples() {
        assert_eq!(latency_steps(0.1, 0.001), 100);
        assert_eq!(latency_steps(0.1004, 0.001), 101);
        assert_eq!(latency_steps(0.0, 0.001), 0);
        // a latency of more steps than any run has (1e16 here) never arrives: far beyond
        // any step, and still safe to add to a capture step
        let never = latency_steps(1e13, 0.001);
        assert!(never > 1_000_000_000_000_000, "{never}");
        assert!(never.checked_add(u64::MAX / 2).is_some());
    }
}
