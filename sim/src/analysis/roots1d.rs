//! Scalar root refinement on a sign-changing bracket: Brent (fast) and bisection (plain).

use super::error::{AnalysisError, Breakdown, Result};

/// Checks a bracket: `Some(end)` when `f` vanishes at an end, an error when the signs do not
/// differ (or a value is not finite), `None` when the bracket holds a root inside.
fn bracket_end_root(a: f64, fa: f64, b: f64, fb: f64) -> Result<Option<f64>> {
    if fa == 0.0 {
        return Ok(Some(a));
    }
    if fb == 0.0 {
        return Ok(Some(b));
    }
    if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
        return Err(AnalysisError::Numerical(Breakdown::NoSignChange {
            a,
            b,
            fa,
            fb,
        }));
    }
    Ok(None)
}

/// Bisection of `f` on `[a, b]` (needs `f(a) f(b) <= 0`) until the bracket is below `xtol`.
pub fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64, xtol: f64) -> Result<f64> {
    let mut fa = f(a);
    let fb = f(b);
    if let Some(root) = bracket_end_root(a, fa, b, fb)? {
        return Ok(root);
    }
    for _ in 0..400 {
        let m = 0.5 * (a + b);
        if (b - a).abs() <= xtol || m == a || m == b {
            return Ok(m);
        }
        let fm = f(m);
        if fm == 0.0 {
            return Ok(m);
        }
        if fm.signum() == fa.signum() {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// Brent's method (Brent 1973, `zeroin`) on a sign-changing bracket; converges to
/// `xtol_rel * |x| + 4 eps |x|`, i.e. about 1e-12 relative when asked for it.
pub fn brent(f: &impl Fn(f64) -> f64, a0: f64, b0: f64, xtol_rel: f64) -> Result<f64> {
    let (mut a, mut b) = (a0, b0);
    let (mut fa, mut fb) = (f(a), f(b));
    if let Some(root) = bracket_end_root(a, fa, b, fb)? {
        return Ok(root);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..300 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol_rel * b.abs();
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
        if !fb.is_finite() {
            return Err(AnalysisError::Numerical(Breakdown::NotFiniteAt {
                x: b,
                fx: fb,
            }));
        }
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_roots() {
        let f = |x: f64| x * x * x - 2.0;
        let r = brent(&f, 0.0, 3.0, 1e-14).unwrap();
        assert!((r - 2f64.cbrt()).abs() < 1e-13);
        let r = bisect(&f, 0.0, 3.0, 1e-13).unwrap();
        assert!((r - 2f64.cbrt()).abs() < 1e-12);
        assert!(brent(&f, 2.0, 3.0, 1e-12).is_err());
        let g = |x: f64| (x - 1e3).tanh();
        assert!((brent(&g, 0.0, 1e6, 1e-14).unwrap() - 1e3).abs() < 1e-9);
    }
}
