//! `graspkit optimize`: the optimal contact forces of a scenario as one JSON object.

use anyhow::Context;
use graspkit::forces::{ForceObjective, ParticularSolution, SolverChoice};
use graspkit::formats::scenario::Scenario;
use graspkit::report::optimize::OptimizeOptions;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file.
    scenario: PathBuf,
    /// Objective: margin, min_normal or min_torque.
    #[arg(long, default_value = "margin")]
    objective: ForceObjective,
    /// Particular solution of G λ = −w: grasp_stiffness, contact_stiffness or
    /// pseudo_inverse (SynGrasp's).
    #[arg(long, default_value = "grasp_stiffness")]
    particular: ParticularSolution,
    /// Safety angle of min_normal and min_torque, radians (default 5°).
    #[arg(long)]
    safety_angle: Option<f64>,
    /// Soft-finger torsional coefficient, in the hand model's length unit.
    #[arg(long)]
    torsional_coefficient: Option<f64>,
    /// Solver: auto (graspkit's dense interior-point method, clarabel where it
    /// cannot certify an optimum) or clarabel.
    #[arg(long, default_value = "auto")]
    solver: SolverChoice,
    /// Pretty-print the JSON.
    #[arg(long)]
    pretty: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let s = Scenario::from_path(&a.scenario)?;
    let options = OptimizeOptions {
        objective: a.objective,
        particular: a.particular,
        safety_angle: a.safety_angle,
        torsional_coefficient: a.torsional_coefficient,
        solver: a.solver,
        resolve: true,
    };
    let report = graspkit::report::optimize::optimize(&s, &options)
        .with_context(|| format!("scenario {}", a.scenario.display()))?;
    super::print_json(&report, a.pretty)
}
