//! The result of a solve: its status, the contact forces λ = λ₀ + E y and what
//! follows from them (joint torques, synergy reference, per-contact forces and
//! friction margins).

use super::{BindingConstraint, ForceObjective, ForceSettings};
use crate::analysis::GraspWorkspace;
use crate::model::contact::ContactType;
use crate::model::grasp::GraspModel;
use nalgebra::{DMatrix, DMatrixView, DVector, Vector3};
use std::time::Duration;

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceStatus {
    /// The optimum was found (see [`ForceSolution::reduced_accuracy`]).
    Optimal,
    /// No contact force satisfies the constraints. `binding` lists the cones and
    /// bounds of clarabel's certificate, largest share first (the margin
    /// objective's own s ≥ 0 is left out: it only says "inside the cones"; see
    /// [`BindingConstraint`]).
    Infeasible {
        /// The constraints that together admit no force.
        binding: Vec<BindingConstraint>,
    },
    /// The solver stopped without an answer (iteration or time limit,
    /// numerical trouble).
    NumericalFailure {
        /// clarabel's status, in words.
        reason: String,
    },
}

impl ForceStatus {
    /// `optimal`, `infeasible` or `numerical_failure`.
    pub fn as_str(&self) -> &'static str {
        match self {
            ForceStatus::Optimal => "optimal",
            ForceStatus::Infeasible { .. } => "infeasible",
            ForceStatus::NumericalFailure { .. } => "numerical_failure",
        }
    }
}

/// The solver that answered a force problem ([`ForceSolution::solver`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceSolver {
    /// graspkit's warm active-set Newton method, started from the previous
    /// optimum's active set, with its primal–dual certificate of optimality
    /// ([`SolverChoice::Auto`](super::SolverChoice::Auto)).
    ActiveSet,
    /// graspkit's dense interior-point method, with its certificate of
    /// optimality ([`SolverChoice::Auto`](super::SolverChoice::Auto)).
    DenseIpm,
    /// clarabel.
    Clarabel,
}

impl ForceSolver {
    /// `active_set`, `dense_ipm` or `clarabel`.
    pub fn as_str(self) -> &'static str {
        match self {
            ForceSolver::ActiveSet => "active_set",
            ForceSolver::DenseIpm => "dense_ipm",
            ForceSolver::Clarabel => "clarabel",
        }
    }
}

/// The force at one contact of an optimal solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    /// Contact model.
    pub kind: ContactType,
    /// Normal force λₙ = n·f (positive: pushing on the object).
    pub normal_force: f64,
    /// Tangential force f − λₙ n.
    pub tangential_force: Vector3<f64>,
    /// Moment transmitted by the contact, world frame (zero for a hard finger;
    /// along the normal for a soft finger).
    pub moment: Vector3<f64>,
    /// Friction coefficient used.
    pub mu: f64,
    /// Friction margin μλₙ − ‖λₜ‖ (soft finger: μλₙ − ‖(λₜ, m/e)‖); `None`
    /// for a bonded (complete) contact.
    pub margin: Option<f64>,
    /// Angle between force and normal line, SynGrasp's `SGcheckAngle`
    /// (asin(‖f × n‖/‖f‖)), radians.
    pub angle: f64,
}

/// The result of [`ForceOptimizer::solve`](super::ForceOptimizer::solve). Vectors are sized for the model and
/// are meaningful only when `status` is [`ForceStatus::Optimal`] (zero otherwise,
/// never NaN).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceSolution {
    /// Outcome.
    pub status: ForceStatus,
    /// Objective solved.
    pub objective: ForceObjective,
    /// Optimal objective value: the margin s, Σλₙ or ‖Jᵀλ‖.
    pub objective_value: f64,
    /// Contact forces λ (nl, in H's row order: 3 force components per contact,
    /// then the moment components).
    pub lambda: DVector<f64>,
    /// The particular solution λ₀ used (nl).
    pub lambda0: DVector<f64>,
    /// Internal-force coordinates: λ = λ₀ + E y (nh).
    pub y: DVector<f64>,
    /// The orthonormal basis E of the controllable internal forces R(P) in which
    /// `y` is expressed (nl × nh).
    ///
    /// It is the Gram–Schmidt orthonormalisation of P V, V the co-range basis of
    /// [`crate::analysis::subspace::ControllableSubspaces::force_zr`]: in exact arithmetic
    /// the same as [`crate::analysis::subspace::ControllableSubspaces::internal_forces`]
    /// (column by column, signs included), but built from P itself so that
    /// G E = 0 and P Δz_r = E y hold to rounding also where the SVD's left
    /// singular vectors are less accurate (nalgebra 0.34's SVD reconstructs some
    /// 9 × 4 P only to ~1e-5 relative).
    pub basis: DMatrix<f64>,
    /// Minimum-norm synergy reference change with P Δz_r = E y (nz).
    pub delta_zr: DVector<f64>,
    /// Joint torques Jᵀλ (nq).
    pub tau: DVector<f64>,
    /// Per-contact forces.
    pub contacts: Vec<ContactForce>,
    /// Smallest friction margin over the hard and soft contacts.
    pub friction_margin: f64,
    /// clarabel accepted the point only at its reduced tolerances.
    pub reduced_accuracy: bool,
    /// The solver whose answer this is: an optimum certified by the dense
    /// interior-point method, or clarabel's answer (every infeasible problem is
    /// clarabel's); `None` when no solver ran (a rank-deficient basis).
    pub solver: Option<ForceSolver>,
    /// Interior-point iterations of the solver that answered (of both solves when a solve without
    /// refinement was repeated with it: [`ForceOptimizer::refinement_retries`](super::ForceOptimizer::refinement_retries)).
    pub iterations: u32,
    /// Time of the whole solve (λ₀, data update, clarabel, post-processing).
    pub solve_time: Duration,
}

impl ForceSolution {
    pub(super) fn new(model: &GraspModel, objective: ForceObjective) -> Self {
        ForceSolution {
            status: ForceStatus::NumericalFailure {
                reason: "not solved".into(),
            },
            objective,
            objective_value: 0.0,
            lambda: DVector::zeros(model.nl),
            lambda0: DVector::zeros(model.nl),
            y: DVector::zeros(0),
            basis: DMatrix::zeros(model.nl, 0),
            delta_zr: DVector::zeros(model.nz()),
            tau: DVector::zeros(model.nq()),
            contacts: model
                .contacts
                .iter()
                .map(|c| ContactForce {
                    kind: c.kind,
                    normal_force: 0.0,
                    tangential_force: Vector3::zeros(),
                    moment: Vector3::zeros(),
                    mu: 0.0,
                    margin: None,
                    angle: 0.0,
                })
                .collect(),
            friction_margin: 0.0,
            reduced_accuracy: false,
            solver: None,
            iterations: 0,
            solve_time: Duration::ZERO,
        }
    }

    /// `true` when the status is [`ForceStatus::Optimal`].
    pub fn is_optimal(&self) -> bool {
        self.status == ForceStatus::Optimal
    }

    pub(super) fn clear(&mut self) {
        self.lambda.fill(0.0);
        self.y.fill(0.0);
        self.basis.fill(0.0);
        self.delta_zr.fill(0.0);
        self.tau.fill(0.0);
        self.objective_value = 0.0;
        self.friction_margin = 0.0;
        for c in &mut self.contacts {
            c.normal_force = 0.0;
            c.tangential_force = Vector3::zeros();
            c.moment = Vector3::zeros();
            c.margin = None;
            c.angle = 0.0;
        }
    }

    pub(super) fn fail(&mut self, reason: String) {
        self.clear();
        self.status = ForceStatus::NumericalFailure { reason };
    }

    /// λ, τ, Δz_r and the per-contact quantities from `self.y`, with the basis
    /// E (nl × nh) and R of P V = E R (`r`: its nh × nh block is used), `u` a
    /// buffer of at least nh values.
    pub(super) fn fill_from_y(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        settings: &ForceSettings,
        e: DMatrixView<'_, f64>,
        r: &DMatrix<f64>,
        u: &mut DVector<f64>,
    ) {
        let sol = self;
        let nh = sol.y.len();
        sol.basis.copy_from(&e);
        sol.lambda.copy_from(&sol.lambda0);
        sol.lambda.gemv(1.0, &e, &sol.y, 1.0);
        ws.grasp.jt.mul_to(&sol.lambda, &mut sol.tau);
        // Δz_r = V R⁻¹ y: then P Δz_r = P V R⁻¹ y = E y, and Δz_r ∈ R(V) = N(P)^⊥
        // is the minimum-norm solution.
        let r = r.view((0, 0), (nh, nh));
        let mut u = u.rows_mut(0, nh);
        u.copy_from(&sol.y);
        for i in (0..nh).rev() {
            let mut acc = u[i];
            for k in i + 1..nh {
                acc -= r[(i, k)] * u[k];
            }
            u[i] = acc / r[(i, i)];
        }
        let v = ws.subspaces.force_zr();
        sol.delta_zr.gemv(1.0, &v, &u, 0.0);
        let s = settings;
        let mut margin = f64::INFINITY;
        for (i, c) in model.contacts.iter().enumerate() {
            let n = ws.grasp.contact_normals[i];
            let f = Vector3::new(
                sol.lambda[3 * i],
                sol.lambda[3 * i + 1],
                sol.lambda[3 * i + 2],
            );
            let fnorm = f.norm();
            let normal = n.dot(&f);
            let tangential = f - n * normal;
            let off = model.moment_offsets[i];
            let moment = match c.kind {
                ContactType::HardFinger => Vector3::zeros(),
                ContactType::SoftFinger => n * sol.lambda[off],
                ContactType::Complete => {
                    Vector3::new(sol.lambda[off], sol.lambda[off + 1], sol.lambda[off + 2])
                }
            };
            let mu = s.mu_of(i);
            let m = match c.kind {
                ContactType::HardFinger => Some(mu * normal - tangential.norm()),
                ContactType::SoftFinger => {
                    let mt = sol.lambda[off] / s.torsional_coefficient;
                    Some(mu * normal - (tangential.norm_squared() + mt * mt).sqrt())
                }
                ContactType::Complete => None,
            };
            if let Some(m) = m {
                margin = margin.min(m);
            }
            let angle = if fnorm == 0.0 {
                0.0
            } else {
                (f.cross(&n).norm() / fnorm).clamp(0.0, 1.0).asin()
            };
            sol.contacts[i] = ContactForce {
                kind: c.kind,
                normal_force: normal,
                tangential_force: tangential,
                moment,
                mu,
                margin: m,
                angle,
            };
        }
        sol.friction_margin = if margin.is_finite() { margin } else { 0.0 };
    }
}
