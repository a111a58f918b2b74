//! `graspkit gui`: SynGrasp's GUI as a local web application. A small HTTP server
//! (loopback by default) serves an embedded single-page application and a JSON
//! API; the page draws what the API computes with the library: the hand's
//! geometry, the contacts the planner detects, the planner's closing of the hand,
//! `graspkit analyze`'s report of the grasp's scenario, the optimal forces, the
//! figures of `plot`, and the GraspStates of a recording.
//!
//! - [`server`]: HTTP, the fixed table of assets and routes, bounded bodies;
//! - [`api`]: the JSON answers (update, close all, grasp, export);
//! - [`session`]: the page's state and the uploads the server keeps;
//! - [`start`]: the state of a `--scenario` file;
//! - [`recording`]: MCAP recordings to scrub;
//! - [`assets`]: the embedded page.

pub mod api;
pub mod assets;
pub mod recording;
pub mod server;
pub mod session;
pub mod start;

pub use server::{Gui, GuiOptions, MAX_UPLOAD_BYTES};
