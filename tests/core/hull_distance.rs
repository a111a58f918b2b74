//! The expanding polytope search (graspkit::quality::hull_distance) in floating point
//! against the same search in exact arithmetic (`HullDistance::exact`) and, with
//! the `qhull` feature, against the whole hull (Qhull, `wrench_space::hull_epsilon`):
//! random point clouds around and away from the origin, grasp wrench sets of random
//! contacts on a sphere, polytopes with a closed-form inradius, and inputs it must
//! refuse. tests/epsilon.rs checks the exact search against a brute-force hull.

use crate::{bench_grasp, common};
use graspkit::model::contact::ContactType;
#[cfg(feature = "qhull")]
use graspkit::quality::epsilon::hull_epsilon;
use graspkit::quality::epsilon::{
    epsilon, epsilon_with_path, primitive_wrenches, EpsilonPath, EpsilonSettings,
};
use graspkit::quality::hull_distance::{hull_distance, HullDistance};
use nalgebra::{DMatrix, Point3, Vector3, Vector6};

/// splitmix64: a seeded, dependency-free generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn unit3(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

/// The largest support value of the columns of `w` along `n`.
fn support(w: &DMatrix<f64>, n: &Vector6<f64>) -> f64 {
    w.column_iter().map(|c| n.dot(&c)).fold(f64::MIN, f64::max)
}

/// The exact search's ε (zero when the origin is not strictly inside) and normal,
/// checked against its certificate (its facet supports the set) and, with the
/// `qhull` feature, against Qhull's whole hull.
fn exact_reference(w: &DMatrix<f64>, what: &str) -> (f64, Vector6<f64>) {
    let (eps, dir) = match HullDistance::exact(w) {
        HullDistance::Inside {
            distance, normal, ..
        } => {
            assert!(distance > 0.0, "{what}: exact distance {distance}");
            assert!((normal.norm() - 1.0).abs() < 1e-12, "{what}");
            // Rounded from the exact plane: a few units in the last place.
            assert!(
                (support(w, &normal) - distance).abs() <= 1e-14 * w.amax(),
                "{what}: exact facet at {distance} not supporting ({})",
                support(w, &normal)
            );
            (distance, normal)
        }
        HullDistance::NotInside => (0.0, Vector6::zeros()),
        HullDistance::Undecided => panic!("{what}: the exact search is undecided"),
    };
    #[cfg(feature = "qhull")]
    {
        let (q, closure, qdir, _) = hull_epsilon(w).unwrap();
        // Qhull's facets move with its joggle (~1e-11 of the largest coordinate,
        // ten times more on each of its retries).
        assert!(
            (eps - q).abs() <= 1e-8 * w.amax(),
            "{what}: exact ε {eps}, Qhull ε {q}"
        );
        if eps > 1e-8 * w.amax() {
            assert!(closure, "{what}: exact ε {eps}, Qhull: no force closure");
            // The weakest direction is unique for generic sets.
            assert!(
                (dir - qdir).norm() < 1e-6,
                "{what}: normal {dir:?} vs Qhull {qdir:?}"
            );
        }
    }
    (eps, dir)
}

/// Compares the floating-point search with the exact one on one set; returns
/// (decided, inside).
fn agree(w: &DMatrix<f64>, what: &str) -> (bool, bool) {
    let (eps, dir) = exact_reference(w, what);
    let tol = 1e-12 * w.amax();
    match hull_distance(w) {
        HullDistance::Inside {
            distance, normal, ..
        } => {
            assert!(
                eps > 0.0,
                "{what}: search says inside, the exact search says not (ε {distance})"
            );
            // The search's certificate: its facet supports the set (distance is
            // the support value along its normal, an upper bound of ε) ...
            assert!(
                support(w, &normal) - distance <= tol,
                "{what}: facet at {distance} not supporting ({})",
                support(w, &normal)
            );
            // ... and no lower than any other upper bound, such as the support
            // along the exact nearest-facet normal.
            assert!(distance <= support(w, &dir) + tol, "{what}");
            // Its tolerance: a support gap of 1e-12 of the largest coordinate.
            assert!(
                (distance - eps).abs() <= 1e-10 * w.amax(),
                "{what}: search ε {distance}, exact ε {eps}"
            );
            assert!((normal.norm() - 1.0).abs() < 1e-12);
            assert!(
                (normal - dir).norm() < 1e-6,
                "{what}: normal {normal:?} vs exact {dir:?}"
            );
            (true, true)
        }
        HullDistance::NotInside => {
            assert!(
                eps <= 2.0 * tol,
                "{what}: search says outside, exact ε = {eps}"
            );
            (true, false)
        }
        HullDistance::Undecided => (false, eps > 0.0),
    }
}

#[test]
fn random_clouds_match_the_exact_search() {
    let mut rng = Rng(7);
    let (mut inside, mut outside, mut undecided) = (0, 0, 0);
    for case in 0..300 {
        let m = [7, 8, 12, 20, 40, 60][case % 6];
        // Offsets from zero to past the cloud's half-width: both outcomes.
        let shift = rng.uniform(0.0, 1.2);
        let scale = [1e-3, 1.0, 1e3][case % 3];
        let w = DMatrix::from_fn(6, m, |r, _| {
            scale * (rng.uniform(-1.0, 1.0) + if r == 0 { shift } else { 0.0 })
        });
        match agree(&w, &format!("cloud {case} (m = {m}, shift {shift:.2})")) {
            (true, true) => inside += 1,
            (true, false) => outside += 1,
            (false, _) => undecided += 1,
        }
    }
    eprintln!("clouds: {inside} inside, {outside} not, {undecided} undecided");
    assert_eq!(undecided, 0, "generic clouds must not need the fallback");
    assert!(
        inside >= 50 && outside >= 50,
        "{inside} inside, {outside} outside"
    );
}

#[test]
fn grasp_wrench_sets_match_the_exact_search() {
    // Contacts on a sphere of radius 40 (mm) with inward normals, 3–6 contacts,
    // hard and soft fingers, μ 0.2–1, 4–12 cone edges.
    let mut rng = Rng(11);
    let (mut inside, mut outside, mut undecided) = (0, 0, 0);
    // (search facets, whole hull facets) of force-closure grasps, with Qhull.
    #[cfg_attr(not(feature = "qhull"), allow(unused_mut))]
    let mut facets: Vec<(usize, usize)> = Vec::new();
    for case in 0..200 {
        let nc = 3 + case % 4;
        let centre = Point3::new(5.0, -3.0, 2.0);
        let mut points = Vec::new();
        let mut normals = Vec::new();
        let mut kinds = Vec::new();
        for i in 0..nc {
            let u = rng.unit3();
            points.push(centre + 40.0 * u);
            normals.push(-u);
            kinds.push(if (case + i) % 3 == 0 {
                ContactType::SoftFinger
            } else {
                ContactType::HardFinger
            });
        }
        let s = EpsilonSettings {
            mu: rng.uniform(0.2, 1.0),
            edges: 4 + case % 9,
            torsional: 2.0,
            ..Default::default()
        };
        let (w, _) = primitive_wrenches(&points, &normals, &kinds, &centre, &s).unwrap();
        let what = format!(
            "grasp {case} ({nc} contacts, μ {:.2}, {} edges)",
            s.mu, s.edges
        );
        match agree(&w, &what) {
            (true, true) => {
                inside += 1;
                #[cfg(feature = "qhull")]
                if let HullDistance::Inside { facets: f, .. } = hull_distance(&w) {
                    let (_, _, _, all) = hull_epsilon(&w).unwrap();
                    facets.push((f, all));
                }
            }
            (true, false) => outside += 1,
            (false, _) => undecided += 1,
        }
        // The public entry point gives the exact search's answer whichever path
        // it takes.
        let ((e, c, _, _), path) = epsilon_with_path(&w).unwrap();
        let (x, _) = exact_reference(&w, &what);
        assert_eq!(c, x > 0.0, "{what} ({path:?})");
        assert!((e - x).abs() <= 1e-10 * w.amax(), "{what}: {e} vs {x}");
    }
    eprintln!("grasps: {inside} force closure, {outside} not, {undecided} undecided");
    assert!(undecided <= 2, "{undecided} undecided grasps");
    assert!(
        inside >= 40 && outside >= 20,
        "{inside} inside, {outside} outside"
    );
    // The point of the search: it builds a fraction of the hull.
    if !facets.is_empty() {
        let built: usize = facets.iter().map(|f| f.0).sum();
        let whole: usize = facets.iter().map(|f| f.1).sum();
        eprintln!("search facets {built} vs whole hulls {whole}");
        assert!(
            built * 2 < whole,
            "search built {built} facets, hulls have {whole}"
        );
    }
}

#[test]
fn the_replay_benchmark_grasp_is_decided_along_its_trajectory() {
    // What the replay benchmark evaluates: 5 fingertips, μ = 0.5, 8 edges, at 101
    // configurations from open to closed. The search must decide each one itself.
    let mut t = bench_grasp::Trajectory::new();
    let s = EpsilonSettings::default();
    let mut closures = 0;
    for i in 0..101 {
        let (model, ws) = t.set(i, 101);
        let kinds: Vec<ContactType> = model.contacts.iter().map(|c| c.kind).collect();
        let g = &ws.grasp;
        let (w, _) = primitive_wrenches(
            &g.contact_points,
            &g.contact_normals,
            &kinds,
            &g.object_center,
            &s,
        )
        .unwrap();
        let (decided, inside) = agree(&w, &format!("configuration {i}"));
        assert!(decided, "configuration {i} needed the fallback");
        closures += inside as usize;
    }
    assert!(closures > 50, "{closures} force-closure configurations");
}

#[test]
fn closed_form_polytopes() {
    // Cross-polytope ±a eₖ: inradius a/√6.
    let a = 2.5;
    let cross = common::cross_polytope(&[a; 6]);
    match hull_distance(&cross) {
        HullDistance::Inside { distance, .. } => {
            assert!((distance - a / 6f64.sqrt()).abs() < 1e-12 * a, "{distance}")
        }
        other => panic!("cross-polytope: {other:?}"),
    }
    // Hypercube [−1, 1]⁶: 64 vertices, 32 on each facet, so every simplex the
    // search builds on a facet lies flat against its neighbours. Inradius 1.
    let cube = common::hypercube();
    match hull_distance(&cube) {
        HullDistance::Inside { distance, .. } => assert!((distance - 1.0).abs() < 1e-12),
        other => panic!("cube: {other:?}"),
    }
    let (e, closure, _, _) = epsilon(&cube).unwrap();
    assert!(closure && (e - 1.0).abs() < 1e-9, "{e}");
    // The cube shifted by 1.5 along x: the origin is outside.
    let shifted = cube.map_with_location(|r, _, v| if r == 0 { v + 1.5 } else { v });
    assert!(matches!(
        hull_distance(&shifted),
        HullDistance::NotInside | HullDistance::Undecided
    ));
    assert_eq!(epsilon(&shifted).unwrap().0, 0.0);
    // Shifted by exactly 1: the origin is on a facet, not strictly inside.
    let touching = cube.map_with_location(|r, _, v| if r == 0 { v + 1.0 } else { v });
    assert!(!matches!(
        hull_distance(&touching),
        HullDistance::Inside { .. }
    ));
    assert!(!epsilon(&touching).unwrap().1);

    // The exact search on the same sets: the closed forms to rounding, and the
    // origin on a facet exactly not inside.
    let exact = |w: &DMatrix<f64>| match HullDistance::exact(w) {
        HullDistance::Inside { distance, .. } => distance,
        HullDistance::NotInside => 0.0,
        HullDistance::Undecided => panic!("undecided"),
    };
    assert!((exact(&cross) - a / 6f64.sqrt()).abs() < 1e-15 * a);
    assert!((exact(&cube) - 1.0).abs() < 1e-15);
    assert_eq!(HullDistance::exact(&shifted), HullDistance::NotInside);
    assert_eq!(HullDistance::exact(&touching), HullDistance::NotInside);
    // Every vertex twice and the centre of every facet: coplanar and coincident
    // points change nothing.
    let mut crowded = DMatrix::zeros(6, 140);
    for c in 0..128 {
        crowded.set_column(c, &cube.column(c % 64));
    }
    for k in 0..12 {
        crowded[(k / 2, 128 + k)] = if k % 2 == 0 { 1.0 } else { -1.0 };
    }
    assert!((exact(&crowded) - 1.0).abs() < 1e-15);
    let (e, closure, _, _) = epsilon(&crowded).unwrap();
    assert!(closure && (e - 1.0).abs() < 1e-12, "{e}");
}

#[test]
fn a_thin_cross_polytope_is_exact() {
    // Semi-axes aₖ, the last 1e-11 of the others: the facets Σ ±xₖ/aₖ = 1 are
    // at 1/√(Σ 1/aₖ²) ≈ 1e-11, far below what the floating-point search resolves
    // (its simplex is flat beyond round-off; ε calls this set flat).
    let axes: [f64; 6] = [1.0, 0.75, 2.0, 1.25, 0.5, 1e-11];
    let thin = common::cross_polytope(&axes);
    let want = 1.0 / axes.iter().map(|a| a.powi(-2)).sum::<f64>().sqrt();
    assert_eq!(hull_distance(&thin), HullDistance::Undecided);
    match HullDistance::exact(&thin) {
        HullDistance::Inside {
            distance, normal, ..
        } => {
            assert!(
                (distance - want).abs() < 1e-15 * want,
                "{distance} vs {want}"
            );
            assert!(normal[5].abs() > 1.0 - 1e-15, "{normal:?}");
        }
        other => panic!("thin cross-polytope: {other:?}"),
    }
    // Moved by 2e-11 along its thin axis, the origin is outside.
    let moved = thin.map_with_location(|r, _, v| if r == 5 { v + 2e-11 } else { v });
    assert_eq!(HullDistance::exact(&moved), HullDistance::NotInside);
}

#[test]
fn epsilon_decides_what_the_floating_point_search_leaves_undecided() {
    // A cross-polytope with a 2e-9 semi-axis spans R⁶ (ε's rank test passes) but
    // is too thin for the floating-point search: ε comes from the exact search,
    // the closed form to rounding.
    let axes: [f64; 6] = [1.0, 0.75, 2.0, 1.25, 0.5, 2e-9];
    let thin = common::cross_polytope(&axes);
    let want = 1.0 / axes.iter().map(|a| a.powi(-2)).sum::<f64>().sqrt();
    assert_eq!(hull_distance(&thin), HullDistance::Undecided);
    let ((e, closure, dir, _), path) = epsilon_with_path(&thin).unwrap();
    assert_eq!(path, EpsilonPath::Exact);
    assert!(closure && (e - want).abs() < 1e-15 * want, "{e} vs {want}");
    assert!((support(&thin, &dir) - e).abs() < 1e-15 * thin.amax());
    // Points within 1e-12 of the hyperplane x₆ = 1: they span R⁶ but are flat to
    // the floating-point search; the origin is outside.
    let mut rng = Rng(17);
    let flat = DMatrix::from_fn(6, 20, |r, _| {
        if r == 5 {
            1.0 + 1e-12 * rng.uniform(-1.0, 1.0)
        } else {
            rng.uniform(-1.0, 1.0)
        }
    });
    assert_eq!(hull_distance(&flat), HullDistance::Undecided);
    assert_eq!(
        epsilon_with_path(&flat).unwrap(),
        ((0.0, false, Vector6::zeros(), 0), EpsilonPath::Exact)
    );
}

#[test]
fn flat_short_and_non_finite_sets_are_refused() {
    let mut rng = Rng(3);
    // Rank 5: every point has a zero last coordinate.
    let flat = DMatrix::from_fn(
        6,
        20,
        |r, _| if r == 5 { 0.0 } else { rng.uniform(-1.0, 1.0) },
    );
    assert_eq!(hull_distance(&flat), HullDistance::Undecided);
    assert_eq!(epsilon(&flat).unwrap().0, 0.0);
    let short = DMatrix::from_fn(6, 6, |_, _| rng.uniform(-1.0, 1.0));
    assert_eq!(hull_distance(&short), HullDistance::Undecided);
    let wrong_rows = DMatrix::from_fn(5, 20, |_, _| rng.uniform(-1.0, 1.0));
    assert_eq!(hull_distance(&wrong_rows), HullDistance::Undecided);
    let mut nan = DMatrix::from_fn(6, 20, |_, _| rng.uniform(-1.0, 1.0));
    nan[(2, 7)] = f64::NAN;
    assert_eq!(hull_distance(&nan), HullDistance::Undecided);
    let zero = DMatrix::zeros(6, 20);
    assert_eq!(hull_distance(&zero), HullDistance::Undecided);
    // The exact search decides flat and short sets (the origin is not strictly
    // inside) and refuses only malformed input.
    assert_eq!(HullDistance::exact(&flat), HullDistance::NotInside);
    assert_eq!(HullDistance::exact(&short), HullDistance::NotInside);
    assert_eq!(HullDistance::exact(&zero), HullDistance::NotInside);
    assert_eq!(HullDistance::exact(&wrong_rows), HullDistance::Undecided);
    assert_eq!(HullDistance::exact(&nan), HullDistance::Undecided);
}
