//! What one input of each user-file parser goes through, shared by the cargo-fuzz
//! targets (`fuzz/fuzz_targets/`) and the seeded mutation test
//! (`tests/core/mutations.rs`): the parser, then what the command line does with its
//! result. The rule checked: an error with a message, or an answer; never a panic.
//! A panic is the failure (libFuzzer reports it as a crash, the test's
//! `catch_unwind` counts it).
//!
//! Inputs that name a file (a hand, a synergy set or a mesh by path) are not
//! followed: the property is about the text given, and a mutated path could name
//! anything on the machine.

#![allow(dead_code)]

use graspkit::formats::hand_file::parse_hand;
use graspkit::formats::scenario::Scenario;
use graspkit::formats::urdf::{hand_from_urdf, UrdfOptions};
use graspkit::model::object::GraspObject;
use graspkit::report::optimize::OptimizeOptions;
use std::path::Path;

/// What an input led to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// A complete answer.
    Answer,
    /// An error with a message.
    Refused,
    /// Not run: the input names a file.
    Skipped,
}

fn refused(e: impl std::fmt::Display) -> Outcome {
    let m = e.to_string();
    assert!(!m.trim().is_empty(), "an error without a message");
    Outcome::Refused
}

fn names_a_file(s: &str) -> bool {
    s.contains('/') || s.contains('\\') || s.contains('.')
}

/// A scenario's JSON text: parsed, analysed, optimised (the reports check that
/// every number is finite).
pub fn scenario(text: &str) -> Outcome {
    let s = match Scenario::from_json(text) {
        Ok(s) => s,
        Err(e) => return refused(e),
    };
    if names_a_file(&s.hand)
        || matches!(
            &s.synergies,
            Some(graspkit::formats::scenario::SynergySpec::File(_))
        )
    {
        return Outcome::Skipped;
    }
    let analyzed = graspkit::report::analyze::analyze(&s);
    if s.force.is_some() {
        if let Err(e) = graspkit::report::optimize::optimize(&s, &OptimizeOptions::default()) {
            refused(e);
        }
    }
    match analyzed {
        Ok(_) => Outcome::Answer,
        Err(e) => refused(e),
    }
}

/// A hand file's text (YAML or JSON): parsed, then its kinematics at the open
/// configuration.
pub fn hand(text: &str) -> Outcome {
    match parse_hand(text, "hand") {
        Ok(h) => {
            kinematics(&h);
            Outcome::Answer
        }
        Err(e) => refused(e),
    }
}

fn kinematics(h: &graspkit::HandModel) {
    let q = graspkit::report::plan::open_configuration(h);
    let mut data = graspkit::HandData::new(h);
    let _ = graspkit::forward_kinematics(h, &mut data, &q);
}

/// A URDF's text: the hand of its default palm and fingers, then its kinematics.
pub fn urdf(text: &str) -> Outcome {
    match hand_from_urdf(text, &UrdfOptions::default()) {
        Ok(h) => {
            kinematics(&h);
            Outcome::Answer
        }
        Err(e) => refused(e),
    }
}

/// An object: the first byte chooses an object file's text (0), an OBJ (1) or STL
/// (2) mesh, or a command-line description (`sphere:R`, 3); the rest is the input.
/// The object's centre, bounding radius and the distance of a point follow.
pub fn object(data: &[u8]) -> Outcome {
    let Some((&kind, rest)) = data.split_first() else {
        return Outcome::Skipped;
    };
    let text = String::from_utf8_lossy(rest);
    let id = nalgebra::Isometry3::identity();
    let object = match kind % 4 {
        0 => {
            if text.contains("mesh") {
                return Outcome::Skipped;
            }
            GraspObject::from_text(&text, "object", Path::new("/nonexistent"))
        }
        1 => GraspObject::mesh_from_bytes(rest, "obj", 1.0, kind & 4 != 0, "mesh", id),
        2 => GraspObject::mesh_from_bytes(rest, "stl", 1.0, kind & 4 != 0, "mesh", id),
        _ => GraspObject::parse(&text),
    };
    match object {
        Ok(o) => {
            let _ = o.center();
            let _ = o.bounding_radius();
            let _ = o.signed_distance(&nalgebra::Point3::new(1.0, 2.0, 3.0));
            Outcome::Answer
        }
        Err(e) => refused(e),
    }
}

/// A node configuration's YAML text: parsed, validated, and its pipeline built.
#[cfg(feature = "ros")]
pub fn node_config(text: &str) -> Outcome {
    use graspkit::ros::config::NodeConfig;
    let c = match NodeConfig::from_yaml(text, "config") {
        Ok(c) => c,
        Err(e) => return refused(e),
    };
    if names_a_file(&c.hand)
        || matches!(
            &c.synergies,
            Some(graspkit::formats::scenario::SynergySpec::File(_))
        )
    {
        return Outcome::Skipped;
    }
    match c.build_pipeline() {
        Ok(_) => Outcome::Answer,
        Err(e) => refused(e),
    }
}
