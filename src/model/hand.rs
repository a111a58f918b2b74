//! Hand models: fingers as chains of fixed transforms and revolute joints.
//!
//! A [`HandModel`] is immutable. Each finger starts at a base transform (finger
//! base in the hand frame) followed by links; link `k` turns about its joint axis
//! by `q_k`, then a fixed transform leads to the next joint. Denavit–Hartenberg
//! rows (SynGrasp's `[alpha, a, theta, d]`, `T = Rz(theta) Tz(d) Tx(a) Rx(alpha)`)
//! convert to this form exactly, and so will URDF chains.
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
    /// Joint limits `[lower, upper]` in radians, one per DH row.
    pub limits: Vec<[f64; 2]>,
    /// Link radius of this finger (overrides the hand default).
    #[serde(default)]
    pub link_radius: Option<f64>,
}

/// A revolute joint and the link it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Unique joint name (used to match ROS joint states).
    pub name: String,
    /// Rotation axis, in the frame before the joint.
    pub axis: Unit<Vector3<f64>>,
    /// Fixed transform from the rotated joint frame to the next joint frame.
    pub rotated_from_next: Isometry3<f64>,
    /// Start of the link segment (alpha = 0), in the rotated joint frame.
    pub segment_start: Point3<f64>,
    /// End of the link segment (alpha = 1), in the rotated joint frame.
    pub segment_end: Point3<f64>,
    /// Joint limits `(lower, upper)`, radians.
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
                // In the rotated frame Rz(q): Rz(theta) Tz(d) Tx(a) Rx(alpha); mirrored
                // under a reflected base (d, alpha -> -d, -alpha).
                let (d, alpha) = (m * d, m * alpha);
                let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
                joints.push(Joint {
                    name,
                    axis: Vector3::z_axis(),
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
    /// (for example mm → m with `0.001`).
    pub fn scaled(&self, factor: f64, unit: &str) -> HandModel {
        let mut out = self.clone();
        out.length_unit = unit.to_string();
        for f in &mut out.fingers {
            for r in 0..3 {
                f.hand_from_base[(r, 3)] *= factor;
            }
            f.link_radius *= factor;
            for j in &mut f.joints {
                j.rotated_from_next.translation.vector *= factor;
                j.segment_start.coords *= factor;
                j.segment_end.coords *= factor;
            }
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
                GeometryShape::Mesh { scale, .. } => *scale *= factor,
            }
        }
        out
    }
}
