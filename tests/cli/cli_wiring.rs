//! `graspkit optimize` against the library: the CLI prints the optimum that
//! `optimize_forces` finds for the same scenario and settings.

use crate::common;
use graspkit::forces::{optimize_forces, ForceObjective, ForceSettings};
use graspkit::formats::scenario::Scenario;

#[test]
fn cli_forces_are_the_library_optimum() {
    let mut j = common::tripod_json();
    for c in j["contacts"].as_array_mut().unwrap() {
        c["type"] = "soft_finger".into();
    }
    j["force"]["mu"] = 0.6.into();
    j["force"]["torsional_coefficient"] = 1.5.into();
    j["force"]["w"] = serde_json::json!([0.2, -0.1, -1.0, 5.0, -3.0, 2.0]);
    let path = common::write_temp("wiring_optimize.json", j.to_string());
    for (objective, flag) in [
        (ForceObjective::Margin, "margin"),
        (ForceObjective::MinNormal, "min_normal"),
    ] {
        let (code, out, err) = common::output(common::graspkit().args([
            "optimize",
            path.to_str().unwrap(),
            "--objective",
            flag,
        ]));
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let cli: Vec<f64> = serde_json::from_value(v["lambda"].clone()).unwrap();
        let scenario = Scenario::from_path(&path).unwrap();
        let (model, q) = scenario.build().unwrap();
        let mut ws = graspkit::analysis::GraspWorkspace::new(&model);
        graspkit::analysis::update(&model, &mut ws, q.as_slice()).unwrap();
        let sol = optimize_forces(
            &model,
            &ws,
            &[0.2, -0.1, -1.0, 5.0, -3.0, 2.0],
            ForceSettings {
                objective,
                mu: 0.6,
                torsional_coefficient: 1.5,
                ..ForceSettings::default()
            },
        )
        .unwrap();
        assert!(sol.is_optimal(), "{flag}");
        assert_eq!(cli.len(), sol.lambda.len());
        let scale = sol.lambda.amax();
        for (a, b) in cli.iter().zip(sol.lambda.iter()) {
            assert!(
                (a - b).abs() <= 1e-9 * scale,
                "{flag}: CLI {a} vs library {b}"
            );
        }
        assert_eq!(v["objective_value"].as_f64(), Some(sol.objective_value));
    }
    let _ = std::fs::remove_file(&path);
}
