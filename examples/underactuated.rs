//! SynGrasp user guide §3.5: underactuated hands (`SGexampleUnderactuated`,
//! `SGexampleUnderactuatedNL`). SynGrasp's three-finger, six-joint
//! `SGunderActuated1` hand grasps an object with its fingertips in two versions:
//!
//! 1. **Tendon-driven**: one tendon per finger on pulleys of radii r₁ = r₂ = 10 mm.
//!    The actuation matrix S (from [`graspkit::model::underactuation::TendonActuation`])
//!    has one active column per tendon and passive columns spanning the null
//!    space of the tendon constraint R q = z_a; unit stiffness, as in SynGrasp.
//! 2. **Four-bar linkage**: the distal joint of each finger is driven through a
//!    four-bar linkage (a₁ = 38, a₂ = 20, a₃ = 35, a₄ = 15 mm, α = 3π/4) at
//!    z_a = π/10, z_p = 3π/4; S(z_p) = [1 dγ/dz_p; 0 1] per finger
//!    ([`graspkit::model::underactuation::FourBarLinkage`]), Kq = 100 I, Kc = I,
//!    Kz = diag(1, 1, 1, 100, 100, 100) (actuators, then passive springs).
//!
//! For each: S, the grasp stiffness K, the contact forces and joint motions the
//! actuators produce (P and Q restricted to the active columns, SynGrasp's
//! `lambdaC` and `deltaQ`), the controllable internal forces, and a figure.
//!
//! ```sh
//! cargo run --example underactuated [-- FIGURE_DIRECTORY]
//! ```

#[path = "support/mod.rs"]
mod support;

use anyhow::{anyhow, Result};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::formats::builtin;
use graspkit::formats::scenario::{
    ContactEntry, JointValues, Scenario, StiffnessBlock, StiffnessValue, SynergySpec,
};
use graspkit::model::contact::ContactType;
use graspkit::model::grasp::GraspModel;
use graspkit::model::underactuation::{FourBarLinkage, LinkageActuation, TendonActuation};
use graspkit::plot::figure::scenario_figure;
use graspkit::plot::{Figure, PlotOptions, Show, View};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// One analysed underactuated grasp.
pub struct Underactuated {
    /// Which version (for the report).
    pub title: String,
    /// The scenario built from the actuation (drawable with `graspkit plot`).
    pub scenario: Scenario,
    /// The grasp model.
    pub model: GraspModel,
    /// The analysis.
    pub ws: GraspWorkspace,
    /// Number of active coordinates (the first columns of S).
    pub n_active: usize,
}

/// Both versions of the example.
pub struct Examples {
    /// The tendon-driven hand.
    pub tendon: Underactuated,
    /// The tendon actuation (routing matrix, S).
    pub tendons: TendonActuation,
    /// The four-bar linkage hand.
    pub linkage: Underactuated,
    /// The linkage actuation.
    pub linkages: LinkageActuation,
    /// Its coordinates z_a, z_p per finger.
    pub za: Vec<f64>,
    /// z_p per finger.
    pub zp: Vec<f64>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

fn fingertips() -> Vec<ContactEntry> {
    (0..3)
        .map(|finger| ContactEntry::on_link(finger, 1, 1.0, ContactType::HardFinger))
        .collect()
}

fn analyse(
    title: &str,
    name: &str,
    q: DVector<f64>,
    s: &DMatrix<f64>,
    stiffness: StiffnessBlock,
    n_active: usize,
) -> Result<Underactuated> {
    let mut delta_zr = vec![0.0; s.ncols()];
    delta_zr[0] = 1.0;
    let scenario = Scenario {
        name: name.into(),
        hand: "underactuated1".into(),
        q: JointValues::Values(q.iter().copied().collect()),
        synergies: Some(SynergySpec::Matrix(rows(s))),
        contacts: fingertips(),
        object: None,
        stiffness: Some(stiffness),
        delta_zr: Some(delta_zr),
        force: None,
        ferrari_canny: None,
        base_dir: None,
    };
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let status = update(&model, &mut ws, q.as_slice())?;
    if status != GraspStatus::Ok {
        return Err(anyhow!("{name}: {status:?}"));
    }
    Ok(Underactuated {
        title: title.into(),
        scenario,
        model,
        ws,
        n_active,
    })
}

/// Runs both versions.
///
/// # Errors
/// Only if the built-in hand changed.
pub fn compute() -> Result<Examples> {
    let hand = builtin::hand("underactuated1")?;
    // 1. Tendons (SGexampleUnderactuated).
    let qm = DVector::from_vec(vec![
        PI / 4.0,
        PI / 2.0,
        PI / 4.0,
        PI / 2.0,
        PI / 4.0,
        PI / 2.0,
    ]);
    let tendons = TendonActuation::per_finger(&hand, &vec![vec![10.0, 10.0]; 3])?;
    let tendon = analyse(
        "tendon-driven (pulley radii 10, 10 mm)",
        "underactuated_tendon",
        qm,
        &tendons.actuation_matrix(),
        StiffnessBlock::default(),
        tendons.n_active(),
    )?;
    // 2. Four-bar linkage (SGexampleUnderactuatedNL).
    let linkages = LinkageActuation {
        linkages: vec![FourBarLinkage::syngrasp_example(); 3],
        first_joint: hand.fingers.iter().map(|f| f.first_joint).collect(),
        nq: hand.nq,
    };
    let za = vec![PI / 10.0; 3];
    let zp = vec![0.75 * PI; 3];
    let q = linkages.joint_values(&za, &zp)?;
    let s = linkages.actuation_matrix(&za, &zp)?;
    let kz = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 1.0, 1.0, 100.0, 100.0, 100.0]));
    let linkage = analyse(
        "four-bar linkage (a = 38, 20, 35, 15 mm, α = 3π/4)",
        "underactuated_fourbar",
        q,
        &s,
        StiffnessBlock {
            contact: Some(StiffnessValue::Scalar(1.0)),
            joint: Some(StiffnessValue::Scalar(100.0)),
            synergy: Some(StiffnessValue::Matrix(rows(&kz))),
            wrist: None,
        },
        3,
    )?;
    Ok(Examples {
        tendon,
        tendons,
        linkage,
        linkages,
        za,
        zp,
    })
}

fn report_one(u: &Underactuated) -> String {
    use support::matrix;
    let (m, ws) = (&u.model, &u.ws);
    let mut s = format!("\n== {} ==\n", u.title);
    s += &support::vector("q", &ws.grasp.kin.q);
    s += &matrix("S (active columns first, then passive)", m.synergies.s());
    s += &matrix(
        "grasp stiffness K",
        &DMatrix::from_fn(6, 6, |r, c| ws.stiffness.k[(r, c)]),
    );
    let p_active = ws.qs.p.columns(0, u.n_active).into_owned();
    let q_active = ws.qs.q.columns(0, u.n_active).into_owned();
    s += &matrix(
        "contact forces per unit actuator input (P, active columns; SynGrasp's lambdaC)",
        &p_active,
    );
    s += &matrix(
        "joint motions per unit actuator input (Q, active columns; SynGrasp's deltaQ)",
        &q_active,
    );
    s += &format!(
        "controllable internal forces: dim R(P) = {}, rigid-body motions: dim N(P) = {}\n",
        ws.subspaces.internal_forces_dim(),
        ws.subspaces.rigid_body_dim()
    );
    s += &format!(
        "‖G P‖ = {:.1e} (the actuators squeeze: the object stays in equilibrium)\n",
        (&ws.grasp.g * &ws.qs.p).norm()
    );
    s
}

/// The results in readable form.
pub fn report(e: &Examples) -> String {
    let mut s = String::from(
        "Underactuated hands (SynGrasp §3.5): SGunderActuated1, three fingers × two joints, fingertip contacts, mm\n",
    );
    s += &support::matrix(
        "\ntendon routing matrix R (tendon displacement per joint rotation)",
        &e.tendons.routing_matrix(),
    );
    s += &support::matrix(
        "R S (= [I 0]: the passive columns keep every tendon length)",
        &(e.tendons.routing_matrix() * e.tendons.actuation_matrix()),
    );
    s += &report_one(&e.tendon);
    let l = &e.linkages.linkages[0];
    s += &format!(
        "\nfour-bar linkage at z_a = {:.4}, z_p = {:.4}: γ = {:.4} rad, dγ/dz_p = {:.6}\n",
        e.za[0],
        e.zp[0],
        l.gamma(e.zp[0]).unwrap_or(f64::NAN),
        l.dgamma_dzp(e.zp[0]).unwrap_or(f64::NAN)
    );
    s += &report_one(&e.linkage);
    s
}

/// A figure of one version: hand, contacts, object, and the motion and force
/// changes of the first actuator (Δz_r = e₁).
///
/// # Errors
/// As [`scenario_figure`].
pub fn figure(u: &Underactuated) -> Result<Figure> {
    let opts = PlotOptions {
        views: View::ALL.to_vec(),
        show: vec![Show::Hand, Show::Contacts, Show::Object, Show::Motion],
        ..PlotOptions::default()
    };
    let mut f = scenario_figure(&u.scenario, &opts)?;
    f.title = format!("underactuated hand: {}", u.title);
    Ok(f)
}

fn main() -> Result<()> {
    let e = compute()?;
    print!("{}", report(&e));
    println!();
    for u in [&e.tendon, &e.linkage] {
        let path = support::figure_in_dir(&u.scenario.name);
        support::write_figure(&figure(u)?, &path)?;
        println!("figure: {}", path.display());
    }
    Ok(())
}
