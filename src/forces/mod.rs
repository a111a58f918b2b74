//! Internal-force optimisation: the contact forces a grasp should apply, chosen
//! as the exact optimum of a second-order cone program (SOCP) solved by
//! [`clarabel`].
//!
//! # Problem
//! The contact forces are λ = λ₀(w) + E y: λ₀ a particular solution of
//! G λ = −w for the external wrench w on the object (see [`ParticularSolution`]),
//! E an orthonormal basis of the controllable internal forces R(P) (only what
//! the synergies can produce; see [`ForceSolution::basis`]) and y the unknown.
//! G λ = −w therefore holds by construction for every y, and the conic program
//! has only nh + 1 variables (nh = dim R(P) ≤ nz). The synergy reference that
//! produces the optimum is Δz_r with P Δz_r = E y, minimum norm.
//!
//! Per contact i with inward unit normal nᵢ, normal force λₙᵢ = nᵢ·fᵢ and
//! tangential force λₜᵢ = fᵢ − λₙᵢ nᵢ (fᵢ the three force components):
//!
//! * **hard finger**: friction cone ‖λₜᵢ‖ ≤ μᵢ λₙᵢ;
//! * **soft finger**: the elliptic model of the coupled tangential force and
//!   torsional moment mᵢ (Howe–Cutkosky, Kao–Cutkosky):
//!   ‖(λₜᵢ, mᵢ/e)‖ ≤ μᵢ λₙᵢ, with e the torsional coefficient
//!   ([`ForceSettings::torsional_coefficient`], a length in the model's unit:
//!   the largest torsional moment a unit normal force can carry, over μ);
//! * **complete** contacts are bonded (glued, welded) constraints — that is what
//!   transmitting all six components means — so they get no friction cone, no
//!   lower normal-force bound (they can pull) and free moments; only ‖fᵢ‖ ≤ fmax.
//!   They do not enter the friction margin, and the [`ForceObjective::Margin`]
//!   objective needs at least one hard or soft contact.
//! * bounds for hard and soft contacts: fmin ≤ λₙᵢ and ‖fᵢ‖ ≤ fmax (force
//!   components only: moments have other units).
//! * a palm contact ([`crate::model::contact::Contact::on_palm`]) is constrained by its
//!   type like any contact; its rows of J are zero, so its force loads no joint
//!   (τ = Jᵀλ) and the synergies change it only through the object's motion.
//!
//! # Objectives
//! Each is a single SOCP solve (x = (y, t), t an epigraph variable):
//!
//! * [`ForceObjective::Margin`] (default): maximise s subject to
//!   ‖(λₜᵢ, mᵢ/e)‖ ≤ μᵢ λₙᵢ − s for every frictional contact, the bounds, and
//!   s ≥ 0 (so an optimum is a force that satisfies every constraint; when none
//!   exists the result is [`ForceStatus::Infeasible`]). This is what SynGrasp's
//!   barrier cost V(y) (`SGVcost`, minimised by `fminsearch`) aims at, solved to
//!   global optimality.
//! * [`ForceObjective::MinNormal`]: minimise Σ λₙᵢ with every cone shrunk by
//!   [`ForceSettings::safety_angle`].
//! * [`ForceObjective::MinTorque`]: minimise ‖Jᵀλ‖ (SynGrasp's `SGCFtau`
//!   idea) within the (safety-shrunk) cones and the bounds.
//!
//! The safety angle does not apply to the margin objective, which keeps its
//! distance from the true cones by construction.
//!
//! # Re-solving
//! [`ForceOptimizer`] builds the problem structure (cones and the sparsity
//! pattern of A) once per contact set, objective and nh, and for later updates
//! only overwrites the numbers of A and b through clarabel's `update_A` /
//! `update_b` (presolve off, structural zeros kept). A change of nh (the rank of
//! P changes with the configuration, rarely) rebuilds it; [`ForceOptimizer::builds`]
//! counts those. clarabel keeps the equilibration (row and column scaling) it
//! computed at set-up; the tests check that later solves stay as exact as a
//! fresh set-up when the load changes by orders of magnitude.
//!
//! Measured on the project's 2-core machine (`benches/optimize.rs`, medians of
//! three runs while other builds shared the machine): the margin solve takes
//! 72–98 µs for 3 and 149–217 µs for 5 fingertip contacts (SynGrasp's
//! fminsearch: 118 ms); a fresh set-up adds up to about 60 µs. Most of the time
//! is clarabel's 8–13 interior-point iterations. The margin objective solves
//! without clarabel's iterative refinement ([`Refinement::Auto`]): on the replay
//! benchmark's grasp (paradigmatic hand, 5 fingertip contacts) 2.04 M instead of
//! 3.01 M instructions per solve (callgrind, `examples/force_tuning.rs`) with the
//! same residuals; `tests/optimize_refinement.rs` pins the forces to the refined
//! solve's.
//!
//! # Infeasibility
//! When no force satisfies the constraints, clarabel returns a Farkas
//! certificate: a dual ray z ∈ K* with Aᵀz = 0 and bᵀz < 0, i.e. a nonnegative
//! combination of the constraints that is contradictory. The constraints with a
//! nonzero share of that combination are the ones that make the problem
//! infeasible; [`ForceStatus::Infeasible`] lists them, largest share first.

pub mod checks;

use crate::analysis::quasistatic::{spd_inverse6, spd_solve_in_place};
use crate::analysis::{GraspStatus, GraspWorkspace};
use crate::model::contact::ContactType;
use crate::model::grasp::GraspModel;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};
use std::time::{Duration, Instant};
use thiserror::Error;

/// What the optimiser minimises or maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ForceObjective {
    /// Maximise the smallest friction margin μᵢλₙᵢ − ‖λₜᵢ‖ over the contacts.
    #[default]
    Margin,
    /// Minimise the sum of normal forces, cones shrunk by the safety angle.
    MinNormal,
    /// Minimise the joint torques ‖Jᵀλ‖, cones shrunk by the safety angle.
    MinTorque,
}

impl ForceObjective {
    /// The name used on the command line and in reports (`margin`, `min_normal`,
    /// `min_torque`).
    pub fn as_str(self) -> &'static str {
        match self {
            ForceObjective::Margin => "margin",
            ForceObjective::MinNormal => "min_normal",
            ForceObjective::MinTorque => "min_torque",
        }
    }
}

impl std::str::FromStr for ForceObjective {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "margin" => Ok(ForceObjective::Margin),
            "min_normal" => Ok(ForceObjective::MinNormal),
            "min_torque" => Ok(ForceObjective::MinTorque),
            other => Err(format!(
                "unknown objective `{other}` (known: margin, min_normal, min_torque)"
            )),
        }
    }
}

/// How the external wrench is distributed over the contacts: the particular
/// solution λ₀ of G λ₀ = −w.
///
/// The default is [`ParticularSolution::GraspStiffness`]: it is the force
/// distribution the compliant quasi-static model itself predicts for the load w
/// with the synergy references held (Δz_r = 0): with Keq = (Kc⁻¹ + J Kq⁻¹ Jᵀ +
/// J S Kz⁻¹ Sᵀ Jᵀ)⁻¹ the contacts' equivalent stiffness, λ₀ = −Keq Gᵀ (G Keq
/// Gᵀ)⁻¹ w. λ₀ + P Δz_r is then exactly the force the model predicts for a
/// reference change Δz_r, so the Δz_r reported with the optimum produces the
/// optimum. With synergies R(P) is smaller than N(G), and the choice of λ₀
/// changes the feasible set λ₀ + R(P): only the physically realised λ₀ gives
/// forces the hand can reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParticularSolution {
    /// −G⁺ w, SynGrasp's choice (`SGVcost`): the minimum-norm distribution,
    /// which ignores the stiffness.
    PseudoInverse,
    /// −Kc Gᵀ (G Kc Gᵀ)⁻¹ w: contact compliance only (the limit of a rigid hand).
    ContactStiffness,
    /// −Keq Gᵀ (G Keq Gᵀ)⁻¹ w with the equivalent stiffness of contacts, joints
    /// and synergies in series (the grasp stiffness K = G Keq Gᵀ). Default.
    #[default]
    GraspStiffness,
}

impl ParticularSolution {
    /// The name used on the command line and in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ParticularSolution::PseudoInverse => "pseudo_inverse",
            ParticularSolution::ContactStiffness => "contact_stiffness",
            ParticularSolution::GraspStiffness => "grasp_stiffness",
        }
    }
}

impl std::str::FromStr for ParticularSolution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pseudo_inverse" => Ok(ParticularSolution::PseudoInverse),
            "contact_stiffness" => Ok(ParticularSolution::ContactStiffness),
            "grasp_stiffness" => Ok(ParticularSolution::GraspStiffness),
            other => Err(format!(
                "unknown particular solution `{other}` (known: grasp_stiffness, contact_stiffness, pseudo_inverse)"
            )),
        }
    }
}

/// Iterative refinement of clarabel's KKT solves
/// ([`ForceSettings::iterative_refinement`]).
///
/// clarabel factors a regularised KKT matrix (a static shift of 1e-8 on its
/// diagonal, needed because the cost has no quadratic term) and by default
/// refines every solve with it against the unshifted matrix. That refinement
/// is a third of a margin solve's instructions (3.01 M → 2.04 M per
/// solve on the replay benchmark's grasp, callgrind; `examples/force_tuning.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Refinement {
    /// Off for [`ForceObjective::Margin`], on for the other objectives; a
    /// margin solve that clarabel does not finish (numerical error,
    /// insufficient progress, iteration limit, a point with reduced accuracy) is
    /// solved again with refinement on. Default.
    ///
    /// Measured on the replay benchmark's grasp (paradigmatic hand, 5
    /// fingertip contacts, 1000 configurations along Santello synergy 1, with
    /// and without a load: 2000 solves, `examples/force_tuning.rs`): the same
    /// iterations and statuses, residuals no larger (worst primal residual
    /// 3.8e-11 vs 1.1e-9, worst cone or bound violation 6.6e-10 vs 5.3e-8 N,
    /// dual residual 9.3e-11 and relative gap 1.0e-8 for both), the margin
    /// within 7.6e-9 N and λ within 4.1e-6 N of the refined solve (the replay
    /// benchmark's 1002 solves: 3.5e-9 and 2.2e-6 N). The refined solve itself
    /// lies 5.5e-4 N (λ) and 7.6e-8 N (margin) from a solve at 1e-10
    /// tolerances: the margin objective is flat in λ near its optimum (λ moves
    /// 10⁴ times more than the margin), so clarabel's 1e-8 tolerances fix λ only
    /// to about 5e-4 N, and the difference is far below that. Without
    /// refinement `min_torque` ends in `NumericalError` or
    /// `InsufficientProgress` on some grasps of the test suite, so it and
    /// `min_normal` keep it.
    #[default]
    Auto,
    /// Always on (clarabel's default).
    On,
    /// Always off.
    Off,
}

impl Refinement {
    /// The name used in reports (`auto`, `on`, `off`).
    pub fn as_str(self) -> &'static str {
        match self {
            Refinement::Auto => "auto",
            Refinement::On => "on",
            Refinement::Off => "off",
        }
    }

    /// Whether the first solve of `objective` refines.
    pub fn enabled_for(self, objective: ForceObjective) -> bool {
        match self {
            Refinement::Auto => objective != ForceObjective::Margin,
            Refinement::On => true,
            Refinement::Off => false,
        }
    }
}

/// Errors: input that does not describe a valid force problem. An infeasible
/// problem is not an error but a [`ForceStatus`].
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OptimizeError {
    /// A setting or input value is not acceptable.
    #[error("{field}: {message}")]
    Invalid {
        /// The field: a [`ForceSettings`] field name (`mu`, `fmin`, `fmax`,
        /// `contact_mu[2]`, …) or `w`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The workspace holds no valid analysis (singular grasp or hand).
    #[error("the grasp analysis is not valid ({0:?}): no internal forces are defined")]
    GraspNotReady(GraspStatus),
    /// The workspace's last update counted the internal forces without
    /// computing their basis ([`crate::analysis::SubspaceDetail::RankOnly`]):
    /// call [`GraspWorkspace::ensure_subspace_bases`] first.
    #[error("the workspace holds no internal-force basis (a rank-only update): call ensure_subspace_bases")]
    NoBasis,
    /// The workspace was not built for this model.
    #[error("the workspace does not belong to this model: {0}")]
    ModelMismatch(String),
    /// The margin objective needs a contact with friction.
    #[error("objective margin: the grasp has no hard- or soft-finger contact, so no friction margin exists")]
    NoFrictionalContact,
    /// clarabel refused the problem data (a bug in the formulation, reported
    /// rather than panicking).
    #[error("solver setup failed: {0}")]
    Solver(String),
}

impl OptimizeError {
    /// The field at fault, where the error is about one field.
    pub fn field(&self) -> Option<&str> {
        match self {
            OptimizeError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }
}

fn invalid(field: impl Into<String>, message: impl Into<String>) -> OptimizeError {
    OptimizeError::Invalid {
        field: field.into(),
        message: message.into(),
    }
}

/// Settings of the force optimisation (build them with [`ForceSettingsBuilder`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceSettings {
    /// Objective. Default [`ForceObjective::Margin`].
    pub objective: ForceObjective,
    /// Particular solution λ₀. Default [`ParticularSolution::GraspStiffness`].
    pub particular: ParticularSolution,
    /// Friction coefficient of every contact (≥ 0). Default 0.5.
    pub mu: f64,
    /// Per-contact friction coefficients, overriding `mu` (one per contact).
    pub contact_mu: Option<Vec<f64>>,
    /// Smallest normal force of a hard or soft contact, N (≥ 0). Default 1.
    pub fmin: f64,
    /// Largest force magnitude ‖fᵢ‖, N (finite, ≥ fmin, > 0). Default 30.
    pub fmax: f64,
    /// Angle by which `min_normal` and `min_torque` shrink every friction cone,
    /// radians, in [0, π/2). A cone whose friction angle atan μ is not larger
    /// collapses to its axis. Default 5° (0.0873 rad).
    pub safety_angle: f64,
    /// Torsional coefficient e of the soft-finger elliptic model
    /// ‖(λₜ, m/e)‖ ≤ μ λₙ: a length in the hand model's unit (mm for the
    /// built-in hands), > 0. Default 1 (a contact patch of a few mm: for a
    /// uniform circular patch of radius a, e = 2a/3).
    pub torsional_coefficient: f64,
    /// clarabel's absolute duality-gap tolerance. Default 1e-8.
    pub tol_gap_abs: f64,
    /// clarabel's relative duality-gap tolerance. Default 1e-8.
    pub tol_gap_rel: f64,
    /// clarabel's feasibility tolerance. Default 1e-8.
    pub tol_feas: f64,
    /// clarabel's iteration limit. Default 100.
    pub max_iter: u32,
    /// clarabel's iterative refinement of each KKT solve. Default
    /// [`Refinement::Auto`]: off for the margin objective (a third of its cost,
    /// no loss of accuracy measured), on for the others.
    pub iterative_refinement: Refinement,
    /// Time limit per solve, seconds (infinite: none). Default infinite.
    pub time_limit: f64,
}

impl Default for ForceSettings {
    fn default() -> Self {
        ForceSettings {
            objective: ForceObjective::Margin,
            particular: ParticularSolution::GraspStiffness,
            mu: 0.5,
            contact_mu: None,
            fmin: 1.0,
            fmax: 30.0,
            safety_angle: 5f64.to_radians(),
            torsional_coefficient: 1.0,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            max_iter: 100,
            iterative_refinement: Refinement::Auto,
            time_limit: f64::INFINITY,
        }
    }
}

impl ForceSettings {
    /// Checks every value; with `contacts`, also the length of `contact_mu`.
    ///
    /// # Errors
    /// [`OptimizeError::Invalid`] naming the field.
    pub fn validate(&self, contacts: Option<usize>) -> Result<(), OptimizeError> {
        let mu_ok = |v: f64| v.is_finite() && v >= 0.0;
        if !mu_ok(self.mu) {
            return Err(invalid(
                "mu",
                format!("must be finite and ≥ 0, got {}", self.mu),
            ));
        }
        if let Some(m) = &self.contact_mu {
            if let Some(i) = m.iter().position(|&v| !mu_ok(v)) {
                return Err(invalid(
                    format!("contact_mu[{i}]"),
                    format!("must be finite and ≥ 0, got {}", m[i]),
                ));
            }
            if let Some(nc) = contacts {
                if m.len() != nc {
                    return Err(invalid(
                        "contact_mu",
                        format!("has {} values, the grasp has {nc} contacts", m.len()),
                    ));
                }
            }
        }
        if !(self.fmin.is_finite() && self.fmin >= 0.0) {
            return Err(invalid(
                "fmin",
                format!("must be finite and ≥ 0, got {}", self.fmin),
            ));
        }
        if !(self.fmax.is_finite() && self.fmax > 0.0) {
            return Err(invalid(
                "fmax",
                format!("must be finite and > 0, got {}", self.fmax),
            ));
        }
        if self.fmin > self.fmax {
            return Err(invalid(
                "fmin",
                format!(
                    "fmin = {} exceeds fmax = {}: no normal force fits",
                    self.fmin, self.fmax
                ),
            ));
        }
        if !(self.safety_angle.is_finite()
            && self.safety_angle >= 0.0
            && self.safety_angle < std::f64::consts::FRAC_PI_2)
        {
            return Err(invalid(
                "safety_angle",
                format!("must be in [0, π/2) radians, got {}", self.safety_angle),
            ));
        }
        if !(self.torsional_coefficient.is_finite() && self.torsional_coefficient > 0.0) {
            return Err(invalid(
                "torsional_coefficient",
                format!("must be finite and > 0, got {}", self.torsional_coefficient),
            ));
        }
        for (name, v) in [
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return Err(invalid(name, format!("must be in (0, 1), got {v}")));
            }
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", "must be at least 1"));
        }
        if self.time_limit.is_nan() || self.time_limit <= 0.0 {
            return Err(invalid(
                "time_limit",
                format!("must be > 0 seconds, got {}", self.time_limit),
            ));
        }
        Ok(())
    }

    fn mu_of(&self, contact: usize) -> f64 {
        self.contact_mu.as_ref().map_or(self.mu, |m| m[contact])
    }

    fn clarabel(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(self.max_iter)
            .time_limit(self.time_limit)
            .tol_gap_abs(self.tol_gap_abs)
            .tol_gap_rel(self.tol_gap_rel)
            .tol_feas(self.tol_feas)
            .iterative_refinement_enable(self.iterative_refinement.enabled_for(self.objective))
            .build()
            .unwrap_or_default()
    }
}

/// Builder of [`ForceSettings`], clarabel style: start from the defaults, set
/// what differs, [`build`](ForceSettingsBuilder::build) validates.
///
/// ```
/// use graspkit::forces::{ForceObjective, ForceSettingsBuilder};
/// let s = ForceSettingsBuilder::default()
///     .objective(ForceObjective::MinNormal)
///     .mu(0.8)
///     .fmin(0.5)
///     .fmax(20.0)
///     .build()
///     .unwrap();
/// assert_eq!(s.mu, 0.8);
/// assert!(ForceSettingsBuilder::default().fmin(5.0).fmax(2.0).build().is_err());
/// ```
#[derive(Debug, Clone, Default)]
pub struct ForceSettingsBuilder {
    settings: ForceSettings,
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident: $t:ty) => {
        $(#[$doc])*
        pub fn $name(mut self, value: $t) -> Self {
            self.settings.$name = value;
            self
        }
    };
}

impl ForceSettingsBuilder {
    setter!(
        /// Sets [`ForceSettings::objective`].
        objective: ForceObjective
    );
    setter!(
        /// Sets [`ForceSettings::particular`].
        particular: ParticularSolution
    );
    setter!(
        /// Sets [`ForceSettings::mu`].
        mu: f64
    );
    setter!(
        /// Sets [`ForceSettings::fmin`].
        fmin: f64
    );
    setter!(
        /// Sets [`ForceSettings::fmax`].
        fmax: f64
    );
    setter!(
        /// Sets [`ForceSettings::safety_angle`] (radians).
        safety_angle: f64
    );
    setter!(
        /// Sets [`ForceSettings::torsional_coefficient`].
        torsional_coefficient: f64
    );
    setter!(
        /// Sets [`ForceSettings::tol_gap_abs`].
        tol_gap_abs: f64
    );
    setter!(
        /// Sets [`ForceSettings::tol_gap_rel`].
        tol_gap_rel: f64
    );
    setter!(
        /// Sets [`ForceSettings::tol_feas`].
        tol_feas: f64
    );
    setter!(
        /// Sets [`ForceSettings::max_iter`].
        max_iter: u32
    );
    setter!(
        /// Sets [`ForceSettings::iterative_refinement`].
        iterative_refinement: Refinement
    );
    setter!(
        /// Sets [`ForceSettings::time_limit`] (seconds).
        time_limit: f64
    );

    /// Sets per-contact friction coefficients ([`ForceSettings::contact_mu`]).
    pub fn contact_mu(mut self, mu: Vec<f64>) -> Self {
        self.settings.contact_mu = Some(mu);
        self
    }

    /// Validates and returns the settings.
    ///
    /// # Errors
    /// [`OptimizeError::Invalid`] naming the field.
    pub fn build(self) -> Result<ForceSettings, OptimizeError> {
        self.settings.validate(None)?;
        Ok(self.settings)
    }
}

/// Which constraint of the force problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintKind {
    /// λₙᵢ ≥ fmin.
    MinNormalForce,
    /// ‖fᵢ‖ ≤ fmax.
    MaxForce,
    /// The friction cone (soft finger: with the torsional moment), with the
    /// margin s for the margin objective.
    FrictionCone,
    /// s ≥ 0 of the margin objective: every force inside its cone.
    MarginNonnegative,
    /// The objective's epigraph (min_normal, min_torque).
    Objective,
}

impl ConstraintKind {
    /// Name used in reports (`min_normal_force`, `max_force`, `friction_cone`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ConstraintKind::MinNormalForce => "min_normal_force",
            ConstraintKind::MaxForce => "max_force",
            ConstraintKind::FrictionCone => "friction_cone",
            ConstraintKind::MarginNonnegative => "margin_nonnegative",
            ConstraintKind::Objective => "objective",
        }
    }
}

/// A constraint named by an infeasibility certificate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BindingConstraint {
    /// The constraint.
    pub kind: ConstraintKind,
    /// Its contact (`None` for constraints of the whole problem).
    pub contact: Option<usize>,
    /// Its share of the certificate's combination, in (0, 1]; the shares of
    /// all listed constraints sum to at most 1.
    pub weight: f64,
}

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceStatus {
    /// The optimum was found (see [`ForceSolution::reduced_accuracy`]).
    Optimal,
    /// No contact force satisfies the constraints. `binding` lists the cones and
    /// bounds of clarabel's certificate, largest share first (the margin
    /// objective's own s ≥ 0 is left out: it only says "inside the cones").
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

/// The result of [`ForceOptimizer::solve`]. Vectors are sized for the model and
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
    /// Interior-point iterations (of both solves when a solve without
    /// refinement was repeated with it: [`ForceOptimizer::refinement_retries`]).
    pub iterations: u32,
    /// Time of the whole solve (λ₀, data update, clarabel, post-processing).
    pub solve_time: Duration,
}

impl ForceSolution {
    fn new(model: &GraspModel, objective: ForceObjective) -> Self {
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
            iterations: 0,
            solve_time: Duration::ZERO,
        }
    }

    /// `true` when the status is [`ForceStatus::Optimal`].
    pub fn is_optimal(&self) -> bool {
        self.status == ForceStatus::Optimal
    }
}

/// One conic constraint block.
#[derive(Debug, Clone, Copy)]
struct Block {
    kind: ConstraintKind,
    contact: Option<usize>,
    start: usize,
    len: usize,
    soc: bool,
}

/// The fixed structure of one problem: rows, cones and A's pattern.
struct Structure {
    nh: usize,
    m: usize,
    blocks: Vec<Block>,
    /// Rows whose slack depends on λ (they get a nonzero per y column).
    lam_rows: Vec<usize>,
    /// Coefficient of t in each row's slack (structurally nonzero where ≠ 0).
    d: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    solver: Option<DefaultSolver<f64>>,
}

/// A reusable internal-force optimiser for one grasp model and settings.
///
/// # Example
/// ```
/// use graspkit::analysis::{update, GraspWorkspace};
/// use graspkit::formats::scenario::Scenario;
/// use graspkit::forces::{ForceOptimizer, ForceSettings};
/// let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json")).unwrap();
/// let (model, q) = Scenario::from_json(&text).unwrap().build().unwrap();
/// let mut ws = GraspWorkspace::new(&model);
/// update(&model, &mut ws, q.as_slice()).unwrap();
/// let mut opt = ForceOptimizer::new(&model, ForceSettings::default()).unwrap();
/// let sol = opt.solve(&model, &ws, &[0.0; 6]).unwrap();
/// assert!(sol.is_optimal());
/// assert!(sol.friction_margin > 0.0);
/// ```
pub struct ForceOptimizer {
    settings: ForceSettings,
    clarabel_settings: DefaultSettings<f64>,
    structure: Option<Structure>,
    builds: usize,
    /// Solves repeated with refinement on ([`Refinement::Auto`]).
    refinement_retries: usize,
    /// Contact models of the model the optimiser was built for.
    kinds: Vec<ContactType>,
    /// Slack coefficients on λ, one row per constraint row (m × nl).
    c: DMatrix<f64>,
    /// Constant of each row's slack.
    e: Vec<f64>,
    ce: DMatrix<f64>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    comp: DMatrix<f64>,
    x6: DMatrix<f64>,
    /// Orthonormal basis of R(P) used for λ = λ₀ + E y (nl × nh, in the first
    /// nh columns of an nl × nz buffer).
    basis: DMatrix<f64>,
    /// P V = E R: R upper triangular (nh × nh block of an nz × nz buffer).
    r: DMatrix<f64>,
    /// R⁻¹ y.
    u: DVector<f64>,
    solution: ForceSolution,
}

impl std::fmt::Debug for ForceOptimizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ForceOptimizer")
            .field("settings", &self.settings)
            .field("builds", &self.builds)
            .finish_non_exhaustive()
    }
}

fn tangent_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    // Cross with the axis least aligned with n: well conditioned.
    let a = n.iamin();
    let mut axis = Vector3::zeros();
    axis[a] = 1.0;
    let t1 = n.cross(&axis).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

fn frictional(kind: ContactType) -> bool {
    kind != ContactType::Complete
}

impl ForceOptimizer {
    /// An optimiser for `model` with `settings`.
    ///
    /// # Errors
    /// Invalid settings, or [`OptimizeError::NoFrictionalContact`] for the margin
    /// objective on a grasp of bonded contacts only.
    pub fn new(model: &GraspModel, settings: ForceSettings) -> Result<Self, OptimizeError> {
        settings.validate(Some(model.nc()))?;
        if settings.objective == ForceObjective::Margin
            && !model.contacts.iter().any(|c| frictional(c.kind))
        {
            return Err(OptimizeError::NoFrictionalContact);
        }
        let nl = model.nl;
        Ok(ForceOptimizer {
            clarabel_settings: settings.clarabel(),
            solution: ForceSolution::new(model, settings.objective),
            settings,
            structure: None,
            builds: 0,
            refinement_retries: 0,
            kinds: model.contacts.iter().map(|c| c.kind).collect(),
            c: DMatrix::zeros(0, nl),
            e: Vec::new(),
            ce: DMatrix::zeros(0, 0),
            a_nz: Vec::new(),
            b: Vec::new(),
            q: Vec::new(),
            comp: DMatrix::zeros(nl, nl),
            x6: DMatrix::zeros(nl, 6),
            basis: DMatrix::zeros(nl, model.nz()),
            r: DMatrix::zeros(model.nz(), model.nz()),
            u: DVector::zeros(model.nz()),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ForceSettings {
        &self.settings
    }

    /// clarabel's settings, before the first solve (experiments only, as in
    /// `examples/force_tuning.rs`: they bypass [`ForceSettings::validate`]).
    #[doc(hidden)]
    pub fn clarabel_settings_mut(&mut self) -> &mut DefaultSettings<f64> {
        &mut self.clarabel_settings
    }

    /// clarabel's information on the last solve (experiments only).
    #[doc(hidden)]
    pub fn clarabel_info(&self) -> Option<&clarabel::solver::DefaultInfo<f64>> {
        self.structure
            .as_ref()
            .and_then(|s| s.solver.as_ref())
            .map(|s| &s.info)
    }

    /// The last solution.
    pub fn solution(&self) -> &ForceSolution {
        &self.solution
    }

    /// How many times the conic problem was set up from scratch (once, plus once
    /// per change of the internal-force dimension nh).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// How many solves without iterative refinement ([`Refinement::Auto`], margin
    /// objective) clarabel did not finish, so that they were repeated with it.
    pub fn refinement_retries(&self) -> usize {
        self.refinement_retries
    }

    /// Rows and cones of the problem for nh internal-force directions.
    fn structure(&self, model: &GraspModel, nh: usize) -> (Structure, usize) {
        let obj = self.settings.objective;
        let mut blocks = Vec::new();
        let mut d = Vec::new();
        let mut lam = Vec::new();
        let mut push = |blocks: &mut Vec<Block>,
                        kind,
                        contact,
                        len: usize,
                        soc: bool,
                        dt: &[f64],
                        lr: &[bool]| {
            let start = d.len();
            blocks.push(Block {
                kind,
                contact,
                start,
                len,
                soc,
            });
            d.extend_from_slice(dt);
            lam.extend_from_slice(lr);
        };
        // Scalar rows first (one nonnegative cone), then the second-order cones.
        for (i, c) in model.contacts.iter().enumerate() {
            if frictional(c.kind) {
                push(
                    &mut blocks,
                    ConstraintKind::MinNormalForce,
                    Some(i),
                    1,
                    false,
                    &[0.0],
                    &[true],
                );
            }
        }
        match obj {
            ForceObjective::Margin => push(
                &mut blocks,
                ConstraintKind::MarginNonnegative,
                None,
                1,
                false,
                &[1.0],
                &[false],
            ),
            ForceObjective::MinNormal => push(
                &mut blocks,
                ConstraintKind::Objective,
                None,
                1,
                false,
                &[1.0],
                &[true],
            ),
            ForceObjective::MinTorque => {}
        }
        let n_nonneg = blocks.iter().map(|b: &Block| b.len).sum::<usize>();
        for (i, c) in model.contacts.iter().enumerate() {
            if frictional(c.kind) {
                let len = if c.kind == ContactType::SoftFinger {
                    4
                } else {
                    3
                };
                let mut dt = vec![0.0; len];
                if obj == ForceObjective::Margin {
                    dt[0] = -1.0;
                }
                push(
                    &mut blocks,
                    ConstraintKind::FrictionCone,
                    Some(i),
                    len,
                    true,
                    &dt,
                    &vec![true; len],
                );
            }
            push(
                &mut blocks,
                ConstraintKind::MaxForce,
                Some(i),
                4,
                true,
                &[0.0; 4],
                &[false, true, true, true],
            );
        }
        if obj == ForceObjective::MinTorque {
            let nq = model.nq();
            let mut dt = vec![0.0; nq + 1];
            dt[0] = 1.0;
            let mut lr = vec![true; nq + 1];
            lr[0] = false;
            push(
                &mut blocks,
                ConstraintKind::Objective,
                None,
                nq + 1,
                true,
                &dt,
                &lr,
            );
        }
        let m = d.len();
        let mut cones = Vec::new();
        if n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_nonneg));
        }
        for b in blocks.iter().filter(|b| b.soc) {
            cones.push(SupportedConeT::SecondOrderConeT(b.len));
        }
        let lam_rows = (0..m).filter(|&r| lam[r]).collect();
        (
            Structure {
                nh,
                m,
                blocks,
                lam_rows,
                d,
                cones,
                solver: None,
            },
            m,
        )
    }

    /// Fills the λ-coefficients `c` and constants `e` of every row for the
    /// current geometry.
    fn fill_rows(&mut self, model: &GraspModel, ws: &GraspWorkspace) {
        let st = self.structure.as_ref().expect("structure built");
        let s = &self.settings;
        self.c.fill(0.0);
        self.e.iter_mut().for_each(|v| *v = 0.0);
        let shrink = s.objective != ForceObjective::Margin;
        for b in &st.blocks {
            let r = b.start;
            match (b.kind, b.contact) {
                (ConstraintKind::MinNormalForce, Some(i)) => {
                    let n = ws.grasp.contact_normals[i];
                    for k in 0..3 {
                        self.c[(r, 3 * i + k)] = n[k];
                    }
                    self.e[r] = -s.fmin;
                }
                (ConstraintKind::FrictionCone, Some(i)) => {
                    let n = ws.grasp.contact_normals[i];
                    let mu = s.mu_of(i);
                    let mu_eff = if shrink {
                        (mu.atan() - s.safety_angle).max(0.0).tan()
                    } else {
                        mu
                    };
                    let (t1, t2) = tangent_basis(&n);
                    for k in 0..3 {
                        self.c[(r, 3 * i + k)] = mu_eff * n[k];
                        self.c[(r + 1, 3 * i + k)] = t1[k];
                        self.c[(r + 2, 3 * i + k)] = t2[k];
                    }
                    if b.len == 4 {
                        self.c[(r + 3, model.moment_offsets[i])] = 1.0 / s.torsional_coefficient;
                    }
                }
                (ConstraintKind::MaxForce, Some(i)) => {
                    self.e[r] = s.fmax;
                    for k in 0..3 {
                        self.c[(r + 1 + k, 3 * i + k)] = 1.0;
                    }
                }
                (ConstraintKind::Objective, None) if !b.soc => {
                    // t − Σ λₙ ≥ 0 over the frictional contacts.
                    for (i, c) in model.contacts.iter().enumerate() {
                        if frictional(c.kind) {
                            let n = ws.grasp.contact_normals[i];
                            for k in 0..3 {
                                self.c[(r, 3 * i + k)] = -n[k];
                            }
                        }
                    }
                }
                (ConstraintKind::Objective, None) => {
                    // (t, Jᵀλ) in the second-order cone.
                    for k in 0..model.nq() {
                        for l in 0..model.nl {
                            self.c[(r + 1 + k, l)] = ws.grasp.j[(l, k)];
                        }
                    }
                }
                _ => {}
            }
        }
    }

    /// Builds (or rebuilds) the structure for `nh` and the buffers.
    fn ensure_structure(&mut self, model: &GraspModel, nh: usize) {
        if self.structure.as_ref().is_some_and(|s| s.nh == nh) {
            return;
        }
        let (st, m) = self.structure(model, nh);
        self.c = DMatrix::zeros(m, model.nl);
        self.e = vec![0.0; m];
        self.ce = DMatrix::zeros(m, nh);
        let nnz_t = st.d.iter().filter(|&&v| v != 0.0).count();
        self.a_nz = vec![0.0; nh * st.lam_rows.len() + nnz_t];
        self.b = vec![0.0; m];
        self.q = vec![0.0; nh + 1];
        self.q[nh] = if self.settings.objective == ForceObjective::Margin {
            -1.0
        } else {
            1.0
        };
        self.solution.y = DVector::zeros(nh);
        self.solution.basis = DMatrix::zeros(model.nl, nh);
        self.structure = Some(st);
    }

    /// The CSC pattern of A for the current structure.
    fn pattern(&self) -> (Vec<usize>, Vec<usize>) {
        let st = self.structure.as_ref().expect("structure built");
        let mut colptr = Vec::with_capacity(st.nh + 2);
        let mut rowval = Vec::with_capacity(self.a_nz.len());
        colptr.push(0);
        for _ in 0..st.nh {
            rowval.extend_from_slice(&st.lam_rows);
            colptr.push(rowval.len());
        }
        rowval.extend((0..st.m).filter(|&r| st.d[r] != 0.0));
        colptr.push(rowval.len());
        (colptr, rowval)
    }

    /// λ₀ for the wrench `w` into `self.solution.lambda0`.
    fn particular(&mut self, ws: &GraspWorkspace, w: &Vector6<f64>) -> Result<(), OptimizeError> {
        let l0 = &mut self.solution.lambda0;
        if w.iter().all(|&v| v == 0.0) {
            l0.fill(0.0);
            return Ok(());
        }
        let singular = || OptimizeError::GraspNotReady(GraspStatus::SingularGrasp);
        match self.settings.particular {
            ParticularSolution::PseudoInverse => {
                let inv = spd_inverse6(&ws.grasp.ggt).ok_or_else(singular)?;
                let v = inv * w;
                ws.grasp.gt.mul_to(&v, l0);
            }
            ParticularSolution::ContactStiffness => {
                let v = ws.qs.gkg_inv * w;
                ws.qs.kc_gt.mul_to(&v, l0);
            }
            ParticularSolution::GraspStiffness => {
                // X = Ceq⁻¹ Gᵀ, K = G X (the grasp stiffness), λ₀ = −X K⁻¹ w.
                self.comp.copy_from(&ws.stiffness.compliance);
                self.x6.copy_from(&ws.grasp.gt);
                if !spd_solve_in_place(&mut self.comp, &mut self.x6) {
                    return Err(OptimizeError::GraspNotReady(GraspStatus::SingularHand));
                }
                let mut k = nalgebra::Matrix6::zeros();
                crate::math::linalg::mul_to(&ws.grasp.g, &self.x6, &mut k);
                let k = (k + k.transpose()) * 0.5;
                let inv = spd_inverse6(&k).ok_or_else(singular)?;
                let v = inv * w;
                self.x6.mul_to(&v, l0);
            }
        }
        l0.neg_mut();
        Ok(())
    }

    /// Solves the force problem for the grasp analysed in `ws` (by
    /// [`crate::analysis::update`] with `model`) under the external wrench `w`
    /// (6: force, then moment about the object centre, in the model's units).
    ///
    /// # Errors
    /// A wrench of the wrong length or not finite (field `w`), a workspace without
    /// a valid analysis, or a workspace of another model. An infeasible problem
    /// is a [`ForceStatus`], not an error.
    ///
    /// # Performance
    /// The first call, and a call after the dimension of the internal forces
    /// changed, sets clarabel up; every other call only overwrites its data and
    /// allocates once, inside clarabel's own `solve` (as a bare clarabel re-solve
    /// does; `tests/optimize_alloc.rs` counts it). An infeasible result also
    /// allocates its list of constraints.
    pub fn solve(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        w: &[f64],
    ) -> Result<&ForceSolution, OptimizeError> {
        let start = Instant::now();
        if w.len() != 6 {
            return Err(invalid(
                "w",
                format!("has {} values, a wrench has 6", w.len()),
            ));
        }
        if let Some(i) = w.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("w[{i}]"), format!("not finite ({})", w[i])));
        }
        if ws.grasp.g.ncols() != model.nl
            || ws.grasp.contact_normals.len() != model.nc()
            || ws.grasp.j.ncols() != model.nq()
            || ws.qs.p.ncols() != model.nz()
            || self.solution.lambda.len() != model.nl
            || !model
                .contacts
                .iter()
                .map(|c| c.kind)
                .eq(self.kinds.iter().copied())
        {
            return Err(OptimizeError::ModelMismatch(format!(
                "the optimiser was built for {} contacts of types {:?}; model has {} contacts, nl = {}, nq = {}, nz = {}, workspace nl = {}",
                self.kinds.len(),
                self.kinds,
                model.nc(),
                model.nl,
                model.nq(),
                model.nz(),
                ws.grasp.g.ncols()
            )));
        }
        if ws.status != GraspStatus::Ok {
            return Err(OptimizeError::GraspNotReady(ws.status));
        }
        if !ws.subspaces.has_bases() {
            return Err(OptimizeError::NoBasis);
        }
        let w = Vector6::from_column_slice(w);
        self.particular(ws, &w)?;
        let nh = ws.subspaces.internal_forces_dim();
        if !self.orthonormal_basis(ws, nh) {
            self.ensure_structure(model, nh);
            self.fail("the internal-force basis P·V is rank deficient".into());
            self.solution.solve_time = start.elapsed();
            return Ok(&self.solution);
        }
        self.ensure_structure(model, nh);
        self.fill_rows(model, ws);
        // A = [−C E, −d], b = C λ₀ + e.
        let e_basis = self.basis.columns(0, nh);
        crate::math::linalg::mul_to(&self.c, &e_basis, &mut self.ce);
        let st = self.structure.as_mut().expect("structure built");
        let mut k = 0;
        for j in 0..nh {
            for &r in &st.lam_rows {
                self.a_nz[k] = -self.ce[(r, j)];
                k += 1;
            }
        }
        for r in 0..st.m {
            if st.d[r] != 0.0 {
                self.a_nz[k] = -st.d[r];
                k += 1;
            }
        }
        for r in 0..st.m {
            self.b[r] = self.c.row(r).tr_dot(&self.solution.lambda0) + self.e[r];
        }
        let solver_ready = match st.solver.as_mut() {
            Some(solver) => solver.update_A(&self.a_nz).is_ok() && solver.update_b(&self.b).is_ok(),
            None => false,
        };
        if !solver_ready {
            let (colptr, rowval) = self.pattern();
            let st = self.structure.as_mut().expect("structure built");
            let n = nh + 1;
            let a = CscMatrix::new(st.m, n, colptr, rowval, self.a_nz.clone());
            let p = CscMatrix::zeros((n, n));
            let solver = DefaultSolver::new(
                &p,
                &self.q,
                &a,
                &self.b,
                &st.cones,
                self.clarabel_settings.clone(),
            )
            .map_err(|e| OptimizeError::Solver(e.to_string()))?;
            st.solver = Some(solver);
            self.builds += 1;
        }
        let st = self.structure.as_mut().expect("structure built");
        let solver = st.solver.as_mut().expect("solver built");
        solver.solve();
        let mut status = solver.solution.status;
        let mut iterations = solver.solution.iterations;
        // Refinement off (Auto, margin objective) is as accurate where clarabel
        // finishes; where it does not, solve again as clarabel's default would.
        let retry = matches!(
            status,
            SolverStatus::NumericalError
                | SolverStatus::InsufficientProgress
                | SolverStatus::MaxIterations
                | SolverStatus::AlmostSolved
                | SolverStatus::AlmostPrimalInfeasible
                | SolverStatus::AlmostDualInfeasible
        );
        if retry
            && self.settings.iterative_refinement == Refinement::Auto
            && !self.clarabel_settings.iterative_refinement_enable
        {
            let mut refined = self.clarabel_settings.clone();
            refined.iterative_refinement_enable = true;
            // Only the refinement differs, which clarabel accepts as an update.
            if solver.update_settings(refined).is_ok() {
                solver.solve();
                status = solver.solution.status;
                iterations += solver.solution.iterations;
                self.refinement_retries += 1;
                let _ = solver.update_settings(self.clarabel_settings.clone());
            }
        }
        self.solution.iterations = iterations;
        self.solution.objective = self.settings.objective;
        self.solution.reduced_accuracy = status == SolverStatus::AlmostSolved;
        enum Next {
            Optimal,
            Infeasible(Vec<BindingConstraint>),
            Fail(String),
        }
        let next = match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = &solver.solution.x;
                if x.iter().any(|v| !v.is_finite()) {
                    Next::Fail("solver returned a non-finite point".into())
                } else {
                    self.solution.y.as_mut_slice().copy_from_slice(&x[..nh]);
                    self.solution.objective_value = x[nh];
                    Next::Optimal
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Next::Infeasible(certificate(&st.blocks, &solver.solution.z))
            }
            other => Next::Fail(format!("clarabel stopped with status {other:?}")),
        };
        match next {
            Next::Optimal => {
                self.post_process(model, ws);
                // Accept only a point that meets every cone and bound: clarabel's
                // "almost solved" (reduced tolerances) in particular.
                let violation = self.max_violation();
                let limit = ACCEPT_VIOLATION * (1.0 + self.settings.fmax);
                if violation <= limit {
                    self.solution.status = ForceStatus::Optimal;
                } else {
                    self.fail(format!(
                        "clarabel's point violates a constraint by {violation:.3e} (limit {limit:.3e})"
                    ));
                }
            }
            Next::Infeasible(binding) => {
                self.clear();
                self.solution.status = ForceStatus::Infeasible { binding };
            }
            Next::Fail(reason) => self.fail(reason),
        }
        self.solution.solve_time = start.elapsed();
        Ok(&self.solution)
    }

    fn clear(&mut self) {
        let s = &mut self.solution;
        s.lambda.fill(0.0);
        s.y.fill(0.0);
        s.basis.fill(0.0);
        s.delta_zr.fill(0.0);
        s.tau.fill(0.0);
        s.objective_value = 0.0;
        s.friction_margin = 0.0;
        for c in &mut s.contacts {
            c.normal_force = 0.0;
            c.tangential_force = Vector3::zeros();
            c.moment = Vector3::zeros();
            c.margin = None;
            c.angle = 0.0;
        }
    }

    fn fail(&mut self, reason: String) {
        self.clear();
        self.solution.status = ForceStatus::NumericalFailure { reason };
    }

    /// E R = P V by modified Gram–Schmidt, twice (re-orthogonalisation keeps E
    /// orthonormal to rounding). `false` if a column of P V vanishes.
    fn orthonormal_basis(&mut self, ws: &GraspWorkspace, nh: usize) -> bool {
        let v = ws.subspaces.force_zr();
        let mut e = self.basis.columns_mut(0, nh);
        crate::math::linalg::mul_to(&ws.qs.p, &v, &mut e);
        self.r.fill(0.0);
        let scale = ws.qs.p.norm();
        for j in 0..nh {
            for _pass in 0..2 {
                for k in 0..j {
                    let d = e.column(k).dot(&e.column(j));
                    self.r[(k, j)] += d;
                    let (ek, mut ej) = e.columns_range_pair_mut(k, j);
                    ej.axpy(-d, &ek, 1.0);
                }
            }
            let norm = e.column(j).norm();
            // Negated so that NaN also fails.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(norm > 1e-12 * scale) {
                return false;
            }
            self.r[(j, j)] = norm;
            e.column_mut(j).unscale_mut(norm);
        }
        true
    }

    /// λ, τ, Δz_r and the per-contact quantities from y.
    fn post_process(&mut self, model: &GraspModel, ws: &GraspWorkspace) {
        let sol = &mut self.solution;
        let nh = sol.y.len();
        let e = self.basis.columns(0, nh);
        sol.basis.copy_from(&e);
        sol.lambda.copy_from(&sol.lambda0);
        sol.lambda.gemv(1.0, &e, &sol.y, 1.0);
        ws.grasp.jt.mul_to(&sol.lambda, &mut sol.tau);
        // Δz_r = V R⁻¹ y: then P Δz_r = P V R⁻¹ y = E y, and Δz_r ∈ R(V) = N(P)^⊥
        // is the minimum-norm solution.
        let r = self.r.view((0, 0), (nh, nh));
        let mut u = self.u.rows_mut(0, nh);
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
        let s = &self.settings;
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

/// Largest accepted constraint violation of an optimum, relative to 1 + fmax.
pub const ACCEPT_VIOLATION: f64 = 1e-6;

impl ForceOptimizer {
    /// Largest violation of any cone or bound at the current λ and objective
    /// variable, from the rows themselves (slack = C λ + d t + e).
    fn max_violation(&self) -> f64 {
        let Some(st) = self.structure.as_ref() else {
            return f64::INFINITY;
        };
        let t = self.solution.objective_value;
        let slack =
            |r: usize| self.c.row(r).tr_dot(&self.solution.lambda) + st.d[r] * t + self.e[r];
        let mut worst = 0.0_f64;
        for b in &st.blocks {
            let v = if b.soc {
                let head = slack(b.start);
                let tail = (1..b.len)
                    .map(|k| slack(b.start + k).powi(2))
                    .sum::<f64>()
                    .sqrt();
                tail - head
            } else {
                -slack(b.start)
            };
            // Negated so that NaN counts as a violation.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(v <= worst) {
                worst = if v.is_nan() { f64::INFINITY } else { v };
            }
        }
        worst
    }
}

/// The constraints of a Farkas certificate z: each block's share of the dual
/// ray (a nonnegative row's z, a second-order cone's leading z component, which
/// bounds the rest), normalised, shares below 1e-6 dropped.
fn certificate(blocks: &[Block], z: &[f64]) -> Vec<BindingConstraint> {
    let weights: Vec<f64> = blocks
        .iter()
        .map(|b| {
            let v = z.get(b.start).copied().unwrap_or(0.0);
            if v.is_finite() {
                v.max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = weights.iter().sum();
    if total <= 0.0 || !total.is_finite() {
        return Vec::new();
    }
    let mut out: Vec<BindingConstraint> = blocks
        .iter()
        .zip(&weights)
        .filter(|(b, _)| b.kind != ConstraintKind::MarginNonnegative)
        .map(|(b, &w)| BindingConstraint {
            kind: b.kind,
            contact: b.contact,
            weight: w / total,
        })
        .filter(|c| c.weight > 1e-6)
        .collect();
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    out
}

/// One-shot convenience: builds a [`ForceOptimizer`] and solves once.
///
/// # Errors
/// As [`ForceOptimizer::new`] and [`ForceOptimizer::solve`].
pub fn optimize_forces(
    model: &GraspModel,
    ws: &GraspWorkspace,
    w: &[f64],
    settings: ForceSettings,
) -> Result<ForceSolution, OptimizeError> {
    let mut opt = ForceOptimizer::new(model, settings)?;
    opt.solve(model, ws, w).cloned()
}
