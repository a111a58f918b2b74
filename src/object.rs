//! Objects to grasp: parry3d shapes with a pose (SynGrasp's `SGsphere`,
//! `SGcylinder`, `SGcube`), in the hand model's length unit.
//!
//! Sizes follow SynGrasp: a box is given by its full edge lengths, a cylinder by
//! radius and full height along its local z axis (parry's cylinders are along y, so
//! the shape is rotated once at construction), a sphere by its radius.

use crate::error::{GraspError, GraspResult};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use parry3d_f64::shape::{Ball, Cuboid, Cylinder, Shape};

/// The geometric primitive of an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectKind {
    /// A sphere of the given radius.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A cylinder along the object's local z axis.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Full height.
        height: f64,
    },
    /// A box with the given full edge lengths along the local x, y, z axes.
    Box {
        /// Full edge lengths.
        size: [f64; 3],
    },
}

/// An object: a shape and its pose in the world.
#[derive(Debug, Clone)]
pub struct GraspObject {
    /// The primitive.
    pub kind: ObjectKind,
    /// World pose of the object's frame (its centre).
    pub pose: Isometry3<f64>,
    shape: ShapeHolder,
    /// Pose of the parry shape relative to the object frame (cylinder axis fix).
    shape_offset: Isometry3<f64>,
}

#[derive(Debug, Clone)]
enum ShapeHolder {
    Ball(Ball),
    Cylinder(Cylinder),
    Cuboid(Cuboid),
}

impl GraspObject {
    /// Builds an object; sizes must be positive and finite.
    ///
    /// # Errors
    /// [`GraspError::InvalidParameter`] naming the bad size.
    pub fn new(kind: ObjectKind, pose: Isometry3<f64>) -> GraspResult<Self> {
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(GraspError::InvalidParameter {
                    name: format!("object {name}"),
                    reason: format!("must be positive and finite, is {v}"),
                })
            }
        };
        let (shape, shape_offset) = match kind {
            ObjectKind::Sphere { radius } => (
                ShapeHolder::Ball(Ball::new(positive("radius", radius)?)),
                Isometry3::identity(),
            ),
            ObjectKind::Cylinder { radius, height } => (
                ShapeHolder::Cylinder(Cylinder::new(
                    positive("height", height)? / 2.0,
                    positive("radius", radius)?,
                )),
                // parry's cylinder axis is y; ours is z.
                Isometry3::from_parts(
                    Default::default(),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        std::f64::consts::FRAC_PI_2,
                    ),
                ),
            ),
            ObjectKind::Box { size } => {
                for (k, v) in size.iter().enumerate() {
                    positive(&format!("size[{k}]"), *v)?;
                }
                (
                    ShapeHolder::Cuboid(Cuboid::new(Vector3::from(size) / 2.0)),
                    Isometry3::identity(),
                )
            }
        };
        Ok(GraspObject {
            kind,
            pose,
            shape,
            shape_offset,
        })
    }

    /// Parses a command-line object description: `box:X,Y,Z`, `sphere:R` or
    /// `cylinder:R,H` (model length unit), centred at the origin.
    ///
    /// # Errors
    /// Unknown shape, wrong number of sizes, or a size that is not a positive number.
    pub fn parse(spec: &str) -> GraspResult<Self> {
        let bad = |reason: String| GraspError::InvalidParameter {
            name: "object".into(),
            reason,
        };
        let (name, args) = spec.split_once(':').ok_or_else(|| {
            bad(format!(
                "`{spec}`: expected box:X,Y,Z, sphere:R or cylinder:R,H"
            ))
        })?;
        let values: Vec<f64> = args
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| bad(format!("`{v}` in `{spec}` is not a number")))
            })
            .collect::<GraspResult<_>>()?;
        let want = |n: usize| {
            if values.len() == n {
                Ok(())
            } else {
                Err(bad(format!(
                    "`{name}` takes {n} size(s), `{spec}` gives {}",
                    values.len()
                )))
            }
        };
        let kind = match name.trim() {
            "box" | "cube" => {
                want(3)?;
                ObjectKind::Box {
                    size: [values[0], values[1], values[2]],
                }
            }
            "sphere" => {
                want(1)?;
                ObjectKind::Sphere { radius: values[0] }
            }
            "cylinder" => {
                want(2)?;
                ObjectKind::Cylinder {
                    radius: values[0],
                    height: values[1],
                }
            }
            other => {
                return Err(bad(format!(
                    "unknown shape `{other}` (box, sphere or cylinder)"
                )))
            }
        };
        GraspObject::new(kind, Isometry3::identity())
    }

    /// The parry shape.
    pub fn shape(&self) -> &dyn Shape {
        match &self.shape {
            ShapeHolder::Ball(s) => s,
            ShapeHolder::Cylinder(s) => s,
            ShapeHolder::Cuboid(s) => s,
        }
    }

    /// World pose of the parry shape.
    pub fn shape_pose(&self) -> Isometry3<f64> {
        self.pose * self.shape_offset
    }

    /// The object centre, world.
    pub fn center(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }

    /// Radius of the smallest centred sphere that contains the object.
    pub fn bounding_radius(&self) -> f64 {
        match self.kind {
            ObjectKind::Sphere { radius } => radius,
            ObjectKind::Cylinder { radius, height } => radius.hypot(height / 2.0),
            ObjectKind::Box { size } => Vector3::from(size).norm() / 2.0,
        }
    }

    /// Signed distance of a world point to the surface: negative inside.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let proj = self.shape().project_point(&self.shape_pose(), p, false);
        let d = (proj.point - p).norm();
        if proj.is_inside {
            -d
        } else {
            d
        }
    }

    /// Outward unit surface normal at (or nearest to) a world point.
    pub fn outward_normal(&self, p: &Point3<f64>) -> Vector3<f64> {
        let pose = self.shape_pose();
        let local = pose.inverse_transform_point(p);
        let (proj, feature) = self.shape().project_local_point_and_get_feature(&local);
        let n = self
            .shape()
            .feature_normal_at_point(feature, &proj.point)
            .map(|n| n.into_inner())
            .unwrap_or_else(|| (local - Point3::origin()).normalize());
        pose * n
    }
}
