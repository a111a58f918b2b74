//! The settings of the force optimisation: objective, particular solution,
//! friction, force bounds, safety angle, torsional coefficient and clarabel's
//! tolerances, each checked by one rule ([`ForceSettings::validate`]).

use super::OptimizeError;
use crate::error::{Rule, SettingError};
use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder};

/// What the optimiser minimises or maximises.
///
/// Each is a single SOCP solve (x = (y, t), t an epigraph variable):
///
/// * [`ForceObjective::Margin`] (default): maximise s subject to
///   ‖(λₜᵢ, mᵢ/e)‖ ≤ μᵢ λₙᵢ − s for every frictional contact, the bounds, and
///   s ≥ 0 (so an optimum is a force that satisfies every constraint; when none
///   exists the result is [`ForceStatus::Infeasible`](super::ForceStatus::Infeasible)). This is what SynGrasp's
///   barrier cost V(y) (`SGVcost`, minimised by `fminsearch`) aims at, solved to
///   global optimality.
/// * [`ForceObjective::MinNormal`]: minimise Σ λₙᵢ with every cone shrunk by
///   [`ForceSettings::safety_angle`].
/// * [`ForceObjective::MinTorque`]: minimise ‖Jᵀλ‖ (SynGrasp's `SGCFtau`
///   idea) within the (safety-shrunk) cones and the bounds.
///
/// The safety angle does not apply to the margin objective, which keeps its
/// distance from the true cones by construction.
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

/// Which solver answers a force problem ([`ForceSettings::solver`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverChoice {
    /// graspkit's dense interior-point method first (a Mehrotra
    /// predictor–corrector on the normal equations of the Nesterov–Todd scaled
    /// Newton system, every buffer kept in the optimiser), accepted only with a
    /// certificate of optimality: primal and dual points strictly inside their
    /// cones with residuals below 1e-12 and a duality gap below 1e-13 (relative), and every
    /// cone and bound met. Where it does not certify an optimum — an infeasible
    /// problem in particular — clarabel solves the problem and decides. The
    /// [`ForceObjective::MinTorque`] objective is always clarabel's (its λ
    /// is flat enough near the optimum that the two solvers' λ differed by up
    /// to 1.4e-5 relative on the tests' problems).
    /// [`ForceSolution::solver`](super::ForceSolution::solver) says which one
    /// answered. Default.
    #[default]
    Auto,
    /// clarabel only.
    Clarabel,
}

impl SolverChoice {
    /// The name used in reports (`auto`, `clarabel`).
    pub fn as_str(self) -> &'static str {
        match self {
            SolverChoice::Auto => "auto",
            SolverChoice::Clarabel => "clarabel",
        }
    }
}

impl std::str::FromStr for SolverChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(SolverChoice::Auto),
            "clarabel" => Ok(SolverChoice::Clarabel),
            other => Err(format!("unknown solver `{other}` (known: auto, clarabel)")),
        }
    }
}

/// Settings of the force optimisation (build them with [`ForceSettingsBuilder`]).
///
/// Every front end names the values as here: the scenario's `force` block (`mu`,
/// `fmin`, `fmax`), `graspkit plan --mu --fmin --fmax`, the node's config keys and
/// ROS parameters `mu`, `forces.fmin`, `forces.fmax`,
/// `forces.torsional_coefficient`, and each checks them with
/// [`ForceSettings::validate`].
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
    /// Which solver answers. Default [`SolverChoice::Auto`]: the dense
    /// interior-point method, clarabel where it cannot certify an optimum.
    /// The tolerances, iteration and time limits and refinement above are
    /// clarabel's.
    pub solver: SolverChoice,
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
            solver: SolverChoice::Auto,
        }
    }
}

impl ForceSettings {
    /// Checks every value against its rule: `mu` and every `contact_mu` finite
    /// and ≥ 0, `fmin` finite and ≥ 0, `fmax` finite and > 0, `fmin` ≤ `fmax`,
    /// `safety_angle` in [0, π/2), `torsional_coefficient` finite and > 0, the
    /// tolerances in (0, 1), `max_iter` ≥ 1, `time_limit` > 0. The length of
    /// `contact_mu` is the model's business ([`ForceOptimizer::new`](super::ForceOptimizer::new)).
    ///
    /// # Errors
    /// The first value that breaks its rule, naming the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        Rule::NonNegative.check("mu", self.mu)?;
        if let Some(m) = &self.contact_mu {
            for (i, &v) in m.iter().enumerate() {
                Rule::NonNegative.check(&format!("contact_mu[{i}]"), v)?;
            }
        }
        Rule::NonNegative.check("fmin", self.fmin)?;
        Rule::Positive.check("fmax", self.fmax)?;
        Rule::NotAbove {
            other: "fmax".into(),
            limit: self.fmax,
        }
        .check("fmin", self.fmin)?;
        Rule::AcuteAngle.check("safety_angle", self.safety_angle)?;
        Rule::Positive.check("torsional_coefficient", self.torsional_coefficient)?;
        Rule::OpenUnitInterval.check("tol_gap_abs", self.tol_gap_abs)?;
        Rule::OpenUnitInterval.check("tol_gap_rel", self.tol_gap_rel)?;
        Rule::OpenUnitInterval.check("tol_feas", self.tol_feas)?;
        Rule::Count {
            min: 1,
            max: usize::MAX,
        }
        .check("max_iter", f64::from(self.max_iter))?;
        Rule::PositiveOrInfinite.check("time_limit", self.time_limit)?;
        Ok(())
    }

    pub(super) fn mu_of(&self, contact: usize) -> f64 {
        self.contact_mu.as_ref().map_or(self.mu, |m| m[contact])
    }

    pub(super) fn clarabel(&self) -> DefaultSettings<f64> {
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
    setter!(
        /// Sets [`ForceSettings::solver`].
        solver: SolverChoice
    );

    /// Sets per-contact friction coefficients ([`ForceSettings::contact_mu`]).
    pub fn contact_mu(mut self, mu: Vec<f64>) -> Self {
        self.settings.contact_mu = Some(mu);
        self
    }

    /// Validates ([`ForceSettings::validate`]) and returns the settings.
    ///
    /// # Errors
    /// [`OptimizeError::Setting`] naming the field.
    pub fn build(self) -> Result<ForceSettings, OptimizeError> {
        self.settings.validate()?;
        Ok(self.settings)
    }
}
