//! The `graspkit` binary: the default scenario, and bad scenarios exiting with
//! status 2 and a message that names the problem.

use crate::common;

fn run_scenario(value: &serde_json::Value) -> (i32, String, String) {
    let path = common::write_temp("cli.json", value.to_string());
    let out = common::output(common::graspkit().arg("analyze").arg(&path));
    let _ = std::fs::remove_file(&path);
    out
}

#[test]
fn default_scenario_prints_every_reference_key() {
    let out = common::graspkit()
        .args(["analyze", common::TRIPOD])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "q",
        "fingertips",
        "contact_points",
        "contact_normals",
        "object_center",
        "H",
        "G",
        "J",
        "S",
        "JS",
        "V",
        "P",
        "Q",
        "T",
        "Y",
        "delta_u",
        "delta_lambda",
        "delta_tau",
        "delta_q",
        "delta_sigma",
        "delta_z",
        "delta_qr",
        "internal_forces_basis",
        "internal_forces_dim",
        "rb_Zrb",
        "rb_Urb",
        "rb_Qrb",
        "rb_dim",
        "K",
        "quality",
        "force_check",
        "kin_manipulability_eigenvalues",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["internal_forces_dim"], 3);
    // The Ferrari–Canny ε with the scenario's μ (0.5): the tripod is force closure.
    let fc = &v["ferrari_canny"];
    assert_eq!(fc["mu"], 0.5);
    assert_eq!(fc["force_closure"], true);
    let eps = fc["epsilon"].as_f64().unwrap();
    assert!(eps > 0.0 && eps < 1.0, "ε = {eps}");
    let dir: Vec<f64> = fc["weakest_direction"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(dir.len(), 6);
    assert!((dir.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
}

fn expect_error(value: serde_json::Value, needles: &[&str]) {
    let (code, _, err) = run_scenario(&value);
    assert_eq!(code, 2, "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "message `{err}` lacks `{n}`");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.to_lowercase().contains("nan"), "{err}");
}

#[test]
fn unknown_hand() {
    let mut s = common::tripod_json();
    s["hand"] = "robotiq".into();
    expect_error(s, &["unknown hand `robotiq`", "paradigmatic"]);
}

#[test]
fn wrong_q_length() {
    let mut s = common::tripod_json();
    s["q"] = serde_json::json!([0.1, 0.2, 0.3]);
    s["synergies"] = serde_json::Value::Null;
    expect_error(s, &["q:", "20 joints", "3 values"]);
}

#[test]
fn finger_out_of_range() {
    let mut s = common::tripod_json();
    s["contacts"][1]["finger"] = 7.into();
    expect_error(s, &["contacts[1].finger", "finger 7 does not exist"]);
}

#[test]
fn link_out_of_range() {
    let mut s = common::tripod_json();
    s["contacts"][2]["link"] = 4.into();
    expect_error(s, &["contacts[2].link", "link 4 does not exist"]);
}

#[test]
fn alpha_out_of_range() {
    let mut s = common::tripod_json();
    s["contacts"][0]["alpha"] = 1.5.into();
    expect_error(s, &["contacts[0].alpha", "outside [0, 1]"]);
}

#[test]
fn no_contacts() {
    let mut s = common::tripod_json();
    s["contacts"] = serde_json::json!([]);
    expect_error(s, &["no contacts"]);
}

#[test]
fn singular_grasp_is_reported_as_such() {
    // Two point contacts cannot resist a torque about the line through them.
    let mut s = common::tripod_json();
    s["contacts"].as_array_mut().unwrap().truncate(2);
    s.as_object_mut().unwrap().remove("force");
    expect_error(s, &["singular grasp"]);
}

#[test]
fn unknown_field_and_bad_type_are_named() {
    let mut s = common::tripod_json();
    s["stifness"] = 3.into();
    expect_error(s, &["unknown field `stifness`"]);
    let mut s = common::tripod_json();
    s["contacts"][0]["type"] = "sticky".into();
    expect_error(s, &["sticky"]);
}

#[test]
fn missing_file() {
    let out = common::graspkit()
        .args(["analyze", "/nonexistent/scenario.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read /nonexistent/scenario.json"));
}

#[test]
fn bench_reports_every_stage() {
    let out = common::graspkit()
        .args(["bench", common::TRIPOD, "--iterations", "50"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "kinematics",
        "contacts_h_g_j",
        "quasistatic_maps_and_e",
        "stiffness",
        "metrics",
        "total",
    ] {
        assert!(v["median_ns"][k].as_u64().unwrap() > 0, "{k}");
    }
}

/// An error's message says each cause once: an error that prints its OS error is
/// not followed by the same OS error again.
#[test]
fn a_missing_file_is_named_once_with_its_os_error() {
    let missing = "/nonexistent/graspkit/missing";
    let json = format!("{missing}.json");
    let yaml = format!("{missing}.yaml");
    let mcap = format!("{missing}.mcap");
    for args in [
        vec!["analyze", json.as_str()],
        vec!["optimize", json.as_str()],
        vec!["bench", json.as_str()],
        vec!["plot", json.as_str(), "--out", "x.svg"],
        vec!["plan", "--hand", yaml.as_str(), "--object", "sphere:30"],
        vec!["plan", "--hand", "paradigmatic", "--object", yaml.as_str()],
        vec!["map-synergies", "--robot", yaml.as_str(), "--robot-q", "0"],
        vec!["replay", mcap.as_str()],
    ] {
        let (code, _, err) = common::output(common::graspkit().args(&args));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.matches("os error 2").count(), 1, "{args:?}: {err}");
        assert!(err.contains(missing), "{args:?}: {err}");
    }
}
