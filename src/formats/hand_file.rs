//! Hand files (YAML or JSON, [`crate::model::hand::HandSpec`]) and synergy files.

use super::{InputError, InputResult};
use crate::model::hand::{HandModel, HandSpec};
use crate::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

/// A synergy file: the hand it belongs to, the reference posture and S (rows = joints).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynergyFile {
    /// Name of the hand model the synergies are defined for.
    pub hand: String,
    /// Reference posture (mean posture of the data).
    pub q0: Vec<f64>,
    /// Synergy matrix, one row per joint, one column per synergy.
    #[serde(rename = "S")]
    pub s: Vec<Vec<f64>>,
}

impl SynergyFile {
    /// The first `n` synergies (all when `None`).
    ///
    /// # Errors
    /// Ragged rows, sizes that do not match, `n` out of range.
    pub fn synergies(&self, n: Option<usize>) -> InputResult<Synergies> {
        let rows = self.s.len();
        let cols = self.s.first().map_or(0, Vec::len);
        if let Some(r) = self.s.iter().position(|r| r.len() != cols) {
            return Err(InputError::Invalid {
                field: format!("S[{r}]"),
                message: format!("row has {} entries, expected {cols}", self.s[r].len()),
            });
        }
        let s = DMatrix::from_fn(rows, cols, |r, c| self.s[r][c]);
        let all = Synergies::new(s, DVector::from_vec(self.q0.clone()))?;
        match n {
            None => Ok(all),
            Some(n) => Ok(all.first(n)?),
        }
    }
}

fn parse_text<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> InputResult<T> {
    super::parse_yaml_or_json(text, what)
}

/// Parses a hand model from YAML or JSON text. `what` names the source in errors.
///
/// # Errors
/// Parse errors with position, or model validation errors.
pub fn parse_hand(text: &str, what: &str) -> InputResult<HandModel> {
    let spec: HandSpec = parse_text(text, what)?;
    Ok(HandModel::from_spec(&spec)?)
}

/// Parses a synergy file from YAML or JSON text.
///
/// # Errors
/// Parse errors with position.
pub fn parse_synergies(text: &str, what: &str) -> InputResult<SynergyFile> {
    parse_text(text, what)
}

/// Reads a file to a string.
///
/// # Errors
/// [`InputError::Read`].
pub fn read(path: &std::path::Path) -> InputResult<String> {
    std::fs::read_to_string(path).map_err(|source| InputError::Read {
        path: path.display().to_string(),
        source,
    })
}

/// Loads a hand: a built-in name, a path to a YAML/JSON hand file (DH, or a URDF
/// hand description, [`super::urdf_file`]), or a path to a `.urdf` file.
///
/// # Errors
/// Unknown name, unreadable or invalid file.
pub fn load_hand(name_or_path: &str, base_dir: Option<&std::path::Path>) -> InputResult<HandModel> {
    let looks_like_path = [".yaml", ".yml", ".json", ".urdf"]
        .iter()
        .any(|e| name_or_path.ends_with(e))
        || name_or_path.contains('/');
    if !looks_like_path {
        return super::builtin::hand(name_or_path);
    }
    let mut path = std::path::PathBuf::from(name_or_path);
    if path.is_relative() {
        if let Some(dir) = base_dir {
            path = dir.join(path);
        }
    }
    if path.extension().is_some_and(|e| e == "urdf") {
        return super::urdf_file::load_urdf_file(&path);
    }
    let text = read(&path)?;
    if super::urdf_file::is_description(&text) {
        return super::urdf_file::load_description(&text, &path);
    }
    parse_hand(&text, &path.display().to_string())
}
