//! The hand as solids for planning ([`HandSolids`]): the palm (a URDF hand's
//! collision shapes on its palm link; for a DH hand, the convex hull of the
//! finger bases thickened along the approach axis) and the links (a URDF link's
//! collision shapes where it has them: boxes, cylinders, spheres, capsules and
//! the convex hulls of loaded STL/OBJ meshes; else the capsule of the link
//! radius around its kinematic segment), with the checks the planner makes of a
//! closed hand: palm penetration, finger–finger crossings and the links and palm
//! that come close to the object without touching it.

use crate::model::hand::{GeometryFrame, GeometryRole, GeometryShape, HandModel};
use crate::model::kinematics::HandData;
use crate::model::object::GraspObject;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape, SharedShape};

/// One solid: a shape and its pose in the frame it moves with (the hand frame
/// for the palm, the joint frame after its motion for a link).
#[derive(Clone)]
pub struct Solid {
    /// Pose of the shape in its frame.
    pub frame_from_shape: Isometry3<f64>,
    /// The shape.
    pub shape: SharedShape,
}

/// A solid of the palm, in the hand frame.
pub type PalmSolid = Solid;

impl std::fmt::Debug for Solid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solid")
            .field("frame_from_shape", &self.frame_from_shape)
            .field("shape", &self.shape.shape_type())
            .finish()
    }
}

/// The hand's solids for planning: built once per plan.
#[derive(Debug, Clone, Default)]
pub struct HandSolids {
    /// The palm ([`palm_solids`]).
    pub palm: Vec<Solid>,
    /// For each hand joint `j`: the collision solids of the link it moves, in
    /// its frame after the motion ([`crate::model::kinematics::HandData::world_from_rotated`]);
    /// empty: the link collides as its capsule.
    pub links: Vec<Vec<Solid>>,
}

impl HandSolids {
    /// The palm ([`palm_solids`] with `axis` and `thickness`) and the links'
    /// collision shapes ([`link_solids`]).
    pub fn new(hand: &HandModel, axis: &Unit<Vector3<f64>>, thickness: f64) -> Self {
        HandSolids {
            palm: palm_solids(hand, axis, thickness),
            links: link_solids(hand),
        }
    }

    /// The links' collision shapes and no palm.
    pub fn links_only(hand: &HandModel) -> Self {
        HandSolids {
            palm: Vec::new(),
            links: link_solids(hand),
        }
    }

    /// Whether link `j` (hand joint index) has collision shapes.
    pub fn has_shapes(&self, j: usize) -> bool {
        self.links.get(j).is_some_and(|l| !l.is_empty())
    }
}

/// The collision shapes of each link of a hand (index: the hand joint that moves
/// it), in the joint's frame after its motion: the URDF `<collision>` elements
/// whose frame is that joint (meshes whose hull was not loaded are left out).
pub fn link_solids(hand: &HandModel) -> Vec<Vec<Solid>> {
    let mut out = vec![Vec::new(); hand.nq];
    for g in &hand.geometry {
        let GeometryFrame::Joint(j) = g.frame else {
            continue;
        };
        if g.role != GeometryRole::Collision || j >= hand.nq {
            continue;
        }
        if let Some((shape, local)) = primitive(&g.shape) {
            out[j].push(Solid {
                frame_from_shape: g.frame_from_geometry * local,
                shape,
            });
        }
    }
    out
}

/// The palm's solids. A hand with collision geometry on its palm (URDF
/// `<collision>` boxes, cylinders, spheres, capsules and loaded meshes of the
/// palm link and of links fixed to it) uses it. Otherwise the palm is the convex hull of the finger base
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
            Some(Solid {
                frame_from_shape: g.frame_from_geometry * local,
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
            return vec![Solid {
                frame_from_shape: Isometry3::identity(),
                shape: SharedShape::new(hull),
            }];
        }
    }
    let (a, b) = farthest_pair(&bases);
    let shape = if (b - a).norm() > 1e-12 {
        SharedShape::new(Capsule::new(a, b, half))
    } else {
        return vec![Solid {
            frame_from_shape: Isometry3::from_parts(
                Translation3::from(a.coords),
                UnitQuaternion::identity(),
            ),
            shape: SharedShape::new(Ball::new(half)),
        }];
    };
    vec![Solid {
        frame_from_shape: Isometry3::identity(),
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
/// cylinder runs along y, URDF's along z); a mesh is the convex hull of its
/// loaded vertices, `None` when it was not loaded.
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
        GeometryShape::Mesh { hull, .. } => (
            SharedShape::new(ConvexPolyhedron::from_convex_hull(hull.as_ref()?)?),
            Isometry3::identity(),
        ),
    })
}

/// The signed distance between the palm (at hand pose `pose`) and the object:
/// negative when they overlap (the penetration depth); `None` without a palm.
pub fn palm_gap(palm: &[PalmSolid], pose: &Isometry3<f64>, object: &GraspObject) -> Option<f64> {
    palm.iter()
        .filter_map(|s| {
            signed_distance(
                &(pose * s.frame_from_shape),
                s.shape.as_ref(),
                &object.shape_pose(),
                object.shape(),
            )
        })
        .reduce(f64::min)
}

/// The signed distance between two posed shapes: their distance, or minus the
/// penetration depth when they overlap; `None` when parry has no query for the
/// pair.
pub fn signed_distance(
    p1: &Isometry3<f64>,
    s1: &dyn Shape,
    p2: &Isometry3<f64>,
    s2: &dyn Shape,
) -> Option<f64> {
    let d = query::distance(p1, s1, p2, s2).ok()?;
    if d > 0.0 {
        return Some(d);
    }
    // Overlapping: the penetration depth.
    query::contact(p1, s1, p2, s2, 0.0)
        .ok()
        .flatten()
        .map(|c| c.dist.min(0.0))
        .or(Some(0.0))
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
                &(pose * s.frame_from_shape),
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

/// A link as the planner collides it, posed in the world.
#[derive(Clone)]
pub enum LinkBody {
    /// The capsule of the link radius around its kinematic segment.
    Capsule(Capsule),
    /// The link's collision shapes, with their world poses.
    Shapes(Vec<(Isometry3<f64>, SharedShape)>),
}

impl std::fmt::Debug for LinkBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkBody::Capsule(c) => f.debug_tuple("Capsule").field(c).finish(),
            LinkBody::Shapes(s) => f
                .debug_tuple("Shapes")
                .field(
                    &s.iter()
                        .map(|(p, s)| (p, s.shape_type()))
                        .collect::<Vec<_>>(),
                )
                .finish(),
        }
    }
}

impl LinkBody {
    /// The shapes with their world poses.
    pub fn parts(&self) -> Vec<(Isometry3<f64>, &dyn Shape)> {
        match self {
            LinkBody::Capsule(c) => vec![(Isometry3::identity(), c as &dyn Shape)],
            LinkBody::Shapes(s) => s.iter().map(|(p, s)| (*p, s.as_ref())).collect(),
        }
    }

    /// The closest contact with the object within `prediction` (signed distance
    /// `dist`, world points), if any.
    pub fn contact(&self, object: &GraspObject, prediction: f64) -> Option<query::Contact> {
        self.parts()
            .into_iter()
            .filter_map(|(p, s)| {
                query::contact(&p, s, &object.shape_pose(), object.shape(), prediction)
                    .ok()
                    .flatten()
            })
            .min_by(|a, b| a.dist.total_cmp(&b.dist))
    }

    /// The time of impact of the link moving along `dir` onto the object, at
    /// most `travel`.
    pub fn time_of_impact(
        &self,
        dir: &Vector3<f64>,
        object: &GraspObject,
        travel: f64,
    ) -> Option<f64> {
        self.parts()
            .into_iter()
            .filter_map(|(p, s)| {
                query::cast_shapes(
                    &p,
                    dir,
                    s,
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

    /// The signed distance to another link (negative: penetration depth).
    pub fn signed_distance_to(&self, other: &LinkBody) -> f64 {
        if let (LinkBody::Capsule(a), LinkBody::Capsule(b)) = (self, other) {
            return segment_distance(&a.segment.a, &a.segment.b, &b.segment.a, &b.segment.b)
                - a.radius
                - b.radius;
        }
        let mut best = f64::INFINITY;
        for (pa, sa) in self.parts() {
            for (pb, sb) in other.parts() {
                if let Some(d) = signed_distance(&pa, sa, &pb, sb) {
                    best = best.min(d);
                }
            }
        }
        best
    }

    /// The capsule's radius; `None` for collision shapes.
    pub fn radius(&self) -> Option<f64> {
        match self {
            LinkBody::Capsule(c) => Some(c.radius),
            LinkBody::Shapes(_) => None,
        }
    }
}

/// World pose of a rigid 4×4 transform.
fn isometry(m: &nalgebra::Matrix4<f64>) -> Isometry3<f64> {
    let r = nalgebra::Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned());
    Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// Link `link` of finger `finger` as posed by `kin`: its collision shapes when
/// `solids` has any for it, else its capsule (`None` for a degenerate segment).
pub fn link_body(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
    finger: usize,
    link: usize,
) -> Option<LinkBody> {
    let f = &hand.fingers[finger];
    let j = f.first_joint + link;
    match solids.links.get(j) {
        Some(shapes) if !shapes.is_empty() => {
            let frame = isometry(&kin.world_from_rotated[j]);
            Some(LinkBody::Shapes(
                shapes
                    .iter()
                    .map(|s| (frame * s.frame_from_shape, s.shape.clone()))
                    .collect(),
            ))
        }
        _ => {
            let (a, b) = kin.link_segments[j];
            ((b - a).norm() > 1e-9).then(|| LinkBody::Capsule(Capsule::new(a, b, f.link_radius)))
        }
    }
}

/// Every link of the hand as posed by `kin` ([`link_body`]): `(finger, link, body)`.
pub fn link_bodies(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
) -> Vec<(usize, usize, LinkBody)> {
    let mut out = Vec::new();
    for (f, finger) in hand.fingers.iter().enumerate() {
        for l in 0..finger.joints.len() {
            if let Some(b) = link_body(hand, solids, kin, f, l) {
                out.push((f, l, b));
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

/// Pairs of links of different fingers that cross. Two links with collision
/// shapes cross when the shapes overlap by more than `tol` (they are the solid
/// links); a pair with a capsule when it overlaps by more than `tol` and more than
/// [`CROSSING_FRACTION`] of the thinner capsule's radius.
/// `((finger, link), (finger, link), depth)`.
pub fn finger_crossings(
    hand: &HandModel,
    solids: &HandSolids,
    kin: &HandData,
    tol: f64,
) -> Vec<(LinkId, LinkId, f64)> {
    let bodies = link_bodies(hand, solids, kin);
    let mut out = Vec::new();
    for (i, (fa, la, a)) in bodies.iter().enumerate() {
        for (fb, lb, b) in &bodies[i + 1..] {
            if fa == fb {
                continue;
            }
            let d = a.signed_distance_to(b);
            let thinner = match (a.radius(), b.radius()) {
                (None, None) => 0.0,
                (Some(r), None) | (None, Some(r)) => r,
                (Some(r), Some(s)) => r.min(s),
            };
            let allowed = tol.max(CROSSING_FRACTION * thinner);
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
        let solids = HandSolids::links_only(&hand);
        let c = finger_crossings(&hand, &solids, &kin, 0.05);
        assert_eq!(c.len(), 1);
        let ((fa, la), (fb, lb), depth) = c[0];
        assert_eq!((fa, la, fb, lb), (0, 0, 1, 0));
        assert!((depth - 16.0).abs() < 1e-9, "two radii of 8: {depth}");
        forward_kinematics(&hand, &mut kin, &[0.0, std::f64::consts::FRAC_PI_2]).unwrap();
        assert!(finger_crossings(&hand, &solids, &kin, 0.05).is_empty());
    }
}
