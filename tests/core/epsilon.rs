//! The Ferrari–Canny ε against independent computations: polytopes with a
//! closed-form inradius, a brute-force hull (every hyperplane through six
//! primitive wrenches that leaves all others on one side) on real grasps and on
//! random sets for the exact search, and random grasps of the built-in hands
//! against the exact search (`examples/epsilon_census.rs` runs more of them).

use crate::common;
use graspkit::analysis::{update, GraspWorkspace};
use graspkit::formats::scenario::Scenario;
use graspkit::model::contact::ContactType;
#[cfg(feature = "qhull")]
use graspkit::quality::epsilon::hull_epsilon;
use graspkit::quality::epsilon::{
    epsilon, ferrari_canny, primitive_wrenches, EpsilonPath, EpsilonSettings, TorqueScale,
};
use graspkit::quality::hull_distance::HullDistance;
use nalgebra::{DMatrix, Matrix6, Point3, Vector3, Vector6};

#[path = "../../examples/support/random_grasps.rs"]
mod random_grasps;

/// ε by brute force: over all 6-subsets of the points, the hyperplanes through
/// them that have every point on the origin's side are the hull's facet planes;
/// ε is the smallest distance from the origin to one of them.
fn brute_force_epsilon(w: &DMatrix<f64>) -> f64 {
    let m = w.ncols();
    let pts: Vec<Vector6<f64>> = (0..m).map(|j| w.fixed_view::<6, 1>(0, j).into()).collect();
    let mut best = f64::INFINITY;
    let mut idx = [0usize; 6];
    fn rec(start: usize, depth: usize, idx: &mut [usize; 6], pts: &[Vector6<f64>], best: &mut f64) {
        if depth == 6 {
            // Plane u·x = 1 through the six points (u = A⁻¹ 1); distance 1/‖u‖.
            let mut a = Matrix6::zeros();
            for (r, &i) in idx.iter().enumerate() {
                a.set_row(r, &pts[i].transpose());
            }
            let Some(inv) = a.try_inverse() else { return };
            let u = inv * Vector6::repeat(1.0);
            if !u.iter().all(|v| v.is_finite()) || u.norm() < 1e-12 {
                return;
            }
            // Reject near-degenerate subsets: their plane is ill-determined.
            if a.svd(false, false).singular_values.min() < 1e-9 {
                return;
            }
            if pts.iter().all(|p| u.dot(p) <= 1.0 + 1e-9) {
                let d = 1.0 / u.norm();
                if d < *best {
                    *best = d;
                }
            }
            return;
        }
        for i in start..pts.len() {
            idx[depth] = i;
            rec(i + 1, depth + 1, idx, pts, best);
        }
    }
    rec(0, 0, &mut idx, &pts, &mut best);
    best
}

#[test]
fn cross_polytope_and_cube_have_closed_form_inradius() {
    // Cross-polytope ±a eₖ: facets x·(±1,…,±1) = a, distance a/√6.
    let a = 2.5;
    let cross = common::cross_polytope(&[a; 6]);
    let (eps, closure, dir, _) = epsilon(&cross).unwrap();
    assert!(closure);
    assert!((eps - a / 6f64.sqrt()).abs() < 1e-12 * eps, "ε = {eps}");
    // The weakest direction of a cross-polytope is a (±1,…,±1)/√6 diagonal.
    assert!(dir
        .iter()
        .all(|v| (v.abs() - 1.0 / 6f64.sqrt()).abs() < 1e-12));

    // Hypercube [−1, 1]⁶ (64 vertices): inradius 1.
    let cube = common::hypercube();
    let (eps, closure, _, _) = epsilon(&cube).unwrap();
    assert!(closure);
    assert!((eps - 1.0).abs() < 1e-12, "ε = {eps}");

    // Shifted so the origin is outside: no force closure, ε = 0.
    let shifted = cube.map_with_location(|r, _, v| if r == 0 { v + 1.5 } else { v });
    let (eps, closure, _, _) = epsilon(&shifted).unwrap();
    assert!(!closure);
    assert_eq!(eps, 0.0);
}

#[cfg(feature = "qhull")]
#[test]
fn qhull_hulls_of_the_cross_polytope_and_cube() {
    // Cross-polytope ±a eₖ: facets x·(±1,…,±1) = a, distance a/√6.
    let a = 2.5;
    let cross = common::cross_polytope(&[a; 6]);
    let (eps, closure, dir, facets) = hull_epsilon(&cross).unwrap();
    assert!(closure);
    // 1e-9 relative: Qhull joggles the input (QJ) by ~1e-11 relative.
    assert!((eps - a / 6f64.sqrt()).abs() < 1e-9 * eps, "ε = {eps}");
    assert_eq!(facets, 64);
    // The weakest direction of a cross-polytope is a (±1,…,±1)/√6 diagonal.
    assert!(dir
        .iter()
        .all(|v| (v.abs() - 1.0 / 6f64.sqrt()).abs() < 1e-9));

    // Hypercube [−1, 1]⁶ (64 vertices): inradius 1.
    let cube = common::hypercube();
    let (eps, closure, _, _) = hull_epsilon(&cube).unwrap();
    assert!(closure);
    assert!((eps - 1.0).abs() < 1e-9, "ε = {eps}");

    // Shifted so the origin is outside: no force closure, ε = 0.
    let shifted = cube.map_with_location(|r, _, v| if r == 0 { v + 1.5 } else { v });
    let (eps, closure, _, _) = hull_epsilon(&shifted).unwrap();
    assert!(!closure);
    assert_eq!(eps, 0.0);
}

#[test]
fn primitive_wrenches_follow_the_cone_edge_formula() {
    // One hard contact at (0, 0, −1) pushing up (+z) with μ = 0.5, centre at the
    // origin, L = 2: edge j is f = ẑ + μ(cos θ t₁ + sin θ t₂), τ = (p × f)/L.
    let p = Point3::new(0.0, 0.0, -1.0);
    let n = Vector3::z();
    let s = EpsilonSettings {
        mu: 0.5,
        edges: 4,
        torsional: 0.0,
        torque_scale: TorqueScale::Length(2.0),
    };
    let (w, l) = primitive_wrenches(
        &[p],
        &[n],
        &[ContactType::HardFinger],
        &Point3::origin(),
        &s,
    )
    .unwrap();
    assert_eq!(l, 2.0);
    assert_eq!(w.ncols(), 4);
    for j in 0..4 {
        let f = Vector3::new(w[(0, j)], w[(1, j)], w[(2, j)]);
        let tau = Vector3::new(w[(3, j)], w[(4, j)], w[(5, j)]);
        assert!((f.z - 1.0).abs() < 1e-15, "unit normal force");
        assert!((f.xy().norm() - 0.5).abs() < 1e-15, "tangential = μ");
        assert!((tau - p.coords.cross(&f) / 2.0).norm() < 1e-15);
    }
    // Soft finger: two extra pure-normal edges with torsion ±μ_t n / L.
    let soft = EpsilonSettings {
        torsional: 0.1,
        ..s
    };
    let (w, _) = primitive_wrenches(
        &[p],
        &[n],
        &[ContactType::SoftFinger],
        &Point3::origin(),
        &soft,
    )
    .unwrap();
    assert_eq!(w.ncols(), 6);
    assert!((w[(5, 4)] - 0.05).abs() < 1e-15 && (w[(5, 5)] + 0.05).abs() < 1e-15);
}

#[test]
fn tripod_epsilon_matches_a_brute_force_hull() {
    let (model, ws) = common::tripod_analysed();
    for (edges, mu) in [(4, 0.5), (6, 0.8), (5, 1.2)] {
        let s = EpsilonSettings {
            mu,
            edges,
            ..Default::default()
        };
        let e = ferrari_canny(&model, &ws.grasp, &s).unwrap();
        let kinds: Vec<_> = model.contacts.iter().map(|c| c.kind).collect();
        let (w, _) = primitive_wrenches(
            &ws.grasp.contact_points,
            &ws.grasp.contact_normals,
            &kinds,
            &ws.grasp.object_center,
            &s,
        )
        .unwrap();
        let brute = brute_force_epsilon(&w);
        assert!(e.force_closure, "tripod with μ = {mu} is force closure");
        assert!(
            (e.epsilon - brute).abs() <= 1e-9 * brute.max(1.0),
            "s = {edges}, μ = {mu}: ε = {}, brute force ε = {brute}",
            e.epsilon
        );
        // The support function in the weakest direction equals ε: the facet
        // touches the wrench set there.
        let h = w
            .column_iter()
            .map(|c| c.dot(&e.weakest_direction))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (h - e.epsilon).abs() < 1e-9,
            "support {h} vs ε {}",
            e.epsilon
        );
    }
}

#[test]
fn epsilon_grows_with_friction_and_vanishes_without_it() {
    let (model, ws) = common::tripod_analysed();
    let eps = |mu: f64| {
        ferrari_canny(
            &model,
            &ws.grasp,
            &EpsilonSettings {
                mu,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (a, b, c) = (eps(0.3), eps(0.6), eps(1.0));
    assert!(a.epsilon > 0.0 && a.epsilon < b.epsilon && b.epsilon < c.epsilon);
    // Three frictionless contacts span at most 3 wrench directions.
    let z = eps(0.0);
    assert!(!z.force_closure);
    assert_eq!(z.epsilon, 0.0);
}

#[test]
fn epsilon_is_independent_of_the_length_unit() {
    // The same grasp in mm and in m: with L taken from the grasp, ε is unitless
    // (forces are unit normal forces, torques are divided by L).
    let (model, ws) = common::tripod_analysed();
    let g = &ws.grasp;
    let kinds: Vec<_> = model.contacts.iter().map(|c| c.kind).collect();
    let s = EpsilonSettings::default();
    let (w_mm, l_mm) = primitive_wrenches(
        &g.contact_points,
        &g.contact_normals,
        &kinds,
        &g.object_center,
        &s,
    )
    .unwrap();
    let pts_m: Vec<_> = g.contact_points.iter().map(|p| p * 1e-3).collect();
    let (w_m, l_m) = primitive_wrenches(
        &pts_m,
        &g.contact_normals,
        &kinds,
        &(g.object_center * 1e-3),
        &s,
    )
    .unwrap();
    assert!((l_mm * 1e-3 - l_m).abs() < 1e-12);
    let (e_mm, ..) = epsilon(&w_mm).unwrap();
    let (e_m, ..) = epsilon(&w_m).unwrap();
    assert!((e_mm - e_m).abs() < 1e-12, "{e_mm} vs {e_m}");
}

#[test]
fn invalid_settings_are_errors_naming_the_parameter() {
    let (model, ws) = common::tripod_analysed();
    for (s, name) in [
        (
            EpsilonSettings {
                mu: -0.1,
                ..Default::default()
            },
            "mu",
        ),
        (
            EpsilonSettings {
                mu: f64::NAN,
                ..Default::default()
            },
            "mu",
        ),
        (
            EpsilonSettings {
                edges: 2,
                ..Default::default()
            },
            "edges",
        ),
        (
            EpsilonSettings {
                torque_scale: TorqueScale::Length(0.0),
                ..Default::default()
            },
            "characteristic length",
        ),
    ] {
        let err = ferrari_canny(&model, &ws.grasp, &s).unwrap_err();
        assert!(err.to_string().starts_with(name), "{err}");
    }
}

#[test]
fn reference_grasps_match_a_brute_force_hull() {
    // Every scenario of the reference set (all hands, hard/soft/complete contacts),
    // with s = 4 edges so that the brute force stays small; soft and complete
    // contacts carry torsional edges.
    let mut checked = 0;
    let mut closures = 0;
    for (_, case) in common::reference_cases() {
        let text = std::fs::read_to_string(&case).unwrap();
        let sc = Scenario::from_json(&text).unwrap();
        let Ok((model, q)) = sc.build() else { continue };
        let mut ws = GraspWorkspace::new(&model);
        if update(&model, &mut ws, q.as_slice()).is_err() {
            continue;
        }
        let s = EpsilonSettings {
            mu: 0.7,
            edges: 4,
            torsional: 2.0,
            ..Default::default()
        };
        let e = ferrari_canny(&model, &ws.grasp, &s).unwrap();
        let kinds: Vec<_> = model.contacts.iter().map(|c| c.kind).collect();
        let (w, _) = primitive_wrenches(
            &ws.grasp.contact_points,
            &ws.grasp.contact_normals,
            &kinds,
            &ws.grasp.object_center,
            &s,
        )
        .unwrap();
        let brute = brute_force_epsilon(&w);
        let brute = if brute.is_finite() { brute } else { 0.0 };
        if e.force_closure {
            closures += 1;
            assert!(
                (e.epsilon - brute).abs() <= 1e-9 * brute.max(1.0),
                "{}: ε = {}, brute force ε = {brute}",
                case.display(),
                e.epsilon
            );
        }
        checked += 1;
        eprintln!(
            "{}: ε = {:.6} ({} wrenches, {} facets)",
            case.file_name().unwrap().to_string_lossy(),
            e.epsilon,
            e.primitive_wrenches,
            e.facets
        );
    }
    assert!(checked >= 10, "only {checked} reference grasps checked");
    assert!(closures >= 5, "only {closures} force-closure grasps");
}

/// The origin's signed distance below the nearest facet of the hull of the
/// columns of `w`, by brute force: every hyperplane through six affinely
/// independent columns with all columns on one side is a facet plane (the planes
/// through the origin included, unlike [`brute_force_epsilon`]). `None` when no six
/// columns are independent.
fn brute_force_signed_distance(w: &DMatrix<f64>) -> Option<f64> {
    let m = w.ncols();
    let scale = w.amax();
    let pts: Vec<Vector6<f64>> = (0..m).map(|j| w.fixed_view::<6, 1>(0, j).into()).collect();
    let mut best: Option<f64> = None;
    let mut idx = [0usize; 6];
    fn rec(
        start: usize,
        depth: usize,
        idx: &mut [usize; 6],
        pts: &[Vector6<f64>],
        scale: f64,
        best: &mut Option<f64>,
    ) {
        if depth == 6 {
            // The normal: cofactors of the five edges (exact for small integers).
            let e = nalgebra::Matrix5x6::from_fn(|r, c| pts[idx[r + 1]][c] - pts[idx[0]][c]);
            let n = Vector6::from_fn(|i, _| {
                let minor =
                    nalgebra::Matrix5::from_fn(|r, c| e[(r, if c < i { c } else { c + 1 })]);
                if i % 2 == 0 {
                    minor.determinant()
                } else {
                    -minor.determinant()
                }
            });
            if n.norm() <= 1e-9 * scale.powi(5) {
                return;
            }
            let n = n.normalize();
            let off = n.dot(&pts[idx[0]]);
            let tol = 1e-9 * scale;
            let (above, below) = pts.iter().fold((false, false), |(a, b), p| {
                let d = n.dot(p) - off;
                (a || d > tol, b || d < -tol)
            });
            let d = match (above, below) {
                (false, _) => off,
                (true, false) => -off,
                (true, true) => return,
            };
            if best.is_none_or(|b| d < b) {
                *best = Some(d);
            }
            return;
        }
        for i in start..pts.len() {
            idx[depth] = i;
            rec(i + 1, depth + 1, idx, pts, scale, best);
        }
    }
    rec(0, 0, &mut idx, &pts, scale, &mut best);
    best
}

#[test]
fn the_exact_search_matches_a_brute_force_hull_on_random_sets() {
    // Random sets of 10–15 points around and away from the origin, with real and
    // with small-integer coordinates (many points on each facet's plane, facets
    // through the origin), all decided exactly.
    let mut rng = random_grasps::Rng(5);
    let (mut inside, mut outside) = (0, 0);
    for case in 0..240 {
        let m = 10 + case % 6;
        let integer = case % 2 == 1;
        let shift = rng.uniform(0.0, 0.6);
        let w = DMatrix::from_fn(6, m, |r, _| {
            let x = rng.uniform(-1.0, 1.0) + if r == 0 { shift } else { 0.0 };
            if integer {
                (2.0 * x).round()
            } else {
                x
            }
        });
        let what = format!("set {case} (m = {m}, shift {shift:.2}, integer {integer})");
        let brute = brute_force_signed_distance(&w);
        match HullDistance::exact(&w) {
            HullDistance::Inside { distance, .. } => {
                let b = brute.unwrap_or_else(|| panic!("{what}: brute force found no facet"));
                assert!(
                    (distance - b).abs() <= 1e-12 * w.amax(),
                    "{what}: exact {distance}, brute force {b}"
                );
                inside += 1;
            }
            HullDistance::NotInside => {
                assert!(
                    brute.is_none_or(|b| b <= 1e-12 * w.amax()),
                    "{what}: exact: not inside, brute force {brute:?}"
                );
                outside += 1;
            }
            HullDistance::Undecided => panic!("{what}: undecided"),
        }
    }
    assert!(
        inside >= 40 && outside >= 40,
        "{inside} inside, {outside} not"
    );
}

#[test]
fn random_grasps_of_the_builtin_hands_match_the_exact_search() {
    // The first 500 grasps of `cargo run --release --example epsilon_census`
    // (seed 15): ε through whichever path decides it, against the exact search
    // run on its own, and against the brute-force hull where the set is small.
    let mut grasps = random_grasps::Grasps::new(15);
    let (mut exact_path, mut closures, mut brute_checked) = (0, 0, 0);
    for i in 0..500 {
        let g = grasps.next_grasp();
        let c = random_grasps::check(&g.wrenches);
        let what = format!("grasp {i} ({}, {} wrenches)", g.hand, g.wrenches.ncols());
        let path = c.path.unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(c.wrong.is_none(), "{what}: {}", c.wrong.unwrap());
        exact_path += usize::from(path == EpsilonPath::Exact);
        closures += usize::from(c.epsilon > 0.0);
        if g.wrenches.ncols() <= 16 && c.reference > 0.0 {
            let brute = brute_force_epsilon(&g.wrenches);
            assert!(
                (c.reference - brute).abs() <= 1e-9 * g.wrenches.amax(),
                "{what}: exact ε {}, brute force {brute}",
                c.reference
            );
            brute_checked += 1;
        }
    }
    eprintln!(
        "500 grasps: {closures} force closure, {exact_path} decided by the exact search, \
         {brute_checked} checked by brute force"
    );
    assert!(closures >= 100, "{closures} force-closure grasps");
}

/// The primitive wrenches written out from the documented rule, independently of
/// the library: per contact 8 edges n + μ (cos θ_j t₁ + sin θ_j t₂), θ_j = 2πj/8,
/// t₁ = n × x̂ / ‖n × x̂‖ (n × ŷ when |n_x| ≥ 0.9), t₂ = n × t₁; soft-finger and
/// complete contacts add (n, ±μ e n); torques over L = the largest contact
/// distance from the centre.
pub fn documented_wrenches(
    points: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    soft: &[bool],
    center: &Vector3<f64>,
    mu: f64,
    e: f64,
) -> DMatrix<f64> {
    documented_wrenches_with_edges(points, normals, soft, center, mu, e, 8)
}

/// [`documented_wrenches`] with `edges` cone edges per contact (θ_j = 2πj/edges).
pub fn documented_wrenches_with_edges(
    points: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    soft: &[bool],
    center: &Vector3<f64>,
    mu: f64,
    e: f64,
    edges: usize,
) -> DMatrix<f64> {
    let l = points
        .iter()
        .map(|p| (p - center).norm())
        .fold(0.0, f64::max);
    let mut cols = Vec::new();
    for ((p, n), &soft) in points.iter().zip(normals).zip(soft) {
        let n = n.normalize();
        let a = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let t1 = n.cross(&a).normalize();
        let t2 = n.cross(&t1);
        let r = p - center;
        for j in 0..edges {
            let th = std::f64::consts::TAU * j as f64 / edges as f64;
            let f = n + mu * (th.cos() * t1 + th.sin() * t2);
            let t = r.cross(&f) / l;
            cols.push(Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z));
        }
        if soft {
            for sign in [1.0, -1.0] {
                let t = (r.cross(&n) + sign * mu * e * n) / l;
                cols.push(Vector6::new(n.x, n.y, n.z, t.x, t.y, t.z));
            }
        }
    }
    DMatrix::from_fn(6, cols.len(), |r, c| cols[c][r])
}

/// The contact points, the contact normals and the object centre of an
/// `analyze` report.
fn report_geometry(
    report: &serde_json::Value,
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vector3<f64>) {
    let c = &report["object_center"];
    let center = Vector3::new(
        c[0].as_f64().unwrap(),
        c[1].as_f64().unwrap(),
        c[2].as_f64().unwrap(),
    );
    (
        vec3s(&report["contact_points"]),
        vec3s(&report["contact_normals"]),
        center,
    )
}

fn vec3s(v: &serde_json::Value) -> Vec<Vector3<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// `analyze` evaluates ε with the scenario's μ and torsional coefficient (neither
/// at its default), 8 edges and the largest-contact-distance torque scale: its ε
/// equals a brute-force hull of wrenches built from the documented rule, for soft
/// and hard contacts, and the values it reports are the ones it used.
#[test]
fn analyze_epsilon_uses_the_scenarios_friction_and_torsion() {
    for (kind, mu, e) in [
        ("soft_finger", 0.35, 3.0),
        ("hard_finger", 0.8, 3.0),
        ("complete", 0.6, 0.5),
    ] {
        let mut j = common::tripod_json();
        for c in j["contacts"].as_array_mut().unwrap() {
            c["type"] = kind.into();
        }
        j["force"]["mu"] = mu.into();
        j["force"]["torsional_coefficient"] = e.into();
        let scenario = Scenario::from_json(&j.to_string()).unwrap();
        let report = graspkit::report::analyze::analyze(&scenario).unwrap();
        let fc = &report["ferrari_canny"];
        assert_eq!(fc["mu"].as_f64(), Some(mu));
        assert_eq!(fc["torsional_coefficient"].as_f64(), Some(e));
        assert_eq!(fc["edges"].as_u64(), Some(8));
        let (points, normals, center) = report_geometry(&report);
        let soft = vec![kind != "hard_finger"; points.len()];
        let w = documented_wrenches(&points, &normals, &soft, &center, mu, e);
        let brute = brute_force_epsilon(&w);
        let eps = fc["epsilon"].as_f64().unwrap();
        assert!(
            brute > 0.0,
            "{kind}: the tripod is force closure with μ = {mu}"
        );
        assert!(
            (eps - brute).abs() <= 1e-9 * brute,
            "{kind}, μ = {mu}, e = {e}: analyze ε = {eps}, documented rule ε = {brute}"
        );
        let l = fc["characteristic_length"].as_f64().unwrap();
        let l_ref = points
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max);
        assert!((l - l_ref).abs() <= 1e-12 * l_ref);
    }
}

/// `analyze` evaluates ε with the scenario's `ferrari_canny.edges` (here 5 and
/// 7, with a soft-finger tripod and a torsional coefficient): its ε equals the
/// brute-force hull of the documented rule's wrenches with as many edges, and
/// an edge count outside 3..=1000 is refused naming the field.
#[test]
fn analyze_epsilon_uses_the_scenarios_edges() {
    let mut seen = Vec::new();
    for edges in [5usize, 7] {
        let mut j = common::tripod_json();
        for c in j["contacts"].as_array_mut().unwrap() {
            c["type"] = "soft_finger".into();
        }
        j["force"]["mu"] = 0.4.into();
        j["force"]["torsional_coefficient"] = 2.5.into();
        j["ferrari_canny"] = serde_json::json!({ "edges": edges });
        let scenario = Scenario::from_json(&j.to_string()).unwrap();
        let report = graspkit::report::analyze::analyze(&scenario).unwrap();
        let fc = &report["ferrari_canny"];
        assert_eq!(fc["edges"].as_u64(), Some(edges as u64));
        let (points, normals, center) = report_geometry(&report);
        let soft = vec![true; points.len()];
        let w = documented_wrenches_with_edges(&points, &normals, &soft, &center, 0.4, 2.5, edges);
        assert_eq!(w.ncols(), points.len() * (edges + 2));
        let brute = brute_force_epsilon(&w);
        let eps = fc["epsilon"].as_f64().unwrap();
        assert!(brute > 0.0, "{edges} edges: force closure");
        assert!(
            (eps - brute).abs() <= 1e-9 * brute,
            "{edges} edges: analyze ε = {eps}, documented rule ε = {brute}"
        );
        seen.push(eps);
    }
    assert!(
        (seen[0] - seen[1]).abs() > 1e-6 * seen[1],
        "the edge count matters: {seen:?}"
    );
    for bad in [2usize, 1001] {
        let mut j = common::tripod_json();
        j["ferrari_canny"] = serde_json::json!({ "edges": bad });
        let scenario = Scenario::from_json(&j.to_string()).unwrap();
        let err = graspkit::report::analyze::analyze(&scenario)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ferrari_canny.edges") && err.contains("between 3 and 1000"),
            "{bad}: {err}"
        );
    }
    let mut j = common::tripod_json();
    j["ferrari_canny"] = serde_json::json!({ "edge": 5 });
    let err = Scenario::from_json(&j.to_string()).unwrap_err().to_string();
    assert!(err.contains("edge"), "{err}");
}

/// One grasp, one ε: the node's pipeline (SI, per-contact μ, the smallest used)
/// and `analyze` (mm, the same μ and the default torsional coefficient) give the
/// tripod with soft-finger contacts the same ε, and both equal the documented
/// rule's.
#[test]
fn node_and_analyze_give_one_grasp_one_epsilon() {
    use graspkit::stream::{ContactInput, ContactSetInput};
    let mut p = common::node_test_config().build_pipeline().unwrap();
    let contacts = ContactSetInput {
        contacts: ["thumb", "index", "middle"]
            .iter()
            .zip([0.9, 0.45, 0.7])
            .map(|(f, mu)| ContactInput {
                finger: (*f).into(),
                link: 3,
                alpha: 1.0,
                kind: ContactType::SoftFinger,
                mu,
                offset: [0.0; 3],
            })
            .collect(),
        object_center: None,
        normals: None,
    };
    p.set_contacts(&contacts).unwrap();
    let out = p.update();
    let node_eps = out
        .ferrari_canny
        .expect("evaluated at the first update")
        .epsilon;
    let mut j = common::tripod_json();
    for c in j["contacts"].as_array_mut().unwrap() {
        c["type"] = "soft_finger".into();
    }
    j["force"]["mu"] = 0.45.into();
    let report =
        graspkit::report::analyze::analyze(&Scenario::from_json(&j.to_string()).unwrap()).unwrap();
    let fc = &report["ferrari_canny"];
    assert_eq!(
        fc["torsional_coefficient"].as_f64(),
        Some(2.0),
        "2 mm, the node's default"
    );
    let eps = fc["epsilon"].as_f64().unwrap();
    assert!(eps > 0.0);
    assert!(
        (node_eps - eps).abs() <= 1e-9 * eps,
        "node ε {node_eps}, analyze ε {eps}"
    );
    let points = vec3s(&report["contact_points"]);
    let normals = vec3s(&report["contact_normals"]);
    let c = &report["object_center"];
    let center = Vector3::new(
        c[0].as_f64().unwrap(),
        c[1].as_f64().unwrap(),
        c[2].as_f64().unwrap(),
    );
    let w = documented_wrenches(&points, &normals, &[true; 3], &center, 0.45, 2.0);
    let brute = brute_force_epsilon(&w);
    assert!(
        (eps - brute).abs() <= 1e-9 * brute,
        "analyze ε {eps}, documented rule {brute}"
    );
}

/// A unit direction u orthogonal to every column of `w` (a left singular vector
/// of a zero singular value, from nalgebra's SVD of the 6 × 6 W Wᵀ): the set
/// spans less than R⁶, so the origin is not inside its hull.
fn null_direction(w: &DMatrix<f64>) -> Vector6<f64> {
    let m: Matrix6<f64> = Matrix6::from_iterator((w * w.transpose()).iter().copied());
    let eig = m.symmetric_eigen();
    let (k, smallest) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    assert!(
        *smallest <= 1e-12 * eig.eigenvalues.amax(),
        "the wrenches span R⁶: {}",
        eig.eigenvalues
    );
    eig.eigenvectors.column(k).into_owned()
}

/// Every column of `w` is orthogonal to `u`: the origin is on the boundary of
/// their hull (no force closure), shown without the library's search.
fn assert_in_hyperplane(w: &DMatrix<f64>, u: &Vector6<f64>, what: &str) {
    assert!(w.ncols() > 0);
    for c in 0..w.ncols() {
        let col: Vector6<f64> = w.fixed_view::<6, 1>(0, c).into();
        assert!(
            u.dot(&col).abs() <= 1e-9 * u.norm() * col.norm(),
            "{what}: wrench {c} has u·w = {}",
            u.dot(&col)
        );
    }
}

/// The node's ε with its own edge count (5) and torsional coefficient (3 mm),
/// neither the default, and per-contact μ (the smallest used) equals the
/// documented rule's on the contact points, normals and centre the node
/// publishes; hard contacts without friction, whose wrenches lie in a
/// hyperplane through the origin (found here), give ε = 0.
#[test]
fn node_epsilon_uses_its_edges_and_is_zero_without_force_closure() {
    use graspkit::stream::{ContactInput, ContactSetInput};
    let mut p = common::node_test_config().build_pipeline().unwrap();
    let mut settings = p.settings().clone();
    settings.epsilon_edges = 5;
    settings.torsional_coefficient = 0.003;
    p.set_settings(settings).unwrap();
    let set = |fingers: &[&str], mus: &[f64], kind: ContactType| ContactSetInput {
        contacts: fingers
            .iter()
            .zip(mus)
            .map(|(f, mu)| ContactInput {
                finger: (*f).into(),
                link: 3,
                alpha: 1.0,
                kind,
                mu: *mu,
                offset: [0.0; 3],
            })
            .collect(),
        object_center: None,
        normals: None,
    };
    let geometry = |out: &graspkit::stream::GraspOutput| {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let points: Vec<_> = out.contact_points.iter().map(v).collect();
        let normals: Vec<_> = out.contact_normals.iter().map(v).collect();
        (points, normals, v(&out.object_center))
    };
    p.set_contacts(&set(
        &["thumb", "index", "middle"],
        &[0.8, 0.6, 0.75],
        ContactType::SoftFinger,
    ))
    .unwrap();
    let out = p.update().clone();
    let eps = out
        .ferrari_canny
        .expect("evaluated at the first update")
        .epsilon;
    let (points, normals, center) = geometry(&out);
    assert_eq!(points.len(), 3);
    let w = documented_wrenches_with_edges(&points, &normals, &[true; 3], &center, 0.6, 0.003, 5);
    assert_eq!(w.ncols(), 3 * (5 + 2));
    let brute = brute_force_epsilon(&w);
    assert!(brute > 0.0, "the soft tripod is force closure");
    assert!(
        (eps - brute).abs() <= 1e-9 * brute,
        "node ε {eps}, documented rule (5 edges, e = 3 mm, μ = 0.6) {brute}"
    );
    // With 8 edges the rule gives another value: the edge count matters here.
    let eight = brute_force_epsilon(&documented_wrenches_with_edges(
        &points, &normals, &[true; 3], &center, 0.6, 0.003, 8,
    ));
    assert!((eight - brute).abs() > 1e-6 * brute, "{eight} vs {brute}");

    // Without friction the tripod's hard contacts push only along their normals:
    // three wrenches, which cannot span R⁶.
    let mut frictionless = p.settings().clone();
    frictionless.mu = 0.0;
    p.set_settings(frictionless).unwrap();
    p.set_contacts(&set(
        &["thumb", "index", "middle"],
        &[0.0; 3],
        ContactType::HardFinger,
    ))
    .unwrap();
    let out = p.update().clone();
    let fc = out.ferrari_canny.expect("evaluated at the first update");
    let (points, normals, center) = geometry(&out);
    assert_eq!(points.len(), 3);
    let w = documented_wrenches_with_edges(&points, &normals, &[false; 3], &center, 0.0, 0.0, 5);
    assert_in_hyperplane(&w, &null_direction(&w), "node, μ = 0");
    assert_eq!(fc.epsilon, 0.0, "no force closure");
}

/// `analyze` without force closure: the tripod's hard contacts with μ = 0 (not
/// the default) report ε = 0 and no force closure, where the documented rule's
/// wrenches (the three normals) lie in a hyperplane through the origin found
/// here by an eigen-decomposition.
#[test]
fn analyze_epsilon_is_zero_without_force_closure() {
    let mut j = common::tripod_json();
    j["force"]["mu"] = 0.0.into();
    let scenario = Scenario::from_json(&j.to_string()).unwrap();
    let report = graspkit::report::analyze::analyze(&scenario).unwrap();
    let fc = &report["ferrari_canny"];
    assert_eq!(fc["mu"].as_f64(), Some(0.0));
    let points = vec3s(&report["contact_points"]);
    let normals = vec3s(&report["contact_normals"]);
    assert_eq!(points.len(), 3);
    let c = &report["object_center"];
    let center = Vector3::new(
        c[0].as_f64().unwrap(),
        c[1].as_f64().unwrap(),
        c[2].as_f64().unwrap(),
    );
    let w = documented_wrenches(&points, &normals, &[false; 3], &center, 0.0, 0.0);
    assert_in_hyperplane(&w, &null_direction(&w), "analyze, μ = 0");
    assert_eq!(fc["epsilon"].as_f64(), Some(0.0));
    assert_eq!(fc["force_closure"].as_bool(), Some(false));
}
