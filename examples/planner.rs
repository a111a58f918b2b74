//! SynGrasp user guide §3.6 (`GraspPlannerExample.m`): the grasp planner on a
//! primitive object. The three-fingered hand grasps a 60 mm cube; 100 seeded
//! pregrasps on a sphere around it approach until a link touches, close every
//! finger until its links touch, and are ranked by the grasp isotropy index
//! (SynGrasp's `gii`). The best grasp is rebuilt as a grasp model, its optimal
//! squeezing forces are computed, and a four-view figure is written.
//!
//! ```sh
//! cargo run --release --example planner [-- FIGURE.png|FIGURE.svg]
//! ```

#[path = "support/mod.rs"]
mod support;

use anyhow::{anyhow, Result};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::forces::{ForceOptimizer, ForceSettings, ForceSolution};
use graspkit::formats::builtin;
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::grasp::{GraspModel, ObjectSpec, StiffnessSpec};
use graspkit::model::hand::HandModel;
use graspkit::model::object::GraspObject;
use graspkit::model::synergy::Synergies;
use graspkit::planning::{plan, Metric, Plan, PlannedGrasp, PlannerSettings};
use graspkit::plot::plan_figure::plan_figure;
use graspkit::plot::scene::{Color, Layer, LegendKind, Shape};
use graspkit::plot::{Figure, View};
use graspkit::report::plan::open_configuration;
use nalgebra::Vector3;

/// The hand, object and settings of the example.
pub fn settings() -> PlannerSettings {
    PlannerSettings {
        samples: 100,
        seed: 1,
        metric: Metric::Isotropy,
        ..PlannerSettings::default()
    }
}

/// Everything the example computes.
pub struct Planned {
    /// The hand.
    pub hand: HandModel,
    /// The object.
    pub object: GraspObject,
    /// The settings used.
    pub settings: PlannerSettings,
    /// The ranked plan.
    pub plan: Plan,
    /// The best grasp as a fully actuated hard-finger grasp model.
    pub model: GraspModel,
    /// Its analysis.
    pub ws: GraspWorkspace,
    /// Its optimal squeezing forces (no external load, maximum friction margin).
    pub forces: ForceSolution,
}

/// Rebuilds a planned grasp as a grasp model (hard fingers at the detected
/// contacts, inward normals from the object's surface, the object's centre) and
/// analyses it at the grasp's hand pose.
///
/// # Errors
/// A singular grasp or invalid contacts.
pub fn grasp_model(
    hand: &HandModel,
    object: &GraspObject,
    g: &PlannedGrasp,
) -> Result<(GraspModel, GraspWorkspace)> {
    let contacts = g
        .hand
        .contacts
        .iter()
        .map(|c| Contact::on_link(c.finger, c.link, c.alpha, ContactType::HardFinger))
        .collect();
    let spec = ObjectSpec {
        center: Some(object.center()),
        normals: Some(g.hand.contacts.iter().map(|c| -c.object_normal).collect()),
    };
    let model = GraspModel::new(
        hand.clone(),
        Synergies::identity(g.hand.q.clone()),
        contacts,
        spec,
        &StiffnessSpec::default(),
    )?;
    let mut ws = GraspWorkspace::new(&model);
    ws.grasp.kin.world_from_hand = g.hand.pose;
    let status = update(&model, &mut ws, g.hand.q.as_slice())?;
    if status != GraspStatus::Ok {
        return Err(anyhow!("best grasp: {status:?}"));
    }
    Ok((model, ws))
}

/// Runs the planner and analyses the best grasp.
///
/// # Errors
/// No grasp kept, or a planner error.
pub fn compute() -> Result<Planned> {
    let hand = builtin::hand("three_fingered")?;
    let object = GraspObject::parse("box:60,60,60")?;
    let settings = settings();
    let plan = plan(
        &hand,
        &object,
        &open_configuration(&hand),
        &settings,
        &|| {},
    )?;
    let best = plan.best().ok_or_else(|| anyhow!("no grasp kept"))?;
    let (model, ws) = grasp_model(&hand, &object, best)?;
    let force = ForceSettings {
        mu: settings.mu,
        fmin: settings.fmin,
        fmax: settings.fmax,
        ..ForceSettings::default()
    };
    let forces = ForceOptimizer::new(&model, force)?
        .solve(&model, &ws, &[0.0; 6])?
        .clone();
    Ok(Planned {
        hand,
        object,
        settings,
        plan,
        model,
        ws,
        forces,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| support::num(x).trim().to_string())
}

/// The results in readable form.
pub fn report(p: &Planned) -> String {
    let mut s = format!(
        "Grasp planner (SynGrasp §3.6): hand `{}`, object box 60 × 60 × 60 {}, {} pregrasps (seed {}), ranked by {}\n",
        p.hand.name,
        p.hand.length_unit,
        p.settings.samples,
        p.settings.seed,
        p.plan.metric.name()
    );
    s += &format!(
        "kept {} grasps, dropped {} (too few contacts or singular)\n\n",
        p.plan.ranked.len(),
        p.plan.dropped.len()
    );
    s += " rank  pregrasp  contacts   isotropy   min σ(G)   ellipsoid vol.  ε (Ferrari–Canny)  force margin\n";
    for (rank, g) in p.plan.ranked.iter().take(8).enumerate() {
        s += &format!(
            " {:>4}  {:>8}  {:>8}  {:>10}  {:>9}  {:>14}  {:>17}  {:>12}\n",
            rank + 1,
            g.index,
            g.hand.contacts.len(),
            opt(g.metric(Metric::Isotropy)),
            opt(g.metric(Metric::MinSingularValue)),
            opt(g.metric(Metric::EllipsoidVolume)),
            opt(g.metric(Metric::Epsilon)),
            opt(g.metric(Metric::ForceMargin)),
        );
    }
    let Some(best) = p.plan.best() else {
        return s;
    };
    s += &format!(
        "\nBest grasp: pregrasp {}, hand at [{:.1}, {:.1}, {:.1}] {}\n",
        best.index,
        best.hand.pose.translation.x,
        best.hand.pose.translation.y,
        best.hand.pose.translation.z,
        p.hand.length_unit
    );
    s += &support::vector("  q", &best.hand.q);
    for c in &best.hand.contacts {
        s += &format!(
            "  contact: {} link {} α = {:.3}, on the object at [{:.2}, {:.2}, {:.2}], gap {:.3}\n",
            p.hand.fingers[c.finger].name,
            c.link,
            c.alpha,
            c.object_point.x,
            c.object_point.y,
            c.object_point.z,
            c.gap
        );
    }
    s += &support::matrix("  grasp matrix G", &p.ws.grasp.g);
    let f = &p.forces;
    if !f.is_optimal() {
        s += "  (the isotropy index ranks G alone, as SynGrasp does: it does not ask whether the hand can squeeze)\n";
    }
    s += &format!(
        "  optimal squeeze (μ = {}, {} ≤ λₙ, ‖f‖ ≤ {}): {}, friction margin {:.3}, ‖G λ‖ = {:.1e}\n",
        p.settings.mu,
        p.settings.fmin,
        p.settings.fmax,
        f.status.as_str(),
        f.friction_margin,
        (&p.ws.grasp.g * &f.lambda).norm()
    );
    for (i, c) in f.contacts.iter().enumerate() {
        s += &format!(
            "    contact {i}: λₙ = {:.3}, |λₜ| = {:.3}\n",
            c.normal_force,
            c.tangential_force.norm()
        );
    }
    s
}

/// The best grasp in four views, with its optimal contact forces.
///
/// # Errors
/// No grasp kept.
pub fn figure(p: &Planned) -> Result<Figure> {
    let best = p.plan.best().ok_or_else(|| anyhow!("no grasp kept"))?;
    let mut fig = plan_figure(&p.hand, &p.object, best, p.plan.metric, View::ALL.to_vec())?;
    if p.forces.is_optimal() {
        let red = Color::rgb(200, 20, 60);
        let forces: Vec<Vector3<f64>> = (0..p.model.nc())
            .map(|i| Vector3::from_column_slice(&p.forces.lambda.as_slice()[3 * i..3 * i + 3]))
            .collect();
        let max = forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
        // The longest force drawn as 40 % of the object's size.
        let k = if max > 0.0 { 24.0 / max } else { 1.0 };
        for (c, f) in best.hand.contacts.iter().zip(&forces) {
            fig.scene.push(
                Layer::Arrow,
                red,
                Shape::Arrow {
                    from: c.object_point,
                    vector: f * k,
                    width: 3.0,
                },
            );
        }
        fig.scene.legend(
            format!(
                "optimal squeezing forces, largest {:.2} N drawn 24 {}",
                max, p.hand.length_unit
            ),
            red,
            LegendKind::Arrow,
        );
    }
    Ok(fig)
}

fn main() -> Result<()> {
    let p = compute()?;
    print!("{}", report(&p));
    let path = support::figure_path("planner");
    support::write_figure(&figure(&p)?, &path)?;
    println!("\nfigure: {}", path.display());
    Ok(())
}
