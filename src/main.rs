//! The `graspkit` command line: parses the arguments and dispatches to the command's
//! module in `cli/`; an error exits with status 2 and its message (`replay` exits with
//! status 3 when it used nothing of its recording).

mod cli;

use clap::{Parser, Subcommand};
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
    Analyze(cli::analyze::Args),
    /// Optimise the contact forces of a scenario (its `force` block: mu, fmin,
    /// fmax, w) and print them as one JSON object. An infeasible problem is a
    /// result: `"status": "infeasible"`, exit status 0.
    Optimize(cli::optimize::Args),
    /// Time each stage of one update for a scenario; prints medians in ns as JSON.
    Bench(cli::bench::Args),
    /// Plan grasps: pregrasps around an object, close the hand, rank by a metric.
    Plan(cli::plan::Args),
    /// Draw a scenario's hand, grasp and analysis results as SVG or PNG.
    Plot(cli::plot::Args),
    /// Map human synergies onto a robot hand through a virtual object (SynGrasp's
    /// SGmappingExample); prints JSON, `--out` writes a synergy file.
    MapSynergies(cli::map_synergies::Args),
    /// Run the ROS 2 node (domain from ROS_DOMAIN_ID; DDS on loopback by default).
    Node(cli::node::Args),
    /// Replay joint states and contact reports of an MCAP recording (graspkit's, or a
    /// rosbag2 MCAP bag: a directory with metadata.yaml, or a bare .mcap) through the
    /// node's pipeline, offline; prints a summary. Exit status 3: the replay used
    /// nothing (no message is an input of the config, or no joint state names a
    /// joint of the hand).
    Replay(cli::replay::Args),
    /// Serve the GUI (SynGrasp's, in the browser) on 127.0.0.1: hand, object,
    /// sliders, contacts, close all, grasp, analysis, export, recordings.
    Gui(cli::gui::Args),
}

fn main() -> ExitCode {
    // The ROS arguments (`--ros-args ... [--]`) are rcl's, not clap's.
    let (own, ros_args, has_ros_args) = graspkit::ros::args::split(std::env::args_os().collect());
    let command = Cli::parse_from(own).command;
    if has_ros_args && !matches!(command, Command::Node(_)) {
        eprintln!("graspkit: error: --ros-args: only `graspkit node` takes ROS arguments");
        return ExitCode::from(2);
    }
    let done = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match command {
        Command::Analyze(a) => done(cli::analyze::run(a)),
        Command::Optimize(a) => done(cli::optimize::run(a)),
        Command::Bench(a) => done(cli::bench::run(a)),
        Command::Plan(a) => done(cli::plan::run(a)),
        Command::Plot(a) => done(cli::plot::run(a)),
        Command::MapSynergies(a) => done(cli::map_synergies::run(a)),
        Command::Node(a) => done(cli::node::run(a, &ros_args)),
        Command::Replay(a) => cli::replay::run(a),
        Command::Gui(a) => done(cli::gui::run(a)),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("graspkit: error: {}", cli::error_message(&e));
            ExitCode::from(2)
        }
    }
}
