//! Forward kinematics: joint frames, link end points, fingertips.
//!
//! [`HandData`] holds every per-configuration buffer; [`forward_kinematics`]
//! fills it without allocating (SynGrasp's `SGmoveHand`).

use crate::error::{check_finite, check_len, GraspResult};
use crate::model::hand::{HandModel, JointKind};
use nalgebra::{DVector, Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};

/// Per-configuration kinematic data of a hand (Pinocchio's `Data`).
#[derive(Debug, Clone)]
pub struct HandData {
    /// World frame from hand frame (the wrist pose), set by the caller.
    pub world_from_hand: Isometry3<f64>,
    /// Joint values of the last update.
    pub q: DVector<f64>,
    /// For each joint: world from the joint frame before its rotation.
    pub world_from_joint: Vec<Matrix4<f64>>,
    /// For each joint: world from the joint frame after its motion by `q` (a
    /// rotation, or a translation for a prismatic joint).
    pub world_from_rotated: Vec<Matrix4<f64>>,
    /// For each joint: its rotation axis (or sliding direction) in world coordinates.
    pub axis_world: Vec<Vector3<f64>>,
    /// For each joint: the origin of its frame (a point of its axis) in world coordinates.
    pub origin_world: Vec<Point3<f64>>,
    /// For each joint: start and end of the link it moves, world coordinates.
    pub link_segments: Vec<(Point3<f64>, Point3<f64>)>,
    /// Fingertip of each finger (end of its last link), world coordinates.
    pub fingertips: Vec<Point3<f64>>,
}

impl HandData {
    /// Allocates the buffers for `model`, at q = 0 and the identity wrist pose.
    pub fn new(model: &HandModel) -> Self {
        let nq = model.nq;
        let mut data = HandData {
            world_from_hand: Isometry3::identity(),
            q: DVector::zeros(nq),
            world_from_joint: vec![Matrix4::identity(); nq],
            world_from_rotated: vec![Matrix4::identity(); nq],
            axis_world: vec![Vector3::zeros(); nq],
            origin_world: vec![Point3::origin(); nq],
            link_segments: vec![(Point3::origin(), Point3::origin()); nq],
            fingertips: vec![Point3::origin(); model.fingers.len()],
        };
        let zeros = vec![0.0; nq];
        // q = 0 is always valid, so this cannot fail.
        let _ = forward_kinematics(model, &mut data, &zeros);
        data
    }

    /// World position of the point at fraction `alpha` of link `link` of finger `finger`.
    pub fn link_point(
        &self,
        model: &HandModel,
        finger: usize,
        link: usize,
        alpha: f64,
    ) -> Point3<f64> {
        let j = model.fingers[finger].first_joint + link;
        let (a, b) = self.link_segments[j];
        a + (b - a) * alpha
    }

    /// World position of a point attached to link `link` of finger `finger`: the
    /// link-axis point at `alpha` plus `offset`, given in the link's frame (the
    /// joint frame after its rotation).
    pub fn link_point_offset(
        &self,
        model: &HandModel,
        finger: usize,
        link: usize,
        alpha: f64,
        offset: &Vector3<f64>,
    ) -> Point3<f64> {
        let j = model.fingers[finger].first_joint + link;
        let r = self.world_from_rotated[j].fixed_view::<3, 3>(0, 0);
        self.link_point(model, finger, link, alpha) + r * offset
    }

    /// The offset, in the link's frame, of world point `p` from the link-axis point
    /// at `alpha`: the inverse of [`HandData::link_point_offset`].
    pub fn offset_in_link(
        &self,
        model: &HandModel,
        finger: usize,
        link: usize,
        alpha: f64,
        p: &Point3<f64>,
    ) -> Vector3<f64> {
        let j = model.fingers[finger].first_joint + link;
        let r: nalgebra::Matrix3<f64> = self.world_from_rotated[j].fixed_view::<3, 3>(0, 0).into();
        // Not `rᵀ`: a finger base given with rounded entries (DLR II) is kept as
        // given, so r is only nearly orthonormal; the inverse round-trips exactly.
        let d = p - self.link_point(model, finger, link, alpha);
        r.try_inverse()
            .map_or_else(|| r.transpose() * d, |inv| inv * d)
    }

    /// World pose of a piece of link geometry ([`crate::model::hand::LinkGeometry`]) at
    /// the configuration of the last [`forward_kinematics`].
    pub fn world_from_geometry(&self, geometry: &crate::model::hand::LinkGeometry) -> Matrix4<f64> {
        let frame = match geometry.frame {
            crate::model::hand::GeometryFrame::Hand => self.world_from_hand.to_homogeneous(),
            crate::model::hand::GeometryFrame::Joint(j) => self.world_from_rotated[j],
        };
        frame * geometry.frame_from_geometry.to_homogeneous()
    }
}

fn transform_point(m: &Matrix4<f64>, p: &Point3<f64>) -> Point3<f64> {
    Point3::new(
        m[(0, 0)] * p.x + m[(0, 1)] * p.y + m[(0, 2)] * p.z + m[(0, 3)],
        m[(1, 0)] * p.x + m[(1, 1)] * p.y + m[(1, 2)] * p.z + m[(1, 3)],
        m[(2, 0)] * p.x + m[(2, 1)] * p.y + m[(2, 2)] * p.z + m[(2, 3)],
    )
}

/// The velocity of world point `p` and the angular velocity of the links beyond
/// joint `j` per unit joint velocity, after [`forward_kinematics`]: `(a × (p − o),
/// a)` for a revolute joint (axis a through o), `(a, 0)` for a prismatic one. The
/// columns of every Jacobian of the hand.
pub fn joint_twist(
    model: &HandModel,
    data: &HandData,
    j: usize,
    p: &Point3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let a = data.axis_world[j];
    match model.joint(j).kind {
        JointKind::Revolute => (a.cross(&(p - data.origin_world[j])), a),
        JointKind::Prismatic => (a, Vector3::zeros()),
    }
}

/// Computes every joint frame, link segment and fingertip for joint values `q`.
///
/// # Errors
/// `q` of the wrong length or with a non-finite entry.
///
/// # Performance
/// No allocation: writes into `data`.
pub fn forward_kinematics(model: &HandModel, data: &mut HandData, q: &[f64]) -> GraspResult<()> {
    check_len("q", q.len(), model.nq)?;
    check_finite("q", q)?;
    data.q.as_mut_slice().copy_from_slice(q);
    let world_from_hand = data.world_from_hand.to_homogeneous();
    for (fi, finger) in model.fingers.iter().enumerate() {
        let mut frame = world_from_hand * finger.hand_from_base;
        for (k, joint) in finger.joints.iter().enumerate() {
            let j = finger.first_joint + k;
            data.world_from_joint[j] = frame;
            data.origin_world[j] = Point3::new(frame[(0, 3)], frame[(1, 3)], frame[(2, 3)]);
            data.axis_world[j] = frame.fixed_view::<3, 3>(0, 0) * joint.axis.into_inner();
            let motion = match joint.kind {
                JointKind::Revolute => {
                    UnitQuaternion::from_axis_angle(&joint.axis, q[j]).to_homogeneous()
                }
                JointKind::Prismatic => {
                    Translation3::from(joint.axis.into_inner() * q[j]).to_homogeneous()
                }
            };
            let rotated = frame * motion;
            data.world_from_rotated[j] = rotated;
            data.link_segments[j] = (
                transform_point(&rotated, &joint.segment_start),
                transform_point(&rotated, &joint.segment_end),
            );
            frame = rotated * joint.rotated_from_next.to_homogeneous();
        }
        let last = finger.first_joint + finger.joints.len() - 1;
        data.fingertips[fi] = data.link_segments[last].1;
    }
    Ok(())
}
