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
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let Args {
        config,
        node_name,
        networks,
        record,
    } = a;
    use graspkit::ros::config::NodeConfig;
    let cfg = match &config {
        Some(path) => NodeConfig::from_path(path)?,
        None => NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")?,
    };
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
        node_name,
        domain_id,
        networks,
        record,
        config_source,
    };
    graspkit::ros::run(&cfg, &options).with_context(|| match &config {
        Some(p) => format!("node with config {}", p.display()),
        None => "node with the built-in config".to_string(),
    })
}
