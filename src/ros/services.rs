//! The node's request/response services, for users who analyse on demand
//! (graspit_interface's ComputeQuality, GQ-CNN's planner service):
//!
//! - `~/analyze` (`graspkit_msgs/srv/Analyze`): a joint state, a contact set and
//!   optionally a load in, the GraspState of that one analysis out, with the node's
//!   hand, its current settings and its transforms; the streaming state is left
//!   alone. A bad request is answered with status `INVALID_INPUT` and the reason.
//! - `~/plan_grasps` (`graspkit_msgs/srv/PlanGrasps`): an object (the `plan`
//!   command's syntax), samples, metric, seed in; the ranked grasps (hand pose, joint
//!   values, contacts, metrics) out. The planner runs on its own thread, so the
//!   streaming analysis goes on meanwhile; a bad request is answered with
//!   `success: false` and a message naming the field.

use super::msgs::*;
use super::NodeError;
use crate::planning::{Metric, PlannerSettings};
use ros2_client::{
    qos::History, Message, Name, Node, QosProfile, RmwRequestId, Server, ServiceMapping,
    ServiceTypeName,
};
use serde::{Deserialize, Serialize};

/// `graspkit_msgs/srv/Analyze` request.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeRequest {
    /// Joint values by name (as on `joint_states`).
    pub joint_state: JointState,
    /// The contact set (as on `grasp/contacts`).
    pub contacts: HandContactArray,
    /// Whether `wrench` is a load to balance.
    pub has_wrench: bool,
    /// The load on the object (as on `grasp/external_wrench`).
    pub wrench: WrenchStamped,
}
impl Message for AnalyzeRequest {}

/// `graspkit_msgs/srv/Analyze` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeResponse {
    /// The analysis.
    pub state: GraspState,
}
impl Message for AnalyzeResponse {}

/// `graspkit_msgs/srv/PlanGrasps` request.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanGraspsRequest {
    /// `box:X,Y,Z`, `sphere:R`, `cylinder:R,H` (m), or a mesh or object file path.
    pub object: String,
    /// Pregrasps; 0: 100.
    pub samples: u32,
    /// Ranking metric (as `graspkit plan --metric`); empty: `isotropy`.
    pub metric: String,
    /// RNG seed.
    pub seed: u64,
    /// Most grasps returned, best first; 0: every kept grasp.
    pub max_grasps: u32,
}
impl Message for PlanGraspsRequest {}

/// `graspkit_msgs/msg/PlannedGrasp`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlannedGraspMsg {
    /// Pose of the hand frame in the object frame, m.
    pub hand_pose: Pose,
    /// The hand's joints, model order.
    pub joint_names: Vec<String>,
    /// Joint values after closing, rad.
    pub joint_positions: Vec<f64>,
    /// The contacts (hard fingers, the planner's μ).
    pub contacts: Vec<HandContact>,
    /// The contact points on the object surface, object frame, m.
    pub object_points: Vec<Point>,
    /// The ranking metric's value.
    pub score: f64,
    /// σ_min(G).
    pub min_singular_value_g: f64,
    /// Grasp isotropy index.
    pub isotropy_index: f64,
    /// Manipulability ellipsoid volume.
    pub manipulability_ellipsoid_volume: f64,
    /// Distance to singular configurations.
    pub dist_singular_configuration: f64,
    /// Uniformity of transformation.
    pub uniformity_of_transformation: f64,
    /// Ferrari–Canny ε.
    pub ferrari_canny: f64,
    /// Whether `force_margin` holds a value (no feasible squeeze: false).
    pub has_force_margin: bool,
    /// Friction margin of the optimal internal forces, N.
    pub force_margin: f64,
}

/// `graspkit_msgs/srv/PlanGrasps` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanGraspsResponse {
    /// Whether the plan ran.
    pub success: bool,
    /// Why not, naming the field; or a summary.
    pub message: String,
    /// The metric ranked by.
    pub metric: String,
    /// The grasps, best first.
    pub grasps: Vec<PlannedGraspMsg>,
    /// Pregrasps dropped (too few contacts, singular).
    pub dropped: u32,
}
impl Message for PlanGraspsResponse {}

/// Most pregrasps one request may ask for.
pub const MAX_SAMPLES: u32 = 10_000;

/// The planner settings of a request, with the node's μ, force bounds, torsional
/// coefficient (m) and ε's cone edges; or why not, naming the field.
pub fn plan_settings(
    r: &PlanGraspsRequest,
    mu: f64,
    (fmin, fmax): (f64, f64),
    torsional_coefficient: f64,
    epsilon_edges: usize,
) -> Result<PlannerSettings, String> {
    let samples = if r.samples == 0 { 100 } else { r.samples };
    if samples > MAX_SAMPLES {
        return Err(format!(
            "samples: {samples} is more than the {MAX_SAMPLES} one request may ask for"
        ));
    }
    let metric = if r.metric.is_empty() {
        Metric::Isotropy
    } else {
        Metric::parse(&r.metric).ok_or_else(|| {
            let names: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
            format!(
                "metric: unknown `{}` (one of {})",
                r.metric,
                names.join(", ")
            )
        })?
    };
    // The planner's default lengths (tolerance, clearance, palm, near misses,
    // torsional coefficient) are in millimetres; the node's hands are in metres.
    let settings = PlannerSettings {
        samples: samples as usize,
        seed: r.seed,
        metric,
        mu,
        fmin,
        fmax,
        torsional_coefficient,
        epsilon_edges,
        ..PlannerSettings::default().with_lengths_scaled(1e-3)
    };
    settings.validate().map_err(|e| e.to_string())?;
    Ok(settings)
}

/// The response to a plan of `hand` around `object_arg`.
pub fn plan_response(
    hand: &crate::model::hand::HandModel,
    request: &PlanGraspsRequest,
    settings: &PlannerSettings,
) -> PlanGraspsResponse {
    let fail = |message: String| PlanGraspsResponse {
        success: false,
        message,
        metric: settings.metric.name().into(),
        ..PlanGraspsResponse::default()
    };
    let object = match crate::model::object::GraspObject::from_arg(&request.object) {
        Ok(o) => o,
        Err(e) => return fail(format!("object: {e}")),
    };
    let q_open = crate::planning::open_configuration(hand);
    let plan = match crate::planning::plan(hand, &object, &q_open, settings, &|| {}) {
        Ok(p) => p,
        Err(e) => return fail(e.to_string()),
    };
    let names: Vec<String> = hand.joint_names().map(String::from).collect();
    let take = if request.max_grasps == 0 {
        plan.ranked.len()
    } else {
        request.max_grasps as usize
    };
    let grasps: Vec<PlannedGraspMsg> = plan
        .ranked
        .iter()
        .take(take)
        .map(|g| {
            let q = g.quality.as_ref();
            let p = g.hand.pose;
            let r = p.rotation.quaternion();
            PlannedGraspMsg {
                hand_pose: Pose {
                    position: [p.translation.x, p.translation.y, p.translation.z].into(),
                    orientation: Quaternion {
                        x: r.i,
                        y: r.j,
                        z: r.k,
                        w: r.w,
                    },
                },
                joint_names: names.clone(),
                joint_positions: g.hand.q.iter().copied().collect(),
                contacts: g
                    .hand
                    .contacts
                    .iter()
                    .map(|c| HandContact {
                        finger: hand.fingers[c.finger].name.clone(),
                        link: c.link as u32,
                        alpha: c.alpha,
                        kind: HandContact::HARD_FINGER,
                        friction: settings.mu,
                    })
                    .collect(),
                object_points: g
                    .hand
                    .contacts
                    .iter()
                    .map(|c| [c.object_point.x, c.object_point.y, c.object_point.z].into())
                    .collect(),
                score: g.metric(plan.metric).unwrap_or(0.0),
                min_singular_value_g: q.map_or(0.0, |q| q.min_singular_value_g),
                isotropy_index: q.map_or(0.0, |q| q.isotropy_index),
                manipulability_ellipsoid_volume: q
                    .map_or(0.0, |q| q.manipulability_ellipsoid_volume),
                dist_singular_configuration: q.map_or(0.0, |q| q.dist_singular_configuration),
                uniformity_of_transformation: q.map_or(0.0, |q| q.uniformity_of_transformation),
                ferrari_canny: g.epsilon.unwrap_or(0.0),
                has_force_margin: g.force_margin.is_some(),
                force_margin: g.force_margin.unwrap_or(0.0),
            }
        })
        .collect();
    PlanGraspsResponse {
        success: true,
        message: format!(
            "{} of {} pregrasps kept, ranked by {}",
            plan.ranked.len(),
            settings.samples,
            plan.metric.name()
        ),
        metric: plan.metric.name().into(),
        grasps,
        dropped: plan.dropped.len() as u32,
    }
}

/// The two servers.
pub(crate) struct Services {
    pub(crate) analyze: Server<AnalyzeRequest, AnalyzeResponse>,
    pub(crate) plan: Server<PlanGraspsRequest, PlanGraspsResponse>,
}

/// A request to one of them.
pub(crate) enum ServiceRequest {
    Analyze(RmwRequestId, Box<AnalyzeRequest>),
    Plan(RmwRequestId, PlanGraspsRequest),
}

impl Services {
    /// Creates `~/analyze` and `~/plan_grasps` under `node`'s name.
    pub(crate) fn create(node: &mut Node) -> Result<Self, NodeError> {
        use super::ros_err;
        let fqn = node.fully_qualified_name();
        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
        let name = |s: &str| {
            Name::new(&fqn, s).map_err(|e| NodeError::Name {
                name: format!("{fqn}/{s}"),
                reason: format!("{e:?}"),
            })
        };
        Ok(Services {
            analyze: node
                .create_server(
                    ServiceMapping::Enhanced,
                    &name("analyze")?,
                    &ServiceTypeName::new("graspkit_msgs", "Analyze"),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(ros_err)?,
            plan: node
                .create_server(
                    ServiceMapping::Enhanced,
                    &name("plan_grasps")?,
                    &ServiceTypeName::new("graspkit_msgs", "PlanGrasps"),
                    qos.clone(),
                    qos,
                )
                .map_err(ros_err)?,
        })
    }

    /// The requests to both, as they arrive (undecodable ones are logged and
    /// dropped: the caller times out).
    pub(crate) fn requests(&self) -> impl futures::stream::FusedStream<Item = ServiceRequest> + '_ {
        use futures::StreamExt;
        let log = |what: &str, e: &dyn std::fmt::Debug| {
            crate::ros::log::warn(&format!("{what} request: {e:?}"));
        };
        futures::stream::select(
            self.analyze
                .receive_request_stream()
                .filter_map(move |r| {
                    futures::future::ready(match r {
                        Ok((id, req)) => Some(ServiceRequest::Analyze(id, Box::new(req))),
                        Err(e) => {
                            log("analyze", &e);
                            None
                        }
                    })
                })
                .boxed_local(),
            self.plan
                .receive_request_stream()
                .filter_map(move |r| {
                    futures::future::ready(match r {
                        Ok((id, req)) => Some(ServiceRequest::Plan(id, req)),
                        Err(e) => {
                            log("plan_grasps", &e);
                            None
                        }
                    })
                })
                .boxed_local(),
        )
        .fuse()
    }
}
