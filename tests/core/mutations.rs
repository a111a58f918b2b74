//! Seeded mutations of the files users give graspkit (the reference scenarios, the
//! hand files, the URDF, object files and meshes, node configurations) through each
//! parser and what follows it (`tests/common/inputs.rs`, the same steps as the
//! cargo-fuzz targets): an error with a message or an answer, never a panic. The
//! seeds are fixed, so a failure repeats; `scripts/fuzz.sh` runs the same inputs
//! through the fuzz targets for as long as asked.

use crate::common;
use crate::inputs::{self, Outcome};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Numbers a user's mistake puts in a file: huge, tiny, negative, not numbers.
const NUMBERS: &[&str] = &[
    "1e300",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "-1",
    "0",
    "-0",
    "5e-324",
    "1e-300",
    "123456789012345678901234567890",
    "nan",
    ".inf",
    "-.inf",
    "1e200",
    "18446744073709551616",
    "4294967296",
    "100000000",
];

/// Bytes that change a document's structure.
const STRUCTURE: &[u8] = b"{}[]:,\"'\n -#&*!|>?%@`\\";

/// One mutant of `text`: 1 to 4 edits of numbers, bytes and ranges.
pub fn mutate(text: &[u8], rng: &mut StdRng) -> Vec<u8> {
    let mut t = text.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        if t.is_empty() {
            t.extend_from_slice(b"{}");
        }
        let at = rng.random_range(0..t.len());
        match rng.random_range(0..7) {
            // Replace the number that starts at or after `at`.
            0 | 1 => {
                if let Some(s) = (at..t.len()).find(|&i| t[i].is_ascii_digit()) {
                    let mut e = s;
                    while e < t.len()
                        && matches!(t[e], b'0'..=b'9' | b'.' | b'e' | b'E' | b'-' | b'+')
                    {
                        e += 1;
                    }
                    let n = NUMBERS[rng.random_range(0..NUMBERS.len())];
                    t.splice(s..e, n.bytes());
                }
            }
            2 => {
                let end = (at + rng.random_range(1..16)).min(t.len());
                t.drain(at..end);
            }
            3 => {
                let end = (at + rng.random_range(1..64)).min(t.len());
                let piece = t[at..end].to_vec();
                t.splice(at..at, piece);
            }
            4 => t.insert(at, STRUCTURE[rng.random_range(0..STRUCTURE.len())]),
            5 => t[at] = rng.random(),
            _ => t.truncate(at),
        }
    }
    t
}

/// Runs `n` mutants of each seed through `run`; returns (answers, refusals,
/// skipped) and fails naming the first input that panicked.
fn run_mutants(
    name: &str,
    seeds: &[Vec<u8>],
    n: usize,
    run: impl Fn(&[u8]) -> Outcome,
) -> [usize; 3] {
    let mut counts = [0; 3];
    let mut rng = StdRng::seed_from_u64(0x5eed_0000 + name.len() as u64);
    for seed in seeds {
        // The seed itself first: it must be an answer or a clean refusal too.
        for k in 0..=n {
            let input = if k == 0 {
                seed.clone()
            } else {
                mutate(seed, &mut rng)
            };
            let outcome = catch_unwind(AssertUnwindSafe(|| run(&input))).unwrap_or_else(|_| {
                panic!(
                    "{name}: input {k} panicked:\n{}",
                    String::from_utf8_lossy(&input)
                )
            });
            counts[match outcome {
                Outcome::Answer => 0,
                Outcome::Refused => 1,
                Outcome::Skipped => 2,
            }] += 1;
        }
    }
    counts
}

fn text(f: impl Fn(&str) -> Outcome) -> impl Fn(&[u8]) -> Outcome {
    move |b| f(&String::from_utf8_lossy(b))
}

fn read(path: impl AsRef<std::path::Path>) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Both outcomes must occur, or the mutations tested nothing.
fn check_counts(name: &str, c: [usize; 3]) {
    eprintln!(
        "{name}: {} answers, {} refusals, {} skipped",
        c[0], c[1], c[2]
    );
    assert!(c[0] > 0 && c[1] > 0, "{name}: {c:?}");
}

#[test]
fn mutated_scenarios_are_answered_or_refused() {
    let mut seeds: Vec<Vec<u8>> = common::reference_cases()
        .iter()
        .map(|(_, p)| read(p))
        .collect();
    seeds.push(read(format!("{ROOT}/config/scenarios/tripod.json")));
    check_counts(
        "scenario",
        run_mutants("scenario", &seeds, 80, text(inputs::scenario)),
    );
}

#[test]
fn mutated_hand_files_are_answered_or_refused() {
    let mut seeds = Vec::new();
    for h in [
        "paradigmatic",
        "modular",
        "three_fingered",
        "underactuated1",
        "dlr_ii",
    ] {
        seeds.push(read(format!("{ROOT}/config/hands/{h}.yaml")));
    }
    // The same hand as JSON and as YAML flow style.
    let modular = String::from_utf8(read(format!("{ROOT}/config/hands/modular.yaml"))).unwrap();
    let spec: serde_json::Value = serde_saphyr::from_str(&modular).unwrap();
    seeds.push(serde_json::to_vec(&spec).unwrap());
    check_counts("hand", run_mutants("hand", &seeds, 300, text(inputs::hand)));
}

#[test]
fn mutated_urdfs_are_answered_or_refused() {
    let seeds = vec![read(format!("{ROOT}/config/hands/three_fingered.urdf"))];
    check_counts(
        "urdf",
        run_mutants("urdf", &seeds, 1000, text(inputs::urdf)),
    );
}

#[test]
fn mutated_objects_are_answered_or_refused() {
    let with = |kind: u8, body: &[u8]| [&[kind][..], body].concat();
    let obj = b"v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
    let mut stl = b"solid t\n".to_vec();
    for f in [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]] {
        let v = [
            [0.0, 0.0, 0.0],
            [10.0, 0.0, 0.0],
            [0.0, 10.0, 0.0],
            [0.0, 0.0, 10.0],
        ];
        stl.extend_from_slice(b"facet normal 0 0 0\nouter loop\n");
        for i in f {
            let [x, y, z] = v[i];
            stl.extend_from_slice(format!("vertex {x} {y} {z}\n").as_bytes());
        }
        stl.extend_from_slice(b"endloop\nendfacet\n");
    }
    stl.extend_from_slice(b"endsolid t\n");
    let seeds = vec![
        with(0, b"shape: box\nsize: [40, 30, 20]\nposition: [0, 0, 60]\nrotation_rpy: [0, 0.3, 0]\n"),
        with(0, b"{\"shape\": \"cylinder\", \"radius\": 20, \"height\": 80, \"quaternion_xyzw\": [0, 0, 0, 1]}"),
        with(1, obj),
        with(5, obj),
        with(2, &stl),
        with(3, b"sphere:25"),
        with(3, b"box:40,30,20"),
    ];
    check_counts("object", run_mutants("object", &seeds, 300, inputs::object));
}

#[test]
fn mutated_node_configs_are_answered_or_refused() {
    let seeds = vec![
        read(format!("{ROOT}/config/node.yaml")),
        read(format!("{ROOT}/bags/paradigmatic_santello.yaml")),
        read(format!("{ROOT}/bags/underactuated1_gz.yaml")),
    ];
    check_counts(
        "node config",
        run_mutants("node", &seeds, 300, text(inputs::node_config)),
    );
}

fn tripod_with(edit: impl Fn(&mut serde_json::Value)) -> graspkit::Scenario {
    let mut v = common::tripod_json();
    edit(&mut v);
    graspkit::Scenario::from_json(&v.to_string()).unwrap()
}

/// Every number of a report, or the path of the first `null`.
fn first_null(v: &serde_json::Value, path: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(path.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .find_map(|(k, x)| first_null(x, &format!("{path}.{k}"))),
        _ => None,
    }
}

#[test]
fn huge_inputs_are_answered_in_full_or_refused_naming_the_input() {
    use graspkit::report::{analyze::analyze, optimize::optimize};
    let options = graspkit::report::optimize::OptimizeOptions::default();
    // A complete answer, or an error naming the output field and the input.
    let answered_or_named =
        |r: Result<serde_json::Value, graspkit::InputError>, out: &str, input: &str| match r {
            Ok(mut r) => {
                // Without an optimum, optimize reports no forces (null).
                if r.get("status").is_some_and(|s| s != "optimal") {
                    for k in [
                        "lambda",
                        "y",
                        "internal_forces_basis",
                        "delta_zr",
                        "tau",
                        "contact_angles",
                        "friction_margin",
                        "objective_value",
                        "contacts",
                    ] {
                        assert!(r[k].is_null(), "{k}");
                        r.as_object_mut().unwrap().remove(k);
                    }
                }
                assert_eq!(first_null(&r, ""), None);
                false
            }
            Err(e) => {
                let e = e.to_string();
                assert!(
                    e.starts_with(out) && e.contains(&format!("`{input}` is too large")),
                    "{e}"
                );
                true
            }
        };
    let mut refused = [0; 3];
    for x in [1e300, -1e308, f64::MAX, 1e200, 1e160] {
        let s = tripod_with(|v| v["delta_zr"] = serde_json::json!([x, x, -x, x]));
        refused[0] += answered_or_named(analyze(&s), "delta_", "delta_zr") as usize;
        let s =
            tripod_with(|v| v["force"]["lambda"] = serde_json::json!([x, 0, 1, 2, x, 3, 0, 0, x]));
        refused[1] += answered_or_named(analyze(&s), "force_check.", "force.lambda") as usize;
        let s = tripod_with(|v| v["force"]["w"] = serde_json::json!([x, 0, -x, 0, x, 0]));
        refused[2] += answered_or_named(optimize(&s, &options), "", "force.w") as usize;
    }
    // Near the largest float each input overflows something.
    assert!(refused.iter().all(|&n| n > 0), "{refused:?}");
    // Large values whose results stay finite are answered, every number present.
    for x in [1e100, -1e50, 1e-300] {
        let s = tripod_with(|v| {
            v["delta_zr"] = serde_json::json!([x, x, -x, x]);
            v["force"]["lambda"] = serde_json::json!([x, 0, 1, 2, x, 3, 0, 0, x]);
        });
        let r = analyze(&s).unwrap();
        assert_eq!(first_null(&r, ""), None, "{x}");
        assert!(r["delta_u"][0].as_f64().unwrap().is_finite());
    }
}

#[test]
fn hand_files_in_yaml_flow_style_and_json_parse_alike() {
    use graspkit::formats::hand_file::parse_hand;
    let block = String::from_utf8(read(format!("{ROOT}/config/hands/modular.yaml"))).unwrap();
    let spec: serde_json::Value = serde_saphyr::from_str(&block).unwrap();
    let json = serde_json::to_string(&spec).unwrap();
    // Flow style: JSON without the quotes around keys and plain strings.
    let flow = json
        .replace("\":", "\": ")
        .replace(',', ", ")
        .replace('"', "");
    assert!(
        flow.starts_with("{fingers: [{base: [[1, 0, 0, 48]"),
        "{flow}"
    );
    let from_block = parse_hand(&block, "block").unwrap();
    for (what, text) in [("json", &json), ("flow", &flow)] {
        let h = parse_hand(text, what).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(
            (h.name.as_str(), h.nq),
            (from_block.name.as_str(), from_block.nq)
        );
        assert_eq!(h.joint_limits(), from_block.joint_limits(), "{what}");
    }
    // JSON of the wrong shape keeps JSON's message, with its line and column.
    let e = parse_hand(r#"{"name": 3}"#, "h.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 1 column"), "{e}");
    // Broken flow YAML is YAML's error.
    let e = parse_hand("{name: x, fingers: [", "h.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("h.yaml: "), "{e}");
}

#[test]
fn deeply_nested_documents_are_refused_without_overflowing_the_stack() {
    let n = 100_000;
    let deep = [
        "[".repeat(n),
        "{\"a\": ".repeat(n),
        "{a: ".repeat(n),
        "- ".repeat(n),
        (0..2000)
            .map(|i| format!("{}a:\n", " ".repeat(i)))
            .collect(),
    ];
    for text in &deep {
        for (name, f) in [
            ("scenario", inputs::scenario as fn(&str) -> Outcome),
            ("hand", inputs::hand),
            ("urdf", inputs::urdf),
            ("node config", inputs::node_config),
        ] {
            assert_eq!(f(text), Outcome::Refused, "{name}");
        }
        assert_eq!(
            inputs::object(&[&[0u8][..], text.as_bytes()].concat()),
            Outcome::Refused
        );
    }
}
