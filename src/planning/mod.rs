//! Grasp planning (SynGrasp's `SGgraspPlanner`, `SGcloseHand`, `SGgenerateCloud`,
//! `SGevaluateOffset`), with parry3d contact queries.
//!
//! Links collide as their URDF collision shapes where the hand has them
//! (boxes, cylinders, spheres, capsules, STL/OBJ meshes as their convex hulls),
//! else as capsules around their kinematic segments (radius from the hand
//! model): see [`solids`]. A pregrasp places the hand on a sphere around the object with its
//! approach axis toward the centre and a random roll; the hand then moves along the
//! approach axis until a link touches the object (a shape cast, not fixed steps),
//! backs off by a clearance, and closes: each finger's active joints move toward
//! their closing limits in increments ([`closing_directions`]: a revolute joint
//! toward its upper limit, a prismatic one toward the other fingers); when a link touches, the step is refined by
//! bisection to the contact tolerance, the joints proximal to that link stop, and
//! the distal joints go on closing (the finger wraps), until every joint of the
//! finger is stopped or at its limit. Mimic joints follow their leaders: closing a
//! finger moves the fingers coupled to it, and a touch of any of them stops it. The
//! contacts found define a grasp (hard-finger contacts unless
//! [`PlannerSettings::contact`] says otherwise) that every analysis accepts; the planner scores it with a chosen metric and ranks
//! the pregrasps in the metric's own direction (SynGrasp 2.2 sorts ascending and
//! keeps the last entry for every metric, which picks the worst grasp for metrics
//! where smaller is better, and lets an empty grasp scoring Inf win).
//!
//! The palm is solid ([`solids::palm_solids`]: a URDF hand's palm collision
//! shapes, else the hull of the finger bases with [`PlannerSettings::palm_thickness`]):
//! the approach stops when it or a link would touch, and a closed hand whose palm
//! penetrates the object by more than the tolerance, or whose fingers cross (link
//! capsules of different fingers overlapping beyond the tolerance, where they did
//! not at the open posture), is dropped with the reason. Links (and the palm) that
//! end within [`PlannerSettings::near_miss`] of the object without touching it are
//! reported with each grasp ([`PlannedGrasp::near_misses`]). The approach, the
//! closing, the contacts, these checks and the near misses all use the same
//! link solids ([`solids::HandSolids`]). A contact on a link with collision
//! shapes is the shapes' closest point to the object; the grasp model places it
//! on the link's kinematic segment at the projection of that point.

pub mod solids;

use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::error::{GraspError, GraspResult, Rule, SettingError};
use crate::forces::{optimize_forces, ForceSettings, ForceStatus};
use crate::model::contact::{Contact, ContactType};
use crate::model::grasp::{GraspModel, ObjectSpec, StiffnessSpec};
use crate::model::hand::{HandModel, JointKind};
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::object::GraspObject;
use crate::model::synergy::Synergies;
use crate::quality::epsilon::{ferrari_canny, EpsilonSettings};
use crate::quality::QualityMetrics;
use nalgebra::{DVector, Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// A grasp quality metric the planner can rank by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Metric {
    /// σ_min(G) (SynGrasp MSVG); larger is better.
    MinSingularValue,
    /// Grasp isotropy index (GII); larger is better.
    Isotropy,
    /// Manipulability ellipsoid volume (MEV); larger is better.
    EllipsoidVolume,
    /// Distance to singular configurations (DTSC); larger is better.
    DistSingular,
    /// Uniformity of transformation (UOT); smaller is better (1 is ideal).
    Uniformity,
    /// Ferrari–Canny ε; larger is better.
    Epsilon,
    /// Friction margin of the optimal internal forces (the `margin` force
    /// optimisation with no external load, fmin ≤ λₙ, ‖λ‖ ≤ fmax): how far the
    /// best squeeze stays inside every friction cone; larger is better. Grasps
    /// with no feasible squeeze have none.
    ForceMargin,
}

impl Metric {
    /// Every metric, in report order.
    pub const ALL: [Metric; 7] = [
        Metric::MinSingularValue,
        Metric::Isotropy,
        Metric::EllipsoidVolume,
        Metric::DistSingular,
        Metric::Uniformity,
        Metric::Epsilon,
        Metric::ForceMargin,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Metric::MinSingularValue => "min_singular_value",
            Metric::Isotropy => "isotropy",
            Metric::EllipsoidVolume => "ellipsoid_volume",
            Metric::DistSingular => "dist_singular",
            Metric::Uniformity => "uniformity",
            Metric::Epsilon => "epsilon",
            Metric::ForceMargin => "force_margin",
        }
    }

    /// Parses a metric name (also SynGrasp's abbreviations MSVG, GII, MEV, DTSC, UOT).
    pub fn parse(s: &str) -> Option<Metric> {
        let s = s.to_ascii_lowercase();
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .or(match s.as_str() {
                "msvg" => Some(Metric::MinSingularValue),
                "gii" => Some(Metric::Isotropy),
                "mev" => Some(Metric::EllipsoidVolume),
                "dtsc" => Some(Metric::DistSingular),
                "uot" => Some(Metric::Uniformity),
                "ferrari_canny" | "eps" => Some(Metric::Epsilon),
                "margin" => Some(Metric::ForceMargin),
                _ => None,
            })
    }

    /// Whether larger values are better.
    pub fn larger_is_better(self) -> bool {
        !matches!(self, Metric::Uniformity)
    }
}

/// Settings of the planner (builder style, as Clarabel's settings).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSettings {
    /// Number of pregrasps.
    pub samples: usize,
    /// RNG seed: the same seed gives the same plan.
    pub seed: u64,
    /// Metric to rank by.
    pub metric: Metric,
    /// Joint increment while closing (rad).
    pub step: f64,
    /// Contact tolerance: a link touches when its distance to the object is at most
    /// this (model length unit); penetration is at most this after closing.
    pub tolerance: f64,
    /// Gap kept between the hand and the object after the approach (length unit).
    pub clearance: f64,
    /// Minimum number of contacts for a grasp to be kept.
    pub min_contacts: usize,
    /// Friction coefficient (for ε and the force margin).
    pub mu: f64,
    /// Minimum normal force of the force margin (force unit of the model).
    pub fmin: f64,
    /// Maximum contact force of the force margin.
    pub fmax: f64,
    /// Active joints to close; `None`: the hand model's active mask.
    pub active: Option<Vec<bool>>,
    /// Thickness of the palm of a hand without palm collision geometry (the hull
    /// of its finger bases, thickened along the approach axis), length unit; 0: no
    /// palm for such a hand.
    pub palm_thickness: f64,
    /// A link or the palm that ends within this distance of the object without
    /// touching it is reported as a near miss (length unit).
    pub near_miss: f64,
    /// The contact model of the grasps evaluated (hard finger by default, as
    /// SynGrasp; a two-finger gripper's pads need soft-finger contacts to resist
    /// a moment about the line through them).
    pub contact: ContactType,
    /// Torsional coefficient e of soft-finger and complete contacts (length
    /// unit): ε's torsional edges ±μe and the force margin's cone.
    pub torsional_coefficient: f64,
    /// Friction-cone edges per contact of ε's linearisation.
    pub epsilon_edges: usize,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            samples: 100,
            seed: 1,
            metric: Metric::Isotropy,
            step: 0.02,
            tolerance: 0.05,
            clearance: 1.0,
            min_contacts: 2,
            mu: 0.5,
            fmin: 1.0,
            fmax: 30.0,
            active: None,
            palm_thickness: 10.0,
            near_miss: 2.0,
            contact: ContactType::HardFinger,
            torsional_coefficient: 2.0,
            epsilon_edges: 8,
        }
    }
}

impl PlannerSettings {
    /// The most pregrasps one plan evaluates. The plan keeps every grasp with its
    /// contacts and the report lists each of them, a few kilobytes per grasp: this
    /// bounds a plan to a few hundred megabytes.
    pub const MAX_SAMPLES: usize = 100_000;

    /// The force settings of the force margin: the margin objective with `mu`,
    /// `fmin`, `fmax` and `torsional_coefficient`, the rest at their defaults.
    pub fn force_settings(&self) -> ForceSettings {
        ForceSettings {
            mu: self.mu,
            fmin: self.fmin,
            fmax: self.fmax,
            torsional_coefficient: self.torsional_coefficient,
            ..Default::default()
        }
    }

    /// The same settings with the lengths (`tolerance`, `clearance`,
    /// `palm_thickness`, `near_miss`, `torsional_coefficient`) multiplied by
    /// `factor`: the defaults are millimetres, `0.001` gives them in metres.
    pub fn with_lengths_scaled(&self, factor: f64) -> Self {
        PlannerSettings {
            tolerance: self.tolerance * factor,
            clearance: self.clearance * factor,
            palm_thickness: self.palm_thickness * factor,
            near_miss: self.near_miss * factor,
            torsional_coefficient: self.torsional_coefficient * factor,
            ..self.clone()
        }
    }

    /// The settings of ε: `mu`, the torsional edges ±μe of soft-finger and
    /// complete contacts from `torsional_coefficient` (the rule of `analyze` and
    /// the node, [`EpsilonSettings::with_friction`]) and `epsilon_edges`; the
    /// torque scale at its default.
    pub fn epsilon_settings(&self) -> EpsilonSettings {
        EpsilonSettings {
            edges: self.epsilon_edges,
            ..EpsilonSettings::with_friction(self.mu, self.torsional_coefficient)
        }
    }

    /// Checks every value against its rule: `samples` in 1..=[`Self::MAX_SAMPLES`],
    /// `step` and `tolerance` finite and > 0, and `mu`, `fmin`, `fmax` by the rules of
    /// [`ForceSettings::validate`].
    ///
    /// # Errors
    /// The first value that breaks its rule, naming the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        Rule::Count {
            min: 1,
            max: Self::MAX_SAMPLES,
        }
        .check("samples", self.samples as f64)?;
        Rule::Positive.check("step", self.step)?;
        Rule::Positive.check("tolerance", self.tolerance)?;
        Rule::NonNegative.check("palm_thickness", self.palm_thickness)?;
        Rule::NonNegative.check("near_miss", self.near_miss)?;
        self.force_settings().validate()?;
        self.epsilon_settings().validate().map_err(|e| {
            e.renamed(|f| match f {
                "edges" => "epsilon_edges".into(),
                "torsional" => "torsional_coefficient".into(),
                other => other.into(),
            })
        })
    }
}

/// A contact found by closing the hand.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectedContact {
    /// Finger index.
    pub finger: usize,
    /// Link index in the finger.
    pub link: usize,
    /// Position along the link's kinematic segment, in [0, 1].
    pub alpha: f64,
    /// Contact point on the link's axis (the point the grasp model uses).
    pub link_point: Point3<f64>,
    /// Contact point on the object surface.
    pub object_point: Point3<f64>,
    /// Outward surface normal of the object there.
    pub object_normal: Vector3<f64>,
    /// Signed gap between link surface and object (≤ tolerance).
    pub gap: f64,
}

/// A hand configuration after closing, with its contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedHand {
    /// World pose of the hand frame.
    pub pose: Isometry3<f64>,
    /// Joint values.
    pub q: DVector<f64>,
    /// Contacts, at most one per link.
    pub contacts: Vec<DetectedContact>,
}

/// One evaluated pregrasp.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedGrasp {
    /// Pregrasp index (order of generation).
    pub index: usize,
    /// The closed hand.
    pub hand: ClosedHand,
    /// The five matrix metrics (None when the grasp was dropped before analysis).
    pub quality: Option<QualityMetrics>,
    /// Ferrari–Canny ε.
    pub epsilon: Option<f64>,
    /// Friction margin of the optimal internal forces (None: no feasible force).
    pub force_margin: Option<f64>,
    /// Why the grasp was dropped, if it was.
    pub dropped: Option<String>,
    /// Links and the palm that end within [`PlannerSettings::near_miss`] of the
    /// object without touching it.
    pub near_misses: Vec<NearMiss>,
}

/// A part of the hand close to the object but not in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NearPart {
    /// The palm.
    Palm,
    /// Link `link` of finger `finger`.
    Link {
        /// Finger index.
        finger: usize,
        /// Link index in the finger.
        link: usize,
    },
}

/// A near miss: the part and its gap to the object (length unit, > tolerance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearMiss {
    /// Which part.
    pub part: NearPart,
    /// Its distance to the object.
    pub gap: f64,
}

impl PlannedGrasp {
    /// The value of `metric`, if evaluated.
    pub fn metric(&self, metric: Metric) -> Option<f64> {
        let q = self.quality.as_ref();
        match metric {
            Metric::MinSingularValue => q.map(|q| q.min_singular_value_g),
            Metric::Isotropy => q.map(|q| q.isotropy_index),
            Metric::EllipsoidVolume => q.map(|q| q.manipulability_ellipsoid_volume),
            Metric::DistSingular => q.map(|q| q.dist_singular_configuration),
            Metric::Uniformity => q.and_then(|q| {
                // Zero marks a singular H_O (undefined ratio), the worst case.
                (q.uniformity_of_transformation > 0.0).then_some(q.uniformity_of_transformation)
            }),
            Metric::Epsilon => self.epsilon,
            Metric::ForceMargin => self.force_margin,
        }
    }
}

/// The planner's result: kept grasps best first, then dropped ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Evaluated grasps, ranked best first by the chosen metric.
    pub ranked: Vec<PlannedGrasp>,
    /// Dropped pregrasps (too few contacts, singular grasp), in generation order.
    pub dropped: Vec<PlannedGrasp>,
    /// Metric ranked by.
    pub metric: Metric,
}

impl Plan {
    /// The best grasp, if any was kept.
    pub fn best(&self) -> Option<&PlannedGrasp> {
        self.ranked.first()
    }
}

use solids::{link_bodies, link_body, HandSolids};

fn segment_alpha(a: &Point3<f64>, b: &Point3<f64>, p: &Point3<f64>) -> f64 {
    let d = b - a;
    ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
}

/// The links of one finger within `tol` of the object, with their contacts (one
/// contact query per link solid, `tol` as prediction distance).
fn finger_touches(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
    finger: usize,
    object: &GraspObject,
    tol: f64,
) -> Vec<(usize, parry3d_f64::query::Contact)> {
    (0..hand.fingers[finger].joints.len())
        .filter_map(|l| {
            link_body(hand, solids, kin, finger, l)?
                .contact(object, tol)
                .map(|c| (l, c))
        })
        .collect()
}

/// The smallest signed gap between the finger's links and the object, if some link
/// is within `tol` of it (`None`: every link is farther than `tol`).
fn finger_gap(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
    finger: usize,
    object: &GraspObject,
    tol: f64,
) -> Option<f64> {
    finger_touches(hand, solids, kin, finger, object, tol)
        .into_iter()
        .map(|(_, c)| c.dist)
        .reduce(f64::min)
}

/// The joints to close: the settings' mask, else the hand's active mask.
///
/// # Errors
/// A mask of the wrong length, or one with no active joint.
fn active_joints<'a>(
    hand: &'a HandModel,
    settings: &'a PlannerSettings,
) -> GraspResult<&'a [bool]> {
    let active = settings.active.as_deref().unwrap_or(&hand.active);
    crate::error::check_len("active joints", active.len(), hand.nq)?;
    if !active.iter().any(|&a| a) {
        return Err(GraspError::InvalidParameter {
            name: "active joints".into(),
            reason: format!("hand `{}` has no active joint to close", hand.name),
        });
    }
    Ok(active)
}

/// The direction in which each joint closes the hand: +1 (toward the upper limit)
/// or −1. A revolute joint closes toward its upper limit (SynGrasp's convention).
/// A prismatic joint closes in the direction that moves its finger's tip toward
/// the centroid of the fingertips, at mid-range of every joint (the jaws of a
/// parallel gripper slide toward each other); +1 when its axis is perpendicular to
/// that direction.
pub fn closing_directions(hand: &HandModel) -> Vec<f64> {
    let limits = hand.joint_limits();
    if !hand.has_prismatic_joints() {
        return vec![1.0; hand.nq];
    }
    let q_mid: Vec<f64> = limits.iter().map(|&(lo, hi)| 0.5 * (lo + hi)).collect();
    let mut kin = HandData::new(hand);
    if forward_kinematics(hand, &mut kin, &q_mid).is_err() {
        return vec![1.0; hand.nq];
    }
    let centroid = kin
        .fingertips
        .iter()
        .map(|p| p.coords)
        .sum::<Vector3<f64>>()
        / kin.fingertips.len() as f64;
    (0..hand.nq)
        .map(|j| {
            let (f, _) = hand.joint_index[j];
            match hand.joint(j).kind {
                JointKind::Revolute => 1.0,
                JointKind::Prismatic => {
                    let toward = centroid - kin.fingertips[f].coords;
                    let d = kin.axis_world[j].dot(&toward);
                    if d < -1e-12 * toward.norm() {
                        -1.0
                    } else {
                        1.0
                    }
                }
            }
        })
        .collect()
}

/// The open configuration of a hand for planning: q = 0 clamped into the limits
/// for a revolute joint, the opening limit (opposite to its
/// [`closing_directions`]) for a prismatic one; mimic joints follow their
/// leaders.
pub fn open_configuration(hand: &HandModel) -> Vec<f64> {
    let dirs = closing_directions(hand);
    let mut q: Vec<f64> = hand
        .joint_limits()
        .iter()
        .enumerate()
        .map(|(j, &(lo, hi))| match hand.joint(j).kind {
            JointKind::Revolute => 0.0f64.clamp(lo, hi),
            JointKind::Prismatic if dirs[j] > 0.0 => lo,
            JointKind::Prismatic => hi,
        })
        .collect();
    hand.apply_mimics(&mut q);
    q
}

/// The limit a joint closes toward and its closing increment: `step` radians for
/// a revolute joint; for a prismatic one, the same fraction of its range as
/// `step` is of π (its range in as many steps as a half turn).
fn closing_limit_and_step(hand: &HandModel, j: usize, dir: f64, step: f64) -> (f64, f64) {
    let joint = hand.joint(j);
    let (lo, hi) = joint.limits;
    let limit = if dir > 0.0 { hi } else { lo };
    match joint.kind {
        JointKind::Revolute => (limit, step),
        JointKind::Prismatic => (limit, step / std::f64::consts::PI * (hi - lo)),
    }
}

/// Closes the hand at `pose` from `q_open` onto `object` (SGcloseHand), its
/// links colliding as [`HandSolids::links_only`].
///
/// # Errors
/// No active joint to close, or `q_open` of the wrong size.
pub fn close_hand(
    hand: &HandModel,
    object: &GraspObject,
    pose: Isometry3<f64>,
    q_open: &[f64],
    settings: &PlannerSettings,
) -> GraspResult<ClosedHand> {
    close_hand_with(
        hand,
        &HandSolids::links_only(hand),
        object,
        pose,
        q_open,
        settings,
    )
}

/// [`close_hand`] with the hand's solids built once by the caller.
///
/// # Errors
/// No active joint to close, or `q_open` of the wrong size.
pub fn close_hand_with(
    hand: &HandModel,
    solids: &HandSolids,
    object: &GraspObject,
    pose: Isometry3<f64>,
    q_open: &[f64],
    settings: &PlannerSettings,
) -> GraspResult<ClosedHand> {
    let active = active_joints(hand, settings)?;
    let dirs = closing_directions(hand);
    let mut kin = HandData::new(hand);
    kin.world_from_hand = pose;
    let mut q = q_open.to_vec();
    forward_kinematics(hand, &mut kin, &q)?;
    let tol = settings.tolerance;
    for (fi, finger) in hand.fingers.iter().enumerate() {
        let joints: Vec<usize> = (0..finger.joints.len())
            .map(|k| finger.first_joint + k)
            .collect();
        // Joints still closing: the active actuated ones (a mimic joint follows
        // its leader).
        let mut moving: Vec<bool> = joints
            .iter()
            .map(|&j| active[j] && hand.mimic_of(j).is_none())
            .collect();
        // The fingers these joints move: this one and those of their mimics.
        let mut group = vec![fi];
        for m in &hand.mimics {
            let f = hand.joint_index[m.joint].0;
            if joints.contains(&m.leader) && !group.contains(&f) {
                group.push(f);
            }
        }
        let gap = |kin: &HandData| {
            group
                .iter()
                .filter_map(|&f| finger_gap(hand, solids, kin, f, object, tol))
                .reduce(f64::min)
        };
        // A finger already touching at the open pose does not close.
        if gap(&kin).is_some() {
            continue;
        }
        let max_iter = 4 * (std::f64::consts::PI / settings.step).ceil() as usize + 8;
        for _ in 0..max_iter {
            if !moving.iter().any(|&m| m) {
                break;
            }
            let before = q.clone();
            let mut changed = false;
            for (k, &j) in joints.iter().enumerate() {
                if moving[k] {
                    let (limit, step) = closing_limit_and_step(hand, j, dirs[j], settings.step);
                    let next = if dirs[j] > 0.0 {
                        (q[j] + step).min(limit)
                    } else {
                        (q[j] - step).max(limit)
                    };
                    if next != q[j] {
                        q[j] = next;
                        changed = true;
                    } else {
                        moving[k] = false;
                    }
                }
            }
            if !changed {
                break;
            }
            hand.apply_mimics(&mut q);
            forward_kinematics(hand, &mut kin, &q)?;
            if gap(&kin).is_none() {
                continue;
            }
            // Touch or penetration: bisect the step to |gap| ≤ tol, from the last
            // free configuration (gap > tol) toward the penetrating one.
            let after = q.clone();
            let (mut lo, mut hi) = (0.0, 1.0);
            let mut converged = false;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                for &j in &joints {
                    q[j] = before[j] + mid * (after[j] - before[j]);
                }
                hand.apply_mimics(&mut q);
                forward_kinematics(hand, &mut kin, &q)?;
                match gap(&kin) {
                    None => lo = mid,
                    Some(g) if g < -tol => hi = mid,
                    Some(_) => {
                        converged = true;
                        break;
                    }
                }
            }
            if !converged {
                // The gap jumped past the tolerance band (a link sweeping through a
                // thin feature): keep the last free configuration and stop.
                for &j in &joints {
                    q[j] = before[j] + lo * (after[j] - before[j]);
                }
                hand.apply_mimics(&mut q);
                forward_kinematics(hand, &mut kin, &q)?;
                break;
            }
            // Stop the touching links' joints and all proximal ones (a touch on a
            // mimic finger only stops the closing: no link of this finger touches).
            let deepest_touch = finger_touches(hand, solids, &kin, fi, object, tol)
                .into_iter()
                .filter(|(_, c)| c.dist <= tol)
                .map(|(l, _)| l)
                .max();
            match deepest_touch {
                Some(l) => moving.iter_mut().take(l + 1).for_each(|m| *m = false),
                None => break,
            }
        }
        if group.len() > 1 {
            centre_on_object(
                hand, solids, object, &mut kin, &mut q, &joints, &group, &dirs, settings,
            )?;
        }
    }
    let pose = kin.world_from_hand;
    forward_kinematics(hand, &mut kin, &q)?;
    let contacts = detect_contacts_with(hand, solids, &kin, object, tol);
    Ok(ClosedHand {
        pose,
        q: DVector::from_vec(q),
        contacts,
    })
}

/// The contacts of a hand posed by `kin` with `object`: each link whose solid
/// ([`HandSolids::links_only`]: its collision shapes, else its capsule) is within
/// `tol` of the object (signed gap ≤ `tol`, penetration included), at the
/// solid's closest point; at most one per link. The detection that closes
/// [`close_hand`].
pub fn detect_contacts(
    hand: &HandModel,
    kin: &HandData,
    object: &GraspObject,
    tol: f64,
) -> Vec<DetectedContact> {
    detect_contacts_with(hand, &HandSolids::links_only(hand), kin, object, tol)
}

/// [`detect_contacts`] with the hand's solids built by the caller.
pub fn detect_contacts_with(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
    object: &GraspObject,
    tol: f64,
) -> Vec<DetectedContact> {
    let mut contacts = Vec::new();
    for (f, l, body) in link_bodies(hand, solids, kin) {
        if let Some(c) = body.contact(object, tol) {
            if c.dist <= tol {
                let (a, b) = kin.link_segments[hand.fingers[f].first_joint + l];
                let alpha = if (b - a).norm() > 1e-9 {
                    segment_alpha(&a, &b, &c.point1)
                } else {
                    0.0
                };
                contacts.push(DetectedContact {
                    finger: f,
                    link: l,
                    alpha,
                    link_point: a + (b - a) * alpha,
                    object_point: c.point2,
                    object_normal: c.normal2.into_inner(),
                    gap: c.dist,
                });
            }
        }
    }
    contacts
}

/// A coupled gripper centres itself on the object: when closing a finger has
/// stopped with some of the fingers it moves (its mimics) touching and others
/// not, the actuated joints of the finger go on closing while the hand follows
/// the touching finger (translated so that its contact point stays where it
/// touched), until a free finger touches too (refined by bisection to the
/// tolerance), a joint reaches its limit, or a touching finger would penetrate.
/// This is what a parallel-jaw or linkage gripper on a compliant wrist does.
#[allow(clippy::too_many_arguments)]
fn centre_on_object(
    hand: &HandModel,
    solids: &HandSolids,
    object: &GraspObject,
    kin: &mut HandData,
    q: &mut [f64],
    joints: &[usize],
    group: &[usize],
    dirs: &[f64],
    settings: &PlannerSettings,
) -> GraspResult<()> {
    let tol = settings.tolerance;
    forward_kinematics(hand, kin, q)?;
    let touching: Vec<usize> = group
        .iter()
        .copied()
        .filter(|&f| finger_gap(hand, solids, kin, f, object, tol).is_some_and(|g| g <= tol))
        .collect();
    let free: Vec<usize> = group
        .iter()
        .copied()
        .filter(|f| !touching.contains(f))
        .collect();
    let Some(&anchor_finger) = touching.first() else {
        return Ok(());
    };
    if free.is_empty() {
        return Ok(());
    }
    let Some((link, c)) = finger_touches(hand, solids, kin, anchor_finger, object, tol)
        .into_iter()
        .filter(|(_, c)| c.dist <= tol)
        .min_by(|a, b| a.1.dist.total_cmp(&b.1.dist))
    else {
        return Ok(());
    };
    let j_link = hand.fingers[anchor_finger].first_joint + link;
    let (a, b) = kin.link_segments[j_link];
    let alpha = segment_alpha(&a, &b, &c.point1);
    let anchor_at = |kin: &HandData| kin.link_point(hand, anchor_finger, link, alpha);
    let anchor = anchor_at(kin);
    let actuated: Vec<usize> = joints
        .iter()
        .copied()
        .filter(|&j| hand.mimic_of(j).is_none())
        .collect();
    // The configuration after closing by `t` steps: q, then the hand moved to
    // keep the anchor in place.
    let q_start = q.to_vec();
    let pose_start = kin.world_from_hand;
    let at = |t: f64, kin: &mut HandData, q: &mut [f64]| -> GraspResult<bool> {
        let mut clipped = false;
        for &j in &actuated {
            let (limit, step) = closing_limit_and_step(hand, j, dirs[j], settings.step);
            let v = q_start[j] + dirs[j] * step * t;
            q[j] = if dirs[j] > 0.0 {
                v.min(limit)
            } else {
                v.max(limit)
            };
            clipped |= q[j] == limit;
        }
        hand.apply_mimics(q);
        kin.world_from_hand = pose_start;
        forward_kinematics(hand, kin, q)?;
        let shift = anchor - anchor_at(kin);
        kin.world_from_hand = Isometry3::from_parts(
            Translation3::from(pose_start.translation.vector + shift),
            pose_start.rotation,
        );
        forward_kinematics(hand, kin, q)?;
        Ok(clipped)
    };
    let max_iter = 4 * (std::f64::consts::PI / settings.step).ceil() as usize + 8;
    let mut last_free = 0.0;
    for k in 1..=max_iter {
        let t = k as f64;
        let clipped = at(t, kin, q)?;
        let penetrates = touching
            .iter()
            .any(|&f| finger_gap(hand, solids, kin, f, object, tol).is_some_and(|g| g < -tol));
        let touched = free
            .iter()
            .any(|&f| finger_gap(hand, solids, kin, f, object, tol).is_some());
        if penetrates {
            at(last_free, kin, q)?;
            return Ok(());
        }
        if touched {
            // Bisect between the last free step and this one.
            let (mut lo, mut hi) = (last_free, t);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                at(mid, kin, q)?;
                let gap = free
                    .iter()
                    .filter_map(|&f| finger_gap(hand, solids, kin, f, object, tol))
                    .reduce(f64::min);
                match gap {
                    None => lo = mid,
                    Some(g) if g < -tol => hi = mid,
                    Some(_) => return Ok(()),
                }
            }
            at(lo, kin, q)?;
            return Ok(());
        }
        last_free = t;
        if clipped {
            return Ok(());
        }
    }
    Ok(())
}

/// The hand's approach geometry in its own frame: the grasp centre (centroid of the
/// fingertips half-way through their closing range) and the approach axis (from
/// the palm centre, the centroid of the finger bases, toward the grasp centre).
pub fn approach_geometry(
    hand: &HandModel,
    q_open: &[f64],
) -> GraspResult<(Point3<f64>, Unit<Vector3<f64>>)> {
    let mut kin = HandData::new(hand);
    let dirs = closing_directions(hand);
    let q_mid: Vec<f64> = hand
        .joint_limits()
        .iter()
        .zip(q_open)
        .zip(&dirs)
        .map(|((&(lo, hi), &q0), &d)| 0.5 * (q0 + if d > 0.0 { hi } else { lo }))
        .collect();
    forward_kinematics(hand, &mut kin, &q_mid)?;
    let n = hand.fingers.len() as f64;
    let grasp_center = Point3::from(
        kin.fingertips
            .iter()
            .map(|p| p.coords)
            .sum::<Vector3<f64>>()
            / n,
    );
    let palm = hand
        .fingers
        .iter()
        .map(|f| f.hand_from_base.fixed_view::<3, 1>(0, 3).into_owned())
        .sum::<Vector3<f64>>()
        / n;
    let axis = Unit::try_new(grasp_center.coords - palm, 1e-9).unwrap_or(Vector3::z_axis());
    Ok((grasp_center, axis))
}

/// Pregrasp hand poses (SGgenerateCloud): directions uniform on the sphere, the
/// approach axis toward the object centre, a uniform roll, the grasp centre at
/// `offset` from the object centre (SGevaluateOffset: the object's bounding radius
/// plus the hand's reach from its grasp centre, so the open hand starts clear).
pub fn pregrasp_poses(
    hand: &HandModel,
    object: &GraspObject,
    q_open: &[f64],
    samples: usize,
    seed: u64,
) -> GraspResult<(Vec<Isometry3<f64>>, f64)> {
    let (gc, axis) = approach_geometry(hand, q_open)?;
    let mut kin = HandData::new(hand);
    forward_kinematics(hand, &mut kin, q_open)?;
    let reach = kin
        .link_segments
        .iter()
        .flat_map(|(a, b)| [(a - gc).norm(), (b - gc).norm()])
        .fold(0.0, f64::max)
        + hand
            .fingers
            .iter()
            .map(|f| f.link_radius)
            .fold(0.0, f64::max);
    let offset = object.bounding_radius() + reach;
    let mut rng = StdRng::seed_from_u64(seed);
    let mut poses = Vec::with_capacity(samples);
    for _ in 0..samples {
        // Uniform direction: z uniform in [−1, 1], azimuth uniform.
        let z: f64 = rng.random_range(-1.0..=1.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        let d = Vector3::new(r * phi.cos(), r * phi.sin(), z);
        let roll: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        // Rotate the approach axis onto −d (toward the centre), then roll about it.
        let align = UnitQuaternion::rotation_between(&axis, &(-d)).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&orthogonal(&axis), std::f64::consts::PI)
        });
        let rot = UnitQuaternion::from_axis_angle(&Unit::new_normalize(-d), roll) * align;
        let target = object.center() + d * offset;
        let t = target.coords - rot * gc.coords;
        poses.push(Isometry3::from_parts(Translation3::from(t), rot));
    }
    Ok((poses, offset))
}

fn orthogonal(v: &Vector3<f64>) -> Unit<Vector3<f64>> {
    Unit::new_normalize(crate::math::frames::tangent_basis(v).0)
}

/// Moves the open hand from `pose` along its approach axis (`axis`, hand frame:
/// see [`approach_geometry`]) until a link or the palm touches the object (a
/// shape cast per link and palm solid), then backs off by the clearance; at most
/// `travel`.
#[allow(clippy::too_many_arguments)]
pub fn approach(
    hand: &HandModel,
    solids: &HandSolids,
    object: &GraspObject,
    pose: Isometry3<f64>,
    q_open: &[f64],
    axis: &Unit<Vector3<f64>>,
    travel: f64,
    clearance: f64,
) -> GraspResult<Isometry3<f64>> {
    let dir = pose.rotation * axis.into_inner();
    let mut kin = HandData::new(hand);
    kin.world_from_hand = pose;
    forward_kinematics(hand, &mut kin, q_open)?;
    let mut toi = travel;
    for (_, _, body) in link_bodies(hand, solids, &kin) {
        if let Some(t) = body.time_of_impact(&dir, object, travel) {
            toi = toi.min(t);
        }
    }
    if let Some(t) = solids::palm_time_of_impact(&solids.palm, &pose, &dir, object, travel) {
        toi = toi.min(t);
    }
    let s = (toi - clearance).max(0.0);
    Ok(Isometry3::from_parts(
        Translation3::from(pose.translation.vector + dir * s),
        pose.rotation,
    ))
}

/// The solid checks of a closed hand: why it is dropped (the palm penetrates
/// the object, or two fingers cross beyond the tolerance where they did not at
/// the open posture, `built_in`), and its near misses.
///
/// # Errors
/// A configuration of the wrong size.
fn solid_checks(
    hand: &HandModel,
    solids: &HandSolids,
    built_in: &[(solids::LinkId, solids::LinkId)],
    object: &GraspObject,
    closed: &ClosedHand,
    settings: &PlannerSettings,
) -> GraspResult<(Option<String>, Vec<NearMiss>)> {
    let tol = settings.tolerance;
    let mut kin = HandData::new(hand);
    kin.world_from_hand = closed.pose;
    forward_kinematics(hand, &mut kin, closed.q.as_slice())?;
    let mut near = Vec::new();
    let mut reason = None;
    if let Some(g) = solids::palm_gap(&solids.palm, &closed.pose, object) {
        if g < -tol {
            reason = Some(format!("the palm penetrates the object by {:.3e}", -g));
        } else if g > tol && g <= settings.near_miss {
            near.push(NearMiss {
                part: NearPart::Palm,
                gap: g,
            });
        }
    }
    if reason.is_none() {
        let crossing = solids::finger_crossings(hand, solids, &kin, tol)
            .into_iter()
            .find(|(a, b, _)| !built_in.contains(&(*a, *b)));
        if let Some(((fa, la), (fb, lb), depth)) = crossing {
            reason = Some(format!(
                "finger {fa} link {la} and finger {fb} link {lb} cross by {depth:.3e}"
            ));
        }
    }
    for (f, l, body) in link_bodies(hand, solids, &kin) {
        if closed.contacts.iter().any(|c| c.finger == f && c.link == l) {
            continue;
        }
        if let Some(c) = body.contact(object, settings.near_miss) {
            if c.dist > tol && c.dist <= settings.near_miss {
                near.push(NearMiss {
                    part: NearPart::Link { finger: f, link: l },
                    gap: c.dist,
                });
            }
        }
    }
    Ok((reason, near))
}

/// Builds the grasp of a closed hand ([`PlannerSettings::contact`] contacts) and
/// evaluates it. Returns the five
/// matrix metrics, ε and the force margin, or why the grasp is dropped.
pub fn evaluate(
    hand: &HandModel,
    object: &GraspObject,
    closed: &ClosedHand,
    settings: &PlannerSettings,
) -> Result<(QualityMetrics, f64, Option<f64>), String> {
    if closed.contacts.len() < settings.min_contacts {
        return Err(format!(
            "{} contact(s), fewer than {}",
            closed.contacts.len(),
            settings.min_contacts
        ));
    }
    let mut h = hand.clone();
    h.active = vec![true; h.nq];
    let contacts: Vec<Contact> = closed
        .contacts
        .iter()
        .map(|c| Contact::on_link(c.finger, c.link, c.alpha, settings.contact))
        .collect();
    let object_spec = ObjectSpec {
        center: Some(object.center()),
        normals: Some(closed.contacts.iter().map(|c| -c.object_normal).collect()),
    };
    let model = GraspModel::new(
        h,
        Synergies::identity(closed.q.clone()),
        contacts,
        object_spec,
        &StiffnessSpec::default(),
    )
    .map_err(|e| e.to_string())?;
    let mut ws = GraspWorkspace::new(&model);
    ws.grasp.kin.world_from_hand = closed.pose;
    match update(&model, &mut ws, closed.q.as_slice()).map_err(|e| e.to_string())? {
        GraspStatus::Ok => {}
        other => return Err(format!("{other:?}")),
    }
    let eps = ferrari_canny(&model, &ws.grasp, &settings.epsilon_settings())
        .map_err(|e| e.to_string())?;
    let margin = match optimize_forces(&model, &ws, &[0.0; 6], settings.force_settings()) {
        Ok(sol) if sol.status == ForceStatus::Optimal => Some(sol.friction_margin),
        // No feasible squeeze, or no force problem to pose: no margin; the
        // grasp keeps its other metrics.
        _ => None,
    };
    Ok((ws.metrics(), eps.epsilon, margin))
}

/// Runs the planner (SGgraspPlanner): pregrasps, approach, closing, evaluation and
/// ranking; parallel over pregrasps. `progress` is called once per evaluated
/// pregrasp (from worker threads).
///
/// # Errors
/// Invalid settings or hand (no active joints, `q_open` of the wrong size).
pub fn plan(
    hand: &HandModel,
    object: &GraspObject,
    q_open: &[f64],
    settings: &PlannerSettings,
    progress: &(dyn Fn() + Sync),
) -> GraspResult<Plan> {
    crate::error::check_len("q_open", q_open.len(), hand.nq)?;
    crate::error::check_finite("q_open", q_open)?;
    settings.validate()?;
    active_joints(hand, settings)?;
    let (_, axis) = approach_geometry(hand, q_open)?;
    let solids = HandSolids::new(hand, &axis, settings.palm_thickness);
    // Overlaps of different fingers' links at the open posture are the hand's
    // build (adjacent knuckles), not crossings.
    let mut open_kin = HandData::new(hand);
    forward_kinematics(hand, &mut open_kin, q_open)?;
    let built_in: Vec<_> = solids::finger_crossings(hand, &solids, &open_kin, settings.tolerance)
        .into_iter()
        .map(|(a, b, _)| (a, b))
        .collect();
    let (poses, offset) = pregrasp_poses(hand, object, q_open, settings.samples, settings.seed)?;
    let results: Vec<GraspResult<PlannedGrasp>> = poses
        .par_iter()
        .enumerate()
        .map(|(index, pose)| {
            let start = approach(
                hand,
                &solids,
                object,
                *pose,
                q_open,
                &axis,
                offset + object.bounding_radius(),
                settings.clearance,
            )?;
            let closed = close_hand_with(hand, &solids, object, start, q_open, settings)?;
            let (collision, near_misses) =
                solid_checks(hand, &solids, &built_in, object, &closed, settings)?;
            let (quality, epsilon, force_margin, dropped) = match collision {
                Some(reason) => (None, None, None, Some(reason)),
                None => match evaluate(hand, object, &closed, settings) {
                    Ok((m, e, f)) => (Some(m), Some(e), f, None),
                    Err(reason) => (None, None, None, Some(reason)),
                },
            };
            progress();
            Ok(PlannedGrasp {
                index,
                hand: closed,
                quality,
                epsilon,
                force_margin,
                dropped,
                near_misses,
            })
        })
        .collect();
    let mut ranked = Vec::new();
    let mut dropped = Vec::new();
    for r in results {
        let g = r?;
        if g.dropped.is_some() || g.metric(settings.metric).is_none() {
            dropped.push(g);
        } else {
            ranked.push(g);
        }
    }
    rank(&mut ranked, settings.metric);
    Ok(Plan {
        ranked,
        dropped,
        metric: settings.metric,
    })
}

/// Sorts best first in the metric's direction; ties keep generation order.
pub fn rank(grasps: &mut [PlannedGrasp], metric: Metric) {
    grasps.sort_by(|a, b| {
        let (x, y) = (
            a.metric(metric).unwrap_or(f64::NAN),
            b.metric(metric).unwrap_or(f64::NAN),
        );
        let ord = if metric.larger_is_better() {
            y.total_cmp(&x)
        } else {
            x.total_cmp(&y)
        };
        ord.then(a.index.cmp(&b.index))
    });
}
