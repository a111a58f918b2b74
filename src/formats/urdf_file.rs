//! URDF hand files: a `.urdf` file (palm = the root link, fingers found), or a
//! hand description file (YAML/JSON) that names the URDF and the chains:
//!
//! ```yaml
//! urdf: three_fingered.urdf      # path, relative to this file
//! name: three_fingered_urdf      # optional; default: the robot name
//! palm: palm                     # optional; default: the root link
//! tips:                          # optional; default: every leaf below the palm
//!   - finger0_tip                #   reached through a movable joint
//!   - {link: finger1_tip, name: finger1, point: [0.0, 0.0, 0.01]}
//! length_unit: m                 # optional: m (default, URDF's unit) or mm
//! link_radius: 0.008             # optional, metres
//! ```
//!
//! `point` is the fingertip in the tip link frame, metres (default: its origin).
//! Every command that takes a hand (`--hand`, a scenario's `hand`, the node's
//! `hand`) accepts both forms. See [`crate::formats::urdf`] for the conversion.

use super::{InputError, InputResult};
use crate::formats::urdf::{hand_from_urdf, TipSpec, UrdfOptions};
use crate::model::hand::{GeometryShape, HandModel};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A tip entry: a link name, or a link with finger name and tip point.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum TipEntry {
    /// Just the tip link.
    Link(String),
    /// Tip link, finger name, tip point.
    Full {
        /// Tip link name.
        link: String,
        /// Finger name; absent: the link name.
        #[serde(default)]
        name: Option<String>,
        /// Fingertip in the tip link frame, metres.
        #[serde(default)]
        point: Option<[f64; 3]>,
    },
}

impl TipEntry {
    fn spec(&self) -> TipSpec {
        match self {
            TipEntry::Link(l) => TipSpec::link(l),
            TipEntry::Full { link, name, point } => TipSpec {
                link: link.clone(),
                name: name.clone(),
                point: *point,
            },
        }
    }
}

/// Palm, tips and options of a URDF hand (the description file without `urdf`,
/// as also used by the node's `robot_description` source).
#[derive(Debug, Clone, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct UrdfHandOptions {
    /// Model name; absent: the robot name.
    #[serde(default)]
    pub name: Option<String>,
    /// Palm link; absent: the root link.
    #[serde(default)]
    pub palm: Option<String>,
    /// Tip links in finger order; absent or empty: found from the palm.
    #[serde(default)]
    pub tips: Vec<TipEntry>,
    /// `m` (default) or `mm`: the model's length unit.
    #[serde(default)]
    pub length_unit: Option<String>,
    /// Link radius, metres.
    #[serde(default)]
    pub link_radius: Option<f64>,
}

/// A hand description file.
// The option fields repeat those of `UrdfHandOptions` rather than
// `#[serde(flatten)]` it: serde ignores `deny_unknown_fields` under flatten, and a
// misspelt key in a description file must stay an error.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrdfHandFile {
    /// Path of the URDF file, relative to the description file.
    pub urdf: String,
    /// Model name; absent: the robot name.
    #[serde(default)]
    pub name: Option<String>,
    /// Palm link; absent: the root link.
    #[serde(default)]
    pub palm: Option<String>,
    /// Tip links in finger order; absent or empty: found from the palm.
    #[serde(default)]
    pub tips: Vec<TipEntry>,
    /// `m` (default) or `mm`.
    #[serde(default)]
    pub length_unit: Option<String>,
    /// Link radius, metres.
    #[serde(default)]
    pub link_radius: Option<f64>,
}

impl UrdfHandFile {
    /// The options part.
    pub fn options(&self) -> UrdfHandOptions {
        UrdfHandOptions {
            name: self.name.clone(),
            palm: self.palm.clone(),
            tips: self.tips.clone(),
            length_unit: self.length_unit.clone(),
            link_radius: self.link_radius,
        }
    }
}

/// Builds a hand from URDF text. `what` names the source in errors; relative mesh
/// paths are made absolute against `base_dir` when given.
///
/// # Errors
/// [`InputError::Grasp`] with the [`crate::error::UrdfError`] naming the link or
/// joint; [`InputError::Invalid`] for a bad `length_unit` or `link_radius`.
pub fn urdf_hand(
    text: &str,
    options: &UrdfHandOptions,
    base_dir: Option<&Path>,
    what: &str,
) -> InputResult<HandModel> {
    let opts = UrdfOptions {
        name: options.name.clone(),
        palm: options.palm.clone(),
        tips: options.tips.iter().map(TipEntry::spec).collect(),
        link_radius: options.link_radius,
    };
    let mut hand = hand_from_urdf(text, &opts).map_err(|e| InputError::Invalid {
        field: what.to_string(),
        message: e.to_string(),
    })?;
    if let Some(dir) = base_dir {
        for g in &mut hand.geometry {
            if let GeometryShape::Mesh { filename, .. } = &mut g.shape {
                *filename = resolve_mesh(filename, dir);
            }
        }
    }
    for warning in load_collision_meshes(&mut hand, base_dir, what)? {
        eprintln!("warning: {warning}");
    }
    match options.length_unit.as_deref() {
        None | Some("m") => Ok(hand),
        Some("mm") => Ok(hand.scaled(1e3, "mm")),
        Some(other) => Err(InputError::Invalid {
            field: format!("{what}: length_unit"),
            message: format!("`{other}` is not supported (m or mm)"),
        }),
    }
}

/// Loads the STL and OBJ meshes of the `<collision>` elements: each becomes the
/// convex hull of its vertices (URDF `scale` applied per axis), which the planner
/// collides with (MuJoCo, too, collides a mesh as its convex hull). A mesh is
/// found by its path (relative paths were made absolute against the URDF's
/// directory), a `file://` URI, or a `package://name/…` URI resolved through
/// `ROS_PACKAGE_PATH` (a directory `name` in one of its entries, or an entry
/// named `name`) and `AMENT_PREFIX_PATH` (`share/name` in a prefix).
///
/// A mesh that cannot be located (an unresolvable `package://` URI or other
/// scheme, a relative path in URDF text read without a directory) or that is
/// in another format (Collada `.dae`, …) is not loaded: its link collides as a
/// capsule of the link radius, and a warning naming the link and the file is
/// returned. A located STL or OBJ file that is missing, unreadable, malformed
/// or flat is an error naming the link.
///
/// # Errors
/// [`InputError::Invalid`] with field `{what}: link `…` collision mesh`.
pub fn load_collision_meshes(
    hand: &mut HandModel,
    base_dir: Option<&Path>,
    what: &str,
) -> InputResult<Vec<String>> {
    use crate::model::hand::GeometryRole;
    let mut warnings = Vec::new();
    for g in &mut hand.geometry {
        if g.role != GeometryRole::Collision {
            continue;
        }
        let GeometryShape::Mesh {
            filename,
            scale,
            hull,
        } = &mut g.shape
        else {
            continue;
        };
        let field = format!("{what}: link `{}` collision mesh `{filename}`", g.link);
        let fallback = |why: &str| format!("{field}: {why}; the link collides as a capsule");
        let Some(path) = locate_mesh(filename, base_dir) else {
            warnings.push(fallback("cannot be located"));
            continue;
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        if ext != "stl" && ext != "obj" {
            warnings.push(fallback("only STL and OBJ meshes are loaded"));
            continue;
        }
        let bad = |message: String| InputError::Invalid {
            field: field.clone(),
            message,
        };
        if !scale.iter().all(|v| v.is_finite() && *v != 0.0) {
            return Err(bad(format!(
                "scale {:?} must be finite and non-zero",
                scale.as_slice()
            )));
        }
        let bytes = std::fs::read(&path)
            .map_err(|e| bad(format!("cannot read {}: {e}", path.display())))?;
        let (vertices, _) = crate::model::object::read_mesh(&bytes, &ext)
            .map_err(|e| bad(format!("{}: {e}", path.display())))?;
        let points: Vec<nalgebra::Point3<f64>> = vertices
            .iter()
            .map(|p| nalgebra::Point3::from(p.coords.component_mul(scale)))
            .collect();
        if points
            .iter()
            .any(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return Err(bad(format!("{}: a vertex is not finite", path.display())));
        }
        let flat = || bad(format!("{}: the mesh is flat or empty", path.display()));
        let convex = (points.len() >= 4)
            .then(|| parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&points))
            .flatten()
            .ok_or_else(flat)?;
        let extent = points
            .iter()
            .map(|p| p.coords.amax())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let volume = parry3d_f64::shape::Shape::mass_properties(&convex, 1.0).mass();
        if volume.is_nan() || volume <= 1e-9 * extent.powi(3) {
            return Err(flat());
        }
        *hull = Some(std::sync::Arc::new(convex.points().to_vec()));
    }
    Ok(warnings)
}

/// The file a mesh reference names, if it can be found: see
/// [`load_collision_meshes`].
fn locate_mesh(filename: &str, base_dir: Option<&Path>) -> Option<PathBuf> {
    if let Some(p) = filename.strip_prefix("file://") {
        return Some(PathBuf::from(p));
    }
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/')?;
        let env_paths = |name: &str| -> Vec<PathBuf> {
            std::env::var_os(name)
                .map(|v| std::env::split_paths(&v).collect())
                .unwrap_or_default()
        };
        let ros1 = env_paths("ROS_PACKAGE_PATH").into_iter().flat_map(|d| {
            let named = d.file_name().is_some_and(|n| n == package);
            [Some(d.join(package)), named.then_some(d)]
                .into_iter()
                .flatten()
        });
        let ament = env_paths("AMENT_PREFIX_PATH")
            .into_iter()
            .map(|d| d.join("share").join(package));
        return ros1
            .chain(ament)
            .map(|d| d.join(inner))
            .find(|p| p.is_file());
    }
    if filename.contains("://") {
        return None;
    }
    let p = Path::new(filename);
    if p.is_absolute() {
        Some(p.to_path_buf())
    } else {
        base_dir.map(|d| d.join(p))
    }
}

/// `file://` URIs lose the scheme; relative paths are joined to `dir`; other URIs
/// (`package://`) are kept as given.
fn resolve_mesh(filename: &str, dir: &Path) -> String {
    if let Some(p) = filename.strip_prefix("file://") {
        return p.to_string();
    }
    if filename.contains("://") || Path::new(filename).is_absolute() {
        return filename.to_string();
    }
    dir.join(filename).display().to_string()
}

/// Loads a `.urdf` file with the default options (palm = root, fingers found).
///
/// # Errors
/// Unreadable file, or see [`urdf_hand`].
pub fn load_urdf_file(path: &Path) -> InputResult<HandModel> {
    let text = super::hand_file::read(path)?;
    urdf_hand(
        &text,
        &UrdfHandOptions::default(),
        path.parent(),
        &path.display().to_string(),
    )
}

/// Whether hand-file text is a URDF hand description (a map with an `urdf` key).
pub fn is_description(text: &str) -> bool {
    super::parse_yaml_or_json::<serde_json::Value>(text, "").is_ok_and(|v| v.get("urdf").is_some())
}

/// Loads a hand description file whose text is `text`, read from `path`.
///
/// # Errors
/// Parse errors with position, an unreadable URDF, or see [`urdf_hand`].
pub fn load_description(text: &str, path: &Path) -> InputResult<HandModel> {
    let what = path.display().to_string();
    let file: UrdfHandFile = super::parse_yaml_or_json(text, &what)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut urdf_path = PathBuf::from(&file.urdf);
    if urdf_path.is_relative() {
        urdf_path = dir.join(urdf_path);
    }
    let urdf = super::hand_file::read(&urdf_path)?;
    urdf_hand(
        &urdf,
        &file.options(),
        urdf_path.parent(),
        &urdf_path.display().to_string(),
    )
}
