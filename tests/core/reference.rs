//! SynGrasp 2.2 parity: every reference case (tests/data/syngrasp, or
//! `$GRASPKIT_REFERENCE`) runs through the same code path as `graspkit analyze` and
//! must agree with SynGrasp's own results to 1e-6 relative to the largest entry of
//! each reference matrix (min 1). Subspaces are compared as subspaces (projectors;
//! images through the basis change), per the reference README.

use crate::common;
use graspkit::formats::scenario::Scenario;
use graspkit::report::analyze::analyze;
use nalgebra::DMatrix;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

fn to_matrix(v: &Value) -> DMatrix<f64> {
    match v {
        Value::Number(n) => DMatrix::from_element(1, 1, n.as_f64().unwrap()),
        Value::Array(rows) if rows.is_empty() => DMatrix::zeros(0, 0),
        Value::Array(rows) if rows[0].is_array() => {
            let r: Vec<Vec<f64>> = rows
                .iter()
                .map(|row| {
                    row.as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect()
                })
                .collect();
            let cols = r[0].len();
            DMatrix::from_fn(r.len(), cols, |i, j| r[i][j])
        }
        Value::Array(xs) => {
            DMatrix::from_iterator(xs.len(), 1, xs.iter().map(|x| x.as_f64().unwrap()))
        }
        other => panic!("not numeric: {other}"),
    }
}

fn tol_of(reference: &DMatrix<f64>) -> f64 {
    1e-6 * reference.amax().max(1.0)
}

fn check_close(errors: &mut Vec<String>, key: &str, ours: &DMatrix<f64>, theirs: &DMatrix<f64>) {
    if ours.shape() != theirs.shape() {
        errors.push(format!(
            "{key}: shape {:?} vs reference {:?}",
            ours.shape(),
            theirs.shape()
        ));
        return;
    }
    if theirs.is_empty() {
        return;
    }
    let d = (ours - theirs).amax();
    let tol = tol_of(theirs);
    // Negated so that NaN fails.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(d <= tol) {
        errors.push(format!("{key}: max difference {d:.3e} > {tol:.3e}"));
    }
}

fn projector(b: &DMatrix<f64>) -> DMatrix<f64> {
    // Orthonormalise first: the reference bases are orthonormal, ours too, but
    // the projector must not depend on that.
    let q = b.clone().qr().q();
    &q * q.transpose()
}

fn compare_case(name: &str, ours: &Value, expected: &Value) -> Vec<String> {
    let mut errors = Vec::new();
    let exp = expected.as_object().unwrap();
    let get = |k: &str| ours.get(k);
    for (key, theirs) in exp {
        if key == "name" {
            continue;
        }
        let Some(mine) = get(key) else {
            errors.push(format!("{key}: missing from the report"));
            continue;
        };
        match key.as_str() {
            "internal_forces_dim" | "rb_dim" => {
                if mine != theirs {
                    errors.push(format!("{key}: {mine} vs reference {theirs}"));
                }
            }
            "internal_forces_basis" | "rb_Zrb" => {
                let (a, b) = (to_matrix(mine), to_matrix(theirs));
                if a.ncols() != b.ncols() || a.nrows() != b.nrows() {
                    errors.push(format!("{key}: shape {:?} vs {:?}", a.shape(), b.shape()));
                } else if b.ncols() > 0 {
                    check_close(
                        &mut errors,
                        &format!("{key} (projector)"),
                        &projector(&a),
                        &projector(&b),
                    );
                }
            }
            "rb_Urb" | "rb_Qrb" => {
                // Images of Zrb: with R = Zrb_oursᵀ Zrb_ref (orthogonal when the
                // subspaces agree), ours · R must equal the reference.
                let z_ours = to_matrix(get("rb_Zrb").unwrap());
                let z_ref = to_matrix(&exp["rb_Zrb"]);
                let r = z_ours.transpose() * z_ref;
                check_close(&mut errors, key, &(to_matrix(mine) * r), &to_matrix(theirs));
            }
            "kin_manipulability_eigenvalues" => {
                let mut a: Vec<f64> = to_matrix(mine).iter().copied().collect();
                let mut b: Vec<f64> = to_matrix(theirs).iter().copied().collect();
                a.sort_by(f64::total_cmp);
                b.sort_by(f64::total_cmp);
                let a = DMatrix::from_vec(a.len(), 1, a);
                let b = DMatrix::from_vec(b.len(), 1, b);
                check_close(&mut errors, key, &a, &b);
            }
            "quality" => {
                // SynGrasp marks a singular H_O (hand–object Jacobian) with a list
                // or a tiny value of one of its three metrics; its `eigs(…,'sm')`
                // then returns the wrong eigenvalue, so those metrics are not
                // compared, but graspkit must flag the configuration singular.
                let ho_keys = [
                    "dist_singular_configuration",
                    "manipulability_ellipsoid_volume",
                    "uniformity_of_transformation",
                ];
                let singular = ho_keys.iter().any(|k| match &theirs[*k] {
                    Value::Array(_) => true,
                    Value::Number(n) => n.as_f64().unwrap().abs() < 1e-3,
                    _ => false,
                });
                if singular && mine["singular_configuration"] != Value::Bool(true) {
                    errors.push("quality: SynGrasp finds H_O singular, graspkit does not".into());
                }
                for (k, v) in theirs.as_object().unwrap() {
                    if singular && ho_keys.contains(&k.as_str()) {
                        continue;
                    }
                    check_close(
                        &mut errors,
                        &format!("quality.{k}"),
                        &to_matrix(&mine[k]),
                        &to_matrix(v),
                    );
                }
            }
            "force_check" => {
                for (k, v) in theirs.as_object().unwrap() {
                    if k == "friction_ok" {
                        if &mine[k] != v {
                            errors.push(format!("force_check.friction_ok: {} vs {v}", mine[k]));
                        }
                    } else if k == "vcost" {
                        let (a, b) = (mine[k].as_f64().unwrap(), v.as_f64().unwrap());
                        if (a - b).abs() > 1e-6 * b.abs().max(1.0) {
                            errors.push(format!("force_check.vcost: {a} vs {b}"));
                        }
                    } else {
                        check_close(
                            &mut errors,
                            &format!("force_check.{k}"),
                            &to_matrix(&mine[k]),
                            &to_matrix(v),
                        );
                    }
                }
            }
            _ => check_close(&mut errors, key, &to_matrix(mine), &to_matrix(theirs)),
        }
    }
    errors.iter().map(|e| format!("{name}: {e}")).collect()
}

#[test]
fn every_reference_case_matches_syngrasp() {
    let dir = common::reference_dir();
    let cases = common::reference_cases();
    assert!(!cases.is_empty(), "no reference cases in {}", dir.display());
    let mut failures = Vec::new();
    for (name, path) in &cases {
        let expected = common::reference_expected(name);
        let scenario = Scenario::from_path(path).unwrap();
        match analyze(&scenario) {
            Ok(report) => failures.extend(compare_case(name, &report, &expected)),
            Err(e) => failures.push(format!("{name}: analysis failed: {e}")),
        }
    }
    eprintln!(
        "{} reference cases checked in {}",
        cases.len(),
        dir.display()
    );
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The names of the entries of `dir`.
fn entries(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// The copy in tests/data/syngrasp is ../shared/reference beside the checkout, when
/// that exists: the same files with the same bytes, so that an update there is
/// noticed. Without it there is nothing to compare (a plain clone).
#[test]
fn reference_copy_equals_shared_reference() {
    let root = Path::new(common::ROOT);
    let shared = root.join("../shared/reference");
    if !shared.is_dir() {
        println!(
            "skipped: no {} beside the checkout to compare tests/data/syngrasp with",
            shared.display()
        );
        return;
    }
    let copy = root.join("tests/data/syngrasp");
    let (theirs, ours) = (entries(&shared), entries(&copy));
    assert_eq!(
        theirs,
        ours,
        "tests/data/syngrasp and {} hold different files: make it a copy of that again",
        shared.display()
    );
    let differing: Vec<&String> = theirs
        .iter()
        .filter(|name| {
            std::fs::read(shared.join(name)).unwrap() != std::fs::read(copy.join(name)).unwrap()
        })
        .collect();
    assert!(
        differing.is_empty(),
        "tests/data/syngrasp differs from {} in {differing:?}: make it a copy of that again",
        shared.display()
    );
    println!(
        "tests/data/syngrasp equals {} ({} files)",
        shared.display(),
        ours.len()
    );
}
