//! `graspkit plot`: a scenario's hand, grasp and results drawn as SVG or PNG.
use anyhow::Context;
use graspkit::formats::scenario::Scenario;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file.
    scenario: PathBuf,
    /// Output image; the extension picks the format (.svg or .png).
    #[arg(long)]
    out: PathBuf,
    /// Views, comma-separated: iso, front, top, side, or all (a 2×2 grid).
    #[arg(long, default_value = "iso")]
    view: String,
    /// What to draw, comma-separated: hand, frames, contacts, cones, forces,
    /// given_forces, object, motion, manipulability, synergy, or all.
    #[arg(long, default_value = "hand,contacts,object")]
    show: String,
    /// Objective of the optimal forces drawn by `forces`: margin, min_normal or
    /// min_torque (as `graspkit optimize`).
    #[arg(long, default_value = "margin")]
    objective: graspkit::forces::ForceObjective,
    /// The planner's object shape drawn at the object centre: box:X,Y,Z,
    /// sphere:R or cylinder:R,H (hand length unit).
    #[arg(long)]
    object: Option<String>,
    /// Synergy activation of `synergy`, comma-separated (default: the scenario's
    /// delta_zr, else the first synergy at 1).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    z: Option<Vec<f64>>,
    /// Image size WIDTHxHEIGHT in pixels (default 1100x800, 1500x1150 for several views).
    #[arg(long)]
    size: Option<String>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    use graspkit::plot::{parse_show, parse_size, parse_views, ImageFormat, PlotOptions};
    // Check every argument before the (slower) analysis.
    let format = ImageFormat::from_path(&a.out)?;
    let views = parse_views(&a.view).context("--view")?;
    let show = parse_show(&a.show).context("--show")?;
    let size = a.size.as_deref().map(parse_size).transpose()?;
    let object = match &a.object {
        Some(spec) => Some(
            graspkit::model::object::GraspObject::parse(spec)
                .context("--object")?
                .kind,
        ),
        None => None,
    };
    let s = Scenario::from_path(&a.scenario)?;
    let opts = PlotOptions {
        views,
        show,
        size,
        object,
        posed_object: None,
        synergy_z: a.z,
        objective: a.objective,
    };
    let figure = graspkit::plot::figure::scenario_figure(&s, &opts)
        .with_context(|| format!("scenario {}", a.scenario.display()))?;
    let bytes = figure.render(format)?;
    std::fs::write(&a.out, bytes).with_context(|| format!("writing {}", a.out.display()))?;
    Ok(())
}
