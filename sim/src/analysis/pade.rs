//! Diagonal Pade approximant of the dead time, eq. (5) of the paper, and its phase error.

use super::error::{check_delay, finite, AnalysisError, Breakdown, Refusal, Result};
use super::poly::Poly;
use super::tf::Tf;
use nalgebra::Complex;

/// Highest supported order: beyond 20 the coefficients span > 1e30 even after scaling.
pub const MAX_PADE_ORDER: usize = 20;

/// Checks `1 <= r <= 20`.
pub fn check_order(r: usize) -> Result<usize> {
    if (1..=MAX_PADE_ORDER).contains(&r) {
        Ok(r)
    } else {
        Err(AnalysisError::PadeOrder(r))
    }
}

/// Coefficients `c_k = (2r-k)! / (k! (r-k)!)`, k = 0..=r, of eq. (5) (A(x) = sum c_k x^k),
/// by the exact ratio recursion `c_{k+1} = c_k (r-k) / ((2r-k)(k+1))`.
pub fn pade_coefficients(r: usize) -> Result<Vec<f64>> {
    check_order(r)?;
    // c_0 = (2r)!/r! = prod_{i=r+1}^{2r} i
    let mut c0 = 1.0;
    for i in (r + 1)..=(2 * r) {
        c0 *= i as f64;
    }
    let mut c = Vec::with_capacity(r + 1);
    c.push(c0);
    for k in 0..r {
        let next = c[k] * (r - k) as f64 / (((2 * r - k) * (k + 1)) as f64);
        c.push(next);
    }
    Ok(c)
}

/// `e^{-s tau} ~ B(s tau)/A(s tau)` as a transfer function in `s` (eq. (4)-(5)).
/// `tau = 0` gives exactly 1.
pub fn pade(tau: f64, r: usize) -> Result<Tf> {
    check_delay(tau)?;
    let c = pade_coefficients(r)?;
    if tau == 0.0 {
        return Ok(Tf::gain(1.0));
    }
    let a = Poly::new(c.clone())?.scale_arg(tau);
    let b = Poly::new(c)?.scale_arg(-tau);
    Tf::new(b, a)
}

/// Whether the order-`r` approximant at `tau` has every coefficient `c_k tau^k` finite and
/// normal (not underflowed): a 1e-300 s delay at order 3, or order 20 far from `tau ~ 1`,
/// is not.
pub fn representable(tau: f64, r: usize) -> bool {
    if tau == 0.0 {
        return true;
    }
    let Ok(c) = pade_coefficients(r) else {
        return false;
    };
    c.iter().enumerate().all(|(k, &ck)| {
        let v = ck * tau.powi(k as i32);
        v.is_finite() && v.abs() >= f64::MIN_POSITIVE
    })
}

/// Roots of `A(x)` (all in the left half plane), computed on `x = r y` where the
/// coefficients span only ~1e3 instead of ~1e29 at r = 20.
fn a_roots(r: usize) -> Result<(Poly, Vec<Complex<f64>>)> {
    let a = Poly::new(pade_coefficients(r)?)?;
    let scaled = a.scale_arg(r as f64);
    let roots = scaled.roots()?.into_iter().map(|y| y * r as f64).collect();
    Ok((a, roots))
}

/// Unwrapped phase lag `-arg Pade_r(j x) = 2 arg A(j x)` for `x = w tau >= 0`. The sum of
/// root angles `2 sum arg(j x - p_i)` fixes the branch (continuous, increasing from 0 to
/// `r pi`); the value is then snapped to the directly evaluated `arg A(jx)`, which is more
/// accurate than the root sum (about 1e-7 rad off at r = 20, x = 30).
fn lag_from_roots(a: &Poly, roots: &[Complex<f64>], x: f64) -> f64 {
    let coarse = 2.0
        * roots
            .iter()
            .map(|p| (Complex::new(0.0, x) - p).arg())
            .sum::<f64>();
    let v = a.eval_complex(Complex::new(0.0, x));
    if v.norm() == 0.0 || !v.re.is_finite() || !v.im.is_finite() {
        return coarse;
    }
    let fine = 2.0 * v.arg();
    let two_pi = 2.0 * std::f64::consts::PI;
    fine + two_pi * ((coarse - fine) / two_pi).round()
}

/// Unwrapped phase lag (rad) of the order-`r` Pade approximant at normalised frequency `x = w tau`.
pub fn pade_phase_lag(r: usize, x: f64) -> Result<f64> {
    finite("normalised frequency", x)?;
    let (a, roots) = a_roots(r)?;
    Ok(lag_from_roots(&a, &roots, x))
}

/// Phase error (rad) of the Pade approximant against the exact `e^{-j w tau}`: exact lag minus
/// Pade lag, >= 0 (Pade lags less than the true delay).
pub fn pade_phase_error(tau: f64, r: usize, w: f64) -> Result<f64> {
    check_delay(tau)?;
    finite("frequency", w)?;
    let x = w.abs() * tau;
    Ok(x - pade_phase_lag(r, x)?)
}

/// Frequency (rad/s) up to which the phase error of the order-`r` approximant stays below
/// `tol_deg`; infinite for `tau = 0`. Found by a scan in `x = w tau` then bisection.
pub fn pade_accurate_bandwidth(tau: f64, r: usize, tol_deg: f64) -> Result<f64> {
    check_delay(tau)?;
    finite("phase tolerance", tol_deg)?;
    if tol_deg <= 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
            what: "phase tolerance",
            unit: "deg",
            value: tol_deg,
        }));
    }
    if tau == 0.0 {
        return Ok(f64::INFINITY);
    }
    let (a, roots) = a_roots(r)?;
    let tol = tol_deg.to_radians();
    let err = |x: f64| x - lag_from_roots(&a, &roots, x) - tol;
    // lag <= r pi, so the error exceeds tol by x = r pi + tol at the latest
    let hi = r as f64 * std::f64::consts::PI + tol + 1.0;
    let n = 4000;
    let mut a = 0.0;
    for i in 1..=n {
        let b = hi * i as f64 / n as f64;
        if err(b) >= 0.0 {
            let x = super::roots1d::bisect(&err, a, b, 1e-14)?;
            return Ok(x / tau);
        }
        a = b;
    }
    Err(AnalysisError::Numerical(Breakdown::PadeTolerance))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn representable_approximants() {
        assert!(representable(0.0, 20) && representable(0.1, 3) && representable(1e4, 20));
        // order 3 at 1e-300 s: tau^2 already underflows
        assert!(!representable(1e-300, 3));
        assert!(representable(1e-100, 3));
        assert!(!representable(1e-100, 4));
    }

    #[test]
    fn order_three_matches_eq6() {
        // eq. (6): (-x^3 + 12 x^2 - 60 x + 120)/(x^3 + 12 x^2 + 60 x + 120)
        assert_eq!(pade_coefficients(3).unwrap(), vec![120.0, 60.0, 12.0, 1.0]);
        let p = pade(0.5, 3).unwrap();
        assert_eq!(p.num.coeffs(), &[120.0, -30.0, 3.0, -0.125]);
        assert_eq!(p.den.coeffs(), &[120.0, 30.0, 3.0, 0.125]);
    }

    #[test]
    fn bad_orders_and_delays() {
        assert_eq!(pade(0.1, 0), Err(AnalysisError::PadeOrder(0)));
        assert_eq!(pade(0.1, 21), Err(AnalysisError::PadeOrder(21)));
        assert!(matches!(
            pade(-0.1, 3),
            Err(AnalysisError::NegativeDelay(_))
        ));
        assert!(pade(f64::NAN, 3).is_err());
        assert_eq!(pade(0.0, 4).unwrap(), Tf::gain(1.0));
    }

    #[test]
    fn allpass_and_phase() {
        for r in [1, 2, 5, 10, 20] {
            let p = pade(0.3, r).unwrap();
            for w in [0.1, 1.0, 10.0, 100.0] {
                let v = p.freq(w);
                assert!(
                    (v.norm() - 1.0).abs() < 1e-9,
                    "r={r} w={w} |P|={}",
                    v.norm()
                );
                // unwrapped lag agrees with the principal phase modulo 2 pi
                let lag = pade_phase_lag(r, w * 0.3).unwrap();
                let two_pi = 2.0 * std::f64::consts::PI;
                let d = (-v.arg() - lag + 0.5 * two_pi).rem_euclid(two_pi) - 0.5 * two_pi;
                assert!(d.abs() < 1e-12, "r={r} w={w} d={d}");
            }
        }
    }

    #[test]
    fn bandwidth_grows_with_order() {
        let mut prev = 0.0;
        for r in 1..=20 {
            let w = pade_accurate_bandwidth(0.1, r, 1.0).unwrap();
            let e = pade_phase_error(0.1, r, w).unwrap().to_degrees();
            assert!((e - 1.0).abs() < 1e-9, "r={r} err={e}");
            assert!(pade_phase_error(0.1, r, 0.5 * w).unwrap().to_degrees() < 1.0);
            assert!(w > prev);
            prev = w;
        }
        // first order: lag = 2 atan(x/2) in closed form
        let w1 = pade_accurate_bandwidth(1.0, 1, 1.0).unwrap();
        let e1 = w1 - 2.0 * (w1 / 2.0).atan();
        assert!((e1.to_degrees() - 1.0).abs() < 1e-10, "{w1}");
        let w2 = pade_accurate_bandwidth(0.5, 1, 1.0).unwrap();
        assert!((w2 - 2.0 * w1).abs() < 1e-12);
    }
}
