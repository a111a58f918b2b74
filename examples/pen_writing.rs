//! SynGrasp user guide §3.3 (`SGexampleWriting`): the paradigmatic hand holds a
//! pen in a writing posture (`SGhumanWritingConf`) with the thumb and index
//! fingertips and the distal joint of the middle finger. The object frame is
//! moved from the contacts' centroid to the pen tip (the stylus frame: +12, +10,
//! −30 mm, as SynGrasp does); with the first six Santello synergies and unit
//! stiffness, the kinematic manipulability of the rigid-body motions says how
//! well the synergies move the pen tip.
//!
//! SynGrasp's example has no palm contact (the pen rests on the three finger
//! contacts). The guide's §3.3 names one, so the example then adds it
//! ([`compute_with_palm`]): a hard-finger contact fixed in the hand frame where
//! the pen leans against the hand. The pen axis (from the tip through the
//! contacts' centroid) leaves the fingers toward the wrist and the thumb and
//! meets the palm's plane (z = 0 of the hand frame: the finger bases and the
//! wrist lie in it, the fingers flex toward −z) at (−41.1, 62.3, 0) mm: level
//! with the thumb–index web (between the thumb base at y = 45 and the index base
//! at y = 73), 4 mm radial of the thumb's base: where the web of skin between
//! thumb and index, which this skeleton model does not represent, carries a pen
//! held in a tripod grip. The contact's inward normal is the palm's normal (−z)
//! made perpendicular to the pen axis (a pen pushes on the web across its
//! axis).
//!
//! What the palm contact changes: the palm's rows of J are zero, so the contact
//! pins the pen's point at the web. With SynGrasp's six synergies the
//! controllable internal forces grow from 3 to 6 dimensions and the rigid-body
//! motions drop from 3 to 0: the synergies can only squeeze the pen, not move
//! it. With nine synergies N(P) has dimension 3 (6 without the palm), and the
//! pen moves only by pivoting about the web point: the manipulability has two
//! nonzero eigenvalues (five without the palm), and the pen tip cannot move along
//! the pen axis (the translation ellipsoid is flat across it).
//!
//! ```sh
//! cargo run --example pen_writing [-- FIGURE.png|FIGURE.svg]
//! ```
//!
//! writes FIGURE (SynGrasp's grasp) and FIGURE_palm (the grasp with the palm
//! contact and nine synergies).

#[path = "support/mod.rs"]
mod support;

use anyhow::{anyhow, Result};
use graspkit::analysis::manipulability::{
    homogeneous_solution, kinematic_manipulability, Manipulability,
};
use graspkit::analysis::subspace::{rigid_body_motions, RigidBodyMotions};
use graspkit::analysis::{update, GraspStatus, GraspWorkspace};
use graspkit::formats::scenario::{ContactEntry, JointValues, ObjectBlock, Scenario, SynergySpec};
use graspkit::model::contact::ContactType;
use graspkit::model::grasp::GraspModel;
use graspkit::plot::figure::scenario_figure;
use graspkit::plot::scene::{Color, Layer, LegendKind, Shape};
use graspkit::plot::{Figure, PlotOptions, Show, View};
use nalgebra::{DMatrix, Point3, Vector3};
use std::f64::consts::PI;

/// SynGrasp's `SGhumanWritingConf` posture of the paradigmatic hand (rad).
pub const WRITING_POSTURE: [f64; 20] = [
    PI,
    0.75 * PI,
    0.3,
    0.1, // thumb
    0.15,
    0.7,
    1.5,
    0.0, // index
    0.1,
    0.7665,
    1.7598,
    0.0, // middle
    -0.1479,
    1.1946,
    1.4081,
    0.9388, // ring
    -0.3563,
    1.5801,
    1.2122,
    0.8081, // little
];

/// Offset of the pen tip from the contacts' centroid (mm), SynGrasp's example.
pub const PEN_TIP_OFFSET: [f64; 3] = [12.0, 10.0, -30.0];

/// Number of Santello synergies used (SynGrasp's example).
pub const SYNERGIES: usize = 6;

/// Synergies of the second palm case: enough for the pen to move again.
pub const PALM_SYNERGIES: usize = 9;

/// Everything the example computes for one case.
pub struct PenWriting {
    /// The scenario (drawable with `graspkit plot`).
    pub scenario: Scenario,
    /// The grasp model (object frame at the pen tip).
    pub model: GraspModel,
    /// The analysis.
    pub ws: GraspWorkspace,
    /// Number of Santello synergies.
    pub synergies: usize,
    /// Centroid of the three finger contacts (where SynGrasp's SGmakeObject
    /// puts the object).
    pub centroid: Point3<f64>,
    /// The palm contact point (hand frame = world here), when the case has one;
    /// it is the last contact.
    pub palm: Option<Point3<f64>>,
    /// Rigid-body motions of the pen over an orthonormal basis of N(P).
    pub rigid_body: RigidBodyMotions,
    /// Kinematic manipulability of the rigid-body motions at the pen tip; `None`
    /// when the synergies cannot move the pen rigidly (N(P) = {0}).
    pub kinematic: Option<Manipulability>,
}

fn contacts() -> Vec<ContactEntry> {
    let c = |finger, link| ContactEntry::on_link(finger, link, 1.0, ContactType::HardFinger);
    // Thumb and index fingertips, distal joint of the middle finger.
    vec![c(0, 3), c(1, 3), c(2, 2)]
}

/// Where the pen rests against the hand: the point where the pen axis (from
/// `tip` through `centroid`) meets the palm's plane z = 0 of the hand frame,
/// and the contact's inward normal there (the palm normal −z, perpendicular to
/// the pen axis).
pub fn palm_rest(centroid: &Point3<f64>, tip: &Point3<f64>) -> (Point3<f64>, Vector3<f64>) {
    let axis = (centroid - tip).normalize();
    let point = centroid + axis * (-centroid.z / axis.z);
    let down = -Vector3::z();
    let normal = (down - axis * axis.dot(&down)).normalize();
    (point, normal)
}

/// SynGrasp's case: three finger contacts, six synergies.
///
/// # Errors
/// Only if the built-in hand or synergies changed.
pub fn compute() -> Result<PenWriting> {
    compute_case(SYNERGIES, false)
}

/// The case with the palm contact added at [`palm_rest`], with `synergies`
/// Santello synergies.
///
/// # Errors
/// As [`compute`].
pub fn compute_with_palm(synergies: usize) -> Result<PenWriting> {
    compute_case(synergies, true)
}

/// Runs the analysis of one case.
///
/// # Errors
/// As [`compute`].
pub fn compute_case(synergies: usize, palm: bool) -> Result<PenWriting> {
    let mut scenario = Scenario {
        name: if palm {
            format!("pen_writing_palm_s{synergies}")
        } else {
            format!("pen_writing_s{synergies}")
        },
        hand: "paradigmatic".into(),
        q: JointValues::Values(WRITING_POSTURE.to_vec()),
        synergies: Some(SynergySpec::Santello(synergies)),
        contacts: contacts(),
        object: None,
        stiffness: None,
        delta_zr: None,
        force: None,
        ferrari_canny: None,
        base_dir: None,
    };
    // SGmakeObject on the three finger contacts: centre at the centroid,
    // normals toward it.
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice())?;
    let centroid = ws.grasp.object_center;
    let mut normals: Vec<[f64; 3]> = ws
        .grasp
        .contact_normals
        .iter()
        .map(|n| [n.x, n.y, n.z])
        .collect();
    // Then the object frame moves to the pen tip; the normals stay.
    let tip = centroid + Vector3::from(PEN_TIP_OFFSET);
    let palm_point = palm.then(|| {
        let (p, n) = palm_rest(&centroid, &tip);
        scenario.contacts.push(ContactEntry::on_palm(
            [p.x, p.y, p.z],
            ContactType::HardFinger,
        ));
        normals.push([n.x, n.y, n.z]);
        p
    });
    scenario.object = Some(ObjectBlock {
        center: Some([tip.x, tip.y, tip.z]),
        normals: Some(normals),
    });
    let (model, q) = scenario.build()?;
    let mut ws = GraspWorkspace::new(&model);
    let status = update(&model, &mut ws, q.as_slice())?;
    if status != GraspStatus::Ok {
        return Err(anyhow!("pen grasp: {status:?}"));
    }
    let rigid_body = rigid_body_motions(&ws.qs, &ws.subspaces.rb_zr().into_owned());
    let gamma = homogeneous_solution(&model, &ws.grasp, &ws.qs)
        .ok_or_else(|| anyhow!("homogeneous solution: singular grasp"))?;
    let kinematic = kinematic_manipulability(&gamma, None, None);
    if kinematic.is_none() && ws.subspaces.rigid_body_dim() > 0 {
        return Err(anyhow!(
            "no kinematic manipulability despite rigid-body motions"
        ));
    }
    Ok(PenWriting {
        scenario,
        model,
        ws,
        synergies,
        centroid,
        palm: palm_point,
        rigid_body,
        kinematic,
    })
}

/// The four cases compared: without and with the palm contact, with
/// [`SYNERGIES`] and [`PALM_SYNERGIES`] synergies.
///
/// # Errors
/// As [`compute`].
pub fn comparison() -> Result<Vec<PenWriting>> {
    let mut out = Vec::new();
    for nz in [SYNERGIES, PALM_SYNERGIES] {
        for palm in [false, true] {
            out.push(compute_case(nz, palm)?);
        }
    }
    Ok(out)
}

/// Velocity of the palm point under each rigid-body motion (columns, mm per unit
/// z_r): v + ω × (p − tip). Zero: the pen pivots about its rest on the palm.
pub fn palm_point_motion(p: &PenWriting) -> Option<DMatrix<f64>> {
    let point = p.palm?;
    let r = point - p.ws.grasp.object_center;
    let u = &p.rigid_body.urb;
    Some(DMatrix::from_fn(3, u.ncols(), |k, c| {
        let v = Vector3::new(u[(0, c)], u[(1, c)], u[(2, c)]);
        let w = Vector3::new(u[(3, c)], u[(4, c)], u[(5, c)]);
        (v + w.cross(&r))[k]
    }))
}

/// Semi-axes of the translational manipulability ellipsoid of the pen tip (mm
/// per unit synergy reference), largest first, and their directions.
/// Empty when the pen cannot move.
pub fn tip_ellipsoid(p: &PenWriting) -> (Vec<f64>, DMatrix<f64>) {
    let Some(kinematic) = &p.kinematic else {
        return (vec![], DMatrix::zeros(3, 0));
    };
    let ut = kinematic.output_directions.rows(0, 3).into_owned();
    let svd = ut.svd(true, false);
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let u = svd.u.unwrap_or_else(|| DMatrix::zeros(3, 0));
    let values = idx.iter().map(|&i| svd.singular_values[i]).collect();
    let dirs = DMatrix::from_fn(3, idx.len(), |r, c| u[(r, idx[c])]);
    (values, dirs)
}

/// The results of one case in readable form.
pub fn report(p: &PenWriting) -> String {
    use support::{list, matrix};
    let g = &p.ws.grasp;
    let mut s = format!(
        "Hand writing (SynGrasp §3.3): paradigmatic hand in the writing posture, {} Santello synergies, contacts: thumb tip, index tip, middle-finger distal joint{} (mm)\n\n",
        p.synergies,
        if p.palm.is_some() { ", palm (thumb–index web)" } else { "" }
    );
    s += &matrix(
        "contact points (rows)",
        &DMatrix::from_fn(p.model.nc(), 3, |i, k| g.contact_points[i][k]),
    );
    s += &format!(
        "centroid of the finger contacts [{:.2}, {:.2}, {:.2}]; pen tip (object frame) [{:.2}, {:.2}, {:.2}]\n",
        p.centroid.x, p.centroid.y, p.centroid.z, g.object_center.x, g.object_center.y, g.object_center.z
    );
    s += &matrix("grasp matrix G (about the pen tip)", &g.g);
    if p.palm.is_some() {
        s += &format!(
            "palm rows of J (9..12): max |J| = {:.1e} (the palm has no joints)\n",
            g.j.rows(9, 3).amax()
        );
    }
    s += &format!(
        "controllable internal forces: dim R(P) = {}; rigid-body motions of the pen: dim N(P) = {}\n",
        p.ws.subspaces.internal_forces_dim(),
        p.ws.subspaces.rigid_body_dim()
    );
    let Some(kinematic) = &p.kinematic else {
        s += "the synergies cannot move the pen rigidly: no manipulability of rigid-body motions\n";
        return s;
    };
    s += &matrix(
        "pen motions Urb = V Zrb (translation mm, rotation rad)",
        &p.rigid_body.urb,
    );
    s += &format!(
        "‖P Zrb‖ = {:.1e} (rigid-body motions change no contact force)\n",
        p.rigid_body.lrb.norm()
    );
    if let Some(m) = palm_point_motion(p) {
        s += &format!(
            "palm point velocity under the rigid-body motions: max {:.1e} mm per unit z_r (the pen pivots about the web)\n",
            m.amax()
        );
    }
    s += &list(
        "\nkinematic manipulability eigenvalues (‖u‖² per ‖z_r‖²)",
        &kinematic.eigenvalues,
    );
    s += &matrix(
        "principal pen motions (columns: tip translation, rotation)",
        &kinematic.output_directions,
    );
    let (axes, dirs) = tip_ellipsoid(p);
    s += &list(
        "pen-tip translation ellipsoid semi-axes (mm per unit z_r)",
        &axes,
    );
    s += &matrix("  their directions (columns)", &dirs);
    s
}

/// The comparison of the cases of [`comparison`] as a table.
pub fn comparison_table(cases: &[PenWriting]) -> String {
    let mut s = String::from(
        "contacts                      synergies  dim R(P)  dim N(P)  manipulability eigenvalues > 1e-9 · max (‖u‖²/‖z_r‖²)   tip ellipsoid semi-axes (mm/z_r)\n",
    );
    for p in cases {
        let eig: Vec<String> = p.kinematic.as_ref().map_or(vec![], |k| {
            let max = k.eigenvalues.iter().copied().fold(0.0, f64::max);
            k.eigenvalues
                .iter()
                .filter(|e| **e > 1e-9 * max)
                .map(|e| format!("{e:.4}"))
                .collect()
        });
        let (axes, _) = tip_ellipsoid(p);
        let axes: Vec<String> = axes.iter().map(|a| format!("{a:.3}")).collect();
        s += &format!(
            "{:<30}{:>9}{:>10}{:>10}  {:<55}{}\n",
            if p.palm.is_some() {
                "thumb, index, middle + palm"
            } else {
                "thumb, index, middle"
            },
            p.synergies,
            p.ws.subspaces.internal_forces_dim(),
            p.ws.subspaces.rigid_body_dim(),
            if eig.is_empty() {
                "— (the pen cannot move)".to_string()
            } else {
                eig.join(", ")
            },
            axes.join(", ")
        );
    }
    s
}

/// The hand, contacts, the pen (from the tip through the contacts' centroid) and,
/// when the pen can move, the pen-tip manipulability ellipsoid, in four views.
///
/// # Errors
/// As [`scenario_figure`].
pub fn figure(p: &PenWriting) -> Result<Figure> {
    let mut show = vec![Show::Hand, Show::Contacts];
    if p.kinematic.is_some() {
        show.push(Show::Manipulability);
    }
    let opts = PlotOptions {
        views: View::ALL.to_vec(),
        show,
        ..PlotOptions::default()
    };
    let mut f = scenario_figure(&p.scenario, &opts)?;
    let tip = p.ws.grasp.object_center;
    let axis = (p.centroid - tip).normalize();
    let pen = Color::rgb(40, 40, 160);
    // Up to the palm rest when there is one, else 60 mm past the centroid.
    let end = p.palm.map_or(p.centroid + axis * 60.0, |q| q + axis * 15.0);
    f.scene.push(
        Layer::Hand,
        pen,
        Shape::Segment {
            a: tip,
            b: end,
            width: 5.0,
        },
    );
    f.scene.push(
        Layer::Marker,
        Color::rgb(0, 0, 0),
        Shape::Dot {
            p: tip,
            radius: 5.0,
            outline: false,
        },
    );
    f.scene
        .legend("pen (tip = object frame)", pen, LegendKind::Line);
    f.title = match p.palm {
        None => format!(
            "hand writing: pen-tip manipulability ({} synergies)",
            p.synergies
        ),
        Some(_) => format!(
            "hand writing with the pen resting on the thumb–index web (palm contact, {} synergies)",
            p.synergies
        ),
    };
    Ok(f)
}

fn main() -> Result<()> {
    let cases = comparison()?;
    print!("{}", report(&cases[0]));
    println!("\nWith a palm contact where the pen rests on the thumb–index web:\n");
    print!("{}", report(&cases[3]));
    println!("\nWhat the palm contact changes:\n");
    print!("{}", comparison_table(&cases));
    let path = support::figure_path("pen_writing");
    support::write_figure(&figure(&cases[0])?, &path)?;
    let stem = path
        .file_stem()
        .map_or("pen_writing".into(), |s| s.to_string_lossy());
    let ext = path
        .extension()
        .map_or("png".into(), |s| s.to_string_lossy());
    let palm_path = path.with_file_name(format!("{stem}_palm.{ext}"));
    support::write_figure(&figure(&cases[3])?, &palm_path)?;
    println!("\nfigures: {}, {}", path.display(), palm_path.display());
    Ok(())
}
