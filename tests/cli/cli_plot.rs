//! `graspkit plot`: files written in both formats, deterministic, errors exit 2
//! with a message naming the problem.

use crate::common::{self, TRIPOD};
use std::process::Output;

fn graspkit(args: &[&str]) -> Output {
    common::graspkit()
        .args(args)
        .output()
        .expect("run graspkit")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn writes_svg_and_png_deterministically() {
    for ext in ["svg", "png"] {
        let a = common::temp_path(&format!("a.{ext}"));
        let b = common::temp_path(&format!("b.{ext}"));
        for path in [&a, &b] {
            let o = graspkit(&[
                "plot",
                TRIPOD,
                "--out",
                path.to_str().unwrap(),
                "--view",
                "all",
                "--show",
                "all",
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
        }
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(
            bytes,
            std::fs::read(&b).unwrap(),
            "{ext} output differs between runs"
        );
        if ext == "svg" {
            let text = String::from_utf8(bytes).unwrap();
            let doc = roxmltree::Document::parse(&text).expect("valid XML");
            assert_eq!(doc.root_element().attribute("width"), Some("1500"));
            assert!(text.contains("paradigmatic_tripod_santello4"));
        } else {
            let dec = png::Decoder::new(std::io::Cursor::new(bytes));
            let reader = dec.read_info().expect("PNG decodes");
            assert_eq!((reader.info().width, reader.info().height), (1500, 1150));
        }
        let _ = std::fs::remove_file(&a);
        let _ = std::fs::remove_file(&b);
    }
}

#[test]
fn size_option_sets_the_image_size() {
    let out = common::temp_path("size.png");
    let o = graspkit(&[
        "plot",
        TRIPOD,
        "--out",
        out.to_str().unwrap(),
        "--size",
        "640x480",
        "--view",
        "front",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dec = png::Decoder::new(std::io::Cursor::new(std::fs::read(&out).unwrap()));
    let reader = dec.read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (640, 480));
    let _ = std::fs::remove_file(&out);
}

#[test]
fn bad_arguments_exit_2_naming_the_problem() {
    let out = common::temp_path("x.jpg");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--out", out.to_str().unwrap()], ".svg or .png"),
        (
            vec!["--out", "x.svg", "--view", "diagonal"],
            "unknown view `diagonal`",
        ),
        (
            vec!["--out", "x.svg", "--show", "hand,hands"],
            "unknown show item `hands`",
        ),
        (vec!["--out", "x.svg", "--size", "10x10"], "--size"),
        (vec!["--out", "x.svg", "--object", "cone:3"], "--object"),
        (
            vec!["--out", "x.svg", "--object", "sphere:1e308"],
            "the figure spans inf mm, too large to draw",
        ),
        (
            vec!["--out", "x.svg", "--show", "synergy", "--z", "1,2"],
            "--z",
        ),
        (
            vec!["--out", "x.svg", "--show", "forces", "--objective", "max"],
            "unknown objective `max`",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["plot", TRIPOD];
        all.extend(args.iter());
        let o = graspkit(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    assert!(!out.exists());
    // A scenario without delta_zr cannot show the quasi-static motion.
    let mut v = common::tripod_json();
    v.as_object_mut().unwrap().remove("delta_zr");
    let scenario = common::write_temp("no-dzr.json", v.to_string());
    let o = graspkit(&[
        "plot",
        scenario.to_str().unwrap(),
        "--out",
        common::temp_path("m.svg").to_str().unwrap(),
        "--show",
        "motion",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("delta_zr"), "{}", stderr(&o));
    let _ = std::fs::remove_file(&scenario);
}

/// The README's figure is what the README's command makes today.
#[test]
fn readme_figure_is_current() {
    let out = common::temp_path("readme.png");
    let o = graspkit(&[
        "plot",
        TRIPOD,
        "--out",
        out.to_str().unwrap(),
        "--view",
        "all",
        "--show",
        "hand,contacts,cones,forces,object",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let committed = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/figures/tripod.png"
    ))
    .expect("docs/figures/tripod.png");
    assert!(
        std::fs::read(&out).unwrap() == committed,
        "docs/figures/tripod.png is stale: regenerate it with the command in README.md"
    );
    let _ = std::fs::remove_file(&out);
}

/// `--objective` picks the optimiser's objective of `forces`; `given_forces`
/// draws the scenario's force.lambda. Different objectives, different figures.
#[test]
fn objective_and_given_forces_options() {
    let mut outs = Vec::new();
    for objective in ["margin", "min_normal", "min_torque"] {
        let out = common::temp_path(&format!("obj-{objective}.svg"));
        let o = graspkit(&[
            "plot",
            TRIPOD,
            "--out",
            out.to_str().unwrap(),
            "--show",
            "hand,contacts,forces,given_forces",
            "--objective",
            objective,
        ]);
        assert!(o.status.success(), "{objective}: {}", stderr(&o));
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(text.contains("force.lambda,"), "{objective}");
        assert!(
            text.contains(&format!("forces ({objective})")),
            "{objective}"
        );
        outs.push(text);
        let _ = std::fs::remove_file(&out);
    }
    assert_ne!(outs[0], outs[1]);
}
