//! ROS 2 parameters of the node: the config values that may change at run time,
//! declared with the config's values, checked before they are accepted and applied
//! to the [`NodeCore`](super::processor::NodeCore) between messages.
//!
//! The rules are here, without ROS: [`RuntimeParams::check`] maps a
//! `(name, value)` to a [`ParamChange`] or a message naming the parameter, and
//! [`ParamChange::apply`] turns accepted changes into pipeline settings. The node's
//! parameter services ([`super::param_server`]) call `check` (so a bad value is
//! refused through `rcl_interfaces/srv/SetParameters` with that message), and
//! replay calls the same functions on the `rcl_interfaces/msg/ParameterEvent`s of a
//! recording.
//!
//! Names are the YAML keys of the config (`forces.max_rate_hz`, …), the ROS
//! convention for nested parameters. Settings that need a new grasp model or new
//! ROS entities (hand, synergies, stiffness, topics, QoS) are not parameters.
//!
//! The rules are those of the library settings that own the values
//! ([`ForceSettings::validate`] for `mu` and the `forces.*` values,
//! [`EpsilonSettings::validate`] for `ferrari_canny.edges`), checked on the
//! parameters as they would be after the change; the rates follow
//! [`check_rate`]. A renamed parameter ([`RENAMED`]) is refused naming its new
//! name; in a recorded event it is read under the new name (the node that
//! recorded it accepted it).

use crate::forces::{ForceObjective, ForceSettings};
use crate::formats::InputResult;
use crate::quality::epsilon::EpsilonSettings;
use crate::ros::config::NodeConfig;
use crate::ros::rcl::raw;
use crate::ros::rcl::ParameterValue;
use crate::stream::{setting_key, PipelineSettings};
use std::time::Duration;

/// MCAP topic of recorded parameter changes (the standard ROS 2 topic).
pub const PARAMETER_EVENTS_TOPIC: &str = "/parameter_events";

/// `rcl_interfaces/msg/ParameterEvent`: the message of a recorded change.
pub type ParameterEvent = raw::ParameterEvent;

/// Schema name of [`ParameterEvent`].
pub const PARAMETER_EVENT_TYPE: &str = "rcl_interfaces/msg/ParameterEvent";

/// Every run-time parameter: name, description (README and `check` messages).
pub const PARAMETERS: &[(&str, &str)] = &[
    (
        "max_rate_hz",
        "most analysis updates per second (double >= 0; 0: one per input message)",
    ),
    (
        "mu",
        "default Coulomb friction coefficient of contacts without their own (double >= 0)",
    ),
    ("forces.optimize", "optimise contact forces (bool)"),
    (
        "forces.objective",
        "force objective (string: margin, min_normal, min_torque)",
    ),
    (
        "forces.fmin",
        "minimum normal force per contact, N (double >= 0, <= forces.fmax)",
    ),
    (
        "forces.fmax",
        "maximum force per contact, N (double > 0, >= forces.fmin)",
    ),
    (
        "forces.torsional_coefficient",
        "torsional coefficient of soft fingers, m (double > 0)",
    ),
    (
        "forces.max_rate_hz",
        "most force solves per second (double >= 0; 0: one per update)",
    ),
    (
        "ferrari_canny.rate_hz",
        "most Ferrari-Canny evaluations per second (double >= 0; 0: never)",
    ),
    (
        "ferrari_canny.edges",
        "friction-cone edges of the epsilon linearisation (integer, 3 to 1000)",
    ),
    ("markers", "publish visualization_msgs/MarkerArray (bool)"),
    (
        "markers_rate_hz",
        "most MarkerArrays per second, the latest state's (double >= 0; 0: one per GraspState)",
    ),
    (
        "max_contacts",
        "most contacts of a contact set; larger sets are refused (integer, 1 to 1000)",
    ),
    (
        "diagnostics_period_s",
        "period of /diagnostics, s (double, 0.01 to 3600)",
    ),
    (
        "use_sim_time",
        "stamps, rate limits, ages and diagnostics follow /clock (bool)",
    ),
];

/// The numeric range of a parameter, inclusive: what `describe_parameters` reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// A double in `[from, to]`.
    Float(f64, f64),
    /// An integer in `[from, to]`.
    Integer(i64, i64),
}

/// The range of parameter `name`, where its rule bounds it on both sides (the
/// others, such as `mu >= 0`, say their constraint in words only).
pub fn range(name: &str) -> Option<Range> {
    match name {
        "ferrari_canny.edges" => Some(Range::Integer(
            EpsilonSettings::MIN_EDGES as i64,
            EpsilonSettings::MAX_EDGES as i64,
        )),
        "max_contacts" => Some(Range::Integer(1, MAX_CONTACTS_LIMIT as i64)),
        "diagnostics_period_s" => {
            Some(Range::Float(DIAGNOSTICS_PERIOD_S.0, DIAGNOSTICS_PERIOD_S.1))
        }
        _ => None,
    }
}

/// The bounds of `diagnostics_period_s`, s.
const DIAGNOSTICS_PERIOD_S: (f64, f64) = (0.01, 3600.0);

/// Renamed parameters and config keys: (old name, new name). The old name is
/// refused naming the new one.
pub const RENAMED: &[(&str, &str)] = &[
    ("friction", "mu"),
    ("forces.min_normal", "forces.fmin"),
    ("forces.max", "forces.fmax"),
];

/// The new name of a renamed parameter or config key ([`RENAMED`]).
pub fn renamed(old: &str) -> Option<&'static str> {
    RENAMED.iter().find(|(o, _)| *o == old).map(|(_, n)| *n)
}

/// One accepted parameter change, typed.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamChange {
    /// `max_rate_hz`.
    MaxRateHz(f64),
    /// `mu`.
    Mu(f64),
    /// `forces.optimize`.
    ForcesOptimize(bool),
    /// `forces.objective`.
    ForcesObjective(ForceObjective),
    /// `forces.fmin`, N.
    ForcesFmin(f64),
    /// `forces.fmax`, N.
    ForcesFmax(f64),
    /// `forces.torsional_coefficient`, m.
    ForcesTorsionalCoefficient(f64),
    /// `forces.max_rate_hz`.
    ForcesMaxRateHz(f64),
    /// `ferrari_canny.rate_hz`.
    EpsilonRateHz(f64),
    /// `ferrari_canny.edges`.
    EpsilonEdges(usize),
    /// `markers`.
    Markers(bool),
    /// `markers_rate_hz`.
    MarkersRateHz(f64),
    /// `max_contacts`.
    MaxContacts(usize),
    /// `diagnostics_period_s` (the node's timer; no effect on the analysis).
    DiagnosticsPeriodS(f64),
    /// `use_sim_time` (the node's time source; no effect on the analysis).
    UseSimTime(bool),
}

/// What a [`ParamChange`] changes besides the pipeline settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreSettings {
    /// Shortest time between updates (`max_rate_hz`); `None`: no limit.
    pub min_period: Option<Duration>,
    /// Publish markers.
    pub markers: bool,
    /// Shortest time between marker messages (`markers_rate_hz`); `None`: markers
    /// with every GraspState.
    pub markers_period: Option<Duration>,
    /// Most contacts of a contact set (`max_contacts`).
    pub max_contacts: usize,
}

/// The largest value of `max_contacts`.
pub const MAX_CONTACTS_LIMIT: usize = 1000;

use crate::ros::config::{check_rate, period};

impl ParamChange {
    /// The parameter's name.
    pub fn name(&self) -> &'static str {
        match self {
            ParamChange::MaxRateHz(_) => "max_rate_hz",
            ParamChange::Mu(_) => "mu",
            ParamChange::ForcesOptimize(_) => "forces.optimize",
            ParamChange::ForcesObjective(_) => "forces.objective",
            ParamChange::ForcesFmin(_) => "forces.fmin",
            ParamChange::ForcesFmax(_) => "forces.fmax",
            ParamChange::ForcesTorsionalCoefficient(_) => "forces.torsional_coefficient",
            ParamChange::ForcesMaxRateHz(_) => "forces.max_rate_hz",
            ParamChange::EpsilonRateHz(_) => "ferrari_canny.rate_hz",
            ParamChange::EpsilonEdges(_) => "ferrari_canny.edges",
            ParamChange::Markers(_) => "markers",
            ParamChange::MarkersRateHz(_) => "markers_rate_hz",
            ParamChange::MaxContacts(_) => "max_contacts",
            ParamChange::DiagnosticsPeriodS(_) => "diagnostics_period_s",
            ParamChange::UseSimTime(_) => "use_sim_time",
        }
    }

    /// The value as a ROS parameter value.
    pub fn value(&self) -> ParameterValue {
        use ParameterValue as V;
        match *self {
            ParamChange::MaxRateHz(v)
            | ParamChange::Mu(v)
            | ParamChange::ForcesFmin(v)
            | ParamChange::ForcesFmax(v)
            | ParamChange::ForcesTorsionalCoefficient(v)
            | ParamChange::ForcesMaxRateHz(v)
            | ParamChange::EpsilonRateHz(v)
            | ParamChange::MarkersRateHz(v)
            | ParamChange::DiagnosticsPeriodS(v) => V::Double(v),
            ParamChange::ForcesOptimize(b)
            | ParamChange::Markers(b)
            | ParamChange::UseSimTime(b) => V::Boolean(b),
            ParamChange::ForcesObjective(o) => V::String(o.as_str().into()),
            ParamChange::EpsilonEdges(n) | ParamChange::MaxContacts(n) => V::Integer(n as i64),
        }
    }

    /// The change as an `rcl_interfaces/msg/Parameter`.
    pub fn to_raw(&self) -> raw::Parameter {
        raw::Parameter {
            name: self.name().into(),
            value: self.value().into(),
        }
    }

    /// Applies the change to the pipeline settings and the core's own settings.
    pub fn apply(&self, settings: &mut PipelineSettings, core: &mut CoreSettings) {
        match *self {
            ParamChange::MaxRateHz(v) => core.min_period = period(v),
            ParamChange::Mu(v) => settings.mu = v,
            ParamChange::ForcesOptimize(b) => settings.optimize_forces = b,
            ParamChange::ForcesObjective(o) => settings.objective = o,
            ParamChange::ForcesFmin(v) => settings.fmin = v,
            ParamChange::ForcesFmax(v) => settings.fmax = v,
            ParamChange::ForcesTorsionalCoefficient(v) => settings.torsional_coefficient = v,
            ParamChange::ForcesMaxRateHz(v) => settings.force_period = period(v),
            ParamChange::EpsilonRateHz(v) => settings.epsilon_period = period(v),
            ParamChange::EpsilonEdges(n) => settings.epsilon_edges = n,
            ParamChange::Markers(b) => core.markers = b,
            ParamChange::MarkersRateHz(v) => core.markers_period = period(v),
            ParamChange::MaxContacts(n) => core.max_contacts = n,
            ParamChange::DiagnosticsPeriodS(_) | ParamChange::UseSimTime(_) => {}
        }
    }
}

/// The current values of the run-time parameters: what a new value is checked
/// against (`forces.fmin <= forces.fmax`) and what the node declares.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
pub struct RuntimeParams {
    pub max_rate_hz: f64,
    pub mu: f64,
    pub forces_optimize: bool,
    pub forces_objective: ForceObjective,
    pub forces_fmin: f64,
    pub forces_fmax: f64,
    pub forces_torsional_coefficient: f64,
    pub forces_max_rate_hz: f64,
    pub epsilon_rate_hz: f64,
    pub epsilon_edges: usize,
    pub markers: bool,
    pub markers_rate_hz: f64,
    pub max_contacts: usize,
    pub diagnostics_period_s: f64,
    pub use_sim_time: bool,
}

fn want_double(name: &str, value: &ParameterValue) -> Result<f64, String> {
    match value {
        ParameterValue::Double(v) if v.is_finite() => Ok(*v),
        ParameterValue::Double(v) => Err(format!("{name}: {v} is not finite")),
        other => Err(format!(
            "{name}: expected a double, got {:?}",
            other.to_parameter_type()
        )),
    }
}

fn want_bool(name: &str, value: &ParameterValue) -> Result<bool, String> {
    match value {
        ParameterValue::Boolean(b) => Ok(*b),
        other => Err(format!(
            "{name}: expected a bool, got {:?}",
            other.to_parameter_type()
        )),
    }
}

/// The most contacts of a contact set: the node's own rule.
fn check_max_contacts(name: &str, n: i64) -> Result<(), String> {
    if (1..=MAX_CONTACTS_LIMIT as i64).contains(&n) {
        Ok(())
    } else {
        Err(format!(
            "{name}: {n} must be between 1 and {MAX_CONTACTS_LIMIT}"
        ))
    }
}

/// The period of `/diagnostics`, s: the node's own rule (no library setting owns it).
fn check_diagnostics_period(name: &str, v: f64) -> Result<(), String> {
    let (lo, hi) = DIAGNOSTICS_PERIOD_S;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!("{name}: {v} must be between {lo} and {hi} s"))
    }
}

impl RuntimeParams {
    /// The values of `config`.
    ///
    /// # Errors
    /// An unknown force objective.
    pub fn from_config(config: &NodeConfig) -> InputResult<Self> {
        Ok(RuntimeParams {
            max_rate_hz: config.max_rate_hz,
            mu: config.mu,
            forces_optimize: config.forces.optimize,
            forces_objective: config.objective()?,
            forces_fmin: config.forces.fmin,
            forces_fmax: config.forces.fmax,
            forces_torsional_coefficient: config.forces.torsional_coefficient,
            forces_max_rate_hz: config.forces.max_rate_hz,
            epsilon_rate_hz: config.ferrari_canny.rate_hz,
            epsilon_edges: config.ferrari_canny.edges,
            markers: config.markers,
            markers_rate_hz: config.markers_rate_hz,
            max_contacts: config.max_contacts,
            diagnostics_period_s: config.diagnostics_period_s,
            use_sim_time: config.use_sim_time,
        })
    }

    /// Every parameter with its current value, in [`PARAMETERS`] order.
    pub fn declared(&self) -> Vec<(&'static str, ParameterValue)> {
        use ParamChange as C;
        [
            C::MaxRateHz(self.max_rate_hz),
            C::Mu(self.mu),
            C::ForcesOptimize(self.forces_optimize),
            C::ForcesObjective(self.forces_objective),
            C::ForcesFmin(self.forces_fmin),
            C::ForcesFmax(self.forces_fmax),
            C::ForcesTorsionalCoefficient(self.forces_torsional_coefficient),
            C::ForcesMaxRateHz(self.forces_max_rate_hz),
            C::EpsilonRateHz(self.epsilon_rate_hz),
            C::EpsilonEdges(self.epsilon_edges),
            C::Markers(self.markers),
            C::MarkersRateHz(self.markers_rate_hz),
            C::MaxContacts(self.max_contacts),
            C::DiagnosticsPeriodS(self.diagnostics_period_s),
            C::UseSimTime(self.use_sim_time),
        ]
        .iter()
        .map(|c| (c.name(), c.value()))
        .collect()
    }

    /// The force settings of these values (the force stage's, without the
    /// contacts' own μ).
    pub fn force_settings(&self) -> ForceSettings {
        ForceSettings {
            objective: self.forces_objective,
            mu: self.mu,
            fmin: self.forces_fmin,
            fmax: self.forces_fmax,
            torsional_coefficient: self.forces_torsional_coefficient,
            ..ForceSettings::default()
        }
    }

    /// Checks the current value of parameter `name` by its rule: the refused
    /// parameter (`name`, or another one of the same rule: `forces.fmax` when
    /// `forces.fmin` exceeds it) and why.
    fn check_value(&self, name: &str) -> Result<(), (String, String)> {
        let own = |r: Result<(), String>| {
            r.map_err(|m| {
                let reason = m.strip_prefix(name).and_then(|r| r.strip_prefix(": "));
                (name.to_string(), reason.unwrap_or(&m).to_string())
            })
        };
        let named = |e: crate::error::SettingError| {
            let e = e.renamed(setting_key).seen_from(name);
            (e.field.clone(), e.message())
        };
        match name {
            "max_rate_hz" => own(check_rate(name, self.max_rate_hz).map(|_| ())),
            "forces.max_rate_hz" => own(check_rate(name, self.forces_max_rate_hz).map(|_| ())),
            "ferrari_canny.rate_hz" => own(check_rate(name, self.epsilon_rate_hz).map(|_| ())),
            "markers_rate_hz" => own(check_rate(name, self.markers_rate_hz).map(|_| ())),
            "max_contacts" => own(check_max_contacts(
                name,
                i64::try_from(self.max_contacts).unwrap_or(i64::MAX),
            )),
            "mu" | "forces.fmin" | "forces.fmax" | "forces.torsional_coefficient" => {
                self.force_settings().validate().map_err(named)
            }
            "ferrari_canny.edges" => EpsilonSettings {
                edges: self.epsilon_edges,
                ..EpsilonSettings::default()
            }
            .validate()
            .map_err(named),
            "diagnostics_period_s" => {
                own(check_diagnostics_period(name, self.diagnostics_period_s))
            }
            _ => Ok(()),
        }
    }

    /// Checks every value by its rule, in [`PARAMETERS`] order.
    ///
    /// # Errors
    /// The first refusal: the parameter's name and why.
    pub fn validate(&self) -> Result<(), (String, String)> {
        PARAMETERS
            .iter()
            .try_for_each(|(name, _)| self.check_value(name))
    }

    /// Checks `value` for parameter `name` against the current values: the typed
    /// change, or why it is refused (the message starts with the name).
    ///
    /// # Errors
    /// An unknown or renamed name, a wrong type, a value that breaks its rule
    /// with the other values as they are (a force bound that would cross the
    /// other).
    pub fn check(&self, name: &str, value: &ParameterValue) -> Result<ParamChange, String> {
        let change = self.parse(name, value)?;
        let mut next = self.clone();
        next.apply(&change);
        next.check_value(name)
            .map_err(|(field, reason)| format!("{field}: {reason}"))?;
        Ok(change)
    }

    /// `value` for parameter `name` as a typed change, checked for its name and
    /// type only (not against its rule: [`RuntimeParams::check`] does both).
    ///
    /// # Errors
    /// An unknown or renamed name, a wrong type.
    pub fn parse(&self, name: &str, value: &ParameterValue) -> Result<ParamChange, String> {
        let d = || want_double(name, value);
        let change = match name {
            "max_rate_hz" => ParamChange::MaxRateHz(d()?),
            "mu" => ParamChange::Mu(d()?),
            "forces.optimize" => ParamChange::ForcesOptimize(want_bool(name, value)?),
            "forces.objective" => match value {
                ParameterValue::String(s) => {
                    ParamChange::ForcesObjective(s.parse().map_err(|e| format!("{name}: {e}"))?)
                }
                other => {
                    return Err(format!(
                        "{name}: expected a string (margin, min_normal, min_torque), got {:?}",
                        other.to_parameter_type()
                    ))
                }
            },
            "forces.fmin" => ParamChange::ForcesFmin(d()?),
            "forces.fmax" => ParamChange::ForcesFmax(d()?),
            "forces.torsional_coefficient" => ParamChange::ForcesTorsionalCoefficient(d()?),
            "forces.max_rate_hz" => ParamChange::ForcesMaxRateHz(d()?),
            "ferrari_canny.rate_hz" => ParamChange::EpsilonRateHz(d()?),
            "ferrari_canny.edges" => match value {
                ParameterValue::Integer(n) => match usize::try_from(*n) {
                    Ok(n) => ParamChange::EpsilonEdges(n),
                    Err(_) => {
                        // Below the rule's minimum, as every negative count.
                        let mut e = EpsilonSettings {
                            edges: 0,
                            ..EpsilonSettings::default()
                        }
                        .validate()
                        .expect_err("0 edges break the rule");
                        e.value = *n as f64;
                        return Err(e.renamed(setting_key).to_string());
                    }
                },
                other => {
                    return Err(format!(
                        "{name}: expected an integer, got {:?}",
                        other.to_parameter_type()
                    ))
                }
            },
            "markers" => ParamChange::Markers(want_bool(name, value)?),
            "markers_rate_hz" => ParamChange::MarkersRateHz(d()?),
            "max_contacts" => match value {
                ParameterValue::Integer(n) => {
                    check_max_contacts(name, *n)?;
                    ParamChange::MaxContacts(*n as usize)
                }
                other => {
                    return Err(format!(
                        "{name}: expected an integer, got {:?}",
                        other.to_parameter_type()
                    ))
                }
            },
            "diagnostics_period_s" => ParamChange::DiagnosticsPeriodS(d()?),
            "use_sim_time" => ParamChange::UseSimTime(want_bool(name, value)?),
            _ => {
                if let Some(new) = renamed(name) {
                    return Err(format!("{name}: renamed to `{new}`"));
                }
                let known: Vec<&str> = PARAMETERS.iter().map(|(n, _)| *n).collect();
                return Err(format!(
                    "{name}: not a run-time parameter of graspkit (known: {})",
                    known.join(", ")
                ));
            }
        };
        Ok(change)
    }

    /// Writes the values into the config they came from
    /// ([`RuntimeParams::from_config`]).
    pub fn write_to(&self, config: &mut NodeConfig) {
        // Destructured, so that a new parameter cannot be left out.
        let RuntimeParams {
            max_rate_hz,
            mu,
            forces_optimize,
            forces_objective,
            forces_fmin,
            forces_fmax,
            forces_torsional_coefficient,
            forces_max_rate_hz,
            epsilon_rate_hz,
            epsilon_edges,
            markers,
            markers_rate_hz,
            max_contacts,
            diagnostics_period_s,
            use_sim_time,
        } = self.clone();
        config.max_rate_hz = max_rate_hz;
        config.mu = mu;
        config.forces.optimize = forces_optimize;
        config.forces.objective = forces_objective.as_str().to_string();
        config.forces.fmin = forces_fmin;
        config.forces.fmax = forces_fmax;
        config.forces.torsional_coefficient = forces_torsional_coefficient;
        config.forces.max_rate_hz = forces_max_rate_hz;
        config.ferrari_canny.rate_hz = epsilon_rate_hz;
        config.ferrari_canny.edges = epsilon_edges;
        config.markers = markers;
        config.markers_rate_hz = markers_rate_hz;
        config.max_contacts = max_contacts;
        config.diagnostics_period_s = diagnostics_period_s;
        config.use_sim_time = use_sim_time;
    }

    /// Records an accepted change; `false` when the value was already in force.
    pub fn apply(&mut self, change: &ParamChange) -> bool {
        let before = self.clone();
        match *change {
            ParamChange::MaxRateHz(v) => self.max_rate_hz = v,
            ParamChange::Mu(v) => self.mu = v,
            ParamChange::ForcesOptimize(b) => self.forces_optimize = b,
            ParamChange::ForcesObjective(o) => self.forces_objective = o,
            ParamChange::ForcesFmin(v) => self.forces_fmin = v,
            ParamChange::ForcesFmax(v) => self.forces_fmax = v,
            ParamChange::ForcesTorsionalCoefficient(v) => self.forces_torsional_coefficient = v,
            ParamChange::ForcesMaxRateHz(v) => self.forces_max_rate_hz = v,
            ParamChange::EpsilonRateHz(v) => self.epsilon_rate_hz = v,
            ParamChange::EpsilonEdges(n) => self.epsilon_edges = n,
            ParamChange::Markers(b) => self.markers = b,
            ParamChange::MarkersRateHz(v) => self.markers_rate_hz = v,
            ParamChange::MaxContacts(n) => self.max_contacts = n,
            ParamChange::DiagnosticsPeriodS(v) => self.diagnostics_period_s = v,
            ParamChange::UseSimTime(b) => self.use_sim_time = b,
        }
        *self != before
    }

    /// The changes of a recorded `ParameterEvent` (new and changed parameters, in
    /// order), checked and applied to `self` one after the other as the node did;
    /// the refused ones with their messages. Deleted parameters are ignored (the
    /// node never deletes one); a renamed parameter is read under its new name.
    pub fn changes_of_event(&mut self, event: &ParameterEvent) -> (Vec<ParamChange>, Vec<String>) {
        let mut changes = Vec::new();
        let mut refused = Vec::new();
        for p in event.new_parameters.iter().chain(&event.changed_parameters) {
            // The replay's clock is the recording's log time, which was the node's
            // time (simulated or not).
            if p.name == "use_sim_time" {
                continue;
            }
            let name = renamed(&p.name).unwrap_or(&p.name);
            let value = ParameterValue::from(p.value.clone());
            match self.check(name, &value) {
                Ok(c) => {
                    if self.apply(&c) {
                        changes.push(c);
                    }
                }
                Err(e) => refused.push(e),
            }
        }
        (changes, refused)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as V;

    fn params() -> RuntimeParams {
        let c = NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap();
        RuntimeParams::from_config(&c).unwrap()
    }

    #[test]
    fn declared_values_are_the_config_and_pass_their_own_check() {
        let p = params();
        let d = p.declared();
        assert_eq!(d.len(), PARAMETERS.len());
        for ((name, value), (listed, _)) in d.iter().zip(PARAMETERS) {
            assert_eq!(name, listed);
            let c = p.check(name, value).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(c.value(), *value, "{name}");
            assert_eq!(c.name(), *name);
        }
        assert!(d.contains(&("mu", V::Double(0.5))));
        assert!(d.contains(&("forces.objective", V::String("margin".into()))));
        assert!(d.contains(&("ferrari_canny.edges", V::Integer(8))));
        assert!(d.contains(&("forces.max_rate_hz", V::Double(0.0))));
        assert!(d.contains(&("markers_rate_hz", V::Double(30.0))));
        assert!(d.contains(&("max_contacts", V::Integer(64))));
    }

    #[test]
    fn values_map_to_typed_changes() {
        let p = params();
        assert_eq!(p.check("mu", &V::Double(0.8)), Ok(ParamChange::Mu(0.8)));
        // μ = 0: frictionless contacts, as ForceSettings allows.
        assert_eq!(p.check("mu", &V::Double(0.0)), Ok(ParamChange::Mu(0.0)));
        assert_eq!(
            p.check("forces.fmin", &V::Double(30.0)),
            Ok(ParamChange::ForcesFmin(30.0))
        );
        assert_eq!(
            p.check("forces.objective", &V::String("min_normal".into())),
            Ok(ParamChange::ForcesObjective(ForceObjective::MinNormal))
        );
        assert_eq!(
            p.check("ferrari_canny.edges", &V::Integer(12)),
            Ok(ParamChange::EpsilonEdges(12))
        );
        assert_eq!(
            p.check("max_rate_hz", &V::Double(0.0)),
            Ok(ParamChange::MaxRateHz(0.0))
        );
        assert_eq!(
            p.check("markers", &V::Boolean(true)),
            Ok(ParamChange::Markers(true))
        );
        assert_eq!(
            p.check("markers_rate_hz", &V::Double(0.0)),
            Ok(ParamChange::MarkersRateHz(0.0))
        );
        assert_eq!(
            p.check("max_contacts", &V::Integer(1000)),
            Ok(ParamChange::MaxContacts(1000))
        );
    }

    #[test]
    fn bad_values_are_refused_naming_the_parameter() {
        let p = params();
        for (name, value, expect) in [
            ("mu", V::Double(-1.0), "must be finite and ≥ 0, got -1"),
            ("mu", V::Double(f64::NAN), "not finite"),
            ("mu", V::Integer(1), "expected a double"),
            ("mu", V::String("high".into()), "expected a double"),
            ("friction", V::Double(0.5), "renamed to `mu`"),
            (
                "forces.min_normal",
                V::Double(1.0),
                "renamed to `forces.fmin`",
            ),
            ("forces.max", V::Double(30.0), "renamed to `forces.fmax`"),
            (
                "max_rate_hz",
                V::Double(-5.0),
                "must be 0 or at least 1e-6 Hz",
            ),
            // Positive but so small that its period overflows Duration or Instant.
            (
                "max_rate_hz",
                V::Double(1e-20),
                "must be 0 or at least 1e-6 Hz",
            ),
            (
                "forces.max_rate_hz",
                V::Double(1e-19),
                "must be 0 or at least",
            ),
            (
                "ferrari_canny.rate_hz",
                V::Double(5e-324),
                "must be 0 or at least",
            ),
            ("forces.max_rate_hz", V::Double(f64::INFINITY), "not finite"),
            ("forces.optimize", V::Integer(1), "expected a bool"),
            (
                "forces.objective",
                V::String("fastest".into()),
                "unknown objective",
            ),
            ("forces.objective", V::Double(1.0), "expected a string"),
            (
                "forces.fmin",
                V::Double(30.5),
                "30.5 exceeds forces.fmax = 30",
            ),
            ("forces.fmin", V::Double(-1.0), "must be finite and ≥ 0"),
            (
                "forces.fmax",
                V::Double(0.5),
                "0.5 is below forces.fmin = 1",
            ),
            ("forces.fmax", V::Double(0.0), "must be finite and > 0"),
            (
                "forces.torsional_coefficient",
                V::Double(0.0),
                "must be finite and > 0",
            ),
            ("ferrari_canny.edges", V::Integer(2), "between 3 and 1000"),
            (
                "ferrari_canny.edges",
                V::Integer(1001),
                "between 3 and 1000",
            ),
            (
                "ferrari_canny.edges",
                V::Integer(-4),
                "between 3 and 1000, got -4",
            ),
            ("ferrari_canny.edges", V::Double(8.0), "expected an integer"),
            (
                "markers_rate_hz",
                V::Double(-30.0),
                "must be 0 or at least 1e-6 Hz",
            ),
            ("markers_rate_hz", V::Double(1e-12), "must be 0 or at least"),
            ("markers_rate_hz", V::Double(f64::NAN), "not finite"),
            (
                "max_contacts",
                V::Integer(0),
                "0 must be between 1 and 1000",
            ),
            (
                "max_contacts",
                V::Integer(-3),
                "-3 must be between 1 and 1000",
            ),
            ("max_contacts", V::Integer(1001), "between 1 and 1000"),
            ("max_contacts", V::Double(64.0), "expected an integer"),
            (
                "diagnostics_period_s",
                V::Double(0.0),
                "between 0.01 and 3600",
            ),
            (
                "hand",
                V::String("dlr_ii".into()),
                "not a run-time parameter",
            ),
        ] {
            let e = p.check(name, &value).unwrap_err();
            assert!(e.starts_with(&format!("{name}: ")), "{e}");
            assert!(e.contains(expect), "{name} = {value:?}: {e}");
        }
    }

    #[test]
    fn bounds_are_checked_against_the_current_values() {
        let mut p = params();
        // max 30 → 10 is fine, then min 20 is not.
        let c = p.check("forces.fmax", &V::Double(10.0)).unwrap();
        assert!(p.apply(&c));
        assert!(!p.apply(&c), "same value again: no change");
        assert!(p.check("forces.fmin", &V::Double(20.0)).is_err());
        assert!(p.check("forces.fmin", &V::Double(5.0)).is_ok());
    }

    #[test]
    fn changes_reach_the_pipeline_settings() {
        let c = NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap();
        let mut s = c.build_pipeline().unwrap().settings().clone();
        let mut core = CoreSettings {
            min_period: None,
            markers: false,
            markers_period: None,
            max_contacts: 64,
        };
        for ch in [
            ParamChange::Mu(0.9),
            ParamChange::ForcesMaxRateHz(0.0),
            ParamChange::EpsilonRateHz(4.0),
            ParamChange::ForcesObjective(ForceObjective::MinTorque),
            ParamChange::MaxRateHz(250.0),
            ParamChange::Markers(true),
            ParamChange::MarkersRateHz(20.0),
            ParamChange::MaxContacts(8),
            ParamChange::ForcesOptimize(false),
        ] {
            ch.apply(&mut s, &mut core);
        }
        assert_eq!(s.mu, 0.9);
        assert_eq!(s.force_period, None);
        assert_eq!(s.epsilon_period, Some(Duration::from_millis(250)));
        assert_eq!(s.objective, ForceObjective::MinTorque);
        assert!(!s.optimize_forces);
        assert_eq!(core.min_period, Some(Duration::from_millis(4)));
        assert!(core.markers);
        assert_eq!(core.markers_period, Some(Duration::from_millis(50)));
        assert_eq!(core.max_contacts, 8);
    }

    #[test]
    fn recorded_events_replay_in_order_and_refusals_are_reported() {
        let mut p = params();
        let event = ParameterEvent {
            stamp: crate::ros::rcl::event_stamp(1_000_000_000),
            node: "/graspkit".into(),
            new_parameters: vec![],
            changed_parameters: vec![
                ParamChange::ForcesFmax(10.0).to_raw(),
                // Refused after the first: min must stay below the new max.
                ParamChange::ForcesFmin(12.0).to_raw(),
                ParamChange::Mu(0.5).to_raw(), // unchanged: not a change
                ParamChange::Mu(0.7).to_raw(),
            ],
            deleted_parameters: vec![],
        };
        let (changes, refused) = p.changes_of_event(&event);
        assert_eq!(
            changes,
            [ParamChange::ForcesFmax(10.0), ParamChange::Mu(0.7)]
        );
        assert_eq!(refused.len(), 1);
        assert!(refused[0].starts_with("forces.fmin: "), "{refused:?}");
    }

    #[test]
    fn recorded_events_under_renamed_parameters_apply_under_the_new_names() {
        let mut p = params();
        let old = |name: &str, v: f64| raw::Parameter {
            name: name.into(),
            value: ParameterValue::Double(v).into(),
        };
        let event = ParameterEvent {
            stamp: crate::ros::rcl::event_stamp(1_000_000_000),
            node: "/graspkit".into(),
            new_parameters: vec![],
            changed_parameters: vec![
                old("friction", 0.8),
                old("forces.max", 20.0),
                old("forces.min_normal", 2.0),
            ],
            deleted_parameters: vec![],
        };
        let (changes, refused) = p.changes_of_event(&event);
        assert!(refused.is_empty(), "{refused:?}");
        assert_eq!(
            changes,
            [
                ParamChange::Mu(0.8),
                ParamChange::ForcesFmax(20.0),
                ParamChange::ForcesFmin(2.0)
            ]
        );
    }
}
