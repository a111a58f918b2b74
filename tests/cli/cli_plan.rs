//! `graspkit plan`: a JSON plan, best first, every metric per grasp; bad input
//! exits with status 2 and a message naming the problem.

use crate::common;

fn plan(args: &[&str]) -> (i32, String, String) {
    common::output(common::graspkit().arg("plan").args(args))
}

#[test]
fn plan_prints_ranked_grasps_with_every_metric() {
    let (code, out, err) = plan(&[
        "--hand",
        "three_fingered",
        "--object",
        "box:50,50,50",
        "--samples",
        "12",
        "--metric",
        "uot",
        "--seed",
        "7",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["metric"], "uniformity");
    assert_eq!(v["larger_is_better"], false);
    let grasps = v["grasps"].as_array().unwrap();
    assert!(!grasps.is_empty());
    assert_eq!(v["best_index"], grasps[0]["index"]);
    let uot: Vec<f64> = grasps
        .iter()
        .map(|g| g["metrics"]["uniformity"].as_f64().unwrap())
        .collect();
    assert!(uot.windows(2).all(|w| w[0] <= w[1]), "{uot:?}");
    for key in [
        "min_singular_value",
        "isotropy",
        "ellipsoid_volume",
        "dist_singular",
        "uniformity",
        "epsilon",
    ] {
        assert!(grasps[0]["metrics"][key].is_number(), "{key}");
    }
    // Every metric of every grasp is the library's for the same plan (the force
    // margin null exactly where the library found no feasible squeeze).
    let hand = graspkit::formats::builtin::hand("three_fingered").unwrap();
    let object = graspkit::model::object::GraspObject::parse("box:50,50,50").unwrap();
    let settings = graspkit::planning::PlannerSettings {
        samples: 12,
        seed: 7,
        metric: graspkit::planning::Metric::Uniformity,
        ..Default::default()
    };
    let q_open = graspkit::report::plan::open_configuration(&hand);
    let lib = graspkit::planning::plan(&hand, &object, &q_open, &settings, &|| {}).unwrap();
    assert_eq!(lib.ranked.len(), grasps.len());
    let mut nulls = 0;
    for (g, l) in grasps.iter().zip(&lib.ranked) {
        assert_eq!(g["index"].as_u64(), Some(l.index as u64));
        assert_eq!(g["metrics"]["force_margin"].as_f64(), l.force_margin);
        assert_eq!(g["metrics"]["epsilon"].as_f64(), l.epsilon);
        nulls += usize::from(l.force_margin.is_none());
    }
    assert!(nulls < grasps.len(), "some grasp has a feasible squeeze");
    assert_eq!(grasps[0]["q"].as_array().unwrap().len(), 8);
    assert!(grasps[0]["contacts"].as_array().unwrap().len() >= 2);
}

#[test]
fn plan_writes_the_file_given_by_out() {
    let path = common::temp_path("plan.json");
    let (code, out, err) = plan(&[
        "--hand",
        "three_fingered",
        "--object",
        "sphere:40",
        "--samples",
        "4",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(v["samples"], 4);
}

#[test]
fn bad_plan_input_exits_2_with_a_message() {
    for (args, needle) in [
        (
            vec!["--hand", "three_fingered", "--object", "torus:3"],
            "unknown shape `torus`",
        ),
        (
            vec!["--hand", "three_fingered", "--object", "box:50,0,50"],
            "size[1]",
        ),
        (
            vec!["--hand", "nohand", "--object", "box:50,50,50"],
            "nohand",
        ),
        (
            vec![
                "--hand",
                "three_fingered",
                "--object",
                "box:5,5,5",
                "--metric",
                "best",
            ],
            "unknown metric `best`",
        ),
        (
            vec![
                "--hand",
                "three_fingered",
                "--object",
                "box:5,5,5",
                "--samples",
                "0",
            ],
            "samples",
        ),
    ] {
        let (code, _, err) = plan(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn plan_flags_out_of_range_exit_2_naming_the_flag() {
    let base = ["--hand", "three_fingered", "--object", "box:40,40,40"];
    for (args, needle) in [
        (vec!["--mu", "nan"], "--mu: must be finite and ≥ 0, got NaN"),
        (vec!["--mu", "inf"], "--mu: must be finite and ≥ 0, got inf"),
        (vec!["--mu=-1"], "--mu: must be finite and ≥ 0, got -1"),
        (vec!["--fmin=-1"], "--fmin: must be finite and ≥ 0, got -1"),
        (
            vec!["--fmin", "40", "--fmax", "30"],
            "--fmin: 40 exceeds --fmax = 30",
        ),
        (
            vec!["--fmax", "nan"],
            "--fmax: must be finite and > 0, got NaN",
        ),
        (vec!["--step", "inf"], "--step: must be finite and > 0"),
        (
            vec!["--samples", "100000000"],
            "--samples: must be between 1 and 100000, got 100000000",
        ),
        (
            vec!["--palm-thickness=-1"],
            "--palm-thickness: must be finite and ≥ 0, got -1",
        ),
        (
            vec!["--near-miss", "nan"],
            "--near-miss: must be finite and ≥ 0, got NaN",
        ),
        (
            vec!["--torsional-coefficient", "0"],
            "--torsional-coefficient: must be finite and > 0, got 0",
        ),
        (
            vec!["--epsilon-edges", "2"],
            "--epsilon-edges: must be between 3 and 1000, got 2",
        ),
    ] {
        let all: Vec<&str> = base.iter().copied().chain(args.iter().copied()).collect();
        let (code, out, err) = plan(&all);
        assert_eq!((code, out.as_str()), (2, ""), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn plan_draws_the_best_grasp_with_figure() {
    let png = common::temp_path("plan-best.png");
    let svg = common::temp_path("plan-best.svg");
    for path in [&png, &svg] {
        let (code, _, err) = plan(&[
            "--hand",
            "three_fingered",
            "--object",
            "cylinder:20,80",
            "--samples",
            "8",
            "--figure",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000, "PNG of {} bytes", bytes.len());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains("best grasp"),
        "{}",
        &text[..80]
    );
    let _ = std::fs::remove_file(&png);
    let _ = std::fs::remove_file(&svg);
    let (code, _, err) = plan(&[
        "--hand",
        "three_fingered",
        "--object",
        "box:50,50,50",
        "--samples",
        "2",
        "--figure",
        "best.jpg",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--figure best.jpg"), "{err}");
}

/// `--palm-thickness` and `--near-miss` reach the planner: the DH three-fingered
/// hand's palm (the hull of its finger bases) of 0 mm is no palm (no grasp
/// dropped for it, no palm near miss); a thick one stops or drops grasps that
/// the thin one kept; a near-miss distance of 0 lists none, a larger one at
/// least as many as the default with every gap within it.
#[test]
fn plan_palm_thickness_and_near_miss_flags_reach_the_planner() {
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "--hand",
            "three_fingered",
            "--object",
            "box:50,50,50",
            "--samples",
            "30",
            "--seed",
            "3",
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = plan(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        serde_json::from_str(&out).unwrap()
    };
    let all = |v: &serde_json::Value| -> Vec<serde_json::Value> {
        let mut g = v["grasps"].as_array().unwrap().clone();
        g.extend(v["dropped"].as_array().unwrap().iter().cloned());
        g.sort_by_key(|g| g["index"].as_u64().unwrap());
        assert_eq!(g.len(), 30);
        g
    };
    let palm_dropped = |v: &serde_json::Value| {
        all(v)
            .iter()
            .filter(|g| g["dropped"].as_str().is_some_and(|r| r.contains("palm")))
            .count()
    };
    let near = |v: &serde_json::Value, part: &str| -> Vec<f64> {
        all(v)
            .iter()
            .flat_map(|g| g["near_misses"].as_array().unwrap().clone())
            .filter(|n| n["part"] == part)
            .map(|n| n["gap"].as_f64().unwrap())
            .collect()
    };
    let none = run(&["--palm-thickness", "0"]);
    assert_eq!(palm_dropped(&none), 0);
    assert!(near(&none, "palm").is_empty());
    let thick = run(&["--palm-thickness", "60"]);
    let moved = all(&none)
        .iter()
        .zip(all(&thick).iter())
        .filter(|(a, b)| a["pose"] != b["pose"] || a["dropped"] != b["dropped"])
        .count();
    assert!(moved > 0, "a 60 mm palm changes some grasp");
    let default = run(&[]);
    let wide = run(&["--near-miss", "10"]);
    let (d, w) = (near(&default, "link"), near(&wide, "link"));
    assert!(
        !d.is_empty() && w.len() >= d.len(),
        "{} vs {}",
        d.len(),
        w.len()
    );
    assert!(d.iter().all(|g| *g <= 2.0) && w.iter().all(|g| *g <= 10.0));
    assert!(w.iter().any(|g| *g > 2.0), "some link ends 2–10 mm away");
    let zero = run(&["--near-miss", "0"]);
    assert!(near(&zero, "link").is_empty() && near(&zero, "palm").is_empty());
}
