//! URDF hands: the URDF three_fingered hand against its DH original (fingertips,
//! G, J, K), chain discovery, arbitrary axes against finite differences, geometry,
//! and the documented errors.

use crate::common;
use graspkit::analysis::{update, GraspWorkspace};
use graspkit::error::{GraspError, UrdfError};
use graspkit::formats::hand_file::load_hand;
use graspkit::formats::urdf::{finger_chains, hand_from_urdf, parse_robot, TipSpec, UrdfOptions};
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::grasp::{GraspModel, ObjectSpec, Stiffness, StiffnessSpec};
use graspkit::model::hand::{GeometryFrame, GeometryRole, GeometryShape, HandModel};
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use std::f64::consts::PI;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/hands");

fn urdf_text() -> String {
    std::fs::read_to_string(format!("{DIR}/three_fingered.urdf")).unwrap()
}

fn dh_hand() -> HandModel {
    load_hand("three_fingered", None).unwrap()
}

fn urdf_hand() -> HandModel {
    load_hand(&format!("{DIR}/three_fingered_urdf.yaml"), None).unwrap()
}

/// Joint configurations inside the limits [0, π/2] (8 joints).
fn configurations() -> Vec<Vec<f64>> {
    vec![
        vec![0.0; 8],
        vec![0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7],
        vec![1.2, 0.1, 1.5, 0.05, 0.3, 0.8, 0.2, 1.4],
        vec![0.8, 1.0, 0.5, 0.5, 0.5, 0.25, 0.75, 1.25],
    ]
}

fn contact(finger: usize, link: usize, alpha: f64, kind: ContactType) -> Contact {
    Contact::on_link(finger, link, alpha, kind)
}

fn contact_sets() -> Vec<Vec<Contact>> {
    use ContactType::*;
    vec![
        // Fingertips.
        vec![
            contact(0, 1, 1.0, HardFinger),
            contact(1, 2, 1.0, HardFinger),
            contact(2, 2, 1.0, HardFinger),
        ],
        // Mid-links, soft and complete contacts.
        vec![
            contact(0, 0, 0.5, SoftFinger),
            contact(1, 1, 0.3, HardFinger),
            contact(2, 2, 0.8, SoftFinger),
            contact(1, 2, 0.6, Complete),
        ],
        // A proximal link near its joint.
        vec![
            contact(0, 1, 0.9, HardFinger),
            contact(1, 0, 0.2, HardFinger),
            contact(2, 1, 1.0, HardFinger),
        ],
    ]
}

fn stiffness() -> StiffnessSpec {
    StiffnessSpec {
        contact: Stiffness::Scalar(1000.0),
        joint: Stiffness::Scalar(2.0),
        synergy: Stiffness::Scalar(1.0),
        wrist: Stiffness::Scalar(1.0),
    }
}

struct Results {
    tips: Vec<Vector3<f64>>,
    g: DMatrix<f64>,
    j: DMatrix<f64>,
    k: DMatrix<f64>,
}

fn analyse(hand: &HandModel, q: &[f64], contacts: &[Contact]) -> Results {
    let model = GraspModel::new(
        hand.clone(),
        Synergies::identity(DVector::from_column_slice(q)),
        contacts.to_vec(),
        ObjectSpec::default(),
        &stiffness(),
    )
    .unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q).unwrap();
    Results {
        tips: ws.grasp.kin.fingertips.iter().map(|p| p.coords).collect(),
        g: ws.grasp.g.clone(),
        j: ws.grasp.j.clone(),
        k: DMatrix::from_column_slice(6, 6, ws.stiffness.k.as_slice()),
    }
}

fn assert_close(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    assert_eq!(a.shape(), b.shape(), "{what}: shapes");
    let scale = a.amax().max(1.0);
    let err = (a - b).amax();
    assert!(
        err <= tol * scale,
        "{what}: max difference {err:e} (scale {scale})\n{a}\n{b}"
    );
}

fn compare(a: &HandModel, b: &HandModel, label: &str) {
    for (qi, q) in configurations().iter().enumerate() {
        for (ci, contacts) in contact_sets().iter().enumerate() {
            let ra = analyse(a, q, contacts);
            let rb = analyse(b, q, contacts);
            let ctx = format!("{label}, q #{qi}, contacts #{ci}");
            assert_eq!(ra.tips.len(), rb.tips.len(), "{ctx}");
            for (f, (ta, tb)) in ra.tips.iter().zip(&rb.tips).enumerate() {
                assert!(
                    (ta - tb).amax() <= 1e-9 * ta.amax().max(1.0),
                    "{ctx}: fingertip {f}: {ta} vs {tb}"
                );
            }
            assert_close(&format!("{ctx}: G"), &ra.g, &rb.g, 1e-9);
            assert_close(&format!("{ctx}: J"), &ra.j, &rb.j, 1e-9);
            assert_close(&format!("{ctx}: K"), &ra.k, &rb.k, 1e-9);
        }
    }
}

#[test]
fn urdf_three_fingered_matches_dh_in_metres() {
    let urdf = urdf_hand();
    assert_eq!(urdf.length_unit, "m");
    let dh = dh_hand().scaled(1e-3, "m");
    assert_eq!(urdf.nq, dh.nq);
    assert_eq!(
        urdf.joint_names().collect::<Vec<_>>(),
        dh.joint_names().collect::<Vec<_>>()
    );
    assert_eq!(urdf.joint_limits(), dh.joint_limits());
    compare(&urdf, &dh, "m");
}

#[test]
fn urdf_three_fingered_matches_dh_in_millimetres() {
    let dir = common::temp_dir("urdf-mm");
    let desc = dir.join("hand.yaml");
    std::fs::write(
        &desc,
        format!("urdf: {DIR}/three_fingered.urdf\nlength_unit: mm\n"),
    )
    .unwrap();
    let urdf = load_hand(desc.to_str().unwrap(), None).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(urdf.length_unit, "mm");
    compare(&urdf, &dh_hand(), "mm");
}

#[test]
fn found_chains_equal_named_chains() {
    let robot = parse_robot(&urdf_text()).unwrap();
    let found = finger_chains(&robot, &UrdfOptions::default()).unwrap();
    let named = finger_chains(
        &robot,
        &UrdfOptions {
            palm: Some("palm".into()),
            tips: ["finger0_tip", "finger1_tip", "finger2_tip"]
                .map(TipSpec::link)
                .to_vec(),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(found, named);
    assert_eq!(found.palm, "palm");
    assert_eq!(
        found.fingers[1],
        (
            "finger1_tip".to_string(),
            [
                "finger1_j0",
                "finger1_j1",
                "finger1_j2",
                "finger1_tip_joint"
            ]
            .map(String::from)
            .to_vec()
        )
    );
    // The models built both ways are the same (finger names aside).
    let a = load_hand(&format!("{DIR}/three_fingered.urdf"), None).unwrap();
    let mut b = urdf_hand();
    b.name = a.name.clone();
    for (fa, fb) in a.fingers.iter().zip(&mut b.fingers) {
        assert_eq!(fa.name, format!("{}_tip", fb.name));
        fb.name = fa.name.clone();
    }
    assert_eq!(a, b);
}

#[test]
fn geometry_is_kept_with_its_frames() {
    let hand = urdf_hand();
    // Palm box (visual + collision) and one cylinder pair per moving link.
    assert_eq!(hand.geometry.len(), 2 + 2 * 8);
    let palm: Vec<_> = hand.geometry.iter().filter(|g| g.link == "palm").collect();
    assert_eq!(palm.len(), 2);
    assert!(palm.iter().all(|g| g.frame == GeometryFrame::Hand));
    assert!(palm.iter().any(|g| g.role == GeometryRole::Collision));
    // A link cylinder spans its link segment at any configuration.
    let q = &configurations()[1];
    let mut kin = HandData::new(&hand);
    forward_kinematics(&hand, &mut kin, q).unwrap();
    for g in hand
        .geometry
        .iter()
        .filter(|g| g.link != "palm" && g.role == GeometryRole::Visual)
    {
        let GeometryFrame::Joint(j) = g.frame else {
            panic!("{} not on a joint frame", g.link)
        };
        let GeometryShape::Cylinder { radius, length } = g.shape else {
            panic!("{} is not a cylinder", g.link)
        };
        assert!((radius - 0.008).abs() < 1e-12);
        let m = kin.world_from_geometry(g);
        let centre = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
        let z = Vector3::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]);
        let (a, b) = kin.link_segments[j];
        assert!(
            (centre - (a.coords + b.coords) / 2.0).norm() < 1e-12,
            "{}",
            g.link
        );
        assert!(((b - a) - z * length).norm() < 1e-12, "{}", g.link);
    }
    // Scaling to mm scales the shapes.
    let mm = hand.scaled(1e3, "mm");
    let GeometryShape::Box { size } = &mm.geometry[0].shape else {
        panic!()
    };
    assert!((size - Vector3::new(100.0, 100.0, 10.0)).norm() < 1e-9);
}

/// One finger: two revolute joints about tilted axes, a fixed joint with a
/// rotation between them, a continuous joint, a fixed tip.
const TILTED: &str = r#"<?xml version="1.0"?>
<robot name="tilted">
  <link name="base"/>
  <link name="palm"><collision><geometry><mesh filename="meshes/palm.stl" scale="0.001 0.001 0.001"/></geometry></collision></link>
  <link name="l1"/><link name="l1b"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <link name="sensor"/>
  <joint name="mount" type="fixed"><parent link="base"/><child link="palm"/>
    <origin xyz="0.1 0 0" rpy="0 0 0.5"/></joint>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
    <origin xyz="0.01 0.02 0.03" rpy="0.3 -0.2 0.1"/>
    <axis xyz="1 2 3"/><limit lower="-1" upper="1.2" effort="1" velocity="1"/></joint>
  <joint name="bend" type="fixed"><parent link="l1"/><child link="l1b"/>
    <origin xyz="0.04 0.0 0.01" rpy="0.0 0.4 0.0"/></joint>
  <joint name="side" type="fixed"><parent link="l1"/><child link="sensor"/>
    <origin xyz="0.01 0.01 0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1b"/><child link="l2"/>
    <origin xyz="0.01 0 0" rpy="0 0 0"/>
    <axis xyz="0 -0.6 0.8"/><limit lower="-0.5" upper="2.0" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.035 0.005 -0.01" rpy="-0.7 0.2 1.1"/>
    <axis xyz="-0.3 0.2 0.9"/></joint>
  <joint name="tipj" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0.02 0.003 0.001" rpy="0 0 0"/></joint>
</robot>"#;

/// Checks J̃ (contact point velocities and link angular velocities) of `hand` at
/// `q` against central differences of the forward kinematics, and returns it.
pub fn jacobian_matches_finite_differences(
    hand: &HandModel,
    q: &[f64],
    contacts: &[Contact],
) -> DMatrix<f64> {
    let model = GraspModel::new(
        hand.clone(),
        Synergies::identity(DVector::from_column_slice(q)),
        contacts.to_vec(),
        ObjectSpec {
            center: Some(nalgebra::Point3::new(0.0, 0.1, 0.0)),
            normals: None,
        },
        &StiffnessSpec::default(),
    )
    .unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q).unwrap();
    let jt = ws.grasp.jtilde.clone();
    let nc = contacts.len();
    let h = 1e-6;
    let mut kin = HandData::new(hand);
    let mut at = |q: &[f64]| {
        forward_kinematics(hand, &mut kin, q).unwrap();
        let points: Vec<Vector3<f64>> = contacts
            .iter()
            .map(|c| kin.link_point(hand, c.finger, c.link, c.alpha).coords)
            .collect();
        let rots: Vec<Matrix3<f64>> = contacts
            .iter()
            .map(|c| {
                kin.world_from_rotated[hand.fingers[c.finger].first_joint + c.link]
                    .fixed_view::<3, 3>(0, 0)
                    .into_owned()
            })
            .collect();
        (points, rots)
    };
    let (_, r0) = at(q);
    for j in 0..hand.nq {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += h;
        qm[j] -= h;
        let (pp, rp) = at(&qp);
        let (pm, rm) = at(&qm);
        for i in 0..nc {
            let v = (pp[i] - pm[i]) / (2.0 * h);
            let w_hat = (rp[i] - rm[i]) / (2.0 * h) * r0[i].transpose();
            let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
            let scale = v.norm().max(1.0);
            for k in 0..3 {
                assert!(
                    (jt[(3 * i + k, j)] - v[k]).abs() < 1e-8 * scale,
                    "{}: contact {i} joint {j} velocity {k}: {} vs {}",
                    hand.name,
                    jt[(3 * i + k, j)],
                    v[k]
                );
                assert!(
                    (jt[(3 * nc + 3 * i + k, j)] - w[k]).abs() < 1e-8,
                    "{}: contact {i} joint {j} angular {k}: {} vs {}",
                    hand.name,
                    jt[(3 * nc + 3 * i + k, j)],
                    w[k]
                );
            }
        }
    }
    jt
}

#[test]
fn prismatic_joints_slide_along_their_axes() {
    // j1 and j2 of the tilted finger made prismatic: J has the axis as the point
    // velocity and no angular velocity in their columns.
    let text = TILTED
        .replace(
            r#"<joint name="j1" type="revolute">"#,
            r#"<joint name="j1" type="prismatic">"#,
        )
        .replace(
            r#"<joint name="j2" type="revolute">"#,
            r#"<joint name="j2" type="prismatic">"#,
        );
    let hand = hand_from_urdf(
        &text,
        &UrdfOptions {
            palm: Some("palm".into()),
            ..Default::default()
        },
    )
    .unwrap();
    use graspkit::model::hand::JointKind;
    let kinds: Vec<_> = hand.fingers[0].joints.iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Prismatic,
            JointKind::Prismatic,
            JointKind::Revolute
        ]
    );
    assert_eq!(hand.joint_limits()[..2], [(-1.0, 1.2), (-0.5, 2.0)]);
    let contacts = vec![
        contact(0, 0, 0.4, ContactType::Complete),
        contact(0, 1, 0.7, ContactType::Complete),
        contact(0, 2, 1.0, ContactType::Complete),
    ];
    let q = [0.04, -0.03, 0.9];
    let jt = jacobian_matches_finite_differences(&hand, &q, &contacts);
    let mut kin = HandData::new(&hand);
    forward_kinematics(&hand, &mut kin, &q).unwrap();
    // j2's world axis is the URDF axis (0, −0.6, 0.8) in the joint frame.
    for i in 1..3 {
        let v = Vector3::new(jt[(3 * i, 1)], jt[(3 * i + 1, 1)], jt[(3 * i + 2, 1)]);
        assert!((v - kin.axis_world[1]).norm() < 1e-15);
        assert!((v.norm() - 1.0).abs() < 1e-12);
        for k in 0..3 {
            assert_eq!(jt[(9 + 3 * i + k, 1)], 0.0);
        }
    }
    // Sliding j1 by 1 cm moves the whole finger by 1 cm along its axis.
    let tip0 = kin.fingertips[0];
    let a = kin.axis_world[0];
    forward_kinematics(&hand, &mut kin, &[0.05, -0.03, 0.9]).unwrap();
    assert!(((kin.fingertips[0] - tip0) - 0.01 * a).norm() < 1e-12);
    // A prismatic joint needs finite limits.
    let unlimited = text.replace(
        r#"<limit lower="-1" upper="1.2" effort="1" velocity="1"/>"#,
        "",
    );
    let e = urdf_err(&unlimited, &UrdfOptions::default());
    assert!(
        matches!(&e, UrdfError::BadJoint { joint, reason } if joint == "j1" && reason.contains("prismatic")),
        "{e}"
    );
}

#[test]
fn dh_prismatic_rows_vary_d() {
    // A two-joint finger: a prismatic row (d varies) then a revolute one, on a
    // proper and on a reflected base. T = Rz(θ) Tz(d + q) Tx(a) Rx(α).
    use graspkit::model::hand::{FingerSpec, HandSpec, JointKind};
    let finger = |name: &str, z: f64| FingerSpec {
        name: name.into(),
        base: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, z, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
        dh: vec![[0.3, 10.0, 0.2, 5.0], [0.0, 20.0, -0.4, 1.0]],
        joints: vec![format!("{name}_slide"), format!("{name}_bend")],
        limits: vec![[0.0, 30.0], [0.0, 1.5]],
        joint_types: Some(vec![JointKind::Prismatic, JointKind::Revolute]),
        link_radius: None,
    };
    let spec = HandSpec {
        name: "slider".into(),
        length_unit: "mm".into(),
        source: None,
        link_radius: None,
        fingers: vec![finger("up", 1.0), finger("mirrored", -1.0)],
    };
    let hand = HandModel::from_spec(&spec).unwrap();
    let q = [7.0, 0.6, 7.0, 0.6];
    let mut kin = HandData::new(&hand);
    forward_kinematics(&hand, &mut kin, &q).unwrap();
    let dh = super::properties::dh;
    for (f, z) in [(0, 1.0), (1, -1.0)] {
        let base = nalgebra::Matrix4::new(
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, z, 0.0, 0.0, 0.0, 0.0, 1.0,
        );
        let t = base * dh(0.3, 10.0, 0.2, 5.0 + q[2 * f]) * dh(0.0, 20.0, -0.4 + q[2 * f + 1], 1.0);
        let tip = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        assert!(
            (kin.fingertips[f].coords - tip).norm() < 1e-12,
            "finger {f}: {} vs {tip}",
            kin.fingertips[f]
        );
    }
    let contacts = vec![
        contact(0, 0, 0.5, ContactType::SoftFinger),
        contact(0, 1, 1.0, ContactType::Complete),
        contact(1, 1, 0.8, ContactType::Complete),
    ];
    jacobian_matches_finite_differences(&hand, &q, &contacts);
    // Limits of prismatic joints are lengths: they scale with the model.
    let m = hand.scaled(0.001, "m");
    assert_eq!(m.joint_limits()[0], (0.0, 0.03));
    assert_eq!(m.joint_limits()[1], (0.0, 1.5));
}

#[test]
fn tilted_axes_jacobian_matches_finite_differences() {
    let hand = hand_from_urdf(
        TILTED,
        &UrdfOptions {
            palm: Some("palm".into()),
            ..Default::default()
        },
    )
    .unwrap();
    // The sensor leaf ends a side branch of the finger: one finger, three joints.
    assert_eq!(hand.fingers.len(), 1);
    assert_eq!(hand.fingers[0].name, "tip");
    assert_eq!(hand.joint_names().collect::<Vec<_>>(), ["j1", "j2", "j3"]);
    assert_eq!(
        hand.joint_limits(),
        vec![(-1.0, 1.2), (-0.5, 2.0), (-PI, PI)]
    );
    let contacts = vec![
        contact(0, 0, 0.4, ContactType::Complete),
        contact(0, 1, 0.7, ContactType::Complete),
        contact(0, 2, 1.0, ContactType::Complete),
    ];
    let q = [0.4, -0.3, 0.9];
    let jt = jacobian_matches_finite_differences(&hand, &q, &contacts);
    let mut kin = HandData::new(&hand);
    // A joint moves nothing before it.
    assert!(jt[(0, 1)].abs() < 1e-15 && jt[(0, 2)].abs() < 1e-15);
    // The world axis is the URDF axis, normalised, through the joint origin.
    forward_kinematics(&hand, &mut kin, &q).unwrap();
    assert!((kin.axis_world[0].norm() - 1.0).abs() < 1e-12);
}

#[test]
fn tilted_hand_segments_and_meshes() {
    let hand = hand_from_urdf(TILTED, &UrdfOptions::default()).unwrap();
    // Palm defaults to the root (`base`): the fixed mount is folded into the base.
    let f = &hand.fingers[0];
    assert!(
        (f.hand_from_base[(0, 3)] - (0.1 + 0.01 * 0.5f64.cos() - 0.02 * 0.5f64.sin())).abs()
            < 1e-12
    );
    // Link 0 ends at the next movable joint's origin: through `bend` and j2's origin.
    let seg = f.joints[0].segment_end.coords;
    let bend = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.4, 0.0);
    let expected = Vector3::new(0.04, 0.0, 0.01) + bend * Vector3::new(0.01, 0.0, 0.0);
    assert!((seg - expected).norm() < 1e-12, "{seg} vs {expected}");
    // The last link ends at the tip link origin, or at a given tip point.
    assert!((f.joints[2].segment_end.coords - Vector3::new(0.02, 0.003, 0.001)).norm() < 1e-15);
    let with_point = hand_from_urdf(
        TILTED,
        &UrdfOptions {
            tips: vec![TipSpec {
                link: "tip".into(),
                name: Some("index".into()),
                point: Some([0.0, 0.0, 0.01]),
            }],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(with_point.fingers[0].name, "index");
    assert!(
        (with_point.fingers[0].joints[2].segment_end.coords - Vector3::new(0.02, 0.003, 0.011))
            .norm()
            < 1e-15
    );
    // The palm mesh is attached to the hand frame: base · mount.
    let mesh = hand
        .geometry
        .iter()
        .find(|g| g.link == "palm")
        .expect("palm mesh");
    assert_eq!(mesh.frame, GeometryFrame::Hand);
    assert!((mesh.frame_from_geometry.translation.vector.x - 0.1).abs() < 1e-15);
    match &mesh.shape {
        GeometryShape::Mesh {
            filename, scale, ..
        } => {
            assert_eq!(filename, "meshes/palm.stl");
            assert_eq!(*scale, Vector3::repeat(0.001));
        }
        other => panic!("{other:?}"),
    }
}

fn urdf_err(text: &str, options: &UrdfOptions) -> UrdfError {
    match hand_from_urdf(text, options) {
        Err(GraspError::Urdf(e)) => e,
        other => panic!("expected a URDF error, got {other:?}"),
    }
}

#[test]
fn malformed_urdf_is_an_error() {
    for text in [
        "",
        "<robot name=\"x\"><link name=\"a\"></robot>",
        "not xml at all",
        "<robot name=\"x\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/></joint></robot>",
    ] {
        let e = urdf_err(text, &UrdfOptions::default());
        assert!(matches!(e, UrdfError::Malformed { .. }), "{text}: {e:?}");
        assert!(e.to_string().starts_with("malformed URDF"), "{e}");
    }
}

#[test]
fn missing_tip_and_palm_are_named() {
    let text = urdf_text();
    let e = urdf_err(
        &text,
        &UrdfOptions {
            tips: vec![TipSpec::link("finger9_tip")],
            ..Default::default()
        },
    );
    assert_eq!(
        e,
        UrdfError::UnknownLink {
            role: "tip".into(),
            link: "finger9_tip".into(),
            robot: "three_fingered".into()
        }
    );
    assert_eq!(
        e.to_string(),
        "tip link `finger9_tip` does not exist in robot `three_fingered`"
    );
    let e = urdf_err(
        &text,
        &UrdfOptions {
            palm: Some("hand_base".into()),
            ..Default::default()
        },
    );
    assert!(
        matches!(e, UrdfError::UnknownLink { ref role, .. } if role == "palm"),
        "{e}"
    );
    // A palm on another finger is not an ancestor of finger0's tip.
    let e = urdf_err(
        &text,
        &UrdfOptions {
            palm: Some("finger1_link0".into()),
            tips: vec![TipSpec::link("finger0_tip")],
            ..Default::default()
        },
    );
    assert_eq!(
        e,
        UrdfError::NotAncestor {
            palm: "finger1_link0".into(),
            tip: "finger0_tip".into()
        }
    );
}

#[test]
fn planar_and_floating_joints_are_refused() {
    for kind in ["planar", "floating"] {
        let text = TILTED.replace(
            r#"<joint name="j2" type="revolute">"#,
            &format!(r#"<joint name="j2" type="{kind}">"#),
        );
        let e = urdf_err(&text, &UrdfOptions::default());
        assert_eq!(
            e,
            UrdfError::UnsupportedJoint {
                joint: "j2".into(),
                kind: kind.into()
            }
        );
        assert!(e
            .to_string()
            .contains("only revolute, continuous, prismatic and fixed joints are supported"));
    }
    // Off the finger chains, any joint type is ignored.
    let text = TILTED.replace(
        r#"<joint name="side" type="fixed">"#,
        r#"<joint name="side" type="prismatic"><axis xyz="1 0 0"/><limit lower="0" upper="0.01" effort="1" velocity="1"/>"#,
    );
    let hand = hand_from_urdf(
        &text,
        &UrdfOptions {
            tips: vec![TipSpec::link("tip")],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(hand.nq, 3);
}

#[test]
fn continuous_joints_are_revolute_with_a_full_turn() {
    let text = TILTED.replace(
        r#"<joint name="j1" type="revolute">"#,
        r#"<joint name="j1" type="continuous">"#,
    );
    let hand = hand_from_urdf(&text, &UrdfOptions::default()).unwrap();
    assert_eq!(hand.joint_limits()[0], (-PI, PI));
    // The planner's open posture and approach geometry stay finite.
    let q_open = graspkit::report::plan::open_configuration(&hand);
    assert_eq!(q_open, vec![0.0, 0.0, 0.0]);
    let (centre, axis) = graspkit::planning::approach_geometry(&hand, &q_open).unwrap();
    assert!(centre.coords.iter().all(|v| v.is_finite()));
    assert!(axis.iter().all(|v| v.is_finite()));
}

#[test]
fn bad_joints_and_trees_are_named() {
    let zero_axis = TILTED.replace(r#"<axis xyz="1 2 3"/>"#, r#"<axis xyz="0 0 0"/>"#);
    let e = urdf_err(&zero_axis, &UrdfOptions::default());
    assert!(
        matches!(e, UrdfError::BadJoint { ref joint, .. } if joint == "j1"),
        "{e}"
    );
    let no_limit = TILTED.replace(
        r#"<limit lower="-1" upper="1.2" effort="1" velocity="1"/>"#,
        "",
    );
    let e = urdf_err(&no_limit, &UrdfOptions::default());
    assert!(
        matches!(e, UrdfError::BadJoint { ref joint, .. } if joint == "j1"),
        "{e}"
    );
    assert!(e.to_string().contains("lower < upper"), "{e}");
    let unknown_child = TILTED.replace(r#"<child link="l2"/>"#, r#"<child link="l9"/>"#);
    let e = urdf_err(&unknown_child, &UrdfOptions::default());
    assert!(
        matches!(e, UrdfError::BadTree { .. }) && e.to_string().contains("l9"),
        "{e}"
    );
    // Two fingers sharing a joint: a palm above a common joint.
    let e = urdf_err(
        TILTED,
        &UrdfOptions {
            tips: vec![TipSpec::link("tip"), TipSpec::link("sensor")],
            ..Default::default()
        },
    );
    assert!(
        matches!(e, UrdfError::BadChains { ref reason } if reason.contains("`j1`")),
        "{e}"
    );
    // A tip reached through fixed joints only.
    let e = urdf_err(
        TILTED,
        &UrdfOptions {
            palm: Some("base".into()),
            tips: vec![TipSpec::link("palm")],
            ..Default::default()
        },
    );
    assert!(matches!(e, UrdfError::BadChains { .. }), "{e}");
}

#[test]
fn description_file_errors_name_the_file() {
    let dir = common::temp_dir("urdf-desc");
    let desc = dir.join("hand.yaml");
    std::fs::write(
        &desc,
        format!("urdf: {DIR}/three_fingered.urdf\ntips: [finger0_tip, nope]\n"),
    )
    .unwrap();
    let e = load_hand(desc.to_str().unwrap(), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("three_fingered.urdf") && e.contains("`nope`"),
        "{e}"
    );
    std::fs::write(
        &desc,
        format!("urdf: {DIR}/three_fingered.urdf\npalms: x\n"),
    )
    .unwrap();
    let e = load_hand(desc.to_str().unwrap(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("palms"), "{e}");
    std::fs::write(&desc, "urdf: missing.urdf\n").unwrap();
    let e = load_hand(desc.to_str().unwrap(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.urdf"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn analyze(scenario: &serde_json::Value, tag: &str) -> serde_json::Value {
    let path = common::write_temp(&format!("urdf-cli-{tag}.json"), scenario.to_string());
    let out = common::graspkit()
        .arg("analyze")
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn json_matrix(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

#[test]
fn cli_analyze_runs_a_scenario_with_the_urdf_hand() {
    let scenario = |hand: &str| {
        serde_json::json!({
            "name": "urdf_tripod",
            "hand": hand,
            "q": [0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7],
            "contacts": [
                {"finger": 0, "link": 1, "alpha": 1.0, "type": "hard_finger"},
                {"finger": 1, "link": 2, "alpha": 1.0, "type": "soft_finger"},
                {"finger": 2, "link": 2, "alpha": 0.7, "type": "hard_finger"}
            ],
            "stiffness": {"contact": 100.0, "joint": 2.0}
        })
    };
    // The committed description (metres) and the bare URDF (chains found).
    let m = analyze(&scenario(&format!("{DIR}/three_fingered_urdf.yaml")), "m");
    let bare = analyze(&scenario(&format!("{DIR}/three_fingered.urdf")), "bare");
    let dh = analyze(&scenario("three_fingered"), "dh");
    for key in ["G", "J", "K", "fingertips"] {
        assert_close(key, &json_matrix(&m[key]), &json_matrix(&bare[key]), 1e-12);
    }
    // Fingertips in metres are the DH millimetres / 1000.
    assert_close(
        "fingertips m vs mm",
        &(json_matrix(&m["fingertips"]) * 1e3),
        &json_matrix(&dh["fingertips"]),
        1e-9,
    );
    // In millimetres, G, J and K equal the DH hand's.
    let dir = common::temp_dir("urdf-cli-mm");
    let desc = dir.join("hand_mm.yaml");
    std::fs::write(
        &desc,
        format!("urdf: {DIR}/three_fingered.urdf\nlength_unit: mm\ntips: [finger0_tip, finger1_tip, finger2_tip]\n"),
    )
    .unwrap();
    let mm = analyze(&scenario(desc.to_str().unwrap()), "mm");
    std::fs::remove_dir_all(&dir).unwrap();
    for key in ["G", "J", "K", "fingertips", "contact_points"] {
        assert_close(key, &json_matrix(&mm[key]), &json_matrix(&dh[key]), 1e-9);
    }
    assert_eq!(mm["internal_forces_dim"], dh["internal_forces_dim"]);
}

#[test]
fn cli_reports_a_missing_tip() {
    let dir = common::temp_dir("urdf-cli-bad");
    let desc = dir.join("bad.yaml");
    std::fs::write(
        &desc,
        format!("urdf: {DIR}/three_fingered.urdf\ntips: [finger0_tip, thumb_tip]\n"),
    )
    .unwrap();
    let scenario = serde_json::json!({
        "name": "bad", "hand": desc.to_str().unwrap(), "q": [0.0, 0.0],
        "contacts": [{"finger": 0, "link": 0, "alpha": 1.0, "type": "hard_finger"}]
    });
    let path = dir.join("s.json");
    std::fs::write(&path, scenario.to_string()).unwrap();
    let out = common::graspkit()
        .arg("analyze")
        .arg(&path)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("tip link `thumb_tip` does not exist"), "{err}");
}

/// A chain of `n` revolute joints below the palm.
fn chain_urdf(n: usize) -> String {
    let mut t = String::from("<robot name=\"chain\"><link name=\"palm\"/>\n");
    for i in 0..n {
        let parent = if i == 0 {
            "palm".to_string()
        } else {
            format!("l{}", i - 1)
        };
        t.push_str(&format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"revolute\"><parent link=\"{parent}\"/>\
             <child link=\"l{i}\"/><origin xyz=\"0.01 0 0\"/><axis xyz=\"0 0 1\"/>\
             <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n"
        ));
    }
    t.push_str("</robot>\n");
    t
}

#[test]
fn deep_urdfs_are_refused_with_a_limit_not_a_stack_overflow() {
    // 20 000 nested elements: refused before the XML parser recurses.
    let deep = format!(
        "<robot name=\"r\">\n<link name=\"palm\">{}{}</link></robot>",
        "<visual>".repeat(20_000),
        "</visual>".repeat(20_000)
    );
    let e = parse_robot(&deep).unwrap_err().to_string();
    assert!(e.contains("nest deeper than 64 levels (line 2)"), "{e}");
    // Quoted `>` and comments do not confuse the depth count; 64 levels pass it.
    let ok = format!(
        "<robot name=\"r\"><!-- <a><b> --><link name=\"p>q\">{}{}</link></robot>",
        "<visual>".repeat(62),
        "</visual>".repeat(62)
    );
    if let Err(e) = parse_robot(&ok) {
        assert!(!e.to_string().contains("nest deeper"), "{e}");
    }
    // A chain of 20 000 links: walked without recursion, refused by the joint limit.
    let start = std::time::Instant::now();
    let e = hand_from_urdf(&chain_urdf(20_000), &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("20000 joints: at most 1000"), "{e}");
    assert!(
        start.elapsed().as_secs_f64() < 20.0,
        "{:?}",
        start.elapsed()
    );
    // At the limit the chain is a hand.
    let h = hand_from_urdf(&chain_urdf(HandModel::MAX_JOINTS), &UrdfOptions::default()).unwrap();
    assert_eq!(h.nq, HandModel::MAX_JOINTS);
}
