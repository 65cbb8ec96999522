//! The sampled-data stability limit against a brute-force event-driven simulation written
//! here from the physical equations (RK4 between camera captures and measurement arrivals),
//! sharing no code with `sim::analysis::sampled`.

use sim::analysis::sampled::sampled_delay_margin;
use sim::analysis::{DcMotor, Drive, InnerLoop, LinearLaw, LoopModel};

/// Right-hand side of the inner loop with setpoint `u`: PT1 states `[y, xi]`, DC motor
/// states `[i, w_m, theta_m, xi]`.
fn rhs(inner: &InnerLoop, x: &[f64], u: f64, dx: &mut [f64]) {
    let (kc, tc) = (inner.kc, inner.tc_s);
    match inner.drive {
        Drive::Pt1 { km, tm_s } => {
            let e = u - x[0];
            let v = kc * (e + x[1] / tc);
            dx[0] = (km * v - x[0]) / tm_s;
            dx[1] = e;
        }
        Drive::DcMotor(DcMotor {
            r_ohm,
            l_h,
            ke_v_s_rad: ke,
            kt_nm_a: kt,
            j_kg_m2: j,
            b_nm_s_rad: b,
            gear_ratio: n,
            kv,
            ..
        }) => {
            let th_load = x[2] / n;
            let w_load = x[1] / n;
            let e = u - th_load;
            let v = kc * (e + x[3] / tc) - kv * w_load;
            dx[0] = (v - r_ohm * x[0] - ke * x[1]) / l_h;
            dx[1] = (kt * x[0] - b * x[1]) / j;
            dx[2] = x[1];
            dx[3] = e;
        }
    }
}

fn output(inner: &InnerLoop, x: &[f64]) -> f64 {
    match inner.drive {
        Drive::Pt1 { .. } => x[0],
        Drive::DcMotor(DcMotor { gear_ratio: n, .. }) => x[2] / n,
    }
}

fn rk4(inner: &InnerLoop, x: &mut [f64], u: f64, h: f64) {
    let n = x.len();
    let mut k = vec![vec![0.0; n]; 4];
    let mut tmp = vec![0.0; n];
    rhs(inner, x, u, &mut k[0]);
    for s in 1..4 {
        let c = if s == 3 { 1.0 } else { 0.5 };
        for i in 0..n {
            tmp[i] = x[i] + c * h * k[s - 1][i];
        }
        let (_, rest) = k.split_at_mut(s);
        rhs(inner, &tmp, u, &mut rest[0]);
    }
    for i in 0..n {
        x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
}

/// Ratio of the peak |y| over the last quarter of the run to the peak over the second
/// quarter, reference at 0 and an initial offset: < 1 decays, > 1 grows.
fn growth(model: &LoopModel, t_frame: f64, tau: f64, t_end: f64, hmax: f64) -> f64 {
    let inner = &model.inner;
    let nx = match inner.drive {
        Drive::Pt1 { .. } => 2,
        Drive::DcMotor(_) => 4,
    };
    let mut x = vec![0.0; nx];
    // start displaced: y = 0.1 (for the DC motor theta_m = 0.1 n)
    match inner.drive {
        Drive::Pt1 { .. } => x[0] = 0.1,
        Drive::DcMotor(DcMotor { gear_ratio: n, .. }) => x[2] = 0.1 * n,
    }
    let s = model.error_scale;
    let mut u = 0.0;
    let mut integral = 0.0;
    let mut pending: std::collections::VecDeque<(f64, f64)> = Default::default(); // (arrival, y_cap)
    let mut t = 0.0;
    let mut k_cap = 0u64;
    let (mut peak2, mut peak4) = (0.0f64, 0.0f64);
    while t < t_end {
        let next_cap = k_cap as f64 * t_frame;
        let next_arr = pending.front().map_or(f64::INFINITY, |p| p.0);
        let t_next = next_cap.min(next_arr).min(t_end);
        while t_next - t > 1e-15 {
            let h = (t_next - t).min(hmax);
            rk4(inner, &mut x, u, h);
            t += h;
            let y = output(inner, &x).abs();
            if t > 0.25 * t_end && t <= 0.5 * t_end {
                peak2 = peak2.max(y);
            } else if t > 0.75 * t_end {
                peak4 = peak4.max(y);
            }
        }
        t = t_next;
        // arrivals first (a measurement that arrives at a capture instant is used at once)
        while let Some(&(ta, y_cap)) = pending.front() {
            if ta > t + 1e-12 {
                break;
            }
            pending.pop_front();
            let e = s * (0.0 - y_cap);
            u = match model.outer {
                LinearLaw::Paper { kp } => kp * e,
                LinearLaw::LookAt { kp } => y_cap + kp * e,
                LinearLaw::Pi { kp, ki_per_s } => {
                    integral += t_frame * e;
                    kp * e + ki_per_s * integral
                }
                LinearLaw::Smith { .. } => unreachable!("this simulation covers the plain laws"),
            };
        }
        if (t - next_cap).abs() < 1e-12 {
            pending.push_back((next_cap + tau, output(inner, &x)));
            k_cap += 1;
            // tau = 0: the measurement is used at the capture instant itself
            if tau == 0.0 {
                continue;
            }
        }
    }
    peak4 / peak2
}

fn check(model: &LoopModel, t_frame: f64, t_end: f64, hmax: f64) -> f64 {
    let limit = sampled_delay_margin(model, t_frame).unwrap().unwrap();
    let below = growth(model, t_frame, 0.995 * limit, t_end, hmax);
    let above = growth(model, t_frame, 1.005 * limit, t_end, hmax);
    eprintln!("limit {limit}: growth {below} below, {above} above");
    assert!(
        below < 1.0,
        "{model:?}: decays below the limit {limit}: growth {below}"
    );
    assert!(
        above > 1.0,
        "{model:?}: grows above the limit {limit}: growth {above}"
    );
    limit
}

#[test]
fn paper_loop_at_25_fps() {
    let m = LoopModel::paper_reference();
    let limit = check(&m, 0.04, 200.0, 1e-3);
    // continuous limit 0.98966 s; the hold costs about half a frame
    assert!(limit < 0.9897 && limit > 0.9897 - 0.04, "{limit}");
}

#[test]
fn look_at_and_pi_laws() {
    let mut m = LoopModel::paper_reference();
    m.outer = LinearLaw::LookAt { kp: 2.5 };
    check(&m, 0.04, 200.0, 1e-3);
    m.outer = LinearLaw::Pi {
        kp: 0.5,
        ki_per_s: 0.3,
    };
    m.error_scale = 1.5;
    check(&m, 0.05, 300.0, 1e-3);
}

#[test]
fn dc_motor_drive() {
    let m = LoopModel::new(
        InnerLoop {
            kc: 8.0,
            tc_s: 0.3,
            drive: Drive::DcMotor(DcMotor {
                kv: 0.5,
                ..DcMotor::default()
            }),
        },
        LinearLaw::Paper { kp: 1.0 },
        1.0,
    )
    .unwrap();
    // electrical pole at ~1000 rad/s: RK4 step 0.1 ms
    check(&m, 0.02, 60.0, 1e-4);
}
