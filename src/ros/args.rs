//! The ROS 2 command-line arguments of `graspkit node`, parsed as rcl parses them.
//!
//! Everything between `--ros-args` and `--` (or the end) is a ROS argument; there
//! may be several such sections ([`split`]). Understood ([`RosArgs::parse`]):
//!
//! - `-r`/`--remap [node:]from:=to`: `__node` (or `__name`) and `__ns` rename the
//!   node and move it, any other `from` is a topic name. Names are expanded against
//!   the node's namespace (`~` is the node's own namespace) before they are compared;
//!   the first rule that matches applies, as in rcl.
//! - `-p`/`--param [node:]name:=value`: the value is YAML (`0.8` a double, `8` an
//!   integer, `true` a bool, `[1.0, 2.0]` an array, anything else a string).
//! - `--params-file FILE`: the `ros__parameters` layout (`/**`, `graspkit`,
//!   `/robot1/graspkit`, `/**/graspkit`, nested namespace keys); `*` matches one name
//!   segment, `**` any number.
//! - `--log-level [logger:=]level` (debug, info, warn, error, fatal; the node's own
//!   logger is its name), `--enable-`/`--disable-stdout-logs`,
//!   `--enable-`/`--disable-rosout-logs`, `--enable-`/`--disable-external-lib-logs`.
//!
//! Refused with a message: `-e`/`--enclave` and `--log-config-file`/`--log-file-name`
//! (no security enclaves, no log files), and anything else.
//!
//! Precedence, as rcl and rclcpp: remapped names over the names of the command line
//! (`--node-name`) and of the config; parameter values of the files in their order,
//! then those of `-p` in their order (a later value wins), over the config's.

use crate::ros::config::NodeConfig;
use crate::ros::params::{RuntimeParams, PARAMETERS};
use crate::ros::rcl::ParameterValue;
use crate::ros::resolve_topic;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// What was wrong with the ROS arguments; the message names the argument.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("--ros-args: {0}")]
pub struct RosArgsError(pub String);

fn err(msg: impl Into<String>) -> RosArgsError {
    RosArgsError(msg.into())
}

/// A log severity (rcutils' levels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// Debug.
    Debug,
    /// Info (the default).
    Info,
    /// Warn.
    Warn,
    /// Error.
    Error,
    /// Fatal.
    Fatal,
}

impl LogLevel {
    fn parse(s: &str) -> Option<LogLevel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" | "warning" => LogLevel::Warn,
            "error" => LogLevel::Error,
            "fatal" => LogLevel::Fatal,
            _ => return None,
        })
    }

    /// The level's name as rcutils prints it (`WARN`).
    pub fn as_str(self) -> &'static str {
        match self {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        }
    }
}

/// A remapping rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Remap {
    /// Applies only to the node of this name (`None`: to every node).
    pub node: Option<String>,
    /// `__node`, `__name`, `__ns` or a topic name.
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// A parameter value given on the command line or in a parameters file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    /// Applies only to the node of this name (`None`: to every node).
    pub node: Option<String>,
    /// The parameter (`forces.fmax`).
    pub name: String,
    /// The value.
    pub value: ParameterValue,
}

/// The ROS arguments of one command line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// `-r` rules, in order.
    pub remaps: Vec<Remap>,
    /// `-p` values, in order.
    pub params: Vec<ParamOverride>,
    /// `--params-file` files, in order.
    pub params_files: Vec<PathBuf>,
    /// `--log-level level`: the level of every logger.
    pub log_level: Option<LogLevel>,
    /// `--log-level logger:=level`, in order.
    pub logger_levels: Vec<(String, LogLevel)>,
    /// `--enable-`/`--disable-stdout-logs` (`None`: enabled).
    pub stdout_logs: Option<bool>,
    /// `--enable-`/`--disable-rosout-logs` (`None`: enabled).
    pub rosout_logs: Option<bool>,
}

/// Splits a command line into its own arguments and the ROS arguments: the tokens
/// of every `--ros-args` section, which ends at `--` or at the end (the `--` and the
/// `--ros-args` markers are in neither list).
pub fn split(args: Vec<OsString>) -> (Vec<OsString>, Vec<String>, bool) {
    let mut own = Vec::new();
    let mut ros = Vec::new();
    let mut inside = false;
    let mut seen = false;
    for a in args {
        if a == "--ros-args" {
            inside = true;
            seen = true;
        } else if inside && a == "--" {
            inside = false;
        } else if inside {
            ros.push(a.to_string_lossy().into_owned());
        } else {
            own.push(a);
        }
    }
    (own, ros, seen)
}

/// `[node:]name:=value` split into its three parts.
fn split_rule<'a>(
    rule: &'a str,
    flag: &str,
) -> Result<(Option<&'a str>, &'a str, &'a str), RosArgsError> {
    let (left, value) = rule
        .split_once(":=")
        .ok_or_else(|| err(format!("{flag} {rule}: expected [node:]name:=value")))?;
    let (node, name) = match left.split_once(':') {
        Some((n, name)) => (Some(n), name),
        None => (None, left),
    };
    if name.is_empty() || node.is_some_and(str::is_empty) {
        return Err(err(format!("{flag} {rule}: empty name")));
    }
    Ok((node, name, value))
}

/// A YAML value as a parameter value (rcl's typing: canonical bools, integers and
/// floats; homogeneous arrays; anything else a string).
pub fn yaml_to_param(v: &serde_json::Value, what: &str) -> Result<ParameterValue, RosArgsError> {
    use serde_json::Value as J;
    use ParameterValue as V;
    Ok(match v {
        J::Bool(b) => V::Boolean(*b),
        J::Number(n) => match n.as_i64() {
            Some(i) => V::Integer(i),
            None => match n.as_f64() {
                Some(f) if f.is_finite() => V::Double(f),
                _ => return Err(err(format!("{what}: {n} is out of range"))),
            },
        },
        J::String(s) => V::String(s.clone()),
        J::Array(items) if items.iter().all(J::is_boolean) => {
            V::BooleanArray(items.iter().filter_map(J::as_bool).collect())
        }
        J::Array(items) if items.iter().all(|i| i.as_i64().is_some()) && !items.is_empty() => {
            V::IntegerArray(items.iter().filter_map(J::as_i64).collect())
        }
        J::Array(items) if items.iter().all(J::is_number) => {
            V::DoubleArray(items.iter().filter_map(J::as_f64).collect())
        }
        J::Array(items) if items.iter().all(J::is_string) => V::StringArray(
            items
                .iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect(),
        ),
        J::Array(_) => return Err(err(format!("{what}: an array of mixed types"))),
        J::Null => return Err(err(format!("{what}: no value"))),
        J::Object(_) => return Err(err(format!("{what}: a mapping is not a parameter value"))),
    })
}

/// The YAML text of `-p name:=value` as a parameter value.
fn parse_value(text: &str, what: &str) -> Result<ParameterValue, RosArgsError> {
    if text.trim().is_empty() {
        return Err(err(format!("{what}: no value")));
    }
    let v: serde_json::Value =
        serde_saphyr::from_str(text).map_err(|e| err(format!("{what}: not a YAML value ({e})")))?;
    yaml_to_param(&v, what)
}

impl RosArgs {
    /// Parses the tokens of the `--ros-args` sections ([`split`]).
    ///
    /// # Errors
    /// An unknown or unsupported argument, a flag without its value, a malformed
    /// rule or value.
    pub fn parse(tokens: &[String]) -> Result<RosArgs, RosArgsError> {
        let mut out = RosArgs::default();
        let mut it = tokens.iter();
        while let Some(flag) = it.next() {
            let mut value = || {
                it.next()
                    .ok_or_else(|| err(format!("{flag} needs a value")))
            };
            match flag.as_str() {
                "-r" | "--remap" => {
                    let rule = value()?;
                    let (node, from, to) = split_rule(rule, flag)?;
                    if to.is_empty() {
                        return Err(err(format!("{flag} {rule}: empty replacement")));
                    }
                    out.remaps.push(Remap {
                        node: node.map(String::from),
                        from: from.into(),
                        to: to.into(),
                    });
                }
                "-p" | "--param" => {
                    let rule = value()?;
                    let (node, name, text) = split_rule(rule, flag)?;
                    let value = parse_value(text, &format!("{flag} {rule}"))?;
                    out.params.push(ParamOverride {
                        node: node.map(String::from),
                        name: name.into(),
                        value,
                    });
                }
                "--params-file" => out.params_files.push(PathBuf::from(value()?)),
                "--log-level" => {
                    let v = value()?;
                    match v.split_once(":=") {
                        Some((logger, level)) => {
                            let l = LogLevel::parse(level).ok_or_else(|| {
                                err(format!("--log-level {v}: unknown level `{level}` (debug, info, warn, error, fatal)"))
                            })?;
                            out.logger_levels.push((logger.into(), l));
                        }
                        None => {
                            out.log_level = Some(LogLevel::parse(v).ok_or_else(|| {
                                err(format!("--log-level {v}: unknown level (debug, info, warn, error, fatal)"))
                            })?);
                        }
                    }
                }
                "--enable-stdout-logs" => out.stdout_logs = Some(true),
                "--disable-stdout-logs" => out.stdout_logs = Some(false),
                "--enable-rosout-logs" => out.rosout_logs = Some(true),
                "--disable-rosout-logs" => out.rosout_logs = Some(false),
                // graspkit links no external logging library: nothing to switch.
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "-e" | "--enclave" => {
                    return Err(err(format!(
                        "{flag}: security enclaves (SROS 2) are not supported by graspkit node"
                    )))
                }
                "--log-config-file" | "--log-file-name" => {
                    return Err(err(format!(
                        "{flag}: graspkit node logs to stderr (and /rosout) only; log files are not supported"
                    )))
                }
                other => {
                    return Err(err(format!(
                        "unknown argument `{other}` (known: -r/--remap, -p/--param, --params-file, --log-level, --enable-/--disable-stdout-logs, --enable-/--disable-rosout-logs)"
                    )))
                }
            }
        }
        Ok(out)
    }

    /// The level of logger `name`: the last `--log-level name:=level`, else
    /// `--log-level level`, else info.
    pub fn level_of(&self, logger: &str) -> LogLevel {
        self.logger_levels
            .iter()
            .rev()
            .find(|(l, _)| l == logger)
            .map(|(_, level)| *level)
            .or(self.log_level)
            .unwrap_or(LogLevel::Info)
    }

    /// Applies the arguments to `config`: the node's name and namespace, the topics
    /// (remapped, made absolute), and the parameter values of the files and of `-p`.
    /// `node_name` is the command line's `--node-name`, if given.
    ///
    /// # Errors
    /// A name that is not a valid ROS name, an unreadable or malformed parameters
    /// file, a parameter value of the wrong type or against its rule (named).
    pub fn apply(
        &self,
        config: &mut NodeConfig,
        node_name: Option<&str>,
    ) -> Result<Applied, RosArgsError> {
        let original = node_name.unwrap_or(&config.node_name).to_string();
        let mine = |node: &Option<String>| node.as_deref().is_none_or(|n| n == original);
        // Node name and namespace: the first rule of each.
        let mut name = original.clone();
        if let Some(r) = self
            .remaps
            .iter()
            .find(|r| mine(&r.node) && (r.from == "__node" || r.from == "__name"))
        {
            check_base_name(&r.to, "__node")?;
            name = r.to.clone();
        }
        if let Some(r) = self
            .remaps
            .iter()
            .find(|r| mine(&r.node) && r.from == "__ns")
        {
            config.namespace = normalise_namespace(&r.to)?;
        }
        config.node_name = name;
        let ns = config.namespace.clone();
        let fqn = crate::ros::node_fqn(&ns, &config.node_name);
        // Topics: expanded, then the first matching rule.
        let remap = |topic: &mut String| -> Result<(), RosArgsError> {
            let full = expand(topic, &ns, &fqn)?;
            let rule = self.remaps.iter().find(|r| {
                mine(&r.node)
                    && !r.from.starts_with("__")
                    && expand(&r.from, &ns, &fqn).is_ok_and(|f| f == full)
            });
            *topic = match rule {
                Some(r) => expand(&r.to, &ns, &fqn)?,
                None => full,
            };
            Ok(())
        };
        let t = &mut config.topics;
        for topic in [
            &mut t.joint_states,
            &mut t.contacts,
            &mut t.external_wrench,
            &mut t.state,
            &mut t.object_wrench,
            &mut t.markers,
            &mut t.diagnostics,
        ] {
            remap(topic)?;
        }
        if let Some(gz) = config.gazebo.as_mut() {
            remap(&mut gz.topic)?;
        }
        if let Some(rd) = config.robot_description.as_mut() {
            remap(&mut rd.topic)?;
        }
        // Parameters: files in order, then -p in order.
        let mut values: Vec<(String, ParameterValue, String)> = Vec::new();
        for file in &self.params_files {
            for (name, value) in params_file(file, &fqn)? {
                values.push((name, value, file.display().to_string()));
            }
        }
        for p in self.params.iter().filter(|p| mine(&p.node)) {
            values.push((p.name.clone(), p.value.clone(), "-p".into()));
        }
        let ignored = apply_params(config, &values)?;
        let mut resolved = Vec::new();
        for r in &self.remaps {
            resolved.push("-r".to_string());
            resolved.push(match &r.node {
                Some(n) => format!("{n}:{}:={}", r.from, r.to),
                None => format!("{}:={}", r.from, r.to),
            });
        }
        for (name, value, _) in &values {
            if PARAMETERS.iter().any(|(n, _)| n == name) {
                resolved.push("-p".to_string());
                resolved.push(format!("{name}:={}", value_yaml(value)));
            }
        }
        Ok(Applied { ignored, resolved })
    }
}

/// What [`RosArgs::apply`] did besides changing the config.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Applied {
    /// The parameter values that name no parameter of the node (rclcpp ignores
    /// them too), with where they came from, for a warning.
    pub ignored: Vec<String>,
    /// The same arguments without files: the remapping rules and a `-p` for every
    /// parameter value applied (from the files and from `-p`, in order). Recorded,
    /// so that replay applies them to the recorded config.
    pub resolved: Vec<String>,
}

/// A parameter value as the YAML text `-p` reads back to the same value.
pub fn value_yaml(value: &ParameterValue) -> String {
    use ParameterValue as V;
    let json = |v: serde_json::Value| v.to_string();
    match value {
        V::NotSet => "~".into(),
        V::Boolean(b) => b.to_string(),
        V::Integer(i) => i.to_string(),
        V::Double(f) => format!("{f:?}"),
        V::String(s) => json(serde_json::Value::from(s.as_str())),
        V::ByteArray(b) => json(serde_json::Value::from(b.clone())),
        V::BooleanArray(b) => json(serde_json::Value::from(b.clone())),
        V::IntegerArray(i) => json(serde_json::Value::from(i.clone())),
        V::DoubleArray(f) => format!(
            "[{}]",
            f.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        V::StringArray(s) => json(serde_json::Value::from(s.clone())),
    }
}

/// Sets the parameter values on `config` (later values win), checked by the
/// parameters' rules on the final values; returns the names that are not
/// parameters of the node.
fn apply_params(
    config: &mut NodeConfig,
    values: &[(String, ParameterValue, String)],
) -> Result<Vec<String>, RosArgsError> {
    let mut params = RuntimeParams::from_config(config).map_err(|e| err(e.to_string()))?;
    let mut ignored = Vec::new();
    for (name, value, source) in values {
        if !PARAMETERS.iter().any(|(n, _)| n == name) && crate::ros::params::renamed(name).is_none()
        {
            ignored.push(format!("{name} ({source})"));
            continue;
        }
        let change = params
            .parse(name, value)
            .map_err(|e| err(format!("{e} ({source})")))?;
        params.apply(&change);
    }
    params
        .validate()
        .map_err(|(name, reason)| err(format!("parameter {name}: {reason}")))?;
    params.write_to(config);
    Ok(ignored)
}

/// The parameters that a `ros__parameters` file gives the node `fqn`, in the
/// file's order (a later block that matches overrides an earlier one).
///
/// # Errors
/// An unreadable file, not YAML, not the `ros__parameters` layout, a value that is
/// not a parameter value.
pub fn params_file(path: &Path, fqn: &str) -> Result<Vec<(String, ParameterValue)>, RosArgsError> {
    let what = format!("--params-file {}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("{what}: {e}")))?;
    let root: serde_json::Value =
        serde_saphyr::from_str(&text).map_err(|e| err(format!("{what}: {e}")))?;
    let mut out = Vec::new();
    let serde_json::Value::Object(map) = root else {
        return Err(err(format!(
            "{what}: expected a mapping of node names to `ros__parameters`"
        )));
    };
    fn walk(
        map: &serde_json::Map<String, serde_json::Value>,
        path: &[&str],
        fqn: &str,
        what: &str,
        out: &mut Vec<(String, ParameterValue)>,
    ) -> Result<(), RosArgsError> {
        for (key, value) in map {
            if key == "ros__parameters" {
                let pattern = node_pattern(path);
                let serde_json::Value::Object(params) = value else {
                    return Err(err(format!(
                        "{what}: {pattern}: ros__parameters is not a mapping"
                    )));
                };
                if matches_fqn(&pattern, fqn) {
                    flatten(params, "", &format!("{what}: {pattern}"), out)?;
                }
                continue;
            }
            match value {
                serde_json::Value::Object(inner) => {
                    let mut p = path.to_vec();
                    p.push(key);
                    walk(inner, &p, fqn, what, out)?;
                }
                _ => {
                    return Err(err(format!(
                        "{what}: `{key}` is not a node name with `ros__parameters` under it"
                    )))
                }
            }
        }
        Ok(())
    }
    walk(&map, &[], fqn, &what, &mut out)?;
    Ok(out)
}

/// Nested parameter mappings flattened to dotted names (`forces: {fmax: 40}` is
/// `forces.fmax`).
fn flatten(
    map: &serde_json::Map<String, serde_json::Value>,
    prefix: &str,
    what: &str,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), RosArgsError> {
    for (key, value) in map {
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            serde_json::Value::Object(inner) => flatten(inner, &name, what, out)?,
            v => out.push((name.clone(), yaml_to_param(v, &format!("{what}: {name}"))?)),
        }
    }
    Ok(())
}

/// The node pattern of the keys above a `ros__parameters` block, absolute.
fn node_pattern(path: &[&str]) -> String {
    let joined = path
        .iter()
        .flat_map(|p| p.split('/'))
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("/");
    format!("/{joined}")
}

/// Whether the node pattern (`/**`, `/*/graspkit`, `/robot1/graspkit`) matches the
/// fully qualified node name: `*` is one segment, `**` any number of segments.
pub fn matches_fqn(pattern: &str, fqn: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((&"**", rest)) => (0..=n.len()).any(|k| go(rest, &n[k..])),
            Some((&"*", rest)) => !n.is_empty() && go(rest, &n[1..]),
            Some((seg, rest)) => n.first() == Some(seg) && go(rest, &n[1..]),
        }
    }
    let segs = |s: &str| -> Vec<String> {
        s.split('/')
            .filter(|x| !x.is_empty())
            .map(String::from)
            .collect()
    };
    let p = segs(pattern);
    let n = segs(fqn);
    let p: Vec<&str> = p.iter().map(String::as_str).collect();
    let n: Vec<&str> = n.iter().map(String::as_str).collect();
    go(&p, &n)
}

/// A topic name expanded against the namespace `ns` (`~` is the node's `fqn`) and
/// checked as a ROS name.
fn expand(name: &str, ns: &str, fqn: &str) -> Result<String, RosArgsError> {
    let full = if let Some(rest) = name.strip_prefix('~') {
        format!("{fqn}{rest}")
    } else {
        resolve_topic(name, ns)
    };
    check_name(&full)?;
    Ok(full)
}

/// An absolute namespace (`robot1` is `/robot1`; no trailing slash but for `/`).
fn normalise_namespace(ns: &str) -> Result<String, RosArgsError> {
    let trimmed = ns.trim_end_matches('/');
    let full = if trimmed.starts_with('/') {
        trimmed.to_string()
    } else {
        format!("/{trimmed}")
    };
    check_name(&full).map_err(|e| err(format!("__ns:={ns}: {}", e.0)))?;
    Ok(full)
}

/// The ROS name rules: segments of letters, digits and `_`, not starting with a
/// digit, no `__`, no empty segment.
fn check_name(full: &str) -> Result<(), RosArgsError> {
    if full == "/" {
        return Ok(());
    }
    for seg in full.trim_start_matches('/').split('/') {
        check_segment(seg)
            .map_err(|why| err(format!("`{full}` is not a valid ROS name: {why}")))?;
    }
    Ok(())
}

fn check_segment(seg: &str) -> Result<(), &'static str> {
    if seg.is_empty() {
        return Err("empty segment");
    }
    if !seg.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err("only letters, digits and `_` are allowed");
    }
    if seg.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("a segment starts with a digit");
    }
    if seg.contains("__") {
        return Err("`__` is reserved");
    }
    Ok(())
}

fn check_base_name(name: &str, what: &str) -> Result<(), RosArgsError> {
    check_segment(name).map_err(|why| err(format!("{what}:={name}: not a valid node name: {why}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as V;

    fn toks(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    fn default_config() -> NodeConfig {
        NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap()
    }

    #[test]
    fn sections_end_at_double_dash_and_may_repeat() {
        let args: Vec<OsString> =
            toks("graspkit node --ros-args -r __ns:=/a -- --config x.yaml --ros-args -p mu:=0.7")
                .into_iter()
                .map(OsString::from)
                .collect();
        let (own, ros, seen) = split(args);
        assert!(seen);
        assert_eq!(own, ["graspkit", "node", "--config", "x.yaml"]);
        assert_eq!(ros, toks("-r __ns:=/a -p mu:=0.7"));
    }

    #[test]
    fn values_are_yaml_typed() {
        let a = RosArgs::parse(&toks(
            "-p mu:=0.8 -p ferrari_canny.edges:=12 -p markers:=true -p forces.objective:=min_normal -p graspkit:x:=[1,2]",
        ))
        .unwrap();
        let v: Vec<_> = a.params.iter().map(|p| p.value.clone()).collect();
        assert_eq!(
            v,
            [
                V::Double(0.8),
                V::Integer(12),
                V::Boolean(true),
                V::String("min_normal".into()),
                V::IntegerArray(vec![1, 2])
            ]
        );
        assert_eq!(a.params[4].node.as_deref(), Some("graspkit"));
    }

    #[test]
    fn bad_arguments_are_refused_by_name() {
        for (args, needle) in [
            ("--enclave /e", "enclaves"),
            ("-e /e", "enclaves"),
            ("--log-config-file f", "log files"),
            ("--frobnicate", "unknown argument `--frobnicate`"),
            ("-r", "-r needs a value"),
            ("-r foo", "expected [node:]name:=value"),
            ("-p mu:=", "no value"),
            ("--log-level loud", "unknown level"),
        ] {
            let e = RosArgs::parse(&toks(args)).unwrap_err().to_string();
            assert!(e.contains(needle), "{args}: {e}");
        }
    }

    #[test]
    fn namespace_and_name_move_relative_topics() {
        let mut c = default_config();
        let a = RosArgs::parse(&toks(
            "-r __ns:=/robot1 -r __node:=grasp -r grasp/state:=/out/state -r other:__ns:=/x",
        ))
        .unwrap();
        let applied = a.apply(&mut c, None).unwrap();
        assert!(applied.ignored.is_empty());
        // The resolved arguments give the same config again.
        let mut again = default_config();
        RosArgs::parse(&applied.resolved)
            .unwrap()
            .apply(&mut again, None)
            .unwrap();
        assert_eq!(again.topics, c.topics);
        assert_eq!(c.namespace, "/robot1");
        assert_eq!(c.node_name, "grasp");
        assert_eq!(c.topics.joint_states, "/robot1/joint_states");
        assert_eq!(c.topics.contacts, "/robot1/grasp/contacts");
        assert_eq!(c.topics.state, "/out/state");
        assert_eq!(c.topics.diagnostics, "/diagnostics");
    }

    #[test]
    fn first_matching_remap_wins_and_tilde_is_the_node() {
        let mut c = default_config();
        let a = RosArgs::parse(&toks(
            "-r /joint_states:=/a -r joint_states:=/b -r grasp/markers:=~/markers",
        ))
        .unwrap();
        a.apply(&mut c, Some("g")).unwrap();
        assert_eq!(c.topics.joint_states, "/a");
        assert_eq!(c.topics.markers, "/g/markers");
        let bad = RosArgs::parse(&toks("-r __ns:=/9x")).unwrap();
        let e = bad
            .apply(&mut default_config(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("digit"), "{e}");
    }

    #[test]
    fn node_patterns() {
        for (p, n, m) in [
            ("/**", "/graspkit", true),
            ("/**", "/a/b/graspkit", true),
            ("/graspkit", "/graspkit", true),
            ("/graspkit", "/r/graspkit", false),
            ("/**/graspkit", "/r/s/graspkit", true),
            ("/*/graspkit", "/r/graspkit", true),
            ("/*/graspkit", "/graspkit", false),
            ("/r/*", "/r/graspkit", true),
        ] {
            assert_eq!(matches_fqn(p, n), m, "{p} {n}");
        }
    }

    #[test]
    fn params_files_then_command_line_and_the_final_values_checked() {
        let dir = std::env::temp_dir().join(format!("graspkit-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f1 = dir.join("a.yaml");
        std::fs::write(
            &f1,
            "/**:\n  ros__parameters:\n    mu: 0.6\n    use_sim_time: false\n    some_other_node_param: 3\nrobot1:\n  graspkit:\n    ros__parameters:\n      forces:\n        fmax: 40.0\n        fmin: 35.0\nnobody:\n  ros__parameters:\n    mu: 0.1\n",
        )
        .unwrap();
        let mut c = default_config();
        let args = format!(
            "-r __ns:=/robot1 --params-file {} -p mu:=0.9 -p other:mu:=0.2",
            f1.display()
        );
        let a = RosArgs::parse(&toks(&args)).unwrap();
        let applied = a.apply(&mut c, None).unwrap();
        let ignored = applied.ignored;
        assert_eq!(c.mu, 0.9);
        let mut again = default_config();
        RosArgs::parse(&applied.resolved)
            .unwrap()
            .apply(&mut again, None)
            .unwrap();
        assert_eq!(
            (again.mu, again.forces.fmin, again.forces.fmax),
            (0.9, 35.0, 40.0)
        );
        assert_eq!(again.namespace, "/robot1");
        // fmin 35 would cross the default fmax 30 alone; the final values are checked.
        assert_eq!((c.forces.fmin, c.forces.fmax), (35.0, 40.0));
        assert_eq!(ignored.len(), 1, "{ignored:?}");
        assert!(ignored[0].starts_with("some_other_node_param"));
        // Wrong type and broken rule, named.
        let mut c = default_config();
        let e = RosArgs::parse(&toks("-p mu:=1"))
            .unwrap()
            .apply(&mut c, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("mu") && e.contains("double"), "{e}");
        let e = RosArgs::parse(&toks("-p forces.fmin:=50.0"))
            .unwrap()
            .apply(&mut default_config(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("forces.f"), "{e}");
        let e = RosArgs::parse(&toks("-p use_sim_time:=1"))
            .unwrap()
            .apply(&mut default_config(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("use_sim_time") && e.contains("bool"), "{e}");
        let mut c = default_config();
        RosArgs::parse(&toks("-p use_sim_time:=true"))
            .unwrap()
            .apply(&mut c, None)
            .unwrap();
        assert!(c.use_sim_time);
        let missing = RosArgs::parse(&toks("--params-file /nonexistent/x.yaml")).unwrap();
        let e = missing
            .apply(&mut default_config(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/x.yaml"), "{e}");
        std::fs::write(&f1, "graspkit: 3\n").unwrap();
        let e = RosArgs::parse(&toks(&format!("--params-file {}", f1.display())))
            .unwrap()
            .apply(&mut default_config(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("ros__parameters"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn every_parameter_can_be_given_with_p() {
        // A value for each parameter other than its default, by the parameter's type.
        let defaults = RuntimeParams::from_config(&default_config()).unwrap();
        let mut tokens = Vec::new();
        for (name, value) in defaults.declared() {
            let other = match (name, value) {
                ("forces.objective", _) => V::String("min_torque".into()),
                ("forces.fmin", V::Double(v)) => V::Double(v + 0.5),
                (_, V::Double(v)) => V::Double(v + 1.0),
                (_, V::Integer(i)) => V::Integer(i + 1),
                (_, V::Boolean(b)) => V::Boolean(!b),
                (n, v) => panic!("{n}: no other value for {v:?}"),
            };
            tokens.push("-p".to_string());
            tokens.push(format!("{name}:={}", value_yaml(&other)));
        }
        let mut c = default_config();
        RosArgs::parse(&tokens)
            .unwrap()
            .apply(&mut c, None)
            .unwrap();
        let after = RuntimeParams::from_config(&c).unwrap();
        for ((name, before), (_, now)) in defaults.declared().iter().zip(after.declared()) {
            assert_ne!(*before, now, "{name} did not reach the config");
        }
    }

    #[test]
    fn log_levels() {
        let a = RosArgs::parse(&toks("--log-level warn --log-level graspkit:=DEBUG")).unwrap();
        assert_eq!(a.level_of("graspkit"), LogLevel::Debug);
        assert_eq!(a.level_of("rcl"), LogLevel::Warn);
        assert_eq!(RosArgs::default().level_of("graspkit"), LogLevel::Info);
    }
}
