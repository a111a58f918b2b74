//! The library's analyses in one test binary: SynGrasp parity, property tests, the
//! Ferrari–Canny ε and the hull distance, force optimisation, synergy mapping,
//! palm contacts, the planner, URDF hands and the layout of src/ (one module each in
//! tests/core/).

mod common;
// The steps of the fuzz targets, shared with the mutation test.
#[path = "common/inputs.rs"]
mod inputs;

// The replay benchmark's grasp, shared by the hull-distance and refinement tests.
#[path = "../examples/support/bench_grasp.rs"]
mod bench_grasp;

#[path = "core/epsilon.rs"]
mod epsilon;
#[path = "core/grippers.rs"]
mod grippers;
#[path = "core/hull_distance.rs"]
mod hull_distance;
#[path = "core/layout.rs"]
mod layout;
#[path = "core/link_solids.rs"]
mod link_solids;
#[path = "core/mapping.rs"]
mod mapping;
#[path = "core/mutations.rs"]
mod mutations;
#[path = "core/optimize.rs"]
mod optimize;
#[path = "core/optimize_fast.rs"]
mod optimize_fast;
#[path = "core/optimize_refinement.rs"]
mod optimize_refinement;
#[path = "core/palm.rs"]
mod palm;
#[path = "core/planner.rs"]
mod planner;
#[path = "core/properties.rs"]
mod properties;
#[path = "core/reference.rs"]
mod reference;
#[path = "core/urdf.rs"]
mod urdf;
#[path = "core/wiring.rs"]
mod wiring;
