//! URDF collision geometry in planning: a hand written here with collision
//! boxes, a cylinder, an STL and an OBJ mesh (and a link without geometry),
//! loaded from files; the planner's distances to objects, the palm's
//! penetration and a finger–finger crossing against values worked out by hand,
//! in metres and in millimetres; bad mesh files as errors naming the link; and
//! the planner on the committed three-fingered URDF hand, whose links are
//! collision cylinders, checked against an evaluation of those cylinders that
//! does not use the planner's queries.

use graspkit::formats::hand_file::load_hand;
use graspkit::model::hand::{GeometryRole, GeometryShape, HandModel};
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::model::object::GraspObject;
use graspkit::planning::solids::{finger_crossings, link_body, palm_gap, HandSolids};
use graspkit::planning::{plan, PlannerSettings};
use graspkit::report::plan::open_configuration;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

/// The hand: a palm box 100 × 100 × 10 mm under z = 0 and four one-joint
/// fingers (axis y) standing along z at q = 0:
/// - `a` at (10, 0, 0) mm: a box 20 × 10 × 10 mm centred 10 mm up its link, and
///   a tip link (fixed, 20 mm up) with a cylinder of radius 5 mm, 20 mm long,
///   centred on the tip: both move with joint `ja`;
/// - `b` at (−10, 0, 0) mm: `cube.stl`, a 10-unit cube in millimetres (scale
///   0.001), its corner at (−5, −5, 2) mm in the link frame;
/// - `c` at (0, 30, 0) mm: `cube.obj`, a 10 mm cube in metres, corner at
///   (−5, −5, 5) mm;
/// - `d` at (0, −30, 0) mm: no collision geometry (a capsule of 8 mm).
const HAND: &str = r#"<?xml version="1.0"?>
<robot name="solid">
  <link name="palm">
    <collision><origin xyz="0 0 -0.005"/><geometry><box size="0.1 0.1 0.01"/></geometry></collision>
  </link>
  <link name="a1"><collision><origin xyz="0 0 0.01"/><geometry><box size="0.02 0.01 0.01"/></geometry></collision></link>
  <link name="a_tip"><collision><geometry><cylinder radius="0.005" length="0.02"/></geometry></collision></link>
  <link name="b1"><collision><origin xyz="-0.005 -0.005 0.002"/><geometry><mesh filename="B_MESH" scale="0.001 0.001 0.001"/></geometry></collision></link>
  <link name="b_tip"/>
  <link name="c1"><collision><origin xyz="-0.005 -0.005 0.005"/><geometry><mesh filename="meshes/cube.obj"/></geometry></collision></link>
  <link name="c_tip"/>
  <link name="d1"/>
  <link name="d_tip"/>
  <joint name="ja" type="revolute"><parent link="palm"/><child link="a1"/>
    <origin xyz="0.01 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="a_end" type="fixed"><parent link="a1"/><child link="a_tip"/><origin xyz="0 0 0.02"/></joint>
  <joint name="jb" type="revolute"><parent link="palm"/><child link="b1"/>
    <origin xyz="-0.01 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="b_end" type="fixed"><parent link="b1"/><child link="b_tip"/><origin xyz="0 0 0.02"/></joint>
  <joint name="jc" type="revolute"><parent link="palm"/><child link="c1"/>
    <origin xyz="0 0.03 0"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="c_end" type="fixed"><parent link="c1"/><child link="c_tip"/><origin xyz="0 0 0.02"/></joint>
  <joint name="jd" type="revolute"><parent link="palm"/><child link="d1"/>
    <origin xyz="0 -0.03 0"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="d_end" type="fixed"><parent link="d1"/><child link="d_tip"/><origin xyz="0 0 0.02"/></joint>
</robot>
"#;

/// The 12 triangles of the cube [0, s]³, outward.
fn cube_triangles(s: f64) -> Vec<[[f64; 3]; 3]> {
    let v = |i: usize| {
        [
            s * (i & 1) as f64,
            s * ((i >> 1) & 1) as f64,
            s * ((i >> 2) & 1) as f64,
        ]
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect()
}

fn ascii_stl(triangles: &[[[f64; 3]; 3]]) -> String {
    let mut s = String::from("solid cube\n");
    for t in triangles {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for p in t {
            s += &format!("      vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid cube\n"
}

fn obj(triangles: &[[[f64; 3]; 3]]) -> String {
    let mut s = String::new();
    for t in triangles {
        for p in t {
            s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
    }
    for k in 0..triangles.len() {
        s += &format!("f {} {} {}\n", 3 * k + 1, 3 * k + 2, 3 * k + 3);
    }
    s
}

/// A fresh directory with the hand (its `b1` mesh named `b_mesh`), `cube.stl`
/// (millimetres) and `meshes/cube.obj` (metres).
fn hand_dir(tag: &str, b_mesh: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("graspkit-link-solids-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("cube.stl"), ascii_stl(&cube_triangles(10.0))).unwrap();
    std::fs::write(dir.join("meshes/cube.obj"), obj(&cube_triangles(0.01))).unwrap();
    std::fs::write(dir.join("hand.urdf"), HAND.replace("B_MESH", b_mesh)).unwrap();
    std::fs::write(
        dir.join("hand_mm.yaml"),
        "urdf: hand.urdf\nname: solid_mm\nlength_unit: mm\n",
    )
    .unwrap();
    dir
}

fn load(path: &Path) -> HandModel {
    load_hand(path.to_str().unwrap(), None).unwrap()
}

fn sphere(radius: f64, at: [f64; 3]) -> GraspObject {
    let mut o = GraspObject::parse(&format!("sphere:{radius}")).unwrap();
    o.pose = Isometry3::translation(at[0], at[1], at[2]);
    o
}

fn finger(hand: &HandModel, name: &str) -> usize {
    hand.finger_by_name(name).unwrap()
}

/// The signed gap of a finger's only link to an object, from the planner's solids.
fn gap(hand: &HandModel, kin: &HandData, f: usize, object: &GraspObject) -> f64 {
    let solids = HandSolids::links_only(hand);
    link_body(hand, &solids, kin, f, 0)
        .unwrap()
        .contact(object, 1e3)
        .unwrap()
        .dist
}

#[test]
fn collision_shapes_and_meshes_give_the_hand_worked_distances() {
    let dir = hand_dir("distances", "cube.stl");
    for (file, unit) in [("hand.urdf", 1.0), ("hand_mm.yaml", 1e3)] {
        let hand = load(&dir.join(file));
        // Both meshes are loaded, scaled to the model's unit: the STL's 10 units
        // are 10 mm.
        let hulls: Vec<f64> = hand
            .geometry
            .iter()
            .filter(|g| g.role == GeometryRole::Collision)
            .filter_map(|g| match &g.shape {
                GeometryShape::Mesh { hull, .. } => Some(
                    hull.as_ref()
                        .expect("the mesh is loaded")
                        .iter()
                        .map(|p| p.coords.amax())
                        .fold(0.0, f64::max),
                ),
                _ => None,
            })
            .collect();
        assert_eq!(hulls.len(), 2, "{file}");
        for h in hulls {
            // Mesh files hold f32 coordinates.
            assert!((h - 0.01 * unit).abs() < 1e-8 * unit, "{file}: {h}");
        }
        let mut kin = HandData::new(&hand);
        forward_kinematics(&hand, &mut kin, &[0.0; 4]).unwrap();
        let s = |r: f64, at: [f64; 3]| sphere(r * unit, at.map(|v| v * unit));
        let (a, b, c, d) = (
            finger(&hand, "a_tip"),
            finger(&hand, "b_tip"),
            finger(&hand, "c_tip"),
            finger(&hand, "d_tip"),
        );
        // Sphere of 10 mm over a's tip cylinder (top at z = 30 mm); the capsule of
        // a's segment (up to z = 20 mm, radius 8 mm) would give 7 mm.
        let cases = [
            (a, s(0.01, [0.01, 0.0, 0.045]), 0.005),
            // 5 mm into the cylinder's cap: the shallowest way out is up.
            (a, s(0.01, [0.01, 0.0, 0.035]), -0.005),
            // Over the STL cube (top at z = 12 mm); the capsule would overlap by 8 mm.
            (b, s(0.01, [-0.01, 0.0, 0.027]), 0.005),
            // Beside the OBJ cube (face y = 35 mm).
            (c, s(0.01, [0.0, 0.05, 0.01]), 0.005),
            // d has no geometry: its capsule (segment to z = 20 mm, radius 8 mm).
            (d, s(0.01, [0.0, -0.03, 0.04]), 0.002),
        ];
        for (k, (f, object, want)) in cases.iter().enumerate() {
            let got = gap(&hand, &kin, *f, object);
            assert!(
                (got - want * unit).abs() < 1e-8 * unit,
                "{file} case {k}: gap {got}, want {}",
                want * unit
            );
        }
        // The palm: a 20 mm cube whose bottom is 3 mm below the palm's top face.
        let mut cube = GraspObject::parse(&format!("box:{0},{0},{0}", 0.02 * unit)).unwrap();
        cube.pose = Isometry3::translation(0.0, 0.0, 0.007 * unit);
        let solids = HandSolids::new(&hand, &Vector3::z_axis(), 0.0);
        assert_eq!(solids.palm.len(), 1);
        let g = palm_gap(&solids.palm, &Isometry3::identity(), &cube).unwrap();
        assert!((g + 0.003 * unit).abs() < 1e-9 * unit, "{file}: palm {g}");
        // Raised 5 mm above the palm: 2 mm clear.
        cube.pose = Isometry3::translation(0.0, 0.0, 0.012 * unit);
        let g = palm_gap(&solids.palm, &Isometry3::identity(), &cube).unwrap();
        assert!((g - 0.002 * unit).abs() < 1e-9 * unit, "{file}: palm {g}");
        // Finger a turned by −π/2 about y lies along −x: its tip cylinder (axis
        // y = z = 0, radius 5 mm, x in [−20, 0] mm) passes 3 mm deep under b's
        // STL cube (bottom at z = 2 mm). At q = 0 nothing crosses.
        assert!(finger_crossings(&hand, &solids, &kin, 5e-5 * unit).is_empty());
        let mut q = [0.0; 4];
        q[hand.fingers[a].first_joint] = -std::f64::consts::FRAC_PI_2;
        forward_kinematics(&hand, &mut kin, &q).unwrap();
        let crossings = finger_crossings(&hand, &solids, &kin, 5e-5 * unit);
        assert_eq!(crossings.len(), 1, "{file}: {crossings:?}");
        let ((fa, _), (fb, _), depth) = crossings[0];
        assert_eq!([fa, fb], [a.min(b), a.max(b)]);
        assert!(
            (depth - 0.003 * unit).abs() < 1e-6 * unit,
            "{file}: depth {depth}"
        );
        // The hand moved and turned a quarter turn about x: the same gap to the
        // sphere moved with it (the shapes follow the hand's world pose).
        let turn = Isometry3::from_parts(
            Translation3::new(0.1 * unit, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        kin.world_from_hand = turn;
        forward_kinematics(&hand, &mut kin, &[0.0; 4]).unwrap();
        let over_a = turn * Point3::new(0.01 * unit, 0.0, 0.045 * unit);
        let got = gap(&hand, &kin, a, &sphere(0.01 * unit, over_a.coords.into()));
        assert!(
            (got - 0.005 * unit).abs() < 1e-9 * unit,
            "{file}: posed {got}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_collision_meshes_are_errors_naming_the_link() {
    let err = |tag: &str, b_mesh: &str, setup: &dyn Fn(&Path)| -> String {
        let dir = hand_dir(tag, b_mesh);
        setup(&dir);
        let e = load_hand(dir.join("hand.urdf").to_str().unwrap(), None)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        let _ = std::fs::remove_dir_all(&dir);
        e
    };
    let none = |_: &Path| {};
    let e = err("missing", "gone.stl", &none);
    assert!(e.contains("link `b1`") && e.contains("gone.stl"), "{e}");
    let e = err("garbage", "bad.stl", &|d: &Path| {
        std::fs::write(d.join("bad.stl"), "solid x\n facet oops\n").unwrap()
    });
    assert!(e.contains("link `b1`") && e.contains("STL"), "{e}");
    let e = err("flat", "flat.obj", &|d: &Path| {
        std::fs::write(
            d.join("flat.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
        )
        .unwrap()
    });
    assert!(e.contains("link `b1`") && e.contains("flat"), "{e}");
    let dir = hand_dir("scale", "cube.stl");
    std::fs::write(
        dir.join("hand.urdf"),
        HAND.replace("B_MESH", "cube.stl")
            .replace("scale=\"0.001 0.001 0.001\"", "scale=\"0.001 0 0.001\""),
    )
    .unwrap();
    let e = load_hand(dir.join("hand.urdf").to_str().unwrap(), None)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("link `b1`") && e.contains("scale"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
    // Formats that are not loaded and files that cannot be located fall back to
    // the link's capsule (with a warning on stderr).
    for (tag, mesh) in [
        ("dae", "cube.dae"),
        ("package", "package://graspkit_no_such_package/cube.stl"),
    ] {
        let dir = hand_dir(tag, mesh);
        let hand = load(&dir.join("hand.urdf"));
        let b = finger(&hand, "b_tip");
        let solids = HandSolids::links_only(&hand);
        assert!(!solids.has_shapes(hand.fingers[b].first_joint), "{tag}");
        assert!(solids.has_shapes(hand.fingers[finger(&hand, "c_tip")].first_joint));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Whether world point `p` is inside the URDF cylinder (radius `r`, length
/// `len` along its z) at pose `at`, by more than `margin`.
pub(crate) fn inside_cylinder(
    at: &Isometry3<f64>,
    r: f64,
    len: f64,
    p: &Point3<f64>,
    margin: f64,
) -> bool {
    let l = at.inverse_transform_point(p);
    (l.x * l.x + l.y * l.y).sqrt() < r - margin && l.z.abs() < len / 2.0 - margin
}

/// Points on the surface of a URDF cylinder at pose `at` (world).
pub(crate) fn cylinder_surface(at: &Isometry3<f64>, r: f64, len: f64) -> Vec<Point3<f64>> {
    let mut out = Vec::new();
    for i in 0..=40 {
        let z = -len / 2.0 + len * i as f64 / 40.0;
        for k in 0..72 {
            let t = std::f64::consts::TAU * k as f64 / 72.0;
            out.push(at * Point3::new(r * t.cos(), r * t.sin(), z));
        }
    }
    for ring in 1..8 {
        let rr = r * ring as f64 / 8.0;
        for k in 0..72 {
            let t = std::f64::consts::TAU * k as f64 / 72.0;
            for z in [-len / 2.0, len / 2.0] {
                out.push(at * Point3::new(rr * t.cos(), rr * t.sin(), z));
            }
        }
    }
    out
}

/// The collision cylinders of a hand's links: `(joint, pose in the joint's
/// frame, radius, length)`.
pub(crate) fn link_cylinders(hand: &HandModel) -> Vec<(usize, Isometry3<f64>, f64, f64)> {
    hand.geometry
        .iter()
        .filter(|g| g.role == GeometryRole::Collision)
        .filter_map(|g| match (&g.shape, g.frame) {
            (
                GeometryShape::Cylinder { radius, length },
                graspkit::model::hand::GeometryFrame::Joint(j),
            ) => Some((j, g.frame_from_geometry, *radius, *length)),
            _ => None,
        })
        .collect()
}

/// The cylinders posed by `kin`: `(finger, world pose, radius, length)`.
pub(crate) fn posed_cylinders(
    hand: &HandModel,
    cylinders: &[(usize, Isometry3<f64>, f64, f64)],
    kin: &HandData,
) -> Vec<(usize, Isometry3<f64>, f64, f64)> {
    cylinders
        .iter()
        .map(|&(j, local, r, len)| {
            let m = kin.world_from_rotated[j];
            let rot =
                nalgebra::Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned());
            let frame = Isometry3::from_parts(
                Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
                UnitQuaternion::from_rotation_matrix(&rot),
            );
            (hand.joint_index[j].0, frame * local, r, len)
        })
        .collect()
}

/// The planner on the committed three-fingered URDF hand (links: collision
/// cylinders of radius 8 mm, palm: a box): no kept grasp has a point of a link
/// cylinder more than the tolerance inside the object, or two cylinders of
/// different fingers overlapping (checked on points of the cylinders with the
/// object's own signed distance and an inside-the-cylinder test, not with the
/// planner's shape queries); grasps are dropped with their reasons, and each
/// crossing named is a real overlap of the named cylinders.
#[test]
fn the_planner_collides_the_links_collision_cylinders() {
    let hand = load_hand(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/config/hands/three_fingered_urdf.yaml"
        ),
        None,
    )
    .unwrap();
    let cylinders = link_cylinders(&hand);
    assert_eq!(cylinders.len(), hand.nq, "one cylinder per link");
    let settings = PlannerSettings {
        samples: 40,
        seed: 5,
        ..Default::default()
    }
    .with_lengths_scaled(1e-3);
    let tol = settings.tolerance;
    let overlapping = |posed: &[(usize, Isometry3<f64>, f64, f64)], a: usize, b: usize| {
        let (_, pa, ra, la) = posed[a];
        let (_, pb, rb, lb) = posed[b];
        cylinder_surface(&pa, ra, la)
            .iter()
            .any(|p| inside_cylinder(&pb, rb, lb, p, 1e-4))
            || cylinder_surface(&pb, rb, lb)
                .iter()
                .any(|p| inside_cylinder(&pa, ra, la, p, 1e-4))
    };
    // Pairs of different fingers that overlap at the open posture are the
    // hand's build (fingers 1 and 2 share a base), not crossings.
    let mut open = HandData::new(&hand);
    forward_kinematics(&hand, &mut open, &open_configuration(&hand)).unwrap();
    let at_open = posed_cylinders(&hand, &cylinders, &open);
    let mut built_in = Vec::new();
    for a in 0..hand.nq {
        for b in a + 1..hand.nq {
            if at_open[a].0 != at_open[b].0 && overlapping(&at_open, a, b) {
                built_in.push((a, b));
            }
        }
    }
    assert_eq!(built_in.len(), 1, "{built_in:?}");
    let mut crossings_seen = 0;
    let mut kept_seen = 0;
    for object in ["box:0.05,0.05,0.05", "cylinder:0.02,0.08"] {
        let obj = GraspObject::parse(object).unwrap();
        let p = plan(&hand, &obj, &open_configuration(&hand), &settings, &|| {}).unwrap();
        assert!(!p.ranked.is_empty(), "{object}: some grasp is kept");
        for g in p.ranked.iter().chain(&p.dropped) {
            let mut kin = HandData::new(&hand);
            kin.world_from_hand = g.hand.pose;
            forward_kinematics(&hand, &mut kin, g.hand.q.as_slice()).unwrap();
            let posed = posed_cylinders(&hand, &cylinders, &kin);
            match g.dropped.as_deref() {
                None => {
                    kept_seen += 1;
                    for (k, (_, at, r, len)) in posed.iter().enumerate() {
                        let deepest = cylinder_surface(at, *r, *len)
                            .iter()
                            .map(|p| obj.signed_distance(p))
                            .fold(f64::INFINITY, f64::min);
                        assert!(
                            deepest >= -tol - 1e-6,
                            "{object} grasp {}: link {k} {deepest} inside",
                            g.index
                        );
                    }
                    for a in 0..posed.len() {
                        for b in a + 1..posed.len() {
                            if posed[a].0 != posed[b].0 && !built_in.contains(&(a, b)) {
                                assert!(
                                    !overlapping(&posed, a, b),
                                    "{object} grasp {}: links {a} and {b} overlap",
                                    g.index
                                );
                            }
                        }
                    }
                }
                Some(reason) if reason.contains("cross") => {
                    crossings_seen += 1;
                    // "finger F link L and finger G link M cross by D"
                    let n: Vec<usize> = reason.split(' ').filter_map(|w| w.parse().ok()).collect();
                    let ja = hand.fingers[n[0]].first_joint + n[1];
                    let jb = hand.fingers[n[2]].first_joint + n[3];
                    assert!(
                        overlapping(&posed, ja, jb),
                        "{object} grasp {}: {reason}, but the cylinders do not overlap",
                        g.index
                    );
                }
                Some(reason) => {
                    assert!(
                        reason.contains("palm penetrates") || reason.contains("contact"),
                        "{object} grasp {}: {reason}",
                        g.index
                    );
                }
            }
        }
    }
    assert!(kept_seen > 0);
    eprintln!("crossings dropped: {crossings_seen}");
}
