//! The online analysis pipeline, independent of ROS: joint values by name, contact
//! sets by finger name, an external wrench in; one [`GraspOutput`] per update out.
//!
//! The ROS 2 node ([`crate::node`]) and offline replay drive the same [`Pipeline`],
//! so both produce the same numbers for the same inputs. Everything here is SI: the
//! hand model must already be in metres (see [`crate::io::node_config`]).
//!
//! Input that does not describe a valid grasp is rejected with an [`InputRejection`]
//! (a reason and a message) and the previous valid input stays in force; an update
//! never panics and never writes NaN into its output (non-finite values become 0,
//! and the status says why).
//!
//! Optimal contact forces come from a pluggable [`ForceStage`]. Without one
//! ([`Pipeline::set_force_stage`] not called) the output says so
//! ([`ForcesStatus::NotComputed`]) and carries no forces.

use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::contact::{Contact, ContactType};
use crate::grasp::{GraspModel, ObjectSpec, StiffnessSpec};
use crate::hand::HandModel;
use crate::kinematics::{forward_kinematics, HandData};
use crate::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use std::collections::HashMap;
use std::time::Instant;

/// Overall status of an update (the `status` of `graspkit_msgs/GraspState`).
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

impl OutputStatus {
    /// The `uint8` code of `graspkit_msgs/GraspState`.
    pub fn code(self) -> u8 {
        match self {
            OutputStatus::Ok => 0,
            OutputStatus::NoContacts => 1,
            OutputStatus::Singular => 2,
            OutputStatus::ForceInfeasible => 3,
            OutputStatus::InvalidInput => 4,
        }
    }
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
}

impl ForcesStatus {
    /// The `uint8` code of `graspkit_msgs/GraspState.forces_status`.
    pub fn code(self) -> u8 {
        match self {
            ForcesStatus::NotComputed => 0,
            ForcesStatus::Optimal => 1,
            ForcesStatus::Infeasible => 2,
        }
    }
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
}

impl RejectReason {
    /// Every reason, in a fixed order (for diagnostics).
    pub const ALL: [RejectReason; 7] = [
        RejectReason::LengthMismatch,
        RejectReason::NotFinite,
        RejectReason::UnknownFinger,
        RejectReason::LinkOutOfRange,
        RejectReason::AlphaOutOfRange,
        RejectReason::UnknownContactType,
        RejectReason::InvalidGrasp,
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
#[derive(Debug, Clone, PartialEq)]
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
    pub friction: f64,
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

/// What users choose to optimise when a force stage is present.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceObjective {
    /// SynGrasp's `SGVcost`: keep forces away from the friction cone boundary and
    /// from the force bounds.
    SyngraspVcost,
    /// Maximise the smallest friction margin.
    MaxFrictionMargin,
    /// Minimise the sum of squared contact forces.
    MinSquaredForces,
}

/// Settings of a [`Pipeline`] (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineSettings {
    /// Stiffness: contact Kc (N/m; N·m/rad on moment rows), joint Kq (N·m/rad),
    /// synergy Kz, wrist Kw.
    pub stiffness: StiffnessSpec,
    /// Default Coulomb friction coefficient.
    pub friction: f64,
    /// Minimum normal force of each contact, N.
    pub force_min: f64,
    /// Maximum force of each contact, N.
    pub force_max: f64,
    /// Objective of the force stage.
    pub objective: ForceObjective,
    /// Run the force stage (when one is plugged in).
    pub optimize_forces: bool,
}

impl Default for PipelineSettings {
    fn default() -> Self {
        PipelineSettings {
            stiffness: StiffnessSpec::default(),
            friction: 0.5,
            force_min: 1.0,
            force_max: 30.0,
            objective: ForceObjective::SyngraspVcost,
            optimize_forces: true,
        }
    }
}

/// The force problem handed to a [`ForceStage`].
#[derive(Debug, Clone, Copy)]
pub struct ForceProblem<'a> {
    /// External wrench on the object (force N, moment N·m), in the hand frame.
    pub external_wrench: &'a [f64; 6],
    /// Friction coefficient of each contact.
    pub friction: &'a [f64],
    /// Minimum normal force, N.
    pub force_min: f64,
    /// Maximum force, N.
    pub force_max: f64,
    /// The objective.
    pub objective: ForceObjective,
}

/// Outcome of a force stage.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceOutcome {
    /// `lambda` (length `model.nl`, the row order of H) was written.
    Optimal {
        /// Ferrari–Canny ε of the grasp, when the stage computes it.
        ferrari_canny: Option<f64>,
    },
    /// No contact forces satisfy equilibrium, friction and bounds.
    Infeasible(String),
}

/// A contact-force optimiser plugged into the pipeline (the clarabel-based
/// `graspkit::optimize` when it lands). Runs after a successful analysis.
pub trait ForceStage: Send {
    /// Solves for the contact forces of the analysed grasp, writing `lambda`.
    fn solve(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        problem: &ForceProblem<'_>,
        lambda: &mut DVector<f64>,
    ) -> ForceOutcome;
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
    /// Columns of G (rows of H).
    pub grasp_matrix_cols: usize,
    /// G, 6 × cols, row-major.
    pub grasp_matrix: Vec<f64>,
    /// Grasp stiffness, 6 × 6 row-major.
    pub stiffness: [f64; 36],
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
    /// Ferrari–Canny ε (0 unless the force stage computes it).
    pub ferrari_canny: f64,
    /// Status of the contact forces.
    pub forces_status: ForcesStatus,
    /// Contact force of each contact, N (empty unless `Optimal`).
    pub contact_forces: Vec<[f64; 3]>,
    /// Net contact wrench on the object G·λ (empty unless `Optimal`).
    pub object_wrench: Option<[f64; 6]>,
    /// min over contacts of μ·f_n − |f_t|, N (0 unless `Optimal`).
    pub friction_margin: f64,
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
            grasp_matrix_cols: 0,
            grasp_matrix: Vec::new(),
            stiffness: [0.0; 36],
            internal_forces_dim: 0,
            rigid_body_motions_dim: 0,
            min_singular_value_g: 0.0,
            isotropy_index: 0.0,
            manipulability_ellipsoid_volume: 0.0,
            dist_singular_configuration: 0.0,
            uniformity_of_transformation: 0.0,
            ferrari_canny: 0.0,
            forces_status: ForcesStatus::NotComputed,
            contact_forces: Vec::new(),
            object_wrench: None,
            friction_margin: 0.0,
            synergy_reference: Vec::new(),
            compute_time_us: 0.0,
        }
    }

    fn clear_analysis(&mut self) {
        self.contact_points.clear();
        self.contact_normals.clear();
        self.object_center = [0.0; 3];
        self.grasp_matrix_cols = 0;
        self.grasp_matrix.clear();
        self.stiffness = [0.0; 36];
        self.internal_forces_dim = 0;
        self.rigid_body_motions_dim = 0;
        self.min_singular_value_g = 0.0;
        self.isotropy_index = 0.0;
        self.manipulability_ellipsoid_volume = 0.0;
        self.dist_singular_configuration = 0.0;
        self.uniformity_of_transformation = 0.0;
        self.ferrari_canny = 0.0;
        self.forces_status = ForcesStatus::NotComputed;
        self.contact_forces.clear();
        self.object_wrench = None;
        self.friction_margin = 0.0;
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

/// The analysed grasp of the current contact set.
struct ActiveGrasp {
    model: GraspModel,
    ws: GraspWorkspace,
    contacts: Vec<ContactInput>,
    friction: Vec<f64>,
    lambda: DVector<f64>,
}

/// Statistics of what a joint-state message did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JointStateEffect {
    /// Model joints set from the message.
    pub matched: usize,
    /// Names in the message that match no model joint (ignored).
    pub unknown: usize,
}

/// The online pipeline: current joint values, contact set and wrench, and the
/// analysis state of the grasp they define.
pub struct Pipeline {
    hand: HandModel,
    kin: HandData,
    synergies: Synergies,
    settings: PipelineSettings,
    joint_lookup: HashMap<String, usize>,
    joint_names: Vec<String>,
    q: DVector<f64>,
    dq: DVector<f64>,
    s_pinv: DMatrix<f64>,
    z: DVector<f64>,
    wrench: [f64; 6],
    grasp: Option<ActiveGrasp>,
    force_stage: Option<Box<dyn ForceStage>>,
    output: GraspOutput,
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
        if !(settings.friction.is_finite() && settings.friction > 0.0) {
            return Err(invalid(format!(
                "friction: {} must be positive",
                settings.friction
            )));
        }
        if !(settings.force_min.is_finite()
            && settings.force_max.is_finite()
            && settings.force_min >= 0.0
            && settings.force_max > settings.force_min)
        {
            return Err(invalid(format!(
                "forces: need 0 <= min ({}) < max ({})",
                settings.force_min, settings.force_max
            )));
        }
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
            joint_names,
            q,
            dq: DVector::zeros(nq),
            s_pinv,
            z: DVector::zeros(nz),
            wrench: [0.0; 6],
            grasp: None,
            force_stage: None,
            output: GraspOutput::new(),
        };
        out.output.message = "no contacts".into();
        Ok(out)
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
    pub fn grasp(&self) -> Option<(&GraspModel, &GraspWorkspace)> {
        self.grasp.as_ref().map(|g| (&g.model, &g.ws))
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
        let mut effect = JointStateEffect::default();
        for (name, &v) in names.iter().zip(positions) {
            if self.joint_lookup.contains_key(name.as_ref()) {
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
        for (name, &v) in names.iter().zip(positions) {
            if let Some(&i) = self.joint_lookup.get(name.as_ref()) {
                self.q[i] = v;
            }
        }
        Ok(effect)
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
            return Ok(());
        }
        let mut contacts = Vec::with_capacity(input.contacts.len());
        let mut friction = Vec::with_capacity(input.contacts.len());
        let mut resolved = Vec::with_capacity(input.contacts.len());
        for (i, c) in input.contacts.iter().enumerate() {
            let finger = self.hand.finger_by_name(&c.finger).ok_or_else(|| {
                let known: Vec<&str> = self.hand.fingers.iter().map(|f| f.name.as_str()).collect();
                reject(
                    RejectReason::UnknownFinger,
                    format!(
                        "contacts[{i}].finger: hand `{}` has no finger `{}` (fingers: {})",
                        self.hand.name,
                        c.finger,
                        known.join(", ")
                    ),
                )
            })?;
            let links = self.hand.fingers[finger].joints.len();
            if c.link >= links {
                return Err(reject(
                    RejectReason::LinkOutOfRange,
                    format!(
                        "contacts[{i}].link: finger `{}` has {links} links (0-based), got {}",
                        c.finger, c.link
                    ),
                ));
            }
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
            if !c.friction.is_finite() {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}].friction is {}", c.friction),
                ));
            }
            let mu = if c.friction > 0.0 {
                c.friction
            } else {
                self.settings.friction
            };
            contacts.push(Contact {
                finger,
                link: c.link,
                alpha: c.alpha,
                kind: c.kind,
            });
            friction.push(mu);
            resolved.push(ContactInput {
                friction: mu,
                ..c.clone()
            });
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
        let ws = GraspWorkspace::new(&model);
        let nl = model.nl;
        self.grasp = Some(ActiveGrasp {
            model,
            ws,
            contacts: resolved,
            friction,
            lambda: DVector::zeros(nl),
        });
        Ok(())
    }

    /// Replaces the contact set by contacts given as positions and normals on known
    /// links: each position is projected on its link's segment (at the current joint
    /// values) to get alpha, and each normal is oriented toward the centroid of the
    /// projected points (into the object). The analysis then uses the kinematic
    /// contact point at that alpha (on the link axis) and the given normal.
    ///
    /// # Errors
    /// As [`Pipeline::set_contacts`]; non-finite positions or normals, zero normals.
    pub fn set_located_contacts(
        &mut self,
        located: &[LocatedContact],
        kind: ContactType,
        friction: f64,
    ) -> Result<(), InputRejection> {
        if located.is_empty() {
            self.grasp = None;
            return Ok(());
        }
        forward_kinematics(&self.hand, &mut self.kin, self.q.as_slice())
            .map_err(|e| reject(RejectReason::NotFinite, format!("joint values: {e}")))?;
        let mut contacts = Vec::with_capacity(located.len());
        let mut points = Vec::with_capacity(located.len());
        for (i, c) in located.iter().enumerate() {
            let finger = self.hand.finger_by_name(&c.finger).ok_or_else(|| {
                reject(
                    RejectReason::UnknownFinger,
                    format!(
                        "contacts[{i}].finger: hand `{}` has no finger `{}`",
                        self.hand.name, c.finger
                    ),
                )
            })?;
            let links = self.hand.fingers[finger].joints.len();
            if c.link >= links {
                return Err(reject(
                    RejectReason::LinkOutOfRange,
                    format!(
                        "contacts[{i}].link: finger `{}` has {links} links, got {}",
                        c.finger, c.link
                    ),
                ));
            }
            if !c.position.iter().chain(&c.normal).all(|v| v.is_finite()) {
                return Err(reject(
                    RejectReason::NotFinite,
                    format!("contacts[{i}]: position or normal is not finite"),
                ));
            }
            let a = self.kin.link_point(&self.hand, finger, c.link, 0.0);
            let b = self.kin.link_point(&self.hand, finger, c.link, 1.0);
            let d = b - a;
            let p = Point3::new(c.position[0], c.position[1], c.position[2]);
            let alpha = if d.norm_squared() > 0.0 {
                ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            points.push(a + d * alpha);
            contacts.push(ContactInput {
                finger: c.finger.clone(),
                link: c.link,
                alpha,
                kind,
                friction,
            });
        }
        let centroid =
            points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / points.len() as f64;
        let normals = located
            .iter()
            .zip(&points)
            .map(|(c, p)| {
                let n = Vector3::new(c.normal[0], c.normal[1], c.normal[2]);
                let n = if n.dot(&(centroid - p.coords)) < 0.0 {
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
        match self.grasp.as_mut() {
            None => {
                out.contacts.clear();
                out.status = OutputStatus::NoContacts;
                out.message.push_str("no contacts");
            }
            Some(g) => {
                out.contacts.clone_from(&g.contacts);
                Self::analyse(
                    g,
                    self.q.as_slice(),
                    &self.settings,
                    &self.wrench,
                    self.force_stage.as_deref_mut(),
                    out,
                );
            }
        }
        out.compute_time_us = t0.elapsed().as_secs_f64() * 1e6;
        &self.output
    }

    fn analyse(
        g: &mut ActiveGrasp,
        q: &[f64],
        settings: &PipelineSettings,
        wrench: &[f64; 6],
        stage: Option<&mut (dyn ForceStage + 'static)>,
        out: &mut GraspOutput,
    ) {
        let status = match update(&g.model, &mut g.ws, q) {
            Ok(s) => s,
            Err(e) => {
                // A contact on the object centre (for example a single contact
                // with the centroid as centre): no normal, no grasp.
                out.status = OutputStatus::Singular;
                out.message.push_str(&e.to_string());
                return;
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
        out.grasp_matrix_cols = data.g.ncols();
        for r in 0..6 {
            for col in 0..data.g.ncols() {
                out.grasp_matrix.push(finite(data.g[(r, col)]));
            }
        }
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
                return;
            }
            GraspStatus::SingularHand => {
                out.status = OutputStatus::Singular;
                out.message
                    .push_str("the hand compliance is not positive definite");
                return;
            }
        }
        out.status = OutputStatus::Ok;
        let k = &g.ws.stiffness.k;
        for r in 0..6 {
            for col in 0..6 {
                out.stiffness[6 * r + col] = finite(k[(r, col)]);
            }
        }
        out.internal_forces_dim = g.ws.subspaces.internal_forces_dim();
        out.rigid_body_motions_dim = g.ws.subspaces.rigid_body_dim();
        if !settings.optimize_forces {
            out.message
                .push_str("contact forces not computed: force optimisation is off");
            return;
        }
        let Some(stage) = stage else {
            out.message
                .push_str("contact forces not computed: no force optimiser in this build");
            return;
        };
        let problem = ForceProblem {
            external_wrench: wrench,
            friction: &g.friction,
            force_min: settings.force_min,
            force_max: settings.force_max,
            objective: settings.objective,
        };
        match stage.solve(&g.model, &g.ws, &problem, &mut g.lambda) {
            ForceOutcome::Infeasible(why) => {
                out.status = OutputStatus::ForceInfeasible;
                out.forces_status = ForcesStatus::Infeasible;
                out.message.push_str(&why);
            }
            ForceOutcome::Optimal { ferrari_canny } => {
                if let Some(i) = g.lambda.iter().position(|v| !v.is_finite()) {
                    out.status = OutputStatus::ForceInfeasible;
                    out.forces_status = ForcesStatus::Infeasible;
                    out.message
                        .push_str(&format!("force optimiser returned a non-finite λ[{i}]"));
                    return;
                }
                out.forces_status = ForcesStatus::Optimal;
                out.ferrari_canny = ferrari_canny.map_or(0.0, finite);
                let mut margin = f64::INFINITY;
                for (i, n) in data.contact_normals.iter().enumerate() {
                    let f = Vector3::new(g.lambda[3 * i], g.lambda[3 * i + 1], g.lambda[3 * i + 2]);
                    out.contact_forces.push([f.x, f.y, f.z]);
                    let fn_ = f.dot(n);
                    let ft = (f - n * fn_).norm();
                    margin = margin.min(g.friction[i] * fn_ - ft);
                }
                out.friction_margin = finite(margin);
                let w = &data.g * &g.lambda;
                out.object_wrench = Some([w[0], w[1], w[2], w[3], w[4], w[5]]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::Stiffness;

    fn paradigmatic_pipeline() -> Pipeline {
        let hand = crate::io::builtin::hand("paradigmatic")
            .unwrap()
            .scaled(0.001, "m");
        let syn = crate::io::builtin::synergies("santello")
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
            friction: 0.0,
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
        assert_eq!(out.grasp_matrix_cols, 9);
        assert_eq!(out.grasp_matrix.len(), 54);
        assert_eq!(out.internal_forces_dim, 3);
        assert_eq!(out.forces_status, ForcesStatus::NotComputed);
        assert!(out.contact_forces.is_empty() && out.object_wrench.is_none());
        assert!(out.contacts.iter().all(|c| c.friction == 0.5));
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
        for k in 0..54 {
            assert!((out.grasp_matrix[k] - reference.grasp_matrix[k]).abs() < 1e-12);
        }
        for (n, r) in out.contact_normals.iter().zip(&reference.contact_normals) {
            for k in 0..3 {
                assert!((n[k] - r[k]).abs() < 1e-12);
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
            lambda: &mut DVector<f64>,
        ) -> ForceOutcome {
            lambda.copy_from_slice(&self.0);
            ForceOutcome::Optimal {
                ferrari_canny: None,
            }
        }
    }

    struct NoSolution;
    impl ForceStage for NoSolution {
        fn solve(
            &mut self,
            _: &GraspModel,
            _: &GraspWorkspace,
            p: &ForceProblem<'_>,
            _: &mut DVector<f64>,
        ) -> ForceOutcome {
            ForceOutcome::Infeasible(format!(
                "no forces within [{}, {}] N balance the load",
                p.force_min, p.force_max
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
        let g = DMatrix::from_row_slice(6, 9, &out.grasp_matrix);
        let w = g * DVector::from_vec(lambda);
        let ow = out.object_wrench.unwrap();
        for k in 0..6 {
            assert!((w[k] - ow[k]).abs() < 1e-12);
        }
    }
}
