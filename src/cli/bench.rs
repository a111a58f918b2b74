//! `graspkit bench`: the median time of each stage of one update of a scenario.

use anyhow::Context;
use graspkit::formats::scenario::Scenario;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file.
    scenario: PathBuf,
    /// Number of timed updates.
    #[arg(long, default_value_t = 2000)]
    iterations: usize,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let s = Scenario::from_path(&a.scenario)?;
    let report = match graspkit::report::bench::bench(&s, a.iterations) {
        Err(graspkit::InputError::Invalid { field, message }) if field == "iterations" => {
            anyhow::bail!("--iterations: {message}")
        }
        r => r.with_context(|| format!("scenario {}", a.scenario.display()))?,
    };
    super::print_json(&report, true)
}
