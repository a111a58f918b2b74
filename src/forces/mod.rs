//! Internal-force optimisation: the contact forces a grasp should apply, chosen
//! as the exact optimum of a second-order cone program (SOCP) solved by
//! [`clarabel`], and SynGrasp's checks of given forces ([`checks`]).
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
//! The objectives are those of [`ForceObjective`], each a single SOCP solve;
//! [`ForceOptimizer`] keeps the problem's structure and solves it first with a
//! dense interior-point method made for these small programs, whose answer it
//! takes only with a certificate of optimality; clarabel (set up once, re-solved
//! with data updates) answers the rest ([`SolverChoice`], [`ForceSolver`]); an
//! infeasible problem names its constraints ([`BindingConstraint`]).
//!
//! # Files
//! `settings.rs` ([`ForceSettings`] and its one validation), `problem.rs` (the
//! rows, cones and data of the conic program), `ipm.rs` (the dense
//! interior-point method), `solver.rs` ([`ForceOptimizer`]),
//! `solution.rs` ([`ForceSolution`]), `certificate.rs` (infeasibility),
//! `error.rs`, `checks.rs` (SynGrasp's checks).

mod active;
mod certificate;
pub mod checks;
mod error;
mod ipm;
mod problem;
mod settings;
mod solution;
mod solver;

pub use certificate::BindingConstraint;
pub use error::OptimizeError;
pub use problem::ConstraintKind;
pub use settings::{
    ForceObjective, ForceSettings, ForceSettingsBuilder, ParticularSolution, Refinement,
    SolverChoice,
};
pub use solution::{ContactForce, ForceSolution, ForceSolver, ForceStatus};
pub use solver::{optimize_forces, ConicProgram, ForceOptimizer, ACCEPT_VIOLATION};
