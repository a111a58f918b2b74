//! The node's parameter services and `/parameter_events`, served from its
//! [`RuntimeParams`]: `get_parameters`, `get_parameter_types`, `set_parameters`,
//! `set_parameters_atomically`, `list_parameters` and `describe_parameters` under the
//! node's name, as rclcpp serves them (what `ros2 param` and rqt call).
//!
//! The answers are computed here without ROS ([`ParamStore`]): a value is accepted
//! by [`RuntimeParams::check`] against the values as they are (and, in a request of
//! several, after the ones accepted before it); an atomic request is accepted whole
//! or not at all. Descriptions and ranges come from [`PARAMETERS`] and the rules of
//! the values ([`range`]). The node's loop applies the accepted changes
//! between messages, publishes one `ParameterEvent` per request and records it.

use super::params::{range, ParamChange, ParameterEvent, RuntimeParams, PARAMETERS};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    qos::History, Name, Node, ParameterValue, Publisher, QosProfile, RmwRequestId, Server,
    ServiceMapping, ServiceTypeName,
};

/// The parameter values of the node, and the answers to the parameter services.
#[derive(Debug, Clone)]
pub struct ParamStore {
    /// The current values.
    pub params: RuntimeParams,
}

/// A `ParameterValue` of type NOT_SET: the answer for a name the node does not have.
fn not_set() -> raw::ParameterValue {
    ParameterValue::NotSet.into()
}

impl ParamStore {
    fn value(&self, name: &str) -> Option<ParameterValue> {
        self.params
            .declared()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }

    /// `GetParameters`: the values, NOT_SET for unknown names.
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| {
                self.value(n)
                    .map_or_else(not_set, raw::ParameterValue::from)
            })
            .collect()
    }

    /// `GetParameterTypes`: the types, NOT_SET (0) for unknown names.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                self.value(n).map_or(raw::ParameterType::NOT_SET, |v| {
                    ParameterValue::to_parameter_type_raw(&v)
                })
            })
            .collect()
    }

    /// `ListParameters` as rclcpp answers it: the names under one of `prefixes`
    /// (all without prefixes) at most `depth` levels below it (0: any depth), and
    /// the prefixes (names without their last component) of those listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within = |rest: &str| depth == 0 || (rest.matches('.').count() as u64) < depth;
        let mut result = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for (name, _) in self.params.declared() {
            let listed = if prefixes.is_empty() {
                within(name)
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(within)
                })
            };
            if listed {
                result.names.push(name.to_string());
                if let Some((prefix, _)) = name.rsplit_once('.') {
                    if !result.prefixes.iter().any(|p| p == prefix) {
                        result.prefixes.push(prefix.to_string());
                    }
                }
            }
        }
        result
    }

    /// `DescribeParameters`: name, type, description, the constraint in words and
    /// the numeric range of each; an unknown name gets type NOT_SET and says so.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|name| {
                let info = PARAMETERS.iter().find(|(n, _)| n == name);
                let ptype = self.types(std::slice::from_ref(name))[0];
                let (description, constraints) = match info {
                    Some((_, text)) => match text.split_once(" (") {
                        Some((d, c)) => (d.to_string(), c.trim_end_matches(')').to_string()),
                        None => (text.to_string(), String::new()),
                    },
                    None => ("not a parameter of graspkit".to_string(), String::new()),
                };
                let (floating_point_range, integer_range) = match range(name) {
                    Some(super::params::Range::Float(from, to)) => (
                        vec![raw::FloatingPointRange {
                            from_value: from,
                            to_value: to,
                            step: 0.0,
                        }],
                        Vec::new(),
                    ),
                    Some(super::params::Range::Integer(from, to)) => (
                        Vec::new(),
                        vec![raw::IntegerRange {
                            from_value: from,
                            to_value: to,
                            step: 1,
                        }],
                    ),
                    None => (Vec::new(), Vec::new()),
                };
                raw::ParameterDescriptor {
                    name: name.clone(),
                    r#type: ptype,
                    description,
                    additional_constraints: constraints,
                    read_only: info.is_none(),
                    dynamic_typing: false,
                    floating_point_range,
                    integer_range,
                }
            })
            .collect()
    }

    /// `SetParameters`: each value checked against the values as they are after
    /// the ones accepted before it in `request`; the results in request order and
    /// the accepted changes that change something (applied to `self`).
    pub fn set(
        &mut self,
        request: &[raw::Parameter],
    ) -> (Vec<raw::SetParametersResult>, Vec<ParamChange>) {
        let mut results = Vec::with_capacity(request.len());
        let mut changes = Vec::new();
        for p in request {
            let value = ParameterValue::from(p.value.clone());
            match self.params.check(&p.name, &value) {
                Ok(c) => {
                    if self.params.apply(&c) {
                        changes.push(c);
                    }
                    results.push(raw::SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    });
                }
                Err(reason) => results.push(raw::SetParametersResult {
                    successful: false,
                    reason,
                }),
            }
        }
        (results, changes)
    }

    /// `SetParametersAtomically`: every value accepted (in order, as [`Self::set`])
    /// or none applied, with the first refusal as the reason.
    pub fn set_atomically(
        &mut self,
        request: &[raw::Parameter],
    ) -> (raw::SetParametersResult, Vec<ParamChange>) {
        let mut trial = self.clone();
        let (results, changes) = trial.set(request);
        match results.into_iter().find(|r| !r.successful) {
            Some(refused) => (refused, Vec::new()),
            None => {
                *self = trial;
                (
                    raw::SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    },
                    changes,
                )
            }
        }
    }
}

/// A request to one of the parameter services.
pub(crate) enum ParamRequest {
    Get(RmwRequestId, GetParametersRequest),
    Types(RmwRequestId, GetParameterTypesRequest),
    Set(RmwRequestId, SetParametersRequest),
    SetAtomically(RmwRequestId, SetParametersRequest),
    List(RmwRequestId, ListParametersRequest),
    Describe(RmwRequestId, DescribeParametersRequest),
}

/// The six parameter services of the node and its `/parameter_events` publisher.
pub(crate) struct ParamServer {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    events: Publisher<ParameterEvent>,
}

impl ParamServer {
    /// Creates the services under `node`'s fully qualified name and the publisher
    /// of `/parameter_events` (reliable, the last 1000, as rclcpp's).
    pub(crate) fn create(node: &mut Node) -> Result<Self, super::NodeError> {
        use super::ros_err;
        let fqn = node.fully_qualified_name();
        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
        macro_rules! server {
            ($service:literal) => {{
                let name = Name::new(&fqn, $service).map_err(|e| super::NodeError::Name {
                    name: format!("{fqn}/{}", $service),
                    reason: format!("{e:?}"),
                })?;
                let ty = ServiceTypeName::new("rcl_interfaces", &snake_to_camel($service));
                node.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ty,
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(ros_err)?
            }};
        }
        let events_topic = node
            .create_topic(
                &Name::parse(super::params::PARAMETER_EVENTS_TOPIC).map_err(ros_err)?,
                ros2_client::MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
                &QosProfile::publisher_default().history(History::KeepLast { depth: 1000 }),
            )
            .map_err(ros_err)?;
        Ok(ParamServer {
            get: server!("get_parameters"),
            types: server!("get_parameter_types"),
            set: server!("set_parameters"),
            set_atomically: server!("set_parameters_atomically"),
            list: server!("list_parameters"),
            describe: server!("describe_parameters"),
            events: node
                .create_publisher(&events_topic, None)
                .map_err(ros_err)?,
        })
    }

    /// The requests to every service, as they arrive (undecodable ones are logged
    /// and dropped: the caller times out, as with rclcpp).
    pub(crate) fn requests(&self) -> impl futures::stream::FusedStream<Item = ParamRequest> + '_ {
        use futures::StreamExt;
        fn ok<R, E: std::fmt::Debug>(
            what: &'static str,
            f: fn(RmwRequestId, R) -> ParamRequest,
        ) -> impl FnMut(Result<(RmwRequestId, R), E>) -> futures::future::Ready<Option<ParamRequest>>
        {
            move |r| {
                futures::future::ready(match r {
                    Ok((id, req)) => Some(f(id, req)),
                    Err(e) => {
                        crate::ros::log::warn(&format!("{what} request: {e:?}"));
                        None
                    }
                })
            }
        }
        futures::stream::select_all([
            self.get
                .receive_request_stream()
                .filter_map(ok("GetParameters", ParamRequest::Get))
                .boxed_local(),
            self.types
                .receive_request_stream()
                .filter_map(ok("GetParameterTypes", ParamRequest::Types))
                .boxed_local(),
            self.set
                .receive_request_stream()
                .filter_map(ok("SetParameters", ParamRequest::Set))
                .boxed_local(),
            self.set_atomically
                .receive_request_stream()
                .filter_map(ok("SetParametersAtomically", ParamRequest::SetAtomically))
                .boxed_local(),
            self.list
                .receive_request_stream()
                .filter_map(ok("ListParameters", ParamRequest::List))
                .boxed_local(),
            self.describe
                .receive_request_stream()
                .filter_map(ok("DescribeParameters", ParamRequest::Describe))
                .boxed_local(),
        ])
        .fuse()
    }

    /// Answers `request` from `store`; the changes an accepted set request made
    /// (applied to `store`), for the node to apply, record and announce.
    pub(crate) fn answer(&self, store: &mut ParamStore, request: ParamRequest) -> Vec<ParamChange> {
        let sent = match request {
            ParamRequest::Get(id, r) => self.get.send_response(
                id,
                GetParametersResponse {
                    values: store.get(&r.names),
                },
            ),
            ParamRequest::Types(id, r) => self.types.send_response(
                id,
                GetParameterTypesResponse {
                    values: store.types(&r.names),
                },
            ),
            ParamRequest::List(id, r) => self.list.send_response(
                id,
                ListParametersResponse {
                    result: store.list(&r.prefixes, r.depth),
                },
            ),
            ParamRequest::Describe(id, r) => self.describe.send_response(
                id,
                DescribeParametersResponse {
                    values: store.describe(&r.names),
                },
            ),
            ParamRequest::Set(id, r) => {
                let (results, changes) = store.set(&r.parameter);
                if let Err(e) = self
                    .set
                    .send_response(id, SetParametersResponse { results })
                {
                    crate::ros::log::warn(&format!("SetParameters response: {e:?}"));
                }
                return changes;
            }
            ParamRequest::SetAtomically(id, r) => {
                let (result, changes) = store.set_atomically(&r.parameter);
                if let Err(e) = self
                    .set_atomically
                    .send_response(id, SetParametersAtomicallyResponse { result })
                {
                    crate::ros::log::warn(&format!("SetParametersAtomically response: {e:?}"));
                }
                return changes;
            }
        };
        if let Err(e) = sent {
            crate::ros::log::warn(&format!("parameter service response: {e:?}"));
        }
        Vec::new()
    }

    /// Publishes `event` on `/parameter_events`.
    pub(crate) fn announce(&self, event: ParameterEvent) -> Result<(), String> {
        self.events
            .publish(event)
            .map_err(|e| format!("cannot publish on /parameter_events: {e:?}"))
    }
}

/// `get_parameter_types` → `GetParameterTypes`.
fn snake_to_camel(s: &str) -> String {
    s.split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::config::NodeConfig;

    fn store() -> ParamStore {
        ParamStore {
            params: RuntimeParams::from_config(NodeConfig::builtin()).unwrap(),
        }
    }

    fn param(name: &str, v: ParameterValue) -> raw::Parameter {
        raw::Parameter {
            name: name.into(),
            value: v.into(),
        }
    }

    #[test]
    fn service_names_are_rcl_interfaces_types() {
        assert_eq!(snake_to_camel("get_parameter_types"), "GetParameterTypes");
        assert_eq!(
            snake_to_camel("set_parameters_atomically"),
            "SetParametersAtomically"
        );
    }

    #[test]
    fn get_and_types_answer_not_set_for_unknown_names() {
        let s = store();
        let names = vec![
            "mu".to_string(),
            "nope".to_string(),
            "ferrari_canny.edges".into(),
        ];
        let v = s.get(&names);
        assert_eq!(v[0].ptype, raw::ParameterType::DOUBLE);
        assert_eq!(v[0].double_value, s.params.mu);
        assert_eq!(v[1].ptype, raw::ParameterType::NOT_SET);
        assert_eq!(v[2].int_value, s.params.epsilon_edges as i64);
        assert_eq!(
            s.types(&names),
            vec![
                raw::ParameterType::DOUBLE,
                raw::ParameterType::NOT_SET,
                raw::ParameterType::INTEGER
            ]
        );
    }

    #[test]
    fn list_follows_prefixes_and_depth() {
        let s = store();
        let all = s.list(&[], 0);
        assert_eq!(all.names.len(), PARAMETERS.len());
        assert!(all.prefixes.contains(&"forces".to_string()));
        // Depth 1 without prefixes: the top-level names only.
        let top = s.list(&[], 1);
        assert!(top.names.contains(&"mu".to_string()));
        assert!(
            !top.names.iter().any(|n| n.contains('.')),
            "{:?}",
            top.names
        );
        let forces = s.list(&["forces".to_string()], 0);
        assert!(!forces.names.is_empty());
        assert!(forces.names.iter().all(|n| n.starts_with("forces.")));
        assert_eq!(forces.prefixes, vec!["forces".to_string()]);
        // A prefix matches whole components only.
        assert!(s.list(&["force".to_string()], 0).names.is_empty());
    }

    #[test]
    fn describe_gives_text_constraints_and_ranges() {
        let s = store();
        let d = s.describe(&[
            "ferrari_canny.edges".into(),
            "diagnostics_period_s".into(),
            "mu".into(),
            "nope".into(),
        ]);
        assert_eq!(d[0].r#type, raw::ParameterType::INTEGER);
        assert!(!d[0].description.is_empty() && !d[0].description.contains('('));
        let r = &d[0].integer_range[0];
        assert_eq!((r.from_value, r.to_value), (3, 1000));
        let r = &d[1].floating_point_range[0];
        assert_eq!((r.from_value, r.to_value), (0.01, 3600.0));
        // μ ≥ 0 has no upper bound: the constraint in words, no range.
        assert!(d[2].floating_point_range.is_empty());
        assert!(
            d[2].additional_constraints.contains(">= 0"),
            "{}",
            d[2].additional_constraints
        );
        assert_eq!(d[3].r#type, raw::ParameterType::NOT_SET);
        assert!(d[3].read_only);
    }

    #[test]
    fn ranges_agree_with_the_rules() {
        // Each range's ends are accepted and just outside them refused.
        let s = store();
        for (name, _) in PARAMETERS {
            match range(name) {
                Some(crate::ros::params::Range::Float(a, b)) => {
                    for (v, ok) in [(a, true), (b, true), (a - 1e-9, false), (b * 1.001, false)] {
                        let r = s.params.check(name, &ParameterValue::Double(v));
                        assert_eq!(r.is_ok(), ok, "{name} = {v}: {r:?}");
                    }
                }
                Some(crate::ros::params::Range::Integer(a, b)) => {
                    for (v, ok) in [(a, true), (b, true), (a - 1, false), (b + 1, false)] {
                        let r = s.params.check(name, &ParameterValue::Integer(v));
                        assert_eq!(r.is_ok(), ok, "{name} = {v}: {r:?}");
                    }
                }
                None => {}
            }
        }
    }

    #[test]
    fn set_checks_in_order_and_atomic_set_is_all_or_nothing() {
        let mut s = store();
        let fmax = s.params.forces_fmax;
        // fmax up, then fmin above the old fmax: accepted in this order.
        let (r, changes) = s.set(&[
            param("forces.fmax", ParameterValue::Double(fmax + 20.0)),
            param("forces.fmin", ParameterValue::Double(fmax + 10.0)),
            param("mu", ParameterValue::Double(-1.0)),
        ]);
        assert!(r[0].successful && r[1].successful, "{r:?}");
        assert!(!r[2].successful && r[2].reason.contains("mu"), "{r:?}");
        assert_eq!(changes.len(), 2);
        assert_eq!(s.params.forces_fmin, fmax + 10.0);
        // Atomic: one refusal, nothing applied.
        let before = s.params.clone();
        let (r, changes) = s.set_atomically(&[
            param("mu", ParameterValue::Double(0.9)),
            param("markers", ParameterValue::Integer(1)),
        ]);
        assert!(!r.successful && r.reason.contains("markers"), "{r:?}");
        assert!(changes.is_empty());
        assert_eq!(s.params, before);
        let (r, changes) = s.set_atomically(&[param("mu", ParameterValue::Double(0.9))]);
        assert!(r.successful);
        assert_eq!(changes, vec![ParamChange::Mu(0.9)]);
        // The same value again changes nothing.
        let (r, changes) = s.set(&[param("mu", ParameterValue::Double(0.9))]);
        assert!(r[0].successful && changes.is_empty());
    }
}
