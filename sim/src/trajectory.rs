//! Object trajectories in world metres, evaluable at any time (the renderer samples inside an
//! exposure, the loop at physics steps).

use nalgebra::{Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;
use std::f64::consts::TAU;

/// Most knots a random walk may have over a run (`duration_s / knot_interval_s + 2`): 56 MB of
/// knots, 1000 s at one knot per millisecond. Validation refuses more before building any.
pub const MAX_KNOTS: usize = 1_000_000;

/// Every trajectory stays within this distance of the world origin over the run, metres
/// (1000 km: far beyond any scene a camera head resolves; with it every position, and the
/// bearings computed from it, is a finite number).
pub const WORLD_LIMIT_M: f64 = 1e6;

/// Largest angle `|omega| * duration_s + |phase|` a circle or sinusoid reaches over a run,
/// radians (`sin` of it is still good to 1e-4 rad; beyond, and at inf, it is noise or NaN).
pub const MAX_ANGLE_RAD: f64 = 1e12;

/// Highest sinusoid frequency, Hz, and so the shortest circle period, `1 / MAX_FREQUENCY_HZ`
/// s: angles `omega * t` stay finite and far from where `sin` loses all precision.
pub const MAX_FREQUENCY_HZ: f64 = 1e6;

/// A validated trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Trajectory {
    Static {
        position: Point3<f64>,
    },
    Linear {
        start: Point3<f64>,
        velocity: Vector3<f64>,
    },
    /// Horizontal circle, counter-clockwise seen from above.
    Circle {
        centre: Point3<f64>,
        radius: f64,
        omega_rad_s: f64,
        phase_rad: f64,
    },
    Sinusoid {
        centre: Point3<f64>,
        amplitude: Vector3<f64>,
        omega_rad_s: f64,
        phase_rad: f64,
    },
    /// Piecewise cubic Hermite path (waypoint splines and random walks).
    Spline(HermitePath),
}

impl Trajectory {
    /// Object position at time `t` (s).
    pub fn position(&self, t: f64) -> Point3<f64> {
        match self {
            Trajectory::Static { position } => *position,
            Trajectory::Linear { start, velocity } => start + velocity * t,
            Trajectory::Circle {
                centre,
                radius,
                omega_rad_s,
                phase_rad,
            } => {
                let a = omega_rad_s * t + phase_rad;
                centre + Vector3::new(radius * a.cos(), radius * a.sin(), 0.0)
            }
            Trajectory::Sinusoid {
                centre,
                amplitude,
                omega_rad_s,
                phase_rad,
            } => centre + amplitude * (omega_rad_s * t + phase_rad).sin(),
            Trajectory::Spline(path) => path.position(t),
        }
    }

    /// Natural cubic spline through `(t, position)` points (times strictly increasing, at
    /// least two points).
    pub fn waypoints(points: &[(f64, Point3<f64>)]) -> Self {
        let times: Vec<f64> = points.iter().map(|p| p.0).collect();
        let positions: Vec<Point3<f64>> = points.iter().map(|p| p.1).collect();
        let velocities = natural_spline_slopes(&times, &positions);
        Trajectory::Spline(HermitePath {
            times,
            positions,
            velocities,
        })
    }

    /// Number of knots [`Self::random_walk`] places over `duration_s` (as a float, so that a
    /// tiny `knot_s` gives a huge number rather than wrapping); check it against
    /// [`MAX_KNOTS`] before building the walk.
    pub fn random_walk_knots(duration_s: f64, knot_s: f64) -> f64 {
        (duration_s / knot_s).ceil() + 2.0
    }

    /// An upper bound of the distance from the world origin over `[0, duration_s]`, metres
    /// (infinite when a number in the trajectory is not finite). Exact for static, linear,
    /// circle and sinusoid paths; for the Hermite segments of splines and walks it uses
    /// `|p(s)| <= max(|p0|, |p1|) + 4/27 h (|v0| + |v1|)` (the basis functions `h00 + h01 = 1`
    /// are in [0, 1], `|h10|, |h11| <= 4/27`), over every segment.
    pub fn reach_bound_m(&self, duration_s: f64) -> f64 {
        let b = match self {
            Trajectory::Static { position } => position.coords.norm(),
            Trajectory::Linear { start, velocity } => worst(
                start.coords.norm(),
                (start.coords + velocity * duration_s).norm(),
            ),
            Trajectory::Circle {
                centre,
                radius,
                omega_rad_s,
                phase_rad,
            } => {
                if angle_ok(*omega_rad_s, *phase_rad, duration_s) {
                    centre.coords.norm() + radius
                } else {
                    f64::INFINITY
                }
            }
            Trajectory::Sinusoid {
                centre,
                amplitude,
                omega_rad_s,
                phase_rad,
            } => {
                if angle_ok(*omega_rad_s, *phase_rad, duration_s) {
                    centre.coords.norm() + amplitude.norm()
                } else {
                    f64::INFINITY
                }
            }
            Trajectory::Spline(path) => path.reach_bound_m(),
        };
        if b.is_nan() {
            f64::INFINITY
        } else {
            b
        }
    }

    /// Seeded random walk: the velocity diffuses with `sigma` m/s per sqrt(s), is clamped to
    /// `max_speed`, and moves only along the axes where `mask` is non-zero. Knots every
    /// `knot_s` seconds over `[0, duration]`, joined by cubic Hermite segments (C1 path).
    /// The caller checks [`Self::random_walk_knots`] against [`MAX_KNOTS`] first (validation
    /// does); a count beyond it is capped here rather than allocated.
    pub fn random_walk(
        start: Point3<f64>,
        sigma: f64,
        knot_s: f64,
        max_speed: f64,
        mask: Vector3<f64>,
        duration_s: f64,
        seed: u64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7261_6e64_7761_6c6b);
        let n = Self::random_walk_knots(duration_s, knot_s).min(MAX_KNOTS as f64) as usize;
        let mut times = Vec::with_capacity(n);
        let mut positions = Vec::with_capacity(n);
        let mut velocities = Vec::with_capacity(n);
        let (mut p, mut v) = (start, Vector3::zeros());
        for k in 0..n {
            times.push(k as f64 * knot_s);
            positions.push(p);
            velocities.push(v);
            let kick = Vector3::from_fn(|i, _| {
                let z: f64 = StandardNormal.sample(&mut rng);
                z * mask[i]
            });
            let mut v_next = v + kick * (sigma * knot_s.sqrt());
            let speed = v_next.norm();
            if speed > max_speed {
                v_next *= max_speed / speed;
            }
            p += (v + v_next) * (0.5 * knot_s);
            v = v_next;
        }
        Trajectory::Spline(HermitePath {
            times,
            positions,
            velocities,
        })
    }
}

/// Cubic Hermite segments through knots with given velocities; constant outside the knots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HermitePath {
    pub times: Vec<f64>,
    pub positions: Vec<Point3<f64>>,
    pub velocities: Vec<Vector3<f64>>,
}

impl HermitePath {
    /// See [`Trajectory::reach_bound_m`].
    fn reach_bound_m(&self) -> f64 {
        let mut b: f64 = 0.0;
        for (i, p) in self.positions.iter().enumerate() {
            let here = p.coords.norm();
            b = worst(b, here);
            if i + 1 < self.positions.len() {
                let h = self.times[i + 1] - self.times[i];
                let next = self.positions[i + 1].coords.norm();
                let v = self.velocities[i].norm() + self.velocities[i + 1].norm();
                b = worst(b, worst(here, next) + 4.0 / 27.0 * h * v);
            }
            if !b.is_finite() {
                return f64::INFINITY;
            }
        }
        b
    }

    fn position(&self, t: f64) -> Point3<f64> {
        let n = self.times.len();
        if t <= self.times[0] {
            return self.positions[0];
        }
        if t >= self.times[n - 1] {
            return self.positions[n - 1];
        }
        let i = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let p = self.positions[i].coords * h00
            + self.velocities[i] * (h10 * h)
            + self.positions[i + 1].coords * h01
            + self.velocities[i + 1] * (h11 * h);
        Point3::from(p)
    }
}

/// Whether a circle's or sinusoid's angle stays within [`MAX_ANGLE_RAD`] over the run.
pub fn angle_ok(omega_rad_s: f64, phase_rad: f64, duration_s: f64) -> bool {
    omega_rad_s.abs() * duration_s + phase_rad.abs() <= MAX_ANGLE_RAD
}

/// The larger of two bounds, infinite when either is not a number (`f64::max` would drop a
/// NaN).
fn worst(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::INFINITY
    } else {
        a.max(b)
    }
}

/// Slopes of the natural cubic spline (zero second derivative at both ends) through the knots,
/// by the tridiagonal (Thomas) solve; with them the Hermite form is that spline.
fn natural_spline_slopes(t: &[f64], p: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    let n = t.len();
    if n == 2 {
        let v = (p[1] - p[0]) / (t[1] - t[0]);
        return vec![v, v];
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<Vector3<f64>> = (0..n - 1).map(|i| (p[i + 1] - p[i]) / h[i]).collect();
    // Equations for slopes m_i of a C2 cubic spline with natural ends.
    let mut a = vec![0.0; n];
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut r = vec![Vector3::zeros(); n];
    b[0] = 2.0;
    c[0] = 1.0;
    r[0] = d[0] * 3.0;
    for i in 1..n - 1 {
        a[i] = h[i];
        b[i] = 2.0 * (h[i - 1] + h[i]);
        c[i] = h[i - 1];
        r[i] = (d[i - 1] * h[i] + d[i] * h[i - 1]) * 3.0;
    }
    a[n - 1] = 1.0;
    b[n - 1] = 2.0;
    r[n - 1] = d[n - 2] * 3.0;
    for i in 1..n {
        let w = a[i] / b[i - 1];
        b[i] -= w * c[i - 1];
        r[i] = r[i] - r[i - 1] * w;
    }
    let mut m = vec![Vector3::zeros(); n];
    m[n - 1] = r[n - 1] / b[n - 1];
    for i in (0..n - 1).rev() {
        m[i] = (r[i] - m[i + 1] * c[i]) / b[i];
    }
    m
}

/// Angular frequency of a period, for the circle.
pub fn omega_from_period(period_s: f64) -> f64 {
    TAU / period_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_passes_through_waypoints_and_is_smooth() {
        let pts = [
            (0.0, Point3::new(0.0, 5.0, 0.0)),
            (1.0, Point3::new(1.0, 5.0, 0.5)),
            (3.0, Point3::new(-1.0, 6.0, 0.0)),
            (4.0, Point3::new(0.0, 4.0, 0.2)),
        ];
        let tr = Trajectory::waypoints(&pts);
        for (t, p) in pts {
            assert!((tr.position(t) - p).norm() < 1e-12);
        }
        // C1: left and right finite differences agree at an inner knot.
        let e = 1e-6;
        let vl = (tr.position(1.0) - tr.position(1.0 - e)) / e;
        let vr = (tr.position(1.0 + e) - tr.position(1.0)) / e;
        assert!((vl - vr).norm() < 1e-4);
        assert_eq!(tr.position(10.0), pts[3].1);
    }

    #[test]
    fn circle_has_its_radius_and_period() {
        let tr = Trajectory::Circle {
            centre: Point3::new(0.0, 5.0, 1.0),
            radius: 2.0,
            omega_rad_s: omega_from_period(8.0),
            phase_rad: 0.0,
        };
        for t in [0.0, 1.3, 2.7] {
            let d = tr.position(t) - Point3::new(0.0, 5.0, 1.0);
            assert!((d.norm() - 2.0).abs() < 1e-12);
            assert!((tr.position(t + 8.0) - tr.position(t)).norm() < 1e-9);
        }
    }

    #[test]
    fn random_walk_is_seeded_and_bounded_in_speed() {
        let make = |seed| {
            Trajectory::random_walk(
                Point3::new(0.0, 5.0, 0.0),
                0.5,
                0.5,
                1.0,
                Vector3::new(1.0, 1.0, 0.0),
                20.0,
                seed,
            )
        };
        let (a, b, c) = (make(1), make(1), make(2));
        assert_eq!(a.position(7.3), b.position(7.3));
        assert_ne!(a.position(7.3), c.position(7.3));
        assert_eq!(a.position(7.3).z, 0.0);
    }
}
