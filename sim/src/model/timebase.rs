//! The loop's time base: physics steps, when frames are captured, how many steps a dead-time
//! spans, and how many latency values a run draws (to check a trace's length before the run
//! starts).

use super::latency::ProcessingKind;

/// Most physics steps one run may take (`duration_s / dt_s`): 1e10, about half an hour of
/// computing at the loop's speed. Memory does not depend on it (see `engine::history`).
pub const MAX_STEPS: u64 = 10_000_000_000;

/// Step of frame `k`'s capture: the first physics step at or after `k / frame_rate` (the
/// the closed loop's rule).
pub fn frame_step(k: u64, frame_period_s: f64, dt_s: f64) -> u64 {
    ((k as f64 * frame_period_s) / dt_s - 1e-9).ceil() as u64
}

/// Frames a run of `steps` physics steps captures (those at steps `0..=steps`).
pub fn frames_captured(steps: u64, dt_s: f64, frame_period_s: f64) -> u64 {
    let guess = ((steps as f64 * dt_s) / frame_period_s).floor().max(0.0) as u64;
    let mut f = guess.saturating_sub(2);
    while f > 0 && frame_step(f - 1, frame_period_s, dt_s) > steps {
        f -= 1;
    }
    while frame_step(f, frame_period_s, dt_s) <= steps {
        f += 1;
    }
    f
}

/// How many latency values a run of `steps` physics steps draws from a trace: one per
/// processed frame. Pipelined, every frame captured at a step `<= steps` is processed. With a
/// single worker a frame captured while the previous one is in flight is dropped and draws
/// none; which frames those are depends only on the trace, `dt_s` and the frame period, so
/// the worker's schedule is replayed here (the same busy rule as `delay::DelayLine`: busy
/// while `step < arrival step`). A run that stops early (divergence) draws fewer. Returns
/// `Ok(needed)` when the trace is long enough, `Err(needed_at_least)` when it runs out, the
/// count at which it ran out plus one.
pub fn trace_values_needed(
    values_s: &[f64],
    steps: u64,
    dt_s: f64,
    frame_period_s: f64,
    processing: ProcessingKind,
) -> Result<u64, u64> {
    let frames = frames_captured(steps, dt_s, frame_period_s);
    match processing {
        ProcessingKind::Pipelined => {
            if frames <= values_s.len() as u64 {
                Ok(frames)
            } else {
                Err(frames)
            }
        }
        ProcessingKind::SingleWorker => {
            let (mut k, mut used) = (0u64, 0u64);
            while k < frames {
                let Some(tau) = values_s.get(used as usize) else {
                    return Err(used + 1);
                };
                used += 1;
                let capture = frame_step(k, frame_period_s, dt_s);
                let arrival = capture.saturating_add(latency_steps(*tau, dt_s));
                // The next processed frame is the first one captured at or after `arrival`.
                k += 1;
                if frame_step(k, frame_period_s, dt_s) < arrival {
                    let guess = ((arrival as f64 * dt_s) / frame_period_s).floor() as u64;
                    k = k.max(guess.saturating_sub(2).min(frames));
                    while k < frames && frame_step(k, frame_period_s, dt_s) < arrival {
                        k += 1;
                    }
                }
            }
            Ok(used)
        }
    }
}

/// Whole physics steps of a latency: arrival is the first step at or after capture + tau
/// (the 1e-9 guard keeps a latency that is an exact multiple of dt from rounding up).
pub fn latency_steps(tau_s: f64, dt_s: f64) -> u64 {
    let steps = (tau_s / dt_s - 1e-9).ceil();
    if steps <= 0.0 {
        0
    } else if steps >= 1e15 {
        u64::MAX / 4
    } else {
        steps as u64
    }
}

/// Latency of `k` physics steps, rounded to 1e-12 s so files show `0.969`, not
/// `0.9690000000000001` (the loop still counts exactly `k` steps: see [`latency_steps`]).
pub fn steps_to_latency(k: u64, dt_s: f64) -> f64 {
    (k as f64 * dt_s * 1e12).round() / 1e12
}
