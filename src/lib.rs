//! # graspkit
//!
//! Grasp analysis for robotic and human hands: SynGrasp 2.2's models and analyses
//! (kinematics from Denavit–Hartenberg tables, postural synergies, hard/soft/complete
//! contacts, grasp matrix and hand Jacobian, the compliant quasi-static model,
//! internal forces, rigid-body motions, manipulability, grasp stiffness, quality
//! metrics) as an allocation-free core, plus the adapters of the `graspkit` binary.
//!
//! The core follows Pinocchio's model/data split: an immutable
//! [`grasp::GraspModel`] and a reusable [`analysis::GraspWorkspace`].
//!
//! ```
//! use graspkit::io::scenario::Scenario;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json")).unwrap();
//! let scenario = Scenario::from_json(&text).unwrap();
//! let (model, q) = scenario.build().unwrap();
//! let mut ws = graspkit::analysis::GraspWorkspace::new(&model);
//! let status = graspkit::analysis::update(&model, &mut ws, q.as_slice()).unwrap();
//! assert_eq!(status, graspkit::analysis::GraspStatus::Ok);
//! assert_eq!(ws.subspaces.internal_forces_dim(), 3);
//! ```

pub mod analysis;
pub mod contact;
pub mod error;
pub mod force;
pub mod grasp;
pub mod hand;
pub mod hull_distance;
pub mod io;
pub mod kinematics;
pub mod linalg;
pub mod manipulability;
pub mod mapping;
pub mod node;
pub mod object;
pub mod optimize;
pub mod pipeline;
pub mod planner;
pub mod plot;
pub mod prefetch;
pub mod quality;
pub mod quasistatic;
pub mod record;
pub mod slide;
pub mod stiffness;
pub mod subspace;
pub mod synergy;
pub mod underactuation;
pub mod urdf;
pub mod wrench_space;

pub use error::{GraspError, GraspResult};
