//! `vision::rectify` against an independent computation: `tools/make_rectify_fixtures.py`
//! (numpy, from Fusiello, Trucco & Verri 2000's equations) wrote the rectified projections and
//! the rectified pixels of world points for five pose pairs (parallel, converged, diverged,
//! different zooms, tilted).
//!
//! Tolerances: the projections agree to 1e-9 relative (two f64 computations of the same
//! closed form); rows of a world point agree to 0.01 px in the two rectified images (the issue's
//! bound; the construction gives them equal up to round-off); the rectified cameras keep the
//! real optical centres to 1e-12 m; triangulation returns the point to 1e-9 relative.

use nalgebra::{Matrix3, Matrix3x4, Point2, Point3, Vector3};
use serde_json::Value;
use vision::rectify::{project, rectify, triangulate, PinholeCamera, RectifyError};

fn fixtures() -> Vec<Value> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/rectify/pairs.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture: tools/make_rectify_fixtures.py");
    let v: Value = serde_json::from_str(&text).unwrap();
    v["cases"].as_array().unwrap().clone()
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn mat3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| num(&v[i][j]))
}

fn mat34(v: &Value) -> Matrix3x4<f64> {
    Matrix3x4::from_fn(|i, j| num(&v[i][j]))
}

fn cam(v: &Value) -> PinholeCamera {
    PinholeCamera {
        k: mat3(&v["K"]),
        r: mat3(&v["R"]),
        t: Vector3::from_fn(|i, _| num(&v["t"][i])),
    }
}

/// The optical centre of a projection `P = [M | p4]`: `-M^-1 p4`.
fn centre_of(p: &Matrix3x4<f64>) -> Vector3<f64> {
    let m = p.fixed_view::<3, 3>(0, 0).into_owned();
    -(m.try_inverse().unwrap() * p.column(3))
}

#[test]
fn rectified_projections_match_the_reference() {
    let cases = fixtures();
    assert_eq!(cases.len(), 5);
    for c in &cases {
        let name = c["name"].as_str().unwrap();
        let r = rectify(&cam(&c["left"]), &cam(&c["right"])).unwrap();
        for (got, want) in [(r.p_left, &c["P_left"]), (r.p_right, &c["P_right"])] {
            let want = mat34(want);
            let rel = (got - want).norm() / want.norm();
            assert!(rel < 1e-9, "{name}: projection off by {rel:e} relative");
        }
    }
}

#[test]
fn a_world_point_lands_on_one_row_and_triangulates_back() {
    for c in &fixtures() {
        let name = c["name"].as_str().unwrap();
        let (left, right) = (cam(&c["left"]), cam(&c["right"]));
        let r = rectify(&left, &right).unwrap();
        // the rectified cameras keep the real optical centres
        for (p, real) in [(r.p_left, left), (r.p_right, right)] {
            let d = (centre_of(&p) - real.centre()).norm();
            assert!(d < 1e-12, "{name}: optical centre moved by {d:e} m");
        }
        for pt in c["points"].as_array().unwrap() {
            let x = Point3::new(num(&pt["X"][0]), num(&pt["X"][1]), num(&pt["X"][2]));
            let (a, b) = (
                project(&r.p_left, &x).unwrap(),
                project(&r.p_right, &x).unwrap(),
            );
            assert!(
                (a.y - b.y).abs() <= 0.01,
                "{name}: rows {} and {}",
                a.y,
                b.y
            );
            let ref_a = Point2::new(num(&pt["left"][0]), num(&pt["left"][1]));
            assert!(
                (a - ref_a).norm() < 1e-6,
                "{name}: {a} vs the reference {ref_a}"
            );
            // the real image's pixel, through the homography, is the rectified pixel
            let real = left.projection() * x.to_homogeneous();
            let h = r.h_left * real;
            let via_h = Point2::new(h.x / h.z, h.y / h.z);
            assert!(
                (via_h - a).norm() < 1e-6,
                "{name}: homography {via_h} vs {a}"
            );
            let back = triangulate(&r.p_left, &r.p_right, &a, &b).unwrap();
            let rel = (back - x).norm() / x.coords.norm();
            assert!(rel < 1e-9, "{name}: triangulated {back} for {x} ({rel:e})");
        }
    }
}

#[test]
fn a_pair_without_a_usable_baseline_is_refused() {
    let c = &fixtures()[0];
    let left = cam(&c["left"]);
    assert_eq!(rectify(&left, &left), Err(RectifyError::NoBaseline));
    // the right camera straight ahead of the left one, on its optical axis
    let mut ahead = left;
    let z = left.r.row(2).transpose();
    ahead.t = -(left.r * (left.centre() + 0.5 * z));
    assert_eq!(rectify(&left, &ahead), Err(RectifyError::BaselineAlongAxis));
}
