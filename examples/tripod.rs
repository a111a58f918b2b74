//! SynGrasp user guide §3.2: the paradigmatic hand with the first four Santello
//! synergies holds an object in a tripod grasp (thumb, index and middle
//! fingertips, hard-finger contacts) — SynGrasp's `example.m`.
//!
//! Prints the grasp matrices, the quasi-static maps V and P, the response to
//! Δz_r = [0 1 0 0], the controllable internal forces R(P), the rigid-body
//! motions N(P), the optimal grasping forces (clarabel, friction margin), the
//! kinematic and force manipulability, and writes a four-view figure.
//!
//! ```sh
//! cargo run --example tripod [-- FIGURE.png|FIGURE.svg]
//! ```

#[path = "support/mod.rs"]
mod support;

use anyhow::{anyhow, Result};
use graspkit::analysis::manipulability::{
    force_manipulability, homogeneous_solution, kinematic_manipulability, HomogeneousSolution,
    Manipulability,
};
use graspkit::analysis::quasistatic::{quasistatic_solution, QuasiStaticSolution};
use graspkit::analysis::subspace::{rigid_body_motions, RigidBodyMotions};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::forces::{ForceOptimizer, ForceSettings, ForceSolution};
use graspkit::formats::scenario::Scenario;
use graspkit::model::grasp::GraspModel;
use graspkit::plot::figure::scenario_figure;
use graspkit::plot::{Figure, PlotOptions, Show, View};
use nalgebra::{DMatrix, DVector};

/// The scenario of the example (the project's default, `config/scenarios/tripod.json`).
pub const SCENARIO: &str = include_str!("../config/scenarios/tripod.json");

/// Everything the example computes.
pub struct Tripod {
    /// The scenario (hand, posture, contacts, Δz_r, force bounds).
    pub scenario: Scenario,
    /// The grasp model.
    pub model: GraspModel,
    /// The analysis at the scenario's posture.
    pub ws: GraspWorkspace,
    /// Δz_r of the scenario.
    pub delta_zr: DVector<f64>,
    /// Quasi-static response to Δz_r (SGquasistatic).
    pub response: QuasiStaticSolution,
    /// Controllable internal forces E = R(P) (orthonormal, nl × nh).
    pub internal_forces: DMatrix<f64>,
    /// Rigid-body motions (SGrbMotions) over an orthonormal basis of N(P).
    pub rigid_body: RigidBodyMotions,
    /// External wrench the optimal forces balance (zero: pure squeeze).
    pub wrench: [f64; 6],
    /// Optimal contact forces (maximum friction margin).
    pub forces: ForceSolution,
    /// Homogeneous solution Γ of the quasi-static system (SGquasistaticHsolution).
    pub gamma: HomogeneousSolution,
    /// Kinematic manipulability of the rigid-body motions (SGkinManipulability).
    pub kinematic: Manipulability,
    /// Force manipulability (SGforceManipulability).
    pub force: Manipulability,
}

/// Runs the whole analysis.
///
/// # Errors
/// Only if the shipped scenario stopped being valid.
pub fn compute() -> Result<Tripod> {
    let scenario = Scenario::from_json(SCENARIO)?;
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let status = update(&model, &mut ws, q.as_slice())?;
    if status != GraspStatus::Ok {
        return Err(anyhow!("tripod grasp analysis: {status:?}"));
    }
    let delta_zr = DVector::from_vec(
        scenario
            .delta_zr
            .clone()
            .ok_or_else(|| anyhow!("scenario has no delta_zr"))?,
    );
    let response = quasistatic_solution(&model, &ws.qs, &delta_zr);
    let internal_forces = ws.subspaces.internal_forces().into_owned();
    let rigid_body = rigid_body_motions(&ws.qs, &ws.subspaces.rb_zr().into_owned());
    let f = scenario
        .force
        .as_ref()
        .ok_or_else(|| anyhow!("scenario has no force block"))?;
    let settings = ForceSettings {
        mu: f.mu,
        fmin: f.fmin,
        fmax: f.fmax,
        ..ForceSettings::default()
    };
    let wrench = [0.0; 6];
    let mut opt = ForceOptimizer::new(&model, settings)?;
    let forces = opt.solve(&model, &ws, &wrench)?.clone();
    let gamma = homogeneous_solution(&model, &ws.grasp, &ws.qs)
        .ok_or_else(|| anyhow!("homogeneous solution: singular grasp"))?;
    let kinematic = kinematic_manipulability(&gamma, None, None)
        .ok_or_else(|| anyhow!("no rigid-body motions"))?;
    let force =
        force_manipulability(&gamma, None, None).ok_or_else(|| anyhow!("force manipulability"))?;
    Ok(Tripod {
        scenario,
        model,
        ws,
        delta_zr,
        response,
        internal_forces,
        rigid_body,
        wrench,
        forces,
        gamma,
        kinematic,
        force,
    })
}

/// The results in readable form.
pub fn report(t: &Tripod) -> String {
    use support::{list, matrix, vector};
    let (m, g) = (&t.model, &t.ws.grasp);
    let mut s = String::new();
    s += &format!(
        "Tripod grasp (SynGrasp §3.2): hand `{}` ({} joints), {} Santello synergies, {} hard-finger contacts, lengths in {}\n\n",
        m.hand.name,
        m.nq(),
        m.nz(),
        m.nc(),
        m.hand.length_unit
    );
    let cp = DMatrix::from_fn(m.nc(), 3, |i, k| g.contact_points[i][k]);
    s += &matrix("contact points (rows)", &cp);
    s += &format!(
        "object centre = [{:.3}, {:.3}, {:.3}]\n\n",
        g.object_center.x, g.object_center.y, g.object_center.z
    );
    s += &matrix("grasp matrix G", &g.g);
    s += &matrix("J S (contact motion per synergy)", &g.js);
    s += "\nQuasi-static maps (unit stiffness):\n";
    s += &matrix("V: Δz_r → object motion Δu", &t.ws.qs.v);
    s += &matrix("P: Δz_r → contact forces Δλ", &t.ws.qs.p);
    s += &format!("\nResponse to Δz_r = {:?}:\n", t.delta_zr.as_slice());
    s += &vector("Δu (object motion)", &t.response.delta_u);
    s += &vector("Δλ (contact forces)", &t.response.delta_lambda);
    s += &vector("Δq (joint motion)", &t.response.delta_q);
    s += &format!(
        "\nControllable internal forces: dim R(P) = {}\n",
        t.internal_forces.ncols()
    );
    s += &matrix("E (orthonormal basis of R(P))", &t.internal_forces);
    s += &format!(
        "‖G E‖ = {:.2e} (internal forces are self-balanced)\n",
        (&g.g * &t.internal_forces).norm()
    );
    s += &format!(
        "\nRigid-body motions: dim N(P) = {}\n",
        t.rigid_body.zrb.ncols()
    );
    s += &matrix("Zrb (synergy references)", &t.rigid_body.zrb);
    s += &matrix("Urb (object motions)", &t.rigid_body.urb);
    s += &format!(
        "‖P Zrb‖ = {:.2e} (no contact force changes)\n",
        t.rigid_body.lrb.norm()
    );
    let f = &t.forces;
    s += &format!(
        "\nOptimal grasping forces (max friction margin, μ = {}, {} ≤ λₙ, ‖f‖ ≤ {}): {}\n",
        t.scenario.force.as_ref().map_or(0.0, |f| f.mu),
        t.scenario.force.as_ref().map_or(0.0, |f| f.fmin),
        t.scenario.force.as_ref().map_or(0.0, |f| f.fmax),
        f.status.as_str()
    );
    s += &vector("λ", &f.lambda);
    for (i, c) in f.contacts.iter().enumerate() {
        s += &format!(
            "  contact {i}: λₙ = {:.3} N, |λₜ| = {:.3} N, margin = {:.3} N, angle to normal = {:.1}°\n",
            c.normal_force,
            c.tangential_force.norm(),
            c.margin.unwrap_or(f64::NAN),
            c.angle.to_degrees()
        );
    }
    s += &format!(
        "  friction margin {:.4} N; ‖G λ + w‖ = {:.2e}\n",
        f.friction_margin,
        (&g.g * &f.lambda + DVector::from_column_slice(&t.wrench)).norm(),
    );
    s += &vector("  internal-force coordinates y (λ = λ₀ + E y)", &f.y);
    s += &vector("  joint torques τ = Jᵀλ (N·mm)", &f.tau);
    s += "\nManipulability:\n";
    s += &list(
        "kinematic (rigid-body object motion² per unit z_r²), eigenvalues",
        &t.kinematic.eigenvalues,
    );
    s += &matrix(
        "  principal object motions (columns)",
        &t.kinematic.output_directions,
    );
    s += &list(
        "force (synergy effort² per unit wrench²), eigenvalues",
        &t.force.eigenvalues,
    );
    s
}

/// The four-view figure: hand, contacts, cones, optimal forces, object, the
/// response to Δz_r and the kinematic manipulability ellipsoid.
///
/// # Errors
/// As [`scenario_figure`].
pub fn figure(t: &Tripod) -> Result<Figure> {
    let opts = PlotOptions {
        views: View::ALL.to_vec(),
        show: vec![
            Show::Hand,
            Show::Contacts,
            Show::Cones,
            Show::Forces,
            Show::Object,
            Show::Motion,
            Show::Manipulability,
        ],
        ..PlotOptions::default()
    };
    Ok(scenario_figure(&t.scenario, &opts)?)
}

fn main() -> Result<()> {
    let t = compute()?;
    print!("{}", report(&t));
    let path = support::figure_path("tripod");
    support::write_figure(&figure(&t)?, &path)?;
    println!("\nfigure: {}", path.display());
    Ok(())
}
