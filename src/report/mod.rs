//! The JSON answers of the commands (`analyze`, `optimize`, `plan`, `map-synergies`,
//! `bench`): a scenario or a set of options in, a `serde_json::Value` out, shared by the
//! command line and any other front end.

pub mod analyze;
pub mod bench;
pub mod mapping;
pub mod optimize;
pub mod plan;
