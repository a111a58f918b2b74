//! How good a grasp is: SynGrasp's matrix metrics (singular values of G and of the
//! hand–object Jacobian), the Ferrari–Canny ε and the nearest-facet search behind it.

pub mod epsilon;
pub mod hull_distance;
pub mod metrics;

pub use metrics::*;
