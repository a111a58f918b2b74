//! # graspkit
//!
//! Grasp analysis for robotic and human hands: SynGrasp 2.2's models and analyses
//! (kinematics from Denavit–Hartenberg tables or URDF, postural synergies,
//! hard/soft/complete contacts, grasp matrix and hand Jacobian, the compliant
//! quasi-static model, internal forces, rigid-body motions, manipulability, grasp
//! stiffness, quality metrics, the Ferrari–Canny ε, exact force optimisation, a grasp
//! planner, synergy mapping) as an allocation-free core, and the edge around it: file
//! formats, the ROS-free online pipeline, the ROS 2 node, MCAP recording and replay,
//! figures.
//!
//! The core follows Pinocchio's model/data split: an immutable [`GraspModel`] and a
//! reusable [`GraspWorkspace`] that [`update`] fills without allocating. The names a
//! user needs are re-exported here; the folders below hold the rest
//! (`docs/design.md` says which may use which).
//!
//! ```
//! use graspkit::{update, GraspStatus, GraspWorkspace, Scenario};
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json")).unwrap();
//! let scenario = Scenario::from_json(&text).unwrap();
//! let (model, q) = scenario.build().unwrap();
//! let mut ws = GraspWorkspace::new(&model);
//! let status = update(&model, &mut ws, q.as_slice()).unwrap();
//! assert_eq!(status, GraspStatus::Ok);
//! assert_eq!(ws.subspaces.internal_forces_dim(), 3);
//! ```
//!
//! Cargo features: `cli` (default: the binary, with `ros`, `mcap`, `plot` and `gui`),
//! `gui` (`graspkit gui`, the browser front end), `ros`
//! (the node and replay), `mcap` (recording), `plot` (figures), `qhull` (Qhull's
//! whole-hull ε, for comparison). Without default features the library is the core and
//! the file formats.

pub mod analysis;
pub mod error;
pub mod forces;
pub mod formats;
#[cfg(feature = "gui")]
pub mod gui;
pub mod mapping;
pub mod math;
pub mod model;
pub mod planning;
#[cfg(feature = "plot")]
pub mod plot;
pub mod quality;
#[cfg(feature = "mcap")]
pub mod record;
#[cfg(feature = "replay")]
pub mod replay;
pub mod report;
#[cfg(feature = "replay")]
pub mod ros;
pub mod stream;

pub use analysis::{update, GraspStatus, GraspWorkspace};
pub use error::{GraspError, GraspResult};
pub use forces::{optimize_forces, ForceObjective, ForceOptimizer, ForceSettings, ForceStatus};
pub use formats::hand_file::load_hand;
pub use formats::scenario::Scenario;
pub use formats::InputError;
pub use mapping::{map_synergies, MappingSettings};
pub use model::contact::{Contact, ContactType};
pub use model::grasp::{GraspModel, ObjectSpec, StiffnessSpec};
pub use model::hand::HandModel;
pub use model::kinematics::{forward_kinematics, HandData};
pub use model::object::GraspObject;
pub use model::synergy::Synergies;
pub use planning::{plan, Metric, PlannerSettings};
pub use quality::epsilon::{ferrari_canny, Epsilon, EpsilonSettings};
pub use stream::Pipeline;
