//! Hand models: fingers as chains of fixed transforms and revolute or prismatic
//! joints.
//!
//! A [`HandModel`] is immutable. Each finger starts at a base transform (finger
//! base in the hand frame) followed by links; link `k` turns about its joint axis
//! by `q_k` (revolute) or slides along it by `q_k` (prismatic), then a fixed
//! transform leads to the next joint. Denavit–Hartenberg rows (SynGrasp's
//! `[alpha, a, theta, d]`, `T = Rz(theta) Tz(d) Tx(a) Rx(alpha)`) convert to this
//! form exactly: a revolute row varies theta (`Rz(theta + q) = Rz(q) Rz(theta)`), a
//! prismatic row varies d (`Rz(theta) Tz(d + q) = Tz(q) Rz(theta) Tz(d)`); so do
//! URDF chains.
//!
//! A finger base whose rotation part is a reflection (`det R = -1`, as two
//! fingers of SynGrasp's three-fingered hand) is not a rigid transform. With the
//! reflection `M = diag(1, 1, -1)`, `B T1 … Tn = (B M)(M T1 M)…(M Tn M) M`, and
//! `M Rz(θ) Tz(d) Tx(a) Rx(α) M = Rz(θ) Tz(-d) Tx(a) Rx(-α)` (a reflection through
//! the xy-plane commutes with rotations about z): the chain becomes the proper
//! base `B M` with mirrored DH parameters. Points of the chain (`M` maps the
//! origin to itself) are unchanged; in world coordinates each joint axis is
//! `B M z = −B z`, the opposite of the axis SynGrasp uses, so the Jacobian here is
//! the true derivative where SynGrasp's has the wrong sign.
//!
//! URDF hands ([`crate::formats::urdf`]) build the same model from a URDF kinematic tree
//! and also carry the links' visual and collision geometry ([`LinkGeometry`]).

use crate::error::{GraspError, GraspResult};
use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Plain-data description of a hand, as stored in hand files (`config/hands/*.yaml`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// Model name.
    pub name: String,
    /// Unit of every length of the model (`mm` or `m`).
    pub length_unit: String,
    /// Where the model comes from (free text).
    #[serde(default)]
    pub source: Option<String>,
    /// Default link radius for drawing and collision, in `length_unit`.
    #[serde(default)]
    pub link_radius: Option<f64>,
    /// The fingers, in joint order.
    pub fingers: Vec<FingerSpec>,
}

/// Plain-data description of one finger.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerSpec {
    /// Finger name (for example `thumb`).
    pub name: String,
    /// 4×4 homogeneous transform from the hand frame to the finger base, rows.
    pub base: [[f64; 4]; 4],
    /// Denavit–Hartenberg rows `[alpha, a, theta, d]` (radians, `length_unit`).
    pub dh: Vec<[f64; 4]>,
    /// Joint names, one per DH row.
    pub joints: Vec<String>,
    /// Joint limits `[lower, upper]`, one per DH row: radians for a revolute
    /// joint, `length_unit` for a prismatic one.
    pub limits: Vec<[f64; 2]>,
    /// Joint type of each DH row (`revolute`: theta varies; `prismatic`: d
    /// varies); absent: every joint revolute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_types: Option<Vec<JointKind>>,
    /// Link radius of this finger (overrides the hand default).
    #[serde(default)]
    pub link_radius: Option<f64>,
}

/// How a joint moves its link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// A rotation by q (radians) about the joint axis.
    #[default]
    Revolute,
    /// A translation by q (the model's length unit) along the joint axis.
    Prismatic,
}

/// A joint (revolute or prismatic) and the link it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Unique joint name (used to match ROS joint states).
    pub name: String,
    /// How the joint moves.
    pub kind: JointKind,
    /// Rotation axis or sliding direction, in the frame before the joint.
    pub axis: Unit<Vector3<f64>>,
    /// Fixed transform from the moved ("rotated") joint frame to the next joint
    /// frame.
    pub rotated_from_next: Isometry3<f64>,
    /// Start of the link segment (alpha = 0), in the rotated joint frame.
    pub segment_start: Point3<f64>,
    /// End of the link segment (alpha = 1), in the rotated joint frame.
    pub segment_end: Point3<f64>,
    /// Joint limits `(lower, upper)`: radians, or the length unit for a prismatic
    /// joint.
    pub limits: (f64, f64),
}

/// One finger: a base transform and a chain of joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Finger {
    /// Finger name.
    pub name: String,
    /// Hand frame from finger base. Kept as a general affine matrix so that a
    /// base given with rounded entries (DLR II) is used exactly as given.
    pub hand_from_base: Matrix4<f64>,
    /// Whether the given base was a reflection that was converted (see module docs).
    pub reflected: bool,
    /// The joints, base to tip.
    pub joints: Vec<Joint>,
    /// Index of the first joint of this finger in the hand's joint vector.
    pub first_joint: usize,
    /// Link radius for drawing and collision.
    pub link_radius: f64,
}

/// An immutable hand model.
#[derive(Debug, Clone, PartialEq)]
pub struct HandModel {
    /// Model name.
    pub name: String,
    /// Unit of every length (`mm` or `m`).
    pub length_unit: String,
    /// Fingers in joint order.
    pub fingers: Vec<Finger>,
    /// Number of joints.
    pub nq: usize,
    /// For each joint: (finger index, joint index inside the finger).
    pub joint_index: Vec<(usize, usize)>,
    /// Joint mask: `false` for joints blocked with [`HandModel::block_joints`].
    pub active: Vec<bool>,
    /// Visual and collision geometry of the links (URDF hands; empty for DH hands,
    /// which are drawn and collided as capsules of `link_radius`).
    pub geometry: Vec<LinkGeometry>,
    /// Name of the hand (palm) frame in the model's source: the palm link of a URDF
    /// hand; `None` for DH and SynGrasp hands, which name no frame.
    pub frame: Option<String>,
    /// Joints that follow another joint (URDF `<mimic>`), at most one entry per
    /// joint, each following an actuated joint; empty: every joint is actuated.
    /// See [`HandModel::coupling`].
    pub mimics: Vec<Mimic>,
}

/// A joint that follows another (URDF `<mimic>`):
/// `q[joint] = multiplier · q[leader] + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Hand index of the following joint.
    pub joint: usize,
    /// Hand index of the actuated joint it follows.
    pub leader: usize,
    /// Multiplier (URDF default 1).
    pub multiplier: f64,
    /// Offset, radians or the length unit (URDF default 0).
    pub offset: f64,
}

/// The frame a piece of link geometry moves with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometryFrame {
    /// The hand (palm) frame.
    Hand,
    /// The frame of joint `j` (hand joint index) after its rotation, the frame
    /// [`crate::model::kinematics::HandData::world_from_rotated`] holds.
    Joint(usize),
}

/// Whether geometry is for drawing or for collision (URDF `<visual>` / `<collision>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometryRole {
    /// A `<visual>` element.
    Visual,
    /// A `<collision>` element.
    Collision,
}

/// A primitive shape or a mesh reference, in the model's length unit.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryShape {
    /// Box of full side lengths `size`, centred on its frame.
    Box {
        /// Side lengths along x, y, z.
        size: Vector3<f64>,
    },
    /// Cylinder along z, centred on its frame.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length along z.
        length: f64,
    },
    /// Capsule along z (cylinder part of `length`), centred on its frame.
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylinder part.
        length: f64,
    },
    /// Sphere centred on its frame.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A mesh file, as referenced by the URDF (`package://…` URIs are kept as
    /// given; the file loader makes relative paths absolute).
    Mesh {
        /// File name or URI.
        filename: String,
        /// Scale per axis from mesh units to the model's length unit.
        scale: Vector3<f64>,
        /// The vertices of the mesh's convex hull, `scale` applied, in the
        /// model's length unit, when the file was loaded (collision meshes of a
        /// URDF hand file, see [`crate::formats::urdf_file`]); `None`: not loaded
        /// (the planner then collides the link as a capsule).
        hull: Option<std::sync::Arc<Vec<Point3<f64>>>>,
    },
}

/// A piece of geometry fixed to a hand link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkGeometry {
    /// Name of the link it belongs to (the URDF link name).
    pub link: String,
    /// Visual or collision.
    pub role: GeometryRole,
    /// The frame it moves with.
    pub frame: GeometryFrame,
    /// Pose of the geometry in that frame.
    pub frame_from_geometry: Isometry3<f64>,
    /// The shape.
    pub shape: GeometryShape,
}

/// Tolerance on `‖RᵀR − I‖` for a finger base to count as a rotation or reflection.
const BASE_ORTHONORMALITY_TOL: f64 = 1e-3;

fn dh_isometry(theta: f64, d: f64, a: f64, alpha: f64) -> Isometry3<f64> {
    // T = Rz(theta) Tz(d) Tx(a) Rx(alpha)
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    let t = rz * Vector3::new(a, 0.0, d);
    Isometry3::from_parts(Translation3::from(t), rz * rx)
}

impl HandModel {
    /// The most joints a hand may have. The analysis holds nq × nq matrices (the
    /// joint stiffness, the maps of the quasi-static model) and factors them, so
    /// its memory grows as nq² and its time as nq³; SynGrasp's hands have 5 to 24.
    pub const MAX_JOINTS: usize = 1000;

    /// `Ok` when a hand of `nq` joints is within [`Self::MAX_JOINTS`].
    ///
    /// # Errors
    /// [`GraspError::BadHandModel`] naming the hand, the count and the limit.
    pub fn check_joint_count(hand: &str, nq: usize) -> GraspResult<()> {
        if nq > Self::MAX_JOINTS {
            return Err(GraspError::BadHandModel {
                hand: hand.to_string(),
                reason: format!(
                    "{nq} joints: at most {} are supported (the analysis grows as joints³)",
                    Self::MAX_JOINTS
                ),
            });
        }
        Ok(())
    }

    /// Builds a model from its plain-data description, validating it.
    ///
    /// # Errors
    /// [`GraspError::BadHandModel`] naming the finger and field at fault.
    pub fn from_spec(spec: &HandSpec) -> GraspResult<Self> {
        let bad = |reason: String| GraspError::BadHandModel {
            hand: spec.name.clone(),
            reason,
        };
        if spec.fingers.is_empty() {
            return Err(bad("no fingers".into()));
        }
        let default_radius = spec.link_radius.unwrap_or(match spec.length_unit.as_str() {
            "m" => 0.008,
            _ => 8.0,
        });
        if !matches!(spec.length_unit.as_str(), "mm" | "m") {
            return Err(bad(format!(
                "length_unit `{}` is not supported (mm or m)",
                spec.length_unit
            )));
        }
        let mut fingers = Vec::with_capacity(spec.fingers.len());
        let mut joint_index = Vec::new();
        let mut names = std::collections::HashSet::new();
        for (fi, fs) in spec.fingers.iter().enumerate() {
            let n = fs.dh.len();
            if n == 0 {
                return Err(bad(format!("finger {fi} (`{}`) has no links", fs.name)));
            }
            let kinds = fs
                .joint_types
                .clone()
                .unwrap_or_else(|| vec![JointKind::Revolute; n]);
            if kinds.len() != n {
                return Err(bad(format!(
                    "finger {fi} (`{}`): {} dh rows but {} joint_types",
                    fs.name,
                    n,
                    kinds.len()
                )));
            }
            if fs.joints.len() != n || fs.limits.len() != n {
                return Err(bad(format!(
                    "finger {fi} (`{}`): {} dh rows but {} joint names and {} limits",
                    fs.name,
                    n,
                    fs.joints.len(),
                    fs.limits.len()
                )));
            }
            let flat: Vec<f64> = fs
                .base
                .iter()
                .flatten()
                .chain(fs.dh.iter().flatten())
                .chain(fs.limits.iter().flatten())
                .copied()
                .collect();
            if flat.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "finger {fi} (`{}`): non-finite number",
                    fs.name
                )));
            }
            let mut base = Matrix4::from_fn(|r, c| fs.base[r][c]);
            if base
                .row(3)
                .iter()
                .zip([0.0, 0.0, 0.0, 1.0])
                .any(|(a, b)| *a != b)
            {
                return Err(bad(format!(
                    "finger {fi} (`{}`): base last row must be [0, 0, 0, 1]",
                    fs.name
                )));
            }
            let r: Matrix3<f64> = base.fixed_view::<3, 3>(0, 0).into_owned();
            if (r.transpose() * r - Matrix3::identity()).norm() > BASE_ORTHONORMALITY_TOL {
                return Err(bad(format!(
                    "finger {fi} (`{}`): base rotation is not orthonormal",
                    fs.name
                )));
            }
            let reflected = r.determinant() < 0.0;
            let m = if reflected { -1.0 } else { 1.0 };
            if reflected {
                // B M: flip the third column.
                for row in 0..3 {
                    base[(row, 2)] = -base[(row, 2)];
                }
            }
            let mut joints = Vec::with_capacity(n);
            for (k, row) in fs.dh.iter().enumerate() {
                let [alpha, a, theta, d] = *row;
                // Limits are accepted in either order: SynGrasp's human24 model
                // lists some abduction ranges as [0, -x].
                let [l0, l1] = fs.limits[k];
                let (lo, hi) = (l0.min(l1), l0.max(l1));
                let name = fs.joints[k].clone();
                if !names.insert(name.clone()) {
                    return Err(bad(format!("joint name `{name}` is used twice")));
                }
                // In the moved frame Rz(q) (revolute) or Tz(q) (prismatic):
                // Rz(theta) Tz(d) Tx(a) Rx(alpha); mirrored under a reflected base
                // (d, alpha -> -d, -alpha, and a prismatic joint's Tz(q) -> Tz(-q)).
                let (d, alpha) = (m * d, m * alpha);
                let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
                let kind = kinds[k];
                let axis = match kind {
                    JointKind::Prismatic if reflected => -Vector3::z_axis(),
                    _ => Vector3::z_axis(),
                };
                joints.push(Joint {
                    name,
                    kind,
                    axis,
                    rotated_from_next: dh_isometry(theta, d, a, alpha),
                    // SynGrasp places a contact at fraction alpha of the DH length a:
                    // Rz(theta) Tz(d) Tx(alpha a), so the segment runs from (0,0,d) to (a,0,d).
                    segment_start: Point3::from(rz * Vector3::new(0.0, 0.0, d)),
                    segment_end: Point3::from(rz * Vector3::new(a, 0.0, d)),
                    limits: (lo, hi),
                });
                joint_index.push((fi, k));
            }
            let link_radius = fs.link_radius.unwrap_or(default_radius);
            if link_radius.is_nan() || link_radius <= 0.0 {
                return Err(bad(format!("finger {fi}: link_radius must be positive")));
            }
            fingers.push(Finger {
                name: fs.name.clone(),
                hand_from_base: base,
                reflected,
                first_joint: joint_index.len() - n,
                joints,
                link_radius,
            });
        }
        let nq = joint_index.len();
        Self::check_joint_count(&spec.name, nq)?;
        Ok(HandModel {
            name: spec.name.clone(),
            length_unit: spec.length_unit.clone(),
            fingers,
            nq,
            joint_index,
            active: vec![true; nq],
            geometry: Vec::new(),
            frame: None,
            mimics: Vec::new(),
        })
    }

    /// Number of fingers.
    pub fn finger_count(&self) -> usize {
        self.fingers.len()
    }

    /// Index of the finger called `name`.
    pub fn finger_by_name(&self, name: &str) -> Option<usize> {
        self.fingers.iter().position(|f| f.name == name)
    }

    /// Names of all joints, in joint-vector order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.name.as_str()))
    }

    /// The joint at hand index `j` (`j < nq`).
    pub fn joint(&self, j: usize) -> &Joint {
        let (f, k) = self.joint_index[j];
        &self.fingers[f].joints[k]
    }

    /// The mimic entry of joint `j`, if it follows another joint.
    pub fn mimic_of(&self, j: usize) -> Option<&Mimic> {
        self.mimics.iter().find(|m| m.joint == j)
    }

    /// Hand indices of the actuated joints (those that follow no other), in joint
    /// order: the hand's independent coordinates.
    pub fn actuated_joints(&self) -> Vec<usize> {
        (0..self.nq)
            .filter(|&j| self.mimic_of(j).is_none())
            .collect()
    }

    /// The mimic coupling as a synergy-like map from the actuated coordinates
    /// q_a ([`HandModel::actuated_joints`]) to all joints, `q = C q_a + c`: C is
    /// nq × na (a unit entry for an actuated joint, the multiplier in its leader's
    /// column for a mimic joint), c holds the offsets. Without mimic joints C = I.
    pub fn coupling(&self) -> (nalgebra::DMatrix<f64>, nalgebra::DVector<f64>) {
        let actuated = self.actuated_joints();
        let mut c = nalgebra::DMatrix::zeros(self.nq, actuated.len());
        let mut offset = nalgebra::DVector::zeros(self.nq);
        for (k, &j) in actuated.iter().enumerate() {
            c[(j, k)] = 1.0;
        }
        for m in &self.mimics {
            let k = actuated
                .iter()
                .position(|&a| a == m.leader)
                .expect("a mimic follows an actuated joint");
            c[(m.joint, k)] = m.multiplier;
            offset[m.joint] = m.offset;
        }
        (c, offset)
    }

    /// Sets every mimic joint of `q` from its leader. No allocation.
    pub fn apply_mimics(&self, q: &mut [f64]) {
        for m in &self.mimics {
            q[m.joint] = m.multiplier * q[m.leader] + m.offset;
        }
    }

    /// The tolerance within which a given value of a mimic joint must agree with
    /// its leader's: 1e-3 rad for a revolute joint, 1e-4 m (0.1 mm) for a
    /// prismatic one, in the model's unit. Joint states from a simulator or from
    /// encoders carry mimic joints measured, not computed; a larger disagreement
    /// is an input error, not a posture to analyse.
    pub fn mimic_tolerance(&self, j: usize) -> f64 {
        match self.joint(j).kind {
            JointKind::Revolute => 1e-3,
            JointKind::Prismatic => match self.length_unit.as_str() {
                "mm" => 0.1,
                _ => 1e-4,
            },
        }
    }

    /// The first mimic joint of `q` that disagrees with its leader by more than
    /// [`HandModel::mimic_tolerance`]: `(joint, expected value)`.
    pub fn mimic_mismatch(&self, q: &[f64]) -> Option<(usize, f64)> {
        self.mimics.iter().find_map(|m| {
            let want = m.multiplier * q[m.leader] + m.offset;
            ((q[m.joint] - want).abs() > self.mimic_tolerance(m.joint)).then_some((m.joint, want))
        })
    }

    /// Whether any joint is prismatic.
    pub fn has_prismatic_joints(&self) -> bool {
        self.fingers
            .iter()
            .flat_map(|f| &f.joints)
            .any(|j| j.kind == JointKind::Prismatic)
    }

    /// Joint limits, in joint-vector order.
    pub fn joint_limits(&self) -> Vec<(f64, f64)> {
        self.fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.limits))
            .collect()
    }

    /// Marks joints as blocked (SynGrasp's `SGblockJoints`): the planner does not
    /// move them when it closes the hand.
    ///
    /// # Errors
    /// [`GraspError::SizeMismatch`] for an index past the last joint.
    pub fn block_joints(&mut self, joints: &[usize]) -> GraspResult<()> {
        self.set_active(joints, false)
    }

    /// Unblocks joints (SynGrasp's `SGunblockjoints`).
    ///
    /// # Errors
    /// [`GraspError::SizeMismatch`] for an index past the last joint.
    pub fn unblock_joints(&mut self, joints: &[usize]) -> GraspResult<()> {
        self.set_active(joints, true)
    }

    fn set_active(&mut self, joints: &[usize], value: bool) -> GraspResult<()> {
        for &j in joints {
            if j >= self.nq {
                return Err(GraspError::SizeMismatch {
                    input: format!("joint index {j}"),
                    required: self.nq,
                    actual: j + 1,
                });
            }
            self.active[j] = value;
        }
        Ok(())
    }

    /// The same hand with every length multiplied by `factor` and the unit renamed
    /// (for example mm → m with `0.001`); prismatic joints' limits are lengths and
    /// scale too (their joint values then scale by `factor`).
    pub fn scaled(&self, factor: f64, unit: &str) -> HandModel {
        let mut out = self.clone();
        out.length_unit = unit.to_string();
        for f in &mut out.fingers {
            for r in 0..3 {
                f.hand_from_base[(r, 3)] *= factor;
            }
            f.link_radius *= factor;
            for j in &mut f.joints {
                if j.kind == JointKind::Prismatic {
                    j.limits = (j.limits.0 * factor, j.limits.1 * factor);
                }
                j.rotated_from_next.translation.vector *= factor;
                j.segment_start.coords *= factor;
                j.segment_end.coords *= factor;
            }
        }
        let prismatic: Vec<bool> = (0..out.nq)
            .map(|j| out.joint(j).kind == JointKind::Prismatic)
            .collect();
        // q_joint = multiplier · q_leader + offset, with prismatic values scaled.
        let unit = |j: usize| if prismatic[j] { factor } else { 1.0 };
        for m in &mut out.mimics {
            m.multiplier *= unit(m.joint) / unit(m.leader);
            m.offset *= unit(m.joint);
        }
        for g in &mut out.geometry {
            g.frame_from_geometry.translation.vector *= factor;
            match &mut g.shape {
                GeometryShape::Box { size } => *size *= factor,
                GeometryShape::Cylinder { radius, length }
                | GeometryShape::Capsule { radius, length } => {
                    *radius *= factor;
                    *length *= factor;
                }
                GeometryShape::Sphere { radius } => *radius *= factor,
                GeometryShape::Mesh { scale, hull, .. } => {
                    *scale *= factor;
                    if let Some(h) = hull {
                        *h = std::sync::Arc::new(h.iter().map(|p| p * factor).collect());
                    }
                }
            }
        }
        out
    }
}
