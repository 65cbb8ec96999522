//! Real polynomials in ascending coefficient order, with roots from the balanced companion
//! matrix (nalgebra Schur) polished by Newton steps on the original coefficients.

use super::error::{AnalysisError, Breakdown, Refusal, Result};
use nalgebra::{Complex, DMatrix};

/// Relative margin by which a root must sit inside the stable region to count as stable:
/// marginal roots (on the imaginary axis or unit circle to rounding) are reported unstable.
pub const STABILITY_TOL: f64 = 1e-10;

/// Real polynomial `c[0] + c[1] s + ... + c[n] s^n`; trailing zeros are trimmed, so the zero
/// polynomial has no coefficients and no degree.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Poly {
    c: Vec<f64>,
}

impl Poly {
    /// From ascending coefficients; rejects NaN and infinities.
    pub fn new(coeffs: Vec<f64>) -> Result<Self> {
        for &c in &coeffs {
            super::error::finite("polynomial coefficient", c)?;
        }
        Ok(Self::from_trusted(coeffs))
    }

    /// Trims trailing zeros; callers guarantee finiteness.
    pub(crate) fn from_trusted(mut c: Vec<f64>) -> Self {
        while c.last() == Some(&0.0) {
            c.pop();
        }
        Self { c }
    }

    /// From descending coefficients (python-control / MATLAB order).
    pub fn from_descending(coeffs: &[f64]) -> Result<Self> {
        Self::new(coeffs.iter().rev().copied().collect())
    }

    /// The constant polynomial `k`.
    pub fn constant(k: f64) -> Self {
        Self::from_trusted(vec![k])
    }

    /// The zero polynomial.
    pub fn zero() -> Self {
        Self { c: Vec::new() }
    }

    /// `prod (s - r_i)` for real roots.
    pub fn from_real_roots(roots: &[f64]) -> Self {
        roots.iter().fold(Self::constant(1.0), |p, &r| {
            p.mul(&Self::from_trusted(vec![-r, 1.0]))
        })
    }

    /// Ascending coefficients (empty for the zero polynomial).
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Degree; `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.c.len().checked_sub(1)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.is_empty()
    }

    /// Leading coefficient (0 for the zero polynomial).
    pub fn leading(&self) -> f64 {
        self.c.last().copied().unwrap_or(0.0)
    }

    /// Sum of two polynomials.
    pub fn add(&self, other: &Self) -> Self {
        let n = self.c.len().max(other.c.len());
        let c = (0..n)
            .map(|i| self.c.get(i).unwrap_or(&0.0) + other.c.get(i).unwrap_or(&0.0))
            .collect();
        Self::from_trusted(c)
    }

    /// Difference `self - other`.
    pub fn sub(&self, other: &Self) -> Self {
        self.add(&other.scale(-1.0))
    }

    /// Product of two polynomials.
    pub fn mul(&self, other: &Self) -> Self {
        if self.is_zero() || other.is_zero() {
            return Self::zero();
        }
        let mut c = vec![0.0; self.c.len() + other.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            for (j, b) in other.c.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Self::from_trusted(c)
    }

    /// Multiplies every coefficient by `k`.
    pub fn scale(&self, k: f64) -> Self {
        Self::from_trusted(self.c.iter().map(|c| c * k).collect())
    }

    /// Substitutes `s -> a s` (coefficient k gets `a^k`): used for `B(s tau)`.
    pub fn scale_arg(&self, a: f64) -> Self {
        let mut p = 1.0;
        let c = self
            .c
            .iter()
            .map(|&c| {
                let v = c * p;
                p *= a;
                v
            })
            .collect();
        Self::from_trusted(c)
    }

    /// First derivative.
    pub fn derivative(&self) -> Self {
        Self::from_trusted(
            self.c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| c * k as f64)
                .collect(),
        )
    }

    /// Value at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.c.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Value at a complex point (Horner).
    pub fn eval_complex(&self, s: Complex<f64>) -> Complex<f64> {
        self.c
            .iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &c| acc * s + c)
    }

    /// `p(s) p(-s)` evaluated on `s = j w` as a polynomial in `x = w^2`: `|p(jw)|^2 = q(w^2)`.
    pub fn mag2_in_w2(&self) -> Self {
        let neg = Self::from_trusted(
            self.c
                .iter()
                .enumerate()
                .map(|(k, &c)| if k % 2 == 1 { -c } else { c })
                .collect(),
        );
        let even = self.mul(&neg);
        Self::from_trusted(
            even.c
                .iter()
                .step_by(2)
                .enumerate()
                .map(|(k, &c)| if k % 2 == 1 { -c } else { c })
                .collect(),
        )
    }

    /// All complex roots (with multiplicity). Exact zero roots are split off first; the rest
    /// come from the eigenvalues of the balanced companion matrix, then Newton-polished.
    pub fn roots(&self) -> Result<Vec<Complex<f64>>> {
        let Some(_) = self.degree() else {
            return Err(AnalysisError::InvalidInput(Refusal::ZeroPolynomialRoots));
        };
        let nz = self.c.iter().take_while(|&&c| c == 0.0).count();
        let mut roots = vec![Complex::new(0.0, 0.0); nz];
        let c = &self.c[nz..];
        let n = c.len() - 1;
        if n == 0 {
            return Ok(roots);
        }
        if n == 1 {
            roots.push(Complex::new(-c[0] / c[1], 0.0));
            return Ok(roots);
        }
        let lead = c[n];
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            m[(0, j)] = -c[n - 1 - j] / lead;
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        if m.iter().any(|v| !v.is_finite()) {
            return Err(AnalysisError::Numerical(Breakdown::CompanionOverflow));
        }
        balance(&mut m);
        let schur = nalgebra::linalg::Schur::try_new(m, f64::EPSILON, 10_000 * n)
            .ok_or(AnalysisError::Numerical(Breakdown::CompanionNotConverged))?;
        let tail = Poly::from_trusted(c.to_vec());
        let dtail = tail.derivative();
        for z in schur.complex_eigenvalues().iter() {
            roots.push(polish(&tail, &dtail, *z));
        }
        if roots.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            return Err(AnalysisError::Numerical(Breakdown::NonFiniteRoot));
        }
        Ok(roots)
    }

    /// Largest real part of the roots (`-inf` for a non-zero constant).
    pub fn max_real_root(&self) -> Result<f64> {
        Ok(self
            .roots()?
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max))
    }

    /// Continuous-time (Hurwitz) stability by roots: every root strictly in the left half plane.
    pub fn is_hurwitz(&self) -> Result<bool> {
        Ok(self
            .roots()?
            .iter()
            .all(|z| z.re < -STABILITY_TOL * (1.0 + z.norm())))
    }

    /// Discrete-time (Schur) stability by roots: every root strictly inside the unit circle.
    pub fn is_schur_stable(&self) -> Result<bool> {
        Ok(self.roots()?.iter().all(|z| z.norm() < 1.0 - STABILITY_TOL))
    }

    /// Number of roots with positive real part (marginal roots counted as unstable).
    pub fn count_unstable(&self) -> Result<usize> {
        Ok(self
            .roots()?
            .iter()
            .filter(|z| z.re >= -STABILITY_TOL * (1.0 + z.norm()))
            .count())
    }
}

/// Newton steps on the original polynomial, each kept only if it lowers |p|: the companion
/// eigenvalues are backward-stable for the balanced matrix, not for the coefficients.
fn polish(p: &Poly, dp: &Poly, mut z: Complex<f64>) -> Complex<f64> {
    let mut pz = p.eval_complex(z).norm();
    for _ in 0..8 {
        let d = dp.eval_complex(z);
        if d.norm() == 0.0 || pz == 0.0 {
            break;
        }
        let cand = z - p.eval_complex(z) / d;
        let pc = p.eval_complex(cand).norm();
        if pc.is_finite() && pc < pz {
            z = cand;
            pz = pc;
        } else {
            break;
        }
    }
    z
}

/// Parlett-Reinsch balancing by powers of two (no rounding error): equalises row and column
/// norms so that companion matrices of badly scaled polynomials (Pade order 20) keep accuracy.
fn balance(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    const RADIX: f64 = 2.0;
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= inv;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted_re(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn arithmetic() {
        let p = Poly::new(vec![1.0, 2.0]).unwrap(); // 1 + 2s
        let q = Poly::new(vec![-1.0, 0.0, 3.0]).unwrap(); // -1 + 3s^2
        assert_eq!(p.mul(&q).coeffs(), &[-1.0, -2.0, 3.0, 6.0]);
        assert_eq!(p.add(&q).coeffs(), &[0.0, 2.0, 3.0]);
        assert_eq!(q.derivative().coeffs(), &[0.0, 6.0]);
        assert!(p.sub(&p).is_zero());
        assert_eq!(p.sub(&p).degree(), None);
        assert_eq!(q.eval(2.0), 11.0);
        assert_eq!(p.scale_arg(3.0).coeffs(), &[1.0, 6.0]);
        let v = q.eval_complex(Complex::new(0.0, 1.0));
        assert_eq!(v, Complex::new(-4.0, 0.0));
        assert!(Poly::new(vec![f64::NAN]).is_err());
    }

    #[test]
    fn mag2_matches_direct() {
        let p = Poly::new(vec![0.3, -1.2, 0.7, 2.0, -0.4]).unwrap();
        let q = p.mag2_in_w2();
        for w in [0.0, 0.3, 1.0, 2.7] {
            let direct = p.eval_complex(Complex::new(0.0, w)).norm_sqr();
            assert!((q.eval(w * w) - direct).abs() < 1e-12 * (1.0 + direct));
        }
    }

    #[test]
    fn roots_of_known_polys() {
        let p = Poly::from_real_roots(&[-3.0, -1.0, 0.5, 2.0]);
        let r = sorted_re(p.roots().unwrap());
        for (z, e) in r.iter().zip([-3.0, -1.0, 0.5, 2.0]) {
            assert!((z.re - e).abs() < 1e-12 && z.im.abs() < 1e-12, "{z}");
        }
        // s^2 (s^2 + 2s + 5): exact zero roots plus -1 +- 2j
        let q = Poly::new(vec![0.0, 0.0, 5.0, 2.0, 1.0]).unwrap();
        let r = sorted_re(q.roots().unwrap());
        assert_eq!(r.iter().filter(|z| z.norm() == 0.0).count(), 2);
        assert!(r
            .iter()
            .any(|z| (z - Complex::new(-1.0, 2.0)).norm() < 1e-12));
        assert!(!q.is_hurwitz().unwrap());
        assert!(Poly::zero().roots().is_err());
        assert!(Poly::constant(2.0).roots().unwrap().is_empty());
    }

    #[test]
    fn badly_scaled_roots() {
        // roots 1e-3 .. 1e3: balancing + polishing keeps them to ~1e-10 relative
        let want = [-1e3, -10.0, -1.0, -1e-1, -1e-3];
        let r = sorted_re(Poly::from_real_roots(&want).roots().unwrap());
        for (z, e) in r.iter().zip(want) {
            assert!(((z.re - e) / e).abs() < 1e-9, "{z} vs {e}");
        }
    }

    #[test]
    fn stability_tests() {
        let hurwitz =
            Poly::from_real_roots(&[-1.0, -2.0]).mul(&Poly::new(vec![2.0, 2.0, 1.0]).unwrap());
        assert!(hurwitz.is_hurwitz().unwrap());
        assert_eq!(hurwitz.count_unstable().unwrap(), 0);
        let not = Poly::new(vec![1.0, -0.1, 1.0]).unwrap();
        assert!(!not.is_hurwitz().unwrap());
        assert_eq!(not.count_unstable().unwrap(), 2);
        // marginal: s^2 + 1
        assert!(!Poly::new(vec![1.0, 0.0, 1.0])
            .unwrap()
            .is_hurwitz()
            .unwrap());
        assert!(Poly::from_real_roots(&[0.5, -0.9])
            .is_schur_stable()
            .unwrap());
        assert!(!Poly::from_real_roots(&[0.5, -1.0])
            .is_schur_stable()
            .unwrap());
        assert!(!Poly::from_real_roots(&[1.01]).is_schur_stable().unwrap());
    }
}
