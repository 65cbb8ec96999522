//! Frequency response of `L(jw) = G0(jw) e^{-j w tau}` with the exact delay and an unwrapped
//! phase that needs no grid: the phase of G0 is the sum of the angles to its poles and zeros,
//! continuous in w, then snapped to the directly evaluated principal value for full precision.

use super::error::{check_delay, finite, AnalysisError, Refusal, Result};
use super::tf::Tf;
use nalgebra::Complex;
use std::f64::consts::PI;

/// One Bode sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodePoint {
    /// Frequency, rad/s.
    pub w: f64,
    /// |L(jw)|.
    pub mag: f64,
    /// 20 log10 |L(jw)|.
    pub mag_db: f64,
    /// Unwrapped phase, degrees.
    pub phase_deg: f64,
}

/// Precomputed frequency-response evaluator for a delayed loop.
#[derive(Debug, Clone)]
pub struct LoopFreq {
    g0: Tf,
    tau: f64,
    zeros: Vec<Complex<f64>>,
    poles: Vec<Complex<f64>>,
    /// Added to the root-angle sum so the w -> 0+ phase (integrators aside) lies in (-pi, pi].
    offset: f64,
}

/// Angle of `j w - p` on a branch that is continuous in `w >= 0` (`w = 0` taken as the limit
/// `w -> 0+`): `(-pi/2, pi/2)` for roots in the left half plane, `[pi/2, 3pi/2)` for roots in
/// the right half plane, whose angle passes through `pi` at `w = Im p`.
fn angle_to(p: Complex<f64>, w: f64) -> f64 {
    // -p.im + 0.0 turns -0.0 into +0.0 so a real root on the right gives +pi, as for w -> 0+
    let a = (w - p.im + 0.0).atan2(-p.re);
    if p.re > 0.0 && a < 0.0 {
        a + 2.0 * PI
    } else {
        a
    }
}

impl LoopFreq {
    /// Builds the evaluator; `tau` must be >= 0 and the loop must not be identically zero
    /// for phase queries (magnitude still works).
    pub fn new(g0: &Tf, tau: f64) -> Result<Self> {
        check_delay(tau)?;
        let zeros = g0.zeros()?;
        let poles = g0.poles()?;
        let mut me = Self {
            g0: g0.clone(),
            tau,
            zeros,
            poles,
            offset: 0.0,
        };
        if !g0.num.is_zero() {
            let nonorigin: f64 = me
                .zeros
                .iter()
                .filter(|z| z.norm() != 0.0)
                .map(|z| angle_to(*z, 0.0))
                .sum::<f64>()
                - me.poles
                    .iter()
                    .filter(|p| p.norm() != 0.0)
                    .map(|p| angle_to(*p, 0.0))
                    .sum::<f64>()
                + me.lead_angle();
            // reduce into (-pi, pi]
            let target = PI - (PI - nonorigin).rem_euclid(2.0 * PI);
            me.offset = target - nonorigin;
        }
        Ok(me)
    }

    fn lead_angle(&self) -> f64 {
        if self.g0.num.leading() / self.g0.den.leading() < 0.0 {
            PI
        } else {
            0.0
        }
    }

    /// The delay-free part.
    pub fn g0(&self) -> &Tf {
        &self.g0
    }

    /// The dead time, s.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Zeros of G0.
    pub fn zeros(&self) -> &[Complex<f64>] {
        &self.zeros
    }

    /// Poles of G0.
    pub fn poles(&self) -> &[Complex<f64>] {
        &self.poles
    }

    /// `L(jw)` with the exact delay.
    pub fn eval(&self, w: f64) -> Complex<f64> {
        self.g0.freq(w) * Complex::from_polar(1.0, -w * self.tau)
    }

    /// `|L(jw)| = |G0(jw)|`.
    pub fn mag(&self, w: f64) -> f64 {
        self.g0.freq(w).norm()
    }

    /// Unwrapped phase of G0 (rad), continuous for w > 0 except where a pole or zero sits on
    /// the imaginary axis itself.
    pub fn phase_g0(&self, w: f64) -> f64 {
        let coarse = self.offset
            + self.lead_angle()
            + self.zeros.iter().map(|z| angle_to(*z, w)).sum::<f64>()
            - self.poles.iter().map(|p| angle_to(*p, w)).sum::<f64>();
        let v = self.g0.freq(w);
        if v.norm() == 0.0 || !v.re.is_finite() || !v.im.is_finite() {
            return coarse;
        }
        let fine = v.arg();
        fine + 2.0 * PI * ((coarse - fine) / (2.0 * PI)).round()
    }

    /// Unwrapped phase of L (rad): phase of G0 minus `w tau`.
    pub fn phase(&self, w: f64) -> f64 {
        self.phase_g0(w) - w * self.tau
    }

    /// Magnitudes of all nonzero poles and zeros plus `1/tau`: the scales of the problem.
    pub fn corner_frequencies(&self) -> Vec<f64> {
        let mut c: Vec<f64> = self
            .zeros
            .iter()
            .chain(self.poles.iter())
            .map(|z| z.norm())
            .filter(|&m| m > 0.0 && m.is_finite())
            .collect();
        if self.tau > 0.0 {
            c.push(1.0 / self.tau);
        }
        if c.is_empty() {
            c.push(1.0);
        }
        c
    }

    /// Default analysis range: four decades beyond the extreme corner frequencies, but not
    /// above [`LoopFreq::representable_limit`] (a negligible delay, e.g. 1e-100 s, has its
    /// corner `1/tau` where `|G0(jw)|` is no longer a number).
    pub fn default_range(&self) -> (f64, f64) {
        let c = self.corner_frequencies();
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = c.iter().copied().fold(0.0, f64::max);
        let limit = self.representable_limit();
        let mut top = (1e4 * hi).min(limit);
        // a high gain puts the gain crossover beyond the corners: search past it
        while self.mag(top) >= 1.0 && top < limit {
            top = (10.0 * top).min(limit);
        }
        (1e-4 * lo, top.max(1e-3 * lo))
    }

    /// Highest frequency at which every term `|c_k| w^k` of G0's numerator and denominator
    /// stays below 1e150, so `|N|^2`, `|D|^2` and the complex division stay finite.
    pub fn representable_limit(&self) -> f64 {
        representable_limit(&self.g0)
    }

    /// Whether the default range was cut at [`LoopFreq::representable_limit`].
    pub fn range_clipped(&self) -> bool {
        self.default_range().1 >= self.representable_limit()
    }

    /// Bode samples at the given frequencies (must be > 0).
    pub fn bode(&self, ws: &[f64]) -> Result<Vec<BodePoint>> {
        if self.g0.num.is_zero() {
            return Err(AnalysisError::InvalidInput(Refusal::ZeroLoopBode));
        }
        ws.iter()
            .map(|&w| {
                finite("frequency", w)?;
                if w <= 0.0 {
                    return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
                        what: "Bode frequency",
                        unit: "",
                        value: w,
                    }));
                }
                let mag = self.mag(w);
                Ok(BodePoint {
                    w,
                    mag,
                    mag_db: 20.0 * mag.log10(),
                    phase_deg: self.phase(w).to_degrees(),
                })
            })
            .collect()
    }
}

/// Largest terms' bound of [`LoopFreq::representable_limit`].
const TERM_LIMIT: f64 = 1e150;

/// Highest `w` with `|c_k| w^k <= 1e150` for every coefficient of `g`'s polynomials.
pub fn representable_limit(g: &Tf) -> f64 {
    [g.num.coeffs(), g.den.coeffs()]
        .iter()
        .flat_map(|c| c.iter().enumerate().skip(1))
        .filter(|(_, c)| c.abs() > 0.0 && c.is_finite())
        .map(|(k, c)| (TERM_LIMIT / c.abs()).powf(1.0 / k as f64))
        .fold(f64::INFINITY, f64::min)
}

/// `n` log-spaced frequencies from `lo` to `hi` inclusive.
pub fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_range_stops_where_the_loop_is_representable_and_passes_a_high_gains_crossover() {
        // the paper loop, 0.5 (0.2 s + 1) / (0.2 s^2 + 0.3 s + 0.5)
        let g = Tf::from_descending(&[0.1, 0.5], &[0.2, 0.3, 0.5]).unwrap();
        // a negligible delay's corner 1/tau is cut where |c_k| w^k reaches 1e150
        let f = LoopFreq::new(&g, 1e-300).unwrap();
        let (_, hi) = f.default_range();
        assert!(f.range_clipped());
        assert!((hi / (1e150f64 / 0.2).sqrt() - 1.0).abs() < 1e-12, "{hi}");
        assert!(f.mag(hi).is_finite() && f.mag(hi) > 0.0);
        // a moderate delay is not cut
        let f = LoopFreq::new(&g, 0.1).unwrap();
        assert!(!f.range_clipped());
        assert_eq!(f.default_range().1, 1e5);
        // kp = 1e6: |G0| crosses 1 near 5e5 rad/s, beyond four decades past the corners
        let g = Tf::from_descending(&[1e5, 5e5], &[0.2, 0.3, 0.5]).unwrap();
        let f = LoopFreq::new(&g, 0.0).unwrap();
        assert!(f.mag(f.default_range().1) < 1.0);
    }

    #[test]
    fn unwrapped_phase_conventions() {
        // 1/s^3: -270 deg everywhere
        let g = Tf::from_descending(&[1.0], &[1.0, 0.0, 0.0, 0.0]).unwrap();
        let f = LoopFreq::new(&g, 0.0).unwrap();
        assert!((f.phase(0.3).to_degrees() + 270.0).abs() < 1e-9);
        // -1/(s+1): 180 at DC, 90 at high frequency
        let g = Tf::from_descending(&[-1.0], &[1.0, 1.0]).unwrap();
        let f = LoopFreq::new(&g, 0.0).unwrap();
        assert!((f.phase(1e-6).to_degrees() - 180.0).abs() < 1e-3);
        assert!((f.phase(1.0).to_degrees() - 135.0).abs() < 1e-9);
        // non-minimum-phase complex zeros: continuous through w = Im z
        let g = Tf::from_descending(&[1.0, -2.0, 5.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        let f = LoopFreq::new(&g, 0.0).unwrap();
        let mut prev = f.phase(1e-3);
        for k in 1..4000 {
            let p = f.phase(1e-3 * 1.003f64.powi(k));
            assert!((p - prev).abs() < 0.05, "jump at step {k}: {prev} -> {p}");
            prev = p;
        }
        // (1 - s)/(s + 1): 0 at DC down to -180
        let g = Tf::from_descending(&[-1.0, 1.0], &[1.0, 1.0]).unwrap();
        let f = LoopFreq::new(&g, 0.0).unwrap();
        assert!(f.phase(1e-6).abs() < 1e-5);
        assert!((f.phase(1.0).to_degrees() + 90.0).abs() < 1e-9);
        // delay: continuous far beyond one turn
        let g = Tf::from_descending(&[1.0], &[1.0, 1.0]).unwrap();
        let f = LoopFreq::new(&g, 2.0).unwrap();
        let w: f64 = 50.0;
        let want = -w.atan() - 2.0 * w;
        assert!((f.phase(w) - want).abs() < 1e-9);
    }
}
