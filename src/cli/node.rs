//! `graspkit node`: the ROS 2 node.
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Node configuration (YAML); default: the built-in config/node.yaml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Node name (overrides `node_name` of the config).
    #[arg(long)]
    node_name: Option<String>,
    /// Network interface address DDS may use (repeatable; default 127.0.0.1).
    #[arg(long = "network", default_value = "127.0.0.1")]
    networks: Vec<std::net::IpAddr>,
    /// Record every input used and every output published to this MCAP file
    /// (ros2 profile, zstd chunks flushed every 0.5 s).
    #[arg(long)]
    record: Option<PathBuf>,
    /// With --record: write a rosbag2 bag directory (as `ros2 bag record -o` does:
    /// RECORD/metadata.yaml and RECORD/<name>_0.mcap), which `ros2 bag info` and
    /// `ros2 bag play` take. The directory must not exist.
    #[arg(long, requires = "record")]
    rosbag2: bool,
}

/// Runs the node; `ros_args` are the tokens of the command line's `--ros-args`
/// sections (remapping, parameters, log level), applied to the config.
pub fn run(a: Args, ros_args: &[String]) -> anyhow::Result<()> {
    let Args {
        config,
        node_name,
        networks,
        record,
        rosbag2,
    } = a;
    use graspkit::ros::args::RosArgs;
    use graspkit::ros::config::NodeConfig;
    let mut cfg = match &config {
        Some(path) => NodeConfig::from_path(path)?,
        None => NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")?,
    };
    let ros = RosArgs::parse(ros_args)?;
    let applied = ros.apply(&mut cfg, node_name.as_deref())?;
    graspkit::ros::log::configure(
        &cfg.node_name,
        ros.level_of(&cfg.node_name),
        ros.stdout_logs.unwrap_or(true),
    );
    for name in &applied.ignored {
        graspkit::ros::log::warn(&format!(
            "parameter {name}: not a parameter of this node (ignored)"
        ));
    }
    let config_source = Some(match &config {
        Some(p) => (
            p.display().to_string(),
            std::fs::read_to_string(p).unwrap_or_default(),
        ),
        None => (
            "built-in config/node.yaml".to_string(),
            NodeConfig::DEFAULT_YAML.to_string(),
        ),
    });
    let domain_id = super::domain_id_from_env()?;
    let options = graspkit::ros::RunOptions {
        node_name: None,
        ros_args: applied.resolved,
        rosout: ros.rosout_logs.unwrap_or(true),
        domain_id,
        networks,
        record,
        record_rosbag2: rosbag2,
        config_source,
    };
    graspkit::ros::run(&cfg, &options).with_context(|| match &config {
        Some(p) => format!("node with config {}", p.display()),
        None => "node with the built-in config".to_string(),
    })
}
