//! SynGrasp's `SGslide`: a hand pressed against an environmental constraint
//! through a compliant wrist. The paradigmatic hand (Santello mean posture)
//! touches a fixed surface with its index, middle and ring fingertips; the
//! surface normal is opposite to the mean direction of the three distal phalanges.
//! The wrist reference moves 2 mm into the surface and 0.5 mm along it; the
//! joint references stay. The compliant equilibrium
//! (`graspkit::analysis::slide::slide`) gives the joint and wrist displacements and the
//! contact forces, and each contact sticks or slides by its friction cone (μ = 0.8, the value of SynGrasp's `example.m`).
//!
//! Stiffness: contacts 1 N/mm, joints 1000 N·mm/rad, wrist 5 N/mm in translation
//! and 2·10⁵ N·mm/rad in rotation.
//!
//! ```sh
//! cargo run --example slide [-- FIGURE.png|FIGURE.svg]
//! ```

#[path = "support/mod.rs"]
mod support;

use anyhow::{anyhow, Result};
use graspkit::analysis::slide::{
    friction_state, slide, wrist_jacobian, ContactFriction, SlideSolution,
};
use graspkit::formats::builtin;
use graspkit::model::contact::{Contact, ContactType};
use graspkit::model::grasp::{update_geometry, GraspData, GraspModel, ObjectSpec, StiffnessSpec};
use graspkit::plot::figure::{add_hand, hand_size, CONTACT};
use graspkit::plot::scene::{Color, Layer, LegendKind, Scene, Shape};
use graspkit::plot::{Figure, View};
use nalgebra::{DMatrix, DVector, Point3, Vector3};

/// Friction coefficient of the surface.
pub const MU: f64 = 0.8;
/// Contact stiffness, N/mm.
pub const KC: f64 = 1.0;
/// Joint stiffness, N·mm/rad.
pub const KQ: f64 = 1000.0;
/// Wrist stiffness: translation N/mm, rotation N·mm/rad.
pub const KW: [f64; 6] = [5.0, 5.0, 5.0, 2e5, 2e5, 2e5];
/// Wrist reference: into the surface and along it, mm.
pub const PUSH: f64 = 2.0;
/// Wrist reference along the surface, mm.
pub const SHIFT: f64 = 0.5;

/// Everything the example computes.
pub struct Slide {
    /// Grasp model of the hand with its environment contacts.
    pub model: GraspModel,
    /// Geometry (contact points, J).
    pub data: GraspData,
    /// Outward surface normal (from the surface toward the hand).
    pub normal: Vector3<f64>,
    /// Direction of the sideways wrist reference.
    pub tangent: Vector3<f64>,
    /// The contacts' translational Jacobian rows (3nc × nq).
    pub j: DMatrix<f64>,
    /// Wrist Jacobian (3nc × 6).
    pub jw: DMatrix<f64>,
    /// Kc, Kq, Kw.
    pub kc: DMatrix<f64>,
    /// Joint stiffness.
    pub kq: DMatrix<f64>,
    /// Wrist stiffness.
    pub kw: DMatrix<f64>,
    /// The reference change (joints, then wrist).
    pub dqr: DVector<f64>,
    /// The compliant response.
    pub solution: SlideSolution,
    /// Stick or slide, per contact.
    pub friction: Vec<ContactFriction>,
}

/// Runs the example.
///
/// # Errors
/// Only if the built-in hand changed.
pub fn compute() -> Result<Slide> {
    let hand = builtin::hand("paradigmatic")?;
    let syn = builtin::synergies("santello")?.synergies(None)?;
    let q = syn.q0.clone();
    let contacts: Vec<Contact> = [1, 2, 3]
        .iter()
        .map(|&finger| Contact::on_link(finger, 3, 1.0, ContactType::HardFinger))
        .collect();
    let nq = hand.nq;
    let model = GraspModel::new(
        hand,
        graspkit::model::synergy::Synergies::identity(q.clone()),
        contacts,
        ObjectSpec::default(),
        &StiffnessSpec::default(),
    )?;
    let mut data = GraspData::new(&model);
    update_geometry(&model, &mut data, q.as_slice())?;
    // Surface normal: against the mean pointing direction of the distal phalanges.
    let mut d = Vector3::zeros();
    for c in &model.contacts {
        let (a, b) = data.kin.link_segments[model.hand.fingers[c.finger].first_joint + c.link];
        d += (b - a).normalize();
    }
    let normal = -d.normalize();
    let tangent = normal.cross(&Vector3::x()).normalize();
    let nc = model.nc();
    let j = data.j.rows(0, 3 * nc).into_owned();
    let wrist = Point3::from(data.kin.world_from_hand.translation.vector);
    let jw = wrist_jacobian(&data.contact_points, &wrist);
    let kc = DMatrix::from_diagonal_element(3 * nc, 3 * nc, KC);
    let kq = DMatrix::from_diagonal_element(nq, nq, KQ);
    let kw = DMatrix::from_diagonal(&DVector::from_column_slice(&KW));
    let mut dqr = DVector::zeros(nq + 6);
    let push = -normal * PUSH + tangent * SHIFT;
    dqr.rows_mut(nq, 3).copy_from(&push);
    let solution = slide(&j, &jw, &kc, &kq, &kw, &dqr)
        .ok_or_else(|| anyhow!("the compliant system is singular"))?;
    let normals = vec![normal; nc];
    let friction = friction_state(&solution.lambda, &normals, MU);
    Ok(Slide {
        model,
        data,
        normal,
        tangent,
        j,
        jw,
        kc,
        kq,
        kw,
        dqr,
        solution,
        friction,
    })
}

/// The results in readable form.
pub fn report(s: &Slide) -> String {
    let sol = &s.solution;
    let mut out = format!(
        "Sliding on an environmental constraint (SynGrasp's SGslide): paradigmatic hand, index, middle and ring fingertips on a surface, μ = {MU}\n\
         stiffness: contacts {KC} N/mm, joints {KQ} N·mm/rad, wrist {} N/mm / {} N·mm/rad\n\n",
        KW[0], KW[3]
    );
    out += &format!(
        "surface normal n = [{:.3}, {:.3}, {:.3}], wrist reference: {PUSH} mm into the surface, {SHIFT} mm along t = [{:.3}, {:.3}, {:.3}]\n",
        s.normal.x, s.normal.y, s.normal.z, s.tangent.x, s.tangent.y, s.tangent.z
    );
    out += &support::vector("wrist displacement (mm, rad)", &sol.delta_wrist);
    out += &support::vector("joint displacement δq (rad)", &sol.delta_q);
    out += &support::vector("contact displacement δc (mm)", &sol.delta_c);
    out += &support::vector("contact forces on the surface λ (N)", &sol.lambda);
    let names = ["index", "middle", "ring"];
    for (i, f) in s.friction.iter().enumerate() {
        out += &format!(
            "  {:<6}: normal load {:>7.3} N, tangential {:>7.3} N, ratio {:.3} → {}\n",
            names[i],
            f.normal_load,
            f.tangential,
            f.tangential / f.normal_load,
            if f.sliding { "slides" } else { "sticks" }
        );
    }
    let nq = s.model.nq();
    let wrench = sol.tau.rows(nq, 6);
    out += &format!(
        "wrist load J_wᵀλ = [{}] (N, N·mm); balances the wrist spring Kw (δw_r − δw)\n",
        wrench
            .iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    out
}

/// The hand, the surface patches at the contacts, normals and contact forces.
pub fn figure(s: &Slide) -> Figure {
    let mut scene = Scene::default();
    add_hand(&mut scene, &s.model.hand, &s.data.kin, 0.0);
    let size = hand_size(&s.data.kin);
    let surface = Color::rgb(150, 120, 90).alpha(0.35);
    let (t1, t2) = graspkit::plot::scene::orthonormal_complement(&s.normal);
    let half = 0.08 * size;
    let force = Color::rgb(200, 20, 60);
    let normal = Color::rgb(110, 60, 170);
    let max = (0..s.model.nc())
        .map(|i| s.solution.lambda.fixed_rows::<3>(3 * i).norm())
        .fold(0.0, f64::max);
    let k = if max > 0.0 { 0.25 * size / max } else { 1.0 };
    for (i, p) in s.data.contact_points.iter().enumerate() {
        let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .iter()
            .map(|(a, b)| p + (t1 * *a + t2 * *b) * half)
            .collect();
        scene.push(
            Layer::Solid,
            surface,
            Shape::Hull {
                points: corners,
                edges: vec![(0, 1), (1, 2), (2, 3), (3, 0)],
            },
        );
        scene.push(
            Layer::Marker,
            CONTACT,
            Shape::Dot {
                p: *p,
                radius: 5.5,
                outline: !s.friction[i].sliding,
            },
        );
        scene.push(
            Layer::Arrow,
            normal,
            Shape::Arrow {
                from: *p,
                vector: s.normal * (0.1 * size),
                width: 2.0,
            },
        );
        scene.push(
            Layer::Arrow,
            force,
            Shape::Arrow {
                from: *p,
                vector: s.solution.lambda.fixed_rows::<3>(3 * i).into_owned() * k,
                width: 3.0,
            },
        );
    }
    scene.legend("surface at the contacts", surface, LegendKind::Fill);
    scene.legend("surface normal", normal, LegendKind::Arrow);
    scene.legend(
        format!("contact forces on the surface, largest {max:.2} N"),
        force,
        LegendKind::Arrow,
    );
    scene.legend("contacts (outlined: sticking)", CONTACT, LegendKind::Dot);
    let sliding: Vec<&str> = ["index", "middle", "ring"]
        .iter()
        .zip(&s.friction)
        .filter(|(_, f)| f.sliding)
        .map(|(n, _)| *n)
        .collect();
    Figure {
        title: "hand on an environmental constraint (SGslide)".into(),
        subtitle: format!(
            "wrist pushed {PUSH} mm into the surface and {SHIFT} mm along it · μ = {MU} · sliding: {}",
            if sliding.is_empty() {
                "none".to_string()
            } else {
                sliding.join(", ")
            }
        ),
        unit: s.model.hand.length_unit.clone(),
        scene,
        views: View::ALL.to_vec(),
        size: (1500, 1150),
    }
}

fn main() -> Result<()> {
    let s = compute()?;
    print!("{}", report(&s));
    let path = support::figure_path("slide");
    support::write_figure(&figure(&s), &path)?;
    println!("\nfigure: {}", path.display());
    Ok(())
}
