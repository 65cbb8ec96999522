//! The PI step with conditional integration that `pi` and `smith` share: the integral grows
//! only while the output stays inside the axis range, so a saturated axis does not wind up.

/// One axis: `u = kp e + ki (I + e T)` clamped into `[lo, hi]`; `I` takes the step only when
/// `u` was not clamped.
pub fn pi_step(
    integral: &mut f64,
    e: f64,
    (kp, ki_per_s, period_s): (f64, f64, f64),
    (lo, hi): (f64, f64),
) -> f64 {
    let trial = *integral + e * period_s;
    let free = kp * e + ki_per_s * trial;
    let held = free.clamp(lo, hi);
    if held == free {
        *integral = trial;
    }
    held
}
