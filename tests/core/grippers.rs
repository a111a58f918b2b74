//! Grippers from published kinematics (config/hands/): a Franka-style parallel jaw
//! (prismatic, mimic), a Robotiq 2F-85-style four-bar (revolute, mimic) and an
//! Allegro-style 16-joint hand. Their Jacobians against finite differences, the
//! mimic coupling, the parallel jaw's G, controllable internal forces and ε against
//! values worked out by hand, and planning and analysis on a box and a cylinder.

use super::urdf::jacobian_matches_finite_differences;
use graspkit::formats::hand_file::load_hand;
use graspkit::formats::scenario::Scenario;
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::hand::{HandModel, JointKind, Mimic};
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::planning::{Metric, PlannerSettings};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde_json::{json, Value};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/hands");

fn hand(name: &str) -> HandModel {
    load_hand(&format!("{DIR}/{name}.yaml"), None).unwrap()
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows.first().map_or(0, Vec::len), |r, c| {
        rows[r][c]
    })
}

/// Height of the parallel jaw's finger-face centres above the hand frame:
/// the finger joints' 0.0584 m plus the tips' 0.04525 m.
const JAW_Z: f64 = 0.0584 + 0.04525;

#[test]
fn parallel_jaw_is_two_prismatic_fingers_one_mimicking_the_other() {
    let h = hand("parallel_jaw");
    assert_eq!(h.nq, 2);
    assert_eq!(
        h.joint_names().collect::<Vec<_>>(),
        ["finger_joint1", "finger_joint2"]
    );
    assert!((0..2).all(|j| h.joint(j).kind == JointKind::Prismatic));
    assert_eq!(h.joint_limits(), vec![(0.0, 0.04), (0.0, 0.04)]);
    assert_eq!(
        h.mimics,
        [Mimic {
            joint: 1,
            leader: 0,
            multiplier: 1.0,
            offset: 0.0
        }]
    );
    assert_eq!(h.actuated_joints(), [0]);
    let (c, offset) = h.coupling();
    assert_eq!(c, DMatrix::from_column_slice(2, 1, &[1.0, 1.0]));
    assert_eq!(offset, DVector::zeros(2));
    // Finger faces at ±q on y (the right finger is turned by π about z).
    let mut kin = HandData::new(&h);
    forward_kinematics(&h, &mut kin, &[0.03, 0.03]).unwrap();
    assert!((kin.fingertips[0].coords - Vector3::new(0.0, 0.03, JAW_Z)).norm() < 1e-15);
    assert!((kin.fingertips[1].coords - Vector3::new(0.0, -0.03, JAW_Z)).norm() < 1e-15);
    let contacts = vec![
        Contact::on_link(0, 0, 1.0, ContactType::SoftFinger),
        Contact::on_link(1, 0, 0.5, ContactType::Complete),
    ];
    jacobian_matches_finite_differences(&h, &[0.03, 0.01], &contacts);
    // The planner closes both jaws toward each other, from the open limit.
    assert_eq!(graspkit::planning::closing_directions(&h), [-1.0, -1.0]);
    assert_eq!(graspkit::planning::open_configuration(&h), [0.04, 0.04]);
}

/// The parallel jaw holding a box 2a wide between its finger faces, soft-finger
/// contacts at the face centres, object centre between them.
fn jaw_scenario(a: f64, kind: &str, mu: f64, e: f64) -> Value {
    json!({
        "name": "parallel_jaw_box",
        "hand": format!("{DIR}/parallel_jaw.yaml"),
        "q": [a],
        "contacts": [
            {"finger": 0, "link": 0, "alpha": 1.0, "type": kind},
            {"finger": 1, "link": 0, "alpha": 1.0, "type": kind}
        ],
        "object": {"center": [0.0, 0.0, JAW_Z], "normals": [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]},
        "force": {"mu": mu, "fmin": 1.0, "fmax": 30.0, "torsional_coefficient": e}
    })
}

#[test]
fn parallel_jaw_grasp_matches_hand_worked_values() {
    let (a, mu, e) = (0.025, 0.5, 0.002);
    let scenario = Scenario::from_json(&jaw_scenario(a, "soft_finger", mu, e).to_string()).unwrap();
    let r = graspkit::report::analyze::analyze(&scenario).unwrap();
    // q names only the actuated joint: the mimic joint follows.
    assert_eq!(r["q"], json!([a, a]));
    // G (6 × 8, λ = [f₁, f₂, m₁, m₂]): forces sum, moments r × f about the centre
    // plus the torsional moments along the normals n₁ = −ŷ, n₂ = ŷ. With
    // r₁ = aŷ, [r₁]× f = (a f_z, 0, −a f_x).
    #[rustfmt::skip]
    let g_hand = DMatrix::from_row_slice(6, 8, &[
        1.0, 0.0, 0.0,  1.0, 0.0, 0.0,  0.0, 0.0,
        0.0, 1.0, 0.0,  0.0, 1.0, 0.0,  0.0, 0.0,
        0.0, 0.0, 1.0,  0.0, 0.0, 1.0,  0.0, 0.0,
        0.0, 0.0, a,    0.0, 0.0, -a,   0.0, 0.0,
        0.0, 0.0, 0.0,  0.0, 0.0, 0.0,  -1.0, 1.0,
        -a, 0.0, 0.0,   a, 0.0, 0.0,    0.0, 0.0,
    ]);
    let g = matrix(&r["G"]);
    assert!((&g - &g_hand).amax() < 1e-15, "G = {g}");
    // N(G) is the squeeze along y and equal torsional moments (a twist); J moves
    // the faces along ±y only, so the one synergy (both jaws) controls the
    // squeeze alone: R(P) = span{(−ŷ, ŷ, 0, 0)}.
    assert_eq!(r["internal_forces_dim"], json!(1));
    let e_basis = matrix(&r["internal_forces_basis"]);
    let squeeze =
        DVector::from_column_slice(&[0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]) / 2f64.sqrt();
    let p_ours = &e_basis * e_basis.transpose();
    assert!((p_ours - &squeeze * squeeze.transpose()).amax() < 1e-9);
    // ε in closed form. In coordinates (f, τ/L), L = a, contact 1's 8 edges form
    // a regular octagon of circumradius √2 μ in one plane at f_y = −1, contact 2's
    // in an orthogonal plane at f_y = +1, and the torsional edges sit at
    // (f_y, τ_y) = (∓1, ±μe/a). The support function gives
    // 1/ε² = max(2/K² + 1/β², 4/K² + 1), K = √2 μ cos(π/8), β = μ e / a.
    let k = 2f64.sqrt() * mu * (std::f64::consts::PI / 8.0).cos();
    let beta = mu * e / a;
    let eps_hand = 1.0
        / (2.0 / (k * k) + 1.0 / (beta * beta))
            .max(4.0 / (k * k) + 1.0)
            .sqrt();
    let eps = r["ferrari_canny"]["epsilon"].as_f64().unwrap();
    assert!(
        (eps - eps_hand).abs() <= 1e-9 * eps_hand,
        "ε = {eps}, by hand {eps_hand}"
    );
    assert_eq!(
        r["ferrari_canny"]["characteristic_length"].as_f64(),
        Some(a)
    );
    // Hard fingers cannot resist a moment about the line through the contacts:
    // G has rank 5 and the analysis says so.
    let scenario = Scenario::from_json(&jaw_scenario(a, "hard_finger", mu, e).to_string()).unwrap();
    let err = graspkit::report::analyze::analyze(&scenario)
        .unwrap_err()
        .to_string();
    assert!(err.contains("singular"), "{err}");
    // A q that breaks the coupling is refused, naming the joint.
    let mut bad = jaw_scenario(a, "soft_finger", mu, e);
    bad["q"] = json!([a, a + 0.001]);
    let err = Scenario::from_json(&bad.to_string())
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("q[1]") && err.contains("finger_joint1"),
        "{err}"
    );
}

#[test]
fn robotiq_four_bar_keeps_its_pads_parallel() {
    let h = hand("robotiq_2f85_style");
    assert_eq!(h.nq, 4);
    assert_eq!(h.actuated_joints(), [0]);
    let (c, _) = h.coupling();
    assert_eq!(c, DMatrix::from_column_slice(4, 1, &[1.0, -1.0, -1.0, 1.0]));
    let mut kin = HandData::new(&h);
    let tip_rotation = |kin: &HandData, f: usize| -> Matrix3<f64> {
        kin.world_from_rotated[h.fingers[f].first_joint + 1]
            .fixed_view::<3, 3>(0, 0)
            .into_owned()
    };
    let mut first = None;
    let mut widths = Vec::new();
    for t in [0.0, 0.2, 0.4, 0.8] {
        let q: Vec<f64> = (&c * t).iter().copied().collect();
        forward_kinematics(&h, &mut kin, &q).unwrap();
        let r = (tip_rotation(&kin, 0), tip_rotation(&kin, 1));
        let r0 = *first.get_or_insert(r);
        assert!(
            (r.0 - r0.0).amax() < 1e-12 && (r.1 - r0.1).amax() < 1e-12,
            "pads turn at {t}"
        );
        widths.push(kin.fingertips[0].x - kin.fingertips[1].x);
        // Mirror symmetry about the x = 0 plane.
        let (l, rt) = (kin.fingertips[0], kin.fingertips[1]);
        assert!(
            (l.x + rt.x).abs() < 1e-4 && (l.z - rt.z).abs() < 1e-12,
            "{l} {rt}"
        );
    }
    assert!(
        widths.windows(2).all(|w| w[1] < w[0]),
        "closing narrows the gap: {widths:?}"
    );
    let contacts = vec![
        Contact::on_link(0, 1, 1.0, ContactType::SoftFinger),
        Contact::on_link(1, 1, 1.0, ContactType::SoftFinger),
        Contact::on_link(0, 0, 0.5, ContactType::HardFinger),
    ];
    let q: Vec<f64> = (&c * 0.45).iter().copied().collect();
    jacobian_matches_finite_differences(&h, &q, &contacts);
}

#[test]
fn allegro_style_hand_has_sixteen_joints_and_a_true_jacobian() {
    let h = hand("allegro_style");
    assert_eq!(h.nq, 16);
    assert_eq!(h.fingers.len(), 4);
    assert!(h.mimics.is_empty());
    let q: Vec<f64> = h
        .joint_limits()
        .iter()
        .enumerate()
        .map(|(j, &(lo, hi))| lo + (hi - lo) * (0.3 + 0.4 * ((j * 7) % 5) as f64 / 5.0))
        .collect();
    let contacts: Vec<Contact> = (0..4)
        .flat_map(|f| {
            [
                Contact::on_link(f, 3, 1.0, ContactType::SoftFinger),
                Contact::on_link(f, 1, 0.6, ContactType::Complete),
            ]
        })
        .collect();
    jacobian_matches_finite_differences(&h, &q, &contacts);
}

/// Plans `samples` grasps of `object` with `hand` and analyses the best one as a
/// scenario: the analysis of the planned contacts gives the metrics the planner
/// ranked by.
fn plan_and_analyze(name: &str, object: &str, samples: usize, contact: ContactType) -> usize {
    let settings = PlannerSettings {
        samples,
        metric: Metric::Isotropy,
        contact,
        ..Default::default()
    };
    let run =
        graspkit::report::plan::run_plan(&format!("{DIR}/{name}.yaml"), object, &settings, &|| {})
            .unwrap();
    let kept = run.plan.ranked.len();
    let Some(best) = run.plan.best() else {
        return 0;
    };
    let closed = &best.hand;
    // The contacts in the hand frame (the scenario's frame).
    let inv = closed.pose.inverse();
    let contacts: Vec<Value> = closed
        .contacts
        .iter()
        .map(|c| json!({"finger": c.finger, "link": c.link, "alpha": c.alpha, "type": contact}))
        .collect();
    let normals: Vec<Value> = closed
        .contacts
        .iter()
        .map(|c| {
            let n = inv.rotation * (-c.object_normal);
            json!([n.x, n.y, n.z])
        })
        .collect();
    let center = inv * run.object.center();
    let scenario = json!({
        "name": format!("{name}_planned"),
        "hand": format!("{DIR}/{name}.yaml"),
        "q": closed.q.as_slice(),
        "contacts": contacts,
        "object": {"center": [center.x, center.y, center.z], "normals": normals},
    });
    let r =
        graspkit::report::analyze::analyze(&Scenario::from_json(&scenario.to_string()).unwrap())
            .unwrap();
    let planned = best.quality.unwrap();
    for (key, value) in [
        ("isotropy_index", planned.isotropy_index),
        (
            "dist_singular_configuration",
            planned.dist_singular_configuration,
        ),
    ] {
        let ours = r["quality"][key].as_f64().unwrap();
        assert!(
            (ours - value).abs() <= 1e-8 * value.abs().max(1e-12),
            "{name} on {object}: analyze {key} {ours} vs planner {value}"
        );
    }
    kept
}

#[test]
fn grippers_plan_and_analyze_a_box_and_a_cylinder() {
    for (name, contact) in [
        ("parallel_jaw", ContactType::SoftFinger),
        ("robotiq_2f85_style", ContactType::SoftFinger),
        ("allegro_style", ContactType::HardFinger),
    ] {
        for object in ["box:0.04,0.04,0.04", "cylinder:0.02,0.08"] {
            let kept = plan_and_analyze(name, object, 40, contact);
            assert!(kept > 0, "{name} on {object}: no grasp kept");
        }
    }
}
