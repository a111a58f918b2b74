//! Palm contacts (`Contact::on_palm`): a contact fixed in the hand frame. Its
//! rows of J are zero, its columns of G follow from its point, only the wrist
//! pose moves it; the quasi-static maps, the force optimiser and Ferrari–Canny
//! handle it; the scenario form `{"palm": [x, y, z], "type": …}` reaches it
//! through `graspkit analyze`.

use crate::common;
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::error::GraspError;
use graspkit::forces::{optimize_forces, ForceObjective, ForceSettingsBuilder};
use graspkit::formats::builtin;
use graspkit::formats::scenario::Scenario;
use graspkit::model::contact::{Contact, ContactSite, ContactType};
use graspkit::model::grasp::{
    update_geometry, GraspData, GraspModel, ObjectSpec, Stiffness, StiffnessSpec,
};
use graspkit::quality::epsilon::{ferrari_canny, EpsilonSettings, TorqueScale};
use nalgebra::{DMatrix, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// A point on the paradigmatic hand's palm (hand frame, mm): between the index
/// and middle finger bases (y = 73) and the wrist, on the palm's face (z = 0).
const PALM: [f64; 3] = [-16.0, 45.0, 0.0];

/// The tripod of the reference case (thumb, index, middle fingertips) plus a
/// palm contact, at the Santello mean posture with four synergies.
fn tripod_with_palm(kind: ContactType, kc: Stiffness) -> (GraspModel, Vec<f64>) {
    let (base, q) = common::tripod().build().unwrap();
    let mut contacts = base.contacts.clone();
    contacts.push(Contact::on_palm(Point3::from(PALM), kind));
    let model = GraspModel::new(
        base.hand.clone(),
        base.synergies.clone(),
        contacts,
        ObjectSpec::default(),
        &StiffnessSpec {
            contact: kc,
            ..StiffnessSpec::default()
        },
    )
    .unwrap();
    (model, q.as_slice().to_vec())
}

/// [r]× for r = p − o.
fn cross_matrix(r: &Vector3<f64>) -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 3, &[0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0])
}

#[test]
fn palm_contact_has_zero_jacobian_rows_and_grasp_matrix_columns_from_its_point() {
    for kind in [
        ContactType::HardFinger,
        ContactType::SoftFinger,
        ContactType::Complete,
    ] {
        let (model, q) = tripod_with_palm(kind, Stiffness::Scalar(1.0));
        assert!(model.contacts[3].is_on_palm());
        assert_eq!(model.nl, 9 + kind.rows());
        let mut data = GraspData::new(&model);
        update_geometry(&model, &mut data, &q).unwrap();
        let p = data.contact_points[3];
        assert_eq!(p, Point3::from(PALM), "identity wrist: hand frame = world");
        let o = data.object_center;
        // Force rows 9..12 and the moment rows of contact 3 (after the 9 finger
        // force rows... the moment block starts at 3·nc = 12).
        let rows: Vec<usize> = (9..12)
            .chain((0..kind.moment_rows()).map(|k| model.moment_offsets[3] + k))
            .collect();
        for &r in &rows {
            assert!(
                data.j.row(r).amax() == 0.0,
                "J row {r} of the palm is not zero"
            );
        }
        // The finger contacts keep their J: each has a nonzero row.
        assert!(data.j.rows(0, 9).amax() > 1.0);
        // G's force columns of the palm contact: [I; [p − o]×].
        let g_f = data.g.columns(9, 3).into_owned();
        let mut expect = DMatrix::zeros(6, 3);
        expect
            .view_mut((0, 0), (3, 3))
            .copy_from(&DMatrix::identity(3, 3));
        expect
            .view_mut((3, 0), (3, 3))
            .copy_from(&cross_matrix(&(p - o)));
        assert!((g_f - &expect).amax() < 1e-12, "{}", data.g);
        match kind {
            ContactType::HardFinger => {}
            ContactType::SoftFinger => {
                let n = data.contact_normals[3];
                let col = data.g.column(model.moment_offsets[3]).into_owned();
                assert!(col.rows(0, 3).amax() == 0.0);
                assert!((col.rows(3, 3) - n).amax() < 1e-12);
            }
            ContactType::Complete => {
                let m = data.g.columns(model.moment_offsets[3], 3).into_owned();
                assert!((m.rows(3, 3) - DMatrix::<f64>::identity(3, 3)).amax() < 1e-12);
            }
        }
    }
}

#[test]
fn wrist_motion_moves_the_palm_contact_and_joint_motion_does_not() {
    let (model, q) = tripod_with_palm(ContactType::HardFinger, Stiffness::Scalar(1.0));
    let mut data = GraspData::new(&model);
    let wrist = Isometry3::from_parts(
        Translation3::new(120.0, -40.0, 300.0),
        UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1),
    );
    data.kin.world_from_hand = wrist;
    update_geometry(&model, &mut data, &q).unwrap();
    let p = data.contact_points[3];
    assert!((p - wrist * Point3::from(PALM)).norm() < 1e-12);
    // Moving every joint leaves it where it is; the fingertips move.
    let tips: Vec<Point3<f64>> = data.contact_points[..3].to_vec();
    let q2: Vec<f64> = q.iter().map(|v| v + 0.05).collect();
    update_geometry(&model, &mut data, &q2).unwrap();
    assert_eq!(data.contact_points[3], p);
    assert!(tips
        .iter()
        .zip(&data.contact_points)
        .all(|(a, b)| (a - b).norm() > 1e-3));
    assert!(data.j.rows(9, 3).amax() == 0.0);
    // The finger contacts' J is still ∂p/∂q under the wrist pose (central differences).
    let h = 1e-6;
    for jq in [0, 5, 9] {
        let mut qp = q2.clone();
        qp[jq] += h;
        let mut dp = GraspData::new(&model);
        dp.kin.world_from_hand = wrist;
        update_geometry(&model, &mut dp, &qp).unwrap();
        let mut qm = q2.clone();
        qm[jq] -= h;
        let mut dm = GraspData::new(&model);
        dm.kin.world_from_hand = wrist;
        update_geometry(&model, &mut dm, &qm).unwrap();
        for i in 0..4 {
            let fd = (dp.contact_points[i] - dm.contact_points[i]) / (2.0 * h);
            let j = data.j.view((3 * i, jq), (3, 1)).into_owned();
            assert!((fd - j).amax() < 1e-5, "contact {i} joint {jq}");
        }
    }
}

#[test]
fn quasistatic_maps_with_a_palm_contact_are_finite_and_consistent() {
    // A non-uniform contact stiffness: the palm is softer than the fingertips.
    let mut kc = DMatrix::identity(12, 12) * 2.0;
    for r in 9..12 {
        kc[(r, r)] = 0.5;
    }
    let (model, q) = tripod_with_palm(ContactType::HardFinger, Stiffness::Matrix(kc.clone()));
    let mut ws = GraspWorkspace::new(&model);
    assert_eq!(update(&model, &mut ws, &q).unwrap(), GraspStatus::Ok);
    let qs = &ws.qs;
    for (name, m) in [
        ("P", &qs.p),
        ("V", &qs.v),
        ("Q", &qs.q),
        ("T", &qs.t),
        ("Y", &qs.y),
    ] {
        assert!(m.iter().all(|v| v.is_finite()), "{name} not finite");
    }
    let g = &ws.grasp.g;
    let scale = qs.p.amax();
    // Synergy references produce internal forces only: G P = 0.
    assert!((g * &qs.p).amax() < 1e-9 * scale * g.amax());
    // The palm's force change is only its spring reacting to the object's motion:
    // Δλ_palm = Kc,palm (0 − G_palmᵀ V).
    let palm = -(g.columns(9, 3).transpose() * &qs.v) * 0.5;
    assert!((qs.p.rows(9, 3) - palm).amax() < 1e-9 * scale);
    // Internal forces E = R(P): G E = 0; rigid-body references: P Zrb = 0.
    let e = ws.subspaces.internal_forces().into_owned();
    assert!(e.ncols() > 0);
    assert!((g * &e).amax() < 1e-9 * g.amax());
    let zrb = ws.subspaces.rb_zr().into_owned();
    assert_eq!(
        ws.subspaces.internal_forces_dim() + ws.subspaces.rigid_body_dim(),
        4
    );
    assert!((&qs.p * &zrb).amax() <= 1e-9 * scale);
    // A rigid-body motion keeps the palm point still (its J rows are zero):
    // Gᵀ_palm V Zrb = 0.
    if zrb.ncols() > 0 {
        let u = &qs.v * &zrb;
        assert!((g.columns(9, 3).transpose() * u).amax() < 1e-9 * qs.v.amax());
    }
    // The palm contact makes the grasp stiffer than the fingertips alone.
    let (base, _) = common::tripod().build().unwrap();
    let mut wb = GraspWorkspace::new(&base);
    update(&base, &mut wb, &q).unwrap();
    assert_eq!(wb.subspaces.internal_forces_dim(), 3);
    assert!(ws.subspaces.internal_forces_dim() >= 3);
}

#[test]
fn optimiser_balances_a_load_with_the_palm_contact() {
    let (model, q) = tripod_with_palm(ContactType::HardFinger, Stiffness::Scalar(1.0));
    let mut ws = GraspWorkspace::new(&model);
    assert_eq!(update(&model, &mut ws, &q).unwrap(), GraspStatus::Ok);
    // A load pressing the object toward the palm (the palm's inward normal
    // points from the palm to the centre) and a moment.
    let n = ws.grasp.contact_normals[3];
    let f = n * 5.0;
    let w = [f.x, f.y, f.z, 20.0, -10.0, 0.0];
    for objective in [
        ForceObjective::Margin,
        ForceObjective::MinNormal,
        ForceObjective::MinTorque,
    ] {
        let settings = ForceSettingsBuilder::default()
            .objective(objective)
            .mu(0.8)
            .fmin(0.1)
            .fmax(60.0)
            .build()
            .unwrap();
        let sol = optimize_forces(&model, &ws, &w, settings).unwrap();
        assert!(sol.is_optimal(), "{objective:?}: {:?}", sol.status);
        let gl = &ws.grasp.g * &sol.lambda;
        for k in 0..6 {
            assert!(
                (gl[k] + w[k]).abs() < 1e-7 * 20.0,
                "{objective:?}: G λ ≠ −w"
            );
        }
        assert_eq!(sol.contacts.len(), 4);
        let palm = &sol.contacts[3];
        assert!(palm.normal_force >= 0.1 - 1e-7);
        assert!(palm.tangential_force.norm() <= 0.8 * palm.normal_force + 1e-7);
        // τ = Jᵀ λ does not see the palm force.
        let mut without = sol.lambda.clone();
        without.rows_mut(9, 3).fill(0.0);
        assert!((ws.grasp.jt.clone() * without - &sol.tau).amax() < 1e-9 * sol.tau.amax().max(1.0));
    }
}

#[test]
fn ferrari_canny_counts_the_palm_contact() {
    let (with_palm, q) = tripod_with_palm(ContactType::HardFinger, Stiffness::Scalar(1.0));
    // The same object centre and torque scale for both grasps, so that the
    // grasp wrench spaces compare: the palm's primitive wrenches only add points
    // to the hull, so ε cannot shrink.
    let mut data = GraspData::new(&with_palm);
    update_geometry(&with_palm, &mut data, &q).unwrap();
    let center = data.object_center;
    let object = ObjectSpec {
        center: Some(center),
        normals: None,
    };
    let fingers = GraspModel::new(
        with_palm.hand.clone(),
        with_palm.synergies.clone(),
        with_palm.contacts[..3].to_vec(),
        object.clone(),
        &StiffnessSpec::default(),
    )
    .unwrap();
    let palm = GraspModel::new(
        with_palm.hand.clone(),
        with_palm.synergies.clone(),
        with_palm.contacts.clone(),
        object,
        &StiffnessSpec::default(),
    )
    .unwrap();
    let settings = EpsilonSettings {
        torque_scale: TorqueScale::Length(50.0),
        ..EpsilonSettings::default()
    };
    let eps = |m: &GraspModel| {
        let mut d = GraspData::new(m);
        update_geometry(m, &mut d, &q).unwrap();
        ferrari_canny(m, &d, &settings).unwrap()
    };
    let (a, b) = (eps(&fingers), eps(&palm));
    assert_eq!(a.primitive_wrenches, 3 * settings.edges);
    assert_eq!(b.primitive_wrenches, 4 * settings.edges);
    assert!(
        b.epsilon.is_finite() && b.epsilon >= a.epsilon - 1e-12,
        "{} < {}",
        b.epsilon,
        a.epsilon
    );
    // About this centre the three fingertips alone are not force closure
    // (measured ε = 0); with the palm they are (ε ≈ 0.154 for L = 50 mm, μ = 0.5).
    assert!(!a.force_closure && a.epsilon == 0.0);
    assert!(b.force_closure && b.epsilon > 0.1);
}

#[test]
fn bad_palm_contacts_are_rejected_naming_the_field() {
    let hand = builtin::hand("three_fingered").unwrap();
    let q = nalgebra::DVector::zeros(hand.nq);
    let build = |c: Contact| {
        GraspModel::new(
            hand.clone(),
            graspkit::model::synergy::Synergies::identity(q.clone()),
            vec![
                Contact::on_link(0, 1, 1.0, ContactType::HardFinger),
                Contact::on_link(1, 1, 1.0, ContactType::HardFinger),
                c,
            ],
            ObjectSpec::default(),
            &StiffnessSpec::default(),
        )
    };
    let e = build(Contact::on_palm(
        Point3::new(0.0, f64::NAN, 0.0),
        ContactType::HardFinger,
    ))
    .unwrap_err();
    assert!(
        matches!(e, GraspError::NotFinite { ref input, index: 1, .. } if input == "contacts[2].palm"),
        "{e}"
    );
    let mut c = Contact::on_palm(Point3::new(0.0, 1.0, 0.0), ContactType::HardFinger);
    c.offset = Vector3::new(1.0, 0.0, 0.0);
    let e = build(c).unwrap_err();
    assert!(e.to_string().contains("contacts[2].offset"), "{e}");
    // The finger, link and alpha of a palm contact are not used: out-of-range
    // values do not matter.
    let mut c = Contact::on_palm(Point3::new(0.0, 1.0, 0.0), ContactType::HardFinger);
    c.finger = 99;
    c.link = 99;
    c.alpha = 7.0;
    assert!(build(c).is_ok());
    // Serde form of the core type: the site is tagged, a link contact omits it.
    let json = serde_json::to_value(Contact::on_palm(
        Point3::new(1.0, 2.0, 3.0),
        ContactType::SoftFinger,
    ))
    .unwrap();
    assert_eq!(
        json["site"]["palm"]["point"],
        serde_json::json!([1.0, 2.0, 3.0])
    );
    let link = serde_json::to_value(Contact::on_link(0, 1, 0.5, ContactType::HardFinger)).unwrap();
    assert!(link.get("site").is_none());
    let back: Contact = serde_json::from_value(json).unwrap();
    assert_eq!(
        back.site,
        ContactSite::Palm {
            point: Point3::new(1.0, 2.0, 3.0)
        }
    );
}

fn analyze(scenario: &serde_json::Value) -> (i32, String, String) {
    let path = common::write_temp("palm.json", scenario.to_string());
    let out = common::output(common::graspkit().arg("analyze").arg(&path));
    let _ = std::fs::remove_file(&path);
    out
}

#[test]
fn analyze_reports_a_scenario_with_a_palm_contact() {
    let mut s = common::tripod_json();
    s["contacts"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"palm": PALM, "type": "hard_finger"}));
    s["force"]["lambda"] = serde_json::json!(vec![0.0; 12]);
    let (code, out, err) = analyze(&s);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The library's own result for the same model.
    let (model, q) = tripod_with_palm(ContactType::HardFinger, Stiffness::Scalar(1.0));
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, &q).unwrap();
    let rows = v["J"].as_array().expect("a J matrix in the report");
    assert_eq!(rows.len(), 12);
    for row in &rows[9..12] {
        let row = row.as_array().unwrap();
        assert!(
            row.iter().all(|x| x.as_f64() == Some(0.0)),
            "palm row of J: {row:?}"
        );
    }
    let g = v["G"].as_array().unwrap();
    assert_eq!(g.len(), 6);
    for (r, row) in g.iter().enumerate() {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), 12);
        for (c, x) in row.iter().enumerate() {
            let x = x.as_f64().unwrap();
            assert!((x - ws.grasp.g[(r, c)]).abs() < 1e-9, "G[{r}][{c}]");
        }
    }
}

#[test]
fn scenario_palm_entries_are_checked() {
    let mut s = common::tripod_json();
    s["contacts"][2] = serde_json::json!({"palm": PALM, "finger": 1, "type": "hard_finger"});
    let (code, _, err) = analyze(&s);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a palm contact (`palm`) takes no `finger`, `link` or `alpha`"),
        "{err}"
    );
    s["contacts"][2] = serde_json::json!({"finger": 1, "link": 3, "type": "hard_finger"});
    let (code, _, err) = analyze(&s);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing alpha"), "{err}");
    s["contacts"][2] = serde_json::json!({"palm": [0.0, 1.0], "type": "hard_finger"});
    let (code, _, err) = analyze(&s);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("invalid length 2, expected an array of length 3"),
        "{err}"
    );
    s["contacts"][2] =
        serde_json::json!({"palm": [0.0, 1.0, 0.0], "type": "hard_finger", "offset": [1, 0, 0]});
    let (code, _, err) = analyze(&s);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("offset"), "{err}");
}

#[test]
fn plot_marks_the_palm_contact_at_its_point_and_graspkit_plot_draws_it() {
    use graspkit::plot::figure::{scenario_figure, PALM_CONTACT};
    use graspkit::plot::scene::{Layer, Shape};
    use graspkit::plot::PlotOptions;
    let mut s = common::tripod_json();
    s["contacts"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"palm": PALM, "type": "soft_finger"}));
    s["force"]["lambda"] = serde_json::json!(vec![0.0; 12]);
    let scenario = Scenario::from_json(&s.to_string()).unwrap();
    let f = scenario_figure(&scenario, &PlotOptions::default()).unwrap();
    let palm_markers: Vec<_> = f
        .scene
        .items
        .iter()
        .filter(|it| it.color == PALM_CONTACT && it.layer == Layer::Marker)
        .collect();
    assert_eq!(palm_markers.len(), 1);
    match &palm_markers[0].shape {
        Shape::Dot { p, outline, .. } => {
            assert_eq!(*p, Point3::from(PALM));
            assert!(*outline);
        }
        other => panic!("palm marker is {other:?}"),
    }
    assert!(f
        .scene
        .legend
        .iter()
        .any(|e| e.label == "palm contacts (fixed in the hand frame)"));
    // The soft-finger marker (its patch ring) is drawn too, at the same point.
    assert!(f
        .scene
        .legend
        .iter()
        .any(|e| e.label.starts_with("soft-finger contacts")));
    // Through the binary.
    let path = common::write_temp("palm-plot.json", s.to_string());
    let svg = path.with_extension("svg");
    let out = common::graspkit()
        .arg("plot")
        .arg(&path)
        .arg("--out")
        .arg(&svg)
        .output()
        .unwrap();
    let text = std::fs::read_to_string(&svg).unwrap_or_default();
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(&svg);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("palm contacts (fixed in"),
        "no palm legend in the SVG"
    );
}
