//! The hand as solids for planning: the palm (a URDF hand's collision shapes on
//! its palm link; for a DH hand, the convex hull of the finger bases thickened
//! along the approach axis) and the link capsules, with the checks the planner
//! makes of a closed hand: palm penetration, finger–finger crossings and the
//! links and palm that come close to the object without touching it.

use crate::model::hand::{GeometryFrame, GeometryRole, GeometryShape, HandModel};
use crate::model::kinematics::HandData;
use crate::model::object::GraspObject;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape, SharedShape};

/// One solid of the palm: a shape and its pose in the hand frame.
#[derive(Clone)]
pub struct PalmSolid {
    /// Pose of the shape in the hand frame.
    pub hand_from_shape: Isometry3<f64>,
    /// The shape.
    pub shape: SharedShape,
}

impl std::fmt::Debug for PalmSolid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PalmSolid")
            .field("hand_from_shape", &self.hand_from_shape)
            .field("shape", &self.shape.shape_type())
            .finish()
    }
}

/// The palm's solids. A hand with collision geometry on its palm (URDF
/// `<collision>` boxes, cylinders, spheres, capsules of the palm link; meshes are
/// not loaded) uses it. Otherwise the palm is the convex hull of the finger base
/// origins moved by ±`thickness`/2 along `axis` (the approach axis), or, when the
/// bases are collinear, the capsule through them (a single base: a ball) of
/// radius `thickness`/2. `thickness` 0: no palm for a hand without collision
/// geometry.
pub fn palm_solids(hand: &HandModel, axis: &Unit<Vector3<f64>>, thickness: f64) -> Vec<PalmSolid> {
    let urdf: Vec<PalmSolid> = hand
        .geometry
        .iter()
        .filter(|g| g.role == GeometryRole::Collision && g.frame == GeometryFrame::Hand)
        .filter_map(|g| {
            let (shape, local) = primitive(&g.shape)?;
            Some(PalmSolid {
                hand_from_shape: g.frame_from_geometry * local,
                shape,
            })
        })
        .collect();
    if !urdf.is_empty() || thickness <= 0.0 {
        return urdf;
    }
    let bases: Vec<Point3<f64>> = hand
        .fingers
        .iter()
        .map(|f| {
            Point3::new(
                f.hand_from_base[(0, 3)],
                f.hand_from_base[(1, 3)],
                f.hand_from_base[(2, 3)],
            )
        })
        .collect();
    let half = 0.5 * thickness;
    let points: Vec<Point3<f64>> = bases
        .iter()
        .flat_map(|p| [p - axis.into_inner() * half, p + axis.into_inner() * half])
        .collect();
    if let Some(hull) = ConvexPolyhedron::from_convex_hull(&points) {
        // A hull of coplanar points (bases on a line) is flat: check its volume.
        if hull.mass_properties(1.0).mass() > 1e-9 * thickness.powi(3) {
            return vec![PalmSolid {
                hand_from_shape: Isometry3::identity(),
                shape: SharedShape::new(hull),
            }];
        }
    }
    let (a, b) = farthest_pair(&bases);
    let shape = if (b - a).norm() > 1e-12 {
        SharedShape::new(Capsule::new(a, b, half))
    } else {
        return vec![PalmSolid {
            hand_from_shape: Isometry3::from_parts(
                Translation3::from(a.coords),
                UnitQuaternion::identity(),
            ),
            shape: SharedShape::new(Ball::new(half)),
        }];
    };
    vec![PalmSolid {
        hand_from_shape: Isometry3::identity(),
        shape,
    }]
}

fn farthest_pair(p: &[Point3<f64>]) -> (Point3<f64>, Point3<f64>) {
    let mut best = (p[0], p[0], 0.0);
    for (i, a) in p.iter().enumerate() {
        for b in &p[i + 1..] {
            let d = (b - a).norm();
            if d > best.2 {
                best = (*a, *b, d);
            }
        }
    }
    (best.0, best.1)
}

/// A parry shape for a URDF primitive and its pose in the geometry frame (parry's
/// cylinder runs along y, URDF's along z); `None` for a mesh.
fn primitive(shape: &GeometryShape) -> Option<(SharedShape, Isometry3<f64>)> {
    let along_z = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    Some(match shape {
        GeometryShape::Box { size } => (
            SharedShape::new(Cuboid::new(size / 2.0)),
            Isometry3::identity(),
        ),
        GeometryShape::Sphere { radius } => {
            (SharedShape::new(Ball::new(*radius)), Isometry3::identity())
        }
        GeometryShape::Cylinder { radius, length } => (
            SharedShape::new(Cylinder::new(length / 2.0, *radius)),
            along_z,
        ),
        GeometryShape::Capsule { radius, length } => (
            SharedShape::new(Capsule::new(
                Point3::new(0.0, 0.0, -length / 2.0),
                Point3::new(0.0, 0.0, length / 2.0),
                *radius,
            )),
            Isometry3::identity(),
        ),
        GeometryShape::Mesh { .. } => return None,
    })
}

/// The signed distance between the palm (at hand pose `pose`) and the object:
/// negative when they overlap (the penetration depth); `None` without a palm.
pub fn palm_gap(palm: &[PalmSolid], pose: &Isometry3<f64>, object: &GraspObject) -> Option<f64> {
    palm.iter()
        .filter_map(|s| {
            let at = pose * s.hand_from_shape;
            let d = query::distance(&at, s.shape.as_ref(), &object.shape_pose(), object.shape())
                .ok()?;
            if d > 0.0 {
                return Some(d);
            }
            // Overlapping: the penetration depth.
            query::contact(
                &at,
                s.shape.as_ref(),
                &object.shape_pose(),
                object.shape(),
                0.0,
            )
            .ok()
            .flatten()
            .map(|c| c.dist.min(0.0))
            .or(Some(0.0))
        })
        .reduce(f64::min)
}

/// The time of impact of the palm moving along `dir` (world) from `pose` onto
/// the object, at most `travel`.
pub fn palm_time_of_impact(
    palm: &[PalmSolid],
    pose: &Isometry3<f64>,
    dir: &Vector3<f64>,
    object: &GraspObject,
    travel: f64,
) -> Option<f64> {
    palm.iter()
        .filter_map(|s| {
            query::cast_shapes(
                &(pose * s.hand_from_shape),
                dir,
                s.shape.as_ref(),
                &object.shape_pose(),
                &Vector3::zeros(),
                object.shape(),
                query::ShapeCastOptions::with_max_time_of_impact(travel),
            )
            .ok()
            .flatten()
            .map(|h| h.time_of_impact)
        })
        .reduce(f64::min)
}

/// The link capsules of the current kinematics: `(finger, link, capsule)` for
/// every link with a non-degenerate segment.
pub fn link_capsules(hand: &HandModel, kin: &HandData) -> Vec<(usize, usize, Capsule)> {
    let mut out = Vec::new();
    for (f, finger) in hand.fingers.iter().enumerate() {
        for l in 0..finger.joints.len() {
            let (a, b) = kin.link_segments[finger.first_joint + l];
            if (b - a).norm() > 1e-9 {
                out.push((f, l, Capsule::new(a, b, finger.link_radius)));
            }
        }
    }
    out
}

/// A link of a hand: `(finger, link)`.
pub type LinkId = (usize, usize);

/// The overlap of two link capsules, as a fraction of the thinner one's radius, up
/// to which two fingers side by side press on each other (a finger's capsule
/// stands for its soft outline) rather than cross: beyond it the axis of one link
/// is inside the other's capsule.
pub const CROSSING_FRACTION: f64 = 1.0;

/// Pairs of links of different fingers that cross: their capsules overlap by more
/// than `tol` and more than [`CROSSING_FRACTION`] of the thinner one's radius.
/// `((finger, link), (finger, link), depth)`.
pub fn finger_crossings(hand: &HandModel, kin: &HandData, tol: f64) -> Vec<(LinkId, LinkId, f64)> {
    let caps = link_capsules(hand, kin);
    let mut out = Vec::new();
    for (i, (fa, la, a)) in caps.iter().enumerate() {
        for (fb, lb, b) in &caps[i + 1..] {
            if fa == fb {
                continue;
            }
            let d = segment_distance(&a.segment.a, &a.segment.b, &b.segment.a, &b.segment.b)
                - a.radius
                - b.radius;
            let allowed = tol.max(CROSSING_FRACTION * a.radius.min(b.radius));
            if d < -allowed {
                out.push(((*fa, *la), (*fb, *lb), -d));
            }
        }
    }
    out
}

/// The distance between segments [p0, p1] and [q0, q1].
fn segment_distance(p0: &Point3<f64>, p1: &Point3<f64>, q0: &Point3<f64>, q1: &Point3<f64>) -> f64 {
    let seg = parry3d_f64::shape::Segment::new(*q0, *q1);
    let cap = Capsule::new(*p0, *p1, 0.0);
    query::distance(&Isometry3::identity(), &cap, &Isometry3::identity(), &seg).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::kinematics::forward_kinematics;

    #[test]
    fn a_dh_palm_is_the_thickened_hull_of_the_finger_bases() {
        let hand = crate::formats::builtin::hand("three_fingered").unwrap();
        let axis = Vector3::z_axis();
        let palm = palm_solids(&hand, &axis, 10.0);
        assert_eq!(palm.len(), 1);
        let aabb = palm[0].shape.compute_local_aabb();
        // Every finger base lies inside, half the thickness from the faces.
        for f in &hand.fingers {
            let p = Point3::new(
                f.hand_from_base[(0, 3)],
                f.hand_from_base[(1, 3)],
                f.hand_from_base[(2, 3)],
            );
            assert!(aabb.contains_local_point(&p), "{p}");
        }
        assert!(
            ((aabb.maxs.z - aabb.mins.z) - 10.0).abs() < 1e-9,
            "{aabb:?}"
        );
        assert!(palm_solids(&hand, &axis, 0.0).is_empty());
    }

    #[test]
    fn crossing_fingers_are_found() {
        use crate::model::hand::{FingerSpec, HandSpec};
        // Finger a along x from the origin; finger b along its own x from
        // (25, −25, 0), turned by 90° about z: at q = 0 the links cross at
        // (25, 0, 0); at q_b = π/2 b points along −x, 25 from a.
        let finger = |name: &str, base: [[f64; 4]; 4]| FingerSpec {
            name: name.into(),
            base,
            dh: vec![[0.0, 50.0, 0.0, 0.0]],
            joints: vec![format!("{name}_j")],
            limits: vec![[0.0, 2.0]],
            joint_types: None,
            link_radius: Some(8.0),
        };
        let id = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let turned = [
            [0.0, -1.0, 0.0, 25.0],
            [1.0, 0.0, 0.0, -25.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let hand = HandModel::from_spec(&HandSpec {
            name: "cross".into(),
            length_unit: "mm".into(),
            source: None,
            link_radius: None,
            fingers: vec![finger("a", id), finger("b", turned)],
        })
        .unwrap();
        let mut kin = HandData::new(&hand);
        forward_kinematics(&hand, &mut kin, &[0.0, 0.0]).unwrap();
        let c = finger_crossings(&hand, &kin, 0.05);
        assert_eq!(c.len(), 1);
        let ((fa, la), (fb, lb), depth) = c[0];
        assert_eq!((fa, la, fb, lb), (0, 0, 1, 0));
        assert!((depth - 16.0).abs() < 1e-9, "two radii of 8: {depth}");
        forward_kinematics(&hand, &mut kin, &[0.0, std::f64::consts::FRAC_PI_2]).unwrap();
        assert!(finger_crossings(&hand, &kin, 0.05).is_empty());
    }
}
