//! Objects to grasp: parry3d shapes with a pose (SynGrasp's `SGsphere`,
//! `SGcylinder`, `SGcube`), in the hand model's length unit.
//!
//! Sizes follow SynGrasp: a box is given by its full edge lengths, a cylinder by
//! radius and full height along its local z axis (parry's cylinders are along y, so
//! the shape is rotated once at construction), a sphere by its radius. Meshes (OBJ
//! or STL) are used as a convex hull or as a triangle mesh; object files (YAML or
//! JSON) describe any of these with a pose.

use crate::error::{GraspError, GraspResult};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::query::{PointQuery, PointQueryWithLocation};
use parry3d_f64::shape::{Ball, ConvexPolyhedron, Cuboid, Cylinder, Shape, TriMesh, TriMeshFlags};
use serde::Deserialize;
use std::path::Path;

/// The geometric primitive of an object.
#[derive(Debug, Clone, PartialEq)]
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
    /// A mesh loaded from a file.
    Mesh {
        /// Where it came from.
        source: String,
        /// Whether the convex hull of its vertices is used (else the triangles).
        convex: bool,
        /// Vertex count.
        vertices: usize,
        /// Triangle count.
        triangles: usize,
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
    Convex(ConvexPolyhedron),
    Mesh(TriMesh),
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
        let (shape, shape_offset) = match kind.clone() {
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
            ObjectKind::Mesh { .. } => {
                return Err(GraspError::InvalidParameter {
                    name: "object".into(),
                    reason: "a mesh object is built with GraspObject::from_mesh".into(),
                })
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

    /// An object from a triangle mesh (object frame = the mesh's frame), as its
    /// convex hull (`convex`) or as the triangles themselves (the mesh should then
    /// be closed and consistently oriented, for inside/outside tests).
    ///
    /// # Errors
    /// Empty or non-finite mesh, out-of-range indices, a degenerate (flat) hull.
    pub fn from_mesh(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
        convex: bool,
        source: &str,
        pose: Isometry3<f64>,
    ) -> GraspResult<Self> {
        let bad = |reason: String| GraspError::InvalidParameter {
            name: format!("object mesh {source}"),
            reason,
        };
        if vertices.len() < 4 || triangles.is_empty() {
            return Err(bad(format!(
                "needs at least 4 vertices and 1 triangle, has {} and {}",
                vertices.len(),
                triangles.len()
            )));
        }
        if let Some(i) = vertices
            .iter()
            .position(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return Err(bad(format!("vertex {i} is not finite")));
        }
        if let Some(t) = triangles
            .iter()
            .position(|t| t.iter().any(|&i| i as usize >= vertices.len()))
        {
            return Err(bad(format!("triangle {t} indexes a vertex past the end")));
        }
        let kind = ObjectKind::Mesh {
            source: source.to_string(),
            convex,
            vertices: vertices.len(),
            triangles: triangles.len(),
        };
        let shape = if convex {
            let hull = ConvexPolyhedron::from_convex_hull(&vertices)
                .ok_or_else(|| bad("its convex hull is degenerate (flat or a line)".into()))?;
            // parry accepts a flat hull (a two-sided polygon): reject zero volume.
            let extent = vertices
                .iter()
                .map(|p| p.coords.amax())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            let volume = hull.mass_properties(1.0).mass();
            if volume.is_nan() || volume <= 1e-9 * extent.powi(3) {
                return Err(bad("its convex hull is degenerate (zero volume)".into()));
            }
            ShapeHolder::Convex(hull)
        } else {
            ShapeHolder::Mesh(
                TriMesh::with_flags(
                    vertices,
                    triangles,
                    TriMeshFlags::ORIENTED | TriMeshFlags::FIX_INTERNAL_EDGES,
                )
                .map_err(|e| bad(format!("not a valid triangle mesh: {e}")))?,
            )
        };
        Ok(GraspObject {
            kind,
            pose,
            shape,
            shape_offset: Isometry3::identity(),
        })
    }

    /// Loads an OBJ or STL mesh (by extension), scaled by `scale`.
    ///
    /// # Errors
    /// Unreadable or malformed file, unknown extension, invalid mesh.
    pub fn load_mesh(
        path: &Path,
        scale: f64,
        convex: bool,
        pose: Isometry3<f64>,
    ) -> GraspResult<Self> {
        let source = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        let bytes = std::fs::read(path).map_err(|e| GraspError::InvalidParameter {
            name: format!("object mesh {source}"),
            reason: format!("cannot open: {e}"),
        })?;
        GraspObject::mesh_from_bytes(&bytes, &ext, scale, convex, &source, pose)
    }

    /// A mesh from the bytes of an OBJ (`ext` = `obj`; material files are not
    /// read) or STL (`stl`) file, scaled by `scale`; `source` names it in errors.
    ///
    /// # Errors
    /// Malformed data, unknown format, invalid mesh.
    pub fn mesh_from_bytes(
        bytes: &[u8],
        ext: &str,
        scale: f64,
        convex: bool,
        source: &str,
        pose: Isometry3<f64>,
    ) -> GraspResult<Self> {
        let bad = |reason: String| GraspError::InvalidParameter {
            name: format!("object mesh {source}"),
            reason,
        };
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(bad(format!("scale must be positive, is {scale}")));
        }
        let (mut vertices, triangles) = read_mesh(bytes, ext).map_err(bad)?;
        for v in &mut vertices {
            *v *= scale;
        }
        GraspObject::from_mesh(vertices, triangles, convex, source, pose)
    }

    /// Loads an object file (YAML or JSON; see [`ObjectFile`]).
    ///
    /// # Errors
    /// Unreadable file, parse error (with position), invalid sizes or mesh.
    pub fn from_file(path: &Path) -> GraspResult<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| GraspError::InvalidParameter {
            name: format!("object file {}", path.display()),
            reason: format!("cannot read: {e}"),
        })?;
        GraspObject::from_text(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new(".")),
        )
    }

    /// An object from the text of an object file (YAML or JSON; see
    /// [`ObjectFile`]); `what` names it in errors, a mesh it names is read from
    /// `dir`.
    ///
    /// # Errors
    /// Parse error (with position), invalid sizes or mesh.
    pub fn from_text(text: &str, what: &str, dir: &Path) -> GraspResult<Self> {
        let bad = |reason: String| GraspError::InvalidParameter {
            name: format!("object file {what}"),
            reason,
        };
        let file: ObjectFile = serde_saphyr::from_str(text).map_err(|e| bad(e.to_string()))?;
        let rotation = match (file.rotation_rpy, file.quaternion_xyzw) {
            (Some(_), Some(_)) => {
                return Err(bad("give rotation_rpy or quaternion_xyzw, not both".into()))
            }
            (Some([r, p, y]), None) => UnitQuaternion::from_euler_angles(r, p, y),
            (None, Some([x, y, z, w])) => {
                let q = nalgebra::Quaternion::new(w, x, y, z);
                if q.norm().is_nan() || q.norm() <= 1e-9 {
                    return Err(bad("quaternion_xyzw has zero norm".into()));
                }
                UnitQuaternion::from_quaternion(q)
            }
            (None, None) => UnitQuaternion::identity(),
        };
        let t = file.position.unwrap_or([0.0; 3]);
        if !t.iter().all(|v| v.is_finite()) {
            return Err(bad("position is not finite".into()));
        }
        let pose = Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rotation);
        let need = |v: Option<f64>, what: &str| {
            v.ok_or_else(|| bad(format!("shape `{}` needs `{what}`", file.shape)))
        };
        match file.shape.as_str() {
            "box" | "cube" => {
                let size = file
                    .size
                    .ok_or_else(|| bad("shape `box` needs `size: [x, y, z]`".into()))?;
                GraspObject::new(ObjectKind::Box { size }, pose)
            }
            "sphere" => GraspObject::new(
                ObjectKind::Sphere {
                    radius: need(file.radius, "radius")?,
                },
                pose,
            ),
            "cylinder" => GraspObject::new(
                ObjectKind::Cylinder {
                    radius: need(file.radius, "radius")?,
                    height: need(file.height, "height")?,
                },
                pose,
            ),
            "mesh" => {
                let mesh = file
                    .mesh
                    .ok_or_else(|| bad("shape `mesh` needs `mesh: FILE.obj|FILE.stl`".into()))?;
                let mesh_path = dir.join(mesh);
                GraspObject::load_mesh(
                    &mesh_path,
                    file.scale.unwrap_or(1.0),
                    file.convex.unwrap_or(false),
                    pose,
                )
            }
            other => Err(bad(format!(
                "unknown shape `{other}` (box, sphere, cylinder or mesh)"
            ))),
        }
    }

    /// An object from a command-line argument: a description (`box:X,Y,Z`, …), a
    /// mesh file (`.obj`, `.stl`; triangle mesh) or an object file (`.yaml`,
    /// `.yml`, `.json`).
    ///
    /// # Errors
    /// See [`GraspObject::parse`], [`GraspObject::load_mesh`], [`GraspObject::from_file`].
    pub fn from_arg(arg: &str) -> GraspResult<Self> {
        let path = Path::new(arg);
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj" | "stl") => GraspObject::load_mesh(path, 1.0, false, Isometry3::identity()),
            Some("yaml" | "yml" | "json") => GraspObject::from_file(path),
            _ => GraspObject::parse(arg),
        }
    }

    /// The parry shape.
    pub fn shape(&self) -> &dyn Shape {
        match &self.shape {
            ShapeHolder::Ball(s) => s,
            ShapeHolder::Cylinder(s) => s,
            ShapeHolder::Cuboid(s) => s,
            ShapeHolder::Convex(s) => s,
            ShapeHolder::Mesh(s) => s,
        }
    }

    /// World pose of the parry shape.
    pub fn shape_pose(&self) -> Isometry3<f64> {
        self.pose * self.shape_offset
    }

    /// The object centre, world: the frame origin of a primitive, the centre of
    /// mass (uniform density) of a mesh.
    pub fn center(&self) -> Point3<f64> {
        match &self.shape {
            ShapeHolder::Convex(_) | ShapeHolder::Mesh(_) => {
                self.shape_pose() * self.shape().mass_properties(1.0).local_com
            }
            _ => Point3::from(self.pose.translation.vector),
        }
    }

    /// Radius of the smallest sphere about [`GraspObject::center`] that contains
    /// the object (for meshes: the farthest vertex).
    pub fn bounding_radius(&self) -> f64 {
        let local_center = self.shape_pose().inverse_transform_point(&self.center());
        let farthest = |pts: &[Point3<f64>]| {
            pts.iter()
                .map(|p| (p - local_center).norm())
                .fold(0.0, f64::max)
        };
        match (&self.kind, &self.shape) {
            (ObjectKind::Sphere { radius }, _) => *radius,
            (ObjectKind::Cylinder { radius, height }, _) => radius.hypot(height / 2.0),
            (ObjectKind::Box { size }, _) => Vector3::from(*size).norm() / 2.0,
            (_, ShapeHolder::Convex(c)) => farthest(c.points()),
            (_, ShapeHolder::Mesh(m)) => farthest(m.vertices()),
            _ => 0.0,
        }
    }

    /// Signed distance of a world point to the surface: negative inside.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let pose = self.shape_pose();
        let proj = match &self.shape {
            // A triangle mesh knows inside from outside only through its
            // pseudo-normals, which plain point projection does not consult.
            ShapeHolder::Mesh(m) => {
                let local = pose.inverse_transform_point(p);
                let (mut pr, _) = m.project_local_point_and_get_location(&local, false);
                pr.point = pose * pr.point;
                pr
            }
            // parry's non-solid projection of a convex polyhedron misplaces points on
            // or inside its boundary (we saw distances past the inradius): inside,
            // the exact signed distance of a convex polytope is the largest
            // face-plane distance; outside, the solid projection is exact.
            ShapeHolder::Convex(c) => {
                let local = pose.inverse_transform_point(p);
                let pr = c.project_local_point(&local, true);
                if !pr.is_inside {
                    return (pr.point - local).norm();
                }
                let adj = c.vertices_adj_to_face();
                return c
                    .faces()
                    .iter()
                    .map(|f| {
                        let v = c.points()[adj[f.first_vertex_or_edge as usize] as usize];
                        f.normal.dot(&(local - v))
                    })
                    .fold(f64::NEG_INFINITY, f64::max)
                    .min(0.0);
            }
            _ => self.shape().project_point(&pose, p, false),
        };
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

/// An object file (YAML or JSON).
///
/// ```yaml
/// shape: box              # box | sphere | cylinder | mesh
/// size: [50, 50, 50]      # box: full edge lengths
/// radius: 30              # sphere, cylinder
/// height: 80              # cylinder (along the object's z axis)
/// mesh: part.stl          # mesh: OBJ or STL, relative to this file
/// scale: 1.0              # mesh: multiplies the file's coordinates
/// convex: false           # mesh: use the convex hull instead of the triangles
/// position: [0, 0, 0]     # pose of the object frame
/// rotation_rpy: [0, 0, 0] # roll, pitch, yaw (rad) — or quaternion_xyzw
/// ```
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// Shape name.
    pub shape: String,
    /// Box edge lengths.
    pub size: Option<[f64; 3]>,
    /// Sphere or cylinder radius.
    pub radius: Option<f64>,
    /// Cylinder height.
    pub height: Option<f64>,
    /// Mesh file, relative to the object file.
    pub mesh: Option<String>,
    /// Mesh scale.
    pub scale: Option<f64>,
    /// Use the mesh's convex hull.
    pub convex: Option<bool>,
    /// Position of the object frame.
    pub position: Option<[f64; 3]>,
    /// Roll, pitch, yaw (rad).
    pub rotation_rpy: Option<[f64; 3]>,
    /// Orientation as a quaternion (x, y, z, w).
    pub quaternion_xyzw: Option<[f64; 4]>,
}

/// A triangle mesh: vertices and triangles (vertex indices).
pub type MeshData = (Vec<Point3<f64>>, Vec<[u32; 3]>);

/// The mesh in the bytes of an OBJ (`ext` = `obj`; material files are not read)
/// or STL (`stl`, ASCII or binary) file, in the file's units; the caller names
/// the file in its errors.
///
/// # Errors
/// Malformed data or an unknown format: the reason.
pub fn read_mesh(bytes: &[u8], ext: &str) -> Result<MeshData, String> {
    Ok(match ext {
        "obj" => {
            let opts = tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ignore_points: true,
                ignore_lines: true,
            };
            let (models, _materials) =
                tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
                    Err(tobj::LoadError::OpenFileFailed)
                })
                .map_err(|e| format!("cannot load OBJ: {e}"))?;
            let mut vertices = Vec::new();
            let mut triangles = Vec::new();
            for m in models {
                let base = vertices.len() as u32;
                for p in m.mesh.positions.chunks_exact(3) {
                    vertices.push(Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                }
                for t in m.mesh.indices.chunks_exact(3) {
                    triangles.push([base + t[0], base + t[1], base + t[2]]);
                }
            }
            (vertices, triangles)
        }
        "stl" => {
            let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
                .map_err(|e| format!("cannot load STL: {e}"))?;
            let vertices = mesh
                .vertices
                .iter()
                .map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64))
                .collect();
            let triangles = mesh
                .faces
                .iter()
                .map(|t| {
                    [
                        t.vertices[0] as u32,
                        t.vertices[1] as u32,
                        t.vertices[2] as u32,
                    ]
                })
                .collect();
            (vertices, triangles)
        }
        other => return Err(format!("unknown mesh format `.{other}` (obj or stl)")),
    })
}
