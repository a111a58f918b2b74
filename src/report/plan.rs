//! The `graspkit plan` report: runs the planner and lists every grasp as JSON,
//! best first.

use crate::formats::{InputError, InputResult};
use crate::model::object::{GraspObject, ObjectKind};
use crate::planning::{plan, Metric, NearPart, PlannedGrasp, PlannerSettings};
use serde_json::{json, Value};

pub use crate::planning::open_configuration;

fn object_json(o: &GraspObject) -> Value {
    let t = o.pose.translation.vector;
    let r = o.pose.rotation.coords;
    let mut v = match &o.kind {
        ObjectKind::Sphere { radius } => json!({"shape": "sphere", "radius": radius}),
        ObjectKind::Cylinder { radius, height } => {
            json!({"shape": "cylinder", "radius": radius, "height": height})
        }
        ObjectKind::Box { size } => json!({"shape": "box", "size": size}),
        ObjectKind::Mesh {
            source,
            convex,
            vertices,
            triangles,
        } => json!({"shape": "mesh", "source": source, "convex": convex,
                    "vertices": vertices, "triangles": triangles}),
    };
    let c = o.center();
    v["position"] = json!([t.x, t.y, t.z]);
    v["quaternion_xyzw"] = json!([r.x, r.y, r.z, r.w]);
    v["center"] = json!([c.x, c.y, c.z]);
    v
}

fn grasp_json(g: &PlannedGrasp) -> Value {
    let t = g.hand.pose.translation.vector;
    let r = g.hand.pose.rotation.coords; // x, y, z, w
    let metrics: serde_json::Map<String, Value> = Metric::ALL
        .iter()
        .map(|m| (m.name().to_string(), json!(g.metric(*m))))
        .collect();
    json!({
        "index": g.index,
        "pose": {"translation": [t.x, t.y, t.z], "quaternion_xyzw": [r.x, r.y, r.z, r.w]},
        "q": g.hand.q.as_slice(),
        "contacts": g.hand.contacts.iter().map(|c| json!({
            "finger": c.finger,
            "link": c.link,
            "alpha": c.alpha,
            "link_point": c.link_point.coords.as_slice(),
            "object_point": c.object_point.coords.as_slice(),
            "object_normal": c.object_normal.as_slice(),
            "gap": c.gap,
        })).collect::<Vec<_>>(),
        "metrics": metrics,
        "singular_configuration": g.quality.map(|q| q.singular_configuration),
        "dropped": g.dropped,
        "near_misses": g.near_misses.iter().map(|n| match n.part {
            NearPart::Palm => json!({"part": "palm", "gap": n.gap}),
            NearPart::Link { finger, link } => {
                json!({"part": "link", "finger": finger, "link": link, "gap": n.gap})
            }
        }).collect::<Vec<_>>(),
    })
}

/// A planner run: the hand and object it used, the plan, and its JSON report.
#[derive(Debug, Clone)]
pub struct PlanRun {
    /// The hand.
    pub hand: crate::model::hand::HandModel,
    /// The object.
    pub object: GraspObject,
    /// The ranked plan.
    pub plan: crate::planning::Plan,
    /// The report (see [`plan_report`]).
    pub report: Value,
}

/// Runs the planner for a built-in or file hand and an object description, and
/// returns the report. `progress` is called once per evaluated pregrasp. The
/// settings' `tolerance` and `clearance` are millimetres, converted to the hand's
/// unit (a URDF hand's metres); the object is in the hand's unit.
///
/// # Errors
/// Unknown hand, bad object description, invalid settings.
pub fn plan_report(
    hand: &str,
    object: &str,
    settings: &PlannerSettings,
    progress: &(dyn Fn() + Sync),
) -> InputResult<Value> {
    run_plan(hand, object, settings, progress).map(|r| r.report)
}

/// [`plan_report`], keeping the hand, object and plan (for a figure).
///
/// # Errors
/// See [`plan_report`].
pub fn run_plan(
    hand: &str,
    object: &str,
    settings: &PlannerSettings,
    progress: &(dyn Fn() + Sync),
) -> InputResult<PlanRun> {
    let hand = crate::formats::hand_file::load_hand(hand, None)?;
    let object = GraspObject::from_arg(object).map_err(InputError::from)?;
    let q_open = open_configuration(&hand);
    let scaled;
    let settings = if hand.length_unit == "m" {
        scaled = settings.with_lengths_scaled(1e-3);
        &scaled
    } else {
        settings
    };
    let start = std::time::Instant::now();
    let p = plan(&hand, &object, &q_open, settings, progress).map_err(InputError::from)?;
    let elapsed = start.elapsed();
    let report = json!({
        "hand": hand.name,
        "length_unit": hand.length_unit,
        "joints": hand.joint_names().collect::<Vec<_>>(),
        "object": object_json(&object),
        "metric": p.metric.name(),
        "larger_is_better": p.metric.larger_is_better(),
        "samples": settings.samples,
        "seed": settings.seed,
        "mu": settings.mu,
        "best_index": p.best().map(|g| g.index),
        "kept": p.ranked.len(),
        "grasps": p.ranked.iter().map(grasp_json).collect::<Vec<_>>(),
        "dropped": p.dropped.iter().map(grasp_json).collect::<Vec<_>>(),
        "elapsed_ms": elapsed.as_secs_f64() * 1e3,
    });
    // A metric the planner did not compute, the reason a kept grasp was not
    // dropped, and the best of an empty plan are null.
    super::ensure_finite(
        &report,
        &super::FiniteCheck {
            nullable: &[
                "best_index",
                "grasps[].dropped",
                "grasps[].metrics",
                "grasps[].singular_configuration",
                "dropped[].metrics",
                "dropped[].singular_configuration",
            ],
            inputs: &[],
        },
    )?;
    Ok(PlanRun {
        hand,
        object,
        plan: p,
        report,
    })
}
