//! Figures of hands, grasps and analysis results (SynGrasp's `SGplotHand`,
//! `SGplotObject`, `SGplotContactForces`, `SGplotSyn`, `SGhandFrames`,
//! `SGkinManipulability`'s ellipsoids) as SVG or PNG, drawn with plotters.
//!
//! An edge adapter: [`figure`] runs the core on a scenario and turns the results
//! into a [`scene::Scene`] of 3-D primitives; [`projection`] maps world points
//! to pixels for each orthographic [`View`]; [`draw`] renders the panels, axes
//! in the model's unit, legend and title on a plotters backend. One projection
//! serves every figure, and the same input gives the same bytes.
//!
//! Measured on the project's 2-core machine (`benches/plot.rs`, medians of one
//! run, before lines were cut into depth-sorted pieces): for the tripod
//! scenario, building the figure (scenario, analysis, optimiser, scene) takes
//! 0.9 ms; one iso view with the default items draws in 0.13 ms as SVG and
//! 3.3 ms as PNG (1100 × 800); four views with every item in 1.0 ms as SVG and
//! 10.4 ms as PNG (1500 × 1150). With the pieces, the whole command
//! `graspkit plot tripod.json --view all --show all` (process start, analysis,
//! optimiser, drawing) takes 0.04 s to SVG (4 576 elements, 448 kB) and 0.05 s
//! to PNG, wall time of one run on the loaded machine (load average 10).
//!
//! ```no_run
//! use graspkit::formats::scenario::Scenario;
//! use graspkit::plot::{figure::scenario_figure, PlotOptions, Show, View};
//! let s = Scenario::from_path("config/scenarios/tripod.json".as_ref()).unwrap();
//! let opts = PlotOptions { views: View::ALL.to_vec(), show: vec![Show::Hand, Show::Contacts], ..Default::default() };
//! let png = scenario_figure(&s, &opts).unwrap().to_png().unwrap();
//! std::fs::write("tripod.png", png).unwrap();
//! ```

pub mod draw;
pub mod figure;
pub mod plan_figure;
pub mod projection;
pub mod scene;

pub use draw::{Figure, ImageFormat, Panel};
pub use projection::{PixelRect, Projection, View};

use crate::forces::ForceObjective;
use crate::formats::InputError;
use crate::model::object::{GraspObject, ObjectKind};
use thiserror::Error;

/// Errors of building or drawing a figure.
#[derive(Debug, Error)]
pub enum PlotError {
    /// A `--view` name that does not exist.
    #[error("unknown view `{0}` (iso, front, top, side, all)")]
    UnknownView(String),
    /// A `--show` item that does not exist.
    #[error("unknown show item `{0}` ({names})", names = Show::NAMES.join(", "))]
    UnknownShow(String),
    /// An output file name whose extension is not `.svg` or `.png`.
    #[error("--out {0}: unknown image format (the file name must end in .svg or .png)")]
    UnknownFormat(String),
    /// An invalid figure size.
    #[error("--size: {0}")]
    BadSize(String),
    /// The scenario, or the analysis a figure needs, failed (names the field).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The scene is too large (or not finite) for a world → pixel map: a length
    /// near the largest float leaves no finite scale.
    #[error(
        "the figure spans {extent} {unit}, too large to draw (a size or position near ±1.8e308?)"
    )]
    Extent {
        /// The extent of the scene on the screen, in `unit`.
        extent: f64,
        /// The model's length unit.
        unit: String,
    },
    /// plotters or the PNG encoder failed.
    #[error("drawing failed: {0}")]
    Draw(String),
}

/// What a figure shows (`--show`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Show {
    /// The hand: palm outline, links, joints, fingertips (SGplotHand).
    Hand,
    /// Joint frames and the wrist frame (SGhandFrames).
    Frames,
    /// Contact points and inward normals; the contact model is marked (hard
    /// finger: dot; soft finger: dot and its contact patch; complete: square).
    Contacts,
    /// Friction cones (μ from the scenario's `force` block, else 0.5).
    Cones,
    /// Optimal contact forces (and soft-finger / complete-contact moments) from
    /// the force optimiser, objective [`PlotOptions::objective`].
    Forces,
    /// The scenario's given contact forces `force.lambda` (3 per contact).
    GivenForces,
    /// Object centre and the convex object through the contacts (SGplotObject),
    /// or the planner's object shape with `object`.
    Object,
    /// Quasi-static response to the scenario's `delta_zr`: object motion Δu
    /// (translation and rotation) and contact force variations Δλ.
    Motion,
    /// Kinematic manipulability ellipsoids at the object centre
    /// (SGkinManipulability): translation and rotation, drawn distinctly.
    Manipulability,
    /// The hand at q₀ and at q₀ + S z, overlaid (SGplotSyn).
    Synergy,
}

impl Show {
    /// Every item, in the order of `--show all`.
    pub const ALL: [Show; 10] = [
        Show::Hand,
        Show::Frames,
        Show::Contacts,
        Show::Cones,
        Show::Forces,
        Show::GivenForces,
        Show::Object,
        Show::Motion,
        Show::Manipulability,
        Show::Synergy,
    ];

    /// Command-line names, in the order of [`Show::ALL`].
    pub const NAMES: [&'static str; 10] = [
        "hand",
        "frames",
        "contacts",
        "cones",
        "forces",
        "given_forces",
        "object",
        "motion",
        "manipulability",
        "synergy",
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        Show::NAMES[Show::ALL.iter().position(|s| *s == self).unwrap_or(0)]
    }

    /// The default set: hand, contacts with normals, object.
    pub fn defaults() -> Vec<Show> {
        vec![Show::Hand, Show::Contacts, Show::Object]
    }
}

/// Parses a comma-separated list of views; `all` means every view.
///
/// # Errors
/// [`PlotError::UnknownView`] naming the first unknown entry.
pub fn parse_views(list: &str) -> Result<Vec<View>, PlotError> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        if name == "all" {
            out.extend(View::ALL);
        } else {
            out.push(View::parse(name).ok_or_else(|| PlotError::UnknownView(name.into()))?);
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    out.retain(|v| seen.insert(*v));
    if out.is_empty() {
        return Err(PlotError::UnknownView(list.into()));
    }
    Ok(out)
}

/// Parses a comma-separated list of show items; `all` means every item.
///
/// # Errors
/// [`PlotError::UnknownShow`] naming the first unknown entry.
pub fn parse_show(list: &str) -> Result<Vec<Show>, PlotError> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        if name == "all" {
            out.extend(Show::ALL);
        } else {
            let k = Show::NAMES
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| PlotError::UnknownShow(name.into()))?;
            out.push(Show::ALL[k]);
        }
    }
    out.sort();
    out.dedup();
    if out.is_empty() {
        return Err(PlotError::UnknownShow(list.into()));
    }
    Ok(out)
}

/// Parses `WIDTHxHEIGHT` (pixels, each 200..=8000).
///
/// # Errors
/// [`PlotError::BadSize`].
pub fn parse_size(s: &str) -> Result<(u32, u32), PlotError> {
    let bad = || {
        PlotError::BadSize(format!(
            "`{s}` is not WIDTHxHEIGHT with 200..=8000 pixels each"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if !(200..=8000).contains(&w) || !(200..=8000).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// Choices of a figure.
#[derive(Debug, Clone)]
pub struct PlotOptions {
    /// Views, one panel each.
    pub views: Vec<View>,
    /// What to show.
    pub show: Vec<Show>,
    /// Width and height in pixels; `None`: 1100 × 800 for one view, 1500 × 1150 for more.
    pub size: Option<(u32, u32)>,
    /// The planner's object shape, drawn at the object centre, world-aligned
    /// (`object` item).
    pub object: Option<ObjectKind>,
    /// The object with its pose in the hand's frame (rotation and meshes
    /// included), drawn instead of `object` where given (`object` item).
    pub posed_object: Option<GraspObject>,
    /// Synergy activation z of the `synergy` item; `None`: the scenario's
    /// `delta_zr`, else the first synergy at unit amplitude.
    pub synergy_z: Option<Vec<f64>>,
    /// Objective of the force optimiser for the `forces` item (as `graspkit
    /// optimize --objective`).
    pub objective: ForceObjective,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            views: vec![View::Iso],
            show: Show::defaults(),
            size: None,
            object: None,
            posed_object: None,
            synergy_z: None,
            objective: ForceObjective::Margin,
        }
    }
}

impl PlotOptions {
    /// The figure size in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size.unwrap_or(if self.views.len() <= 1 {
            (1100, 800)
        } else {
            (1500, 1150)
        })
    }
}
