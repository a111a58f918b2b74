//! `graspkit plan`: SynGrasp's grasp planner around an object, grasps ranked by a metric.
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Hand: a built-in name or a hand file.
    #[arg(long)]
    hand: String,
    /// Object: box:X,Y,Z, sphere:R or cylinder:R,H (hand length unit), a mesh
    /// (FILE.obj, FILE.stl) or an object file (FILE.yaml, FILE.json).
    #[arg(long)]
    object: String,
    /// Number of pregrasps.
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// Metric to rank by: min_singular_value, isotropy, ellipsoid_volume,
    /// dist_singular, uniformity, epsilon, force_margin (or MSVG, GII, MEV, DTSC,
    /// UOT, margin).
    #[arg(long, default_value = "isotropy")]
    metric: String,
    /// RNG seed (the same seed gives the same plan).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Friction coefficient for ε and the force margin.
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// Minimum normal force for the force margin.
    #[arg(long, default_value_t = 1.0)]
    fmin: f64,
    /// Maximum contact force for the force margin.
    #[arg(long, default_value_t = 30.0)]
    fmax: f64,
    /// Joint increment while closing (rad).
    #[arg(long, default_value_t = 0.02)]
    step: f64,
    /// Thickness (mm) of the palm of a hand without palm collision geometry: the
    /// convex hull of the finger bases thickened along the approach axis; 0: no
    /// palm.
    #[arg(long, default_value_t = 10.0)]
    palm_thickness: f64,
    /// Links and palm that end within this distance (mm) of the object without
    /// touching it are listed as the grasp's near misses.
    #[arg(long, default_value_t = 2.0)]
    near_miss: f64,
    /// Torsional coefficient e (mm) of soft-finger and complete contacts: ε's
    /// torsional edges ±μe and the force margin's cone ‖(λₜ, m/e)‖ ≤ μλₙ.
    #[arg(long, default_value_t = 2.0)]
    torsional_coefficient: f64,
    /// Friction-cone edges per contact of ε's linearisation (3 to 1000).
    #[arg(long, default_value_t = 8)]
    epsilon_edges: usize,
    /// Contact model of the planned grasps: hard_finger, soft_finger or complete
    /// (a two-finger gripper needs soft_finger).
    #[arg(long, default_value = "hard_finger")]
    contact: String,
    /// Write the JSON here instead of standard output.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the best grasp (four views) to this file (.svg or .png).
    #[arg(long)]
    figure: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    use graspkit::planning::{Metric, PlannerSettings};
    let metric = Metric::parse(&a.metric).with_context(|| {
        format!(
            "unknown metric `{}` (min_singular_value, isotropy, ellipsoid_volume, dist_singular, uniformity, epsilon, force_margin)",
            a.metric
        )
    })?;
    let contact: graspkit::model::contact::ContactType =
        serde_json::from_value(serde_json::Value::String(a.contact.clone())).map_err(|_| {
            anyhow::anyhow!(
                "--contact: unknown contact type `{}` (hard_finger, soft_finger, complete)",
                a.contact
            )
        })?;
    let settings = PlannerSettings {
        contact,
        samples: a.samples,
        seed: a.seed,
        metric,
        mu: a.mu,
        fmin: a.fmin,
        fmax: a.fmax,
        step: a.step,
        palm_thickness: a.palm_thickness,
        near_miss: a.near_miss,
        torsional_coefficient: a.torsional_coefficient,
        epsilon_edges: a.epsilon_edges,
        ..Default::default()
    };
    // The library's rules, naming the flags.
    settings.validate().map_err(|e| {
        e.renamed(|f| match f {
            "samples" | "seed" | "mu" | "fmin" | "fmax" | "step" => format!("--{f}"),
            "palm_thickness" => "--palm-thickness".into(),
            "near_miss" => "--near-miss".into(),
            "torsional_coefficient" => "--torsional-coefficient".into(),
            "epsilon_edges" => "--epsilon-edges".into(),
            other => other.into(),
        })
    })?;
    // A progress bar on a terminal; indicatif hides it when stderr is not one.
    let bar = indicatif::ProgressBar::new(a.samples as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} pregrasps {elapsed}")
            .expect("static template"),
    );
    // Check the figure's format before the (long) run.
    let figure_format = match &a.figure {
        Some(path) => Some(graspkit::plot::ImageFormat::from_path(path).map_err(|_| {
            anyhow::anyhow!(
                "--figure {}: the file name must end in .svg or .png",
                path.display()
            )
        })?),
        None => None,
    };
    let run = graspkit::report::plan::run_plan(&a.hand, &a.object, &settings, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if let (Some(path), Some(format)) = (&a.figure, figure_format) {
        let best = run.plan.best().with_context(|| {
            format!(
                "--figure {}: no grasp was kept, nothing to draw",
                path.display()
            )
        })?;
        use graspkit::plot::View;
        let fig = graspkit::plot::plan_figure::plan_figure(
            &run.hand,
            &run.object,
            best,
            run.plan.metric,
            vec![View::Iso, View::Front, View::Top, View::Side],
        )?;
        let bytes = fig.render(format)?;
        std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))?;
    }
    let report = run.report;
    let text = serde_json::to_string_pretty(&report)?;
    match a.out {
        Some(path) => {
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?
        }
        None => println!("{text}"),
    }
    Ok(())
}
