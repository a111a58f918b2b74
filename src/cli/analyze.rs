//! `graspkit analyze`: the analysis of a scenario as one JSON object.

use anyhow::Context;
use graspkit::formats::scenario::Scenario;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (JSON; format in docs/user-guide.md).
    scenario: PathBuf,
    /// Pretty-print the JSON.
    #[arg(long)]
    pretty: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let s = Scenario::from_path(&a.scenario)?;
    let report = graspkit::report::analyze::analyze(&s)
        .with_context(|| format!("scenario {}", a.scenario.display()))?;
    super::print_json(&report, a.pretty)
}
