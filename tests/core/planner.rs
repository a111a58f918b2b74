//! The grasp planner: contacts on the surface and on the links, no penetration,
//! ranking in each metric's direction, reproducibility, force-closure grasps of a
//! cube, a sphere and a cylinder, and clear errors for bad input.

use crate::common;
use graspkit::formats::builtin;
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::model::object::GraspObject;
use graspkit::planning::{plan, Metric, Plan, PlannerSettings};
use graspkit::report::plan::open_configuration;
use parry3d_f64::query;
use parry3d_f64::shape::Capsule;

fn run(object: &str, samples: usize, metric: Metric, seed: u64) -> (Plan, GraspObject) {
    let hand = builtin::hand("three_fingered").unwrap();
    let obj = GraspObject::parse(object).unwrap();
    let settings = PlannerSettings {
        samples,
        seed,
        metric,
        ..Default::default()
    };
    let p = plan(&hand, &obj, &open_configuration(&hand), &settings, &|| {}).unwrap();
    (p, obj)
}

#[test]
fn contacts_lie_on_the_surface_and_on_the_links_without_penetration() {
    let hand = builtin::hand("three_fingered").unwrap();
    let tol = PlannerSettings::default().tolerance;
    for object in ["box:50,50,50", "sphere:30", "cylinder:20,80"] {
        let (p, obj) = run(object, 24, Metric::Isotropy, 3);
        let mut contacts = 0;
        for g in p.ranked.iter().chain(&p.dropped) {
            let mut kin = HandData::new(&hand);
            kin.world_from_hand = g.hand.pose;
            forward_kinematics(&hand, &mut kin, g.hand.q.as_slice()).unwrap();
            for c in &g.hand.contacts {
                contacts += 1;
                let sd = obj.signed_distance(&c.object_point);
                assert!(
                    sd.abs() <= 1e-6,
                    "{object}: object point {sd} off the surface"
                );
                // The link point is on the link's axis, a radius plus the gap away.
                let f = &hand.fingers[c.finger];
                let (a, b) = kin.link_segments[f.first_joint + c.link];
                let on_axis = a + (b - a) * c.alpha;
                assert!((on_axis - c.link_point).norm() < 1e-9);
                assert!((0.0..=1.0).contains(&c.alpha));
                let d = obj.signed_distance(&c.link_point);
                assert!(
                    (d - (f.link_radius + c.gap)).abs() <= 1e-6,
                    "{object}: axis point at {d}, radius {} + gap {}",
                    f.link_radius,
                    c.gap
                );
                assert!(c.gap.abs() <= tol + 1e-9, "{object}: gap {}", c.gap);
                // The normal is the outward surface normal (unit).
                assert!((c.object_normal.norm() - 1.0).abs() < 1e-9);
            }
            // No link penetrates beyond the tolerance.
            for (fi, f) in hand.fingers.iter().enumerate() {
                for l in 0..f.joints.len() {
                    let (a, b) = kin.link_segments[f.first_joint + l];
                    if (b - a).norm() < 1e-9 {
                        continue;
                    }
                    let cap = Capsule::new(a, b, f.link_radius);
                    if let Some(c) = query::contact(
                        &Default::default(),
                        &cap,
                        &obj.shape_pose(),
                        obj.shape(),
                        0.0,
                    )
                    .unwrap()
                    {
                        assert!(
                            c.dist >= -tol - 1e-9,
                            "{object}: finger {fi} link {l} penetrates by {}",
                            -c.dist
                        );
                    }
                }
            }
            // Joint limits hold.
            for (q, (lo, hi)) in g.hand.q.iter().zip(hand.joint_limits()) {
                assert!(*q >= lo - 1e-12 && *q <= hi + 1e-12);
            }
        }
        assert!(
            contacts > 20,
            "{object}: only {contacts} contacts in 24 pregrasps"
        );
    }
}

#[test]
fn ranking_follows_each_metrics_direction() {
    for metric in Metric::ALL {
        let (p, _) = run("box:50,50,50", 16, metric, 5);
        assert!(!p.ranked.is_empty());
        let values: Vec<f64> = p.ranked.iter().map(|g| g.metric(metric).unwrap()).collect();
        for w in values.windows(2) {
            if metric.larger_is_better() {
                assert!(w[0] >= w[1], "{}: {values:?}", metric.name());
            } else {
                assert!(w[0] <= w[1], "{}: {values:?}", metric.name());
            }
        }
        // The best is the extreme value, in the metric's direction (SynGrasp 2.2
        // keeps the last of an ascending sort, the worst for uniformity).
        let best = p.best().unwrap().metric(metric).unwrap();
        let extreme = if metric.larger_is_better() {
            values.iter().cloned().fold(f64::MIN, f64::max)
        } else {
            values.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert_eq!(best, extreme, "{}", metric.name());
        // Grasps with fewer contacts than required are never ranked.
        assert!(p.ranked.iter().all(|g| g.hand.contacts.len() >= 2));
    }
}

#[test]
fn the_same_seed_gives_the_same_plan() {
    let (a, _) = run("sphere:30", 12, Metric::Epsilon, 42);
    let (b, _) = run("sphere:30", 12, Metric::Epsilon, 42);
    assert_eq!(a, b);
    let (c, _) = run("sphere:30", 12, Metric::Epsilon, 43);
    assert_ne!(a.ranked[0].hand.pose, c.ranked[0].hand.pose);
}

#[test]
fn force_closure_grasps_of_cube_sphere_and_cylinder() {
    // A 30 mm sphere is not force closure for this hand with μ = 0.5: its three
    // fingertip contacts lie on a plane 0.55 R from the centre, so every normal
    // leaves the plane by asin 0.55 = 33° > atan μ = 26.6°, and the torque about
    // the line through two contacts has one sign only. An 80 mm sphere gets a
    // fourth contact and closure.
    for object in ["box:50,50,50", "sphere:40", "cylinder:20,80"] {
        let (p, _) = run(object, 100, Metric::Epsilon, 1);
        let closures = p
            .ranked
            .iter()
            .filter(|g| g.epsilon.unwrap_or(0.0) > 0.0)
            .count();
        assert!(
            closures > 0,
            "{object}: no force-closure grasp in 100 pregrasps"
        );
        assert!(p.best().unwrap().epsilon.unwrap() > 0.0);
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    for (spec, needle) in [
        ("torus:1,2", "unknown shape `torus`"),
        ("box:50,0,50", "size[1]"),
        ("sphere:-1", "radius"),
        ("box:50,50", "takes 3 size"),
        ("sphere", "expected box"),
        ("sphere:abc", "not a number"),
    ] {
        let err = GraspObject::parse(spec).unwrap_err().to_string();
        assert!(err.contains(needle), "{spec}: {err}");
    }
    let mut hand = builtin::hand("three_fingered").unwrap();
    let all: Vec<usize> = (0..hand.nq).collect();
    hand.block_joints(&all).unwrap();
    let obj = GraspObject::parse("box:50,50,50").unwrap();
    let err = plan(
        &hand,
        &obj,
        &open_configuration(&hand),
        &PlannerSettings::default(),
        &|| {},
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("no active joint"), "{err}");
}

/// A closed, outward-oriented 50 mm cube as OBJ text (12 triangles).
fn cube_obj() -> String {
    let mut s = String::from("# 50 mm cube\n");
    for z in [-25.0, 25.0] {
        for y in [-25.0, 25.0] {
            for x in [-25.0, 25.0] {
                s += &format!("v {x} {y} {z}\n");
            }
        }
    }
    // Vertex index = 1 + x + 2y + 4z (bits); faces counter-clockwise seen from outside.
    for f in [
        [1, 3, 4, 2], // z−
        [5, 6, 8, 7], // z+
        [1, 2, 6, 5], // y−
        [3, 7, 8, 4], // y+
        [1, 5, 7, 3], // x−
        [2, 4, 8, 6], // x+
    ] {
        s += &format!(
            "f {} {} {}\nf {} {} {}\n",
            f[0], f[1], f[2], f[0], f[2], f[3]
        );
    }
    s
}

#[test]
fn meshes_and_object_files_plan_like_the_primitive() {
    let hand = builtin::hand("three_fingered").unwrap();
    let obj = common::write_temp("cube.obj", cube_obj());
    // The same cube as ASCII STL.
    let mut stl = String::from("solid cube\n");
    let v: Vec<[f64; 3]> = cube_obj()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let c: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect();
    for l in cube_obj().lines().filter_map(|l| l.strip_prefix("f ")) {
        let i: Vec<usize> = l
            .split_whitespace()
            .map(|x| x.parse::<usize>().unwrap() - 1)
            .collect();
        stl += "facet normal 0 0 0\nouter loop\n";
        for k in i {
            stl += &format!("vertex {} {} {}\n", v[k][0], v[k][1], v[k][2]);
        }
        stl += "endloop\nendfacet\n";
    }
    stl += "endsolid cube\n";
    let stl = common::write_temp("cube.stl", &stl);
    let yaml = common::write_temp(
        "cube.yaml",
        format!(
            "shape: mesh\nmesh: {}\nconvex: true\nposition: [0, 0, 0]\n",
            obj.file_name().unwrap().to_string_lossy()
        ),
    );
    let prim = common::write_temp("box.json", r#"{"shape": "box", "size": [50, 50, 50]}"#);
    for arg in [&obj, &stl, &yaml, &prim] {
        let o = GraspObject::from_arg(arg.to_str().unwrap()).unwrap();
        assert!(
            (o.bounding_radius() - 25.0 * 3f64.sqrt()).abs() < 1e-4,
            "{arg:?}"
        );
        assert!(o.center().coords.norm() < 1e-4, "{arg:?}");
        // Inside/outside agree with the cube.
        assert!((o.signed_distance(&nalgebra::Point3::new(0.0, 0.0, 35.0)) - 10.0).abs() < 1e-4);
        assert!((o.signed_distance(&nalgebra::Point3::new(0.0, 0.0, 20.0)) + 5.0).abs() < 1e-4);
        let settings = PlannerSettings {
            samples: 100,
            metric: Metric::Epsilon,
            ..Default::default()
        };
        let p = plan(&hand, &o, &open_configuration(&hand), &settings, &|| {}).unwrap();
        assert!(
            p.best().unwrap().epsilon.unwrap() > 0.0,
            "{arg:?}: no force closure"
        );
        for g in &p.ranked {
            for c in &g.hand.contacts {
                let sd = o.signed_distance(&c.object_point);
                assert!(sd.abs() < 1e-4, "{arg:?}: {sd}");
            }
        }
    }
    for p in [obj, stl, yaml, prim] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn bad_meshes_and_object_files_are_clear_errors() {
    let missing = common::temp_path("no-such-mesh.stl");
    let garbage = common::write_temp("garbage.obj", "this is not an obj file\nv 1 2\n");
    let flat = common::write_temp(
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    );
    let unknown = common::write_temp("thing.yaml", "shape: torus\nradius: 3\n");
    let typo = common::write_temp("typo.yaml", "shape: box\nsise: [1, 2, 3]\n");
    for (arg, needle) in [
        (missing.to_str().unwrap().to_string(), "cannot open"),
        (garbage.to_str().unwrap().to_string(), "mesh"),
        (
            unknown.to_str().unwrap().to_string(),
            "unknown shape `torus`",
        ),
        (typo.to_str().unwrap().to_string(), "sise"),
    ] {
        let err = GraspObject::from_arg(&arg).unwrap_err().to_string();
        assert!(err.contains(needle), "{arg}: {err}");
    }
    let flat_yaml = common::write_temp(
        "flat.yaml",
        format!(
            "shape: mesh\nmesh: {}\nconvex: true\n",
            flat.file_name().unwrap().to_string_lossy()
        ),
    );
    let err = GraspObject::from_arg(flat_yaml.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(err.contains("degenerate"), "{err}");
    for p in [garbage, flat, unknown, typo, flat_yaml] {
        let _ = std::fs::remove_file(p);
    }
}

/// A planned grasp's contact points on the links and its inward contact normals.
fn contact_geometry(
    g: &graspkit::planning::PlannedGrasp,
) -> (Vec<nalgebra::Vector3<f64>>, Vec<nalgebra::Vector3<f64>>) {
    let points = g
        .hand
        .contacts
        .iter()
        .map(|c| c.link_point.coords)
        .collect();
    let normals = g.hand.contacts.iter().map(|c| -c.object_normal).collect();
    (points, normals)
}

/// The planner's ε is the documented one with its own μ (not the default): the
/// wrenches of each kept grasp's hard-finger contacts, built from the rule
/// independently, give the ε the planner reports.
#[test]
fn planner_epsilon_uses_its_friction() {
    let hand = builtin::hand("three_fingered").unwrap();
    let obj = GraspObject::parse("box:50,50,50").unwrap();
    for mu in [0.45, 0.9] {
        let settings = PlannerSettings {
            samples: 24,
            seed: 5,
            metric: Metric::Epsilon,
            mu,
            ..Default::default()
        };
        let p = plan(&hand, &obj, &open_configuration(&hand), &settings, &|| {}).unwrap();
        let mut closure = 0;
        for g in &p.ranked {
            let (points, normals) = contact_geometry(g);
            let w = super::epsilon::documented_wrenches(
                &points,
                &normals,
                &vec![false; points.len()],
                &obj.center().coords,
                mu,
                0.0,
            );
            let (eps, fc, _, _) = graspkit::quality::epsilon::epsilon(&w).unwrap();
            let planned = g.epsilon.unwrap();
            assert!(
                (planned - eps).abs() <= 1e-9 * eps.max(1e-9),
                "μ = {mu}, grasp {}: planner ε {planned}, documented rule {eps}",
                g.index
            );
            closure += usize::from(fc);
        }
        assert!(closure > 0, "μ = {mu}: some grasp is force closure");
    }
}

/// The planner's ε of soft-finger grasps follows its torsional coefficient and
/// its edge count (neither at its default): each kept grasp's ε equals the
/// documented rule's with ±μe torsional edges and 5 cone edges, built
/// independently; and the force margin of the soft-finger cone follows e.
#[test]
fn planner_epsilon_uses_its_torsion_and_edges() {
    use graspkit::model::contact::ContactType;
    let hand = builtin::hand("three_fingered").unwrap();
    let obj = GraspObject::parse("box:50,50,50").unwrap();
    let (mu, e, edges) = (0.5, 3.0, 5);
    let settings = |torsional_coefficient: f64| PlannerSettings {
        samples: 24,
        seed: 5,
        metric: Metric::Epsilon,
        mu,
        contact: ContactType::SoftFinger,
        torsional_coefficient,
        epsilon_edges: edges,
        ..Default::default()
    };
    let p = plan(
        &hand,
        &obj,
        &open_configuration(&hand),
        &settings(e),
        &|| {},
    )
    .unwrap();
    let mut closure = 0;
    for g in &p.ranked {
        let (points, normals) = contact_geometry(g);
        let w = super::epsilon::documented_wrenches_with_edges(
            &points,
            &normals,
            &vec![true; points.len()],
            &obj.center().coords,
            mu,
            e,
            edges,
        );
        let (eps, fc, _, _) = graspkit::quality::epsilon::epsilon(&w).unwrap();
        let planned = g.epsilon.unwrap();
        assert!(
            (planned - eps).abs() <= 1e-9 * eps.max(1e-9),
            "grasp {}: planner ε {planned}, documented rule {eps}",
            g.index
        );
        closure += usize::from(fc);
    }
    assert!(closure > 0, "some grasp is force closure");
    // The same pregrasps with a smaller torsional coefficient: the same grasps,
    // and a force margin no larger for any (a narrower torsional cone), smaller
    // for some.
    let q = plan(
        &hand,
        &obj,
        &open_configuration(&hand),
        &settings(0.2),
        &|| {},
    )
    .unwrap();
    let (mut compared, mut smaller) = (0, 0);
    for g in &p.ranked {
        let Some(h) = q.ranked.iter().find(|h| h.index == g.index) else {
            continue;
        };
        if let (Some(a), Some(b)) = (g.force_margin, h.force_margin) {
            compared += 1;
            assert!(
                b <= a + 1e-6 * a.abs().max(1.0),
                "grasp {}: {b} > {a}",
                g.index
            );
            smaller += usize::from(b < a - 1e-6 * a.abs().max(1.0));
        }
    }
    assert!(
        compared > 0 && smaller > 0,
        "{smaller} of {compared} margins smaller"
    );
}

/// The palm is solid: with the URDF three_fingered hand (palm box 100 × 100 ×
/// 10 mm) on a 50 mm cube no kept grasp has a point of the palm box inside the
/// cube (checked on a grid of the box against the cube's signed distance, not
/// with the planner's query), and every link (a collision cylinder) that ends
/// near the cube without touching it is reported as a near miss with its gap.
#[test]
fn the_palm_is_solid_and_near_misses_are_reported() {
    use graspkit::planning::NearPart;
    let hand = graspkit::formats::hand_file::load_hand(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/config/hands/three_fingered_urdf.yaml"
        ),
        None,
    )
    .unwrap();
    let cylinders = crate::link_solids::link_cylinders(&hand);
    assert_eq!(cylinders.len(), hand.nq);
    let obj = GraspObject::parse("box:0.05,0.05,0.05").unwrap();
    let settings = PlannerSettings {
        samples: 60,
        seed: 11,
        ..Default::default()
    }
    .with_lengths_scaled(1e-3);
    let tol = settings.tolerance;
    let p = plan(&hand, &obj, &open_configuration(&hand), &settings, &|| {}).unwrap();
    assert!(!p.ranked.is_empty());
    let mut near = 0;
    for g in p.ranked.iter().chain(&p.dropped) {
        let mut kin = HandData::new(&hand);
        kin.world_from_hand = g.hand.pose;
        forward_kinematics(&hand, &mut kin, g.hand.q.as_slice()).unwrap();
        let posed = crate::link_solids::posed_cylinders(&hand, &cylinders, &kin);
        if g.dropped.as_deref().is_some_and(|r| r.contains("palm")) {
            continue;
        }
        // The palm box: x, y in ±0.05, z in [−0.01, 0].
        let mut deepest = f64::INFINITY;
        for i in 0..=10 {
            for j in 0..=10 {
                for k in 0..=2 {
                    let local = nalgebra::Point3::new(
                        -0.05 + 0.01 * i as f64,
                        -0.05 + 0.01 * j as f64,
                        -0.005 * k as f64,
                    );
                    deepest = deepest.min(obj.signed_distance(&(g.hand.pose * local)));
                }
            }
        }
        assert!(
            deepest >= -tol - 1e-9,
            "grasp {}: palm point {deepest} inside the cube",
            g.index
        );
        for (f, finger) in hand.fingers.iter().enumerate() {
            for l in 0..finger.joints.len() {
                if g.hand.contacts.iter().any(|c| c.finger == f && c.link == l) {
                    continue;
                }
                // The link is its collision cylinder, inside the capsule of its
                // segment: its gap lies between the capsule's (sampled axis) and
                // the least over points of its surface.
                let (a, b) = kin.link_segments[finger.first_joint + l];
                let lower = (0..=400)
                    .map(|s| obj.signed_distance(&(a + (b - a) * (s as f64 / 400.0))))
                    .fold(f64::INFINITY, f64::min)
                    - finger.link_radius;
                let (_, at, r, len) = posed[finger.first_joint + l];
                let upper = crate::link_solids::cylinder_surface(&at, r, len)
                    .iter()
                    .map(|p| obj.signed_distance(p))
                    .fold(f64::INFINITY, f64::min);
                assert!(lower <= upper + 1e-9);
                let reported = g
                    .near_misses
                    .iter()
                    .find(|n| n.part == NearPart::Link { finger: f, link: l });
                if let Some(n) = reported {
                    assert!(
                        n.gap >= lower - 1e-6 && n.gap <= upper + 1e-6,
                        "reported {} outside [{lower}, {upper}]",
                        n.gap
                    );
                    near += 1;
                }
                if lower > tol + 1e-5 && upper < settings.near_miss - 1e-5 {
                    assert!(
                        reported.is_some(),
                        "grasp {}: finger {f} link {l} in [{lower}, {upper}] not reported",
                        g.index
                    );
                } else if lower > settings.near_miss + 1e-5 {
                    assert!(reported.is_none());
                }
            }
        }
    }
    assert!(near > 0, "some link ends near the cube");
}
