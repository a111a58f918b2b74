//! Identities on random configurations of all six built-in hands: the Jacobian
//! is the derivative of the contact motion, internal forces are internal, the
//! stiffness is symmetric PSD, and the maps solve the quasi-static equations.

use graspkit::analysis::manipulability::{equation_residual, homogeneous_solution};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::formats::builtin;
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::grasp::{GraspModel, ObjectSpec, Stiffness, StiffnessSpec};
use graspkit::model::hand::HandModel;
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SymmetricEigen};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const HANDS: [&str; 6] = [
    "paradigmatic",
    "human24",
    "three_fingered",
    "modular",
    "dlr_ii",
    "underactuated1",
];

fn random_q(hand: &HandModel, rng: &mut StdRng) -> Vec<f64> {
    hand.joint_limits()
        .iter()
        .map(|&(lo, hi)| {
            if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            }
        })
        .collect()
}

fn random_model(hand: &HandModel, rng: &mut StdRng, q: &[f64]) -> GraspModel {
    let nc = rng.random_range(3..=5);
    let mut contacts = Vec::new();
    for i in 0..nc {
        let finger = i % hand.fingers.len();
        let links = hand.fingers[finger].joints.len();
        let kind = match rng.random_range(0..3) {
            0 => ContactType::HardFinger,
            1 => ContactType::SoftFinger,
            _ => ContactType::Complete,
        };
        contacts.push(Contact::on_link(
            finger,
            rng.random_range(0..links),
            rng.random_range(0.3..=1.0),
            kind,
        ));
    }
    let nq = hand.nq;
    let synergies = if rng.random_bool(0.5) {
        Synergies::identity(DVector::from_column_slice(q))
    } else {
        let nz = rng.random_range(2..=nq.min(6));
        let s = DMatrix::from_fn(nq, nz, |_, _| rng.random_range(-1.0..1.0));
        Synergies::new(s, DVector::from_column_slice(q)).unwrap()
    };
    let stiffness = StiffnessSpec {
        contact: Stiffness::Scalar(rng.random_range(0.5..10.0)),
        joint: Stiffness::Scalar(rng.random_range(0.5..10.0)),
        synergy: Stiffness::Scalar(rng.random_range(0.5..10.0)),
        wrist: Stiffness::Scalar(1.0),
    };
    GraspModel::new(
        hand.clone(),
        synergies,
        contacts,
        ObjectSpec::default(),
        &stiffness,
    )
    .unwrap()
}

#[test]
fn jacobian_is_the_derivative_of_contact_motion() {
    let mut rng = StdRng::seed_from_u64(7);
    for name in HANDS {
        let hand = builtin::hand(name).unwrap();
        for _ in 0..10 {
            let q = random_q(&hand, &mut rng);
            let model = random_model(&hand, &mut rng, &q);
            let mut ws = GraspWorkspace::new(&model);
            update(&model, &mut ws, &q).unwrap();
            let jt = ws.grasp.jtilde.clone();
            let nc = model.nc();
            let h = 1e-6;
            let mut data = HandData::new(&hand);
            for k in 0..hand.nq {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += h;
                qm[k] -= h;
                for (i, c) in model.contacts.iter().enumerate() {
                    forward_kinematics(&hand, &mut data, &qp).unwrap();
                    let pp = data.link_point(&hand, c.finger, c.link, c.alpha);
                    let j = hand.fingers[c.finger].first_joint + c.link;
                    let rp: Matrix3<f64> = data.world_from_rotated[j]
                        .fixed_view::<3, 3>(0, 0)
                        .into_owned();
                    forward_kinematics(&hand, &mut data, &qm).unwrap();
                    let pm = data.link_point(&hand, c.finger, c.link, c.alpha);
                    let rm: Matrix3<f64> = data.world_from_rotated[j]
                        .fixed_view::<3, 3>(0, 0)
                        .into_owned();
                    let v = (pp - pm) / (2.0 * h);
                    // ω× ≈ (R(q+h) − R(q−h)) R(q)ᵀ / 2h
                    forward_kinematics(&hand, &mut data, &q).unwrap();
                    let r0: Matrix3<f64> = data.world_from_rotated[j]
                        .fixed_view::<3, 3>(0, 0)
                        .into_owned();
                    let w = (rp - rm) * r0.transpose() / (2.0 * h);
                    let omega = [w[(2, 1)], w[(0, 2)], w[(1, 0)]];
                    let scale = jt.amax().max(1.0);
                    for a in 0..3 {
                        let d = (jt[(3 * i + a, k)] - v[a]).abs();
                        assert!(
                            d < 1e-6 * scale,
                            "{name}: dp/dq mismatch contact {i} joint {k}: {} vs {}",
                            jt[(3 * i + a, k)],
                            v[a]
                        );
                        let d = (jt[(3 * nc + 3 * i + a, k)] - omega[a]).abs();
                        assert!(
                            d < 1e-6,
                            "{name}: angular velocity mismatch contact {i} joint {k}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn subspaces_stay_accurate_where_nalgebras_svd_is_not() {
    // For these seeds (same generator as above, hands in order), nalgebra 0.34's
    // SVD of P returned factors reproducing P only to 1e-4 … 1e-9 relative
    // (dimforge/nalgebra#1172); the checked SVD must still give E ⊂ N(G),
    // Zrb ⊂ N(P) and a factorisation that reproduces P.
    let mut checked = 0;
    for seed in [133u64, 151, 172, 224, 254, 258] {
        let mut rng = StdRng::seed_from_u64(seed);
        for name in HANDS {
            let hand = builtin::hand(name).unwrap();
            let q = random_q(&hand, &mut rng);
            let model = random_model(&hand, &mut rng, &q);
            let mut ws = GraspWorkspace::new(&model);
            if update(&model, &mut ws, &q).unwrap() != GraspStatus::Ok {
                continue;
            }
            let (g, p) = (&ws.grasp.g, &ws.qs.p);
            if p.amax() == 0.0 {
                continue;
            }
            checked += 1;
            let e = ws.subspaces.internal_forces().into_owned();
            assert!(
                (g * &e).amax() <= 1e-9 * g.amax(),
                "seed {seed} {name}: G E = {:e}",
                (g * &e).amax()
            );
            let pn = (p * ws.subspaces.rb_zr()).amax();
            assert!(pn <= 1e-9 * p.amax(), "seed {seed} {name}: P Zrb = {pn:e}");
            let svd = graspkit::math::linalg::checked_svd(p);
            assert!(
                svd.residual <= graspkit::math::linalg::SVD_ACCEPT,
                "seed {seed} {name}: SVD residual {:e}",
                svd.residual
            );
        }
    }
    assert!(checked >= 30, "only {checked} grasps checked");
}

#[test]
fn analysis_identities_hold_on_random_grasps() {
    let mut rng = StdRng::seed_from_u64(11);
    let mut regular = 0;
    for name in HANDS {
        let hand = builtin::hand(name).unwrap();
        for _ in 0..20 {
            let q = random_q(&hand, &mut rng);
            let model = random_model(&hand, &mut rng, &q);
            let mut ws = GraspWorkspace::new(&model);
            if update(&model, &mut ws, &q).unwrap() != GraspStatus::Ok {
                continue;
            }
            regular += 1;
            let g = &ws.grasp.g;
            // Internal forces lie in N(G).
            let e = ws.subspaces.internal_forces().into_owned();
            if e.ncols() > 0 {
                let ge = g * &e;
                assert!(
                    ge.amax() < 1e-9 * g.amax().max(1.0),
                    "{name}: G E = {:e}",
                    ge.amax()
                );
            }
            // Maps: P Zrb = 0 for rigid-body motions.
            let lrb = &ws.qs.p * ws.subspaces.rb_zr();
            assert!(
                lrb.amax() <= 1e-8 * ws.qs.p.amax().max(1e-300),
                "{name}: P Zrb not zero"
            );
            // K symmetric positive semidefinite.
            let k = ws.stiffness.k;
            assert!((k - k.transpose()).amax() <= 1e-12 * k.amax());
            let ev = SymmetricEigen::new(k).eigenvalues;
            assert!(
                ev.min() >= -1e-9 * k.amax(),
                "{name}: K has eigenvalue {}",
                ev.min()
            );
            // The maps solve the quasi-static equations: every column of Γ
            // (wrench responses, internal and rigid-body synergy inputs).
            let gamma = homogeneous_solution(&model, &ws.grasp, &ws.qs).expect("regular grasp");
            let res = equation_residual(&model, &ws.grasp, &gamma.all);
            let scale = gamma.all.amax().max(1.0)
                * model.kc.amax().max(model.kq.amax()).max(1.0)
                * g.amax().max(ws.grasp.j.amax()).max(1.0);
            assert!(
                res.amax() <= 1e-9 * scale,
                "{name}: quasi-static residual {:e} (scale {scale:e})",
                res.amax()
            );
            assert_eq!(gamma.all.ncols(), 6 + model.nz());
        }
    }
    assert!(
        regular >= 60,
        "only {regular} of 120 random grasps were regular"
    );
}

/// SynGrasp's formulas for the maps (`SGquasistaticMaps`), evaluated as written:
/// V, P, Q, T, Y.
fn syngrasp_maps(model: &GraspModel, ws: &GraspWorkspace) -> [DMatrix<f64>; 5] {
    let (g, j, s) = (&ws.grasp.g, &ws.grasp.j, model.synergies.s());
    let (kc, kq, kz) = (&model.kc, &model.kq, &model.kz);
    let gkg_inv = (g * kc * g.transpose()).try_inverse().unwrap();
    let vq = &gkg_inv * g * kc * j;
    let pq = kc * j - kc * g.transpose() * &vq;
    let uq = j.transpose() * &pq;
    let x = (&uq + kq).try_inverse().unwrap() * kq;
    let z = s.transpose() * &uq * &x * s;
    let y = (z + kz).try_inverse().unwrap() * kz;
    let q = x * s * &y;
    [&vq * &q, &pq * &q, q.clone(), &uq * &q, y]
}

/// A fully actuated hand takes the maps for S = I; the same grasp with its
/// actuators in reverse order (S = Π, a permutation, with a scalar Kz) takes the
/// maps for synergies. Both equal SynGrasp's formulas as written, and each other
/// (Q Π, Πᵀ Y Π, …), with the same subspaces, on random grasps of every built-in
/// hand.
#[test]
fn the_maps_equal_syngrasps_formulas() {
    let mut rng = StdRng::seed_from_u64(23);
    let (mut compared, mut decomposed) = (0, 0);
    for name in HANDS {
        let hand = builtin::hand(name).unwrap();
        for round in 0..12 {
            let q = random_q(&hand, &mut rng);
            let drawn = random_model(&hand, &mut rng, &q);
            // Diagonal joint stiffness, and every third grasp one with couplings
            // (diagonal plus a positive rank-one term); a scalar synergy stiffness,
            // and every fourth grasp a coupled one (Kz for S = I, Πᵀ Kz Π for S = Π:
            // the same springs on the permuted coordinates).
            let coupled = |rng: &mut StdRng| {
                let mut k = DMatrix::from_diagonal(&DVector::from_fn(hand.nq, |_, _| {
                    rng.random_range(0.5..10.0)
                }));
                let v = DVector::from_fn(hand.nq, |_, _| rng.random_range(-1.0..1.0));
                k += &v * v.transpose();
                k
            };
            let kq = if round % 3 == 2 {
                coupled(&mut rng)
            } else {
                DMatrix::from_diagonal(&DVector::from_fn(hand.nq, |_, _| {
                    rng.random_range(0.5..10.0)
                }))
            };
            let nq = hand.nq;
            let perm = DMatrix::from_fn(nq, nq, |i, j| f64::from(u8::from(i + j == nq - 1)));
            let (kz_full, kz_general) = if round % 4 == 1 {
                let kz = coupled(&mut rng);
                let permuted = perm.transpose() * &kz * &perm;
                (Stiffness::Matrix(kz), Stiffness::Matrix(permuted))
            } else {
                let k = rng.random_range(0.5..10.0);
                (Stiffness::Scalar(k), Stiffness::Scalar(k))
            };
            let kc = rng.random_range(0.5..10.0);
            let q0 = DVector::from_column_slice(&q);
            let build = |synergies, kz: &Stiffness| {
                let stiffness = StiffnessSpec {
                    contact: Stiffness::Scalar(kc),
                    joint: Stiffness::Matrix(kq.clone()),
                    synergy: kz.clone(),
                    wrist: Stiffness::Scalar(1.0),
                };
                GraspModel::new(
                    hand.clone(),
                    synergies,
                    drawn.contacts.clone(),
                    ObjectSpec::default(),
                    &stiffness,
                )
                .unwrap()
            };
            let full = build(Synergies::identity(q0.clone()), &kz_full);
            let general = build(Synergies::new(perm.clone(), q0).unwrap(), &kz_general);
            assert!(full.series_compliance().is_some() && general.series_compliance().is_none());
            let diagonal = round % 3 != 2 && round % 4 != 1;
            assert_eq!(full.series_diagonals().is_some(), diagonal);
            assert_eq!(general.compliance_diagonals().is_some(), diagonal);
            let (mut a, mut b) = (GraspWorkspace::new(&full), GraspWorkspace::new(&general));
            let sa = update(&full, &mut a, &q).unwrap();
            let sb = update(&general, &mut b, &q).unwrap();
            assert_eq!(sa, sb, "{name}");
            if sa != GraspStatus::Ok {
                continue;
            }
            compared += 1;
            // The rigid-hand maps: formed on request.
            assert!(a.qs.vq().is_none() && b.qs.vq().is_none());
            a.ensure_rigid_hand_maps(&full);
            b.ensure_rigid_hand_maps(&general);
            assert!(a.qs.vq().is_some());
            assert_eq!(a.qs.vq(), b.qs.vq(), "{name} Vq");
            assert_eq!(a.qs.pq(), b.qs.pq(), "{name} Pq");
            let keys = ["V", "P", "Q", "T", "Y"];
            for (model, ws, label) in [(&full, &a, "S = I"), (&general, &b, "S = Π")] {
                let ours = [&ws.qs.v, &ws.qs.p, &ws.qs.q, &ws.qs.t, &ws.qs.y];
                for ((key, x), y) in keys.iter().zip(ours).zip(syngrasp_maps(model, ws)) {
                    let d = (x - &y).amax();
                    assert!(
                        d <= 1e-9 * y.amax().max(1e-300),
                        "{name} ({label}) {key}: differs from SynGrasp's formula by {d:e}"
                    );
                }
            }
            for (key, x, y) in [
                ("V", &a.qs.v * &perm, &b.qs.v),
                ("P", &a.qs.p * &perm, &b.qs.p),
                ("Q", &a.qs.q * &perm, &b.qs.q),
                ("T", &a.qs.t * &perm, &b.qs.t),
                ("Y", perm.transpose() * &a.qs.y * &perm, &b.qs.y),
            ] {
                let d = (x - y).amax();
                assert!(
                    d <= 1e-10 * y.amax().max(1e-300),
                    "{name} {key}: differs by {d:e}"
                );
            }
            let (sa, sb) = (&a.subspaces, &b.subspaces);
            assert_eq!(sa.internal_forces_dim(), sb.internal_forces_dim(), "{name}");
            decomposed += usize::from(sa.bases_from_decomposition());
            decomposed += usize::from(sb.bases_from_decomposition());
            let proj = |m: DMatrix<f64>| &m * m.transpose();
            for (key, x, y) in [
                (
                    "E",
                    sa.internal_forces().into_owned(),
                    sb.internal_forces().into_owned(),
                ),
                ("Zrb", sa.rb_zr().into_owned(), &perm * sb.rb_zr()),
                ("N(P)⊥", sa.force_zr().into_owned(), &perm * sb.force_zr()),
            ] {
                let d = (proj(x) - proj(y)).amax();
                assert!(d <= 1e-8, "{name} {key}: projectors differ by {d:e}");
            }
        }
    }
    assert!(compared >= 50, "only {compared} of 72 grasps were regular");
    assert!(
        decomposed == 2 * compared,
        "{decomposed} of {} bases from the decomposition",
        2 * compared
    );
}

/// The DH transform of one row, written out independently of the library's.
pub(crate) fn dh(alpha: f64, a: f64, theta: f64, d: f64) -> Matrix4<f64> {
    let (ct, st, ca, sa) = (theta.cos(), theta.sin(), alpha.cos(), alpha.sin());
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

#[test]
fn reflected_bases_keep_fingertips() {
    // Fingertips computed the naive way, with the 4×4 base as given (det R = −1),
    // must equal graspkit's proper-rigid conversion.
    let text = builtin::HANDS
        .iter()
        .find(|(n, _)| *n == "three_fingered")
        .unwrap()
        .1;
    let spec: graspkit::model::hand::HandSpec = serde_saphyr::from_str(text).unwrap();
    let hand = HandModel::from_spec(&spec).unwrap();
    assert!(hand.fingers.iter().filter(|f| f.reflected).count() == 2);
    let mut rng = StdRng::seed_from_u64(3);
    let mut data = HandData::new(&hand);
    for _ in 0..50 {
        let q: Vec<f64> = (0..hand.nq).map(|_| rng.random_range(-3.0..3.0)).collect();
        forward_kinematics(&hand, &mut data, &q).unwrap();
        let mut j = 0;
        for (fi, f) in spec.fingers.iter().enumerate() {
            let mut t = Matrix4::from_fn(|r, c| f.base[r][c]);
            for row in &f.dh {
                t *= dh(row[0], row[1], row[2] + q[j], row[3]);
                j += 1;
            }
            let tip = data.fingertips[fi];
            for a in 0..3 {
                assert!((tip[a] - t[(a, 3)]).abs() < 1e-9, "finger {fi}");
            }
        }
    }
}

/// A regular hand–object Jacobian with σ_min/σ_max = 5e-8 (far above round-off,
/// but its Gram matrix H_O H_Oᵀ has eigenvalue ratio 2.5e-15, within 64 ε): the
/// tripod's G with a joint map S (J·S in place of J) chosen so that H_O·S has
/// prescribed singular values. The metrics must call it regular and report its
/// real σ_min, volume and uniformity.
#[test]
fn near_singular_hand_object_jacobian_keeps_its_real_metrics() {
    use graspkit::quality::metrics::{quality_metrics, QualityData};
    let (_, ws) = super::common::tripod_analysed();
    let grasp = &ws.grasp;
    let ggt_inv = grasp.ggt.try_inverse().unwrap();
    let ho = DMatrix::from_iterator(6, 6, ggt_inv.iter().copied()) * &grasp.g * &grasp.j;
    let mut rng = StdRng::seed_from_u64(18);
    let random_orthogonal = |rng: &mut StdRng| {
        DMatrix::<f64>::from_fn(6, 6, |_, _| rng.random_range(-1.0..1.0))
            .qr()
            .q()
    };
    let (u, v) = (random_orthogonal(&mut rng), random_orthogonal(&mut rng));
    let sigma = [40.0, 25.0, 12.0, 7.0, 3.0, 40.0 * 5e-8];
    let target = &u * DMatrix::from_diagonal(&DVector::from_column_slice(&sigma)) * v.transpose();
    let s = ho.clone().pseudo_inverse(1e-12).unwrap() * &target;
    let js = &grasp.j * &s;
    let mut data = QualityData::new(6);
    let m = quality_metrics(grasp, Some(&ggt_inv), &js, &mut data);
    // Independent evaluation: the SVD of H_O·S formed explicitly.
    let ho_s = DMatrix::from_iterator(6, 6, ggt_inv.iter().copied()) * (&grasp.g * &js);
    let mut sv: Vec<f64> = ho_s.singular_values().iter().copied().collect();
    sv.sort_by(f64::total_cmp);
    assert!(!m.singular_configuration, "{m:?}");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(sv[0], 2e-6) < 1e-3, "σ_min of H_O·S {}", sv[0]);
    assert!(
        rel(m.dist_singular_configuration, sv[0]) < 1e-6,
        "{m:?} vs {sv:?}"
    );
    let volume: f64 = sv.iter().product();
    assert!(
        rel(m.manipulability_ellipsoid_volume, volume) < 1e-6,
        "{m:?}"
    );
    assert!(
        rel(m.uniformity_of_transformation, sv[5] / sv[0]) < 1e-6,
        "{m:?}"
    );
    // The same map with its smallest singular value at round-off is singular.
    let mut flat = sigma;
    flat[5] = 40.0 * 1e-17;
    let target = &u * DMatrix::from_diagonal(&DVector::from_column_slice(&flat)) * v.transpose();
    let js = &grasp.j * (ho.pseudo_inverse(1e-12).unwrap() * &target);
    let m = quality_metrics(grasp, Some(&ggt_inv), &js, &mut data);
    assert!(m.singular_configuration, "{m:?}");
    assert_eq!(m.dist_singular_configuration, 0.0);
    assert_eq!(m.uniformity_of_transformation, 0.0);
}
