//! `graspkit optimize` against the library: the CLI prints the optimum that
//! `optimize_forces` finds for the same scenario and settings.

use crate::common;
use graspkit::forces::{optimize_forces, ForceObjective, ForceSettings};
use graspkit::formats::scenario::Scenario;

#[test]
fn cli_forces_are_the_library_optimum() {
    let mut optimal = 0;
    // Two soft fingers and a hard one (with 4 synergies three soft fingers
    // cannot squeeze to fmin at this posture), several loads.
    for w in [
        [0.0; 6],
        [0.1, 0.0, -1.0, 0.0, 0.0, 10.0],
        [0.2, -0.1, -1.0, 5.0, -3.0, 2.0],
    ] {
        let mut j = common::tripod_json();
        for (c, kind) in j["contacts"].as_array_mut().unwrap().iter_mut().zip([
            "soft_finger",
            "soft_finger",
            "hard_finger",
        ]) {
            c["type"] = kind.into();
        }
        j["force"]["mu"] = 0.6.into();
        j["force"]["torsional_coefficient"] = 1.5.into();
        j["force"]["w"] = serde_json::json!(w);
        j["force"].as_object_mut().unwrap().remove("lambda");
        let path = common::write_temp("wiring_optimize.json", j.to_string());
        let scenario = Scenario::from_path(&path).unwrap();
        let (model, q) = scenario.build().unwrap();
        let mut ws = graspkit::analysis::GraspWorkspace::new(&model);
        graspkit::analysis::update(&model, &mut ws, q.as_slice()).unwrap();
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
            let sol = optimize_forces(
                &model,
                &ws,
                &w,
                ForceSettings {
                    objective,
                    mu: 0.6,
                    torsional_coefficient: 1.5,
                    ..ForceSettings::default()
                },
            )
            .unwrap();
            assert_eq!(
                v["status"].as_str(),
                Some(sol.status.as_str()),
                "{flag} {w:?}"
            );
            if !sol.is_optimal() {
                assert!(v["lambda"].is_null());
                continue;
            }
            optimal += 1;
            let cli: Vec<f64> = serde_json::from_value(v["lambda"].clone()).unwrap();
            assert_eq!(cli.len(), sol.lambda.len());
            let scale = sol.lambda.amax();
            for (a, b) in cli.iter().zip(sol.lambda.iter()) {
                assert!(
                    (a - b).abs() <= 1e-9 * scale,
                    "{flag} {w:?}: CLI {a} vs library {b}"
                );
            }
            assert_eq!(v["objective_value"].as_f64(), Some(sol.objective_value));
        }
        let _ = std::fs::remove_file(&path);
    }
    assert!(optimal > 0, "some load has an optimum");
}
