//! `graspkit optimize`: the report's keys and values for the default scenario,
//! every objective, infeasible problems (status 0, `"status": "infeasible"`)
//! and bad input (status 2, a message naming the field).

use crate::common::{self, TRIPOD};

fn run(path: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    common::output(common::graspkit().arg("optimize").arg(path).args(args))
}

fn run_value(value: &serde_json::Value, args: &[&str]) -> (i32, String, String) {
    let p = common::write_temp("cli-opt.json", value.to_string());
    let r = run(&p, args);
    let _ = std::fs::remove_file(&p);
    r
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn every_objective_prints_the_documented_keys() {
    for objective in ["margin", "min_normal", "min_torque"] {
        let (code, out, err) = run(std::path::Path::new(TRIPOD), &["--objective", objective]);
        assert_eq!(code, 0, "{objective}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        for key in [
            "status",
            "objective",
            "lambda",
            "y",
            "delta_zr",
            "tau",
            "contact_angles",
            "friction_margin",
            "solve_time_us",
        ] {
            assert!(v.get(key).is_some(), "{objective}: missing {key}");
        }
        assert_eq!(v["status"], "optimal");
        assert_eq!(v["objective"], objective);
        assert_eq!(floats(&v["lambda"]).len(), 9, "3 per hard contact");
        assert_eq!(floats(&v["y"]).len(), 3);
        assert_eq!(floats(&v["delta_zr"]).len(), 4);
        assert_eq!(floats(&v["tau"]).len(), 20);
        assert_eq!(floats(&v["contact_angles"]).len(), 3);
        assert!(v["friction_margin"].as_f64().unwrap() > 0.0);
        assert!(v["solve_time_us"].as_f64().unwrap() > 0.0);
        // The margin is the smallest per-contact margin, and every angle is inside
        // the friction cone (μ = 0.5 in the default scenario).
        let margins: Vec<f64> = v["contacts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["margin"].as_f64().unwrap())
            .collect();
        let min = margins.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((min - v["friction_margin"].as_f64().unwrap()).abs() < 1e-12);
        // λ = λ₀ + E y with the printed basis.
        let (l, l0, y) = (floats(&v["lambda"]), floats(&v["lambda0"]), floats(&v["y"]));
        let e: Vec<Vec<f64>> = v["internal_forces_basis"]
            .as_array()
            .unwrap()
            .iter()
            .map(floats)
            .collect();
        for r in 0..9 {
            let ey: f64 = (0..y.len()).map(|k| e[r][k] * y[k]).sum();
            assert!(
                (l[r] - l0[r] - ey).abs() < 1e-9 * (1.0 + l[r].abs()),
                "{objective}: row {r}"
            );
        }
        for a in floats(&v["contact_angles"]) {
            assert!(a <= 0.5f64.atan() + 1e-6, "{objective}: angle {a}");
        }
    }
}

#[test]
fn margin_is_the_default_and_beats_the_other_objectives_on_margin() {
    let (_, out, _) = run(std::path::Path::new(TRIPOD), &[]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["objective"], "margin");
    assert_eq!(v["particular_solution"], "grasp_stiffness");
    let best = v["friction_margin"].as_f64().unwrap();
    for objective in ["min_normal", "min_torque"] {
        let (_, out, _) = run(std::path::Path::new(TRIPOD), &["--objective", objective]);
        let o: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert!(o["friction_margin"].as_f64().unwrap() <= best + 1e-6);
    }
}

#[test]
fn infeasible_problem_is_a_result_with_status_zero() {
    let mut s = common::tripod_json();
    s["force"]["w"] = serde_json::json!([0.0, 0.0, 100.0, 0.0, 0.0, 0.0]);
    let (code, out, err) = run_value(&s, &[]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "infeasible");
    assert!(v["lambda"].is_null() && v["friction_margin"].is_null());
    let named = v["infeasible_constraints"].as_array().unwrap();
    assert!(
        named.iter().any(|c| c["constraint"] == "max_force"),
        "{named:?}"
    );
    assert!(!out.to_lowercase().contains("nan"));
    // μ = 0 under a moment about the centre.
    let mut s = common::tripod_json();
    s["force"]["mu"] = 0.0.into();
    s["force"]["w"] = serde_json::json!([0.0, 0.0, 0.0, 0.0, 0.0, 50.0]);
    let (code, out, _) = run_value(&s, &["--objective", "min_normal"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "infeasible");
    assert!(v["infeasible_constraints"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c["constraint"] == "friction_cone"));
}

fn expect_error(value: serde_json::Value, args: &[&str], needles: &[&str]) {
    let (code, _, err) = run_value(&value, args);
    assert_eq!(code, 2, "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "message `{err}` lacks `{n}`");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.to_lowercase().contains("nan"), "{err}");
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    let mut s = common::tripod_json();
    s["force"]["mu"] = (-0.5).into();
    expect_error(s, &[], &["force.mu", "≥ 0"]);
    let mut s = common::tripod_json();
    s["force"]["fmin"] = 40.0.into();
    expect_error(s, &[], &["force.fmin", "exceeds fmax"]);
    let mut s = common::tripod_json();
    s["force"]["w"] = serde_json::json!([0.0, 1.0]);
    expect_error(s, &[], &["force.w", "6"]);
    let mut s = common::tripod_json();
    s.as_object_mut().unwrap().remove("force");
    expect_error(s, &[], &["force", "needs a force block"]);
    expect_error(
        common::tripod_json(),
        &["--safety-angle", "3"],
        &["--safety-angle"],
    );
    expect_error(
        common::tripod_json(),
        &["--torsional-coefficient=-1"],
        &["--torsional-coefficient"],
    );
    let (code, _, err) = run(std::path::Path::new(TRIPOD), &["--objective", "max_grip"]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown objective `max_grip`"), "{err}");
    let mut s = common::tripod_json();
    s["contacts"].as_array_mut().unwrap().truncate(2);
    s["force"].as_object_mut().unwrap().remove("lambda");
    expect_error(s, &[], &["singular grasp"]);
}

#[test]
fn particular_solutions_agree_without_load_and_differ_under_load() {
    let mut s = common::tripod_json();
    // A non-scalar contact stiffness separates the three particular solutions.
    let diag: Vec<Vec<f64>> = (0..9)
        .map(|r| {
            (0..9)
                .map(|c| if r == c { 1.0 + r as f64 } else { 0.0 })
                .collect()
        })
        .collect();
    s["stiffness"] = serde_json::json!({"contact": diag, "joint": 2.0});
    s["force"]["w"] = serde_json::json!([0.0, 0.0, -2.0, 0.0, 0.0, 0.0]);
    let mut l0 = Vec::new();
    for p in ["grasp_stiffness", "contact_stiffness", "pseudo_inverse"] {
        let (code, out, err) = run_value(&s, &["--particular", p]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["particular_solution"], p);
        l0.push(floats(&v["lambda0"]));
    }
    let diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    assert!(diff(&l0[0], &l0[1]) > 1e-6 && diff(&l0[1], &l0[2]) > 1e-6);
    s["force"]["w"] = serde_json::json!([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    for p in ["grasp_stiffness", "contact_stiffness", "pseudo_inverse"] {
        let (_, out, _) = run_value(&s, &["--particular", p]);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert!(floats(&v["lambda0"]).iter().all(|x| *x == 0.0));
    }
}
