//! Rational transfer functions `num(s)/den(s)` of the delay-free loop parts.

use super::error::{AnalysisError, Refusal, Result};
use super::poly::Poly;
use nalgebra::Complex;

/// SISO transfer function; no pole-zero cancellation is attempted (none is needed for margins).
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    /// Numerator, ascending powers of s.
    pub num: Poly,
    /// Denominator, ascending powers of s; never the zero polynomial.
    pub den: Poly,
}

impl Tf {
    /// Builds `num/den`; a zero denominator is an error.
    pub fn new(num: Poly, den: Poly) -> Result<Self> {
        if den.is_zero() {
            return Err(AnalysisError::InvalidInput(Refusal::ZeroDenominator));
        }
        Ok(Self { num, den })
    }

    /// From descending coefficient lists (python-control / MATLAB order).
    pub fn from_descending(num: &[f64], den: &[f64]) -> Result<Self> {
        Self::new(Poly::from_descending(num)?, Poly::from_descending(den)?)
    }

    /// Constant gain `k`.
    pub fn gain(k: f64) -> Self {
        Self {
            num: Poly::constant(k),
            den: Poly::constant(1.0),
        }
    }

    /// Multiplies by a constant.
    pub fn scale(&self, k: f64) -> Self {
        Self {
            num: self.num.scale(k),
            den: self.den.clone(),
        }
    }

    /// Series connection `self * other`.
    pub fn series(&self, other: &Self) -> Self {
        Self {
            num: self.num.mul(&other.num),
            den: self.den.mul(&other.den),
        }
    }

    /// Parallel connection `self + other`.
    pub fn parallel(&self, other: &Self) -> Self {
        Self {
            num: self.num.mul(&other.den).add(&other.num.mul(&self.den)),
            den: self.den.mul(&other.den),
        }
    }

    /// Negative feedback `G / (1 + G H)` with `G = self` in the forward path.
    pub fn feedback(&self, h: &Self) -> Result<Self> {
        let num = self.num.mul(&h.den);
        let den = self.den.mul(&h.den).add(&self.num.mul(&h.num));
        Self::new(num, den)
    }

    /// Unity negative feedback `G / (1 + G)`.
    pub fn feedback_unity(&self) -> Result<Self> {
        self.feedback(&Self::gain(1.0))
    }

    /// Value at complex `s`.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval_complex(s) / self.den.eval_complex(s)
    }

    /// Frequency response at `j w`.
    pub fn freq(&self, w: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, w))
    }

    /// DC gain, after cancelling common factors of `s`; `+-inf` for a pole at the origin.
    pub fn dc_gain(&self) -> f64 {
        let zn = self.num.coeffs().iter().take_while(|&&c| c == 0.0).count();
        let zd = self.den.coeffs().iter().take_while(|&&c| c == 0.0).count();
        if self.num.is_zero() {
            return 0.0;
        }
        let k = zn.min(zd);
        let n0 = self.num.coeffs()[k];
        let d0 = self.den.coeffs()[k];
        n0 / d0
    }

    /// Poles (roots of the denominator).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        self.den.roots()
    }

    /// Zeros (roots of the numerator); none for a zero transfer function.
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>> {
        if self.num.is_zero() {
            return Ok(Vec::new());
        }
        self.num.roots()
    }

    /// `deg den - deg num`; `None` for the zero transfer function.
    pub fn relative_degree(&self) -> Option<i64> {
        let dn = self.num.degree()? as i64;
        let dd = self.den.degree()? as i64;
        Some(dd - dn)
    }

    /// True when `|G(jw)| -> 0` as `w -> inf` (or `G` is zero).
    pub fn is_strictly_proper(&self) -> bool {
        self.relative_degree().is_none_or(|r| r > 0)
    }

    /// Closed-loop characteristic polynomial `den + num` of unity negative feedback.
    pub fn char_poly(&self) -> Poly {
        self.den.add(&self.num)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_inner_loop() {
        // R = Kc (1 + Tc s)/(Tc s), P = Km/(1 + Tm s), Kc Km = 0.5
        let r = Tf::new(
            Poly::new(vec![0.5, 0.1]).unwrap(),
            Poly::new(vec![0.0, 0.2]).unwrap(),
        )
        .unwrap();
        let p = Tf::new(Poly::constant(1.0), Poly::new(vec![1.0, 1.0]).unwrap()).unwrap();
        let gcl = r.series(&p).feedback_unity().unwrap();
        assert!((gcl.dc_gain() - 1.0).abs() < 1e-15);
        // |Gcl(j sqrt 3)| = 1 by hand
        assert!((gcl.freq(3f64.sqrt()).norm() - 1.0).abs() < 1e-12);
        let poles = gcl.poles().unwrap();
        assert!(poles.iter().all(|p| p.re < 0.0));
        assert!(gcl.is_strictly_proper());
        assert_eq!(gcl.relative_degree(), Some(1));
        let z = gcl.zeros().unwrap();
        assert!(z.iter().any(|z| (z.re + 5.0).abs() < 1e-12));
        assert!(Tf::new(Poly::constant(1.0), Poly::zero()).is_err());
    }

    #[test]
    fn dc_gain_with_integrators() {
        let g = Tf::from_descending(&[2.0, 0.0], &[1.0, 3.0, 0.0]).unwrap(); // 2s/(s^2+3s)
        assert!((g.dc_gain() - 2.0 / 3.0).abs() < 1e-15);
        let i = Tf::from_descending(&[1.0], &[1.0, 0.0]).unwrap();
        assert!(i.dc_gain().is_infinite());
        let par = i.parallel(&Tf::gain(2.0)); // (2s+1)/s
        assert!((par.freq(1.0) - Complex::new(2.0, -1.0)).norm() < 1e-15);
    }
}
