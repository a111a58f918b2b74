//! Figures of a scenario: runs the analysis the requested items need and turns
//! its results into a [`Scene`].
//!
//! Arrow lengths of forces and motions are scaled so that the longest is a fixed
//! fraction of the hand's size; the legend states each scale in the model's unit.

use super::draw::{Figure, AXIS_X, AXIS_Y, AXIS_Z};
use super::scene::{circle, Color, Layer, LegendKind, Scene, Shape};
use super::{PlotError, PlotOptions, Show};
use crate::analysis::manipulability::{homogeneous_solution, kinematic_manipulability};
use crate::analysis::quasistatic::quasistatic_solution;
use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::forces::{ForceObjective, ForceOptimizer, ForceSettings, ForceStatus};
use crate::formats::scenario::Scenario;
use crate::formats::InputError;
use crate::model::contact::ContactType;
use crate::model::grasp::GraspModel;
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::object::{GraspObject, ObjectKind};
use nalgebra::{DVector, Isometry3, Matrix3, Point3, Vector3};

/// Finger colours (Okabe–Ito, colour-blind safe), cycled.
pub const FINGER_COLORS: [Color; 7] = [
    Color::rgb(230, 159, 0),
    Color::rgb(86, 180, 233),
    Color::rgb(0, 158, 115),
    Color::rgb(204, 121, 167),
    Color::rgb(0, 114, 178),
    Color::rgb(213, 94, 0),
    Color::rgb(120, 120, 120),
];
/// Fingertip marker colour.
pub const FINGERTIP: Color = Color::rgb(200, 0, 0);
/// Contact point colour (hard-finger contacts; the planner's contacts).
pub const CONTACT: Color = Color::rgb(20, 20, 20);
/// Soft-finger contact colour (dot and contact patch).
pub const SOFT_CONTACT: Color = Color::rgb(0, 128, 128);
/// Complete (bonded) contact colour (square).
pub const COMPLETE_CONTACT: Color = Color::rgb(128, 0, 0);
/// Palm contact colour (a larger outlined disc under the contact-type marker).
pub const PALM_CONTACT: Color = Color::rgb(150, 100, 50);
/// Joint marker colour.
pub const JOINT: Color = Color::rgb(235, 235, 235);
const PALM: Color = Color::rgb(150, 150, 150);
/// Contact normal colour.
pub const NORMAL: Color = Color::rgb(110, 60, 170);
const CONE: Color = Color::rgb(240, 200, 40);
/// Optimal contact force colour.
pub const FORCE: Color = Color::rgb(200, 20, 60);
/// Optimal contact moment colour (double-headed arrows).
pub const MOMENT: Color = Color::rgb(230, 90, 140);
/// Given contact force (`force.lambda`) colour.
pub const GIVEN_FORCE: Color = Color::rgb(30, 30, 120);
/// Contact moment variation colour (double-headed arrows).
pub const DELTA_MOMENT: Color = Color::rgb(100, 160, 230);
/// Object colour.
pub const OBJECT: Color = Color::rgb(120, 150, 200);
const CENTER: Color = Color::rgb(0, 0, 0);
const TRANSLATION: Color = Color::rgb(0, 130, 60);
const ROTATION: Color = Color::rgb(150, 90, 0);
const DELTA_FORCE: Color = Color::rgb(0, 90, 200);
/// Translational manipulability ellipsoid colour.
pub const ELLIPSOID: Color = Color::rgb(80, 200, 120);
/// Rotational manipulability ellipsoid colour.
pub const ROT_ELLIPSOID: Color = Color::rgb(230, 140, 60);

/// Width of link segments, pixels.
pub const LINK_WIDTH: f64 = 7.0;

/// The figure of a scenario with `opts`.
///
/// # Errors
/// Scenario errors (naming the field); an item whose analysis is not available
/// (for example `motion` without `delta_zr`, `forces` without a `force` block,
/// or a singular grasp).
pub fn scenario_figure(scenario: &Scenario, opts: &PlotOptions) -> Result<Figure, PlotError> {
    let a = Analysed::new(scenario, opts)?;
    let show = |s: Show| opts.show.contains(&s);
    let mut scene = Scene::default();
    if show(Show::Synergy) {
        a.synergy_layer(&mut scene)?;
    } else if show(Show::Hand) {
        add_hand(&mut scene, &a.model.hand, &a.ws.grasp.kin, 0.0);
    }
    if show(Show::Frames) {
        add_frames(&mut scene, &a.ws.grasp.kin, 0.06 * a.size);
    }
    if show(Show::Object) {
        a.object_layer(&mut scene);
    }
    if show(Show::Cones) {
        a.cones_layer(&mut scene);
    }
    if show(Show::Contacts) {
        a.contacts_layer(&mut scene);
    }
    a.forces_layer(&mut scene)?;
    if show(Show::Motion) {
        a.motion_layer(&mut scene)?;
    }
    if show(Show::Manipulability) {
        a.manipulability_layer(&mut scene)?;
    }
    Ok(a.figure(scene))
}

/// A scenario's grasp, built and updated once, that every layer of its figure reads.
struct Analysed<'a> {
    scenario: &'a Scenario,
    opts: &'a PlotOptions,
    model: GraspModel,
    ws: GraspWorkspace,
    status: GraspStatus,
    /// The hand's size: arrow and frame lengths are fractions of it.
    size: f64,
    /// The model's length unit (legends).
    unit: String,
}

impl<'a> Analysed<'a> {
    /// Builds the scenario's grasp and updates it in its configuration.
    fn new(scenario: &'a Scenario, opts: &'a PlotOptions) -> Result<Self, PlotError> {
        let (model, q) = scenario.build()?;
        let mut ws = GraspWorkspace::new(&model);
        let status = update(&model, &mut ws, q.as_slice()).map_err(InputError::from)?;
        let size = hand_size(&ws.grasp.kin);
        let unit = model.hand.length_unit.clone();
        Ok(Analysed {
            scenario,
            opts,
            model,
            ws,
            status,
            size,
            unit,
        })
    }

    /// An error unless the quasi-static analysis that `--show item` needs succeeded.
    fn needs_analysis(&self, item: &str) -> Result<(), PlotError> {
        match self.status {
            GraspStatus::Ok => Ok(()),
            _ => Err(InputError::SingularGrasp(format!(
                "--show {item} needs the quasi-static analysis, and G·Kc·Gᵀ or the hand compliance is singular"
            ))
            .into()),
        }
    }

    /// The synergy activation `z` drawn: `--z`, else the scenario's `delta_zr`, else the
    /// first synergy; an error when its length is not the number of synergies.
    fn synergy_z(&self) -> Result<Vec<f64>, PlotError> {
        let nz = self.model.nz();
        let z = match (&self.opts.synergy_z, &self.scenario.delta_zr) {
            (Some(z), _) => z.clone(),
            (None, Some(dz)) => dz.clone(),
            (None, None) => {
                let mut z = vec![0.0; nz];
                z[0] = 1.0;
                z
            }
        };
        if z.len() != nz {
            return Err(InputError::Invalid {
                field: "--z".into(),
                message: format!("has {} values, the grasp has {nz} synergies", z.len()),
            }
            .into());
        }
        Ok(z)
    }

    /// The hand at q₀, faded, and at q₀ + S z, solid.
    fn synergy_layer(&self, scene: &mut Scene) -> Result<(), PlotError> {
        let model = &self.model;
        let z = self.synergy_z()?;
        let mut q1 = vec![0.0; model.nq()];
        model
            .synergies
            .activate(&z, &mut q1)
            .map_err(InputError::from)?;
        let mut kin1 = HandData::new(&model.hand);
        kin1.world_from_hand = self.ws.grasp.kin.world_from_hand;
        forward_kinematics(&model.hand, &mut kin1, &q1).map_err(InputError::from)?;
        add_hand(scene, &model.hand, &self.ws.grasp.kin, 0.65);
        add_hand(scene, &model.hand, &kin1, 0.0);
        scene.legend(
            format!("faded: hand at q₀; solid: q₀ + S z, z = {}", fmt_vec(&z)),
            PALM,
            LegendKind::Line,
        );
        Ok(())
    }

    /// The object (`--object`'s shape, else the convex hull of the contacts and the
    /// centre), its centre and its frame.
    fn object_layer(&self, scene: &mut Scene) {
        let c = self.ws.grasp.object_center;
        match (&self.opts.posed_object, &self.opts.object) {
            (Some(object), _) => add_posed_object(scene, object),
            (None, Some(kind)) => {
                add_object_shape(scene, kind, &Isometry3::translation(c.x, c.y, c.z));
            }
            (None, None) => {
                let mut pts = self.ws.grasp.contact_points.clone();
                pts.push(c);
                scene.push(
                    Layer::Solid,
                    OBJECT.alpha(0.35),
                    Shape::Hull {
                        points: pts,
                        edges: vec![],
                    },
                );
                scene.legend(
                    "object: convex hull of the contacts",
                    OBJECT.alpha(0.35),
                    LegendKind::Fill,
                );
            }
        }
        scene.push(
            Layer::Marker,
            CENTER,
            Shape::Dot {
                p: c,
                radius: 5.0,
                outline: false,
            },
        );
        scene.legend("object centre", CENTER, LegendKind::Dot);
        // The scenario's object frame: at the centre, world-aligned (the frame
        // of G's object wrench and of Δu).
        add_object_frame(
            scene,
            &Isometry3::translation(c.x, c.y, c.z),
            0.1 * self.size,
            "object frame x, y, z (centre, world-aligned)",
        );
    }

    /// A friction cone at every contact (μ of the force block, else 0.5).
    fn cones_layer(&self, scene: &mut Scene) {
        let mu = self.scenario.force.as_ref().map_or(0.5, |f| f.mu);
        let h = 0.14 * self.size;
        let grasp = &self.ws.grasp;
        for (p, n) in grasp.contact_points.iter().zip(&grasp.contact_normals) {
            let base = p + n * h;
            let mut pts = vec![*p];
            pts.extend(circle(&base, n, mu * h, 32));
            let edges = (1..=32).map(|k| (k, k % 32 + 1)).collect();
            scene.push(
                Layer::Solid,
                CONE.alpha(0.4),
                Shape::Hull { points: pts, edges },
            );
        }
        scene.legend(
            format!("friction cones, μ = {mu}"),
            CONE.alpha(0.4),
            LegendKind::Fill,
        );
    }

    /// The contacts: palm and contact-type markers and inward normals.
    fn contacts_layer(&self, scene: &mut Scene) {
        let grasp = &self.ws.grasp;
        let contacts = grasp.contact_points.iter().zip(&grasp.contact_normals);
        for (i, (p, n)) in contacts.enumerate() {
            if self.model.contacts[i].is_on_palm() {
                add_palm_marker(scene, p);
            }
            add_contact_marker(scene, self.model.contacts[i].kind, p, n, self.size);
            scene.push(
                Layer::Arrow,
                NORMAL,
                Shape::Arrow {
                    from: *p,
                    vector: n * (0.12 * self.size),
                    width: 2.0,
                },
            );
        }
        scene.legend("inward contact normals", NORMAL, LegendKind::Arrow);
    }

    /// The optimal (`--show forces`) and given (`--show given_forces`) contact forces,
    /// on one arrow scale so that they compare, and the optimal contact moments.
    fn forces_layer(&self, scene: &mut Scene) -> Result<(), PlotError> {
        let mut force_sets = Vec::new();
        let mut optimal_moments = None;
        if self.opts.show.contains(&Show::Forces) {
            if let Some((f, m)) = self.optimal_forces(scene)? {
                let what = format!(
                    "optimal contact forces ({})",
                    objective_label(self.opts.objective)
                );
                force_sets.push(ForceSet::new(f, FORCE, 3.0, what));
                optimal_moments = Some(m);
            }
        }
        if self.opts.show.contains(&Show::GivenForces) {
            force_sets.push(self.given_forces()?);
        }
        self.add_force_sets(scene, &force_sets);
        if let Some(m) = optimal_moments {
            add_moments(
                scene,
                &self.ws.grasp.contact_points,
                &m,
                MOMENT,
                0.2 * self.size,
                "optimal contact moments",
                &self.unit,
            );
        }
        Ok(())
    }

    /// The optimal contact forces and moments of the scenario's force block, or `None`
    /// (and a legend line giving the optimiser's status) when it found none.
    fn optimal_forces(&self, scene: &mut Scene) -> Result<Option<Wrenches>, PlotError> {
        self.needs_analysis("forces")?;
        let force = self
            .scenario
            .force
            .as_ref()
            .ok_or_else(|| InputError::Invalid {
                field: "force".into(),
                message: "--show forces needs a force block {mu, fmin, fmax, w}".into(),
            })?;
        let settings = ForceSettings {
            objective: self.opts.objective,
            mu: force.mu,
            fmin: force.fmin,
            fmax: force.fmax,
            ..ForceSettings::default()
        };
        let w = force.w.clone().unwrap_or_else(|| vec![0.0; 6]);
        let invalid = |e: crate::forces::OptimizeError| InputError::Invalid {
            field: e.field().map_or("force".into(), |f| format!("force.{f}")),
            message: e.to_string(),
        };
        let mut opt = ForceOptimizer::new(&self.model, settings).map_err(invalid)?;
        let sol = opt.solve(&self.model, &self.ws, &w).map_err(invalid)?;
        match &sol.status {
            ForceStatus::Optimal => Ok(Some(contact_wrenches(
                &self.model,
                &self.ws.grasp.contact_normals,
                &sol.lambda,
            ))),
            other => {
                scene.legend(
                    format!(
                        "optimal contact forces ({}): {}",
                        objective_label(self.opts.objective),
                        other.as_str()
                    ),
                    FORCE,
                    LegendKind::Arrow,
                );
                Ok(None)
            }
        }
    }

    /// The scenario's given contact forces (`force.lambda`, 3 per contact).
    fn given_forces(&self) -> Result<ForceSet, PlotError> {
        let lambda = self
            .scenario
            .force
            .as_ref()
            .and_then(|f| f.lambda.as_ref())
            .ok_or_else(|| InputError::Invalid {
                field: "force.lambda".into(),
                message:
                    "--show given_forces needs the scenario's given contact forces (3 per contact)"
                        .into(),
            })?;
        let f = lambda
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect();
        Ok(ForceSet::new(
            f,
            GIVEN_FORCE,
            2.0,
            "given contact forces force.lambda".into(),
        ))
    }

    /// Arrows of every force set at the contacts, the largest force of all drawn 0.3
    /// hand sizes long; a legend line per set.
    fn add_force_sets(&self, scene: &mut Scene, force_sets: &[ForceSet]) {
        let max = force_sets
            .iter()
            .flat_map(|s| s.forces.iter().map(|v| v.norm()))
            .fold(0.0, f64::max);
        let k = arrow_scale(max, 0.3 * self.size);
        for set in force_sets {
            for (p, f) in self.ws.grasp.contact_points.iter().zip(&set.forces) {
                scene.push(
                    Layer::Arrow,
                    set.color,
                    Shape::Arrow {
                        from: *p,
                        vector: f * k,
                        width: set.width,
                    },
                );
            }
            let largest = set.forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
            scene.legend(
                format!(
                    "{}, largest |f| = {} N drawn {} {}",
                    set.what,
                    fmt(largest),
                    fmt(largest * k),
                    self.unit
                ),
                set.color,
                LegendKind::Arrow,
            );
        }
    }

    /// The quasi-static response to the scenario's `delta_zr`: object motion and
    /// contact force and moment variations.
    fn motion_layer(&self, scene: &mut Scene) -> Result<(), PlotError> {
        self.needs_analysis("motion")?;
        let dz = self
            .scenario
            .delta_zr
            .as_ref()
            .ok_or_else(|| InputError::Invalid {
                field: "delta_zr".into(),
                message: "--show motion needs the scenario's delta_zr (one value per synergy)"
                    .into(),
            })?;
        let sol = quasistatic_solution(&self.model, &self.ws.qs, &DVector::from_vec(dz.clone()));
        let du = sol.delta_u.fixed_rows::<3>(0).into_owned();
        let dr = sol.delta_u.fixed_rows::<3>(3).into_owned();
        self.add_translation(scene, &du);
        if dr.norm() > 0.0 {
            self.add_rotation(scene, &dr);
        }
        let (dl, dm) = contact_wrenches(
            &self.model,
            &self.ws.grasp.contact_normals,
            &sol.delta_lambda,
        );
        self.add_force_variations(scene, &dl, dz);
        add_moments(
            scene,
            &self.ws.grasp.contact_points,
            &dm,
            DELTA_MOMENT,
            0.2 * self.size,
            "contact moment variations Δλ",
            &self.unit,
        );
        Ok(())
    }

    /// The object translation `du` as an arrow from the object centre.
    fn add_translation(&self, scene: &mut Scene, du: &Vector3<f64>) {
        let kt = arrow_scale(du.norm(), 0.3 * self.size);
        scene.push(
            Layer::Arrow,
            TRANSLATION,
            Shape::Arrow {
                from: self.ws.grasp.object_center,
                vector: du * kt,
                width: 4.0,
            },
        );
        scene.legend(
            format!(
                "object translation Δu, |Δu| = {} {} (×{})",
                fmt(du.norm()),
                self.unit,
                fmt(kt)
            ),
            TRANSLATION,
            LegendKind::Arrow,
        );
    }

    /// The object rotation `dr` (nonzero): its axis from the object centre and a
    /// three-quarter arc about it showing the sense of rotation.
    fn add_rotation(&self, scene: &mut Scene, dr: &Vector3<f64>) {
        let c = self.ws.grasp.object_center;
        let axis = dr.normalize();
        let len = 0.25 * self.size;
        scene.push(
            Layer::Arrow,
            ROTATION,
            Shape::Arrow {
                from: c,
                vector: axis * len,
                width: 4.0,
            },
        );
        let ring = circle(&(c + axis * (0.6 * len)), &axis, 0.12 * self.size, 48);
        let arc: Vec<Point3<f64>> = ring[..37].to_vec();
        let tip = arc[arc.len() - 1];
        let before = arc[arc.len() - 2];
        scene.push(
            Layer::Arrow,
            ROTATION,
            Shape::Polyline {
                points: arc,
                width: 2.0,
            },
        );
        scene.push(
            Layer::Arrow,
            ROTATION,
            Shape::Arrow {
                from: before,
                vector: (tip - before) * 1.0001,
                width: 2.0,
            },
        );
        scene.legend(
            format!("object rotation axis, |Δθ| = {} rad", fmt(dr.norm())),
            ROTATION,
            LegendKind::Arrow,
        );
    }

    /// The contact force variations `dl` for the synergy references `dz`, the largest
    /// drawn 0.25 hand sizes long.
    fn add_force_variations(&self, scene: &mut Scene, dl: &[Vector3<f64>], dz: &[f64]) {
        let max = dl.iter().map(|f| f.norm()).fold(0.0, f64::max);
        let kf = arrow_scale(max, 0.25 * self.size);
        for (p, f) in self.ws.grasp.contact_points.iter().zip(dl) {
            scene.push(
                Layer::Arrow,
                DELTA_FORCE,
                Shape::Arrow {
                    from: *p,
                    vector: f * kf,
                    width: 3.0,
                },
            );
        }
        scene.legend(
            format!(
                "contact force variations Δλ for Δz_r = {}, largest {} drawn {} {}",
                fmt_vec(dz),
                fmt(max),
                fmt(max * kf),
                self.unit
            ),
            DELTA_FORCE,
            LegendKind::Arrow,
        );
    }

    /// The kinematic manipulability ellipsoids at the object centre: translation and,
    /// on its own scale, rotation.
    fn manipulability_layer(&self, scene: &mut Scene) -> Result<(), PlotError> {
        self.needs_analysis("manipulability")?;
        let none = || {
            InputError::SingularGrasp(
                "--show manipulability: the grasp has no rigid-body object motion the synergies can produce".into(),
            )
        };
        let gamma =
            homogeneous_solution(&self.model, &self.ws.grasp, &self.ws.qs).ok_or_else(none)?;
        let km = kinematic_manipulability(&gamma, None, None).ok_or_else(none)?;
        // Columns of output_directions are the object motions u = Γ_u x for unit
        // synergy references ‖z_r‖ = 1: the translational rows span the ellipsoid.
        let (axes, semi) = ellipsoid_axes(&km.output_directions.rows(0, 3).into_owned());
        let largest = semi.iter().copied().fold(0.0, f64::max);
        let k = arrow_scale(largest, 0.25 * self.size);
        let c = self.ws.grasp.object_center;
        scene.push(
            Layer::Solid,
            ELLIPSOID.alpha(0.35),
            Shape::Ellipsoid {
                center: c,
                axes: axes * k,
            },
        );
        scene.legend(
            format!(
                "kinematic manipulability (translation), semi-axes {} {} per unit z_r (×{})",
                fmt_vec(&semi),
                self.unit,
                fmt(k)
            ),
            ELLIPSOID.alpha(0.35),
            LegendKind::Fill,
        );
        // The rotational part, rad per unit z_r, on its own scale.
        let (axes_r, semi_r) = ellipsoid_axes(&km.output_directions.rows(3, 3).into_owned());
        let largest_r = semi_r.iter().copied().fold(0.0, f64::max);
        if largest_r > 0.0 {
            let kr = arrow_scale(largest_r, 0.2 * self.size);
            scene.push(
                Layer::Solid,
                ROT_ELLIPSOID.alpha(0.3),
                Shape::Ellipsoid {
                    center: c,
                    axes: axes_r * kr,
                },
            );
            scene.legend(
                format!(
                    "kinematic manipulability (rotation), semi-axes {} rad per unit z_r (drawn {} {} per rad)",
                    fmt_vec(&semi_r),
                    fmt(kr),
                    self.unit
                ),
                ROT_ELLIPSOID.alpha(0.3),
                LegendKind::Fill,
            );
        }
        Ok(())
    }

    /// The figure of `scene`: title, subtitle (hand, contacts, items shown, unit),
    /// views and size of the options.
    fn figure(self, scene: Scene) -> Figure {
        let opts = self.opts;
        let model = &self.model;
        let shown: Vec<String> = opts
            .show
            .iter()
            .map(|s| match s {
                Show::Forces => format!("forces ({})", opts.objective.as_str()),
                other => other.name().to_string(),
            })
            .collect();
        Figure {
            title: self.scenario.name.clone(),
            subtitle: format!(
                "hand {} ({} fingers, {} joints), {} contacts · {} · {}",
                model.hand.name,
                model.hand.finger_count(),
                model.nq(),
                model.nc(),
                shown.join(", "),
                model.hand.length_unit
            ),
            unit: model.hand.length_unit.clone(),
            scene,
            views: opts.views.clone(),
            size: opts.size(),
        }
    }
}

/// Forces and moments per contact, as [`contact_wrenches`] gives them.
type Wrenches = (Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// Contact forces drawn as one set of arrows: colour, width and legend text.
struct ForceSet {
    forces: Vec<Vector3<f64>>,
    color: Color,
    width: f64,
    what: String,
}

impl ForceSet {
    fn new(forces: Vec<Vector3<f64>>, color: Color, width: f64, what: String) -> Self {
        ForceSet {
            forces,
            color,
            width,
            what,
        }
    }
}

/// Size of the hand in its configuration: the largest extent of its joints,
/// link ends and wrist, at least 1 unit.
pub fn hand_size(kin: &HandData) -> f64 {
    let mut pts: Vec<Point3<f64>> = kin
        .link_segments
        .iter()
        .flat_map(|(a, b)| [*a, *b])
        .collect();
    pts.push(Point3::from(kin.world_from_hand.translation.vector));
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in &pts {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    (hi - lo).max().max(1.0)
}

/// Scale that draws a vector of length `max` as `target` (1 for a zero vector).
fn arrow_scale(max: f64, target: f64) -> f64 {
    if max > 0.0 && max.is_finite() {
        target / max
    } else {
        1.0
    }
}

/// Position of the frame origin of a homogeneous matrix.
fn origin(m: &nalgebra::Matrix4<f64>) -> Point3<f64> {
    Point3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])
}

/// Adds a hand in the configuration of `kin`: palm outline through the finger
/// bases and the wrist, links as thick segments, joints, fingertips. `fade` mixes
/// the colours with white (0: full colour).
pub fn add_hand(scene: &mut Scene, hand: &HandModel, kin: &HandData, fade: f64) {
    let mut palm: Vec<Point3<f64>> = hand
        .fingers
        .iter()
        .map(|f| origin(&kin.world_from_joint[f.first_joint]))
        .collect();
    palm.push(Point3::from(kin.world_from_hand.translation.vector));
    scene.push(
        Layer::Solid,
        PALM.lighten(fade).alpha(0.45),
        Shape::Hull {
            points: palm,
            edges: vec![],
        },
    );
    if fade == 0.0 {
        scene.legend(
            "palm (finger bases and wrist)",
            PALM.alpha(0.45),
            LegendKind::Fill,
        );
    }
    for (fi, finger) in hand.fingers.iter().enumerate() {
        let color = FINGER_COLORS[fi % FINGER_COLORS.len()].lighten(fade);
        let n = finger.joints.len();
        for k in 0..n {
            let j = finger.first_joint + k;
            let (a, b) = kin.link_segments[j];
            // From the joint origin to the link start (DH offsets d), then the link.
            let o = kin.origin_world[j];
            for (s, e) in [(o, a), (a, b)] {
                if (e - s).norm() > 1e-9 {
                    scene.push(
                        Layer::Hand,
                        color,
                        Shape::Segment {
                            a: s,
                            b: e,
                            width: LINK_WIDTH,
                        },
                    );
                }
            }
            scene.push(
                Layer::Marker,
                JOINT.lighten(fade),
                Shape::Dot {
                    p: o,
                    radius: 3.5,
                    outline: true,
                },
            );
        }
        scene.push(
            Layer::Marker,
            FINGERTIP.lighten(fade),
            Shape::Dot {
                p: kin.fingertips[fi],
                radius: 4.5,
                outline: true,
            },
        );
        if fade == 0.0 {
            scene.legend(finger.name.clone(), color, LegendKind::Line);
        }
    }
    if fade == 0.0 {
        scene.legend("joints", JOINT, LegendKind::Dot);
        scene.legend("fingertips", FINGERTIP, LegendKind::Dot);
    }
}

/// Adds the frame of every joint (before its rotation; z is the joint axis) and
/// the wrist frame, axes x, y, z in red, green, blue (SGhandFrames).
pub fn add_frames(scene: &mut Scene, kin: &HandData, len: f64) {
    let wrist = kin.world_from_hand.to_homogeneous();
    let frames =
        std::iter::once((wrist, 1.6 * len)).chain(kin.world_from_joint.iter().map(|m| (*m, len)));
    for (m, l) in frames {
        let o = origin(&m);
        for (k, color) in [AXIS_X, AXIS_Y, AXIS_Z].into_iter().enumerate() {
            let axis = Vector3::new(m[(0, k)], m[(1, k)], m[(2, k)]);
            scene.push(
                Layer::Marker,
                color,
                Shape::Segment {
                    a: o,
                    b: o + axis * l,
                    width: 2.0,
                },
            );
        }
    }
    scene.legend("frames x, y, z (joint axis = z)", AXIS_Z, LegendKind::Line);
}

/// Adds a planner object (box, sphere, cylinder) whose frame is at `pose`.
pub fn add_object_shape(scene: &mut Scene, kind: &ObjectKind, pose: &Isometry3<f64>) {
    let color = OBJECT.alpha(0.35);
    let c = Point3::from(pose.translation.vector);
    match *kind {
        ObjectKind::Sphere { radius } => {
            scene.push(
                Layer::Solid,
                color,
                Shape::Ellipsoid {
                    center: c,
                    axes: Matrix3::identity() * radius,
                },
            );
            scene.legend(
                format!("object: sphere r = {}", fmt(radius)),
                color,
                LegendKind::Fill,
            );
        }
        ObjectKind::Box { size } => {
            let h = Vector3::new(size[0], size[1], size[2]) * 0.5;
            let pts: Vec<Point3<f64>> = (0..8)
                .map(|i| {
                    let s = |b: usize| if i & (1 << b) != 0 { 1.0 } else { -1.0 };
                    pose * Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z)
                })
                .collect();
            let mut edges = Vec::new();
            for i in 0..8usize {
                for b in 0..3 {
                    let k = i ^ (1 << b);
                    if i < k {
                        edges.push((i, k));
                    }
                }
            }
            scene.push(Layer::Solid, color, Shape::Hull { points: pts, edges });
            scene.legend(
                format!(
                    "object: box {} × {} × {}",
                    fmt(size[0]),
                    fmt(size[1]),
                    fmt(size[2])
                ),
                color,
                LegendKind::Fill,
            );
        }
        ObjectKind::Cylinder { radius, height } => {
            let z = pose.rotation * Vector3::z();
            let n = 48;
            let mut pts = circle(&(c - z * (height / 2.0)), &z, radius, n);
            pts.extend(circle(&(c + z * (height / 2.0)), &z, radius, n));
            let mut edges: Vec<(usize, usize)> = (0..n).map(|k| (k, (k + 1) % n)).collect();
            edges.extend((0..n).map(|k| (n + k, n + (k + 1) % n)));
            scene.push(Layer::Solid, color, Shape::Hull { points: pts, edges });
            scene.legend(
                format!("object: cylinder r = {}, h = {}", fmt(radius), fmt(height)),
                color,
                LegendKind::Fill,
            );
        }
        // A mesh kind carries no geometry: callers with the object draw it
        // (`add_posed_object`); `--object` takes primitives only.
        ObjectKind::Mesh { ref source, .. } => {
            scene.legend(
                format!("object: mesh {source} (not drawn)"),
                color,
                LegendKind::Fill,
            );
        }
    }
}

/// Adds `object` with its pose: a primitive through [`add_object_shape`], a mesh as
/// the silhouette of its vertices (exact for a convex mesh).
pub fn add_posed_object(scene: &mut Scene, object: &GraspObject) {
    let ObjectKind::Mesh { source, convex, .. } = &object.kind else {
        add_object_shape(scene, &object.kind, &object.pose);
        return;
    };
    let color = OBJECT.alpha(0.35);
    let sp = object.shape_pose();
    let shape = object.shape();
    let local: &[Point3<f64>] = if let Some(c) = shape.as_convex_polyhedron() {
        c.points()
    } else if let Some(m) = shape.as_trimesh() {
        m.vertices()
    } else {
        &[]
    };
    let points = local.iter().map(|p| sp * p).collect();
    let what = if *convex {
        "convex hull"
    } else {
        "silhouette of the hull"
    };
    scene.push(
        Layer::Solid,
        color,
        Shape::Hull {
            points,
            edges: Vec::new(),
        },
    );
    scene.legend(
        format!("object: mesh {} ({what})", file_name(source)),
        color,
        LegendKind::Fill,
    );
}

/// The last component of a path (a mesh's source in legends).
pub(crate) fn file_name(source: &str) -> String {
    std::path::Path::new(source)
        .file_name()
        .map_or(source.to_string(), |f| f.to_string_lossy().into_owned())
}

/// A number with 3 significant digits (no exponent for ordinary magnitudes).
pub fn fmt(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..6).contains(&mag) {
        return format!("{v:.2e}");
    }
    let decimals = (2 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

fn fmt_vec(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| fmt(*x)).collect::<Vec<_>>().join(", ")
    )
}

/// The objective of the force optimiser, in words.
fn objective_label(objective: ForceObjective) -> &'static str {
    match objective {
        ForceObjective::Margin => "max friction margin",
        ForceObjective::MinNormal => "min Σ normal forces",
        ForceObjective::MinTorque => "min joint torques ‖Jᵀλ‖",
    }
}

/// Forces and moments per contact of a contact-force vector in H's row order
/// (3 force components per contact, then the moment components): a soft
/// finger's one moment acts along its normal, a complete contact's three are
/// world-aligned, a hard finger transmits none.
pub fn contact_wrenches(
    model: &GraspModel,
    normals: &[Vector3<f64>],
    lambda: &DVector<f64>,
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let forces = (0..model.nc())
        .map(|i| Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]))
        .collect();
    let moments = model
        .contacts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let o = model.moment_offsets[i];
            match c.kind {
                ContactType::HardFinger => Vector3::zeros(),
                ContactType::SoftFinger => normals[i] * lambda[o],
                ContactType::Complete => Vector3::new(lambda[o], lambda[o + 1], lambda[o + 2]),
            }
        })
        .collect();
    (forces, moments)
}

/// Marks a palm contact at `p`: a larger outlined disc in [`PALM_CONTACT`], drawn
/// under the contact-type marker (which [`add_contact_marker`] adds).
pub fn add_palm_marker(scene: &mut Scene, p: &Point3<f64>) {
    scene.push(
        Layer::Marker,
        PALM_CONTACT,
        Shape::Dot {
            p: *p,
            radius: 9.5,
            outline: true,
        },
    );
    scene.legend(
        "palm contacts (fixed in the hand frame)",
        PALM_CONTACT,
        LegendKind::Dot,
    );
}

/// Adds the marker of a contact of model `kind` at `p` (inward normal `n`): a
/// dot for a hard finger, a dot and its contact patch (a ring in the tangent
/// plane) for a soft finger, a square for a complete (bonded) contact.
pub fn add_contact_marker(
    scene: &mut Scene,
    kind: ContactType,
    p: &Point3<f64>,
    n: &Vector3<f64>,
    size: f64,
) {
    match kind {
        ContactType::HardFinger => {
            scene.push(
                Layer::Marker,
                CONTACT,
                Shape::Dot {
                    p: *p,
                    radius: 5.5,
                    outline: false,
                },
            );
            scene.legend("hard-finger contacts", CONTACT, LegendKind::Dot);
        }
        ContactType::SoftFinger => {
            scene.push(
                Layer::Marker,
                SOFT_CONTACT,
                Shape::Dot {
                    p: *p,
                    radius: 5.5,
                    outline: false,
                },
            );
            let mut ring = circle(p, n, 0.035 * size, 32);
            ring.push(ring[0]);
            scene.push(
                Layer::Marker,
                SOFT_CONTACT,
                Shape::Polyline {
                    points: ring,
                    width: 2.0,
                },
            );
            scene.legend(
                "soft-finger contacts (ring: the patch, torsional friction)",
                SOFT_CONTACT,
                LegendKind::Ring,
            );
        }
        ContactType::Complete => {
            scene.push(
                Layer::Marker,
                COMPLETE_CONTACT,
                Shape::Square {
                    p: *p,
                    half: 5.5,
                    outline: true,
                },
            );
            scene.legend(
                "complete (bonded) contacts",
                COMPLETE_CONTACT,
                LegendKind::Square,
            );
        }
    }
}

/// Adds the nonzero contact moments as double-headed arrows at the contacts, the
/// largest drawn `target` long; nothing (no legend) when every moment is zero
/// (hard fingers only).
fn add_moments(
    scene: &mut Scene,
    points: &[Point3<f64>],
    moments: &[Vector3<f64>],
    color: Color,
    target: f64,
    what: &str,
    unit: &str,
) {
    let max = moments.iter().map(|m| m.norm()).fold(0.0, f64::max);
    if max <= 0.0 || !max.is_finite() {
        return;
    }
    let k = arrow_scale(max, target);
    for (p, m) in points.iter().zip(moments) {
        if m.norm() > 0.0 {
            scene.push(
                Layer::Arrow,
                color,
                Shape::MomentArrow {
                    from: *p,
                    vector: m * k,
                    width: 2.5,
                },
            );
        }
    }
    scene.legend(
        format!(
            "{what} (soft: about the normal), largest |m| = {} N·{unit} drawn {} {unit}",
            fmt(max),
            fmt(max * k)
        ),
        color,
        LegendKind::MomentArrow,
    );
}

/// Semi-axes of the ellipsoid {M x : ‖x‖ ≤ 1} for a 3 × n map M: the columns of
/// the result are the left singular vectors times the singular values (zero
/// columns where M has rank < 3); also the singular values.
fn ellipsoid_axes(m: &nalgebra::DMatrix<f64>) -> (Matrix3<f64>, Vec<f64>) {
    let svd = m.clone().svd(true, false);
    let mut axes = Matrix3::zeros();
    let semi: Vec<f64> = svd.singular_values.iter().copied().collect();
    if let Some(u) = &svd.u {
        for (k, s) in semi.iter().enumerate().take(3) {
            axes.set_column(k, &(u.column(k) * *s));
        }
    }
    (axes, semi)
}

/// Adds the frame of an object pose: thick segments along its x, y, z axes (red,
/// green, blue; no heads, so they do not read as forces) from its origin, `len` long.
pub fn add_object_frame(scene: &mut Scene, pose: &Isometry3<f64>, len: f64, label: &str) {
    let o = Point3::from(pose.translation.vector);
    for (k, color) in [AXIS_X, AXIS_Y, AXIS_Z].into_iter().enumerate() {
        let mut axis = Vector3::zeros();
        axis[k] = 1.0;
        scene.push(
            Layer::Marker,
            color,
            Shape::Segment {
                a: o,
                b: o + pose.rotation * axis * len,
                width: 3.0,
            },
        );
    }
    scene.legend(label, AXIS_X, LegendKind::Line);
}
