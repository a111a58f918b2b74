//! Recordings to scrub: an MCAP file's GraspStates, as recorded by the node or a
//! replay's `--out`, or, for a recording of inputs only, the GraspStates that
//! replay's pipeline computes from it with the node config recorded in the file.
//! A frame is one GraspState with the hand drawn at its joint positions (in the
//! GraspState's hand frame, SI as the node publishes).

use super::session::{safe_file_name, Registry};
use crate::formats::{InputError, InputResult};
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::record::decode_cdr;
use crate::record::reader::read_path;
use crate::replay::{InputMessage, ReplayOptions, ReplayTap};
use crate::ros::config::NodeConfig;
use crate::ros::msgs::{DiagnosticArray, GraspState, MarkerArray, WrenchStamped};
use crate::ros::processor::{Clock, OutputSink};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// The most GraspStates kept of one recording.
pub const MAX_FRAMES: usize = 200_000;

/// An opened recording: its GraspStates in time order and the hand to draw them.
#[derive(Debug)]
pub struct Recording {
    /// File name.
    pub name: String,
    /// The hand (SI, as the pipeline's).
    pub hand: HandModel,
    /// (log time ns, GraspState).
    pub frames: Vec<(u64, GraspState)>,
    /// Where the GraspStates came from: `recorded` or `replayed`.
    pub source: &'static str,
}

fn invalid(name: &str, message: impl Into<String>) -> InputError {
    InputError::Invalid {
        field: name.to_string(),
        message: message.into(),
    }
}

/// Collects the GraspStates a replay produces.
#[derive(Default)]
struct Collect {
    frames: Vec<(u64, GraspState)>,
}

impl OutputSink for Collect {
    fn grasp_state(&mut self, clock: &Clock, msg: &GraspState) -> Result<(), String> {
        if self.frames.len() < MAX_FRAMES {
            self.frames.push((clock.time_ns, msg.clone()));
        }
        Ok(())
    }
    fn object_wrench(&mut self, _: &Clock, _: &WrenchStamped) -> Result<(), String> {
        Ok(())
    }
    fn markers(&mut self, _: &Clock, _: &MarkerArray) -> Result<(), String> {
        Ok(())
    }
}

impl ReplayTap for Collect {
    fn input(&mut self, _: &Clock, _: &str, _: InputMessage<'_>) {}
    fn sent(&self) -> (BTreeMap<String, u64>, u64) {
        (BTreeMap::new(), 0)
    }
    fn diagnostics(&mut self, _: &Clock, _: &DiagnosticArray) {}
}

fn load(path: &Path, name: &str, config: Option<NodeConfig>) -> InputResult<Recording> {
    let record_error = |e: crate::record::RecordError| invalid(name, e.to_string());
    let cfg = match config {
        Some(c) => c,
        None => crate::replay::recorded_config(path)
            .map_err(record_error)?
            .map(|(c, _)| c)
            .ok_or_else(|| {
                invalid(
                    name,
                    "holds no node config (graspkit metadata): open its node config (YAML) first, as `graspkit replay --config` takes it",
                )
            })?,
    };
    let pipeline = cfg.build_pipeline()?;
    let hand = pipeline.hand().clone();
    let mut recorded = Vec::new();
    let mut undecodable = 0usize;
    read_path(path, |m| {
        if m.schema == GraspState::TYPE && recorded.len() < MAX_FRAMES {
            match decode_cdr::<GraspState>(m.data) {
                Ok(s) => recorded.push((m.log_time, s)),
                Err(_) => undecodable += 1,
            }
        }
    })
    .map_err(record_error)?;
    if !recorded.is_empty() {
        recorded.sort_by_key(|(t, _)| *t);
        return Ok(Recording {
            name: name.to_string(),
            hand,
            frames: recorded,
            source: "recorded",
        });
    }
    let mut collect = Collect::default();
    crate::replay::replay_with(
        path,
        &cfg,
        pipeline,
        &ReplayOptions::default(),
        &mut |_| {},
        Some(&mut collect),
    )
    .map_err(record_error)?;
    if collect.frames.is_empty() {
        return Err(invalid(
            name,
            "no GraspState recorded, and its inputs give none (no joint state of the config's topics)",
        ));
    }
    Ok(Recording {
        name: name.to_string(),
        hand,
        frames: collect.frames,
        source: "replayed",
    })
}

/// Parses an uploaded node config (YAML, as `graspkit replay --config` reads it;
/// a hand file it names must be a built-in hand, there is no folder to resolve
/// it in) and returns it.
///
/// # Errors
/// The config's parse or validation error, naming the file.
pub fn parse_config(file_name: &str, bytes: &[u8]) -> InputResult<NodeConfig> {
    let name = safe_file_name(file_name);
    let text = std::str::from_utf8(bytes).map_err(|e| InputError::Parse {
        what: name.clone(),
        message: format!("not UTF-8 text: {e}"),
    })?;
    let cfg = NodeConfig::from_yaml(text, &name)?;
    cfg.validate()?;
    Ok(cfg)
}

/// Opens an uploaded recording (written to the server's private upload folder,
/// read by the MCAP reader) with `config` (else the config recorded in it), and
/// returns its id and timeline.
///
/// # Errors
/// Not MCAP, no config or GraspState, a config that does not build.
pub fn open(
    registry: &Registry,
    file_name: &str,
    bytes: &[u8],
    config: Option<NodeConfig>,
) -> InputResult<Value> {
    let name = safe_file_name(file_name);
    if !name.to_ascii_lowercase().ends_with(".mcap") {
        return Err(invalid(&name, "a recording is an MCAP file (.mcap)"));
    }
    let dir = registry.private_dir("recording")?;
    let path = dir.join(&name);
    std::fs::write(&path, bytes).map_err(|source| InputError::Read {
        path: path.display().to_string(),
        source,
    })?;
    let loaded = load(&path, &name, config);
    let _ = std::fs::remove_dir_all(&dir);
    let r = loaded?;
    let t0 = r.frames.first().map_or(0, |f| f.0);
    let timeline: Vec<f64> = r
        .frames
        .iter()
        .map(|(t, _)| t.saturating_sub(t0) as f64 * 1e-9)
        .collect();
    let statuses: Vec<u8> = r.frames.iter().map(|(_, s)| s.status).collect();
    let hand_name = r.hand.name.clone();
    let source = r.source;
    let frames = r.frames.len();
    let id = registry.add_recording(r);
    Ok(json!({
        "id": id,
        "name": name,
        "hand": hand_name,
        "frames": frames,
        "source": source,
        "time_s": timeline,
        "status": statuses,
    }))
}

fn xyz(x: f64, y: f64, z: f64) -> Value {
    json!([x, y, z])
}

/// Frame `index` of recording `id`: the hand at its joint positions, the contacts,
/// normals, optimal forces and quality of the GraspState.
///
/// # Errors
/// Unknown id, index past the end.
pub fn frame(registry: &Registry, id: &str, index: usize) -> InputResult<Value> {
    let r = registry.recording(id)?;
    let (t, s) = r.frames.get(index).ok_or_else(|| {
        invalid(
            "index",
            format!(
                "{index} is past the last frame ({})",
                r.frames.len().saturating_sub(1)
            ),
        )
    })?;
    let hand = &r.hand;
    // Joint positions by name; joints the state does not name stay at 0.
    let mut q = vec![0.0; hand.nq];
    for (name, v) in s.joint_names.iter().zip(&s.joint_positions) {
        if let Some(j) = hand.joint_names().position(|n| n == name) {
            q[j] = *v;
        }
    }
    let mut kin = HandData::new(hand);
    forward_kinematics(hand, &mut kin, &q)?;
    let size = crate::plot::figure::hand_size(&kin);
    let links: Vec<Value> = hand
        .fingers
        .iter()
        .enumerate()
        .flat_map(|(f, finger)| {
            let kin = &kin;
            (0..finger.joints.len()).map(move |l| {
                let (a, b) = kin.link_segments[finger.first_joint + l];
                json!({"finger": f, "link": l, "a": [a.x, a.y, a.z], "b": [b.x, b.y, b.z],
                       "radius": finger.link_radius})
            })
        })
        .collect();
    let points: Vec<Value> = s
        .contact_points
        .iter()
        .map(|p| xyz(p.x, p.y, p.z))
        .collect();
    let normals: Vec<Value> = s
        .contact_normals
        .iter()
        .map(|n| xyz(n.x, n.y, n.z))
        .collect();
    let largest = s
        .contact_forces
        .iter()
        .map(|f| (f.x * f.x + f.y * f.y + f.z * f.z).sqrt())
        .fold(0.0, f64::max);
    let k = if largest > 0.0 {
        0.3 * size / largest
    } else {
        0.0
    };
    let forces: Vec<Value> = if s.forces_status == GraspState::FORCES_OPTIMAL {
        s.contact_points
            .iter()
            .zip(&s.contact_forces)
            .map(|(p, f)| {
                json!({"from": [p.x, p.y, p.z], "vector": [f.x * k, f.y * k, f.z * k],
                       "magnitude": (f.x * f.x + f.y * f.y + f.z * f.z).sqrt()})
            })
            .collect()
    } else {
        Vec::new()
    };
    let t0 = r.frames.first().map_or(0, |f| f.0);
    let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    Ok(json!({
        "index": index,
        "time_s": t.saturating_sub(t0) as f64 * 1e-9,
        "status": crate::replay::status_name(s.status),
        "status_message": s.status_message,
        "length_unit": hand.length_unit,
        "size": size,
        "hand": {"links": links, "joints": kin.origin_world.iter().map(|p| xyz(p.x, p.y, p.z)).collect::<Vec<_>>(),
                 "fingertips": kin.fingertips.iter().map(|p| xyz(p.x, p.y, p.z)).collect::<Vec<_>>()},
        "contacts": points.iter().zip(&normals).map(|(p, n)| json!({"point": p, "normal": n})).collect::<Vec<_>>(),
        "object_center": xyz(s.object_center.x, s.object_center.y, s.object_center.z),
        "forces": forces,
        "quality": {
            "min_singular_value_G": finite(s.min_singular_value_g),
            "isotropy_index": finite(s.isotropy_index),
            "manipulability_ellipsoid_volume": finite(s.manipulability_ellipsoid_volume),
            "dist_singular_configuration": finite(s.dist_singular_configuration),
            "uniformity_of_transformation": finite(s.uniformity_of_transformation),
            "ferrari_canny": finite(s.ferrari_canny),
            "friction_margin": finite(s.friction_margin),
        },
        "internal_forces_dim": s.internal_forces_dim,
        "rb_dim": s.rigid_body_motions_dim,
    }))
}
