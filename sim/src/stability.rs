//! The stability verdict of a run, from the envelope of the tracking error over time rather
//! than one threshold on the last sample.
//!
//! Rule (documented in the README): the judged window is the second half of the time after
//! the first measurement arrived. For the pan and tilt gaze errors `e = target - head`, the
//! window's least-squares line is removed and the peak deviation `A1`, `A2` of its two halves is taken;
//! the envelope growth rate is `sigma = ln(A2 / A1) / (window / 2)`. Then, in this order:
//! * `diverged`: a state left [`crate::engine::DIVERGENCE_LIMIT`] (the run stopped early);
//! * `lost_target`: more than `lost_fraction` of the frames processed in the window found no
//!   target;
//! * `growing_oscillation`: `sigma > growth_per_s` and `A2 > settle_tol`;
//! * `limit_cycle`: a sustained deviation `A2 > settle_tol` (not decaying by more than
//!   `growth_per_s`) while some axis limit was active in more than `saturation_fraction` of
//!   the window, or while the target swung out of view in more than 5 % of its frames (the
//!   field of view is the limit then);
//! * otherwise `settled` (`A2 <= settle_tol`) or `tracking` (bounded, e.g. a moving target).
//!
//! `stable` is true for `settled` and `tracking`.

use crate::engine::RunOutcome;
use crate::scenario::raw::StabilityFile;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    Settled,
    Tracking,
    GrowingOscillation,
    LimitCycle,
    LostTarget,
    Diverged,
}

#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub stable: bool,
    pub verdict: VerdictKind,
    /// Envelope growth rate of the worse axis, 1/s (positive: growing).
    pub growth_rate_per_s: f64,
    /// Peak deviation in the last quarter of the run, degrees.
    pub final_amplitude_deg: f64,
    /// Fraction of the judged window with an axis limit active.
    pub saturated_fraction: f64,
    /// Fraction of frames processed in the judged window that lost the target.
    pub lost_fraction: f64,
}

/// Peak deviations from the window's least-squares line in its two halves: the line takes
/// out a steady tracking lag and a slow drift (a target crossing the view), so what is left
/// is the oscillation whose envelope decides.
fn half_amplitudes(t: &[f64], x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (tm, xm) = (t.iter().sum::<f64>() / n, x.iter().sum::<f64>() / n);
    let (mut stt, mut stx) = (0.0, 0.0);
    for (ti, xi) in t.iter().zip(x) {
        stt += (ti - tm) * (ti - tm);
        stx += (ti - tm) * (xi - xm);
    }
    let slope = if stt > 0.0 { stx / stt } else { 0.0 };
    let dev = |i: usize| (x[i] - (xm + slope * (t[i] - tm))).abs();
    let mid = x.len() / 2;
    let peak = |r: std::ops::Range<usize>| r.map(dev).fold(0.0f64, f64::max);
    (peak(0..mid), peak(mid..x.len()))
}

/// Fraction of lost frames above which a sustained oscillation is taken to be bounded by the
/// field of view (the target swings out of the image and back), i.e. a limit cycle.
pub const INTERMITTENT_LOSS: f64 = 0.05;

pub fn judge(outcome: &RunOutcome, rules: &StabilityFile) -> Verdict {
    let tr = &outcome.trace;
    let n = tr.t_s.len();
    let start_t = outcome.frames.first_arrival_s.unwrap_or(0.0);
    let end_t = tr.t_s.last().copied().unwrap_or(0.0);
    let window_start_t = start_t + 0.5 * (end_t - start_t);
    let a = tr
        .t_s
        .partition_point(|t| *t < window_start_t)
        .min(n.saturating_sub(2));
    let half_span = 0.5 * (end_t - window_start_t).max(1e-12);
    let mut growth = f64::NEG_INFINITY;
    let mut final_amp: f64 = 0.0;
    for (head, target) in [
        (&tr.pan_rad, &tr.target_pan_rad),
        (&tr.tilt_rad, &tr.target_tilt_rad),
    ] {
        let e: Vec<f64> = head[a..]
            .iter()
            .zip(&target[a..])
            .map(|(h, t)| t - h)
            .collect();
        if e.len() < 4 {
            continue;
        }
        let (a1, a2) = half_amplitudes(&tr.t_s[a..], &e);
        final_amp = final_amp.max(a2);
        if a1.max(a2) < 1e-12 {
            continue; // an axis that does not move says nothing about growth
        }
        // Tiny floors keep ln finite for exactly settled signals.
        let g = ((a2 + 1e-300) / (a1 + 1e-300)).ln() / half_span;
        growth = growth.max(g);
    }
    if !growth.is_finite() {
        growth = 0.0;
    }
    let window = &tr.saturated[a..];
    let saturated_fraction =
        window.iter().filter(|s| **s).count() as f64 / window.len().max(1) as f64;
    let processed = outcome
        .frames
        .processed_at_s
        .iter()
        .filter(|t| **t >= window_start_t)
        .count();
    let lost = outcome
        .frames
        .lost_at_s
        .iter()
        .filter(|t| **t >= window_start_t)
        .count();
    let lost_fraction = if processed == 0 {
        1.0
    } else {
        lost as f64 / processed as f64
    };
    let tol = rules.settle_tol_deg.to_radians();
    let verdict = if outcome.diverged_at_s.is_some() {
        VerdictKind::Diverged
    } else if outcome.frames.first_arrival_s.is_none() || lost_fraction > rules.lost_fraction {
        VerdictKind::LostTarget
    } else if growth > rules.growth_per_s && final_amp > tol {
        VerdictKind::GrowingOscillation
    } else if final_amp > tol
        && growth > -rules.growth_per_s
        && (saturated_fraction > rules.saturation_fraction || lost_fraction > INTERMITTENT_LOSS)
    {
        VerdictKind::LimitCycle
    } else if final_amp <= tol {
        VerdictKind::Settled
    } else {
        VerdictKind::Tracking
    };
    Verdict {
        stable: matches!(verdict, VerdictKind::Settled | VerdictKind::Tracking),
        verdict,
        growth_rate_per_s: growth,
        final_amplitude_deg: final_amp.to_degrees(),
        saturated_fraction,
        lost_fraction,
    }
}
