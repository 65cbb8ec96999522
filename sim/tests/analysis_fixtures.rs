//! The Rust analysis against independent Python references (tools/make_analysis_fixtures.py:
//! python-control 0.10.2, scipy 1.17.1, numpy 2.4.6). No Python runs at test time.

use serde_json::Value;
use sim::analysis::margins::{all_margins, critical_delay, pade_critical_delay};
use sim::analysis::pade::pade;
use sim::analysis::step::{step_info, step_response, StepInfo};
use sim::analysis::tf::Tf;
use sim::analysis::{DcMotor, Drive, InnerLoop, LinearLaw, LoopModel};

/// Crossover frequencies and margins: both sides refine roots to ~1e-13, so 1e-6 relative
/// leaves six orders of headroom while still catching any wrong branch or missed crossover.
const REL: f64 = 1e-6;

fn load(name: &str) -> Value {
    let path = format!("{}/../tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn fv(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300) || a == b
}

fn assert_rel(what: &str, case: &str, got: f64, want: f64, rel: f64) {
    assert!(
        close(got, want, rel),
        "{case}: {what} = {got}, reference {want}"
    );
}

/// `None` in the fixture means infinite / absent.
fn assert_opt(what: &str, case: &str, got: Option<f64>, want: &Value, rel: f64) {
    match (got, want.as_f64()) {
        (None, None) => {}
        (Some(g), Some(w)) => assert_rel(what, case, g, w, rel),
        (g, _) => panic!("{case}: {what} = {g:?}, reference {want}"),
    }
}

fn model_from(v: &Value) -> LoopModel {
    let inner = &v["inner"];
    let drive = match inner["drive"].as_str().unwrap() {
        "pt1" => Drive::Pt1 {
            km: f(&inner["km"]),
            tm_s: f(&inner["tm_s"]),
        },
        "dc_motor" => Drive::DcMotor(DcMotor {
            r_ohm: f(&inner["r_ohm"]),
            l_h: f(&inner["l_h"]),
            ke_v_s_rad: f(&inner["ke"]),
            kt_nm_a: f(&inner["kt"]),
            j_kg_m2: f(&inner["j"]),
            b_nm_s_rad: f(&inner["b"]),
            gear_ratio: f(&inner["n"]),
            kv: f(&inner["kv"]),
            v_max: f64::INFINITY,
            i_max_a: f64::INFINITY,
        }),
        d => panic!("drive {d}"),
    };
    let o = &v["outer"];
    let outer = match o["law"].as_str().unwrap() {
        "paper" => LinearLaw::Paper { kp: f(&o["kp"]) },
        "look_at" => LinearLaw::LookAt { kp: f(&o["kp"]) },
        "pi" => LinearLaw::Pi {
            kp: f(&o["kp"]),
            ki_per_s: f(&o["ki_per_s"]),
        },
        l => panic!("law {l}"),
    };
    LoopModel::new(
        InnerLoop {
            kc: f(&inner["kc"]),
            tc_s: f(&inner["tc_s"]),
            drive,
        },
        outer,
        f(&v["error_scale"]),
    )
    .unwrap()
}

#[test]
fn margins_match_reference() {
    let fx = load("analysis/margins.json");
    let cases = fx["cases"].as_array().unwrap();
    assert!(cases.len() >= 40);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let tau = f(&c["tau"]);
        let g0 = Tf::from_descending(&fv(&c["num"]), &fv(&c["den"])).unwrap();
        if !c["model"].is_null() {
            // the model builds the same open loop as python-control's block algebra
            let mine = model_from(&c["model"]).open_loop().unwrap();
            for p in c["g0_response"].as_array().unwrap() {
                let w = f(&p[0]);
                let z = mine.freq(w);
                let (re, im) = (f(&p[1]), f(&p[2]));
                let err = ((z.re - re).powi(2) + (z.im - im).powi(2)).sqrt();
                assert!(
                    err < 1e-9 * (1.0 + z.norm()),
                    "{name}: G0(j{w}) = {z}, ref {re}+{im}j"
                );
            }
        }
        let e = &c["exact"];
        let m = all_margins(&g0, tau).unwrap();
        // every gain crossover, none extra
        let wgc: Vec<f64> = m.gain_crossovers.iter().map(|g| g.w).collect();
        let want = fv(&e["gain_crossovers"]);
        assert_eq!(
            wgc.len(),
            want.len(),
            "{name}: gain crossovers {wgc:?} vs {want:?}"
        );
        for (g, w) in wgc.iter().zip(&want) {
            assert_rel("gain crossover", name, *g, *w, REL);
        }
        // phase crossovers: the first 25 in order, and the count inside the reference range
        let want = fv(&e["phase_crossovers"]);
        let range = fv(&e["phase_crossover_range"]);
        let wpc: Vec<f64> = m
            .phase_crossovers
            .iter()
            .map(|p| p.w)
            .filter(|&w| w >= range[0] && w <= range[1])
            .collect();
        assert_eq!(
            wpc.len() as u64,
            e["phase_crossover_count"].as_u64().unwrap(),
            "{name}: phase crossover count in {range:?}"
        );
        for (g, w) in wpc.iter().zip(&want) {
            assert_rel("phase crossover", name, *g, *w, REL);
        }
        assert_opt("gain margin", name, m.gain_margin, &e["gain_margin"], REL);
        assert_opt(
            "w_pc",
            name,
            m.phase_crossover_w,
            &e["phase_crossover_w"],
            REL,
        );
        assert_opt(
            "w_gc",
            name,
            m.gain_crossover_w,
            &e["gain_crossover_w"],
            REL,
        );
        match (m.phase_margin_deg, e["phase_margin_deg"].as_f64()) {
            (None, None) => {}
            // degrees near 0 are compared absolutely (1e-6 of 1 deg)
            (Some(g), Some(w)) => assert!((g - w).abs() <= REL * w.abs().max(1.0), "{name}: PM"),
            (g, w) => panic!("{name}: PM {g:?} vs {w:?}"),
        }
        let dm = m.delay_margin_s.is_finite().then_some(m.delay_margin_s);
        assert_opt("delay margin", name, dm, &e["delay_margin_s"], REL);
        if e["stable_reliable"].as_bool().unwrap() {
            assert_eq!(
                m.stable,
                e["stable"].as_bool().unwrap(),
                "{name}: stability"
            );
        }
        assert_opt(
            "critical delay",
            name,
            critical_delay(&g0).unwrap(),
            &c["critical_delay_s"],
            REL,
        );
        for p in c["pade"].as_array().unwrap() {
            let r = p["order"].as_u64().unwrap() as usize;
            let lp = g0.series(&pade(tau, r).unwrap());
            let pm = all_margins(&lp, 0.0).unwrap();
            let ctx = format!("{name} pade{r}");
            assert_opt("gain margin", &ctx, pm.gain_margin, &p["gain_margin"], REL);
            assert_opt(
                "w_pc",
                &ctx,
                pm.phase_crossover_w,
                &p["phase_crossover_w"],
                REL,
            );
            assert_opt("PM", &ctx, pm.phase_margin_deg, &p["phase_margin_deg"], REL);
            assert_opt(
                "w_gc",
                &ctx,
                pm.gain_crossover_w,
                &p["gain_crossover_w"],
                REL,
            );
        }
        for p in c["pade_critical"].as_array().unwrap() {
            let r = p["order"].as_u64().unwrap() as usize;
            let got = pade_critical_delay(&g0, r).unwrap();
            assert_opt(
                "pade critical delay",
                &format!("{name} r={r}"),
                got,
                &p["critical_delay_s"],
                REL,
            );
        }
    }
}

#[test]
fn pade_coefficients_match_python_control() {
    let fx = load("analysis/pade.json");
    let tau = f(&fx["tau"]);
    for row in fx["orders"].as_array().unwrap() {
        let r = row["order"].as_u64().unwrap() as usize;
        let p = pade(tau, r).unwrap();
        let k = p.den.coeffs()[0];
        // python's lists are descending and normalised to a unit constant term: same scaling
        let num: Vec<f64> = p.num.coeffs().iter().rev().map(|c| c / k).collect();
        let den: Vec<f64> = p.den.coeffs().iter().rev().map(|c| c / k).collect();
        // the coefficients are products of a few exact ratios: 1e-13 relative covers rounding
        for (g, w) in num
            .iter()
            .zip(fv(&row["num_desc"]))
            .chain(den.iter().zip(fv(&row["den_desc"])))
        {
            assert_rel("pade coefficient", &format!("order {r}"), *g, w, 1e-13);
        }
        assert_eq!(num.len(), r + 1);
    }
}

fn info_matches(ctx: &str, got: &StepInfo, want: &Value, rel: f64) {
    assert_rel("RiseTime", ctx, got.rise_time, f(&want["RiseTime"]), rel);
    assert_opt(
        "SettlingTime",
        ctx,
        got.settling_time,
        &want["SettlingTime"],
        rel,
    );
    assert_rel(
        "SettlingMin",
        ctx,
        got.settling_min,
        f(&want["SettlingMin"]),
        rel,
    );
    assert_rel(
        "SettlingMax",
        ctx,
        got.settling_max,
        f(&want["SettlingMax"]),
        rel,
    );
    assert_rel("Overshoot", ctx, got.overshoot, f(&want["Overshoot"]), rel);
    assert!(
        (got.undershoot - f(&want["Undershoot"])).abs() <= rel * 100.0,
        "{ctx}: undershoot"
    );
    assert_rel("Peak", ctx, got.peak, f(&want["Peak"]), rel);
    assert_rel("PeakTime", ctx, got.peak_time, f(&want["PeakTime"]), rel);
    assert_rel(
        "SteadyStateValue",
        ctx,
        got.steady_state_value,
        f(&want["SteadyStateValue"]),
        rel,
    );
}

#[test]
fn step_responses_and_step_info_match_reference() {
    let fx = load("analysis/step.json");
    let paper = load("paper_step.json");
    let model = LoopModel::paper_reference();
    assert_eq!(f(&fx["kc_km"]), 0.5);
    for (c, pc) in fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .zip(paper["cases"].as_array().unwrap())
    {
        let tau = f(&c["tau_s"]);
        let ctx = format!("tau={tau}");
        let t = fv(&c["t"]);
        let yp = fv(&c["y_pade10"]);
        let ye = fv(&c["y_exact"]);
        // 1. step_info on identical samples: python-control semantics exactly (the series are
        //    stored to 12 digits, hence 1e-9 rather than 1e-15)
        let s = step_info(&t, &yp, None, 0.02, (0.1, 0.9)).unwrap();
        info_matches(&ctx, &s, &c["info_pade10_coarse_last"], 1e-9);
        let s = step_info(&t, &yp, Some(0.5), 0.05, (0.2, 0.8)).unwrap();
        info_matches(&ctx, &s, &c["info_pade10_coarse_final0.5_5pct_20_80"], 1e-9);

        // 2. exact-delay response against the independent DDE solution (scipy DOP853 at
        //    rtol 1e-12): our FOH error is O(h^2), measured <= 1.6e-7 at h = 1 ms, so 1e-6
        //    has headroom yet fails for a zero-order hold of y(t - tau) (O(h): 2e-4..5e-4)
        let r = step_response(&model, tau, 40.0, 1e-3).unwrap();
        assert_eq!(r.t.len(), 40_001);
        let mine: Vec<f64> = (0..t.len()).map(|k| r.y[50 * k]).collect();
        let err_exact = mine
            .iter()
            .zip(&ye)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            err_exact < 1e-6,
            "{ctx}: exact-delay response off by {err_exact}"
        );
        // 3. against python-control's Pade-10 loop: no further than the independent exact
        //    solution is from it (the Pade error itself dominates)
        let gap = f(&c["pade10_vs_exact_max_abs"]);
        let err_pade = mine
            .iter()
            .zip(&yp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            err_pade <= gap * 1.01 + 1e-6,
            "{ctx}: {err_pade} vs Pade gap {gap}"
        );

        // 4. metrics of our 1 ms response vs the exact-delay reference on the same grid:
        //    threshold crossings can move by at most one sample (1 ms), amplitudes by 1e-6
        let info = r.info().unwrap();
        let want = &c["info_exact_fine_final0.5"];
        assert!(
            (info.rise_time - f(&want["RiseTime"])).abs() <= 2.0e-3 + 1e-9,
            "{ctx}: rise"
        );
        let st = info.settling_time.unwrap();
        assert!(
            (st - f(&want["SettlingTime"])).abs() <= 1.0e-3 + 1e-9,
            "{ctx}: settling"
        );
        assert!(
            (info.overshoot - f(&want["Overshoot"])).abs() < 1e-4,
            "{ctx}: overshoot"
        );
        assert!((info.peak - f(&want["Peak"])).abs() < 1e-6, "{ctx}: peak");
        assert!(
            (info.peak_time - f(&want["PeakTime"])).abs() <= 1.0e-3 + 1e-9,
            "{ctx}: peak t"
        );
        // 5. the paper_step.json numbers (Pade-10): overshoot within 0.01 points, settling
        //    within 10 ms (Pade ringing shifts the 2 % band crossing slightly)
        assert!(
            (info.overshoot - f(&pc["overshoot_pct"])).abs() < 0.01,
            "{ctx}"
        );
        assert!((st - f(&pc["settling_time_s"])).abs() < 0.01, "{ctx}");
        assert!((r.final_value - f(&pc["final_value"])).abs() < 1e-12);
    }
}

/// The sampled-data jitter margin (`sim::analysis::sampled_jitter`) against
/// tools/make_sampled_jitter_fixtures.py, which computes the same criterion by frequency-domain
/// alias sums of the inner loop's transfer function (no state space, no Gramian). Both refine
/// the supremum to ~1e-10 and the sums agree to ~1e-10 relative, so 1e-6 relative (the issue
/// asks for 1e-4) is four orders inside what is reached and far outside rounding.
#[test]
fn sampled_jitter_margin_matches_the_alias_sum_reference() {
    use sim::analysis::sampled_jitter::sampled_jitter_margin;
    let doc = load("analysis/sampled_jitter.json");
    let cases = doc["sampled_jitter_margin"].as_array().unwrap();
    assert!(cases.len() >= 16);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let model = model_from(c);
        let got = sampled_jitter_margin(&model, f(&c["frame_period_s"]), f(&c["tau0"]))
            .unwrap()
            .unwrap_or_else(|| panic!("{name}: the nominal sampled loop is stable"));
        assert_rel(
            "sampled jitter margin",
            name,
            got.j_s,
            f(&c["sampled_jitter_margin_s"]),
            1e-6,
        );
    }
}
