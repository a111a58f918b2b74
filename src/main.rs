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
