//! Adapters between files and the core: built-in models, hand files, the
//! scenario format of SynGrasp parity cases, and the JSON report of `analyze`.
//!
//! The core never imports this module.

pub mod builtin;
pub mod hand_file;
pub mod scenario;
pub mod synergy_file;
pub mod urdf;
pub mod urdf_file;

use thiserror::Error;

/// Errors of reading and interpreting user files.
#[derive(Debug, Error)]
pub enum InputError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The path.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file does not parse (message names line, column and field).
    #[error("{what}: {message}")]
    Parse {
        /// What was parsed (file name or kind).
        what: String,
        /// Parser message.
        message: String,
    },
    /// A value is not acceptable; names the field.
    #[error("{field}: {message}")]
    Invalid {
        /// Field path, e.g. `contacts[2].finger`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The grasp is singular: the analysis has no finite result.
    #[error("singular grasp: {0}")]
    SingularGrasp(String),
    /// The model rejected the input; the message names the field where one is at fault.
    #[error("{}", grasp_message(.0))]
    // Not a `source`: the message already includes it, and error reporters
    // print the source chain again.
    Grasp(crate::error::GraspError),
}

impl From<crate::error::GraspError> for InputError {
    fn from(e: crate::error::GraspError) -> Self {
        InputError::Grasp(e)
    }
}

fn grasp_message(e: &crate::error::GraspError) -> String {
    match e.field() {
        Some(field) => format!("{field}: {e}"),
        None => e.to_string(),
    }
}

/// Parses a YAML or JSON document (hand files, synergy files, hand descriptions).
///
/// Text that is JSON is read as JSON, so its errors give JSON's line and column;
/// anything else, YAML in flow style (`{name: x, fingers: [...]}`) included, is read
/// as YAML, of which JSON is a subset. `what` names the source in errors.
///
/// # Errors
/// [`InputError::Parse`] with the parser's message.
pub fn parse_yaml_or_json<T: serde::de::DeserializeOwned>(
    text: &str,
    what: &str,
) -> InputResult<T> {
    let parse_error = |message: String| InputError::Parse {
        what: what.to_string(),
        message,
    };
    if text.trim_start().starts_with(['{', '[']) {
        match serde_json::from_str(text) {
            Ok(v) => return Ok(v),
            // Well-formed JSON of the wrong shape: JSON's message.
            Err(e) if !(e.is_syntax() || e.is_eof()) => return Err(parse_error(e.to_string())),
            Err(_) => {}
        }
    }
    serde_saphyr::from_str(text).map_err(|e| parse_error(e.to_string()))
}

/// Result alias of the adapters.
pub type InputResult<T> = Result<T, InputError>;
