//! The `graspkit` command line, figures and the worked examples in one test binary
//! (one module each in tests/cli/).

mod common;

#[path = "cli/cli.rs"]
mod cli;
#[path = "cli/cli_optimize.rs"]
mod cli_optimize;
#[path = "cli/cli_plan.rs"]
mod cli_plan;
#[path = "cli/cli_plot.rs"]
mod cli_plot;
#[path = "cli/cli_wiring.rs"]
mod cli_wiring;
#[path = "cli/examples.rs"]
mod examples;
#[path = "cli/plot.rs"]
mod plot;
