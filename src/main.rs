//! The `graspkit` command line.

use anyhow::Context;
use clap::{Parser, Subcommand};
use graspkit::io::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "graspkit",
    version,
    about = "Grasp analysis for robotic and human hands (SynGrasp-compatible)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a grasp scenario and print the results as one JSON object.
    Analyze {
        /// Scenario file (JSON, the format of shared/reference/README.md).
        scenario: PathBuf,
        /// Pretty-print the JSON.
        #[arg(long)]
        pretty: bool,
    },
    /// Time each stage of one update for a scenario; prints medians in ns as JSON.
    Bench {
        /// Scenario file.
        scenario: PathBuf,
        /// Number of timed updates.
        #[arg(long, default_value_t = 2000)]
        iterations: usize,
    },
    /// Run the ROS 2 node (domain from ROS_DOMAIN_ID; DDS on loopback by default).
    Node {
        /// Node configuration (YAML); default: the built-in config/node.yaml.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Node name (overrides `node_name` of the config).
        #[arg(long)]
        node_name: Option<String>,
        /// Network interface address DDS may use (repeatable; default 127.0.0.1).
        #[arg(long = "network", default_value = "127.0.0.1")]
        networks: Vec<std::net::IpAddr>,
    },
}

fn run_node(
    config: Option<PathBuf>,
    node_name: Option<String>,
    networks: Vec<std::net::IpAddr>,
) -> anyhow::Result<()> {
    use graspkit::io::node_config::NodeConfig;
    let cfg = match &config {
        Some(path) => NodeConfig::from_path(path)?,
        None => NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")?,
    };
    // ros2-client does not read ROS_DOMAIN_ID.
    let domain_id = match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .with_context(|| format!("ROS_DOMAIN_ID `{s}` is not a domain id (0..=232)"))?,
        _ => 0,
    };
    let options = graspkit::node::RunOptions {
        node_name,
        domain_id,
        networks,
    };
    graspkit::node::run(&cfg, &options).with_context(|| match &config {
        Some(p) => format!("node with config {}", p.display()),
        None => "node with the built-in config".to_string(),
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Analyze { scenario, pretty } => {
            let s = Scenario::from_path(&scenario)?;
            let report = graspkit::io::report::analyze(&s)
                .with_context(|| format!("scenario {}", scenario.display()))?;
            let text = if pretty {
                serde_json::to_string_pretty(&report)?
            } else {
                serde_json::to_string(&report)?
            };
            println!("{text}");
        }
        Command::Bench {
            scenario,
            iterations,
        } => {
            let s = Scenario::from_path(&scenario)?;
            let report = graspkit::io::bench::bench(&s, iterations)
                .with_context(|| format!("scenario {}", scenario.display()))?;
            println!("{}", serde_json::to_string_pretty(&report)?);
        }
        Command::Node {
            config,
            node_name,
            networks,
        } => run_node(config, node_name, networks)?,
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("graspkit: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
