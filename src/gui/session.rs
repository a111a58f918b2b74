//! The page's state as the server reads it, and what the server keeps between
//! requests: the hands and meshes uploaded (and the hand of `--scenario`).
//!
//! The page holds the whole state (hand, sliders, object, grasp) and sends it with
//! every request; the server keeps only the uploads, so any request can be
//! answered from its body and the registry alone.

use crate::formats::hand_file::parse_hand;
use crate::formats::scenario::Scenario;
use crate::formats::urdf_file::{is_description, urdf_hand, UrdfHandOptions};
use crate::formats::{builtin, InputError, InputResult};
use crate::model::contact::ContactType;
use crate::model::hand::HandModel;
use crate::model::object::{GraspObject, ObjectKind};
use crate::model::synergy::Synergies;
use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// The most uploads of each kind the server keeps; an older one is forgotten.
pub const MAX_UPLOADS: usize = 16;

/// A pose: position (hand length unit) and roll, pitch, yaw (radians, the
/// rotation Rz(yaw)·Ry(pitch)·Rx(roll)).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position.
    pub position: [f64; 3],
    /// Roll, pitch, yaw.
    pub rpy: [f64; 3],
}

impl Pose {
    /// The isometry, or an error naming `field` when a value is not finite.
    ///
    /// # Errors
    /// [`InputError::Invalid`].
    pub fn isometry(&self, field: &str) -> InputResult<Isometry3<f64>> {
        if !self.position.iter().chain(&self.rpy).all(|v| v.is_finite()) {
            return Err(InputError::Invalid {
                field: field.into(),
                message: "a position or angle is not finite".into(),
            });
        }
        let [x, y, z] = self.position;
        let [r, p, w] = self.rpy;
        Ok(Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, w),
        ))
    }
}

/// The object: a primitive with its sizes, or an uploaded mesh, and its pose.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectState {
    /// `box`, `sphere`, `cylinder` or `mesh`.
    pub shape: String,
    /// Full edge lengths of a box.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Radius of a sphere or cylinder.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Full height of a cylinder.
    #[serde(default)]
    pub height: Option<f64>,
    /// Upload id of a mesh.
    #[serde(default)]
    pub mesh: Option<String>,
    /// World pose.
    pub pose: Pose,
}

/// A contact of the grasp: on a link at `alpha`, or on the palm at a point of the
/// hand frame (a loaded scenario's: the live detection finds links only), with the
/// object's inward normal there in the object's frame (it turns with the object).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(try_from = "RawGraspContact")]
pub struct GraspContact {
    /// Finger index (0 for a palm contact).
    pub finger: usize,
    /// Link index in the finger (0 for a palm contact).
    pub link: usize,
    /// Position along the link, [0, 1] (0 for a palm contact).
    pub alpha: f64,
    /// Palm contact: the point in the hand frame (hand's unit); `None` on a link.
    pub palm: Option<[f64; 3]>,
    /// Inward normal, object frame.
    pub normal: [f64; 3],
    /// Its own contact model (a loaded scenario's); absent: the state's
    /// `contact_type`.
    pub kind: Option<ContactType>,
}

/// A grasp contact as the page sends it, before the link and palm forms are told
/// apart (the scenario's forms: `finger`, `link`, `alpha`, or `palm`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGraspContact {
    finger: Option<usize>,
    link: Option<usize>,
    alpha: Option<f64>,
    palm: Option<[f64; 3]>,
    normal: [f64; 3],
    #[serde(default, rename = "type")]
    kind: Option<ContactType>,
}

impl TryFrom<RawGraspContact> for GraspContact {
    type Error = String;
    fn try_from(r: RawGraspContact) -> Result<Self, String> {
        let (finger, link, alpha) = match (r.palm, r.finger, r.link, r.alpha) {
            (Some(_), None, None, None) => (0, 0, 0.0),
            (Some(_), ..) => {
                return Err("a palm contact (`palm`) takes no `finger`, `link` or `alpha`".into())
            }
            (None, Some(f), Some(l), Some(a)) => (f, l, a),
            (None, ..) => {
                return Err(
                    "a grasp contact needs `finger`, `link` and `alpha` (a link contact) or `palm` (a palm contact)"
                        .into(),
                )
            }
        };
        Ok(GraspContact {
            finger,
            link,
            alpha,
            palm: r.palm,
            normal: r.normal,
            kind: r.kind,
        })
    }
}

impl GraspContact {
    /// The contact as the page holds it (`type` only when it has its own).
    pub fn to_json(&self) -> Value {
        let mut v = match self.palm {
            Some(p) => json!({"palm": p, "normal": self.normal}),
            None => json!({"finger": self.finger, "link": self.link, "alpha": self.alpha,
                           "normal": self.normal}),
        };
        if let Some(k) = self.kind {
            v["type"] = json!(k);
        }
        v
    }
}

/// A loaded scenario's blocks the page has no controls for, exported with the
/// grasp as they came, so that the page shows, and exports, the scenario's numbers.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KeptBlocks {
    /// The `stiffness` block.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<Value>,
    /// `delta_zr`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_zr: Option<Value>,
    /// The force block's external wrench `w`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w: Option<Value>,
    /// The force block's `k`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<Value>,
    /// The force block's `torsional_coefficient`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torsional_coefficient: Option<Value>,
    /// The force block's given contact forces `lambda` (one value per contact
    /// force component: dropped with the contacts they belong to).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<Value>,
    /// The `ferrari_canny` block (ε's cone edges).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ferrari_canny: Option<Value>,
}

impl KeptBlocks {
    /// What stays when the grasp's contacts are replaced: the blocks that do not
    /// depend on them (a contact stiffness given as a matrix, and `lambda`, do).
    pub fn without_contact_blocks(&self) -> KeptBlocks {
        let mut kept = self.clone();
        kept.lambda = None;
        if let Some(Value::Object(block)) = kept.stiffness.as_mut() {
            if block.get("contact").is_some_and(Value::is_array) {
                block.remove("contact");
            }
            if block.is_empty() {
                kept.stiffness = None;
            }
        }
        kept
    }
}

/// Force optimisation and ε settings of the page.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForceState {
    /// Friction coefficient.
    pub mu: f64,
    /// Minimum normal force.
    pub fmin: f64,
    /// Maximum contact force.
    pub fmax: f64,
}

impl Default for ForceState {
    fn default() -> Self {
        ForceState {
            mu: 0.5,
            fmin: 1.0,
            fmax: 30.0,
        }
    }
}

/// The page's state.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct State {
    /// Hand key: a built-in name, `upload:N` or `scenario`.
    pub hand: String,
    /// Number of synergies: the first columns of `synergy_matrix` when given,
    /// else of the Santello synergies (paradigmatic hand); 0 for none (the hand's
    /// default, S = I or its mimic coupling).
    #[serde(default)]
    pub synergies: usize,
    /// A loaded scenario's synergy matrix (its `synergies` matrix or file, through
    /// the hand's coupling): nq rows, one column per synergy. Absent: Santello's.
    #[serde(default)]
    pub synergy_matrix: Option<Vec<Vec<f64>>>,
    /// Joint values of the joint sliders (radians or hand length unit).
    pub q0: Vec<f64>,
    /// Synergy activations: q = q0 + S z.
    #[serde(default)]
    pub z: Vec<f64>,
    /// Wrist (hand frame) pose in the world.
    pub wrist: Pose,
    /// The object.
    pub object: ObjectState,
    /// The grasp's contacts; empty: no grasp yet.
    #[serde(default)]
    pub grasp: Vec<GraspContact>,
    /// Contact model of the grasp.
    #[serde(default = "hard_finger")]
    pub contact_type: ContactType,
    /// Force settings.
    #[serde(default)]
    pub force: ForceState,
    /// Synergy whose motion is drawn (q and q + S eᵢ overlaid), if any.
    #[serde(default)]
    pub synergy_motion: Option<usize>,
    /// A loaded scenario's blocks without controls on the page.
    #[serde(default)]
    pub kept: KeptBlocks,
}

fn hard_finger() -> ContactType {
    ContactType::HardFinger
}

/// A hand the server knows: its model and how a scenario names it.
#[derive(Debug, Clone)]
pub struct HandEntry {
    /// The model.
    pub model: Arc<HandModel>,
    /// The scenario's `hand`: a built-in name, or a file name relative to `base_dir`.
    pub scenario_hand: String,
    /// Where a scenario's relative hand file is found.
    pub base_dir: Option<PathBuf>,
    /// The Santello synergies (paradigmatic hand only).
    pub santello: Option<Arc<Synergies>>,
}

/// What the server keeps: uploaded hands and meshes, built-in hands once parsed.
#[derive(Debug)]
pub struct Registry {
    inner: Mutex<Inner>,
    /// Private folder of the uploaded hand files (a scenario names them by file name).
    upload_dir: PathBuf,
}

#[derive(Debug, Default)]
struct Inner {
    hands: BTreeMap<String, HandEntry>,
    meshes: BTreeMap<String, (Arc<GraspObject>, Value)>,
    recordings: BTreeMap<String, Arc<super::recording::Recording>>,
    configs: BTreeMap<String, crate::ros::config::NodeConfig>,
    next_id: u64,
}

/// A file name of an upload kept to its last component and to `[A-Za-z0-9._-]`.
pub fn safe_file_name(name: &str) -> String {
    let last = name.rsplit(['/', '\\']).next().unwrap_or("");
    let clean: String = last
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let clean = clean.trim_start_matches('.').to_string();
    if clean.is_empty() {
        "upload".into()
    } else {
        clean
    }
}

fn santello_of(hand: &HandModel) -> Option<Arc<Synergies>> {
    if hand.name != "paradigmatic" || hand.nq != 20 {
        return None;
    }
    builtin::synergies("santello")
        .and_then(|f| f.synergies(None))
        .ok()
        .map(Arc::new)
}

impl Registry {
    /// An empty registry whose uploaded hand files go below `upload_dir`.
    pub fn new(upload_dir: PathBuf) -> Self {
        Registry {
            inner: Mutex::new(Inner::default()),
            upload_dir,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panic in another request leaves the maps whole: keep serving.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The hand of `key`: a built-in name (parsed once), or an upload.
    ///
    /// # Errors
    /// An unknown key (listing the built-in hands).
    pub fn hand(&self, key: &str) -> InputResult<HandEntry> {
        if let Some(h) = self.lock().hands.get(key) {
            return Ok(h.clone());
        }
        if key.contains(':') || key == "scenario" {
            return Err(InputError::Invalid {
                field: "hand".into(),
                message: format!("no uploaded hand `{key}` (upload it again)"),
            });
        }
        let model = builtin::hand(key)?;
        let entry = HandEntry {
            santello: santello_of(&model),
            model: Arc::new(model),
            scenario_hand: key.to_string(),
            base_dir: None,
        };
        self.lock().hands.insert(key.to_string(), entry.clone());
        Ok(entry)
    }

    fn new_id(&self, inner: &mut Inner, kind: &str) -> String {
        inner.next_id += 1;
        format!("{kind}:{}", inner.next_id)
    }

    fn bound<T>(map: &mut BTreeMap<String, T>, prefix: &str) {
        while map.keys().filter(|k| k.starts_with(prefix)).count() >= MAX_UPLOADS {
            // Ids grow: the smallest number is the oldest.
            let oldest = map
                .keys()
                .filter(|k| k.starts_with(prefix))
                .min_by_key(|k| k[prefix.len()..].parse::<u64>().unwrap_or(0))
                .cloned();
            match oldest {
                Some(k) => {
                    map.remove(&k);
                }
                None => break,
            }
        }
    }

    /// Parses an uploaded hand (a hand file, YAML or JSON, or a `.urdf`) as the
    /// command line does, names it by `file_name` in errors, and keeps it.
    ///
    /// # Errors
    /// The parser's error; a URDF hand description (it names another file).
    pub fn upload_hand(&self, file_name: &str, bytes: &[u8]) -> InputResult<(String, HandEntry)> {
        let name = safe_file_name(file_name);
        let text = std::str::from_utf8(bytes).map_err(|e| InputError::Parse {
            what: name.clone(),
            message: format!("not UTF-8 text: {e}"),
        })?;
        let lower = name.to_ascii_lowercase();
        let model = if lower.ends_with(".urdf") {
            urdf_hand(text, &UrdfHandOptions::default(), None, &name)?
        } else if [".yaml", ".yml", ".json"]
            .iter()
            .any(|e| lower.ends_with(e))
        {
            if is_description(text) {
                return Err(InputError::Invalid {
                    field: name,
                    message: "a URDF hand description names another file: upload the .urdf itself"
                        .into(),
                });
            }
            parse_hand(text, &name)?
        } else {
            return Err(InputError::Invalid {
                field: name,
                message: "a hand is a hand file (.yaml, .yml, .json) or a .urdf".into(),
            });
        };
        let mut inner = self.lock();
        let id = self.new_id(&mut inner, "upload");
        let dir = self.upload_dir.join(id.replace(':', "-"));
        std::fs::create_dir_all(&dir)
            .and_then(|()| std::fs::write(dir.join(&name), bytes))
            .map_err(|source| InputError::Read {
                path: dir.display().to_string(),
                source,
            })?;
        let entry = HandEntry {
            santello: santello_of(&model),
            model: Arc::new(model),
            scenario_hand: name,
            base_dir: Some(dir),
        };
        Self::bound(&mut inner.hands, "upload:");
        inner.hands.insert(id.clone(), entry.clone());
        Ok((id, entry))
    }

    /// Keeps the hand of a `--scenario` file under the key `scenario`.
    ///
    /// # Errors
    /// The hand does not load.
    pub fn scenario_hand(&self, s: &Scenario) -> InputResult<HandEntry> {
        let model = crate::formats::hand_file::load_hand(&s.hand, s.base_dir.as_deref())?;
        let entry = HandEntry {
            santello: santello_of(&model),
            model: Arc::new(model),
            scenario_hand: s.hand.clone(),
            base_dir: s.base_dir.clone(),
        };
        self.lock().hands.insert("scenario".into(), entry.clone());
        Ok(entry)
    }

    /// Parses an uploaded OBJ or STL mesh as `graspkit plan --object FILE` does
    /// (triangle mesh, scale 1), and keeps it; also its triangles for the page.
    ///
    /// # Errors
    /// The mesh reader's error naming the file.
    pub fn upload_mesh(&self, file_name: &str, bytes: &[u8]) -> InputResult<(String, Value)> {
        let name = safe_file_name(file_name);
        let ext = std::path::Path::new(&name)
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        let object =
            GraspObject::mesh_from_bytes(bytes, &ext, 1.0, false, &name, Isometry3::identity())?;
        let mesh = mesh_json(&ext, bytes, &name)?;
        let mut inner = self.lock();
        let id = self.new_id(&mut inner, "mesh");
        Self::bound(&mut inner.meshes, "mesh:");
        inner
            .meshes
            .insert(id.clone(), (Arc::new(object), mesh.clone()));
        Ok((id, mesh))
    }

    /// The uploaded mesh `id` and its triangles.
    ///
    /// # Errors
    /// Unknown id.
    pub fn mesh(&self, id: &str) -> InputResult<(Arc<GraspObject>, Value)> {
        self.lock()
            .meshes
            .get(id)
            .cloned()
            .ok_or_else(|| InputError::Invalid {
                field: "object.mesh".into(),
                message: format!("no uploaded mesh `{id}` (upload it again)"),
            })
    }

    /// A new private folder below the upload folder (`kind-N`).
    ///
    /// # Errors
    /// It cannot be created.
    pub fn private_dir(&self, kind: &str) -> InputResult<PathBuf> {
        let id = {
            let mut inner = self.lock();
            self.new_id(&mut inner, kind)
        };
        let dir = self.upload_dir.join(id.replace(':', "-"));
        std::fs::create_dir_all(&dir).map_err(|source| InputError::Read {
            path: dir.display().to_string(),
            source,
        })?;
        Ok(dir)
    }

    /// Keeps a node config for the recordings to come.
    pub fn add_config(&self, c: crate::ros::config::NodeConfig) -> String {
        let mut inner = self.lock();
        let id = self.new_id(&mut inner, "config");
        Self::bound(&mut inner.configs, "config:");
        inner.configs.insert(id.clone(), c);
        id
    }

    /// The node config `id`.
    ///
    /// # Errors
    /// Unknown id.
    pub fn config(&self, id: &str) -> InputResult<crate::ros::config::NodeConfig> {
        self.lock()
            .configs
            .get(id)
            .cloned()
            .ok_or_else(|| InputError::Invalid {
                field: "config".into(),
                message: format!("no node config `{id}` (open it again)"),
            })
    }

    /// Keeps an opened recording.
    pub fn add_recording(&self, r: super::recording::Recording) -> String {
        let mut inner = self.lock();
        let id = self.new_id(&mut inner, "recording");
        Self::bound(&mut inner.recordings, "recording:");
        inner.recordings.insert(id.clone(), Arc::new(r));
        id
    }

    /// The recording `id`.
    ///
    /// # Errors
    /// Unknown id.
    pub fn recording(&self, id: &str) -> InputResult<Arc<super::recording::Recording>> {
        self.lock()
            .recordings
            .get(id)
            .cloned()
            .ok_or_else(|| InputError::Invalid {
                field: "recording".into(),
                message: format!("no open recording `{id}` (open it again)"),
            })
    }
}

/// The vertices and triangles of a mesh for the page (as the mesh reader reads
/// them: OBJ through tobj, STL through stl_io).
fn mesh_json(ext: &str, bytes: &[u8], name: &str) -> InputResult<Value> {
    // The object was built from the same bytes: read them again for the page's
    // flat arrays (the parry shape keeps no copy the page could use).
    let bad = |m: String| InputError::Invalid {
        field: format!("object mesh {name}"),
        message: m,
    };
    let (vertices, triangles): (Vec<f64>, Vec<u32>) = match ext {
        "obj" => {
            let opts = tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ignore_points: true,
                ignore_lines: true,
            };
            let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
                Err(tobj::LoadError::OpenFileFailed)
            })
            .map_err(|e| bad(format!("cannot load OBJ: {e}")))?;
            let mut v = Vec::new();
            let mut t = Vec::new();
            for m in models {
                let base = (v.len() / 3) as u32;
                v.extend(m.mesh.positions.iter().map(|&x| x as f64));
                t.extend(m.mesh.indices.iter().map(|&i| base + i));
            }
            (v, t)
        }
        _ => {
            let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
                .map_err(|e| bad(format!("cannot load STL: {e}")))?;
            let v = mesh
                .vertices
                .iter()
                .flat_map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                .collect();
            let t = mesh
                .faces
                .iter()
                .flat_map(|f| f.vertices.map(|i| i as u32))
                .collect();
            (v, t)
        }
    };
    Ok(json!({"vertices": vertices, "triangles": triangles}))
}

/// A state resolved against the registry: the hand, q, wrist, object.
pub struct Resolved {
    /// The hand.
    pub hand: HandEntry,
    /// Joint values q = q0 + S z (mimic joints following their leaders).
    pub q: DVector<f64>,
    /// The synergies of the state (first `synergies` Santello ones), if any.
    pub synergies: Option<Synergies>,
    /// Wrist pose.
    pub wrist: Isometry3<f64>,
    /// The object at its pose.
    pub object: GraspObject,
}

impl State {
    /// The state's synergies: the first `synergies` columns of `synergy_matrix`,
    /// or of the hand's Santello synergies; `None` for 0.
    ///
    /// # Errors
    /// A matrix of the wrong size or with a non-finite entry, more synergies than
    /// columns, Santello synergies of another hand than the paradigmatic one.
    fn synergies_of(&self, hand: &HandEntry) -> InputResult<Option<Synergies>> {
        let too_many = |available: usize| InputError::Invalid {
            field: "synergies".into(),
            message: format!(
                "{} synergies asked for, between 1 and {available} available",
                self.synergies
            ),
        };
        if let Some(rows) = &self.synergy_matrix {
            let nq = hand.model.nq;
            let m = crate::formats::scenario::matrix(rows, "synergy_matrix")?;
            if m.nrows() != nq {
                return Err(InputError::Invalid {
                    field: "synergy_matrix".into(),
                    message: format!(
                        "has {} rows, hand `{}` has {nq} joints",
                        m.nrows(),
                        hand.model.name
                    ),
                });
            }
            if self.synergies == 0 {
                return Ok(None);
            }
            if self.synergies > m.ncols() {
                return Err(too_many(m.ncols()));
            }
            let s = m.columns(0, self.synergies).into_owned();
            return Ok(Some(Synergies::new(
                s,
                DVector::from_column_slice(&self.q0),
            )?));
        }
        if self.synergies == 0 {
            return Ok(None);
        }
        let all = hand.santello.as_ref().ok_or_else(|| InputError::Invalid {
            field: "synergies".into(),
            message: format!(
                "the Santello synergies are defined for the 20-joint paradigmatic hand, not `{}`",
                hand.model.name
            ),
        })?;
        if self.synergies > all.nz() {
            return Err(too_many(all.nz()));
        }
        Ok(Some(all.first(self.synergies)?))
    }

    /// Resolves the state: checks sizes and values, builds q, the wrist pose and
    /// the object.
    ///
    /// # Errors
    /// Every inconsistency, naming the field.
    pub fn resolve(&self, registry: &Registry) -> InputResult<Resolved> {
        let hand = registry.hand(&self.hand)?;
        let nq = hand.model.nq;
        if self.q0.len() != nq {
            return Err(InputError::Invalid {
                field: "q0".into(),
                message: format!(
                    "hand `{}` has {nq} joints, q0 has {} values",
                    hand.model.name,
                    self.q0.len()
                ),
            });
        }
        if let Some(i) = self.q0.iter().position(|v| !v.is_finite()) {
            return Err(InputError::Invalid {
                field: format!("q0[{i}]"),
                message: "not finite".into(),
            });
        }
        let mut q = DVector::from_vec(self.q0.clone());
        let synergies = self.synergies_of(&hand)?;
        let nz = synergies.as_ref().map_or(0, Synergies::nz);
        if !self.z.is_empty() || nz > 0 {
            if self.z.len() != nz {
                return Err(InputError::Invalid {
                    field: "z".into(),
                    message: format!("has {} values, the state has {nz} synergies", self.z.len()),
                });
            }
            if let Some(i) = self.z.iter().position(|v| !v.is_finite()) {
                return Err(InputError::Invalid {
                    field: format!("z[{i}]"),
                    message: "not finite".into(),
                });
            }
        }
        if let Some(s) = &synergies {
            q += s.s() * DVector::from_column_slice(&self.z);
        }
        hand.model.apply_mimics(q.as_mut_slice());
        let wrist = self.wrist.isometry("wrist")?;
        let object = self.object.build(registry)?;
        Ok(Resolved {
            hand,
            q,
            synergies,
            wrist,
            object,
        })
    }

    /// The scenario of the state's grasp as JSON, in the hand frame (the wrist
    /// at the origin, as every scenario): `graspkit analyze` reads it.
    ///
    /// # Errors
    /// No grasp, or an inconsistent state.
    pub fn scenario_json(&self, registry: &Registry) -> InputResult<(Value, Resolved)> {
        let r = self.resolve(registry)?;
        if self.grasp.is_empty() {
            return Err(InputError::Invalid {
                field: "grasp".into(),
                message: "no grasp yet: detect contacts (close all), then grasp".into(),
            });
        }
        let hand_from_world = r.wrist.inverse();
        let center = hand_from_world * r.object.center();
        let mut normals = Vec::with_capacity(self.grasp.len());
        for (i, c) in self.grasp.iter().enumerate() {
            let n = Vector3::from(c.normal);
            if !n.iter().all(|v| v.is_finite()) || n.norm() < 1e-12 {
                return Err(InputError::Invalid {
                    field: format!("grasp[{i}].normal"),
                    message: "not a finite non-zero vector".into(),
                });
            }
            let world = r.object.pose.rotation * n.normalize();
            let h = hand_from_world.rotation * world;
            normals.push(json!([h.x, h.y, h.z]));
        }
        let mut contacts = Vec::with_capacity(self.grasp.len());
        for (i, c) in self.grasp.iter().enumerate() {
            let kind = c.kind.unwrap_or(self.contact_type);
            contacts.push(match c.palm {
                Some(p) if !p.iter().all(|v| v.is_finite()) => {
                    return Err(InputError::Invalid {
                        field: format!("grasp[{i}].palm"),
                        message: "a coordinate is not finite".into(),
                    })
                }
                Some(p) => json!({"palm": p, "type": kind}),
                None => json!({"finger": c.finger, "link": c.link, "alpha": c.alpha,
                               "type": kind}),
            });
        }
        let kept = &self.kept;
        let or = |v: &Option<Value>, default: Value| v.clone().unwrap_or(default);
        let mut s = json!({
            "name": "gui",
            "hand": r.hand.scenario_hand,
            "q": r.q.as_slice(),
            "contacts": contacts,
            "object": {"center": [center.x, center.y, center.z], "normals": normals},
            "force": {"mu": self.force.mu, "fmin": self.force.fmin, "fmax": self.force.fmax,
                      "w": or(&kept.w, json!([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))},
        });
        for (key, value) in [
            ("k", &kept.k),
            ("torsional_coefficient", &kept.torsional_coefficient),
            ("lambda", &kept.lambda),
        ] {
            if let Some(v) = value {
                s["force"][key] = v.clone();
            }
        }
        if let Some(v) = &kept.stiffness {
            s["stiffness"] = v.clone();
        }
        if let Some(v) = &kept.delta_zr {
            s["delta_zr"] = v.clone();
        }
        if let Some(v) = &kept.ferrari_canny {
            s["ferrari_canny"] = v.clone();
        }
        match (&self.synergy_matrix, &r.synergies) {
            (Some(_), Some(syn)) => {
                let rows: Vec<Vec<f64>> = syn
                    .s()
                    .row_iter()
                    .map(|row| row.iter().copied().collect())
                    .collect();
                s["synergies"] = json!({ "matrix": rows });
            }
            (None, Some(_)) => s["synergies"] = json!({"santello": self.synergies}),
            (_, None) => {}
        }
        Ok((s, r))
    }

    /// The scenario of [`State::scenario_json`], parsed as `graspkit analyze`
    /// parses its file (the same text), with the hand's folder as base.
    ///
    /// # Errors
    /// See [`State::scenario_json`].
    pub fn scenario(&self, registry: &Registry) -> InputResult<(Scenario, String, Resolved)> {
        let (json, r) = self.scenario_json(registry)?;
        let text = serde_json::to_string_pretty(&json).map_err(|e| InputError::Parse {
            what: "scenario".into(),
            message: e.to_string(),
        })?;
        let mut s = Scenario::from_json(&text)?;
        s.base_dir = r.hand.base_dir.clone();
        Ok((s, text, r))
    }
}

impl ObjectState {
    /// The object at its pose.
    ///
    /// # Errors
    /// Bad sizes, unknown shape or mesh, naming the field.
    pub fn build(&self, registry: &Registry) -> InputResult<GraspObject> {
        let pose = self.pose.isometry("object.pose")?;
        let need = |v: Option<f64>, what: &str| {
            v.ok_or_else(|| InputError::Invalid {
                field: format!("object.{what}"),
                message: format!("shape `{}` needs `{what}`", self.shape),
            })
        };
        let kind = match self.shape.as_str() {
            "box" => ObjectKind::Box {
                size: self.size.ok_or_else(|| InputError::Invalid {
                    field: "object.size".into(),
                    message: "shape `box` needs `size`".into(),
                })?,
            },
            "sphere" => ObjectKind::Sphere {
                radius: need(self.radius, "radius")?,
            },
            "cylinder" => ObjectKind::Cylinder {
                radius: need(self.radius, "radius")?,
                height: need(self.height, "height")?,
            },
            "mesh" => {
                let id = self.mesh.as_deref().ok_or_else(|| InputError::Invalid {
                    field: "object.mesh".into(),
                    message: "shape `mesh` needs the id of an uploaded mesh".into(),
                })?;
                let (object, _) = registry.mesh(id)?;
                let mut o = (*object).clone();
                o.pose = pose;
                return Ok(o);
            }
            other => {
                return Err(InputError::Invalid {
                    field: "object.shape".into(),
                    message: format!("unknown shape `{other}` (box, sphere, cylinder or mesh)"),
                })
            }
        };
        GraspObject::new(kind, pose).map_err(|e| InputError::Invalid {
            field: "object".into(),
            message: e.to_string(),
        })
    }
}

/// A point of the hand frame in the world.
pub fn to_world(wrist: &Isometry3<f64>, p: &[f64]) -> Point3<f64> {
    wrist * Point3::new(p[0], p[1], p[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(text: &str) -> Result<GraspContact, serde_json::Error> {
        serde_json::from_str(text)
    }

    #[test]
    fn a_grasp_contact_is_on_a_link_or_on_the_palm() {
        let link =
            contact(r#"{"finger": 1, "link": 2, "alpha": 0.5, "normal": [0, 0, 1]}"#).unwrap();
        assert_eq!((link.finger, link.link, link.palm), (1, 2, None));
        let palm =
            contact(r#"{"palm": [1, 2, 3], "normal": [0, 0, 1], "type": "soft_finger"}"#).unwrap();
        assert_eq!(palm.palm, Some([1.0, 2.0, 3.0]));
        assert_eq!(palm.kind, Some(ContactType::SoftFinger));
        for c in [link, palm] {
            assert_eq!(contact(&c.to_json().to_string()).unwrap(), c);
        }
        for (text, message) in [
            (
                r#"{"palm": [1, 2, 3], "link": 0, "normal": [0, 0, 1]}"#,
                "takes no",
            ),
            (r#"{"finger": 0, "alpha": 1, "normal": [0, 0, 1]}"#, "needs"),
            (
                r#"{"palm": [1, 2, 3], "normal": [0, 0, 1], "x": 1}"#,
                "unknown field",
            ),
        ] {
            let e = contact(text).unwrap_err().to_string();
            assert!(e.contains(message), "{text}: {e}");
        }
    }
}
