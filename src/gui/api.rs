//! The answers of the GUI's JSON API: a state (or an upload) in, JSON out. Every
//! number the page shows comes from here, computed by the library: the
//! geometry of the 3-D view (forward kinematics, the planner's link capsules and
//! contact detection, the object), the analysis (`report::analyze` of the
//! state's scenario, the report `graspkit analyze` prints for the exported
//! file), the optimal forces (`report::optimize`), the closing of the hand (the
//! planner's).

use super::session::{GraspContact, Registry, Resolved, State};
use crate::formats::{InputError, InputResult};
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::object::{GraspObject, ObjectKind};
use crate::planning::{close_hand, detect_contacts, open_configuration, Metric, PlannerSettings};
use crate::report::optimize::{optimize, OptimizeOptions};
use nalgebra::{DMatrix, Isometry3, Matrix3, Point3, Vector3};
use serde_json::{json, Value};

fn p3(p: &Point3<f64>) -> Value {
    json!([p.x, p.y, p.z])
}

fn v3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn pose_json(pose: &Isometry3<f64>) -> Value {
    let t = pose.translation.vector;
    let r = pose.rotation.coords;
    json!({"position": [t.x, t.y, t.z], "quaternion_xyzw": [r.x, r.y, r.z, r.w]})
}

/// The planner's settings for a hand: defaults, lengths in the hand's unit.
pub fn planner_settings(hand: &HandModel, state: &State) -> PlannerSettings {
    let s = PlannerSettings {
        contact: state.contact_type,
        mu: state.force.mu,
        fmin: state.force.fmin,
        fmax: state.force.fmax,
        ..PlannerSettings::default()
    };
    if hand.length_unit == "m" {
        s.with_lengths_scaled(1e-3)
    } else {
        s
    }
}

/// The built-in hands.
pub fn hands() -> Value {
    json!({"builtin": crate::formats::builtin::hand_names()})
}

/// What the page needs to know of a hand: its joints (sliders), synergies, and
/// a starting state (open hand at the origin, a box at its grasp centre).
///
/// # Errors
/// Unknown hand.
pub fn hand_info(registry: &Registry, key: &str) -> InputResult<Value> {
    let entry = registry.hand(key)?;
    let hand = &entry.model;
    let joints: Vec<Value> = (0..hand.nq)
        .map(|j| {
            let joint = hand.joint(j);
            let (f, l) = hand.joint_index[j];
            json!({
                "name": joint.name,
                "finger": f,
                "link": l,
                "lower": joint.limits.0,
                "upper": joint.limits.1,
                "prismatic": matches!(joint.kind, crate::model::hand::JointKind::Prismatic),
                "mimic": hand.mimic_of(j).is_some(),
            })
        })
        .collect();
    // The starting posture: the Santello mean posture where the hand has it (a
    // pre-shape with the thumb opposed), else the planner's open configuration;
    // the object a box at the fingertips' centroid, its side 1.6 times the
    // nearest fingertip's distance from there, so that closing wraps it.
    let q_start: Vec<f64> = match &entry.santello {
        Some(s) => s.q0.as_slice().to_vec(),
        None => open_configuration(hand),
    };
    let mut kin = HandData::new(hand);
    forward_kinematics(hand, &mut kin, &q_start)?;
    let n = kin.fingertips.len().max(1) as f64;
    let center = Point3::from(
        kin.fingertips
            .iter()
            .map(|p| p.coords)
            .sum::<Vector3<f64>>()
            / n,
    );
    let nearest = kin
        .fingertips
        .iter()
        .map(|p| (p - center).norm())
        .fold(f64::INFINITY, f64::min);
    let size = crate::plot::figure::hand_size(&kin);
    let side = if nearest.is_finite() && nearest > 1e-3 * size {
        1.6 * nearest
    } else {
        0.3 * size
    };
    let santello = entry.santello.as_ref().map_or(0, |s| s.nz());
    let synergies = santello.min(4);
    Ok(json!({
        "key": key,
        "name": hand.name,
        "length_unit": hand.length_unit,
        "nq": hand.nq,
        "fingers": hand.fingers.iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
        "joints": joints,
        "santello": santello,
        "size": size,
        "state": {
            "hand": key,
            "synergies": synergies,
            "q0": q_start,
            "z": vec![0.0; synergies],
            "wrist": {"position": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
            "object": {"shape": "box", "size": [side, side, side],
                       "pose": {"position": [center.x, center.y, center.z], "rpy": [0.0, 0.0, 0.0]}},
            "grasp": [],
            "contact_type": "hard_finger",
            "force": {"mu": 0.5, "fmin": 1.0, "fmax": 30.0},
        },
    }))
}

fn object_json(o: &GraspObject) -> Value {
    let mut v = match &o.kind {
        ObjectKind::Sphere { radius } => json!({"shape": "sphere", "radius": radius}),
        ObjectKind::Cylinder { radius, height } => {
            json!({"shape": "cylinder", "radius": radius, "height": height})
        }
        ObjectKind::Box { size } => json!({"shape": "box", "size": size}),
        ObjectKind::Mesh { source, .. } => json!({"shape": "mesh", "source": source}),
    };
    v["pose"] = pose_json(&o.pose);
    v["center"] = p3(&o.center());
    v
}

fn links_json(hand: &HandModel, kin: &HandData) -> Value {
    let mut out = Vec::new();
    for (f, finger) in hand.fingers.iter().enumerate() {
        for l in 0..finger.joints.len() {
            let (a, b) = kin.link_segments[finger.first_joint + l];
            out.push(json!({"finger": f, "link": l, "a": p3(&a), "b": p3(&b),
                            "radius": finger.link_radius}));
        }
    }
    Value::Array(out)
}

/// The hand drawn: links (capsules of the planner), joints, fingertips, palm.
fn hand_geometry(hand: &HandModel, kin: &HandData) -> Value {
    let palm: Vec<Value> = hand
        .fingers
        .iter()
        .map(|f| {
            let b = f.hand_from_base;
            p3(&(kin.world_from_hand * Point3::new(b[(0, 3)], b[(1, 3)], b[(2, 3)])))
        })
        .collect();
    json!({
        "links": links_json(hand, kin),
        "joints": kin.origin_world.iter().map(p3).collect::<Vec<_>>(),
        "fingertips": kin.fingertips.iter().map(p3).collect::<Vec<_>>(),
        "palm": palm,
        "wrist": pose_json(&kin.world_from_hand),
    })
}

/// The live contacts of the posed hand with the object (the planner's detection).
fn live_contacts(
    r: &Resolved,
    kin: &HandData,
    state: &State,
) -> Vec<crate::planning::DetectedContact> {
    let settings = planner_settings(&r.hand.model, state);
    detect_contacts(&r.hand.model, kin, &r.object, settings.tolerance)
}

/// Semi-axes of {M x : ‖x‖ ≤ 1} for a 3 × n map (columns: directions × lengths).
fn ellipsoid_axes(m: &DMatrix<f64>) -> (Matrix3<f64>, Vec<f64>) {
    let svd = m.clone().svd(true, false);
    let mut axes = Matrix3::zeros();
    let semi: Vec<f64> = svd.singular_values.iter().copied().collect();
    if let Some(u) = &svd.u {
        for (k, s) in semi.iter().enumerate().take(3) {
            axes.set_column(k, &(u.column(k) * *s));
        }
    }
    (axes, semi)
}

fn matrix_of(v: &Value) -> Option<DMatrix<f64>> {
    let rows = v.as_array()?;
    let cols = rows.first()?.as_array()?.len();
    let mut data = Vec::with_capacity(rows.len() * cols);
    for r in rows {
        let r = r.as_array()?;
        if r.len() != cols {
            return None;
        }
        for x in r {
            data.push(x.as_f64()?);
        }
    }
    Some(DMatrix::from_row_slice(rows.len(), cols, &data))
}

fn vec3_of(v: &Value) -> Option<Vector3<f64>> {
    let a = v.as_array()?;
    Some(Vector3::new(
        a.first()?.as_f64()?,
        a.get(1)?.as_f64()?,
        a.get(2)?.as_f64()?,
    ))
}

/// The value of a planner metric in an analysis (`force_margin` from the
/// optimisation).
fn metric_value(metric: Metric, report: &Value, forces: &Value) -> Value {
    let q = &report["quality"];
    match metric {
        Metric::MinSingularValue => q["min_singular_value_G"].clone(),
        Metric::Isotropy => q["isotropy_index"].clone(),
        Metric::EllipsoidVolume => q["manipulability_ellipsoid_volume"].clone(),
        Metric::DistSingular => q["dist_singular_configuration"].clone(),
        Metric::Uniformity => q["uniformity_of_transformation"].clone(),
        Metric::Epsilon => report["ferrari_canny"]["epsilon"].clone(),
        Metric::ForceMargin => forces["friction_margin"].clone(),
    }
}

/// The analysis of the state's grasp: `graspkit analyze`'s report of the exported
/// scenario, the optimal forces, and what the view draws of them (world frame).
fn analysis(state: &State, registry: &Registry, size: f64) -> InputResult<Value> {
    let (scenario, _, r) = state.scenario(registry)?;
    let report = crate::report::analyze::analyze(&scenario)?;
    let options = OptimizeOptions {
        resolve: false,
        ..OptimizeOptions::default()
    };
    let forces = optimize(&scenario, &options)
        .unwrap_or_else(|e| json!({"status": "error", "error": e.to_string()}));
    let w = r.wrist;
    let points: Vec<Point3<f64>> = report["contact_points"]
        .as_array()
        .map(|a| a.iter().filter_map(vec3_of).map(Point3::from).collect())
        .unwrap_or_default();
    let normals: Vec<Vector3<f64>> = report["contact_normals"]
        .as_array()
        .map(|a| a.iter().filter_map(vec3_of).collect())
        .unwrap_or_default();
    let mut draw = json!({
        "contacts": points.iter().zip(&normals).map(|(p, n)| json!({
            "point": p3(&(w * p)), "normal": v3(&(w.rotation * n))
        })).collect::<Vec<_>>(),
        "mu": state.force.mu,
    });
    // Optimal forces: normal force along the inward normal plus the tangential part.
    if let Some(cs) = forces["contacts"].as_array() {
        let f: Vec<Vector3<f64>> = cs
            .iter()
            .zip(&normals)
            .map(|(c, n)| {
                let fn_ = c["normal_force"].as_f64().unwrap_or(0.0);
                let ft = vec3_of(&c["tangential_force"]).unwrap_or_default();
                w.rotation * (n * fn_ + ft)
            })
            .collect();
        let largest = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let k = if largest > 0.0 {
            0.3 * size / largest
        } else {
            0.0
        };
        draw["forces"] = json!(points
            .iter()
            .zip(&f)
            .map(|(p, v)| json!({"from": p3(&(w * p)), "vector": v3(&(v * k)), "magnitude": v.norm()}))
            .collect::<Vec<_>>());
    }
    if let Some(u) = matrix_of(&report["kin_manipulability_u_directions"]) {
        if u.nrows() == 6 {
            let center = w * Point3::from(vec3_of(&report["object_center"]).unwrap_or_default());
            let mut ellipsoids = Vec::new();
            for (rows, scale, name) in [(0, 0.25, "translation"), (3, 0.2, "rotation")] {
                let (axes, semi) = ellipsoid_axes(&u.rows(rows, 3).into_owned());
                let largest = semi.iter().copied().fold(0.0, f64::max);
                if largest > 0.0 {
                    let k = scale * size / largest;
                    let axes = w.rotation.to_rotation_matrix().matrix() * axes * k;
                    ellipsoids.push(json!({
                        "kind": name, "center": p3(&center),
                        "axes": (0..3).map(|c| v3(&axes.column(c).into_owned())).collect::<Vec<_>>(),
                        "semi_axes": semi,
                    }));
                }
            }
            draw["ellipsoids"] = Value::Array(ellipsoids);
        }
    }
    let metrics: serde_json::Map<String, Value> = Metric::ALL
        .iter()
        .map(|m| (m.name().to_string(), metric_value(*m, &report, &forces)))
        .collect();
    Ok(json!({
        "metrics": metrics,
        "larger_is_better": Metric::ALL
            .iter()
            .map(|m| (m.name().to_string(), json!(m.larger_is_better())))
            .collect::<serde_json::Map<_, _>>(),
        "force_closure": report["ferrari_canny"]["force_closure"],
        "internal_forces_dim": report["internal_forces_dim"],
        "rb_dim": report["rb_dim"],
        "grasp_analysis": report["grasp_analysis"],
        "G": report["G"],
        "quality": report["quality"],
        "ferrari_canny": report["ferrari_canny"],
        "kin_manipulability_eigenvalues": report["kin_manipulability_eigenvalues"],
        "forces": {
            "status": forces["status"],
            "error": forces.get("error").cloned().unwrap_or(Value::Null),
            "friction_margin": forces["friction_margin"],
            "contacts": forces["contacts"],
        },
        "draw": draw,
    }))
}

/// Geometry, live contacts and (when the state has a grasp) the analysis of a
/// state: the answer to every slider move.
///
/// # Errors
/// An inconsistent state (the analysis' own errors, as a singular grasp, are
/// part of the answer).
pub fn update(registry: &Registry, state: &State) -> InputResult<Value> {
    let start = std::time::Instant::now();
    let r = state.resolve(registry)?;
    let hand = &r.hand.model;
    let mut kin = HandData::new(hand);
    kin.world_from_hand = r.wrist;
    forward_kinematics(hand, &mut kin, r.q.as_slice())?;
    let size = crate::plot::figure::hand_size(&kin);
    let live: Vec<Value> = live_contacts(&r, &kin, state)
        .iter()
        .map(|c| {
            json!({"finger": c.finger, "link": c.link, "alpha": c.alpha,
                   "point": p3(&c.object_point), "normal": v3(&c.object_normal), "gap": c.gap})
        })
        .collect();
    let mut out = json!({
        "q": r.q.as_slice(),
        "size": size,
        "length_unit": hand.length_unit,
        "hand": hand_geometry(hand, &kin),
        "object": object_json(&r.object),
        "live_contacts": live,
    });
    if let (Some(i), Some(s)) = (state.synergy_motion, &r.synergies) {
        if i < s.nz() {
            let mut q1 = r.q.clone() + s.s().column(i);
            hand.apply_mimics(q1.as_mut_slice());
            let mut kin1 = HandData::new(hand);
            kin1.world_from_hand = r.wrist;
            forward_kinematics(hand, &mut kin1, q1.as_slice())?;
            out["synergy_motion"] = json!({"synergy": i, "links": links_json(hand, &kin1)});
        }
    }
    if !state.grasp.is_empty() {
        out["analysis"] = match analysis(state, registry, size) {
            Ok(a) => a,
            Err(e) => json!({"error": e.to_string()}),
        };
    }
    out["server_ms"] = json!(start.elapsed().as_secs_f64() * 1e3);
    Ok(out)
}

/// "Close all": the planner closes every active joint from the state's posture
/// until its links touch the object. Returns the closed joint values as the new
/// joint sliders (synergy sliders at 0) and the contacts found.
///
/// # Errors
/// An inconsistent state; a hand with no active joint.
pub fn close(registry: &Registry, state: &State) -> InputResult<Value> {
    let r = state.resolve(registry)?;
    let hand = &r.hand.model;
    let settings = planner_settings(hand, state);
    let closed = close_hand(hand, &r.object, r.wrist, r.q.as_slice(), &settings)?;
    Ok(json!({
        "q0": closed.q.as_slice(),
        "z": vec![0.0; state.z.len()],
        "contacts": closed.contacts.len(),
    }))
}

/// "Grasp": the contacts detected at the state's posture become the grasp (the
/// object's inward normals there, in the object's frame), followed by the palm
/// contacts of the state's grasp (a loaded scenario's: the detection finds links
/// only), kept as they are.
///
/// # Errors
/// An inconsistent state; no contact detected.
pub fn grasp(registry: &Registry, state: &State) -> InputResult<Value> {
    let r = state.resolve(registry)?;
    let hand = &r.hand.model;
    let mut kin = HandData::new(hand);
    kin.world_from_hand = r.wrist;
    forward_kinematics(hand, &mut kin, r.q.as_slice())?;
    let found = live_contacts(&r, &kin, state);
    if found.is_empty() {
        return Err(InputError::Invalid {
            field: "grasp".into(),
            message: "no link touches the object: move the hand onto it or close all".into(),
        });
    }
    let object_from_world = r.object.pose.rotation.inverse();
    let contacts: Vec<GraspContact> = found
        .iter()
        .map(|c| {
            let n = object_from_world * (-c.object_normal);
            GraspContact {
                finger: c.finger,
                link: c.link,
                alpha: c.alpha,
                palm: None,
                normal: [n.x, n.y, n.z],
                kind: None,
            }
        })
        .chain(state.grasp.iter().filter(|c| c.palm.is_some()).copied())
        .collect();
    Ok(json!({
        "grasp": contacts.iter().map(GraspContact::to_json).collect::<Vec<_>>(),
        "kept": state.kept.without_contact_blocks(),
    }))
}

/// The exported scenario's text (what `graspkit analyze` reads).
///
/// # Errors
/// No grasp, or an inconsistent state.
pub fn scenario_text(registry: &Registry, state: &State) -> InputResult<String> {
    state.scenario(registry).map(|(_, text, _)| text + "\n")
}

/// The figure of the state's grasp, drawn by the `plot` module (the four views,
/// hand, contacts, cones, optimal forces, object) as SVG or PNG.
///
/// # Errors
/// No grasp, an inconsistent state, a failed drawing.
pub fn figure(registry: &Registry, state: &State, png: bool) -> InputResult<Vec<u8>> {
    use crate::plot::{ImageFormat, PlotOptions, Show, View};
    let (scenario, _, r) = state.scenario(registry)?;
    // The scenario is in the hand's frame: the object keeps its rotation there.
    let mut posed = r.object.clone();
    posed.pose = r.wrist.inverse() * r.object.pose;
    let opts = PlotOptions {
        views: View::ALL.to_vec(),
        show: vec![
            Show::Hand,
            Show::Contacts,
            Show::Cones,
            Show::Forces,
            Show::Object,
        ],
        posed_object: Some(posed),
        ..PlotOptions::default()
    };
    let figure = crate::plot::figure::scenario_figure(&scenario, &opts).map_err(|e| {
        InputError::Invalid {
            field: "figure".into(),
            message: e.to_string(),
        }
    })?;
    let format = if png {
        ImageFormat::Png
    } else {
        ImageFormat::Svg
    };
    figure.render(format).map_err(|e| InputError::Invalid {
        field: "figure".into(),
        message: e.to_string(),
    })
}
