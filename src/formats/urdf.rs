//! URDF hands: a [`HandModel`] from a URDF kinematic tree.
//!
//! The palm link is the hand frame. Each finger is the chain of joints from the
//! palm to a tip link, either named ([`UrdfOptions::tips`]) or found: every leaf
//! link below the palm whose path from the palm crosses a movable joint (leaves
//! that only end a side branch of another finger, such as a sensor frame on a
//! middle phalanx, are dropped).
//!
//! # Conversion
//! URDF places a child link at `parent · origin · R(axis, q)`. The model's finger
//! base is the product of the joint origins from the palm to the first movable
//! joint (fixed joints folded in); joint `k` turns about (or, prismatic, slides
//! along) the URDF axis (any unit direction, in the joint frame) and its `rotated_from_next` is the product of the
//! origins up to the next movable joint, or, after the last one, up to the tip link
//! frame and the optional tip point.
//!
//! # Link segments (contacts)
//! Link `k` of a finger is the segment from joint `k`'s origin (alpha = 0) to the
//! origin of the next movable joint (alpha = 1); for the last link, to the tip
//! point (the tip link frame origin unless [`TipSpec::point`] is given).
//!
//! # Supported joints
//! `revolute` (limits from `<limit lower upper>`; an empty or reversed range is an
//! error, an infinite bound (URDF 1.2, omitted) becomes ∓π), `continuous` (limits
//! `[−π, π]`: one full turn, so the planner's closing sweep and the open posture
//! stay finite), `prismatic` (a translation by q metres along the axis; finite
//! limits required), `fixed` (folded into the fixed transforms). `planar`,
//! `floating` and `spherical` joints on a finger chain are refused with
//! [`UrdfError::UnsupportedJoint`]; joints off the chains are ignored, whatever
//! their type.
//!
//! # Mimic joints
//! A chain joint with `<mimic joint=.. multiplier=.. offset=..>` follows its
//! leader, `q = multiplier · q_leader + offset` ([`crate::model::hand::Mimic`];
//! a mimic of a mimic is composed down to an actuated joint). It stays a joint of
//! the model (the kinematics and J have every joint); the actuated joints are the
//! hand's independent coordinates, and [`HandModel::coupling`] is the coupling as
//! a synergy-like matrix, which the scenarios and the node use as the default
//! synergies. A leader off the finger chains is an error.
//!
//! # Units
//! URDF lengths are metres; the model's `length_unit` is `m`.
//!
//! # Geometry
//! Each `<visual>` and `<collision>` of the palm and of the chain links is kept as
//! a [`LinkGeometry`] attached to the hand frame or to a joint frame.

use crate::error::{GraspError, GraspResult, UrdfError};
use crate::model::hand::{
    Finger, GeometryFrame, GeometryRole, GeometryShape, HandModel, Joint, JointKind, LinkGeometry,
    Mimic,
};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::f64::consts::PI;

/// A tip link and, optionally, the finger's name and tip point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TipSpec {
    /// Tip link name.
    pub link: String,
    /// Finger name; absent: the tip link name.
    pub name: Option<String>,
    /// Fingertip in the tip link frame, metres; absent: the tip link origin.
    pub point: Option<[f64; 3]>,
}

impl TipSpec {
    /// A tip at the origin of `link`, the finger named after it.
    pub fn link(link: &str) -> Self {
        TipSpec {
            link: link.to_string(),
            ..Default::default()
        }
    }
}

/// How to read a hand from a URDF robot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UrdfOptions {
    /// Model name; absent: the robot name.
    pub name: Option<String>,
    /// Palm link (the hand frame); absent: the root link of the tree.
    pub palm: Option<String>,
    /// Tip links in finger order; empty: found from the palm (depth first, in the
    /// URDF's joint order).
    pub tips: Vec<TipSpec>,
    /// Link radius for drawing and collision, metres; absent: 8 mm.
    pub link_radius: Option<f64>,
}

/// The finger chains a URDF yields: palm and, per finger, tip link and joints.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfChains {
    /// Palm link.
    pub palm: String,
    /// Per finger: tip link and the names of its URDF joints (fixed included), palm to tip.
    pub fingers: Vec<(String, Vec<String>)>,
}

fn malformed(e: impl std::fmt::Display) -> GraspError {
    UrdfError::Malformed {
        message: e.to_string(),
    }
    .into()
}

fn bad_tree(reason: String) -> GraspError {
    UrdfError::BadTree { reason }.into()
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yaw] = p.rpy.0;
    // URDF: R = Rz(yaw) Ry(pitch) Rx(roll); nalgebra's from_euler_angles is the same.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    )
}

fn is_movable(kind: &urdf_rs::JointType) -> bool {
    !matches!(kind, urdf_rs::JointType::Fixed)
}

fn kind_name(kind: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType::*;
    match kind {
        Revolute => "revolute",
        Continuous => "continuous",
        Prismatic => "prismatic",
        Fixed => "fixed",
        Floating => "floating",
        Planar => "planar",
        Spherical => "spherical",
    }
}

/// The tree of a parsed robot: links by name, the joint above each link, the
/// joints below each link.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    link: HashMap<&'a str, usize>,
    parent_joint: HashMap<&'a str, usize>,
    child_joints: HashMap<&'a str, Vec<usize>>,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> GraspResult<Self> {
        if robot.links.is_empty() {
            return Err(bad_tree(format!("robot `{}` has no link", robot.name)));
        }
        let mut link = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link.insert(l.name.as_str(), i).is_some() {
                return Err(bad_tree(format!("link name `{}` is used twice", l.name)));
            }
        }
        let mut names = std::collections::HashSet::new();
        let mut parent_joint = HashMap::new();
        let mut child_joints: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if !names.insert(j.name.as_str()) {
                return Err(bad_tree(format!("joint name `{}` is used twice", j.name)));
            }
            for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !link.contains_key(l.as_str()) {
                    return Err(bad_tree(format!(
                        "joint `{}`: {role} link `{l}` does not exist",
                        j.name
                    )));
                }
            }
            if let Some(&other) = parent_joint.get(j.child.link.as_str()) {
                let other: &urdf_rs::Joint = &robot.joints[other];
                return Err(bad_tree(format!(
                    "link `{}` is the child of two joints (`{}` and `{}`)",
                    j.child.link, other.name, j.name
                )));
            }
            parent_joint.insert(j.child.link.as_str(), i);
            child_joints
                .entry(j.parent.link.as_str())
                .or_default()
                .push(i);
        }
        let tree = Tree {
            robot,
            link,
            parent_joint,
            child_joints,
        };
        // Every link must reach a root: with one parent per link, a link that does
        // not is on a cycle. Each link is walked once (linear in the links).
        let mut reaches_root = vec![false; robot.links.len()];
        let mut walk_of = vec![usize::MAX; robot.links.len()];
        for (start, l) in robot.links.iter().enumerate() {
            let mut walk = Vec::new();
            let mut cur = start;
            while !reaches_root[cur] {
                if walk_of[cur] == start {
                    return Err(bad_tree(format!(
                        "the joints above link `{}` form a cycle",
                        l.name
                    )));
                }
                walk_of[cur] = start;
                walk.push(cur);
                match tree.parent_joint.get(robot.links[cur].name.as_str()) {
                    Some(&j) => cur = tree.link[robot.joints[j].parent.link.as_str()],
                    None => break,
                }
            }
            for k in walk {
                reaches_root[k] = true;
            }
        }
        Ok(tree)
    }

    fn root(&self) -> GraspResult<&'a str> {
        let roots: Vec<&str> = self
            .robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !self.parent_joint.contains_key(l))
            .collect();
        match roots.as_slice() {
            [r] => Ok(r),
            _ => Err(bad_tree(format!(
                "{} root links ({}): name the palm",
                roots.len(),
                roots.join(", ")
            ))),
        }
    }

    fn check_link(&self, role: &str, link: &str) -> GraspResult<()> {
        if self.link.contains_key(link) {
            Ok(())
        } else {
            Err(UrdfError::UnknownLink {
                role: role.into(),
                link: link.into(),
                robot: self.robot.name.clone(),
            }
            .into())
        }
    }

    /// Joints from `palm` down to `tip`, palm first.
    fn chain(&self, palm: &str, tip: &str) -> GraspResult<Vec<usize>> {
        let not_ancestor = || -> GraspError {
            UrdfError::NotAncestor {
                palm: palm.into(),
                tip: tip.into(),
            }
            .into()
        };
        if palm == tip {
            return Err(not_ancestor());
        }
        let mut path = Vec::new();
        let mut cur = tip;
        loop {
            let Some(&j) = self.parent_joint.get(cur) else {
                return Err(not_ancestor());
            };
            path.push(j);
            cur = self.robot.joints[j].parent.link.as_str();
            if cur == palm {
                break;
            }
        }
        path.reverse();
        Ok(path)
    }

    fn movable(&self, chain: &[usize]) -> Vec<usize> {
        chain
            .iter()
            .copied()
            .filter(|&j| is_movable(&self.robot.joints[j].joint_type))
            .collect()
    }

    /// Leaves below `palm` reached through at least one movable joint, depth first.
    fn find_tips(&self, palm: &str) -> GraspResult<Vec<String>> {
        let mut leaves = Vec::new();
        let mut stack = vec![palm];
        while let Some(l) = stack.pop() {
            match self.child_joints.get(l) {
                None => leaves.push(l),
                Some(children) => {
                    // Reversed so that the first declared joint is visited first.
                    for &j in children.iter().rev() {
                        stack.push(self.robot.joints[j].child.link.as_str());
                    }
                }
            }
        }
        let mut found: Vec<(String, Vec<usize>)> = Vec::new();
        for leaf in leaves {
            if leaf == palm {
                continue;
            }
            let m = self.movable(&self.chain(palm, leaf)?);
            if !m.is_empty() {
                found.push((leaf.to_string(), m));
            }
        }
        // A leaf whose movable joints are a strict prefix of another leaf's ends a
        // side branch of that finger: not a finger of its own.
        let keep: Vec<bool> = found
            .iter()
            .map(|(_, m)| {
                !found
                    .iter()
                    .any(|(_, o)| o.len() > m.len() && o[..m.len()] == m[..])
            })
            .collect();
        let tips: Vec<String> = found
            .into_iter()
            .zip(keep)
            .filter(|(_, k)| *k)
            .map(|((l, _), _)| l)
            .collect();
        if tips.is_empty() {
            return Err(UrdfError::BadChains {
                reason: format!("no link below palm `{palm}` is reached through a movable joint"),
            }
            .into());
        }
        Ok(tips)
    }
}

/// Parses URDF text (urdf-rs).
///
/// # Errors
/// [`UrdfError::Malformed`] with the parser's message.
pub fn parse_robot(text: &str) -> GraspResult<urdf_rs::Robot> {
    // urdf-rs's XML readers recurse per element level.
    check_xml_depth(text, MAX_XML_DEPTH)?;
    urdf_rs::read_from_string(text).map_err(malformed)
}

/// The deepest element nesting a URDF may have. URDF itself needs five levels
/// (`robot/link/visual/geometry/mesh`); extensions such as `<gazebo>` blocks add a few.
pub const MAX_XML_DEPTH: usize = 64;

/// Refuses XML whose elements nest deeper than `max`, scanning the text without
/// recursion (tags, quoted attribute values, comments, CDATA, declarations).
/// Malformed XML that passes is left to the parser's own messages.
fn check_xml_depth(text: &str, max: usize) -> GraspResult<()> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    let skip_to = |from: usize, end: &str| {
        text[from..]
            .find(end)
            .map_or(b.len(), |k| from + k + end.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &text[i..];
        if rest.starts_with("<!--") {
            i = skip_to(i + 4, "-->");
        } else if rest.starts_with("<![CDATA[") {
            i = skip_to(i + 9, "]]>");
        } else if rest.starts_with("<?") {
            i = skip_to(i + 2, "?>");
        } else if rest.starts_with("<!") {
            i = skip_to(i + 2, ">");
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            i = skip_to(i + 2, ">");
        } else {
            // A start tag: find its end outside quoted attribute values.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if j >= b.len() || b[j - 1] != b'/' {
                depth += 1;
                if depth > max {
                    let line = text[..i].bytes().filter(|&c| c == b'\n').count() + 1;
                    return Err(malformed(format!(
                        "elements nest deeper than {max} levels (line {line})"
                    )));
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}

/// The palm and finger chains `options` select in `robot` (names only, no
/// conversion): what [`hand_from_robot`] will build.
///
/// # Errors
/// Unknown palm or tip, a palm that is not an ancestor of a tip, a bad tree,
/// fingers sharing a movable joint.
pub fn finger_chains(robot: &urdf_rs::Robot, options: &UrdfOptions) -> GraspResult<UrdfChains> {
    let tree = Tree::new(robot)?;
    let (palm, _, chains) = resolve(&tree, options)?;
    Ok(UrdfChains {
        palm: palm.to_string(),
        fingers: chains
            .into_iter()
            .map(|(tip, c)| {
                (
                    tip.link,
                    c.iter().map(|&j| robot.joints[j].name.clone()).collect(),
                )
            })
            .collect(),
    })
}

type Resolved<'a> = (&'a str, Vec<TipSpec>, Vec<(TipSpec, Vec<usize>)>);

fn resolve<'a>(tree: &Tree<'a>, options: &UrdfOptions) -> GraspResult<Resolved<'a>> {
    let palm: &str = match &options.palm {
        Some(p) => {
            tree.check_link("palm", p)?;
            tree.robot.links[tree.link[p.as_str()]].name.as_str()
        }
        None => tree.root()?,
    };
    let tips: Vec<TipSpec> = if options.tips.is_empty() {
        tree.find_tips(palm)?
            .into_iter()
            .map(|l| TipSpec::link(&l))
            .collect()
    } else {
        options.tips.clone()
    };
    let mut chains = Vec::with_capacity(tips.len());
    let mut owner: HashMap<usize, &str> = HashMap::new();
    for tip in &tips {
        tree.check_link("tip", &tip.link)?;
        let chain = tree.chain(palm, &tip.link)?;
        let movable = tree.movable(&chain);
        if movable.is_empty() {
            return Err(UrdfError::BadChains {
                reason: format!(
                    "no movable joint between palm `{palm}` and tip `{}`",
                    tip.link
                ),
            }
            .into());
        }
        for &j in &movable {
            if let Some(other) = owner.insert(j, &tip.link) {
                return Err(UrdfError::BadChains {
                    reason: format!(
                        "joint `{}` is on the chains of tips `{other}` and `{}`: fingers must not share joints (choose a palm below it, or name the tips)",
                        tree.robot.joints[j].name, tip.link
                    ),
                }
                .into());
            }
        }
        chains.push((tip.clone(), chain));
    }
    Ok((palm, tips, chains))
}

fn shape(g: &urdf_rs::Geometry) -> GeometryShape {
    match g {
        urdf_rs::Geometry::Box { size } => GeometryShape::Box {
            size: Vector3::from(size.0),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => GeometryShape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => GeometryShape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => GeometryShape::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => GeometryShape::Mesh {
            filename: filename.clone(),
            scale: scale.map_or(Vector3::repeat(1.0), |s| Vector3::from(s.0)),
            hull: None,
        },
    }
}

fn push_geometry(
    out: &mut Vec<LinkGeometry>,
    link: &urdf_rs::Link,
    frame: GeometryFrame,
    frame_from_link: &Isometry3<f64>,
) {
    let visual = link
        .visual
        .iter()
        .map(|v| (GeometryRole::Visual, &v.origin, &v.geometry));
    let collision = link
        .collision
        .iter()
        .map(|c| (GeometryRole::Collision, &c.origin, &c.geometry));
    for (role, origin, geometry) in visual.chain(collision) {
        out.push(LinkGeometry {
            link: link.name.clone(),
            role,
            frame,
            frame_from_geometry: frame_from_link * pose(origin),
            shape: shape(geometry),
        });
    }
}

fn joint_limits(j: &urdf_rs::Joint) -> GraspResult<(f64, f64)> {
    let bad = |reason: String| -> GraspError {
        UrdfError::BadJoint {
            joint: j.name.clone(),
            reason,
        }
        .into()
    };
    match j.joint_type {
        urdf_rs::JointType::Continuous => Ok((-PI, PI)),
        urdf_rs::JointType::Prismatic => {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad(format!(
                    "prismatic joint has the range [{lo}, {hi}] (a prismatic joint needs <limit lower=.. upper=..>, finite, with lower < upper)"
                )));
            }
            Ok((lo, hi))
        }
        _ => {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            if lo.is_nan() || hi.is_nan() {
                return Err(bad("limit is NaN".into()));
            }
            let lo = if lo.is_finite() { lo } else { -PI };
            let hi = if hi.is_finite() { hi } else { PI };
            if lo >= hi {
                return Err(bad(format!(
                    "revolute joint has the empty range [{lo}, {hi}] (a revolute joint needs <limit lower=.. upper=..> with lower < upper)"
                )));
            }
            Ok((lo, hi))
        }
    }
}

/// Builds a hand from a parsed URDF robot.
///
/// # Errors
/// See [`finger_chains`]; unsupported joint types on a chain, a zero axis, an
/// empty limit range, non-finite numbers ([`UrdfError`], inside [`GraspError::Urdf`]).
pub fn hand_from_robot(robot: &urdf_rs::Robot, options: &UrdfOptions) -> GraspResult<HandModel> {
    let tree = Tree::new(robot)?;
    let (palm, _, chains) = resolve(&tree, options)?;
    let name = options.name.clone().unwrap_or_else(|| robot.name.clone());
    let link_radius = options.link_radius.unwrap_or(0.008);
    if !(link_radius.is_finite() && link_radius > 0.0) {
        return Err(GraspError::BadHandModel {
            hand: name,
            reason: format!("link_radius must be positive, got {link_radius}"),
        });
    }
    let mut geometry = Vec::new();
    push_geometry(
        &mut geometry,
        &robot.links[tree.link[palm]],
        GeometryFrame::Hand,
        &Isometry3::identity(),
    );
    let mut fingers = Vec::with_capacity(chains.len());
    let mut joint_index = Vec::new();
    let mut finger_names = std::collections::HashSet::new();
    for (fi, (tip, chain)) in chains.iter().enumerate() {
        let finger_name = tip.name.clone().unwrap_or_else(|| tip.link.clone());
        if !finger_names.insert(finger_name.clone()) {
            return Err(UrdfError::BadChains {
                reason: format!("finger name `{finger_name}` is used twice"),
            }
            .into());
        }
        // Fixed transform accumulated since the palm or the last movable joint's
        // rotated frame.
        let mut acc = Isometry3::identity();
        let mut base = None;
        let mut joints: Vec<Joint> = Vec::new();
        let first_joint = joint_index.len();
        for &ji in chain {
            let j = &robot.joints[ji];
            let origin = pose(&j.origin);
            if origin.translation.vector.iter().any(|v| !v.is_finite())
                || origin.rotation.coords.iter().any(|v| !v.is_finite())
            {
                return Err(UrdfError::BadJoint {
                    joint: j.name.clone(),
                    reason: "origin is not finite".into(),
                }
                .into());
            }
            acc *= origin;
            match j.joint_type {
                urdf_rs::JointType::Fixed => {}
                urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic => {
                    let axis = Vector3::from(j.axis.xyz.0);
                    let axis = (axis.iter().all(|v| v.is_finite()))
                        .then(|| Unit::try_new(axis, 1e-12))
                        .flatten()
                        .ok_or_else(|| UrdfError::BadJoint {
                            joint: j.name.clone(),
                            reason: format!("axis {:?} is not a direction", j.axis.xyz.0),
                        })?;
                    let limits = joint_limits(j)?;
                    match joints.last_mut() {
                        None => base = Some(acc),
                        Some(prev) => close_link(prev, acc),
                    }
                    joints.push(Joint {
                        name: j.name.clone(),
                        kind: match j.joint_type {
                            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                            _ => JointKind::Revolute,
                        },
                        axis,
                        rotated_from_next: Isometry3::identity(),
                        segment_start: Point3::origin(),
                        segment_end: Point3::origin(),
                        limits,
                    });
                    joint_index.push((fi, joints.len() - 1));
                    acc = Isometry3::identity();
                }
                ref other => {
                    return Err(UrdfError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: kind_name(other).into(),
                    }
                    .into())
                }
            }
            let frame = match joints.len() {
                0 => GeometryFrame::Hand,
                n => GeometryFrame::Joint(first_joint + n - 1),
            };
            // acc is now the frame the child link moves with, from the child link.
            push_geometry(
                &mut geometry,
                &robot.links[tree.link[j.child.link.as_str()]],
                frame,
                &acc,
            );
        }
        if let Some(p) = tip.point {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(UrdfError::BadChains {
                    reason: format!("tip point of `{}` is not finite", tip.link),
                }
                .into());
            }
            acc *= Translation3::new(p[0], p[1], p[2]);
        }
        // The chain has a movable joint (checked by resolve).
        let last = joints.last_mut().expect("a chain with a movable joint");
        close_link(last, acc);
        let base = base.expect("a chain with a movable joint");
        fingers.push(Finger {
            name: finger_name,
            hand_from_base: base.to_homogeneous(),
            reflected: false,
            joints,
            first_joint,
            link_radius,
        });
    }
    // Joint names are unique in the URDF, so in the model too.
    let nq = joint_index.len();
    HandModel::check_joint_count(&name, nq)?;
    let mimics = mimics(robot, &fingers)?;
    Ok(HandModel {
        name,
        length_unit: "m".into(),
        fingers,
        nq,
        joint_index,
        active: vec![true; nq],
        geometry,
        frame: Some(robot.links[tree.link[palm]].name.clone()),
        mimics,
    })
}

/// The `<mimic>` couplings of the chain joints, each resolved to an actuated
/// leader (a mimic of a mimic composes: q = m₁(m₂ q + o₂) + o₁).
///
/// # Errors
/// A mimic whose leader is not a joint of a finger chain, a non-finite
/// multiplier or offset, a cycle of mimics.
fn mimics(robot: &urdf_rs::Robot, fingers: &[Finger]) -> GraspResult<Vec<Mimic>> {
    let names: Vec<&str> = fingers
        .iter()
        .flat_map(|f| f.joints.iter().map(|j| j.name.as_str()))
        .collect();
    let index: HashMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    let by_name: HashMap<&str, &urdf_rs::Joint> =
        robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
    // Direct couplings: joint → (leader, multiplier, offset).
    let mut direct: Vec<Option<(usize, f64, f64)>> = vec![None; names.len()];
    for (i, name) in names.iter().enumerate() {
        let Some(m) = by_name.get(name).and_then(|j| j.mimic.as_ref()) else {
            continue;
        };
        let bad = |reason: String| -> GraspError {
            UrdfError::BadJoint {
                joint: name.to_string(),
                reason,
            }
            .into()
        };
        let leader = *index.get(m.joint.as_str()).ok_or_else(|| {
            bad(format!(
                "mimics `{}`, which is not a joint of a finger chain",
                m.joint
            ))
        })?;
        let (mul, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        if !(mul.is_finite() && off.is_finite()) {
            return Err(bad("mimic multiplier and offset must be finite".into()));
        }
        if leader == i {
            return Err(bad("mimics itself".into()));
        }
        direct[i] = Some((leader, mul, off));
    }
    let mut out = Vec::new();
    for i in 0..names.len() {
        let Some(mut link) = direct[i] else { continue };
        let mut steps = 0;
        while let Some((next, mul, off)) = direct[link.0] {
            steps += 1;
            if steps > names.len() {
                return Err(UrdfError::BadJoint {
                    joint: names[i].to_string(),
                    reason: "its mimic couplings form a cycle".into(),
                }
                .into());
            }
            link = (next, link.1 * mul, link.1 * off + link.2);
        }
        out.push(Mimic {
            joint: i,
            leader: link.0,
            multiplier: link.1,
            offset: link.2,
        });
    }
    Ok(out)
}

/// Ends a link: its fixed transform to the next joint (or tip) and its segment.
fn close_link(joint: &mut Joint, rotated_from_next: Isometry3<f64>) {
    joint.rotated_from_next = rotated_from_next;
    joint.segment_start = Point3::origin();
    joint.segment_end = Point3::from(rotated_from_next.translation.vector);
}

/// Parses URDF text and builds the hand ([`parse_robot`] then [`hand_from_robot`]).
///
/// # Errors
/// See those functions.
///
/// # Example
/// ```
/// let urdf = r#"<robot name="one">
///   <link name="palm"/><link name="l1"/><link name="tip"/>
///   <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
///     <axis xyz="0 0 1"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
///   <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/>
///     <origin xyz="0.05 0 0"/></joint>
/// </robot>"#;
/// let hand = graspkit::formats::urdf::hand_from_urdf(urdf, &Default::default()).unwrap();
/// assert_eq!(hand.nq, 1);
/// assert_eq!(hand.fingers[0].name, "tip");
/// assert_eq!(hand.length_unit, "m");
/// ```
pub fn hand_from_urdf(text: &str, options: &UrdfOptions) -> GraspResult<HandModel> {
    hand_from_robot(&parse_robot(text)?, options)
}
