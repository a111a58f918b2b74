//! The online analysis pipeline, independent of ROS: joint values by name, contact
//! sets by finger name, an external wrench in; one [`GraspOutput`] per update out.
//!
//! The ROS 2 node ([`crate::ros`]) and offline replay drive the same [`Pipeline`],
//! so both produce the same numbers for the same inputs. Everything here is SI: the
//! hand model must already be in metres (see [`crate::ros::config`]).
//!
//! Input that does not describe a valid grasp is rejected with an [`InputRejection`]
//! (a reason and a message) and the previous valid input stays in force; an update
//! never panics and never writes NaN into its output (non-finite values become 0,
//! and the status says why).
//!
//! Optimal contact forces come from a pluggable [`ForceStage`]; [`OptimizerStage`]
//! is the one `graspkit node` plugs in (the clarabel SOCP of
//! [`crate::forces`]). Without one ([`Pipeline::set_force_stage`] not called) the
//! output says so ([`ForcesStatus::NotComputed`]) and carries no forces.
//!
//! Two analyses are too slow for every update of a 1 kHz joint-state stream and run
//! at a bounded rate ([`PipelineSettings::force_period`],
//! [`PipelineSettings::epsilon_period`]): between runs the output carries the last
//! result with its age ([`GraspOutput::forces_age`], [`GraspOutput::ferrari_canny`]),
//! never a result of an older contact set.
//!
//! The output is typed (matrices as nalgebra matrices, "not evaluated" as `None`);
//! the message encodings (status codes, flattened matrices, sentinel values) are
//! [`crate::ros::convert`]'s.

mod analyses;
pub mod prefetch;

use crate::analysis::{GraspStatus, GraspWorkspace, SubspaceDetail};
use crate::error::SettingError;
pub use crate::forces::ForceObjective;
use crate::forces::{ForceOptimizer, ForceSettings, ForceStatus};
use crate::model::contact::{Contact, ContactType};
use crate::model::grasp::{GraspModel, ObjectSpec, StiffnessSpec};
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::synergy::Synergies;
use crate::quality::epsilon::{EpsilonSettings, TorqueScale};
use analyses::{Analyses, Inline, Stages};
use nalgebra::{DMatrix, DVector, Matrix6, Point3, Vector3};
use prefetch::{EpsilonSchedule, PrefetchStats, Prefetcher, Schedule};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Overall status of an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputStatus {
    /// Every analysis computed.
    Ok,
    /// The contact set is empty.
    NoContacts,
    /// The grasp (G·Kc·Gᵀ) or the hand compliance is singular, or a contact normal
    /// is undefined: geometry only where it exists, no maps or stiffness.
    Singular,
    /// The force stage found no feasible contact forces.
    ForceInfeasible,
    /// The last input was rejected; the previous valid input is kept.
    InvalidInput,
}

/// Status of the contact forces in an output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForcesStatus {
    /// No force stage, or the grasp analysis did not get that far.
    NotComputed,
    /// `contact_forces` holds the optimal forces.
    Optimal,
    /// The force problem has no solution.
    Infeasible,
    /// The optimiser gave no answer (iteration or time limit, numerical trouble,
    /// a problem it does not take); the message says why.
    NumericalFailure,
}

/// Why an input was rejected (the diagnostics count each kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RejectReason {
    /// `names` and `positions` of a joint state differ in length.
    LengthMismatch,
    /// A NaN or infinite value.
    NotFinite,
    /// A contact names a finger the hand does not have.
    UnknownFinger,
    /// A contact names a link past the end of its finger.
    LinkOutOfRange,
    /// A contact's alpha is outside `[0, 1]`.
    AlphaOutOfRange,
    /// An unknown contact type code.
    UnknownContactType,
    /// The model rejected the contact set for another reason.
    InvalidGrasp,
    /// A contact set larger than the configured maximum.
    TooManyContacts,
    /// A message that could not be decoded.
    Undecodable,
    /// The input is in a frame with no known transform to the hand frame.
    UnknownFrame,
    /// A joint state gives a mimic joint a value that disagrees with its leader.
    MimicMismatch,
}

impl RejectReason {
    /// Every reason, in a fixed order (for diagnostics).
    pub const ALL: [RejectReason; 11] = [
        RejectReason::LengthMismatch,
        RejectReason::NotFinite,
        RejectReason::UnknownFinger,
        RejectReason::LinkOutOfRange,
        RejectReason::AlphaOutOfRange,
        RejectReason::UnknownContactType,
        RejectReason::InvalidGrasp,
        RejectReason::TooManyContacts,
        RejectReason::Undecodable,
        RejectReason::UnknownFrame,
        RejectReason::MimicMismatch,
    ];

    /// A short snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            RejectReason::LengthMismatch => "length_mismatch",
            RejectReason::NotFinite => "not_finite",
            RejectReason::UnknownFinger => "unknown_finger",
            RejectReason::LinkOutOfRange => "link_out_of_range",
            RejectReason::AlphaOutOfRange => "alpha_out_of_range",
            RejectReason::UnknownContactType => "unknown_contact_type",
            RejectReason::InvalidGrasp => "invalid_grasp",
            RejectReason::TooManyContacts => "too_many_contacts",
            RejectReason::Undecodable => "undecodable",
            RejectReason::UnknownFrame => "unknown_frame",
            RejectReason::MimicMismatch => "mimic_mismatch",
        }
    }
}

/// A rejected input: the reason and a message naming the field.
#[derive(Debug, Clone, PartialEq)]
pub struct InputRejection {
    /// Kind of problem.
    pub reason: RejectReason,
    /// What is wrong, naming the field (for example `contacts[1].finger`).
    pub message: String,
}

impl std::fmt::Display for InputRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for InputRejection {}

fn reject(reason: RejectReason, message: String) -> InputRejection {
    InputRejection { reason, message }
}

/// One contact of a contact set, as it arrives from outside (finger by name).
///
/// Link contacts only: the node's contact messages name a finger link, so the
/// pipeline never builds a palm contact ([`crate::model::contact::Contact::on_palm`]);
/// palm contacts come from the library and scenario files.
#[derive(Debug, PartialEq)]
pub struct ContactInput {
    /// Finger name of the hand model.
    pub finger: String,
    /// Link index inside the finger, 0-based.
    pub link: usize,
    /// Position along the link, `[0, 1]`.
    pub alpha: f64,
    /// Contact model.
    pub kind: ContactType,
    /// Friction coefficient; `<= 0`: the configured default.
    pub mu: f64,
    /// Offset of the contact point from the link-axis point at `alpha`, in the
    /// link's frame, m; zero: on the link axis (SynGrasp's model). Set by
    /// [`Pipeline::set_located_contacts`] so a reported surface point is used as given.
    pub offset: [f64; 3],
}

impl Clone for ContactInput {
    fn clone(&self) -> Self {
        ContactInput {
            finger: self.finger.clone(),
            ..*self
        }
    }

    // Each update copies the analysed contacts into its output: reusing the finger
    // name's buffer keeps that copy allocation-free.
    fn clone_from(&mut self, source: &Self) {
        self.finger.clone_from(&source.finger);
        self.link = source.link;
        self.alpha = source.alpha;
        self.kind = source.kind;
        self.mu = source.mu;
        self.offset = source.offset;
    }
}

/// A contact set: the contacts and, optionally, the object centre (m).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactSetInput {
    /// The contacts; empty: no contact.
    pub contacts: Vec<ContactInput>,
    /// Object centre in the hand frame; `None`: the centroid of the contacts.
    pub object_center: Option<[f64; 3]>,
    /// Inward contact normals, one per contact (unit length enforced); `None`:
    /// toward the object centre.
    pub normals: Option<Vec<[f64; 3]>>,
}

/// A contact reported with a position and a normal on a known link, as a simulator
/// reports it (Gazebo's contact sensor through ros_gz).
#[derive(Debug, Clone, PartialEq)]
pub struct LocatedContact {
    /// Finger name.
    pub finger: String,
    /// Link, 0-based.
    pub link: usize,
    /// Contact position in the hand frame, m.
    pub position: [f64; 3],
    /// Contact normal (either orientation; oriented into the object here).
    pub normal: [f64; 3],
}

/// Settings of a [`Pipeline`] (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineSettings {
    /// Stiffness: contact Kc (N/m; N·m/rad on moment rows), joint Kq (N·m/rad),
    /// synergy Kz, wrist Kw.
    pub stiffness: StiffnessSpec,
    /// Default Coulomb friction coefficient μ (`mu` in the node config and parameters, the scenario and [`ForceSettings`]).
    pub mu: f64,
    /// Minimum normal force of each contact, N.
    pub fmin: f64,
    /// Maximum force of each contact, N.
    pub fmax: f64,
    /// Objective of the force stage.
    pub objective: ForceObjective,
    /// Torsional coefficient e of soft-finger contacts, m: the largest torsional
    /// moment per unit normal force, over μ (‖(λₜ, m/e)‖ ≤ μλₙ).
    pub torsional_coefficient: f64,
    /// Run the force stage (when one is plugged in).
    pub optimize_forces: bool,
    /// Shortest time between two force solves; `None`: solve at every update. The
    /// first update of a contact set always solves.
    pub force_period: Option<Duration>,
    /// Shortest time between two Ferrari–Canny evaluations; `None`: never.
    pub epsilon_period: Option<Duration>,
    /// Friction-cone edges of the Ferrari–Canny linearisation.
    pub epsilon_edges: usize,
}

impl Default for PipelineSettings {
    fn default() -> Self {
        PipelineSettings {
            stiffness: StiffnessSpec::default(),
            mu: 0.5,
            fmin: 1.0,
            fmax: 30.0,
            objective: ForceObjective::Margin,
            torsional_coefficient: 0.002,
            optimize_forces: true,
            force_period: None,
            epsilon_period: None,
            epsilon_edges: 8,
        }
    }
}

/// The node's name (config key and ROS parameter) of a [`ForceSettings`] or
/// [`EpsilonSettings`] field: `mu`, `forces.fmin`, `forces.fmax`,
/// `forces.torsional_coefficient`, `forces.objective`, `ferrari_canny.edges`.
pub fn setting_key(field: &str) -> String {
    match field {
        "fmin" | "fmax" | "torsional_coefficient" | "objective" => format!("forces.{field}"),
        "edges" => "ferrari_canny.edges".into(),
        other => other.into(),
    }
}

impl PipelineSettings {
    /// The force settings of the force stage (without the contacts' own μ).
    pub fn force_settings(&self) -> ForceSettings {
        ForceSettings {
            objective: self.objective,
            mu: self.mu,
            fmin: self.fmin,
            fmax: self.fmax,
            torsional_coefficient: self.torsional_coefficient,
            ..ForceSettings::default()
        }
    }

    /// Checks the values by the rules of the settings that own them
    /// ([`ForceSettings::validate`], [`EpsilonSettings::validate`]), naming them
    /// as the node does ([`setting_key`]).
    ///
    /// # Errors
    /// The first value that breaks its rule.
    pub fn validate(&self) -> Result<(), SettingError> {
        self.force_settings()
            .validate()
            .map_err(|e| e.renamed(setting_key))?;
        EpsilonSettings {
            edges: self.epsilon_edges,
            ..EpsilonSettings::default()
        }
        .validate()
        .map_err(|e| e.renamed(setting_key))
    }
}

/// The force problem handed to a [`ForceStage`] (SI).
#[derive(Debug, Clone, Copy)]
pub struct ForceProblem<'a> {
    /// External wrench on the object (force N, moment N·m), in the hand frame. The
    /// contact forces must balance it: G λ = −w.
    pub external_wrench: &'a [f64; 6],
    /// The contacts (friction resolved), for messages naming them.
    pub contacts: &'a [ContactInput],
    /// Friction coefficient of each contact.
    pub mu: &'a [f64],
    /// Minimum normal force, N.
    pub fmin: f64,
    /// Maximum force, N.
    pub fmax: f64,
    /// The objective.
    pub objective: ForceObjective,
    /// Torsional coefficient of soft fingers, m.
    pub torsional_coefficient: f64,
    /// Identifies the contact set: it changes whenever the model is replaced, so a
    /// stage can keep what it built for one contact set until the next.
    pub contact_set: u64,
}

/// What a [`ForceStage`] writes besides its outcome; sized by the pipeline.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceResult {
    /// Contact forces λ (length `model.nl`, H's row order).
    pub lambda: DVector<f64>,
    /// Moment transmitted by each contact, N·m, hand frame (zero for hard fingers).
    pub moments: Vec<[f64; 3]>,
    /// Smallest friction margin over the frictional contacts, N.
    pub friction_margin: f64,
    /// Wall time of the solve, µs.
    pub solve_time_us: f64,
    /// The solver that answered (`dense_ipm`, `clarabel`, a user stage's own
    /// name); empty when none did.
    pub solver: &'static str,
}

impl ForceResult {
    fn new(model: &GraspModel) -> Self {
        ForceResult {
            lambda: DVector::zeros(model.nl),
            moments: vec![[0.0; 3]; model.nc()],
            friction_margin: 0.0,
            solve_time_us: 0.0,
            solver: "",
        }
    }
}

/// Outcome of a force stage.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceOutcome {
    /// The [`ForceResult`] holds the optimum.
    Optimal,
    /// No contact forces satisfy equilibrium, friction and bounds; the message
    /// names the binding constraints.
    Infeasible(String),
    /// No answer (solver limits, numerical trouble, a problem the stage does not
    /// take); the message says why.
    NumericalFailure(String),
}

/// A contact-force optimiser plugged into the pipeline ([`OptimizerStage`], or a
/// user's own). Runs after a successful analysis.
pub trait ForceStage: Send {
    /// Solves for the contact forces of the analysed grasp, writing `result`.
    fn solve(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        problem: &ForceProblem<'_>,
        result: &mut ForceResult,
    ) -> ForceOutcome;
}

/// The force stage of `graspkit node`: [`crate::forces::ForceOptimizer`] (a
/// clarabel SOCP, global optimum or an infeasibility certificate). The optimiser
/// is built when the contact set changes and otherwise kept, so that clarabel's
/// problem structure is reused and each update only rewrites its numbers.
#[derive(Debug, Default)]
pub struct OptimizerStage {
    optimizer: Option<ForceOptimizer>,
    contact_set: Option<u64>,
    builds: usize,
}

impl OptimizerStage {
    /// A stage with no optimiser yet (built at the first solve).
    pub fn new() -> Self {
        Self::default()
    }

    /// How many optimisers were built (one per contact set) plus clarabel
    /// set-ups inside them (a change of the internal-force dimension).
    pub fn builds(&self) -> usize {
        self.builds
            + self
                .optimizer
                .as_ref()
                .map_or(0, |o| o.builds().saturating_sub(1))
    }
}

fn binding_message(
    binding: &[crate::forces::BindingConstraint],
    contacts: &[ContactInput],
) -> String {
    let mut msg = String::from("no contact forces satisfy equilibrium, friction and bounds");
    if binding.is_empty() {
        return msg;
    }
    msg.push_str("; binding: ");
    // The largest shares; the rest are rarely informative.
    const SHOWN: usize = 4;
    for (k, b) in binding.iter().take(SHOWN).enumerate() {
        if k > 0 {
            msg.push_str(", ");
        }
        msg.push_str(b.kind.as_str());
        if let Some(i) = b.contact {
            let name = contacts.get(i).map_or("?", |c| c.finger.as_str());
            msg.push_str(&format!(" of contacts[{i}] ({name})"));
        }
        msg.push_str(&format!(" {:.0} %", 100.0 * b.weight));
    }
    if binding.len() > SHOWN {
        msg.push_str(&format!(" and {} more", binding.len() - SHOWN));
    }
    msg
}

impl ForceStage for OptimizerStage {
    fn solve(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        problem: &ForceProblem<'_>,
        result: &mut ForceResult,
    ) -> ForceOutcome {
        if self.contact_set != Some(problem.contact_set) || self.optimizer.is_none() {
            self.optimizer = None;
            self.contact_set = Some(problem.contact_set);
            let settings = ForceSettings {
                objective: problem.objective,
                mu: problem.mu.first().copied().unwrap_or(0.5),
                contact_mu: Some(problem.mu.to_vec()),
                fmin: problem.fmin,
                fmax: problem.fmax,
                torsional_coefficient: problem.torsional_coefficient,
                ..ForceSettings::default()
            };
            match ForceOptimizer::new(model, settings) {
                Ok(o) => {
                    self.optimizer = Some(o);
                    self.builds += 1;
                }
                Err(e) => return ForceOutcome::NumericalFailure(format!("force optimiser: {e}")),
            }
        }
        let Some(opt) = self.optimizer.as_mut() else {
            return ForceOutcome::NumericalFailure("force optimiser not built".into());
        };
        let sol = match opt.solve(model, ws, problem.external_wrench) {
            Ok(s) => s,
            Err(e) => return ForceOutcome::NumericalFailure(format!("force optimiser: {e}")),
        };
        result.solve_time_us = sol.solve_time.as_secs_f64() * 1e6;
        result.solver = sol.solver.map_or("", |s| s.as_str());
        match &sol.status {
            ForceStatus::Optimal => {
                result.lambda.copy_from(&sol.lambda);
                for (m, c) in result.moments.iter_mut().zip(&sol.contacts) {
                    *m = [c.moment.x, c.moment.y, c.moment.z];
                }
                result.friction_margin = sol.friction_margin;
                ForceOutcome::Optimal
            }
            ForceStatus::Infeasible { binding } => {
                ForceOutcome::Infeasible(binding_message(binding, problem.contacts))
            }
            ForceStatus::NumericalFailure { reason } => {
                ForceOutcome::NumericalFailure(format!("force optimiser: {reason}"))
            }
        }
    }
}

/// A Ferrari–Canny ε in an output: the last evaluation of the contact set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FerrariCanny {
    /// ε (L1 grasp wrench space, torques over the largest contact distance from
    /// the centre).
    pub epsilon: f64,
    /// Time since the evaluation: zero when evaluated at this update.
    pub age: Duration,
}

/// The result of one update, reused between updates.
#[derive(Debug, Clone)]
pub struct GraspOutput {
    /// Overall status.
    pub status: OutputStatus,
    /// Why, when not `Ok`; notes (for example forces not computed) otherwise.
    pub message: String,
    /// The contacts analysed, friction resolved.
    pub contacts: Vec<ContactInput>,
    /// Joint values used (rad), model order.
    pub joint_positions: Vec<f64>,
    /// Contact points, m.
    pub contact_points: Vec<[f64; 3]>,
    /// Inward unit normals.
    pub contact_normals: Vec<[f64; 3]>,
    /// Object centre, m.
    pub object_center: [f64; 3],
    /// The grasp matrix G, 6 × (rows of H); 6 × 0 when the analysis has no
    /// geometry (no contacts, undefined normal). Its storage is kept between
    /// updates of the same size.
    pub grasp_matrix: DMatrix<f64>,
    /// Grasp stiffness (N/m, N·m/rad); zero unless the status is `Ok`.
    pub stiffness: Matrix6<f64>,
    /// Dimension of the controllable internal forces.
    pub internal_forces_dim: usize,
    /// Dimension of the rigid-body motions.
    pub rigid_body_motions_dim: usize,
    /// σ_min(G).
    pub min_singular_value_g: f64,
    /// Grasp isotropy index.
    pub isotropy_index: f64,
    /// Manipulability ellipsoid volume.
    pub manipulability_ellipsoid_volume: f64,
    /// Distance to singular configurations.
    pub dist_singular_configuration: f64,
    /// Uniformity of transformation.
    pub uniformity_of_transformation: f64,
    /// Ferrari–Canny ε of the last evaluation of this contact set, with its age;
    /// `None` when it has not been evaluated for this contact set (off, not yet its
    /// turn, or no finite value).
    pub ferrari_canny: Option<FerrariCanny>,
    /// Status of the contact forces.
    pub forces_status: ForcesStatus,
    /// Contact force of each contact, N (empty unless `Optimal`).
    pub contact_forces: Vec<[f64; 3]>,
    /// Moment transmitted by each contact, N·m (zero for hard fingers; empty
    /// unless `Optimal`).
    pub contact_moments: Vec<[f64; 3]>,
    /// Net contact wrench on the object G·λ = −w; `Some` only when the forces
    /// were solved at this update and are optimal.
    pub object_wrench: Option<[f64; 6]>,
    /// min over frictional contacts of μ·f_n − |f_t| (soft fingers:
    /// μ·f_n − ‖(f_t, m/e)‖), N (0 unless `Optimal`).
    pub friction_margin: f64,
    /// Age of the forces: zero when solved at this update, more when the force
    /// rate limit reused the last solve of this contact set; `None` unless
    /// `forces_status` is `Optimal`.
    pub forces_age: Option<Duration>,
    /// Wall time of the last force solve, µs (0 if none).
    pub force_solve_time_us: f64,
    /// Whether this update ran the force stage.
    pub forces_solved: bool,
    /// The solver that answered the last force solve (`dense_ipm`: graspkit's
    /// dense interior-point method with its certificate of optimality;
    /// `clarabel`); empty when none did.
    pub force_solver: &'static str,
    /// Whether this update evaluated the Ferrari–Canny ε.
    pub epsilon_evaluated: bool,
    /// Wall time of the last Ferrari–Canny evaluation, µs (0 if none).
    pub epsilon_time_us: f64,
    /// Start and end of every link (model joint order), m, at the joint values
    /// used (for markers).
    pub link_segments: Vec<[[f64; 3]; 2]>,
    /// Synergy values z = S⁺(q − q0).
    pub synergy_reference: Vec<f64>,
    /// Wall time of the update, µs.
    pub compute_time_us: f64,
}

impl GraspOutput {
    fn new() -> Self {
        GraspOutput {
            status: OutputStatus::NoContacts,
            message: String::new(),
            contacts: Vec::new(),
            joint_positions: Vec::new(),
            contact_points: Vec::new(),
            contact_normals: Vec::new(),
            object_center: [0.0; 3],
            grasp_matrix: DMatrix::zeros(6, 0),
            stiffness: Matrix6::zeros(),
            internal_forces_dim: 0,
            rigid_body_motions_dim: 0,
            min_singular_value_g: 0.0,
            isotropy_index: 0.0,
            manipulability_ellipsoid_volume: 0.0,
            dist_singular_configuration: 0.0,
            uniformity_of_transformation: 0.0,
            ferrari_canny: None,
            forces_status: ForcesStatus::NotComputed,
            contact_forces: Vec::new(),
            contact_moments: Vec::new(),
            object_wrench: None,
            friction_margin: 0.0,
            forces_age: None,
            force_solve_time_us: 0.0,
            forces_solved: false,
            force_solver: "",
            epsilon_evaluated: false,
            epsilon_time_us: 0.0,
            link_segments: Vec::new(),
            synergy_reference: Vec::new(),
            compute_time_us: 0.0,
        }
    }

    /// Resets what an update writes, except G (written or emptied by every
    /// update, so that its storage is kept: see [`GraspOutput::set_grasp_matrix`]).
    fn clear_analysis(&mut self) {
        self.contact_points.clear();
        self.contact_normals.clear();
        self.object_center = [0.0; 3];
        self.stiffness = Matrix6::zeros();
        self.internal_forces_dim = 0;
        self.rigid_body_motions_dim = 0;
        self.min_singular_value_g = 0.0;
        self.isotropy_index = 0.0;
        self.manipulability_ellipsoid_volume = 0.0;
        self.dist_singular_configuration = 0.0;
        self.uniformity_of_transformation = 0.0;
        self.ferrari_canny = None;
        self.forces_status = ForcesStatus::NotComputed;
        self.contact_forces.clear();
        self.contact_moments.clear();
        self.object_wrench = None;
        self.friction_margin = 0.0;
        self.forces_age = None;
        self.forces_solved = false;
        self.force_solver = "";
        self.epsilon_evaluated = false;
    }

    /// G of the analysis (non-finite entries 0), reusing the storage when the
    /// size is unchanged.
    fn set_grasp_matrix(&mut self, g: &DMatrix<f64>) {
        if self.grasp_matrix.shape() != g.shape() {
            self.grasp_matrix = DMatrix::zeros(g.nrows(), g.ncols());
        }
        self.grasp_matrix.zip_apply(g, |o, v| *o = finite(v));
    }

    /// No G (no geometry).
    fn clear_grasp_matrix(&mut self) {
        if self.grasp_matrix.ncols() != 0 {
            self.grasp_matrix = DMatrix::zeros(6, 0);
        }
    }
}

/// 0 for a non-finite value: outputs never carry NaN (the status explains).
fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// Sets `q` from a joint-state message by name (see
/// [`Pipeline::set_joint_positions`]): the whole message is checked first, so a
/// rejected one changes nothing. Mimic joints follow their leaders: a value the
/// message gives one must agree with its leader's within
/// [`HandModel::mimic_tolerance`], and is then replaced by the coupled value.
fn apply_joint_positions<S: AsRef<str>>(
    hand: &HandModel,
    lookup: &HashMap<String, usize>,
    cache: &mut NameCache,
    names: &[S],
    positions: &[f64],
    q: &mut DVector<f64>,
) -> Result<JointStateEffect, InputRejection> {
    if names.len() != positions.len() {
        return Err(reject(
            RejectReason::LengthMismatch,
            format!(
                "joint state: {} names but {} positions",
                names.len(),
                positions.len()
            ),
        ));
    }
    let index = cache.resolve(lookup, names);
    let mut effect = JointStateEffect::default();
    for ((i, &v), name) in index.iter().zip(positions).zip(names) {
        if i.is_some() {
            if !v.is_finite() {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("joint state: position of `{}` is {v}", name.as_ref()),
                ));
            }
            effect.matched += 1;
        } else {
            effect.unknown += 1;
        }
    }
    if !hand.mimics.is_empty() {
        // The value a joint will have: the message's, else the current one.
        let value = |j: usize| {
            index
                .iter()
                .zip(positions)
                .find_map(|(i, &v)| (*i == Some(j)).then_some(v))
                .unwrap_or(q[j])
        };
        for ((i, &v), name) in index.iter().zip(positions).zip(names) {
            let Some(m) = i.and_then(|j| hand.mimic_of(j)) else {
                continue;
            };
            let want = m.multiplier * value(m.leader) + m.offset;
            let tol = hand.mimic_tolerance(m.joint);
            if (v - want).abs() > tol {
                return Err(reject(
                    RejectReason::MimicMismatch,
                    format!(
                        "joint state: `{}` = {v} disagrees with its mimic leader `{}` ({} · {} + {} = {want}) by more than {tol}",
                        name.as_ref(),
                        hand.joint(m.leader).name,
                        m.multiplier,
                        value(m.leader),
                        m.offset,
                    ),
                ));
            }
        }
    }
    for (i, &v) in index.iter().zip(positions) {
        if let Some(i) = *i {
            q[i] = v;
        }
    }
    hand.apply_mimics(q.as_mut_slice());
    Ok(effect)
}

/// The model joint of each name of the last joint-state message: a stream names
/// the same joints in the same order in every message, so comparing the names
/// replaces hashing them (twice per name, at 1 kHz). The lookup is fixed for the
/// pipeline's life.
#[derive(Debug, Default)]
struct NameCache {
    names: Vec<String>,
    index: Vec<Option<usize>>,
}

impl NameCache {
    fn resolve<S: AsRef<str>>(
        &mut self,
        lookup: &HashMap<String, usize>,
        names: &[S],
    ) -> &[Option<usize>] {
        let same = self.names.len() == names.len()
            && self.names.iter().zip(names).all(|(a, b)| a == b.as_ref());
        if !same {
            self.names.clear();
            self.names
                .extend(names.iter().map(|n| n.as_ref().to_owned()));
            self.index.clear();
            self.index
                .extend(names.iter().map(|n| lookup.get(n.as_ref()).copied()));
        }
        &self.index
    }
}

/// The analysed grasp of the current contact set.
struct ActiveGrasp {
    /// Shared with the prefetch worker (immutable).
    model: Arc<GraspModel>,
    // Boxed: swapped with the prefetch worker's at every update.
    ws: Box<GraspWorkspace>,
    contacts: Vec<ContactInput>,
    mu: Vec<f64>,
    /// Which contacts take the default friction (input μ <= 0), so that a
    /// change of [`PipelineSettings::mu`] reaches them.
    default_mu: Vec<bool>,
    /// Identifies this contact set for the force stage (a settings change that
    /// needs a new force problem gives a new one).
    id: u64,
    /// Identifies `model` for the prefetch: changes only with a new model.
    model_id: u64,
    force: ForceResult,
    /// The last force solve of this contact set: outcome and when.
    last_solve: Option<(ForceOutcome, Instant)>,
    /// The last Ferrari–Canny ε of this contact set and when.
    epsilon: Option<(f64, Instant)>,
    wrench_out: DVector<f64>,
    /// The last analysis computed the whole geometry (kinematics included) of
    /// the current q.
    geometry_current: bool,
}

/// Statistics of what a joint-state message did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JointStateEffect {
    /// Model joints set from the message.
    pub matched: usize,
    /// Names in the message that match no model joint (ignored).
    pub unknown: usize,
}

/// Checks settings a pipeline can run with ([`PipelineSettings::validate`]).
fn check_settings(settings: &PipelineSettings) -> Result<(), String> {
    settings.validate().map_err(|e| e.to_string())
}

/// The online pipeline: current joint values, contact set and wrench, and the
/// analysis state of the grasp they define.
pub struct Pipeline {
    hand: HandModel,
    kin: HandData,
    synergies: Synergies,
    settings: PipelineSettings,
    joint_lookup: HashMap<String, usize>,
    /// Name resolution of the joint states applied, and of those queued ahead.
    names_applied: NameCache,
    names_ahead: NameCache,
    joint_names: Vec<String>,
    q: DVector<f64>,
    dq: DVector<f64>,
    s_pinv: DMatrix<f64>,
    z: DVector<f64>,
    wrench: [f64; 6],
    grasp: Option<ActiveGrasp>,
    contact_sets: u64,
    /// Last Ferrari–Canny evaluation (any contact set): the rate bound is global.
    last_epsilon: Option<Instant>,
    force_stage: Option<Box<dyn ForceStage>>,
    output: GraspOutput,
    /// Speculative analysis on a second thread (replay), off by default.
    prefetch: Option<Prefetcher>,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("hand", &self.hand.name)
            .field("q", &self.q.as_slice())
            .field("contacts", &self.grasp.as_ref().map(|g| &g.contacts))
            .field("force_stage", &self.force_stage.is_some())
            .finish_non_exhaustive()
    }
}

impl Pipeline {
    /// A pipeline for `hand` (SI) with `synergies` (whose `q0` is the initial
    /// posture), `settings`, and `joint_map` from outside joint names to model joint
    /// names (names not in the map are matched to model joint names directly).
    ///
    /// # Errors
    /// Synergies that do not match the hand, a map naming an unknown model joint,
    /// non-finite or non-positive settings.
    pub fn new(
        hand: HandModel,
        synergies: Synergies,
        settings: PipelineSettings,
        joint_map: &HashMap<String, String>,
    ) -> Result<Self, InputRejection> {
        let invalid = |m: String| reject(RejectReason::InvalidGrasp, m);
        if synergies.nq() != hand.nq {
            return Err(invalid(format!(
                "synergies have {} rows, hand `{}` has {} joints",
                synergies.nq(),
                hand.name,
                hand.nq
            )));
        }
        check_settings(&settings).map_err(invalid)?;
        let joint_names: Vec<String> = hand.joint_names().map(str::to_string).collect();
        let mut joint_lookup: HashMap<String, usize> = joint_names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        for (outside, model_name) in joint_map {
            let i = joint_names
                .iter()
                .position(|n| n == model_name)
                .ok_or_else(|| {
                    invalid(format!(
                        "joint_map.{outside}: hand `{}` has no joint `{model_name}`",
                        hand.name
                    ))
                })?;
            joint_lookup.insert(outside.clone(), i);
        }
        let s_pinv = synergies
            .s()
            .clone()
            .pseudo_inverse(1e-12)
            .map_err(|e| invalid(format!("synergy matrix: {e}")))?;
        let q = synergies.q0.clone();
        let nq = q.len();
        let nz = synergies.nz();
        let mut out = Pipeline {
            kin: HandData::new(&hand),
            hand,
            synergies,
            settings,
            joint_lookup,
            names_applied: NameCache::default(),
            names_ahead: NameCache::default(),
            joint_names,
            q,
            dq: DVector::zeros(nq),
            s_pinv,
            z: DVector::zeros(nz),
            wrench: [0.0; 6],
            grasp: None,
            contact_sets: 0,
            last_epsilon: None,
            force_stage: None,
            output: GraspOutput::new(),
            prefetch: None,
        };
        out.output.message = "no contacts".into();
        Ok(out)
    }

    /// The settings in force.
    pub fn settings(&self) -> &PipelineSettings {
        &self.settings
    }

    /// Changes the settings at run time (a ROS parameter change), keeping the
    /// contact set, joint values and load. Nothing is rebuilt here: a change of
    /// friction, force bounds, objective or torsional coefficient gives the force
    /// stage a new problem identity, so the next update rebuilds the optimiser
    /// (as a contact change does) and solves whatever the rate limit; a change of
    /// the ε settings or of friction makes the next update evaluate ε. Contacts
    /// whose own friction was `<= 0` take the new default friction.
    ///
    /// # Errors
    /// The checks of [`Pipeline::new`]; a change of stiffness (it needs a new grasp
    /// model: not a run-time setting). Nothing changes on error.
    pub fn set_settings(&mut self, settings: PipelineSettings) -> Result<(), InputRejection> {
        let invalid = |m: String| reject(RejectReason::InvalidGrasp, m);
        check_settings(&settings).map_err(invalid)?;
        if settings.stiffness != self.settings.stiffness {
            return Err(invalid(
                "stiffness cannot change at run time (it needs a new grasp model)".into(),
            ));
        }
        let old = &self.settings;
        let friction_changed = settings.mu != old.mu;
        let problem_changed = friction_changed
            || settings.fmin != old.fmin
            || settings.fmax != old.fmax
            || settings.objective != old.objective
            || settings.torsional_coefficient != old.torsional_coefficient;
        let resolve = problem_changed || (settings.optimize_forces && !old.optimize_forces);
        let epsilon_changed = friction_changed
            || settings.torsional_coefficient != old.torsional_coefficient
            || settings.epsilon_period != old.epsilon_period
            || settings.epsilon_edges != old.epsilon_edges;
        if let Some(g) = self.grasp.as_mut() {
            if friction_changed {
                for ((mu, c), default) in g.mu.iter_mut().zip(&mut g.contacts).zip(&g.default_mu) {
                    if *default {
                        *mu = settings.mu;
                        c.mu = settings.mu;
                    }
                }
            }
            if problem_changed {
                self.contact_sets += 1;
                g.id = self.contact_sets;
            }
            if resolve {
                g.last_solve = None;
            }
            if epsilon_changed {
                g.epsilon = None;
            }
        }
        if epsilon_changed {
            self.last_epsilon = None;
        }
        if let Some(p) = self.prefetch.as_mut() {
            p.restart_forecasts();
        }
        self.settings = settings;
        Ok(())
    }

    /// Plugs in a force optimiser.
    pub fn set_force_stage(&mut self, stage: Box<dyn ForceStage>) {
        self.force_stage = Some(stage);
    }

    /// Whether a force stage is plugged in.
    pub fn has_force_stage(&self) -> bool {
        self.force_stage.is_some()
    }

    /// The hand model (SI).
    pub fn hand(&self) -> &HandModel {
        &self.hand
    }

    /// Model joint names, model order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The current joint values, rad.
    pub fn joint_positions(&self) -> &[f64] {
        self.q.as_slice()
    }

    /// The last output.
    pub fn output(&self) -> &GraspOutput {
        &self.output
    }

    /// The model and workspace of the current contact set, if any (for markers).
    /// After an update whose status is not OK only the geometry is current: the
    /// stiffness and subspaces are left from an earlier update (with
    /// [`Pipeline::enable_prefetch`], possibly another one than without). The
    /// subspace bases are those of the last force solve's update, or none
    /// ([`ControllableSubspaces::has_bases`](crate::analysis::subspace::ControllableSubspaces::has_bases)):
    /// updates without a solve count their dimensions only.
    pub fn grasp(&self) -> Option<(&GraspModel, &GraspWorkspace)> {
        self.grasp.as_ref().map(|g| (&*g.model, &*g.ws))
    }

    /// Sets joint values by name. Unknown names are ignored; model joints not in
    /// the message keep their value. The whole message is rejected (nothing
    /// changes) on a length mismatch or a non-finite value of a known joint.
    ///
    /// # Errors
    /// [`RejectReason::LengthMismatch`], [`RejectReason::NotFinite`].
    pub fn set_joint_positions<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[f64],
    ) -> Result<JointStateEffect, InputRejection> {
        apply_joint_positions(
            &self.hand,
            &self.joint_lookup,
            &mut self.names_applied,
            names,
            positions,
            &mut self.q,
        )
    }

    /// Runs the grasp analysis of the joint states to come on a second thread
    /// (see [`crate::stream::prefetch`]): offline replay, which knows them, queues each with
    /// [`Pipeline::prefetch_joint_positions`] before feeding it. At most `depth`
    /// analyses are queued. Results are the same as without.
    ///
    /// # Errors
    /// The thread cannot be started.
    pub fn enable_prefetch(&mut self, depth: usize) -> std::io::Result<()> {
        self.prefetch = Some(Prefetcher::new(depth, self.q.len())?);
        Ok(())
    }

    /// Queues the analysis of the joint values that a later
    /// [`Pipeline::set_joint_positions`] with `names` and `positions` will give,
    /// after the messages already queued; `seq` numbers the message (increasing, for
    /// [`Pipeline::prefetch_retire_before`]). Does nothing without
    /// [`Pipeline::enable_prefetch`], without contacts, or for a message
    /// `set_joint_positions` would reject. Returns `false` only when the queue is
    /// full: queue the same message again later, so that the predicted joint values
    /// follow every message in order.
    pub fn prefetch_joint_positions<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[f64],
        seq: u64,
    ) -> bool {
        self.prefetch_joint_positions_at(names, positions, seq, None)
    }

    /// [`Pipeline::prefetch_joint_positions`] for a message whose update will run
    /// at `at` (the `now` of its [`Pipeline::update_at`]): where the ε rate bound
    /// then says an evaluation is due, the worker evaluates it too when it has the
    /// time (see [`crate::stream::prefetch`]). Results are the same as without.
    pub fn prefetch_joint_positions_at<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[f64],
        seq: u64,
        at: Option<Instant>,
    ) -> bool {
        let (Some(p), Some(g)) = (self.prefetch.as_mut(), self.grasp.as_ref()) else {
            return true;
        };
        let Some(predicted) = p.predicted_mut(&self.q) else {
            return false;
        };
        // The rules of `set_joint_positions`; a rejected message leaves the
        // prediction as it was, as it leaves `q`.
        if apply_joint_positions(
            &self.hand,
            &self.joint_lookup,
            &mut self.names_ahead,
            names,
            positions,
            predicted,
        )
        .is_err()
        {
            return true;
        }
        let schedule = Schedule {
            epsilon: self.settings.epsilon_period.map(|period| EpsilonSchedule {
                period,
                last: self.last_epsilon,
                settings: epsilon_settings(g, &self.settings),
            }),
            solve: (self.settings.optimize_forces && self.force_stage.is_some()).then(|| {
                (
                    self.settings.force_period,
                    g.last_solve.as_ref().map(|(_, t)| *t),
                )
            }),
        };
        p.queue(g.model_id, seq, &g.model, at, &schedule);
        true
    }

    /// Message `seq` has been applied: the analyses queued for earlier messages
    /// are no longer needed (see [`Pipeline::prefetch_joint_positions`]).
    pub fn prefetch_retire_before(&mut self, seq: u64) {
        if let Some(p) = self.prefetch.as_mut() {
            p.retire_before(seq);
        }
    }

    /// What the speculative analysis did (zero without [`Pipeline::enable_prefetch`]).
    pub fn prefetch_stats(&self) -> PrefetchStats {
        self.prefetch.as_ref().map(|p| p.stats).unwrap_or_default()
    }

    fn clear_prefetch(&mut self) {
        if let Some(p) = self.prefetch.as_mut() {
            p.clear();
        }
    }

    /// Sets the external wrench on the object (N, N·m).
    ///
    /// # Errors
    /// [`RejectReason::NotFinite`].
    pub fn set_external_wrench(&mut self, w: [f64; 6]) -> Result<(), InputRejection> {
        if let Some(i) = w.iter().position(|v| !v.is_finite()) {
            return Err(reject(
                RejectReason::NotFinite,
                format!("external wrench: component {i} is {}", w[i]),
            ));
        }
        self.wrench = w;
        Ok(())
    }

    /// Replaces the contact set. An empty set is valid (status `NoContacts`). An
    /// invalid set is rejected whole and the previous set stays.
    ///
    /// # Errors
    /// Unknown finger, link out of range, alpha outside `[0, 1]`, non-finite values.
    pub fn set_contacts(&mut self, input: &ContactSetInput) -> Result<(), InputRejection> {
        if input.contacts.is_empty() {
            self.grasp = None;
            self.clear_prefetch();
            return Ok(());
        }
        let mut contacts = Vec::with_capacity(input.contacts.len());
        let mut mus = Vec::with_capacity(input.contacts.len());
        let mut resolved = Vec::with_capacity(input.contacts.len());
        let mut default_mu = Vec::with_capacity(input.contacts.len());
        for (i, c) in input.contacts.iter().enumerate() {
            let finger = self.resolve_link(i, &c.finger, c.link)?;
            if !c.alpha.is_finite() {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}].alpha is {}", c.alpha),
                ));
            }
            if !(0.0..=1.0).contains(&c.alpha) {
                return Err(reject(
                    RejectReason::AlphaOutOfRange,
                    format!("contacts[{i}].alpha: {} is outside [0, 1]", c.alpha),
                ));
            }
            if !c.mu.is_finite() {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}].mu is {}", c.mu),
                ));
            }
            let mu = if c.mu > 0.0 { c.mu } else { self.settings.mu };
            if let Some(k) = c.offset.iter().position(|v| !v.is_finite()) {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}].offset component {k} is {}", c.offset[k]),
                ));
            }
            contacts.push(Contact {
                offset: Vector3::from(c.offset),
                ..Contact::on_link(finger, c.link, c.alpha, c.kind)
            });
            mus.push(mu);
            default_mu.push(c.mu <= 0.0);
            resolved.push(ContactInput { mu, ..c.clone() });
        }
        let center = match input.object_center {
            Some(c) => {
                if let Some(k) = c.iter().position(|v| !v.is_finite()) {
                    return Err(reject(
                        RejectReason::NotFinite,
                        format!("object_center component {k} is {}", c[k]),
                    ));
                }
                Some(Point3::new(c[0], c[1], c[2]))
            }
            None => None,
        };
        let normals = match &input.normals {
            None => None,
            Some(n) => {
                if n.len() != input.contacts.len() {
                    return Err(reject(
                        RejectReason::LengthMismatch,
                        format!("normals: {} for {} contacts", n.len(), input.contacts.len()),
                    ));
                }
                let mut out = Vec::with_capacity(n.len());
                for (i, v) in n.iter().enumerate() {
                    let v = Vector3::new(v[0], v[1], v[2]);
                    if !v.iter().all(|x| x.is_finite()) {
                        return Err(reject(
                            RejectReason::NotFinite,
                            format!("normals[{i}] is not finite"),
                        ));
                    }
                    if v.norm() < 1e-12 {
                        return Err(reject(
                            RejectReason::InvalidGrasp,
                            format!("normals[{i}] is zero"),
                        ));
                    }
                    out.push(v.normalize());
                }
                Some(out)
            }
        };
        let object = ObjectSpec { center, normals };
        let model = GraspModel::new(
            self.hand.clone(),
            self.synergies.clone(),
            contacts,
            object,
            &self.settings.stiffness,
        )
        .map_err(|e| reject(RejectReason::InvalidGrasp, format!("contacts: {e}")))?;
        let ws = Box::new(GraspWorkspace::new(&model));
        self.contact_sets += 1;
        self.clear_prefetch();
        self.grasp = Some(ActiveGrasp {
            force: ForceResult::new(&model),
            model: Arc::new(model),
            ws,
            contacts: resolved,
            mu: mus,
            default_mu,
            id: self.contact_sets,
            model_id: self.contact_sets,
            last_solve: None,
            epsilon: None,
            wrench_out: DVector::zeros(6),
            geometry_current: false,
        });
        Ok(())
    }

    /// The finger index of contact `i`, checking that the finger exists and has `link`.
    fn resolve_link(&self, i: usize, finger: &str, link: usize) -> Result<usize, InputRejection> {
        let index = self.hand.finger_by_name(finger).ok_or_else(|| {
            let known: Vec<&str> = self.hand.fingers.iter().map(|f| f.name.as_str()).collect();
            reject(
                RejectReason::UnknownFinger,
                format!(
                    "contacts[{i}].finger: hand `{}` has no finger `{finger}` (fingers: {})",
                    self.hand.name,
                    known.join(", ")
                ),
            )
        })?;
        let links = self.hand.fingers[index].joints.len();
        if link >= links {
            return Err(reject(
                RejectReason::LinkOutOfRange,
                format!(
                    "contacts[{i}].link: finger `{finger}` has {links} links (0-based), got {link}"
                ),
            ));
        }
        Ok(index)
    }

    /// Replaces the contact set by contacts given as positions and normals on known
    /// links, as a simulator reports them. Each position is projected on its link's
    /// segment (at the current joint values) to get alpha, and kept as given: the
    /// contact point is that surface point, attached to the link (its offset from
    /// the axis point is stored in the link frame, so it moves with the link at
    /// later joint states). Each normal is used as given, oriented toward the
    /// centroid of the positions (into the object).
    ///
    /// # Errors
    /// As [`Pipeline::set_contacts`]; non-finite positions or normals, zero normals.
    pub fn set_located_contacts(
        &mut self,
        located: &[LocatedContact],
        kind: ContactType,
        mu: f64,
    ) -> Result<(), InputRejection> {
        if located.is_empty() {
            self.grasp = None;
            self.clear_prefetch();
            return Ok(());
        }
        forward_kinematics(&self.hand, &mut self.kin, self.q.as_slice())
            .map_err(|e| reject(RejectReason::NotFinite, format!("joint values: {e}")))?;
        let mut contacts = Vec::with_capacity(located.len());
        for (i, c) in located.iter().enumerate() {
            let finger = self.resolve_link(i, &c.finger, c.link)?;
            if !c.position.iter().chain(&c.normal).all(|v| v.is_finite()) {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}]: position or normal is not finite"),
                ));
            }
            let a = self.kin.link_point(&self.hand, finger, c.link, 0.0);
            let b = self.kin.link_point(&self.hand, finger, c.link, 1.0);
            let d = b - a;
            let p = Point3::from(c.position);
            let alpha = if d.norm_squared() > 0.0 {
                ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let offset = self
                .kin
                .offset_in_link(&self.hand, finger, c.link, alpha, &p);
            contacts.push(ContactInput {
                finger: c.finger.clone(),
                link: c.link,
                alpha,
                kind,
                mu,
                offset: offset.into(),
            });
        }
        let centroid = located
            .iter()
            .fold(Vector3::zeros(), |s, c| s + Vector3::from(c.position))
            / located.len() as f64;
        let normals = located
            .iter()
            .map(|c| {
                let n = Vector3::from(c.normal);
                let n = if n.dot(&(centroid - Vector3::from(c.position))) < 0.0 {
                    -n
                } else {
                    n
                };
                [n.x, n.y, n.z]
            })
            .collect();
        self.set_contacts(&ContactSetInput {
            contacts,
            object_center: None,
            normals: Some(normals),
        })
    }

    /// Marks the output as a rejected input: status `InvalidInput` with the
    /// rejection's message; the rest of the output is that of the last update.
    pub fn reject_output(&mut self, rejection: &InputRejection) -> &GraspOutput {
        self.output.status = OutputStatus::InvalidInput;
        self.output.message.clear();
        self.output.message.push_str(&rejection.message);
        self.output.compute_time_us = 0.0;
        &self.output
    }

    /// Runs one update with the current inputs.
    pub fn update(&mut self) -> &GraspOutput {
        self.update_at(Instant::now())
    }

    /// Runs one update with the current inputs, `now` being the time the rate
    /// bounds of the force solve and of ε are measured against.
    pub fn update_at(&mut self, now: Instant) -> &GraspOutput {
        let t0 = Instant::now();
        let out = &mut self.output;
        out.message.clear();
        out.joint_positions.clear();
        out.joint_positions.extend_from_slice(self.q.as_slice());
        // z = S⁺ (q − q0)
        self.dq.copy_from(&self.q);
        self.dq -= &self.synergies.q0;
        self.s_pinv.mul_to(&self.dq, &mut self.z);
        out.synergy_reference.clear();
        out.synergy_reference
            .extend(self.z.iter().map(|v| finite(*v)));
        out.clear_analysis();
        out.link_segments.clear();
        match self.grasp.as_mut() {
            None => {
                out.contacts.clear();
                out.clear_grasp_matrix();
                out.status = OutputStatus::NoContacts;
                out.message.push_str("no contacts");
            }
            Some(g) => {
                out.contacts.clone_from(&g.contacts);
                // The analyses of this update, from the prefetch worker or made here.
                let mut inline = Inline;
                let source: &mut dyn Analyses = match self.prefetch.as_mut() {
                    Some(p) => p,
                    None => &mut inline,
                };
                // A solve due at this update needs the subspace bases: the
                // analysis computes them at once rather than the rank alone.
                let detail = if self.settings.optimize_forces
                    && self.force_stage.is_some()
                    && Self::solve_due(g, &self.settings, now)
                {
                    SubspaceDetail::Bases
                } else {
                    SubspaceDetail::RankOnly
                };
                let analysed = Self::analyse(g, &self.q, source, detail, out);
                // The analysis ran the kinematics of this q (here or on the worker:
                // the same numbers) unless its geometry failed.
                if g.geometry_current {
                    link_segments(&g.ws.grasp.kin, &mut out.link_segments);
                }
                let stages = if analysed {
                    let epsilon =
                        Self::epsilon(g, &self.settings, &mut self.last_epsilon, now, out, source);
                    let solved = Self::forces(
                        g,
                        &self.settings,
                        &self.wrench,
                        self.force_stage.as_deref_mut(),
                        now,
                        out,
                    );
                    Stages { epsilon, solved }
                } else {
                    // No ε and no solve without a complete analysis.
                    Stages {
                        epsilon: Some(false),
                        solved: false,
                    }
                };
                source.finish(stages);
            }
        }
        if !self.grasp.as_ref().is_some_and(|g| g.geometry_current) {
            // q is finite (inputs are checked), so this cannot fail; links stay
            // empty if it ever did.
            if forward_kinematics(&self.hand, &mut self.kin, self.q.as_slice()).is_ok() {
                link_segments(&self.kin, &mut self.output.link_segments);
            }
        }
        let out = &mut self.output;
        out.compute_time_us = t0.elapsed().as_secs_f64() * 1e6;
        &self.output
    }

    /// The grasp analysis, from `source`; `true` when it is complete (status `Ok`).
    fn analyse(
        g: &mut ActiveGrasp,
        q: &DVector<f64>,
        source: &mut dyn Analyses,
        detail: SubspaceDetail,
        out: &mut GraspOutput,
    ) -> bool {
        let result = source.analyse(&g.model, g.model_id, &mut g.ws, q, detail);
        g.geometry_current = result.is_ok();
        let status = match result {
            Ok(s) => s,
            Err(e) => {
                // A contact on the object centre (for example a single contact
                // with the centroid as centre): no normal, no grasp.
                out.clear_grasp_matrix();
                out.status = OutputStatus::Singular;
                out.message.push_str(&e.to_string());
                return false;
            }
        };
        let data = &g.ws.grasp;
        for p in &data.contact_points {
            out.contact_points
                .push([finite(p.x), finite(p.y), finite(p.z)]);
        }
        for n in &data.contact_normals {
            out.contact_normals
                .push([finite(n.x), finite(n.y), finite(n.z)]);
        }
        let c = data.object_center;
        out.object_center = [finite(c.x), finite(c.y), finite(c.z)];
        out.set_grasp_matrix(&data.g);
        let m = g.ws.metrics();
        out.min_singular_value_g = finite(m.min_singular_value_g);
        out.isotropy_index = finite(m.isotropy_index);
        out.manipulability_ellipsoid_volume = finite(m.manipulability_ellipsoid_volume);
        out.dist_singular_configuration = finite(m.dist_singular_configuration);
        out.uniformity_of_transformation = finite(m.uniformity_of_transformation);
        match status {
            GraspStatus::Ok => {}
            GraspStatus::SingularGrasp => {
                out.status = OutputStatus::Singular;
                out.message.push_str(
                    "G·Kc·Gᵀ is singular: the contacts do not constrain every object motion",
                );
                return false;
            }
            GraspStatus::SingularHand => {
                out.status = OutputStatus::Singular;
                out.message
                    .push_str("the hand compliance is not positive definite");
                return false;
            }
        }
        out.status = OutputStatus::Ok;
        out.stiffness
            .zip_apply(&g.ws.stiffness.k, |o, v| *o = finite(v));
        out.internal_forces_dim = g.ws.subspaces.internal_forces_dim();
        out.rigid_body_motions_dim = g.ws.subspaces.rigid_body_dim();
        true
    }

    /// Ferrari–Canny ε at most once per `epsilon_period` (the nearest-facet search
    /// allocates and takes ≈ 0.45 ms for 40 primitive wrenches: too slow for every
    /// update of a 1 kHz stream), evaluated by `source`. Whether it was evaluated;
    /// `None` when ε is off.
    fn epsilon(
        g: &mut ActiveGrasp,
        settings: &PipelineSettings,
        last: &mut Option<Instant>,
        now: Instant,
        out: &mut GraspOutput,
        source: &mut dyn Analyses,
    ) -> Option<bool> {
        let period = settings.epsilon_period?;
        let due = last.is_none_or(|t| now.saturating_duration_since(t) >= period);
        if due {
            *last = Some(now);
            out.epsilon_evaluated = true;
            let eps = source.epsilon(&g.model, &g.ws, &epsilon_settings(g, settings));
            match eps.result {
                Ok(e) if e.epsilon.is_finite() => g.epsilon = Some((e.epsilon, now)),
                Ok(_) => g.epsilon = None,
                Err(e) => {
                    g.epsilon = None;
                    push_note(&mut out.message, &format!("ferrari_canny: {e}"));
                }
            }
            out.epsilon_time_us = eps.time_us;
        }
        if let Some((epsilon, at)) = g.epsilon {
            out.ferrari_canny = Some(FerrariCanny {
                epsilon,
                age: now.saturating_duration_since(at),
            });
        }
        Some(due)
    }

    /// Whether a force solve is due at `now` for this contact set: its first, or
    /// the force period (`forces.max_rate_hz`) since the last.
    fn solve_due(g: &ActiveGrasp, settings: &PipelineSettings, now: Instant) -> bool {
        match (&g.last_solve, settings.force_period) {
            (None, _) | (_, None) => true,
            (Some((_, at)), Some(p)) => now.saturating_duration_since(*at) >= p,
        }
    }

    /// The force stage, at most once per `force_period` (the first update of a
    /// contact set always solves); between solves the last result is reported
    /// with its age. `true` when it solved.
    fn forces(
        g: &mut ActiveGrasp,
        settings: &PipelineSettings,
        wrench: &[f64; 6],
        stage: Option<&mut (dyn ForceStage + 'static)>,
        now: Instant,
        out: &mut GraspOutput,
    ) -> bool {
        if !settings.optimize_forces {
            push_note(
                &mut out.message,
                "contact forces not computed: force optimisation is off",
            );
            return false;
        }
        let Some(stage) = stage else {
            push_note(
                &mut out.message,
                "contact forces not computed: no force optimiser in this build",
            );
            return false;
        };
        let due = Self::solve_due(g, settings, now);
        if due {
            // E, unless the analysis computed it (a solve was due when it ran,
            // here or ahead on the worker).
            g.ws.ensure_subspace_bases();
            let problem = ForceProblem {
                external_wrench: wrench,
                contacts: &g.contacts,
                mu: &g.mu,
                fmin: settings.fmin,
                fmax: settings.fmax,
                objective: settings.objective,
                torsional_coefficient: settings.torsional_coefficient,
                contact_set: g.id,
            };
            g.force.solver = "";
            let mut outcome = stage.solve(&g.model, &g.ws, &problem, &mut g.force);
            if outcome == ForceOutcome::Optimal {
                let bad = g
                    .force
                    .lambda
                    .iter()
                    .chain(g.force.moments.iter().flatten())
                    .chain(std::iter::once(&g.force.friction_margin))
                    .any(|v| !v.is_finite());
                if bad {
                    outcome = ForceOutcome::NumericalFailure(
                        "force optimiser returned a non-finite value".into(),
                    );
                }
            }
            g.last_solve = Some((outcome, now));
            out.forces_solved = true;
        }
        out.force_solve_time_us = finite(g.force.solve_time_us);
        out.force_solver = g.force.solver;
        let Some((outcome, at)) = &g.last_solve else {
            return due;
        };
        match outcome {
            ForceOutcome::Infeasible(why) => {
                out.status = OutputStatus::ForceInfeasible;
                out.forces_status = ForcesStatus::Infeasible;
                push_note(&mut out.message, why);
            }
            ForceOutcome::NumericalFailure(why) => {
                out.forces_status = ForcesStatus::NumericalFailure;
                push_note(&mut out.message, why);
            }
            ForceOutcome::Optimal => {
                out.forces_status = ForcesStatus::Optimal;
                out.forces_age = Some(now.saturating_duration_since(*at));
                let nc = g.contacts.len();
                for i in 0..nc {
                    let l = &g.force.lambda;
                    out.contact_forces
                        .push([l[3 * i], l[3 * i + 1], l[3 * i + 2]]);
                }
                out.contact_moments.extend_from_slice(&g.force.moments);
                out.friction_margin = g.force.friction_margin;
                if out.forces_solved {
                    // The net contact wrench of the forces just solved, with the G
                    // they were solved for.
                    g.ws.grasp.g.mul_to(&g.force.lambda, &mut g.wrench_out);
                    let w = &g.wrench_out;
                    out.object_wrench = Some([w[0], w[1], w[2], w[3], w[4], w[5]]);
                } else {
                    push_note(
                        &mut out.message,
                        "contact forces of the last solve (force rate limit)",
                    );
                }
            }
        }
        if !out.force_solver.is_empty() {
            push_note(&mut out.message, "forces solved by ");
            out.message.push_str(out.force_solver);
        }
        due
    }
}

/// The ε settings of an evaluation for the active grasp. One μ for the whole
/// wrench space: the smallest, so ε never overstates the grasp when contacts have
/// different friction.
fn epsilon_settings(g: &ActiveGrasp, settings: &PipelineSettings) -> EpsilonSettings {
    let mu = g.mu.iter().copied().fold(f64::INFINITY, f64::min);
    EpsilonSettings {
        edges: settings.epsilon_edges,
        torque_scale: TorqueScale::MaxContactDistance,
        ..EpsilonSettings::with_friction(mu, settings.torsional_coefficient)
    }
}

/// The links of `kin` as output segments.
fn link_segments(kin: &HandData, out: &mut Vec<[[f64; 3]; 2]>) {
    out.extend(kin.link_segments.iter().map(|(a, b)| {
        [
            [finite(a.x), finite(a.y), finite(a.z)],
            [finite(b.x), finite(b.y), finite(b.z)],
        ]
    }));
}

/// Appends a note to a status message ("; " between notes).
fn push_note(message: &mut String, note: &str) {
    if !message.is_empty() {
        message.push_str("; ");
    }
    message.push_str(note);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::grasp::Stiffness;

    fn paradigmatic_pipeline() -> Pipeline {
        let hand = crate::formats::builtin::hand("paradigmatic")
            .unwrap()
            .scaled(0.001, "m");
        let syn = crate::formats::builtin::synergies("santello")
            .unwrap()
            .synergies(Some(4))
            .unwrap();
        let settings = PipelineSettings {
            stiffness: StiffnessSpec {
                contact: Stiffness::Scalar(1000.0),
                joint: Stiffness::Scalar(0.001),
                synergy: Stiffness::Scalar(0.001),
                wrist: Stiffness::Scalar(1.0),
            },
            ..PipelineSettings::default()
        };
        Pipeline::new(hand, syn, settings, &HashMap::new()).unwrap()
    }

    fn tripod() -> ContactSetInput {
        let c = |f: &str| ContactInput {
            finger: f.into(),
            link: 3,
            alpha: 1.0,
            kind: ContactType::HardFinger,
            mu: 0.0,
            offset: [0.0; 3],
        };
        ContactSetInput {
            contacts: vec![c("thumb"), c("index"), c("middle")],
            object_center: None,
            normals: None,
        }
    }

    #[test]
    fn no_contacts_then_tripod() {
        let mut p = paradigmatic_pipeline();
        assert_eq!(p.update().status, OutputStatus::NoContacts);
        p.set_contacts(&tripod()).unwrap();
        let out = p.update();
        assert_eq!(out.status, OutputStatus::Ok, "{}", out.message);
        assert_eq!(out.grasp_matrix.shape(), (6, 9));
        assert_eq!(out.internal_forces_dim, 3);
        assert_eq!(out.forces_status, ForcesStatus::NotComputed);
        assert!(out.contact_forces.is_empty() && out.object_wrench.is_none());
        assert!(out.contacts.iter().all(|c| c.mu == 0.5));
        // q = q0: z = 0
        assert!(out.synergy_reference.iter().all(|z| z.abs() < 1e-12));
    }

    #[test]
    fn rejected_inputs_keep_state() {
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        let q_before = p.joint_positions().to_vec();
        let e = p
            .set_joint_positions(&["thumb_j0", "index_j1"], &[0.1])
            .unwrap_err();
        assert_eq!(e.reason, RejectReason::LengthMismatch);
        let e = p
            .set_joint_positions(&["thumb_j0", "index_j1"], &[0.1, f64::NAN])
            .unwrap_err();
        assert_eq!(e.reason, RejectReason::NotFinite);
        assert_eq!(p.joint_positions(), q_before.as_slice());
        // NaN on an unknown joint is ignored with it.
        let eff = p
            .set_joint_positions(&["thumb_j0", "wrist"], &[0.2, f64::NAN])
            .unwrap();
        assert_eq!(
            eff,
            JointStateEffect {
                matched: 1,
                unknown: 1
            }
        );
        assert_eq!(p.joint_positions()[0], 0.2);
        let mut bad = tripod();
        bad.contacts[1].finger = "pinky".into();
        assert_eq!(
            p.set_contacts(&bad).unwrap_err().reason,
            RejectReason::UnknownFinger
        );
        let mut bad = tripod();
        bad.contacts[1].link = 4;
        assert_eq!(
            p.set_contacts(&bad).unwrap_err().reason,
            RejectReason::LinkOutOfRange
        );
        let mut bad = tripod();
        bad.contacts[2].alpha = 1.5;
        assert_eq!(
            p.set_contacts(&bad).unwrap_err().reason,
            RejectReason::AlphaOutOfRange
        );
        // The tripod is still in force.
        assert_eq!(p.update().status, OutputStatus::Ok);
    }

    #[test]
    fn singular_grasp_has_no_nan() {
        let mut p = paradigmatic_pipeline();
        let mut one = tripod();
        one.contacts.truncate(2);
        p.set_contacts(&one).unwrap();
        let out = p.update();
        assert_eq!(out.status, OutputStatus::Singular, "{}", out.message);
        assert!(out.stiffness.iter().all(|v| *v == 0.0));
        assert!(out.grasp_matrix.iter().all(|v| v.is_finite()));
        one.contacts.truncate(1);
        p.set_contacts(&one).unwrap();
        let out = p.update();
        assert_eq!(out.status, OutputStatus::Singular, "{}", out.message);
    }

    #[test]
    fn located_contacts_project_on_links() {
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        let reference = p.update().clone();
        let located: Vec<LocatedContact> = ["thumb", "index", "middle"]
            .iter()
            .zip(&reference.contact_points)
            .zip(&reference.contact_normals)
            .enumerate()
            .map(|(i, ((f, pt), n))| LocatedContact {
                finger: f.to_string(),
                link: 3,
                position: *pt,
                // one normal given outward: it is flipped
                normal: if i == 1 { [-n[0], -n[1], -n[2]] } else { *n },
            })
            .collect();
        p.set_located_contacts(&located, ContactType::HardFinger, 0.0)
            .unwrap();
        let out = p.update();
        assert_eq!(out.status, OutputStatus::Ok);
        for (c, r) in out.contacts.iter().zip(&reference.contacts) {
            assert!(
                (c.alpha - r.alpha).abs() < 1e-9,
                "{} vs {}",
                c.alpha,
                r.alpha
            );
        }
        assert!((&out.grasp_matrix - &reference.grasp_matrix).amax() < 1e-12);
        for (n, r) in out.contact_normals.iter().zip(&reference.contact_normals) {
            for k in 0..3 {
                assert!((n[k] - r[k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn located_contacts_off_the_axis_are_used_as_given() {
        // Surface points 8 mm off each fingertip's link axis, as a simulator reports
        // them: the analysis uses them as given and they move with their links.
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        let reference = p.update().clone();
        let center = Vector3::from(reference.object_center);
        let located: Vec<LocatedContact> = ["thumb", "index", "middle"]
            .iter()
            .zip(&reference.contact_points)
            .map(|(f, pt)| {
                let pt = Vector3::from(*pt);
                let inward = (center - pt).normalize();
                LocatedContact {
                    finger: f.to_string(),
                    link: 3,
                    position: (pt + inward * 0.008).into(),
                    normal: inward.into(),
                }
            })
            .collect();
        p.set_located_contacts(&located, ContactType::HardFinger, 0.0)
            .unwrap();
        let out = p.update().clone();
        assert_eq!(out.status, OutputStatus::Ok, "{}", out.message);
        for (c, l) in out.contact_points.iter().zip(&located) {
            for k in 0..3 {
                assert!(
                    (c[k] - l.position[k]).abs() < 1e-12,
                    "{c:?} vs {:?}",
                    l.position
                );
            }
        }
        // G's moment rows use the given points: G's force column block of contact i
        // has [p_i − o]× in rows 3..6.
        let o = Vector3::from(out.object_center);
        for (i, l) in located.iter().enumerate() {
            let r = Vector3::from(l.position) - o;
            let g = |row: usize, col: usize| out.grasp_matrix[(row, col)];
            assert!((g(3, 3 * i + 1) + r.z).abs() < 1e-12);
            assert!((g(4, 3 * i) - r.z).abs() < 1e-12);
            assert!((g(5, 3 * i) + r.y).abs() < 1e-12);
        }
        // Move the fingers: each contact point stays attached to its link, and J's
        // translational rows are the derivative of that attached point.
        let names: Vec<String> = p.joint_names().to_vec();
        let mut q: Vec<f64> = p.joint_positions().to_vec();
        for v in q.iter_mut() {
            *v += 0.05;
        }
        p.set_joint_positions(&names, &q).unwrap();
        let out = p.update().clone();
        assert_eq!(out.status, OutputStatus::Ok, "{}", out.message);
        let (model, ws) = p.grasp().unwrap();
        let h = 1e-7;
        for (i, c) in model.contacts.iter().enumerate() {
            assert!(c.offset.norm() > 0.007 && c.offset.norm() < 0.009);
            let at = |q: &[f64]| {
                let mut kin = crate::model::kinematics::HandData::new(&model.hand);
                forward_kinematics(&model.hand, &mut kin, q).unwrap();
                kin.link_point_offset(&model.hand, c.finger, c.link, c.alpha, &c.offset)
            };
            let p0 = at(&q);
            for k in 0..3 {
                assert!((p0[k] - out.contact_points[i][k]).abs() < 1e-12);
            }
            for j in 0..q.len() {
                let mut qp = q.clone();
                qp[j] += h;
                let d = (at(&qp) - p0) / h;
                for k in 0..3 {
                    let jac = ws.grasp.j[(3 * i + k, j)];
                    assert!(
                        (jac - d[k]).abs() < 1e-6,
                        "J[{}, {j}] {jac} vs {}",
                        3 * i + k,
                        d[k]
                    );
                }
            }
        }
    }

    struct Fixed(Vec<f64>);
    impl ForceStage for Fixed {
        fn solve(
            &mut self,
            _: &GraspModel,
            _: &GraspWorkspace,
            _: &ForceProblem<'_>,
            r: &mut ForceResult,
        ) -> ForceOutcome {
            r.lambda.copy_from_slice(&self.0);
            r.friction_margin = 0.25;
            ForceOutcome::Optimal
        }
    }

    struct NoSolution;
    impl ForceStage for NoSolution {
        fn solve(
            &mut self,
            _: &GraspModel,
            _: &GraspWorkspace,
            p: &ForceProblem<'_>,
            _: &mut ForceResult,
        ) -> ForceOutcome {
            ForceOutcome::Infeasible(format!(
                "no forces within [{}, {}] N balance the load",
                p.fmin, p.fmax
            ))
        }
    }

    #[test]
    fn infeasible_forces_are_a_status() {
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        p.set_force_stage(Box::new(NoSolution));
        p.set_external_wrench([0.0, 0.0, -100.0, 0.0, 0.0, 0.0])
            .unwrap();
        let out = p.update();
        assert_eq!(out.status, OutputStatus::ForceInfeasible);
        assert_eq!(out.forces_status, ForcesStatus::Infeasible);
        assert!(out.message.contains("[1, 30] N"), "{}", out.message);
        assert!(out.contact_forces.is_empty() && out.object_wrench.is_none());
        // The analysis itself is complete.
        assert_eq!(out.internal_forces_dim, 3);
        assert!(out.stiffness.iter().any(|v| *v != 0.0));
        assert!(p
            .set_external_wrench([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])
            .is_err());
    }

    #[test]
    fn force_stage_plugs_in() {
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        let lambda = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        p.set_force_stage(Box::new(Fixed(lambda.clone())));
        let out = p.update().clone();
        assert_eq!(out.forces_status, ForcesStatus::Optimal);
        assert_eq!(out.contact_forces.len(), 3);
        assert_eq!(out.grasp_matrix.shape(), (6, 9));
        let w = &out.grasp_matrix * DVector::from_vec(lambda);
        let ow = out.object_wrench.unwrap();
        for k in 0..6 {
            assert!((w[k] - ow[k]).abs() < 1e-12);
        }
    }

    fn optimizer_pipeline(settings: PipelineSettings) -> Pipeline {
        let mut p = paradigmatic_pipeline();
        p.settings = PipelineSettings {
            stiffness: p.settings.stiffness.clone(),
            ..settings
        };
        p.set_force_stage(Box::new(OptimizerStage::new()));
        p
    }

    fn check_forces(out: &GraspOutput, w: &[f64; 6]) {
        assert_eq!(out.forces_status, ForcesStatus::Optimal, "{}", out.message);
        let g = &out.grasp_matrix;
        let lambda =
            DVector::from_iterator(g.ncols(), out.contact_forces.iter().flatten().copied());
        let gl = g * &lambda;
        let ow = out.object_wrench.expect("object wrench");
        let scale = 1.0 + w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut margin = f64::INFINITY;
        for k in 0..6 {
            assert!(
                (gl[k] + w[k]).abs() <= 1e-6 * scale,
                "G λ = {gl} vs w {w:?}"
            );
            assert!((ow[k] - gl[k]).abs() <= 1e-12 * scale);
        }
        for ((f, n), c) in out
            .contact_forces
            .iter()
            .zip(&out.contact_normals)
            .zip(&out.contacts)
        {
            let f = Vector3::from(*f);
            let n = Vector3::from(*n);
            let fn_ = f.dot(&n);
            let ft = (f - n * fn_).norm();
            assert!(fn_ >= 1.0 - 1e-6 && f.norm() <= 30.0 + 1e-6, "{f}");
            assert!(ft <= c.mu * fn_ + 1e-9);
            margin = margin.min(c.mu * fn_ - ft);
        }
        assert!((margin - out.friction_margin).abs() < 1e-9);
    }

    #[test]
    fn optimizer_stage_balances_the_load() {
        let mut p = optimizer_pipeline(PipelineSettings::default());
        p.set_contacts(&tripod()).unwrap();
        let out = p.update().clone();
        assert_eq!(out.status, OutputStatus::Ok, "{}", out.message);
        check_forces(&out, &[0.0; 6]);
        assert!(out.friction_margin > 0.0 && out.forces_age == Some(Duration::ZERO));
        assert!(out.force_solve_time_us > 0.0);
        let w = [0.3, -0.2, -1.5, 0.01, 0.0, -0.005];
        p.set_external_wrench(w).unwrap();
        let out = p.update().clone();
        check_forces(&out, &w);
        // Too heavy for 3 × 30 N: infeasible, the binding constraints named.
        p.set_external_wrench([0.0, 0.0, -200.0, 0.0, 0.0, 0.0])
            .unwrap();
        let out = p.update().clone();
        assert_eq!(out.status, OutputStatus::ForceInfeasible);
        assert_eq!(out.forces_status, ForcesStatus::Infeasible);
        assert!(out.message.contains("binding: "), "{}", out.message);
        assert!(out.message.contains("max_force"), "{}", out.message);
        assert!(out.contact_forces.is_empty() && out.object_wrench.is_none());
        p.set_external_wrench(w).unwrap();
        check_forces(p.update(), &w);
    }

    #[test]
    fn optimizer_stage_rebuilds_only_on_a_new_contact_set() {
        let mut p = paradigmatic_pipeline();
        p.set_contacts(&tripod()).unwrap();
        p.update();
        let mu = [0.5; 3];
        let mut stage = OptimizerStage::new();
        let grasp = p.grasp.as_mut().unwrap();
        let mut problem = ForceProblem {
            external_wrench: &[0.0; 6],
            contacts: &grasp.contacts,
            mu: &mu,
            fmin: 1.0,
            fmax: 30.0,
            objective: ForceObjective::Margin,
            torsional_coefficient: 0.002,
            contact_set: 7,
        };
        // The pipeline's updates count the internal forces only (no force stage
        // here to ask for the basis).
        grasp.ws.ensure_subspace_bases();
        let mut r = ForceResult::new(&grasp.model);
        for _ in 0..3 {
            let o = stage.solve(&grasp.model, &grasp.ws, &problem, &mut r);
            assert_eq!(o, ForceOutcome::Optimal);
        }
        assert_eq!(stage.builds(), 1);
        problem.contact_set = 8;
        stage.solve(&grasp.model, &grasp.ws, &problem, &mut r);
        assert_eq!(stage.builds(), 2);
    }

    #[test]
    fn epsilon_evaluated_ahead_is_the_one_due() {
        // Joint states every 10 ms along a closing motion, ε at most every 35 ms:
        // the forecast marks the updates where ε falls due, the worker evaluates
        // them (told to take every extra piece of work), and the outputs equal
        // those of a pipeline without a worker.
        let run = |prefetch: bool, skip_first: bool| {
            let mut p = optimizer_pipeline(PipelineSettings {
                force_period: Some(Duration::from_millis(20)),
                epsilon_period: Some(Duration::from_millis(35)),
                ..PipelineSettings::default()
            });
            if prefetch {
                p.enable_prefetch(64).unwrap();
                // Whatever the worker's pace: the load rule is timing.
                p.prefetch.as_mut().unwrap().always_extra = true;
            }
            p.set_contacts(&tripod()).unwrap();
            let t0 = Instant::now();
            let mut outs = vec![p.update_at(t0).clone()];
            let names = p.joint_names().to_vec();
            let q0 = p.joint_positions().to_vec();
            let msgs: Vec<Vec<f64>> = (1..=20)
                .map(|k| q0.iter().map(|v| v + 0.004 * k as f64).collect())
                .collect();
            let at = |k: usize| t0 + Duration::from_millis(10 * k as u64);
            // As replay does: up to 8 messages queued ahead of the one applied.
            let mut queued = 0;
            for (i, q) in msgs.iter().enumerate() {
                while prefetch && queued < msgs.len().min(i + 8) {
                    // One message queued without a time: no forecast for it.
                    let when = (!(skip_first && queued == 3)).then(|| at(queued + 1));
                    let seq = queued as u64 + 1;
                    assert!(p.prefetch_joint_positions_at(&names, &msgs[queued], seq, when));
                    queued += 1;
                }
                p.set_joint_positions(&names, q).unwrap();
                p.prefetch_retire_before(i as u64 + 1);
                outs.push(p.update_at(at(i + 1)).clone());
            }
            (outs, p.prefetch_stats())
        };
        let (want, none) = run(false, false);
        assert_eq!(none, PrefetchStats::default());
        let evaluated = want.iter().filter(|o| o.epsilon_evaluated).count();
        // t = 0, 40, 80, 120, 160, 200 ms.
        assert_eq!(evaluated, 6);
        for skip in [false, true] {
            let (got, stats) = run(true, skip);
            assert_eq!(stats.used, 20, "{stats:?}");
            for (a, b) in got.iter().zip(&want) {
                assert_eq!(a.epsilon_evaluated, b.epsilon_evaluated);
                let bits = |o: &GraspOutput| o.ferrari_canny.map(|e| (e.epsilon.to_bits(), e.age));
                assert_eq!(bits(a), bits(b));
                assert_eq!(a.contact_forces, b.contact_forces);
                assert_eq!(a.internal_forces_dim, b.internal_forces_dim);
                assert_eq!(a.stiffness, b.stiffness);
            }
            // Solves at 0 (the update before any message), 20, 40, … 200 ms: the
            // worker computed the bases of all but the first; with message 4 (a
            // solve at 40 ms) queued without a time, the solve forecast is out of
            // phase for the messages queued before it (50 … 110 ms), and right
            // again for 120 … 200 ms.
            assert_eq!(stats.bases_used, if skip { 6 } else { 10 }, "{stats:?}");
            if skip {
                // Message 4 queued without a time: ε due there (40 ms) is evaluated
                // on the pipeline's thread; the messages queued before that update
                // keep the forecast's wrong phase (ε at 50 and 90 ms evaluated ahead
                // for nothing, 80 ms on the pipeline's thread); those queued after
                // it are right again (120, 160, 200 ms).
                assert_eq!(
                    (stats.epsilon_used, stats.epsilon_discarded),
                    (3, 2),
                    "{stats:?}"
                );
            } else {
                // All but the first (the update before any message).
                assert_eq!(
                    (stats.epsilon_used, stats.epsilon_discarded),
                    (5, 0),
                    "{stats:?}"
                );
            }
        }
    }

    #[test]
    fn force_and_epsilon_rates_are_bounded() {
        let mut p = optimizer_pipeline(PipelineSettings {
            force_period: Some(Duration::from_millis(10)),
            epsilon_period: Some(Duration::from_millis(100)),
            ..PipelineSettings::default()
        });
        p.set_contacts(&tripod()).unwrap();
        let t0 = Instant::now();
        let out = p.update_at(t0).clone();
        assert!(out.forces_solved && out.epsilon_evaluated);
        let eps = out.ferrari_canny.expect("ε evaluated");
        assert!(eps.epsilon > 0.0 && eps.age == Duration::ZERO);
        let out = p.update_at(t0 + Duration::from_millis(5)).clone();
        assert!(!out.forces_solved && !out.epsilon_evaluated);
        assert_eq!(out.forces_status, ForcesStatus::Optimal);
        assert_eq!(out.forces_age, Some(Duration::from_millis(5)));
        assert_eq!(
            out.ferrari_canny,
            Some(FerrariCanny {
                epsilon: eps.epsilon,
                age: Duration::from_millis(5)
            })
        );
        assert!(out.object_wrench.is_none() && out.contact_forces.len() == 3);
        let out = p.update_at(t0 + Duration::from_millis(10)).clone();
        assert!(out.forces_solved && !out.epsilon_evaluated);
        check_forces(&out, &[0.0; 6]);
        // A new contact set solves at once; its ε waits for the next slot.
        p.set_contacts(&tripod()).unwrap();
        let out = p.update_at(t0 + Duration::from_millis(11)).clone();
        assert!(out.forces_solved && !out.epsilon_evaluated);
        assert_eq!(out.ferrari_canny, None);
        let out = p.update_at(t0 + Duration::from_millis(100)).clone();
        assert!(out.epsilon_evaluated && out.ferrari_canny.is_some_and(|e| e.epsilon > 0.0));
    }

    #[test]
    fn settings_change_at_run_time_without_a_new_contact_set() {
        let mut p = optimizer_pipeline(PipelineSettings {
            force_period: Some(Duration::from_secs(10)),
            epsilon_period: Some(Duration::from_secs(10)),
            ..PipelineSettings::default()
        });
        let mut set = tripod();
        set.contacts[2].mu = 0.8; // its own μ: the default does not reach it
        p.set_contacts(&set).unwrap();
        let t0 = Instant::now();
        let before = p.update_at(t0).clone();
        check_forces(&before, &[0.0; 6]);
        let id = p.grasp.as_ref().unwrap().id;
        // Within both rate limits, a friction change still solves and evaluates ε.
        let mut s = p.settings().clone();
        s.mu = 1.0;
        p.set_settings(s).unwrap();
        let out = p.update_at(t0 + Duration::from_millis(1)).clone();
        assert!(out.forces_solved && out.epsilon_evaluated);
        let mu: Vec<f64> = out.contacts.iter().map(|c| c.mu).collect();
        assert_eq!(mu, [1.0, 1.0, 0.8]);
        check_forces(&out, &[0.0; 6]);
        assert_ne!(out.friction_margin, before.friction_margin);
        let epsilon = |o: &GraspOutput| o.ferrari_canny.expect("ε evaluated").epsilon;
        assert_ne!(epsilon(&out), epsilon(&before));
        assert_ne!(p.grasp.as_ref().unwrap().id, id, "a new force problem");
        // The contact set, G and joint values are those of before.
        assert_eq!(out.grasp_matrix, before.grasp_matrix);
        // A rate change alone does not force a solve.
        let mut s = p.settings().clone();
        s.force_period = Some(Duration::from_secs(20));
        p.set_settings(s).unwrap();
        assert!(!p.update_at(t0 + Duration::from_millis(2)).forces_solved);
        // Refused settings change nothing.
        for bad in [
            PipelineSettings {
                mu: -1.0,
                ..p.settings().clone()
            },
            PipelineSettings {
                fmin: 40.0,
                ..p.settings().clone()
            },
            PipelineSettings {
                stiffness: StiffnessSpec::default(),
                ..p.settings().clone()
            },
        ] {
            let keep = p.settings().clone();
            assert!(p.set_settings(bad).is_err());
            assert_eq!(*p.settings(), keep);
        }
        // Bounds and objective: a solve at once with the new problem.
        let mut s = p.settings().clone();
        s.fmin = 3.0;
        s.objective = ForceObjective::MinNormal;
        p.set_settings(s).unwrap();
        let out = p.update_at(t0 + Duration::from_millis(3)).clone();
        assert!(out.forces_solved, "{}", out.message);
        for (f, n) in out.contact_forces.iter().zip(&out.contact_normals) {
            assert!(Vector3::from(*f).dot(&Vector3::from(*n)) >= 3.0 - 1e-6);
        }
    }

    struct Failing(bool);
    impl ForceStage for Failing {
        fn solve(
            &mut self,
            _: &GraspModel,
            _: &GraspWorkspace,
            _: &ForceProblem<'_>,
            r: &mut ForceResult,
        ) -> ForceOutcome {
            if self.0 {
                // Claims an optimum but writes NaN: the pipeline must not pass it on.
                r.lambda.fill(f64::NAN);
                ForceOutcome::Optimal
            } else {
                ForceOutcome::NumericalFailure("force optimiser: MaxIterations".into())
            }
        }
    }

    #[test]
    fn numerical_failure_is_a_status_never_nan() {
        for nan in [false, true] {
            let mut p = paradigmatic_pipeline();
            p.set_contacts(&tripod()).unwrap();
            p.set_force_stage(Box::new(Failing(nan)));
            let out = p.update();
            // The analysis is complete; only the forces are missing, and say why.
            assert_eq!(out.status, OutputStatus::Ok);
            assert_eq!(out.forces_status, ForcesStatus::NumericalFailure);
            let why = if nan { "non-finite" } else { "MaxIterations" };
            assert!(out.message.contains(why), "{}", out.message);
            assert!(out.contact_forces.is_empty() && out.object_wrench.is_none());
            assert_eq!(out.friction_margin, 0.0);
            assert_eq!(out.forces_age, None);
        }
    }
}
