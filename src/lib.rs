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
//! use graspkit::formats::scenario::Scenario;
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json")).unwrap();
//! let scenario = Scenario::from_json(&text).unwrap();
//! let (model, q) = scenario.build().unwrap();
//! let mut ws = graspkit::analysis::GraspWorkspace::new(&model);
//! let status = graspkit::analysis::update(&model, &mut ws, q.as_slice()).unwrap();
//! assert_eq!(status, graspkit::analysis::GraspStatus::Ok);
//! assert_eq!(ws.subspaces.internal_forces_dim(), 3);
//! ```

pub mod analysis;
pub mod error;
pub mod forces;
pub mod formats;
pub mod mapping;
pub mod math;
pub mod model;
pub mod planning;
#[cfg(feature = "plot")]
pub mod plot;
pub mod quality;
#[cfg(feature = "mcap")]
pub mod record;
#[cfg(feature = "ros")]
pub mod replay;
pub mod report;
#[cfg(feature = "ros")]
pub mod ros;
pub mod stream;

pub use error::{GraspError, GraspResult};

// Old paths, kept while callers move to the folders above.
#[doc(hidden)]
pub use analysis::{manipulability, quasistatic, slide, stiffness, subspace};
#[doc(hidden)]
pub use forces as optimize;
#[doc(hidden)]
pub use forces::checks as force;
#[doc(hidden)]
pub use formats::urdf;
#[doc(hidden)]
pub use math::linalg;
#[doc(hidden)]
pub use model::{contact, grasp, hand, kinematics, object, synergy, underactuation};
#[doc(hidden)]
pub use planning as planner;
#[doc(hidden)]
pub use quality::{epsilon as wrench_space, hull_distance};
#[cfg(feature = "ros")]
#[doc(hidden)]
pub use ros as node;
#[doc(hidden)]
pub use stream as pipeline;
#[doc(hidden)]
pub use stream::prefetch;
#[doc(hidden)]
pub mod io {
    pub use crate::formats::urdf_file as urdf_hand;
    pub use crate::formats::*;
    pub use crate::report::analyze as report;
    pub use crate::report::{bench, optimize, plan};
    pub mod mapping {
        pub use crate::formats::synergy_file::*;
        pub use crate::report::mapping::*;
    }
    #[cfg(feature = "ros")]
    pub use crate::ros::config as node_config;
}
