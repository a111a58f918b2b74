//! The JSON report of `graspkit analyze`: the keys of the reference
//! `expected.json` files, plus a few of graspkit's own.

use crate::analysis::manipulability::{
    force_manipulability, homogeneous_solution, kinematic_manipulability,
};
use crate::analysis::quasistatic::quasistatic_solution;
use crate::analysis::subspace::{grasp_analysis, rigid_body_motions};
use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::forces::checks::{check_friction, contact_angles, vcost, VcostParams};
use crate::formats::scenario::Scenario;
use crate::formats::{InputError, InputResult};
use crate::quality::epsilon::{ferrari_canny, EpsilonSettings};
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use serde_json::{json, Map, Value};

fn mat(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| Value::Array(m.row(r).iter().map(|v| json!(v)).collect()))
            .collect(),
    )
}

fn vec(v: &DVector<f64>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

fn points(p: &[Point3<f64>]) -> Value {
    Value::Array(p.iter().map(|p| json!([p.x, p.y, p.z])).collect())
}

fn vectors(p: &[Vector3<f64>]) -> Value {
    Value::Array(p.iter().map(|p| json!([p.x, p.y, p.z])).collect())
}

/// Friction coefficient of the Ferrari–Canny ε when the scenario has no force block.
pub const DEFAULT_EPSILON_MU: f64 = 0.5;

/// Runs the scenario and returns the report.
///
/// # Errors
/// Invalid scenario, or a singular grasp.
pub fn analyze(scenario: &Scenario) -> InputResult<Value> {
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let status = update(&model, &mut ws, q.as_slice())?;
    match status {
        GraspStatus::Ok => {}
        GraspStatus::SingularGrasp => {
            return Err(InputError::SingularGrasp(
                "G·Kc·Gᵀ is singular: the contacts do not constrain every object motion (add contacts, or use soft-finger/complete contacts)".into(),
            ))
        }
        GraspStatus::SingularHand => {
            return Err(InputError::SingularGrasp("the hand compliance is not positive definite".into()))
        }
    }
    ws.ensure_rigid_hand_maps(&model);
    let g = &ws.grasp;
    let qs = &ws.qs;
    let mut out = Map::new();
    out.insert("name".into(), json!(scenario.name));
    out.insert("q".into(), vec(&q));
    out.insert("fingertips".into(), points(&g.kin.fingertips));
    out.insert("contact_points".into(), points(&g.contact_points));
    out.insert("contact_normals".into(), vectors(&g.contact_normals));
    let c = g.object_center;
    out.insert("object_center".into(), json!([c.x, c.y, c.z]));
    out.insert("H".into(), mat(&g.h));
    out.insert("G".into(), mat(&g.g));
    out.insert("J".into(), mat(&g.j));
    out.insert("S".into(), mat(model.synergies.s()));
    out.insert("JS".into(), mat(&g.js));
    for (k, m) in [
        ("V", &qs.v),
        ("P", &qs.p),
        ("Q", &qs.q),
        ("T", &qs.t),
        ("Y", &qs.y),
    ] {
        out.insert(k.into(), mat(m));
    }
    // Formed for every `Ok` update by `ensure_rigid_hand_maps` above.
    for (k, m) in [("Vq", qs.vq()), ("Pq", qs.pq())] {
        if let Some(m) = m {
            out.insert(k.into(), mat(m));
        }
    }
    if let Some(x) = crate::analysis::quasistatic::joint_map(&model, g, qs) {
        out.insert("X".into(), mat(&x));
    }
    if let Some(dz) = &scenario.delta_zr {
        let sol = quasistatic_solution(&model, qs, &DVector::from_vec(dz.clone()));
        out.insert("delta_u".into(), vec(&sol.delta_u));
        out.insert("delta_lambda".into(), vec(&sol.delta_lambda));
        out.insert("delta_tau".into(), vec(&sol.delta_tau));
        out.insert("delta_q".into(), vec(&sol.delta_q));
        out.insert("delta_sigma".into(), vec(&sol.delta_sigma));
        out.insert("delta_z".into(), vec(&sol.delta_z));
        out.insert("delta_qr".into(), vec(&sol.delta_qr));
    }
    let sub = &ws.subspaces;
    out.insert(
        "internal_forces_basis".into(),
        mat(&sub.internal_forces().into_owned()),
    );
    out.insert(
        "internal_forces_dim".into(),
        json!(sub.internal_forces_dim()),
    );
    let rb = rigid_body_motions(qs, &sub.rb_zr().into_owned());
    out.insert("rb_dim".into(), json!(rb.zrb.ncols()));
    if rb.zrb.ncols() > 0 {
        out.insert("rb_Zrb".into(), mat(&rb.zrb));
        out.insert("rb_Urb".into(), mat(&rb.urb));
        out.insert("rb_Qrb".into(), mat(&rb.qrb));
        out.insert("rb_Lrb_norm".into(), json!(rb.lrb.norm()));
        out.insert("rb_Trb_norm".into(), json!(rb.trb.norm()));
    }
    let k = ws.stiffness.k;
    out.insert(
        "K".into(),
        Value::Array(
            (0..6)
                .map(|r| Value::Array((0..6).map(|c| json!(k[(r, c)])).collect()))
                .collect(),
        ),
    );
    let m = ws.metrics();
    out.insert(
        "quality".into(),
        json!({
            "min_singular_value_G": m.min_singular_value_g,
            "isotropy_index": m.isotropy_index,
            "dist_singular_configuration": m.dist_singular_configuration,
            "manipulability_ellipsoid_volume": m.manipulability_ellipsoid_volume,
            "uniformity_of_transformation": m.uniformity_of_transformation,
            "singular_configuration": m.singular_configuration,
        }),
    );
    if let Some(gamma) = homogeneous_solution(&model, g, qs) {
        if let Some(km) = kinematic_manipulability(&gamma, None, None) {
            out.insert(
                "kin_manipulability_eigenvalues".into(),
                json!(km.eigenvalues),
            );
            out.insert(
                "kin_manipulability_u_directions".into(),
                mat(&km.output_directions),
            );
            out.insert(
                "kin_manipulability_zr_directions".into(),
                mat(&km.input_directions),
            );
        }
        if let Some(fm) = force_manipulability(&gamma, None, None) {
            out.insert(
                "force_manipulability_eigenvalues".into(),
                json!(fm.eigenvalues),
            );
        }
    }
    let ga = grasp_analysis(&g.g, &g.j);
    out.insert(
        "grasp_analysis".into(),
        json!({
            "active_internal_forces_dim": ga.active_internal_forces.ncols(),
            "internal_motions_dim": ga.internal_motions.ncols(),
            "structural_forces_dim": ga.structural_forces.ncols(),
        }),
    );
    if let Some(f) = &scenario.force {
        crate::report::optimize::force_settings(f, &model.hand.length_unit)?;
    }
    // Ferrari–Canny ε with the scenario's friction and torsional coefficient, by
    // the rule the node uses (SynGrasp has no such key; the values used are
    // reported beside it because the metric depends on them).
    let unit = model.hand.length_unit.as_str();
    let (mu, torsional_coefficient) = match &scenario.force {
        Some(f) => (f.mu, f.torsional_coefficient_or_default(unit)),
        None => (
            DEFAULT_EPSILON_MU,
            crate::formats::scenario::default_torsional_coefficient(unit),
        ),
    };
    let mut eps_settings = EpsilonSettings::with_friction(mu, torsional_coefficient);
    if let Some(edges) = scenario.ferrari_canny.as_ref().and_then(|f| f.edges) {
        eps_settings.edges = edges;
    }
    eps_settings.validate().map_err(|e| InputError::Invalid {
        field: match e.field.as_str() {
            "edges" => "ferrari_canny.edges".into(),
            "mu" => "force.mu".into(),
            _ => "force.torsional_coefficient".into(),
        },
        message: e.message(),
    })?;
    let eps = ferrari_canny(&model, g, &eps_settings)?;
    out.insert(
        "ferrari_canny".into(),
        json!({
            "epsilon": eps.epsilon,
            "force_closure": eps.force_closure,
            "mu": eps_settings.mu,
            "torsional_coefficient": torsional_coefficient,
            "edges": eps_settings.edges,
            "characteristic_length": eps.characteristic_length,
            "weakest_direction": eps.weakest_direction.as_slice(),
        }),
    );
    if let Some(f) = &scenario.force {
        if let Some(lambda) = &f.lambda {
            let params = VcostParams {
                mu: f.mu,
                fmin: f.fmin,
                fmax: f.fmax,
                k: f.k,
            };
            params.validate().map_err(|e| InputError::Invalid {
                field: format!("force.{}", e.field),
                message: e.message(),
            })?;
            out.insert(
                "force_check".into(),
                json!({
                    "vcost": vcost(lambda, &g.contact_normals, &params),
                    "friction_ok": check_friction(lambda, &g.contact_normals, f.mu, f.k),
                    "contact_angles": contact_angles(lambda, &g.contact_normals),
                }),
            );
        }
    }
    let report = Value::Object(out);
    super::ensure_finite(
        &report,
        &super::FiniteCheck {
            nullable: &[],
            inputs: &[
                ("delta_u", "delta_zr"),
                ("delta_lambda", "delta_zr"),
                ("delta_tau", "delta_zr"),
                ("delta_q", "delta_zr"),
                ("delta_sigma", "delta_zr"),
                ("delta_z", "delta_zr"),
                ("delta_qr", "delta_zr"),
                ("force_check", "force.lambda"),
            ],
        },
    )?;
    Ok(report)
}
