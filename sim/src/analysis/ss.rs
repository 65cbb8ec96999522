//! Continuous state-space models and their exact discretisation (zero- and first-order hold)
//! through the exponential of an augmented matrix (Van Loan), so no quadrature error enters.

use super::error::{finite, AnalysisError, Breakdown, Refusal, Result};
use nalgebra::{Complex, DMatrix, DVector, RowDVector};

/// `x' = A x + B u`, `y = C x + D u` with one output and `B` having one column per input.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// n x n.
    pub a: DMatrix<f64>,
    /// n x m.
    pub b: DMatrix<f64>,
    /// 1 x n.
    pub c: RowDVector<f64>,
    /// 1 x m.
    pub d: RowDVector<f64>,
}

impl StateSpace {
    /// Checks dimensions and finiteness.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: RowDVector<f64>,
        d: RowDVector<f64>,
    ) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n || b.nrows() != n || c.ncols() != n || d.ncols() != b.ncols() {
            return Err(AnalysisError::InvalidInput(Refusal::StateSpaceShape));
        }
        for v in a.iter().chain(b.iter()).chain(c.iter()).chain(d.iter()) {
            finite("state-space entry", *v)?;
        }
        Ok(Self { a, b, c, d })
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Frequency response from input `input` at `j w`: `C (jw I - A)^-1 B + D`.
    pub fn freq(&self, input: usize, w: f64) -> Result<Complex<f64>> {
        let n = self.order();
        let m: DMatrix<Complex<f64>> = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            d - Complex::new(self.a[(i, j)], 0.0)
        });
        let rhs: DVector<Complex<f64>> =
            DVector::from_fn(n, |i, _| Complex::new(self.b[(i, input)], 0.0));
        let x =
            m.lu()
                .solve(&rhs)
                .ok_or(AnalysisError::Numerical(Breakdown::ImaginaryEigenvalue {
                    w_rad_s: w,
                }))?;
        let y: Complex<f64> = (0..n).map(|i| x[i] * self.c[i]).sum();
        Ok(y + self.d[input])
    }

    /// Zero-order-hold discretisation over `h`: `Phi = e^{A h}`, `Gamma = int_0^h e^{A s} ds B`.
    pub fn zoh(&self, h: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        zoh(&self.a, &self.b, h)
    }
}

/// `(e^{A h}, int_0^h e^{A s} ds B)` from `exp([[A, B], [0, 0]] h)`; `h = 0` gives `(I, 0)`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, h: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    finite("time step", h)?;
    if h < 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::Negative {
            what: "time step",
            value: h,
        }));
    }
    let (n, m) = (a.nrows(), b.ncols());
    if h == 0.0 {
        return Ok((DMatrix::identity(n, n), DMatrix::zeros(n, m)));
    }
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * h));
    big.view_mut((0, n), (n, m)).copy_from(&(b * h));
    let e = checked_exp(&big)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// One period `h` of a held input that switches `delay` into it (the previous value before,
/// the new one after): `x+ = Phi x + G0 u_new + G1 u_prev`, `Phi = e^{A h}`,
/// `G0 = int_0^{h - delay} e^{As} ds B`, `G1 = e^{A (h - delay)} int_0^delay e^{As} ds B`
/// (a switch at or past the period's end gives `G0 = 0`). A camera's measurement arriving
/// `delay` after the frame's start is this hold (Astrom & Wittenmark, ch. 2).
pub fn switched_hold(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    h: f64,
    delay: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    let (phi, _) = zoh(a, b, h)?;
    let (phi_rest, g0) = zoh(a, b, (h - delay).max(0.0))?;
    let (_, gd) = zoh(a, b, delay)?;
    let g1 = &phi_rest * gd;
    Ok((phi, g0, g1))
}

/// First-order-hold discretisation for inputs linear over the step:
/// `x+ = Phi x + G0 u_k + G1 (u_{k+1} - u_k)` with `G0 = int_0^h e^{As} ds B` and
/// `G1 = int_0^h e^{As} (h - s)/h ds B`, all from one exponential of a 3x3 block matrix.
pub fn foh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    h: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    finite("time step", h)?;
    if h <= 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
            what: "time step",
            unit: "",
            value: h,
        }));
    }
    let (n, m) = (a.nrows(), b.ncols());
    let mut big = DMatrix::zeros(n + 2 * m, n + 2 * m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * h));
    big.view_mut((0, n), (n, m)).copy_from(&(b * h));
    big.view_mut((n, n + m), (m, m))
        .copy_from(&DMatrix::identity(m, m));
    let e = checked_exp(&big)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
        e.view((0, n + m), (n, m)).into_owned(),
    ))
}

fn checked_exp(m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let e = m.exp();
    if e.iter().all(|v| v.is_finite()) {
        Ok(e)
    } else {
        Err(AnalysisError::Numerical(Breakdown::ExpOverflow))
    }
}

/// Spectral radius (largest eigenvalue modulus) via the real Schur form.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64> {
    if m.nrows() == 0 {
        return Ok(0.0);
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(AnalysisError::Numerical(Breakdown::NonFiniteMatrix));
    }
    let n = m.nrows();
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 10_000 * n)
        .ok_or(AnalysisError::Numerical(Breakdown::EigenvaluesNotConverged))?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_and_foh_of_a_scalar_system() {
        // x' = -2 x + u: Phi = e^{-2h}, G0 = (1 - e^{-2h})/2,
        // G1 = int_0^h e^{-2s}(h - s)/h ds = (h/2 - (1 - e^{-2h})/4)/h
        let a = DMatrix::from_element(1, 1, -2.0);
        let b = DMatrix::from_element(1, 1, 1.0);
        let h = 0.3;
        let (phi, g) = zoh(&a, &b, h).unwrap();
        let e = (-2.0 * h).exp();
        assert!((phi[(0, 0)] - e).abs() < 1e-15);
        assert!((g[(0, 0)] - (1.0 - e) / 2.0).abs() < 1e-15);
        let (phi2, g0, g1) = foh(&a, &b, h).unwrap();
        assert!((phi2[(0, 0)] - e).abs() < 1e-15);
        assert!((g0[(0, 0)] - (1.0 - e) / 2.0).abs() < 1e-15);
        let want = (h / 2.0 - (1.0 - e) / 4.0) / h;
        assert!(
            (g1[(0, 0)] - want).abs() < 1e-15,
            "{} vs {want}",
            g1[(0, 0)]
        );
    }

    #[test]
    fn spectral_radius_of_rotation() {
        let (c, s) = (0.6f64, 0.8f64);
        let m = DMatrix::from_row_slice(2, 2, &[0.9 * c, -0.9 * s, 0.9 * s, 0.9 * c]);
        assert!((spectral_radius(&m).unwrap() - 0.9).abs() < 1e-14);
    }
}
