//! Synergy mapping (graspkit::mapping): the minimum enclosing sphere against brute
//! force over every support set, S_r of SynGrasp's SGmappingExample against an
//! independent computation by the formula (finite-difference Jacobians, normal
//! equations, LU), the mapped synergies moving the robot's virtual sphere as the
//! human's up to k, the transformation variant, bad input, and the command line
//! (`--out` loads as the synergies of a scenario and of the node).

use crate::common;
use graspkit::formats::builtin;
use graspkit::mapping::{
    map_synergies, min_bounding_sphere, reference_jacobian, MappingMethod, MappingSettings,
    MappingSide, ReferencePoint,
};
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::GraspError;
use nalgebra::{DMatrix, DVector, Matrix3, Point3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

// The issue's example posture exactly as typed on the command line (π/4, π/3
// rounded), so that the library and the CLI see the same numbers.
#[allow(clippy::approx_constant)]
const ROBOT_Q: [f64; 9] = [
    0.7854, 1.0472, 1.0472, 0.7854, 1.0472, 1.0472, 0.7854, 1.0472, 1.0472,
];

// ---------------------------------------------------------------- brute force

/// The smallest sphere with all of `s` on its boundary, or None if degenerate.
fn circumsphere(s: &[Point3<f64>]) -> Option<(Point3<f64>, f64)> {
    match s.len() {
        1 => Some((s[0], 0.0)),
        2 => {
            let c = Point3::from((s[0].coords + s[1].coords) / 2.0);
            Some((c, (s[0] - c).norm()))
        }
        3 => {
            let (u, v) = (s[1] - s[0], s[2] - s[0]);
            let w = u.cross(&v);
            if w.norm_squared() <= 1e-20 * u.norm_squared() * v.norm_squared() {
                return None;
            }
            let c = s[0]
                + (v.cross(&w) * u.norm_squared() + w.cross(&u) * v.norm_squared())
                    / (2.0 * w.norm_squared());
            Some((c, (s[0] - c).norm()))
        }
        4 => {
            let (u, v, w) = (s[1] - s[0], s[2] - s[0], s[3] - s[0]);
            let m = Matrix3::from_rows(&[u.transpose(), v.transpose(), w.transpose()]);
            if m.determinant().abs() <= 1e-12 * u.norm() * v.norm() * w.norm() {
                return None;
            }
            let rhs = Vector3::new(u.norm_squared(), v.norm_squared(), w.norm_squared()) / 2.0;
            let x = m.lu().solve(&rhs)?;
            Some((s[0] + x, x.norm()))
        }
        _ => unreachable!(),
    }
}

/// Minimum enclosing sphere by brute force over every support set of 1–4 points.
fn brute_force_sphere(pts: &[Point3<f64>]) -> (Point3<f64>, f64) {
    let n = pts.len();
    let scale = pts
        .iter()
        .map(|p| (p - pts[0]).norm())
        .fold(1e-300, f64::max);
    let mut best: Option<(Point3<f64>, f64)> = None;
    let mut consider = |idx: &[usize]| {
        let s: Vec<Point3<f64>> = idx.iter().map(|&i| pts[i]).collect();
        if let Some((c, r)) = circumsphere(&s) {
            if pts.iter().all(|p| (p - c).norm() <= r + 1e-10 * scale)
                && best.is_none_or(|(_, rb)| r < rb)
            {
                best = Some((c, r));
            }
        }
    };
    for a in 0..n {
        consider(&[a]);
        for b in a + 1..n {
            consider(&[a, b]);
            for c in b + 1..n {
                consider(&[a, b, c]);
                for d in c + 1..n {
                    consider(&[a, b, c, d]);
                }
            }
        }
    }
    best.expect("some support set encloses every point")
}

fn random_point(rng: &mut StdRng, scale: f64) -> Point3<f64> {
    Point3::new(
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
    )
}

fn check_sphere(pts: &[Point3<f64>], what: &str) {
    let s = min_bounding_sphere(pts).unwrap();
    let (cb, rb) = brute_force_sphere(pts);
    let scale = pts
        .iter()
        .map(|p| (p - pts[0]).norm())
        .fold(1e-300, f64::max);
    assert!(
        (s.radius - rb).abs() <= 1e-9 * scale,
        "{what}: radius {} vs brute force {rb}",
        s.radius
    );
    assert!(
        (s.center - cb).norm() <= 1e-5 * scale,
        "{what}: centre {:?} vs brute force {cb:?}",
        s.center
    );
    for (i, p) in pts.iter().enumerate() {
        assert!(
            (p - s.center).norm() <= s.radius * (1.0 + 1e-12),
            "{what}: point {i} outside"
        );
    }
    assert!((1..=4).contains(&s.support.len()), "{what}");
    for &i in &s.support {
        assert!(
            ((pts[i] - s.center).norm() - s.radius).abs() <= 1e-9 * scale,
            "{what}: support point {i} is not on the boundary"
        );
    }
}

#[test]
fn sphere_matches_brute_force_on_random_sets() {
    let mut rng = StdRng::seed_from_u64(8);
    for trial in 0..400 {
        let n = 1 + trial % 12;
        let scale = [1e-3, 1.0, 80.0][trial % 3];
        let pts: Vec<_> = (0..n).map(|_| random_point(&mut rng, scale)).collect();
        check_sphere(&pts, &format!("random set {trial} (n = {n})"));
    }
}

#[test]
fn sphere_matches_brute_force_on_degenerate_sets() {
    let mut rng = StdRng::seed_from_u64(88);
    for trial in 0..150 {
        let n = 2 + trial % 10;
        let kind = trial % 6;
        let mut pts: Vec<Point3<f64>> = match kind {
            // Coplanar (z = 0 exactly).
            0 => (0..n)
                .map(|_| {
                    Point3::new(
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-5.0..5.0),
                        0.0,
                    )
                })
                .collect(),
            // Collinear.
            1 => {
                let (a, d) = (
                    random_point(&mut rng, 3.0),
                    random_point(&mut rng, 1.0).coords,
                );
                (0..n)
                    .map(|_| a + d * rng.random_range(-4.0..4.0))
                    .collect()
            }
            // Cocircular, in a tilted plane.
            2 => {
                let c = random_point(&mut rng, 2.0);
                let (u, w) = (
                    Vector3::new(1.0, 2.0, 0.5).normalize(),
                    Vector3::new(-2.0, 1.0, 0.0).normalize(),
                );
                (0..n)
                    .map(|_| {
                        let t: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        c + (u * t.cos() + w * t.sin()) * 3.0
                    })
                    .collect()
            }
            // Cospherical.
            3 => {
                let c = random_point(&mut rng, 2.0);
                (0..n)
                    .map(|_| c + random_point(&mut rng, 1.0).coords.normalize() * 2.5)
                    .collect()
            }
            // Integer grid: many ties and coplanar quadruples.
            4 => (0..n)
                .map(|_| {
                    Point3::new(
                        rng.random_range(0..3) as f64,
                        rng.random_range(0..3) as f64,
                        rng.random_range(0..2) as f64,
                    )
                })
                .collect(),
            // Duplicates of few distinct points.
            _ => {
                let base: Vec<_> = (0..3).map(|_| random_point(&mut rng, 1.0)).collect();
                (0..n)
                    .map(|i| base[i % base.len().min(1 + trial % 3)])
                    .collect()
            }
        };
        // The square and cube corners: maximally cocircular / cospherical.
        if trial == 0 {
            pts = vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(1.0, 1.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
            ];
        }
        if trial == 1 {
            pts = (0..8)
                .map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
                .collect();
        }
        check_sphere(
            &pts,
            &format!("degenerate set {trial} (kind {kind}, n = {n})"),
        );
    }
}

// ------------------------------------------------------- the issue's example

struct Hands {
    human: graspkit::model::hand::HandModel,
    robot: graspkit::model::hand::HandModel,
    q_h: Vec<f64>,
    s_h: DMatrix<f64>,
}

fn hands() -> Hands {
    let syn = builtin::synergies("santello")
        .unwrap()
        .synergies(None)
        .unwrap();
    Hands {
        human: builtin::hand("paradigmatic").unwrap(),
        robot: builtin::hand("modular").unwrap(),
        q_h: syn.q0.iter().copied().collect(),
        s_h: syn.s().clone(),
    }
}

fn tips(hand: &graspkit::model::hand::HandModel, q: &[f64]) -> Vec<Point3<f64>> {
    let mut d = HandData::new(hand);
    forward_kinematics(hand, &mut d, q).unwrap();
    d.fingertips.clone()
}

fn stack(p: &[Point3<f64>]) -> DVector<f64> {
    DVector::from_iterator(3 * p.len(), p.iter().flat_map(|p| [p.x, p.y, p.z]))
}

/// Central-difference Jacobian of the fingertips.
fn fd_jacobian(hand: &graspkit::model::hand::HandModel, q: &[f64]) -> DMatrix<f64> {
    let n = hand.fingers.len();
    let h = 1e-6;
    let mut j = DMatrix::zeros(3 * n, q.len());
    for k in 0..q.len() {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[k] += h;
        qm[k] -= h;
        let d = (stack(&tips(hand, &qp)) - stack(&tips(hand, &qm))) / (2.0 * h);
        j.set_column(k, &d);
    }
    j
}

/// Fingertip velocity along joint direction `dq`, by central differences.
fn fd_velocity(
    hand: &graspkit::model::hand::HandModel,
    q: &[f64],
    dq: &DVector<f64>,
) -> DVector<f64> {
    let h = 1e-6;
    let qp: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + h * b).collect();
    let qm: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a - h * b).collect();
    (stack(&tips(hand, &qp)) - stack(&tips(hand, &qm))) / (2.0 * h)
}

/// A by its definition, written out per entry.
fn a_matrix(p: &[Point3<f64>], o: &Point3<f64>) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(3 * p.len(), 7);
    for (i, p) in p.iter().enumerate() {
        let d = p - o;
        // ṗ = v + ω × d + ρ d; ω × d = (ωy dz − ωz dy, ωz dx − ωx dz, ωx dy − ωy dx)
        let rows = [
            [1.0, 0.0, 0.0, 0.0, d.z, -d.y, d.x],
            [0.0, 1.0, 0.0, -d.z, 0.0, d.x, d.y],
            [0.0, 0.0, 1.0, d.y, -d.x, 0.0, d.z],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                a[(3 * i + r, c)] = *v;
            }
        }
    }
    a
}

/// B by its definition: ṗ = ḋ + Ṁ d, parameters (ḋ, Ṁ column-major).
fn b_matrix(p: &[Point3<f64>], o: &Point3<f64>) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(3 * p.len(), 12);
    for (i, p) in p.iter().enumerate() {
        let d = p - o;
        for r in 0..3 {
            b[(3 * i + r, r)] = 1.0;
            for c in 0..3 {
                // Ṁ[r][c] multiplies d[c]; its parameter index is 3 + 3c + r.
                b[(3 * i + r, 3 + 3 * c + r)] = d[c];
            }
        }
    }
    b
}

/// Left inverse of a full-column-rank matrix by the normal equations.
fn left_inverse(a: &DMatrix<f64>) -> DMatrix<f64> {
    (a.transpose() * a)
        .lu()
        .try_inverse()
        .expect("full column rank")
        * a.transpose()
}

fn settings(method: MappingMethod) -> MappingSettings {
    MappingSettings {
        method,
        ..Default::default()
    }
}

fn run(h: &Hands, method: MappingMethod) -> graspkit::mapping::SynergyMapping {
    run_on(h, &h.robot, &ROBOT_Q, method)
}

/// DLR Hand II at 0.4 rad in every joint: its fingertip Jacobian has full row
/// rank, so the robot realises the target fingertip velocities exactly (the
/// modular hand's fingers are planar: rank 6 of 9).
fn dlr() -> (graspkit::model::hand::HandModel, Vec<f64>) {
    let hand = builtin::hand("dlr_ii").unwrap();
    let q = vec![0.4; hand.nq];
    (hand, q)
}

fn run_on(
    h: &Hands,
    robot: &graspkit::model::hand::HandModel,
    q_r: &[f64],
    method: MappingMethod,
) -> graspkit::mapping::SynergyMapping {
    let (ph, pr) = (
        ReferencePoint::fingertips(&h.human),
        ReferencePoint::fingertips(robot),
    );
    map_synergies(
        &MappingSide {
            hand: &h.human,
            q: &h.q_h,
            reference_points: &ph,
        },
        &h.s_h,
        &MappingSide {
            hand: robot,
            q: q_r,
            reference_points: &pr,
        },
        &settings(method),
    )
    .unwrap()
}

/// Pseudo-inverse by nalgebra's SVD, checked against the Penrose conditions (the
/// library uses its own checked SVD; nalgebra#1172).
fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    let smax = m.clone().svd(false, false).singular_values.max();
    let pi = m.clone().pseudo_inverse(1e-6 * smax).unwrap();
    assert!((m * &pi * m - m).amax() < 1e-9 * m.amax());
    assert!((&pi * m * &pi - &pi).amax() < 1e-9 * pi.amax());
    assert!(((m * &pi).transpose() - m * &pi).amax() < 1e-9);
    assert!(((&pi * m).transpose() - &pi * m).amax() < 1e-9);
    pi
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

#[test]
fn example_matches_the_formula_computed_independently() {
    let h = hands();
    for method in [MappingMethod::Sphere, MappingMethod::Transformation] {
        let m = run(&h, method);
        let (p_h, p_r) = (tips(&h.human, &h.q_h), tips(&h.robot, &ROBOT_Q));
        let (c_h, r_h) = brute_force_sphere(&p_h);
        let (c_r, r_r) = brute_force_sphere(&p_r);
        assert!((m.human.sphere.radius - r_h).abs() < 1e-9 * r_h);
        assert!((m.robot.sphere.radius - r_r).abs() < 1e-9 * r_r);
        assert!((m.human.sphere.center - c_h).norm() < 1e-6 * r_h);
        assert!((m.robot.sphere.center - c_r).norm() < 1e-6 * r_r);
        let k = r_r / r_h;
        assert!((m.scale - k).abs() < 1e-9 * k);
        let (a_h, a_r, kc) = match method {
            MappingMethod::Sphere => {
                let mut kc = DMatrix::identity(7, 7);
                for i in 0..3 {
                    kc[(i, i)] = k;
                }
                (a_matrix(&p_h, &c_h), a_matrix(&p_r, &c_r), kc)
            }
            MappingMethod::Transformation => {
                let mut kt = DMatrix::identity(12, 12);
                for i in 0..3 {
                    kt[(i, i)] = k;
                }
                (b_matrix(&p_h, &c_h), b_matrix(&p_r, &c_r), kt)
            }
        };
        let j_h = fd_jacobian(&h.human, &h.q_h);
        let j_r = fd_jacobian(&h.robot, &ROBOT_Q);
        assert_eq!(j_r.shape(), (9, 9));
        let target = &a_r * &kc * left_inverse(&a_h) * &j_h * &h.s_h;
        let s_r = pinv(&j_r) * &target;
        assert_eq!(m.s_r.shape(), (9, 15));
        let e = rel(&m.s_r, &s_r);
        assert!(
            e < 1e-6,
            "{method:?}: S_r differs from the formula by {e:e} (relative)"
        );
        // The modular hand's fingers are planar: J_r has rank 6, and the robot
        // fingertips move by the least-squares approximation of the target.
        assert_eq!(m.robot_jacobian_rank, 6);
        let achieved = &j_r * &s_r;
        let residual = (&achieved - &target).norm() / target.norm();
        assert!(
            (m.tracking_residual - residual).abs() < 1e-6,
            "{} vs {residual}",
            m.tracking_residual
        );
        assert!(
            (j_r.transpose() * (&achieved - &target)).amax() < 1e-6 * target.amax() * j_r.amax()
        );
        assert!(m.human_fit_residual > 0.0 && m.human_fit_residual < 1.0);
        // The library's Jacobian is the finite-difference one.
        assert!(rel(&m.human.jacobian, &j_h) < 1e-7);
    }
}

#[test]
fn mapped_synergies_move_and_scale_the_robot_sphere_as_the_human_one() {
    let h = hands();
    let (robot, q_r) = dlr();
    let m = run_on(&h, &robot, &q_r, MappingMethod::Sphere);
    assert_eq!(m.robot_jacobian_rank, 15);
    assert!(m.tracking_residual < 1e-10, "{}", m.tracking_residual);
    let k = m.scale;
    let (p_h, p_r) = (tips(&h.human, &h.q_h), tips(&robot, &q_r));
    let (c_h, r_h) = (m.human.sphere.center, m.human.sphere.radius);
    let (c_r, r_r) = (m.robot.sphere.center, m.robot.sphere.radius);
    let a_h_inv = left_inverse(&a_matrix(&p_h, &c_h));
    let a_r = a_matrix(&p_r, &c_r);
    let a_r_inv = left_inverse(&a_r);
    for syn in 0..6 {
        // Activate synergy `syn` on both hands.
        let dq_h = h.s_h.column(syn).into_owned();
        let dq_r = m.s_r.column(syn).into_owned();
        let th_h = &a_h_inv * fd_velocity(&h.human, &h.q_h, &dq_h);
        let v_r = fd_velocity(&robot, &q_r, &dq_r);
        let th_r = &a_r_inv * &v_r;
        let scale = th_h.amax().max(1e-12);
        // Centre velocity ×k, angular velocity equal, relative radius rate equal.
        for i in 0..3 {
            assert!(
                (th_r[i] - k * th_h[i]).abs() < 1e-6 * k * scale,
                "synergy {syn}: ȯ[{i}]"
            );
            assert!(
                (th_r[3 + i] - th_h[3 + i]).abs() < 1e-6 * scale,
                "synergy {syn}: ω[{i}]"
            );
        }
        assert!(
            (th_r[6] - th_h[6]).abs() < 1e-6 * scale,
            "synergy {syn}: ṙ/r"
        );
        // The robot's points move exactly with that sphere motion.
        let n = v_r.len();
        assert!(
            rel(
                &DMatrix::from_column_slice(n, 1, (&a_r * &th_r).as_slice()),
                &DMatrix::from_column_slice(n, 1, v_r.as_slice())
            ) < 1e-6
        );
        // The library's human object motion is the finite-difference one.
        let lib = m.human_object_motion.column(syn);
        assert!((lib - &th_h).amax() < 1e-6 * scale, "synergy {syn}");
        // The robot's actual minimum enclosing sphere (recomputed after the move)
        // moves at k ȯ_h and grows at k ṙ_h = k (ṙ/r)_h r_h.
        let eps = 1e-6;
        let sphere_at = |t: f64| {
            let q: Vec<f64> = q_r
                .iter()
                .zip(dq_r.iter())
                .map(|(a, b)| a + t * b)
                .collect();
            min_bounding_sphere(&tips(&robot, &q)).unwrap()
        };
        let (sp, sm) = (sphere_at(eps), sphere_at(-eps));
        let c_dot = (sp.center - sm.center) / (2.0 * eps);
        let r_dot = (sp.radius - sm.radius) / (2.0 * eps);
        let v_scale = k * scale * r_h;
        for i in 0..3 {
            assert!(
                (c_dot[i] - k * th_h[i]).abs() < 1e-5 * v_scale.max(k * scale),
                "synergy {syn}: sphere centre velocity {i}: {} vs {}",
                c_dot[i],
                k * th_h[i]
            );
        }
        assert!(
            (r_dot - k * th_h[6] * r_h).abs() < 1e-5 * v_scale,
            "synergy {syn}: radius rate {r_dot} vs {}",
            k * th_h[6] * r_h
        );
        assert!((r_dot - th_h[6] * r_r).abs() < 1e-5 * v_scale);
    }
}

#[test]
fn transformation_variant_imposes_the_human_transformation_on_the_robot() {
    let h = hands();
    let (robot, q_r) = dlr();
    let m = run_on(&h, &robot, &q_r, MappingMethod::Transformation);
    assert!(m.tracking_residual < 1e-10, "{}", m.tracking_residual);
    let k = m.scale;
    let (p_h, p_r) = (tips(&h.human, &h.q_h), tips(&robot, &q_r));
    let (c_h, c_r) = (m.human.sphere.center, m.robot.sphere.center);
    let b_h_inv = left_inverse(&b_matrix(&p_h, &c_h));
    for syn in 0..6 {
        let phi = &b_h_inv * fd_velocity(&h.human, &h.q_h, &h.s_h.column(syn).into_owned());
        let d_dot = Vector3::new(phi[0], phi[1], phi[2]);
        let m_dot = Matrix3::from_column_slice(&phi.as_slice()[3..12]);
        let v_r = fd_velocity(&robot, &q_r, &m.s_r.column(syn).into_owned());
        let scale = v_r.amax().max(1e-9);
        for (i, p) in p_r.iter().enumerate() {
            let expected = d_dot * k + m_dot * (p - c_r);
            for a in 0..3 {
                assert!(
                    (v_r[3 * i + a] - expected[a]).abs() < 1e-6 * scale,
                    "synergy {syn}, point {i}: {} vs {}",
                    v_r[3 * i + a],
                    expected[a]
                );
            }
        }
    }
    // Where the human motion is a similarity, both methods agree; the sphere's
    // least-squares fit is the transformation's fit restricted to similarities, so
    // the two S_r differ only by the non-similar part of the human motion.
    let ms = run_on(&h, &robot, &q_r, MappingMethod::Sphere);
    assert!(
        rel(&m.s_r, &ms.s_r) > 1e-6,
        "the methods should differ on a real hand"
    );
}

#[test]
fn reference_jacobian_is_the_hand_jacobian_of_hard_contacts() {
    use graspkit::model::contact::{Contact, ContactType};
    use graspkit::model::grasp::{
        update_geometry, GraspData, GraspModel, ObjectSpec, StiffnessSpec,
    };
    let h = hands();
    let pts = [
        ReferencePoint {
            finger: 0,
            link: 3,
            alpha: 1.0,
        },
        ReferencePoint {
            finger: 1,
            link: 2,
            alpha: 0.4,
        },
        ReferencePoint {
            finger: 3,
            link: 1,
            alpha: 0.7,
        },
    ];
    let contacts: Vec<Contact> = pts
        .iter()
        .map(|r| Contact::on_link(r.finger, r.link, r.alpha, ContactType::HardFinger))
        .collect();
    let model = GraspModel::new(
        h.human.clone(),
        graspkit::model::synergy::Synergies::identity(DVector::from_vec(h.q_h.clone())),
        contacts,
        ObjectSpec::default(),
        &StiffnessSpec::default(),
    )
    .unwrap();
    let mut data = GraspData::new(&model);
    update_geometry(&model, &mut data, &h.q_h).unwrap();
    let j = reference_jacobian(&h.human, &data.kin, &pts);
    assert!((j - &data.j).amax() < 1e-12);
}

// ------------------------------------------------------------------ bad input

fn mapping_err(
    h: &Hands,
    q_h: &[f64],
    pts_h: &[ReferencePoint],
    q_r: &[f64],
    pts_r: &[ReferencePoint],
    method: MappingMethod,
) -> GraspError {
    map_synergies(
        &MappingSide {
            hand: &h.human,
            q: q_h,
            reference_points: pts_h,
        },
        &h.s_h,
        &MappingSide {
            hand: &h.robot,
            q: q_r,
            reference_points: pts_r,
        },
        &settings(method),
    )
    .unwrap_err()
}

#[test]
fn bad_input_gives_errors_naming_the_field() {
    let h = hands();
    let tips_h = ReferencePoint::fingertips(&h.human);
    let tips_r = ReferencePoint::fingertips(&h.robot);
    let sphere = MappingMethod::Sphere;
    let field = |e: &GraspError| e.field().unwrap_or_default();
    // Wrong q length.
    let e = mapping_err(&h, &h.q_h, &tips_h, &ROBOT_Q[..8], &tips_r, sphere);
    assert_eq!(field(&e), "robot.q");
    assert!(e.to_string().contains("9 joints, q has 8"), "{e}");
    let e = mapping_err(&h, &h.q_h[..3], &tips_h, &ROBOT_Q, &tips_r, sphere);
    assert_eq!(field(&e), "human.q");
    let mut q_nan = ROBOT_Q.to_vec();
    q_nan[4] = f64::NAN;
    assert_eq!(
        field(&mapping_err(&h, &h.q_h, &tips_h, &q_nan, &tips_r, sphere)),
        "robot.q[4]"
    );
    // Reference points outside the hand.
    let bad = [ReferencePoint {
        finger: 7,
        link: 0,
        alpha: 1.0,
    }];
    let e = mapping_err(&h, &h.q_h, &bad, &ROBOT_Q, &tips_r, sphere);
    assert_eq!(field(&e), "human.reference_points[0].finger");
    let bad = [
        tips_r[0],
        ReferencePoint {
            finger: 1,
            link: 3,
            alpha: 1.0,
        },
    ];
    let e = mapping_err(&h, &h.q_h, &tips_h, &ROBOT_Q, &bad, sphere);
    assert_eq!(field(&e), "robot.reference_points[1].link");
    let bad = [
        tips_r[0],
        ReferencePoint {
            finger: 1,
            link: 2,
            alpha: 1.5,
        },
    ];
    let e = mapping_err(&h, &h.q_h, &tips_h, &ROBOT_Q, &bad, sphere);
    assert_eq!(field(&e), "robot.reference_points[1].alpha");
    // Too few reference points.
    let e = mapping_err(&h, &h.q_h, &tips_h[..1], &ROBOT_Q, &tips_r, sphere);
    assert_eq!(field(&e), "human.reference_points");
    assert!(e.to_string().contains("at least 2"), "{e}");
    let e = mapping_err(&h, &h.q_h, &tips_h[..2], &ROBOT_Q, &tips_r, sphere);
    assert_eq!(field(&e), "human.reference_points");
    assert!(
        e.to_string().contains("at least 3 points not on one line"),
        "{e}"
    );
    // Rank-deficient: three human points on one link (collinear).
    let line: Vec<_> = [0.0, 0.5, 1.0]
        .iter()
        .map(|&alpha| ReferencePoint {
            finger: 1,
            link: 2,
            alpha,
        })
        .collect();
    let e = mapping_err(&h, &h.q_h, &line, &ROBOT_Q, &tips_r, sphere);
    assert_eq!(field(&e), "human.reference_points");
    assert!(e.to_string().contains("determine only 6 of the 7"), "{e}");
    // The transformation needs four points not in one plane.
    let e = mapping_err(
        &h,
        &h.q_h,
        &tips_h[..3],
        &ROBOT_Q,
        &tips_r,
        MappingMethod::Transformation,
    );
    assert_eq!(field(&e), "human.reference_points");
    assert!(
        e.to_string().contains("at least 4 points not in one plane"),
        "{e}"
    );
    // Coinciding robot points: no sphere.
    let same = [tips_r[0], tips_r[0]];
    let e = mapping_err(&h, &h.q_h, &tips_h, &ROBOT_Q, &same, sphere);
    assert_eq!(field(&e), "robot.reference_points");
    assert!(e.to_string().contains("radius 0"), "{e}");
    // Synergies of the wrong size.
    let e = map_synergies(
        &MappingSide {
            hand: &h.human,
            q: &h.q_h,
            reference_points: &tips_h,
        },
        &DMatrix::zeros(9, 3),
        &MappingSide {
            hand: &h.robot,
            q: &ROBOT_Q,
            reference_points: &tips_r,
        },
        &settings(sphere),
    )
    .unwrap_err();
    assert_eq!(field(&e), "human.synergies");
}

#[test]
fn a_two_finger_robot_follows_what_its_points_can_show() {
    // Two robot fingertips: the rotation about their line is invisible (rank 6),
    // everything else is still realised.
    let h = hands();
    let tips_h = ReferencePoint::fingertips(&h.human);
    let tips_r = ReferencePoint::fingertips(&h.robot);
    let m = map_synergies(
        &MappingSide {
            hand: &h.human,
            q: &h.q_h,
            reference_points: &tips_h,
        },
        &h.s_h,
        &MappingSide {
            hand: &h.robot,
            q: &ROBOT_Q,
            reference_points: &tips_r[..2],
        },
        &settings(MappingMethod::Sphere),
    )
    .unwrap();
    assert_eq!(m.robot_motion_rank, 6);
    assert_eq!(m.s_r.shape(), (9, 15));
    // Finger 2 is not a reference point: the minimum-norm solution leaves it still.
    assert!(m.s_r.rows(6, 3).amax() < 1e-12);
}

// ---------------------------------------------------------------- command line

const ROBOT_Q_ARG: &str = "0.7854,1.0472,1.0472,0.7854,1.0472,1.0472,0.7854,1.0472,1.0472";

#[test]
fn cli_prints_the_mapping_and_writes_a_synergy_file_scenarios_and_the_node_load() {
    // One directory: the scenario and the node config name the synergy file
    // relative to themselves.
    let dir = common::temp_dir("mapping");
    let out_file = dir.join("mapped.yaml");
    let out = common::graspkit()
        .args([
            "map-synergies",
            "--human",
            "paradigmatic",
            "--human-q",
            "santello_mean",
            "--synergies",
            "15",
            "--robot",
            "modular",
            "--robot-q",
            ROBOT_Q_ARG,
            "--out",
        ])
        .arg(&out_file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "human_sphere_center",
        "human_sphere_radius",
        "robot_sphere_center",
        "robot_sphere_radius",
        "scale",
        "S_r",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    let s_r: Vec<Vec<f64>> = serde_json::from_value(v["S_r"].clone()).unwrap();
    assert_eq!((s_r.len(), s_r[0].len()), (9, 15));
    let k = v["scale"].as_f64().unwrap();
    let ratio =
        v["robot_sphere_radius"].as_f64().unwrap() / v["human_sphere_radius"].as_f64().unwrap();
    assert!((k - ratio).abs() < 1e-12 * k);
    // The same numbers as the library.
    let m = run(&hands(), MappingMethod::Sphere);
    let lib: Vec<Vec<f64>> = m
        .s_r
        .row_iter()
        .map(|r| r.iter().copied().collect())
        .collect();
    assert_eq!(s_r, lib);

    // A scenario with `synergies: {file}` (relative to the scenario) loads them.
    let scenario = serde_json::json!({
        "name": "modular with mapped synergies",
        "hand": "modular",
        "q": ROBOT_Q,
        "synergies": {"file": "mapped.yaml"},
        "contacts": [
            {"finger": 0, "link": 2, "alpha": 1.0, "type": "hard_finger"},
            {"finger": 1, "link": 2, "alpha": 1.0, "type": "hard_finger"},
            {"finger": 2, "link": 2, "alpha": 1.0, "type": "hard_finger"}
        ]
    });
    let scen_path = dir.join("mapped_scenario.json");
    std::fs::write(&scen_path, scenario.to_string()).unwrap();
    let s = graspkit::formats::scenario::Scenario::from_path(&scen_path).unwrap();
    let (model, _) = s.build().unwrap();
    assert_eq!(model.nz(), 15);
    assert_eq!(model.synergies.s(), &m.s_r);
    let out = common::graspkit()
        .arg("analyze")
        .arg(&scen_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // The node config accepts it too.
    let cfg_text = graspkit::ros::config::NodeConfig::DEFAULT_YAML
        .replace("hand: paradigmatic", "hand: modular")
        .replace(
            "synergies:\n  santello: 4",
            "synergies:\n  file: mapped.yaml",
        )
        .replace("posture: santello_mean", &format!("posture: {ROBOT_Q:?}"))
        .replace("finger: thumb, link: 3", "finger: finger0, link: 2")
        .replace("finger: index, link: 3", "finger: finger1, link: 2")
        .replace("finger: middle, link: 3", "finger: finger2, link: 2");
    let cfg_path = dir.join("node.yaml");
    std::fs::write(&cfg_path, &cfg_text).unwrap();
    let cfg = graspkit::ros::config::NodeConfig::from_path(&cfg_path).unwrap();
    assert!(matches!(
        cfg.synergies,
        Some(graspkit::formats::scenario::SynergySpec::File(_))
    ));
    cfg.build_pipeline().unwrap();

    // A synergy file of another hand is refused, naming the field.
    let wrong = serde_json::json!({
        "name": "wrong hand", "hand": "three_fingered", "q": vec![0.0; 8],
        "synergies": {"file": "mapped.yaml"},
        "contacts": [{"finger": 0, "link": 0, "alpha": 1.0, "type": "hard_finger"}]
    });
    std::fs::write(&scen_path, wrong.to_string()).unwrap();
    let e = graspkit::formats::scenario::Scenario::from_path(&scen_path)
        .unwrap()
        .build()
        .unwrap_err();
    assert!(e.to_string().starts_with("synergies.file:"), "{e}");
    assert!(e.to_string().contains("hand `modular`"), "{e}");

    // The transformation method and JSON output.
    let json_file = dir.join("mapped.json");
    let out = common::graspkit()
        .args([
            "map-synergies",
            "--robot",
            "modular",
            "--robot-q",
            ROBOT_Q_ARG,
            "--method",
            "transformation",
            "--synergies",
            "3",
            "--out",
        ])
        .arg(&json_file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = graspkit::formats::hand_file::parse_synergies(
        &std::fs::read_to_string(&json_file).unwrap(),
        "json",
    )
    .unwrap();
    assert_eq!(
        (file.s.len(), file.s[0].len(), file.hand.as_str()),
        (9, 3, "modular")
    );
    let _ = std::fs::remove_dir_all(out_file.parent().unwrap());
}

#[test]
fn cli_bad_input_exits_2_naming_the_flag() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--robot", "nohand", "--robot-q", "0"],
            "--robot: unknown hand `nohand`",
        ),
        (
            &["--robot", "modular", "--robot-q", "0.1,0.2"],
            "--robot-q: hand `modular` has 9 joints, 2 values given",
        ),
        (
            &[
                "--robot",
                "modular",
                "--robot-q",
                ROBOT_Q_ARG,
                "--human-q",
                "1,2",
            ],
            "--human-q: hand `paradigmatic` has 20 joints",
        ),
        (
            &[
                "--robot",
                "modular",
                "--robot-q",
                ROBOT_Q_ARG,
                "--human-points",
                "0:tip,1:tip",
            ],
            "--human-points: 2 reference point(s) determine only",
        ),
        (
            &[
                "--robot",
                "modular",
                "--robot-q",
                ROBOT_Q_ARG,
                "--robot-points",
                "0:5",
            ],
            "--robot-points[0].link: link 5 does not exist",
        ),
        (
            &[
                "--robot",
                "modular",
                "--robot-q",
                ROBOT_Q_ARG,
                "--synergies",
                "16",
            ],
            "--synergies: 16 synergies asked for",
        ),
        (
            &[
                "--robot",
                "modular",
                "--robot-q",
                ROBOT_Q_ARG,
                "--human",
                "modular",
                "--human-q",
                ROBOT_Q_ARG,
            ],
            "--human-synergies",
        ),
    ];
    for (args, expected) in cases {
        let out = common::graspkit()
            .arg("map-synergies")
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(expected),
            "{args:?}: `{err}` lacks `{expected}`"
        );
    }
}
