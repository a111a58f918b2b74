//! The worked examples of `examples/` (SynGrasp's user guide): each example's
//! computation runs here and its physics is checked — equilibrium, null-space
//! properties, finite differences, and SynGrasp's own numbers where it published
//! them (the reference cases in tests/data/syngrasp, or `$GRASPKIT_REFERENCE`).

// Each example includes `examples/support/mod.rs` itself so that it stays a
// self-contained file; included together here, that module appears once per example.
#![allow(clippy::duplicate_mod)]

#[path = "../../examples/pen_writing.rs"]
#[allow(dead_code)]
mod pen_writing;
#[path = "../../examples/planner.rs"]
#[allow(dead_code)]
mod planner;
#[path = "../../examples/slide.rs"]
#[allow(dead_code)]
mod slide;
#[path = "../../examples/tripod.rs"]
#[allow(dead_code)]
mod tripod;
#[path = "../../examples/underactuated.rs"]
#[allow(dead_code)]
mod underactuated;

use crate::common;
use graspkit::model::grasp::update_geometry;
use graspkit::planning::Metric;
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use serde_json::Value;

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows = v.as_array().unwrap();
    let r: Vec<Vec<f64>> = rows
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    DMatrix::from_fn(r.len(), r[0].len(), |i, j| r[i][j])
}

/// Agreement to 1e-6 relative to the largest reference entry (min 1), the
/// reference suite's tolerance.
fn assert_close(name: &str, got: &DMatrix<f64>, want: &DMatrix<f64>) {
    assert_eq!(got.shape(), want.shape(), "{name}: shape");
    let tol = 1e-6 * want.amax().max(1.0);
    let err = (got - want).amax();
    assert!(err <= tol, "{name}: max error {err:.3e} > {tol:.1e}");
}

fn projector(basis: &DMatrix<f64>) -> DMatrix<f64> {
    let q = basis.clone().qr().q();
    let q = q.columns(0, basis.ncols()).into_owned();
    &q * q.transpose()
}

#[test]
fn tripod_agrees_with_syngrasp_and_is_in_equilibrium() {
    let t = tripod::compute().unwrap();
    let r = common::reference_expected("paradigmatic_tripod_santello4");
    assert_close("G", &t.ws.grasp.g, &matrix(&r["G"]));
    assert_close("V", &t.ws.qs.v, &matrix(&r["V"]));
    assert_close("P", &t.ws.qs.p, &matrix(&r["P"]));
    assert_close(
        "delta_u",
        &DMatrix::from_column_slice(6, 1, t.response.delta_u.as_slice()),
        &DMatrix::from_column_slice(
            6,
            1,
            &serde_json::from_value::<Vec<f64>>(r["delta_u"].clone()).unwrap(),
        ),
    );
    // Subspaces as subspaces.
    assert_eq!(
        t.internal_forces.ncols(),
        r["internal_forces_dim"].as_u64().unwrap() as usize
    );
    assert_eq!(
        t.rigid_body.zrb.ncols(),
        r["rb_dim"].as_u64().unwrap() as usize
    );
    let e_ref = matrix(&r["internal_forces_basis"]);
    assert!((projector(&t.internal_forces) - projector(&e_ref)).amax() < 1e-6);
    let eig: Vec<f64> =
        serde_json::from_value(r["kin_manipulability_eigenvalues"].clone()).unwrap();
    assert_eq!(t.kinematic.eigenvalues.len(), eig.len());
    for (a, b) in t.kinematic.eigenvalues.iter().zip(&eig) {
        assert!((a - b).abs() < 1e-6 * b.abs().max(1.0), "{a} vs {b}");
    }
    // Internal forces are self-balanced; rigid-body motions change no force.
    assert!((&t.ws.grasp.g * &t.internal_forces).amax() < 1e-9);
    assert!(t.rigid_body.lrb.amax() < 1e-9 * t.ws.qs.p.amax());
    // Rigid-body motions: the contacts move with the object, J Δq = Gᵀ Δu.
    let jq = &t.ws.grasp.j * &t.rigid_body.qrb;
    let gu = t.ws.grasp.g.transpose() * &t.rigid_body.urb;
    assert!((jq - gu).amax() < 1e-8 * t.rigid_body.urb.amax().max(1.0));
    // Optimal forces: equilibrium with w = 0, inside the friction cones, bounds.
    let f = &t.forces;
    assert!(f.is_optimal());
    let residual = &t.ws.grasp.g * &f.lambda + DVector::from_column_slice(&t.wrench);
    assert!(residual.amax() < 1e-6, "G λ + w = {residual}");
    let force = t.scenario.force.as_ref().unwrap();
    for c in &f.contacts {
        assert!(c.normal_force >= force.fmin - 1e-6);
        assert!(c.tangential_force.norm() <= force.mu * c.normal_force + 1e-6);
        assert!(
            (c.normal_force.powi(2) + c.tangential_force.norm_squared()).sqrt()
                <= force.fmax + 1e-6
        );
    }
    assert!(f.friction_margin > 0.0);
    // λ − λ₀ lies in the controllable internal forces R(P).
    let dl = &f.lambda - &f.lambda0;
    let pe = projector(&t.internal_forces);
    assert!((&pe * &dl - &dl).amax() < 1e-6 * dl.amax().max(1.0));
    // Γ solves the quasi-static equations.
    let res =
        graspkit::analysis::manipulability::equation_residual(&t.model, &t.ws.grasp, &t.gamma.all);
    assert!(res.amax() < 1e-8 * t.gamma.all.amax());
    assert!(t.force.eigenvalues.iter().all(|v| *v >= -1e-9));
    let text = tripod::report(&t);
    assert!(
        text.contains("dim R(P) = 3") && text.contains("dim N(P) = 1"),
        "{text}"
    );
    let svg = tripod::figure(&t).unwrap().to_svg().unwrap();
    assert!(svg.contains("kinematic manipulability"));
}

#[test]
fn planner_best_grasp_is_ranked_first_and_its_metrics_recompute() {
    let p = planner::compute().unwrap();
    assert!(!p.plan.ranked.is_empty());
    // Ranked by isotropy, larger first.
    let iso: Vec<f64> = p
        .plan
        .ranked
        .iter()
        .map(|g| g.metric(Metric::Isotropy).unwrap())
        .collect();
    assert!(iso.windows(2).all(|w| w[0] >= w[1]), "{iso:?}");
    let best = p.plan.best().unwrap();
    // Contacts lie on the cube's surface (|max coordinate| = 30 mm).
    for c in &best.hand.contacts {
        let local = p.object.pose.inverse() * c.object_point;
        assert!((local.coords.amax() - 30.0).abs() < 1e-6, "{local}");
    }
    // The isotropy index is σ_min/σ_max of G, recomputed independently.
    let sv = p.ws.grasp.g.clone().svd(false, false).singular_values;
    let (lo, hi) = sv
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &s| (a.min(s), b.max(s)));
    assert!((lo / hi - iso[0]).abs() < 1e-9, "{} vs {}", lo / hi, iso[0]);
    // The planner's force margin and the rebuilt model's optimiser agree on
    // feasibility; a feasible squeeze is in equilibrium and inside the cones.
    assert_eq!(p.forces.is_optimal(), best.force_margin.is_some());
    if p.forces.is_optimal() {
        assert!((&p.ws.grasp.g * &p.forces.lambda).amax() < 1e-6);
        for c in &p.forces.contacts {
            assert!(c.tangential_force.norm() <= p.settings.mu * c.normal_force + 1e-6);
        }
        assert_eq!(
            best.force_margin
                .map(|m| (m - p.forces.friction_margin).abs() < 1e-5),
            Some(true)
        );
    }
    let text = planner::report(&p);
    assert!(text.contains("Best grasp"), "{text}");
    let svg = planner::figure(&p).unwrap().to_svg().unwrap();
    assert!(svg.contains("best grasp"));
}

#[test]
fn underactuated_hands_follow_their_actuation_and_stay_in_equilibrium() {
    let e = underactuated::compute().unwrap();
    // Tendons: R S = [I 0] (passive columns keep the tendon lengths).
    let rs = e.tendons.routing_matrix() * e.tendons.actuation_matrix();
    let mut i0 = DMatrix::zeros(3, 6);
    for k in 0..3 {
        i0[(k, k)] = 1.0;
    }
    assert!((rs - i0).amax() < 1e-14);
    for u in [&e.tendon, &e.linkage] {
        let (m, ws) = (&u.model, &u.ws);
        // Actuator-produced forces are internal: G P = 0; torques balance: T = Jᵀ P.
        assert!(
            (&ws.grasp.g * &ws.qs.p).amax() < 1e-9 * ws.qs.p.amax().max(1.0),
            "{}",
            u.title
        );
        let t = ws.grasp.j.transpose() * &ws.qs.p;
        assert!((t - &ws.qs.t).amax() < 1e-9 * ws.qs.t.amax().max(1.0));
        // K = G (Kc⁻¹ + J Kq⁻¹ Jᵀ + J S Kz⁻¹ Sᵀ Jᵀ)⁻¹ Gᵀ, SynGrasp's formula in the examples.
        let (j, s, g) = (&ws.grasp.j, m.synergies.s(), &ws.grasp.g);
        let c = m.kc_inv()
            + j * m.kq_inv() * j.transpose()
            + j * s * m.kz_inv() * s.transpose() * j.transpose();
        let k = g * c.try_inverse().unwrap() * g.transpose();
        let got = DMatrix::from_fn(6, 6, |r, c| ws.stiffness.k[(r, c)]);
        assert!((&got - &k).amax() < 1e-9 * k.amax(), "{}: K", u.title);
        // Three fingertip contacts: 3 internal-force directions.
        assert_eq!(ws.subspaces.internal_forces_dim(), 3, "{}", u.title);
    }
    // Linkage: S is the Jacobian of q(z_a, z_p), by central differences.
    let s = e.linkages.actuation_matrix(&e.za, &e.zp).unwrap();
    let h = 1e-6;
    for f in 0..3 {
        let (mut zp1, mut zp0) = (e.zp.clone(), e.zp.clone());
        zp1[f] += h;
        zp0[f] -= h;
        let fd = (e.linkages.joint_values(&e.za, &zp1).unwrap()
            - e.linkages.joint_values(&e.za, &zp0).unwrap())
            / (2.0 * h);
        assert!((fd - s.column(3 + f)).amax() < 1e-7);
    }
    assert_eq!(e.linkage.model.synergies.s(), &s);
    let text = underactuated::report(&e);
    assert!(text.contains("dγ/dz_p"), "{text}");
    for u in [&e.tendon, &e.linkage] {
        underactuated::figure(u).unwrap().to_svg().unwrap();
    }
}

#[test]
fn pen_rigid_body_motions_move_the_contacts_with_the_pen() {
    let p = pen_writing::compute().unwrap();
    let ws = &p.ws;
    // The object frame is at the pen tip, SynGrasp's offset from the centroid.
    let off = ws.grasp.object_center - p.centroid;
    assert!((off - Vector3::from(pen_writing::PEN_TIP_OFFSET)).amax() < 1e-12);
    // Three hard contacts, six synergies: rank P = 3, N(P) of dimension 3.
    assert_eq!(ws.subspaces.internal_forces_dim(), 3);
    assert_eq!(ws.subspaces.rigid_body_dim(), 3);
    assert!(p.rigid_body.lrb.amax() < 1e-9 * ws.qs.p.amax());
    // Rigid-body motions: J Δq = Gᵀ Δu (about the pen tip).
    let jq = &ws.grasp.j * &p.rigid_body.qrb;
    let gu = ws.grasp.g.transpose() * &p.rigid_body.urb;
    assert!((jq - gu).amax() < 1e-8 * p.rigid_body.urb.amax());
    // Eigenvalues = those of Urbᵀ Urb for an orthonormal Zrb (the reference definition).
    let urb = &p.rigid_body.urb;
    let mut eig: Vec<f64> = (urb.transpose() * urb)
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    eig.sort_by(f64::total_cmp);
    let kinematic = p.kinematic.as_ref().expect("six synergies move the pen");
    assert_eq!(kinematic.eigenvalues.len(), eig.len());
    for (a, b) in kinematic.eigenvalues.iter().zip(&eig) {
        assert!((a - b).abs() < 1e-8 * b.abs().max(1.0), "{a} vs {b}");
    }
    // The pen tip moves: the translation ellipsoid is not degenerate.
    let (axes, _) = pen_writing::tip_ellipsoid(&p);
    assert!(axes[0] > 0.0 && axes.iter().all(|a| a.is_finite()));
    let svg = pen_writing::figure(&p).unwrap().to_svg().unwrap();
    assert!(svg.contains("pen"));
}

#[test]
fn pen_palm_contact_locks_the_pen_with_six_synergies_and_pivots_it_with_nine() {
    use graspkit::model::contact::ContactSite;
    let base = pen_writing::compute().unwrap();
    let six = pen_writing::compute_with_palm(pen_writing::SYNERGIES).unwrap();
    // The stylus frame stays SynGrasp's: the centroid of the three finger contacts.
    assert!((six.centroid - base.centroid).norm() < 1e-12);
    assert!((six.ws.grasp.object_center - base.ws.grasp.object_center).norm() < 1e-12);
    // The palm point: on the pen axis, in the palm plane z = 0, level with the
    // thumb–index web (between the thumb and index bases in y, radial of the index).
    let palm = six.palm.unwrap();
    let tip = six.ws.grasp.object_center;
    let axis = (six.centroid - tip).normalize();
    assert!((palm - tip).normalize().dot(&axis) > 1.0 - 1e-12);
    assert!(palm.z.abs() < 1e-12);
    let hand = &six.model.hand;
    let base_of = |f: usize| {
        hand.fingers[f]
            .hand_from_base
            .fixed_view::<3, 1>(0, 3)
            .into_owned()
    };
    let (thumb, index) = (base_of(0), base_of(1));
    assert!(
        palm.y > thumb.y && palm.y < index.y,
        "{palm} {thumb} {index}"
    );
    assert!(palm.x < index.x && (palm.x - thumb.x).abs() < 10.0);
    // The fourth contact is the palm one, at that point, with zero J rows.
    let c = &six.model.contacts[3];
    assert_eq!(c.site, ContactSite::Palm { point: palm });
    assert_eq!(six.ws.grasp.contact_points[3], palm);
    assert!(six.ws.grasp.j.rows(9, 3).amax() == 0.0);
    assert!(six.ws.grasp.j.rows(0, 9) == base.ws.grasp.j);
    // Its inward normal is perpendicular to the pen and points away from the palm.
    let n = six.ws.grasp.contact_normals[3];
    assert!(n.dot(&axis).abs() < 1e-12 && n.z < 0.0);
    // Six synergies: 3 → 6 internal forces, 3 → 0 rigid-body motions.
    assert_eq!(six.ws.subspaces.internal_forces_dim(), 6);
    assert_eq!(six.ws.subspaces.rigid_body_dim(), 0);
    assert!(six.kinematic.is_none());
    assert!(pen_writing::tip_ellipsoid(&six).0.is_empty());
    let g = &six.ws.grasp.g;
    assert!((g * &six.ws.qs.p).amax() < 1e-9 * six.ws.qs.p.amax() * g.amax());
    assert!(pen_writing::report(&six).contains("cannot move the pen rigidly"));
    // Nine synergies: without the palm N(P) has dimension 6, with it 3, and every
    // rigid-body motion keeps the palm point still (the pen pivots about it).
    let nine = pen_writing::compute_case(pen_writing::PALM_SYNERGIES, false).unwrap();
    let nine_palm = pen_writing::compute_with_palm(pen_writing::PALM_SYNERGIES).unwrap();
    assert_eq!(nine.ws.subspaces.rigid_body_dim(), 6);
    assert_eq!(nine_palm.ws.subspaces.internal_forces_dim(), 6);
    assert_eq!(nine_palm.ws.subspaces.rigid_body_dim(), 3);
    let rb = &nine_palm.rigid_body;
    assert!(rb.lrb.amax() < 1e-9 * nine_palm.ws.qs.p.amax());
    let still = pen_writing::palm_point_motion(&nine_palm).unwrap();
    assert!(still.amax() < 1e-9 * rb.urb.amax(), "{still}");
    // The same through G: the palm columns of Gᵀ applied to the pen motions.
    let gu = nine_palm.ws.grasp.g.columns(9, 3).transpose() * &rb.urb;
    assert!(gu.amax() < 1e-9 * rb.urb.amax());
    // Manipulability: eigenvalues of Urbᵀ Urb; two nonzero (five without the palm).
    let k = nine_palm.kinematic.as_ref().unwrap();
    let mut eig: Vec<f64> = (rb.urb.transpose() * &rb.urb)
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    eig.sort_by(f64::total_cmp);
    assert_eq!(k.eigenvalues.len(), eig.len());
    for (a, b) in k.eigenvalues.iter().zip(&eig) {
        assert!((a - b).abs() < 1e-8 * b.abs().max(1.0), "{a} vs {b}");
    }
    let nonzero = |e: &[f64]| {
        let max = e.iter().copied().fold(0.0, f64::max);
        e.iter().filter(|v| **v > 1e-9 * max).count()
    };
    assert_eq!(nonzero(&k.eigenvalues), 2);
    assert_eq!(nonzero(&nine.kinematic.as_ref().unwrap().eigenvalues), 5);
    // The tip moves on a sphere about the palm point: its ellipsoid is flat along
    // the pen axis.
    let (axes, dirs) = pen_writing::tip_ellipsoid(&nine_palm);
    assert_eq!(axes.len(), 3);
    assert!(
        axes[0] > 1.0 && axes[1] > 1.0 && axes[2] < 1e-9 * axes[0],
        "{axes:?}"
    );
    assert!(dirs.column(2).into_owned().dot(&axis).abs() > 1.0 - 1e-9);
    // The report and the figure show the palm contact.
    let table = pen_writing::comparison_table(&pen_writing::comparison().unwrap());
    assert!(table.contains("— (the pen cannot move)"), "{table}");
    let svg = pen_writing::figure(&nine_palm).unwrap().to_svg().unwrap();
    assert!(svg.contains("palm contacts (fixed in the"));
    let svg = pen_writing::figure(&six).unwrap().to_svg().unwrap();
    assert!(svg.contains("palm contacts") && !svg.contains("kinematic manipulability"));
}

#[test]
fn slide_equilibrium_and_wrist_jacobian_by_finite_differences() {
    let s = slide::compute().unwrap();
    let sol = &s.solution;
    let nq = s.model.nq();
    // τ = J_extᵀ λ = K_ext (δq_r − δq); λ = Kc J_ext δq.
    let mut jext = DMatrix::zeros(s.j.nrows(), nq + 6);
    jext.columns_mut(0, nq).copy_from(&s.j);
    jext.columns_mut(nq, 6).copy_from(&s.jw);
    let mut dq = DVector::zeros(nq + 6);
    dq.rows_mut(0, nq).copy_from(&sol.delta_q);
    dq.rows_mut(nq, 6).copy_from(&sol.delta_wrist);
    let mut spring = DVector::zeros(nq + 6);
    spring
        .rows_mut(0, nq)
        .copy_from(&(&s.kq * (s.dqr.rows(0, nq) - &sol.delta_q)));
    spring
        .rows_mut(nq, 6)
        .copy_from(&(&s.kw * (s.dqr.rows(nq, 6) - &sol.delta_wrist)));
    assert!((jext.transpose() * &sol.lambda - &spring).amax() < 1e-9 * spring.amax().max(1.0));
    assert!((&s.kc * (&jext * &dq) - &sol.lambda).amax() < 1e-9 * sol.lambda.amax());
    // The hand is pushed into the surface: every contact is loaded; with
    // μ = 0.8 the ring finger sticks and the index and middle fingers slide.
    assert!(s.friction.iter().all(|f| f.normal_load > 0.0));
    for f in &s.friction {
        assert_eq!(f.sliding, f.tangential > slide::MU * f.normal_load);
    }
    let sliding: Vec<bool> = s.friction.iter().map(|f| f.sliding).collect();
    assert_eq!(sliding, [true, true, false]);
    // Wrist Jacobian against forward kinematics with the wrist moved.
    let mut data = s.data.clone();
    let base = data.kin.world_from_hand;
    let q = data.kin.q.clone();
    let h = 1e-6;
    for k in 0..6 {
        let mut moved = |sign: f64| {
            let mut t = [0.0; 6];
            t[k] = sign * h;
            // A twist at the wrist origin: rotate about it, then translate.
            let d = Isometry3::new(
                Vector3::new(t[0], t[1], t[2]),
                Vector3::new(t[3], t[4], t[5]),
            );
            let o = base.translation.vector;
            data.kin.world_from_hand = Isometry3::translation(o.x, o.y, o.z)
                * d
                * Isometry3::translation(-o.x, -o.y, -o.z)
                * base;
            update_geometry(&s.model, &mut data, q.as_slice()).unwrap();
            data.contact_points.clone()
        };
        let (p1, p0) = (moved(1.0), moved(-1.0));
        for i in 0..p1.len() {
            let fd = (p1[i] - p0[i]) / (2.0 * h);
            for a in 0..3 {
                assert!((fd[a] - s.jw[(3 * i + a, k)]).abs() < 1e-5, "wrist col {k}");
            }
        }
    }
    let text = slide::report(&s);
    assert!(text.contains("sticks") || text.contains("slides"));
    slide::figure(&s).to_svg().unwrap();
}
