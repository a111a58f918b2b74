//! Internal-force optimisation (`graspkit::forces`) on every reference
//! scenario and on random grasps of all six hands:
//!
//! * every optimum satisfies G λ = −w (1e-8 relative), lies in λ₀ + R(E), meets
//!   every cone and bound, and Δz_r, τ, margins and angles are consistent;
//! * optimality is checked against an independent formulation: the contact
//!   forces λ themselves as variables, λ ∈ λ₀ + R(E) as equalities, cones
//!   through the projector I − nnᵀ instead of a tangent basis — the margin
//!   objective against a bisection on s with feasibility-only solves, the other
//!   objectives against the same objective in that formulation;
//! * infeasible problems (fmax too small for the load, μ = 0 under a moment
//!   load) are reported as infeasible, naming the constraints;
//! * on the reference tripod the margin optimum's friction margin is at least
//!   that of SynGrasp's own procedure (its barrier cost V(y) minimised by a
//!   Nelder–Mead written here).

use crate::common;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::forces::checks::{contact_angles, vcost, VcostParams};
use graspkit::forces::{
    ConstraintKind, ForceObjective, ForceOptimizer, ForceSettings, ForceSettingsBuilder,
    ForceSolution, ForceStatus, OptimizeError, ParticularSolution,
};
use graspkit::formats::builtin;
use graspkit::formats::scenario::Scenario;
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::grasp::{GraspModel, ObjectSpec, Stiffness, StiffnessSpec};
use graspkit::model::hand::HandModel;
use graspkit::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};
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

const OBJECTIVES: [ForceObjective; 3] = [
    ForceObjective::Margin,
    ForceObjective::MinNormal,
    ForceObjective::MinTorque,
];

fn reference_scenarios() -> Vec<(String, Scenario)> {
    let cases = common::reference_cases();
    assert!(
        cases.len() >= 10,
        "too few reference cases in {}",
        common::reference_dir().display()
    );
    cases
        .into_iter()
        .map(|(name, p)| (name, Scenario::from_path(&p).unwrap()))
        .collect()
}

fn analysed(model: &GraspModel, q: &[f64]) -> Option<GraspWorkspace> {
    let mut ws = GraspWorkspace::new(model);
    (update(model, &mut ws, q).ok()? == GraspStatus::Ok).then_some(ws)
}

fn force3(l: &DVector<f64>, i: usize) -> Vector3<f64> {
    Vector3::new(l[3 * i], l[3 * i + 1], l[3 * i + 2])
}

fn effective_mu(s: &ForceSettings, i: usize) -> f64 {
    let mu = s.contact_mu.as_ref().map_or(s.mu, |m| m[i]);
    if s.objective == ForceObjective::Margin {
        mu
    } else {
        (mu.atan() - s.safety_angle).max(0.0).tan()
    }
}

/// Orthonormal basis of R(P), rank from the workspace, by column-pivoted QR.
fn range_basis(ws: &GraspWorkspace) -> DMatrix<f64> {
    let r = ws.subspaces.internal_forces_dim();
    let q = ws.qs.p.clone().col_piv_qr().q();
    q.columns(0, r).into_owned()
}

/// Orthonormal basis of R(E)^⊥ (nl × (nl − nh)).
fn complement(e: &DMatrix<f64>) -> DMatrix<f64> {
    let nl = e.nrows();
    let p = DMatrix::identity(nl, nl) - e * e.transpose();
    let eig = SymmetricEigen::new(p);
    let cols: Vec<usize> = (0..nl).filter(|&k| eig.eigenvalues[k] > 0.5).collect();
    DMatrix::from_fn(nl, cols.len(), |r, c| eig.eigenvectors[(r, cols[c])])
}

/// Every property of an optimal solution.
fn check_optimal(
    label: &str,
    model: &GraspModel,
    ws: &GraspWorkspace,
    s: &ForceSettings,
    w: &[f64],
    sol: &ForceSolution,
) {
    assert_eq!(sol.status, ForceStatus::Optimal, "{label}");
    let extra = [sol.friction_margin, sol.objective_value];
    let all = sol
        .lambda
        .iter()
        .chain(sol.y.iter())
        .chain(sol.delta_zr.iter())
        .chain(sol.tau.iter())
        .chain(extra.iter());
    for v in all {
        assert!(v.is_finite(), "{label}: non-finite output");
    }
    let g = &ws.grasp.g;
    let wv = DVector::from_column_slice(w);
    let lam = &sol.lambda;
    // G λ = −w, relative to the size of the terms.
    let scale = g.norm() * lam.norm() + wv.norm() + 1e-300;
    let eq = (g * lam + &wv).norm();
    assert!(
        eq <= 1e-8 * scale,
        "{label}: ‖Gλ + w‖ = {eq:e}, scale {scale:e}"
    );
    let eq0 = (g * &sol.lambda0 + &wv).norm();
    assert!(
        eq0 <= 1e-8 * (g.norm() * sol.lambda0.norm() + wv.norm() + 1e-300),
        "{label}: G λ₀ ≠ −w ({eq0:e})"
    );
    // λ − λ₀ ∈ R(P), with R(P) from a column-pivoted QR of P (independent of
    // the SVD the library uses), and λ = λ₀ + E y in the solution's basis.
    let e = &sol.basis;
    let rp = range_basis(ws);
    assert_eq!(e.ncols(), rp.ncols(), "{label}: nh");
    let d = lam - &sol.lambda0;
    let off = (&d - &rp * (rp.transpose() * &d)).norm();
    assert!(
        off <= 1e-8 * (lam.norm() + 1.0),
        "{label}: λ − λ₀ leaves R(P) by {off:e}"
    );
    assert!(
        (e * &sol.y - &d).norm() <= 1e-8 * (lam.norm() + 1.0),
        "{label}: λ ≠ λ₀ + E y"
    );
    let nh = e.ncols();
    assert!(
        (e.transpose() * e - DMatrix::identity(nh, nh)).norm() <= 1e-12,
        "{label}: E not orthonormal"
    );
    assert!((g * e).norm() <= 1e-10 * g.norm(), "{label}: G E ≠ 0");
    // E spans what the workspace's SVD basis spans (up to that SVD's accuracy).
    let ews = ws.subspaces.internal_forces().into_owned();
    assert!(
        (e * e.transpose() - &ews * ews.transpose()).norm() <= 1e-4,
        "{label}: E and the workspace's E differ"
    );
    // P Δz_r = E y (least squares solved exactly, E y ∈ R(P))
    let pd = &ws.qs.p * &sol.delta_zr;
    assert!(
        (&pd - &d).norm() <= 1e-8 * (d.norm() + 1.0),
        "{label}: P Δz_r ≠ E y ({:e})",
        (&pd - &d).norm()
    );
    // Δz_r is the minimum-norm solution: no component in N(P).
    let rb = ws.subspaces.rb_zr().into_owned();
    assert!(
        (rb.transpose() * &sol.delta_zr).norm() <= 1e-8 * (sol.delta_zr.norm() + 1.0),
        "{label}: Δz_r not minimum-norm"
    );
    // τ = Jᵀ λ
    assert!(
        (ws.grasp.j.transpose() * lam - &sol.tau).norm() <= 1e-10 * (sol.tau.norm() + 1.0),
        "{label}: τ ≠ Jᵀλ"
    );
    // Cones and bounds, at the solver tolerance scaled by the forces.
    let tol = 1e-6 * s.fmax;
    let mut margin = f64::INFINITY;
    for (i, c) in model.contacts.iter().enumerate() {
        let n = ws.grasp.contact_normals[i];
        let f = force3(lam, i);
        assert!(
            f.norm() <= s.fmax + tol,
            "{label}: contact {i} ‖f‖ = {} > fmax",
            f.norm()
        );
        let cf = &sol.contacts[i];
        assert!(
            (cf.normal_force - n.dot(&f)).abs() < 1e-9 * (1.0 + f.norm()),
            "{label}: normal force"
        );
        assert!(
            (cf.tangential_force - (f - n * n.dot(&f))).norm() < 1e-9 * (1.0 + f.norm()),
            "{label}: tangential force"
        );
        if c.kind == ContactType::Complete {
            assert!(cf.margin.is_none());
            continue;
        }
        let fn_ = n.dot(&f);
        let ft = (f - n * fn_).norm();
        assert!(
            fn_ >= s.fmin - tol,
            "{label}: contact {i} λₙ = {fn_} < fmin"
        );
        let tors = if c.kind == ContactType::SoftFinger {
            lam[model.moment_offsets[i]] / s.torsional_coefficient
        } else {
            0.0
        };
        let cone = (ft * ft + tors * tors).sqrt();
        let mu = effective_mu(s, i);
        assert!(
            cone <= mu * fn_ + tol,
            "{label}: contact {i} outside its cone: {cone} > {}",
            mu * fn_
        );
        let mu_true = s.contact_mu.as_ref().map_or(s.mu, |m| m[i]);
        let mi = mu_true * fn_ - cone;
        assert!(
            (cf.margin.unwrap() - mi).abs() < 1e-9 * (1.0 + fn_),
            "{label}: margin of contact {i}"
        );
        margin = margin.min(mi);
    }
    if margin.is_finite() {
        assert!(
            (sol.friction_margin - margin).abs() < 1e-9 * (1.0 + margin.abs()),
            "{label}: friction margin"
        );
        assert!(
            sol.friction_margin >= -tol,
            "{label}: negative margin {}",
            sol.friction_margin
        );
    }
    // Angles: SynGrasp's SGcheckAngle on the force components.
    let angles = contact_angles(&lam.as_slice()[..3 * model.nc()], &ws.grasp.contact_normals);
    for (i, a) in angles.iter().enumerate() {
        assert!(
            (sol.contacts[i].angle - a).abs() < 1e-9,
            "{label}: angle {i}"
        );
    }
    // Objective value matches the solution.
    match s.objective {
        ForceObjective::Margin => assert!(
            (sol.objective_value - sol.friction_margin).abs() <= 1e-5 * s.fmax,
            "{label}: s = {} vs margin {}",
            sol.objective_value,
            sol.friction_margin
        ),
        ForceObjective::MinNormal => {
            let sum: f64 = sol
                .contacts
                .iter()
                .filter(|c| c.kind != ContactType::Complete)
                .map(|c| c.normal_force)
                .sum();
            assert!(
                (sol.objective_value - sum).abs() <= 1e-5 * (1.0 + sum),
                "{label}: Σλₙ"
            );
        }
        ForceObjective::MinTorque => assert!(
            (sol.objective_value - sol.tau.norm()).abs() <= 1e-5 * (1.0 + sol.tau.norm()),
            "{label}: ‖τ‖"
        ),
    }
}

/// The independent formulation: variables x = (λ, t), equalities Wᵀλ = Wᵀλ₀
/// (W ⊥ R(E)), cones through I − nnᵀ. `margin`: the fixed margin s of a
/// feasibility solve (objective absent); `objective`: minimise the objective.
enum Independent {
    Feasible(f64),
    Infeasible,
    Unknown(SolverStatus),
}

fn independent(
    model: &GraspModel,
    ws: &GraspWorkspace,
    s: &ForceSettings,
    lambda0: &DVector<f64>,
    margin: Option<f64>,
) -> Independent {
    let nl = model.nl;
    let nq = model.nq();
    let with_t = margin.is_none();
    let n = nl + 1;
    let wmat = complement(&range_basis(ws));
    // Rows: (A row over x, b) with slack b − A x in the cone.
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut cones = Vec::new();
    let neq = wmat.ncols();
    for k in 0..neq {
        let mut a = vec![0.0; n];
        for r in 0..nl {
            a[r] = wmat[(r, k)];
        }
        rows.push((a, wmat.column(k).dot(lambda0)));
    }
    // t itself is pinned in a feasibility solve.
    let mut a = vec![0.0; n];
    a[nl] = 1.0;
    if with_t {
        cones.push(SupportedConeT::ZeroConeT(neq));
    } else {
        rows.push((a, 0.0));
        cones.push(SupportedConeT::ZeroConeT(neq + 1));
    }
    let s_fixed = margin.unwrap_or(0.0);
    let mut nonneg = 0;
    for (i, c) in model.contacts.iter().enumerate() {
        if c.kind != ContactType::Complete {
            let nv = ws.grasp.contact_normals[i];
            let mut a = vec![0.0; n];
            for k in 0..3 {
                a[3 * i + k] = -nv[k];
            }
            rows.push((a, -s.fmin));
            nonneg += 1;
        }
    }
    if with_t && s.objective == ForceObjective::MinNormal {
        // t − Σ n·f ≥ 0
        let mut a = vec![0.0; n];
        a[nl] = -1.0;
        for (i, c) in model.contacts.iter().enumerate() {
            if c.kind != ContactType::Complete {
                let nv = ws.grasp.contact_normals[i];
                for k in 0..3 {
                    a[3 * i + k] = nv[k];
                }
            }
        }
        rows.push((a, 0.0));
        nonneg += 1;
    }
    if nonneg > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(nonneg));
    }
    for (i, c) in model.contacts.iter().enumerate() {
        let nv = ws.grasp.contact_normals[i];
        if c.kind != ContactType::Complete {
            let mu = effective_mu(s, i);
            let proj = nalgebra::Matrix3::identity() - nv * nv.transpose();
            let mut a = vec![0.0; n];
            for k in 0..3 {
                a[3 * i + k] = -mu * nv[k];
            }
            rows.push((a, -s_fixed));
            for r in 0..3 {
                let mut a = vec![0.0; n];
                for k in 0..3 {
                    a[3 * i + k] = -proj[(r, k)];
                }
                rows.push((a, 0.0));
            }
            let mut len = 4;
            if c.kind == ContactType::SoftFinger {
                let mut a = vec![0.0; n];
                a[model.moment_offsets[i]] = -1.0 / s.torsional_coefficient;
                rows.push((a, 0.0));
                len = 5;
            }
            cones.push(SupportedConeT::SecondOrderConeT(len));
        }
        rows.push((vec![0.0; n], s.fmax));
        for r in 0..3 {
            let mut a = vec![0.0; n];
            a[3 * i + r] = -1.0;
            rows.push((a, 0.0));
        }
        cones.push(SupportedConeT::SecondOrderConeT(4));
    }
    if with_t && s.objective == ForceObjective::MinTorque {
        let mut a = vec![0.0; n];
        a[nl] = -1.0;
        rows.push((a, 0.0));
        for k in 0..nq {
            let mut a = vec![0.0; n];
            for (l, v) in a.iter_mut().take(nl).enumerate() {
                *v = -ws.grasp.j[(l, k)];
            }
            rows.push((a, 0.0));
        }
        cones.push(SupportedConeT::SecondOrderConeT(nq + 1));
    }
    let m = rows.len();
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..n {
        for (r, row) in rows.iter().enumerate() {
            if row.0[c] != 0.0 {
                rowval.push(r);
                nzval.push(row.0[c]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let mut q = vec![0.0; n];
    if with_t {
        q[nl] = 1.0;
    }
    let p = CscMatrix::zeros((n, n));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Independent::Feasible(if with_t { solver.solution.x[nl] } else { 0.0 })
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Independent::Infeasible
        }
        other => Independent::Unknown(other),
    }
}

/// Bisection on s with feasibility-only solves: `(lo, hi)` with lo the largest
/// margin certified feasible and hi the smallest certified infeasible; `None`
/// when s = 0 is infeasible. A solve that ends without a verdict (next to the
/// optimum the feasible set has no interior) counts as "not certified
/// feasible" and moves hi only for the search, not for the certificate.
fn bisect_margin(
    model: &GraspModel,
    ws: &GraspWorkspace,
    s: &ForceSettings,
    lambda0: &DVector<f64>,
) -> Option<(f64, f64)> {
    let feasible = |m: f64| match independent(model, ws, s, lambda0, Some(m)) {
        Independent::Feasible(_) => Some(true),
        Independent::Infeasible => Some(false),
        Independent::Unknown(_) => None,
    };
    if feasible(0.0) != Some(true) {
        return None;
    }
    let mu_max = (0..model.nc())
        .map(|i| effective_mu(s, i))
        .fold(0.0, f64::max);
    let top = mu_max * s.fmax + 1.0;
    let (mut lo, mut hi, mut hi_cert) = (0.0, top, top);
    while hi - lo > 1e-7 * top {
        let mid = 0.5 * (lo + hi);
        match feasible(mid) {
            Some(true) => lo = mid,
            Some(false) => {
                hi = mid;
                hi_cert = mid;
            }
            None => hi = mid,
        }
    }
    Some((lo, hi_cert))
}

/// Solves with every objective and checks the result, optimal or infeasible,
/// against the independent formulation. Returns (optimal, infeasible) counts.
fn check_all_objectives(
    label: &str,
    model: &GraspModel,
    ws: &GraspWorkspace,
    base: &ForceSettings,
    w: &[f64],
) -> (usize, usize) {
    let (mut opt_n, mut inf_n) = (0, 0);
    for objective in OBJECTIVES {
        if objective == ForceObjective::Margin
            && model
                .contacts
                .iter()
                .all(|c| c.kind == ContactType::Complete)
        {
            continue;
        }
        let s = ForceSettings {
            objective,
            ..base.clone()
        };
        let mut opt = ForceOptimizer::new(model, s.clone()).unwrap();
        let sol = opt.solve(model, ws, w).unwrap().clone();
        let label = format!("{label} {}", objective.as_str());
        match &sol.status {
            ForceStatus::Optimal => {
                opt_n += 1;
                check_optimal(&label, model, ws, &s, w, &sol);
                if objective == ForceObjective::Margin {
                    let (lo, hi) =
                        bisect_margin(model, ws, &s, &sol.lambda0).unwrap_or_else(|| {
                            panic!("{label}: optimal but s = 0 infeasible independently")
                        });
                    let tol = 1e-6 * (1.0 + s.mu * s.fmax);
                    let v = sol.objective_value;
                    // No certified-feasible margin beats the optimum, no certified-
                    // infeasible one is below it, and the bisection closes on it.
                    assert!(v >= lo - tol && v <= hi + tol && v - lo <= 1e-4 * (1.0 + s.mu * s.fmax), "{label}: margin {v} vs bisection [{lo}, {hi}]; reduced {} iters {} contacts {:?} nh {}", sol.reduced_accuracy, sol.iterations, model.contacts.iter().map(|c| c.kind).collect::<Vec<_>>(), sol.y.len());
                } else {
                    match independent(model, ws, &s, &sol.lambda0, None) {
                        Independent::Feasible(v) => assert!(
                            (v - sol.objective_value).abs() <= 1e-6 * (1.0 + v.abs()),
                            "{label}: objective {} vs independent {v}",
                            sol.objective_value
                        ),
                        _ => panic!("{label}: independent formulation not solved"),
                    }
                }
            }
            ForceStatus::Infeasible { binding } => {
                inf_n += 1;
                assert!(!binding.is_empty(), "{label}: no constraint named");
                assert!(sol.lambda.iter().all(|v| *v == 0.0));
                let s0 = ForceSettings {
                    objective: ForceObjective::Margin,
                    ..s.clone()
                };
                let lam0 = sol.lambda0.clone();
                match independent(model, ws, &s0, &lam0, Some(0.0)) {
                    Independent::Infeasible => {}
                    // Shrunk cones (safety angle) make a problem infeasible that is
                    // feasible for the true cones: check with the objective's cones.
                    _ if objective != ForceObjective::Margin => {
                        assert!(
                            matches!(
                                independent(model, ws, &s, &lam0, None),
                                Independent::Infeasible | Independent::Unknown(_)
                            ),
                            "{label}: infeasible, but the independent formulation solves"
                        );
                    }
                    other => panic!(
                        "{label}: infeasible, but independent feasibility says {}",
                        match other {
                            Independent::Feasible(_) => "feasible".to_string(),
                            Independent::Unknown(s) => format!("{s:?}"),
                            Independent::Infeasible => unreachable!(),
                        }
                    ),
                }
            }
            ForceStatus::NumericalFailure { reason } => {
                panic!("{label}: numerical failure: {reason}")
            }
        }
    }
    (opt_n, inf_n)
}

fn settings_of(scenario: &Scenario) -> (ForceSettings, Vec<f64>) {
    match &scenario.force {
        Some(f) => (
            ForceSettings {
                mu: f.mu,
                fmin: f.fmin,
                fmax: f.fmax,
                ..ForceSettings::default()
            },
            f.w.clone().unwrap_or_else(|| vec![0.0; 6]),
        ),
        None => (ForceSettings::default(), vec![0.0; 6]),
    }
}

#[test]
fn every_reference_scenario_optimum_is_valid_and_optimal() {
    let (mut optimal, mut infeasible) = (0, 0);
    let mut cases = 0;
    for (name, scenario) in reference_scenarios() {
        let (model, q) = scenario.build().unwrap();
        let Some(ws) = analysed(&model, q.as_slice()) else {
            continue;
        };
        cases += 1;
        let (base, w) = settings_of(&scenario);
        // The scenario's own load, and a small load on the object (gravity-like
        // force plus a moment), for every particular solution.
        let load = [0.3, -0.2, -1.0, 2.0, -1.0, 0.5];
        for particular in [
            ParticularSolution::GraspStiffness,
            ParticularSolution::ContactStiffness,
            ParticularSolution::PseudoInverse,
        ] {
            let s = ForceSettings {
                particular,
                ..base.clone()
            };
            for wv in [&w[..], &load[..]] {
                let (o, i) = check_all_objectives(
                    &format!("{name} {} w={wv:?}", particular.as_str()),
                    &model,
                    &ws,
                    &s,
                    wv,
                );
                optimal += o;
                infeasible += i;
            }
        }
    }
    eprintln!(
        "reference scenarios: {cases} cases, {optimal} optimal and {infeasible} infeasible solves"
    );
    assert!(cases >= 10, "only {cases} analysable reference cases");
    assert!(
        optimal >= 30,
        "only {optimal} optimal solves: the checks barely ran"
    );
}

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
    let contacts = (0..nc)
        .map(|i| {
            let finger = i % hand.fingers.len();
            let links = hand.fingers[finger].joints.len();
            let kind = match rng.random_range(0..6) {
                0..=2 => ContactType::HardFinger,
                3 | 4 => ContactType::SoftFinger,
                _ => ContactType::Complete,
            };
            Contact::on_link(
                finger,
                rng.random_range(links.saturating_sub(2)..links),
                rng.random_range(0.5..=1.0),
                kind,
            )
        })
        .collect();
    let nq = hand.nq;
    let synergies = if rng.random_bool(0.6) {
        Synergies::identity(DVector::from_column_slice(q))
    } else {
        let nz = rng.random_range(2..=nq.min(6));
        Synergies::new(
            DMatrix::from_fn(nq, nz, |_, _| rng.random_range(-1.0..1.0)),
            DVector::from_column_slice(q),
        )
        .unwrap()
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
fn random_grasps_of_all_six_hands() {
    let mut rng = StdRng::seed_from_u64(2026);
    let (mut optimal, mut infeasible) = (0, 0);
    for name in HANDS {
        let hand = builtin::hand(name).unwrap();
        let mut done = 0;
        let mut tries = 0;
        while done < 6 && tries < 60 {
            tries += 1;
            let q = random_q(&hand, &mut rng);
            let model = random_model(&hand, &mut rng, &q);
            let Some(ws) = analysed(&model, &q) else {
                continue;
            };
            done += 1;
            let contact_mu = rng.random_bool(0.3).then(|| {
                (0..model.nc())
                    .map(|_| rng.random_range(0.2..1.2))
                    .collect()
            });
            let s = ForceSettings {
                contact_mu,
                mu: rng.random_range(0.3..1.0),
                fmin: rng.random_range(0.1..2.0),
                fmax: rng.random_range(10.0..50.0),
                torsional_coefficient: rng.random_range(0.5..5.0),
                ..ForceSettings::default()
            };
            let w: Vec<f64> = (0..6)
                .map(|k| {
                    if k < 3 {
                        rng.random_range(-2.0..2.0)
                    } else {
                        rng.random_range(-20.0..20.0)
                    }
                })
                .collect();
            for wv in [vec![0.0; 6], w] {
                let (o, i) = check_all_objectives(
                    &format!("{name} try {tries} w={wv:?}"),
                    &model,
                    &ws,
                    &s,
                    &wv,
                );
                optimal += o;
                infeasible += i;
            }
        }
        assert!(done >= 3, "{name}: only {done} analysable random grasps");
    }
    eprintln!("random grasps: {optimal} optimal, {infeasible} infeasible solves");
    assert!(optimal >= 40, "only {optimal} optimal solves");
}

fn tripod_settings(objective: ForceObjective) -> ForceSettings {
    ForceSettingsBuilder::default()
        .objective(objective)
        .mu(0.5)
        .fmin(1.0)
        .fmax(30.0)
        .build()
        .unwrap()
}

#[test]
fn fmax_too_small_for_the_load_is_infeasible_and_names_max_force() {
    let (model, ws) = common::tripod_analysed();
    // 100 N along z: three contacts of at most 30 N cannot carry it.
    let w = [0.0, 0.0, 100.0, 0.0, 0.0, 0.0];
    for objective in OBJECTIVES {
        let mut opt = ForceOptimizer::new(&model, tripod_settings(objective)).unwrap();
        let sol = opt.solve(&model, &ws, &w).unwrap();
        let ForceStatus::Infeasible { binding } = &sol.status else {
            panic!("{objective:?}: {:?}", sol.status)
        };
        // Without the fmax bounds the load is carried (below), so the
        // certificate must use them.
        assert!(
            binding.iter().any(|b| b.kind == ConstraintKind::MaxForce),
            "{objective:?}: {binding:?}"
        );
        eprintln!("fmax too small, {}: {binding:?}", objective.as_str());
        assert!(sol.lambda.iter().chain(sol.y.iter()).all(|v| v.is_finite()));
    }
    // With a larger fmax the same load is carried (friction permitting).
    let s = ForceSettings {
        fmax: 300.0,
        ..tripod_settings(ForceObjective::Margin)
    };
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    let sol = opt.solve(&model, &ws, &w).unwrap().clone();
    check_optimal("tripod fmax 300", &model, &ws, &s, &w, &sol);
}

#[test]
fn frictionless_contacts_under_a_moment_are_infeasible_and_name_the_cones() {
    let (model, ws) = common::tripod_analysed();
    // The normals meet at the object centre: without friction no moment about it.
    let w = [0.0, 0.0, 0.0, 0.0, 0.0, 50.0];
    for objective in OBJECTIVES {
        let s = ForceSettings {
            mu: 0.0,
            ..tripod_settings(objective)
        };
        let mut opt = ForceOptimizer::new(&model, s).unwrap();
        let sol = opt.solve(&model, &ws, &w).unwrap();
        let ForceStatus::Infeasible { binding } = &sol.status else {
            panic!("{objective:?}: {:?}", sol.status)
        };
        assert!(
            binding
                .iter()
                .any(|b| b.kind == ConstraintKind::FrictionCone),
            "{objective:?}: {binding:?}"
        );
    }
    // With friction the moment is carried.
    let s = tripod_settings(ForceObjective::Margin);
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    let sol = opt.solve(&model, &ws, &w).unwrap().clone();
    check_optimal("tripod μ 0.5 moment", &model, &ws, &s, &w, &sol);
}

#[test]
fn bad_input_is_a_typed_error_naming_the_field() {
    let (model, ws) = common::tripod_analysed();
    let field =
        |r: Result<ForceSettings, OptimizeError>| r.unwrap_err().field().unwrap().to_string();
    assert_eq!(
        field(ForceSettingsBuilder::default().mu(-0.1).build()),
        "mu"
    );
    assert_eq!(
        field(ForceSettingsBuilder::default().mu(f64::NAN).build()),
        "mu"
    );
    assert_eq!(
        field(ForceSettingsBuilder::default().fmin(5.0).fmax(2.0).build()),
        "fmin"
    );
    assert_eq!(
        field(ForceSettingsBuilder::default().fmax(f64::INFINITY).build()),
        "fmax"
    );
    assert_eq!(
        field(ForceSettingsBuilder::default().safety_angle(2.0).build()),
        "safety_angle"
    );
    assert_eq!(
        field(
            ForceSettingsBuilder::default()
                .torsional_coefficient(0.0)
                .build()
        ),
        "torsional_coefficient"
    );
    assert_eq!(
        field(
            ForceSettingsBuilder::default()
                .contact_mu(vec![0.5, -1.0, 0.5])
                .build()
        ),
        "contact_mu[1]"
    );
    let bad_len = ForceSettings {
        contact_mu: Some(vec![0.5; 2]),
        ..ForceSettings::default()
    };
    assert_eq!(
        ForceOptimizer::new(&model, bad_len).unwrap_err().field(),
        Some("contact_mu")
    );
    let mut opt = ForceOptimizer::new(&model, ForceSettings::default()).unwrap();
    assert_eq!(
        opt.solve(&model, &ws, &[0.0; 5]).unwrap_err().field(),
        Some("w")
    );
    assert_eq!(
        opt.solve(&model, &ws, &[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0])
            .unwrap_err()
            .field(),
        Some("w[2]")
    );
    // A workspace of another grasp.
    let mut other = common::tripod();
    other.force = None;
    other.contacts.truncate(2);
    other.contacts.push(other.contacts[0].clone());
    other.contacts[2].finger = 3;
    other.contacts.push(other.contacts[0].clone());
    other.contacts[3].finger = 4;
    let (m2, q2) = other.build().unwrap();
    let ws2 = analysed(&m2, q2.as_slice()).unwrap();
    assert!(matches!(
        opt.solve(&model, &ws2, &[0.0; 6]),
        Err(OptimizeError::ModelMismatch(_))
    ));
    // A model of the same size with other contact types.
    let mut soft = common::tripod();
    soft.force = None;
    for c in &mut soft.contacts {
        c.kind = ContactType::Complete;
    }
    soft.contacts[0].kind = ContactType::HardFinger;
    let (m3, q3) = soft.build().unwrap();
    let ws3 = analysed(&m3, q3.as_slice()).unwrap();
    assert!(matches!(
        opt.solve(&m3, &ws3, &[0.0; 6]),
        Err(OptimizeError::ModelMismatch(_))
    ));
    // A singular grasp is an error, not a status of the force problem.
    let mut two = common::tripod();
    two.force = None;
    two.contacts.truncate(2);
    let (m4, q4) = two.build().unwrap();
    let mut ws4 = GraspWorkspace::new(&m4);
    assert_eq!(
        update(&m4, &mut ws4, q4.as_slice()).unwrap(),
        GraspStatus::SingularGrasp
    );
    let mut opt4 = ForceOptimizer::new(&m4, ForceSettings::default()).unwrap();
    assert_eq!(
        opt4.solve(&m4, &ws4, &[0.0; 6]).unwrap_err(),
        OptimizeError::GraspNotReady(GraspStatus::SingularGrasp)
    );
    // Still usable after the errors.
    assert!(opt.solve(&model, &ws, &[0.0; 6]).unwrap().is_optimal());
}

#[test]
fn the_pattern_is_built_once_and_data_updates_track_the_configuration() {
    let (model, q) = common::tripod().build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    let s = tripod_settings(ForceObjective::Margin);
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    let mut qv: Vec<f64> = q.iter().copied().collect();
    let w = [0.2, -0.1, -1.0, 3.0, 0.0, -2.0];
    for k in 0..30 {
        qv[k % 20] += 2e-3;
        assert_eq!(update(&model, &mut ws, &qv).unwrap(), GraspStatus::Ok);
        let sol = opt.solve(&model, &ws, &w).unwrap().clone();
        check_optimal(&format!("step {k}"), &model, &ws, &s, &w, &sol);
        // A fresh optimiser (new pattern, new equilibration) agrees.
        let fresh = graspkit::forces::optimize_forces(&model, &ws, &w, s.clone()).unwrap();
        assert!(
            (fresh.objective_value - sol.objective_value).abs() < 1e-6 * s.fmax,
            "step {k}: {} vs {}",
            fresh.objective_value,
            sol.objective_value
        );
    }
    assert_eq!(opt.builds(), 1);
}

#[test]
fn soft_finger_torsion_and_bonded_contacts() {
    // Soft fingers: the torsional moment shares the friction budget, so a larger
    // torsional coefficient (more moment for the same cone) cannot lower the margin
    // under a moment load about the normal directions.
    let scen = reference_scenarios()
        .into_iter()
        .find(|(n, _)| n == "paradigmatic_soft_tripod_santello4")
        .unwrap()
        .1;
    let (model, q) = scen.build().unwrap();
    let ws = analysed(&model, q.as_slice()).unwrap();
    let w = [0.0, 0.0, 0.0, 20.0, -10.0, 30.0];
    let mut last: Option<f64> = None;
    for e in [0.25, 1.0, 4.0, 16.0, 64.0] {
        let s = ForceSettings {
            torsional_coefficient: e,
            ..tripod_settings(ForceObjective::Margin)
        };
        let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
        let sol = opt.solve(&model, &ws, &w).unwrap().clone();
        eprintln!(
            "soft tripod e = {e}: {} margin {}",
            sol.status.as_str(),
            sol.friction_margin
        );
        match (&sol.status, last) {
            (ForceStatus::Optimal, _) => {
                check_optimal(&format!("soft tripod e={e}"), &model, &ws, &s, &w, &sol);
                assert!(
                    sol.friction_margin >= last.unwrap_or(f64::NEG_INFINITY) - 1e-6,
                    "margin fell from {last:?} to {} at e = {e}",
                    sol.friction_margin
                );
                last = Some(sol.friction_margin);
            }
            (ForceStatus::Infeasible { .. }, None) => {}
            (other, _) => panic!("e = {e}: {other:?} after an optimum at a smaller e"),
        }
    }
    assert!(
        last.is_some(),
        "no torsional coefficient carries the moment"
    );
    // Bonded (complete) contacts only: the margin objective has nothing to measure.
    let mut all_complete = scen.clone();
    for c in &mut all_complete.contacts {
        c.kind = ContactType::Complete;
    }
    let (m3, q3) = all_complete.build().unwrap();
    assert_eq!(
        ForceOptimizer::new(&m3, ForceSettings::default()).unwrap_err(),
        OptimizeError::NoFrictionalContact
    );
    let ws3 = analysed(&m3, q3.as_slice()).unwrap();
    let s = ForceSettings {
        objective: ForceObjective::MinTorque,
        ..ForceSettings::default()
    };
    let mut opt = ForceOptimizer::new(&m3, s.clone()).unwrap();
    let sol = opt.solve(&m3, &ws3, &w).unwrap().clone();
    check_optimal("bonded tripod min_torque", &m3, &ws3, &s, &w, &sol);
}

// ---------------------------------------------------------------------------
// SynGrasp's procedure: minimise V(y) = SGVcost(λ = −G⁺w + E y) with
// Nelder–Mead (fminsearch's coefficients and default initial simplex).

fn nelder_mead(
    f: &dyn Fn(&[f64]) -> f64,
    x0: &[f64],
    max_evals: usize,
    tol: f64,
) -> (Vec<f64>, f64) {
    let n = x0.len();
    // fminsearch's initial simplex: 5 % of each nonzero coordinate, 0.00025 for zeros.
    let mut simplex: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] = if x[i] != 0.0 { 1.05 * x[i] } else { 0.00025 };
        simplex.push(x);
    }
    let mut fv: Vec<f64> = simplex.iter().map(|x| f(x)).collect();
    let mut evals = n + 1;
    let (rho, chi, psi, sigma) = (1.0, 2.0, 0.5, 0.5);
    while evals < max_evals {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| fv[a].total_cmp(&fv[b]));
        simplex = idx.iter().map(|&i| simplex[i].clone()).collect();
        fv = idx.iter().map(|&i| fv[i]).collect();
        let spread_x = simplex[1..]
            .iter()
            .flat_map(|x| x.iter().zip(&simplex[0]).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        let spread_f = fv[1..]
            .iter()
            .map(|v| (v - fv[0]).abs())
            .fold(0.0, f64::max);
        if spread_x <= tol && spread_f <= tol {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|k| simplex[..n].iter().map(|x| x[k]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|k| centroid[k] + t * (simplex[n][k] - centroid[k]))
                .collect()
        };
        let xr = along(-rho);
        let fr = f(&xr);
        evals += 1;
        if fr < fv[0] {
            let xe = along(-rho * chi);
            let fe = f(&xe);
            evals += 1;
            if fe < fr {
                simplex[n] = xe;
                fv[n] = fe;
            } else {
                simplex[n] = xr;
                fv[n] = fr;
            }
        } else if fr < fv[n - 1] {
            simplex[n] = xr;
            fv[n] = fr;
        } else {
            let (xc, fc, accept) = if fr < fv[n] {
                let xc = along(-psi * rho);
                let fc = f(&xc);
                (xc, fc, fc <= fr)
            } else {
                let xc = along(psi);
                let fc = f(&xc);
                (xc, fc, fc < fv[n])
            };
            evals += 1;
            if accept {
                simplex[n] = xc;
                fv[n] = fc;
            } else {
                for i in 1..=n {
                    simplex[i] = (0..n)
                        .map(|k| simplex[0][k] + sigma * (simplex[i][k] - simplex[0][k]))
                        .collect();
                    fv[i] = f(&simplex[i]);
                }
                evals += n;
            }
        }
    }
    let best = (0..=n).min_by(|&a, &b| fv[a].total_cmp(&fv[b])).unwrap();
    (simplex[best].clone(), fv[best])
}

fn margin_of(lambda: &[f64], normals: &[Vector3<f64>], mu: f64) -> f64 {
    normals
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let f = Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]);
            let fn_ = n.dot(&f);
            mu * fn_ - (f - n * fn_).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn tripod_margin_optimum_beats_syngrasp_fminsearch() {
    let (model, ws) = common::tripod_analysed();
    let s = tripod_settings(ForceObjective::Margin);
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    let w = [0.0; 6];
    let sol = opt.solve(&model, &ws, &w).unwrap().clone();
    check_optimal("tripod", &model, &ws, &s, &w, &sol);
    let e = ws.subspaces.internal_forces().into_owned();
    let normals = ws.grasp.contact_normals.clone();
    let params = VcostParams {
        mu: 0.5,
        fmin: 1.0,
        fmax: 30.0,
        k: 0.01,
    };
    let lambda_of = |y: &[f64]| -> Vec<f64> {
        (&e * DVector::from_column_slice(y))
            .iter()
            .copied()
            .collect()
    };
    let v = |y: &[f64]| vcost(&lambda_of(y), &normals, &params);
    let nh = e.ncols();
    // SynGrasp's call: fminsearch defaults (200·n evaluations, TolX = TolFun = 1e-4)
    // from y0 = 0, and a generous run (restarted from its own result) for V's
    // actual local minimum.
    let (y_fm, v_fm) = nelder_mead(&v, &vec![0.0; nh], 200 * nh, 1e-4);
    let mut y_nm = y_fm.clone();
    let mut v_nm = v_fm;
    for _ in 0..20 {
        let (y, val) = nelder_mead(&v, &y_nm, 20_000, 1e-12);
        let done = (v_nm - val).abs() <= 1e-12 * v_nm.abs();
        y_nm = y;
        v_nm = val;
        if done {
            break;
        }
    }
    let m_fm = margin_of(&lambda_of(&y_fm), &normals, 0.5);
    let m_nm = margin_of(&lambda_of(&y_nm), &normals, 0.5);
    eprintln!(
        "tripod: margin optimum {:.6} (s = {:.6}); fminsearch defaults: V = {v_fm:.6e}, margin {m_fm:.6}; converged Nelder–Mead: V = {v_nm:.6e}, margin {m_nm:.6}",
        sol.friction_margin, sol.objective_value
    );
    assert!(v_nm <= v_fm);
    assert!(
        sol.friction_margin >= m_fm - 1e-9,
        "{} < fminsearch {m_fm}",
        sol.friction_margin
    );
    assert!(
        sol.friction_margin >= m_nm - 1e-9,
        "{} < Nelder–Mead {m_nm}",
        sol.friction_margin
    );
    // The margin optimum is inside every SGVcost constraint too.
    let l = sol.lambda.as_slice();
    for (i, n) in normals.iter().enumerate() {
        let f = force3(&sol.lambda, i);
        assert!(f.dot(n) >= 1.0 - 1e-6 && f.norm() <= 30.0 + 1e-6);
        let _ = l;
    }
}

#[test]
fn a_change_of_internal_force_dimension_rebuilds_the_problem() {
    // three_fingered, contacts at the ends of link 1: with every joint at 0 the
    // hand is singular and R(P) has dimension 2; elsewhere 3.
    let hand = builtin::hand("three_fingered").unwrap();
    let contacts = (0..3)
        .map(|finger| Contact::on_link(finger, 1, 1.0, ContactType::HardFinger))
        .collect();
    let q0 = vec![0.0; hand.nq];
    let q1: Vec<f64> = (0..hand.nq)
        .map(|j| ((7 + 13 * j) % 17) as f64 / 17.0 - 0.2)
        .collect();
    let model = GraspModel::new(
        hand,
        Synergies::identity(DVector::from_column_slice(&q0)),
        contacts,
        ObjectSpec::default(),
        &StiffnessSpec::default(),
    )
    .unwrap();
    let ws0 = analysed(&model, &q0).unwrap();
    let ws1 = analysed(&model, &q1).unwrap();
    assert_eq!(ws0.subspaces.internal_forces_dim(), 2);
    assert_eq!(ws1.subspaces.internal_forces_dim(), 3);
    let s = ForceSettings {
        mu: 0.8,
        fmin: 0.5,
        ..ForceSettings::default()
    };
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    let w = [0.0; 6];
    for (k, ws) in [&ws1, &ws0, &ws0, &ws1, &ws1].into_iter().enumerate() {
        let sol = opt.solve(&model, ws, &w).unwrap().clone();
        let fresh = graspkit::forces::optimize_forces(&model, ws, &w, s.clone()).unwrap();
        assert_eq!(sol.status.as_str(), fresh.status.as_str(), "step {k}");
        assert_eq!(sol.y.len(), ws.subspaces.internal_forces_dim());
        eprintln!(
            "nh {}: {} {}",
            sol.y.len(),
            sol.status.as_str(),
            sol.objective_value
        );
        if sol.is_optimal() {
            check_optimal(&format!("step {k}"), &model, ws, &s, &w, &sol);
            assert!((sol.objective_value - fresh.objective_value).abs() < 1e-6 * s.fmax);
        }
    }
    // Built for nh = 3, rebuilt for 2, kept, rebuilt for 3, kept.
    assert_eq!(opt.builds(), 3);
}

#[test]
fn data_updates_stay_exact_when_the_load_changes_by_orders_of_magnitude() {
    // clarabel keeps the equilibration of the first data it was set up with; the
    // later solves must still be as exact as a fresh set-up.
    let (model, ws) = common::tripod_analysed();
    let s = ForceSettings {
        fmax: 300.0,
        ..tripod_settings(ForceObjective::Margin)
    };
    let mut opt = ForceOptimizer::new(&model, s.clone()).unwrap();
    for (k, scale) in [0.0, 1e-3, 1.0, 30.0, 100.0, 0.0, 5.0]
        .into_iter()
        .enumerate()
    {
        let w: Vec<f64> = [0.3, -0.2, -1.0, 2.0, -1.0, 0.5]
            .iter()
            .map(|v| v * scale)
            .collect();
        let sol = opt.solve(&model, &ws, &w).unwrap().clone();
        let fresh = graspkit::forces::optimize_forces(&model, &ws, &w, s.clone()).unwrap();
        assert_eq!(sol.status.as_str(), fresh.status.as_str(), "scale {scale}");
        if sol.is_optimal() {
            check_optimal(&format!("scale {scale}"), &model, &ws, &s, &w, &sol);
            assert!(
                (sol.objective_value - fresh.objective_value).abs() < 1e-6 * s.fmax,
                "step {k}"
            );
        }
    }
    assert_eq!(opt.builds(), 1);
}

#[test]
fn an_iteration_limit_is_a_numerical_failure_without_nan() {
    let (model, ws) = common::tripod_analysed();
    // clarabel's iteration limit (the dense method's own is fixed).
    let s = ForceSettingsBuilder::default()
        .max_iter(2)
        .solver(graspkit::forces::SolverChoice::Clarabel)
        .build()
        .unwrap();
    let mut opt = ForceOptimizer::new(&model, s).unwrap();
    let sol = opt
        .solve(&model, &ws, &[0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
        .unwrap();
    let ForceStatus::NumericalFailure { reason } = &sol.status else {
        panic!("{:?}", sol.status)
    };
    assert!(reason.contains("MaxIterations"), "{reason}");
    assert_eq!(sol.status.as_str(), "numerical_failure");
    let values = sol
        .lambda
        .iter()
        .chain(sol.y.iter())
        .chain(sol.tau.iter())
        .chain(sol.delta_zr.iter());
    assert!(values.copied().all(|v| v == 0.0));
    assert!(sol.friction_margin == 0.0 && sol.objective_value == 0.0);
}

#[test]
fn grasp_stiffness_particular_solution_is_the_quasistatic_response_to_the_load() {
    // Solve the compliant model's equations for the load w with the synergy
    // references held (Δz_r = 0), unknowns (Δu, Δq, Δz, λ):
    //   λ = Kc (J Δq − Gᵀ Δu),  G λ = −w,  Jᵀλ = Kq (S Δz − Δq),  SᵀJᵀλ = −Kz Δz,
    // and compare λ with the default λ₀ = −Keq Gᵀ (G Keq Gᵀ)⁻¹ w.
    let mut rng = StdRng::seed_from_u64(11);
    let mut checked = 0;
    for name in HANDS {
        let hand = builtin::hand(name).unwrap();
        for _ in 0..4 {
            let q = random_q(&hand, &mut rng);
            let model = random_model(&hand, &mut rng, &q);
            let Some(ws) = analysed(&model, &q) else {
                continue;
            };
            let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
            let w: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            let g = &ws.grasp.g;
            let j = &ws.grasp.j;
            let s = model.synergies.s();
            let n = 6 + nq + nz + nl;
            let (iu, iq, iz, il) = (0, 6, 6 + nq, 6 + nq + nz);
            let mut a = DMatrix::zeros(n, n);
            let mut b = DVector::zeros(n);
            let kc_j = &model.kc * j;
            let kc_gt = &model.kc * g.transpose();
            a.view_mut((0, il), (nl, nl)).fill_with_identity();
            a.view_mut((0, iq), (nl, nq)).copy_from(&(-&kc_j));
            a.view_mut((0, iu), (nl, 6)).copy_from(&kc_gt);
            a.view_mut((nl, il), (6, nl)).copy_from(g);
            for k in 0..6 {
                b[nl + k] = -w[k];
            }
            let r3 = nl + 6;
            a.view_mut((r3, il), (nq, nl)).copy_from(&j.transpose());
            a.view_mut((r3, iz), (nq, nz))
                .copy_from(&(-(&model.kq * s)));
            a.view_mut((r3, iq), (nq, nq)).copy_from(&model.kq);
            let r4 = r3 + nq;
            a.view_mut((r4, il), (nz, nl))
                .copy_from(&(s.transpose() * j.transpose()));
            a.view_mut((r4, iz), (nz, nz)).copy_from(&model.kz);
            let Some(x) = a.lu().solve(&b) else { continue };
            let lam = x.rows(il, nl).into_owned();
            let settings = ForceSettings {
                objective: ForceObjective::MinTorque,
                ..ForceSettings::default()
            };
            let sol = graspkit::forces::optimize_forces(&model, &ws, &w, settings).unwrap();
            let d = (&lam - &sol.lambda0).norm();
            assert!(
                d <= 1e-8 * (1.0 + lam.norm()),
                "{name}: λ₀ differs from the quasi-static response by {d:e}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 12, "only {checked} grasps checked");
}

#[test]
fn the_exported_cone_program_is_the_solved_one() {
    let (model, ws) = common::tripod_analysed();
    let w = [0.3, -0.2, -2.0, 0.01, 0.0, -0.005];
    for objective in OBJECTIVES {
        let s = tripod_settings(objective);
        let mut opt = ForceOptimizer::new(&model, s).unwrap();
        let sol = opt.solve(&model, &ws, &w).unwrap().clone();
        assert!(sol.is_optimal(), "{objective:?}: {:?}", sol.status);
        let p = opt.conic_program().expect("a program after a solve");
        let nh = sol.y.len();
        assert_eq!(
            (p.cols, p.a.len(), p.b.len(), p.q.len()),
            (nh + 1, p.rows * (nh + 1), p.rows, nh + 1)
        );
        assert_eq!(p.nonneg + p.soc.iter().sum::<usize>(), p.rows);
        // The optimiser's point: x = (y, t), s = b − A x in the cones, qᵀx its
        // objective (clarabel minimises; the margin objective maximises t).
        let mut x = sol.y.as_slice().to_vec();
        x.push(sol.objective_value);
        let a = DMatrix::from_column_slice(p.rows, p.cols, &p.a);
        let slack = DVector::from_column_slice(&p.b) - &a * DVector::from_column_slice(&x);
        let tol = 1e-7 * (1.0 + p.b.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        assert!(
            slack.rows(0, p.nonneg).iter().all(|&v| v >= -tol),
            "{objective:?}: orthant"
        );
        let mut r = p.nonneg;
        for &len in &p.soc {
            let c = slack.rows(r, len);
            assert!(
                c.rows(1, len - 1).norm() <= c[0] + tol,
                "{objective:?}: cone at row {r}"
            );
            r += len;
        }
        // Solved on its own by clarabel: the same optimal value.
        let csc = CscMatrix::from(
            a.row_iter()
                .map(|row| row.iter().copied().collect::<Vec<_>>())
                .collect::<Vec<_>>()
                .as_slice(),
        );
        let mut cones = vec![SupportedConeT::NonnegativeConeT(p.nonneg)];
        cones.extend(p.soc.iter().map(|&l| SupportedConeT::SecondOrderConeT(l)));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .unwrap();
        let pz = CscMatrix::zeros((p.cols, p.cols));
        let mut solver = DefaultSolver::new(&pz, &p.q, &csc, &p.b, &cones, settings).unwrap();
        solver.solve();
        assert_eq!(
            solver.solution.status,
            SolverStatus::Solved,
            "{objective:?}"
        );
        let own: f64 = p.q.iter().zip(&x).map(|(q, x)| q * x).sum();
        assert!(
            (solver.solution.obj_val - own).abs() <= 1e-6 * (1.0 + own.abs()),
            "{objective:?}: clarabel {} against {own}",
            solver.solution.obj_val
        );
    }
    // A solve refused before the program (a wrench of 5 values) leaves none.
    let mut opt = ForceOptimizer::new(&model, tripod_settings(ForceObjective::Margin)).unwrap();
    assert!(opt.conic_program().is_none());
    opt.solve(&model, &ws, &w).unwrap();
    assert!(opt.conic_program().is_some());
    assert!(opt.solve(&model, &ws, &w[..5]).is_err());
    assert!(opt.conic_program().is_none());
}
