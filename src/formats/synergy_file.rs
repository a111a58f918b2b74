//! Synergy files (`config/synergies/*.yaml`, or JSON): `hand`, `q0`, `S` (one row per
//! joint), as `graspkit map-synergies --out` writes them and scenarios and the node
//! load them with `synergies: {file: PATH}`.

use super::hand_file::{parse_synergies, read};
use super::{InputError, InputResult};
use crate::model::hand::HandModel;
use crate::model::synergy::Synergies;
use nalgebra::DMatrix;
use serde_json::json;
use std::path::Path;

fn invalid(field: &str, message: String) -> InputError {
    InputError::Invalid {
        field: field.into(),
        message,
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The text of a synergy file (YAML, or JSON when `json`) for `hand`: `hand`,
/// `q0`, `S` (one row per joint), as `config/synergies/santello.yaml`.
pub fn synergy_file_text(
    hand: &str,
    synergies: &Synergies,
    header: &str,
    json_format: bool,
) -> String {
    let s = rows(synergies.s());
    let q0: Vec<f64> = synergies.q0.iter().copied().collect();
    if json_format {
        let v = json!({"hand": hand, "q0": q0, "S": s});
        return serde_json::to_string_pretty(&v).expect("numbers and strings serialise");
    }
    let mut out = String::new();
    for line in header.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    // JSON scalars and flow sequences are YAML; serde_json writes the shortest
    // representation that reads back to the same f64.
    out.push_str(&format!(
        "hand: {}\n",
        serde_json::to_string(hand).expect("a string serialises")
    ));
    out.push_str(&format!(
        "q0: {}\nS:\n",
        serde_json::to_string(&q0).expect("numbers serialise")
    ));
    for row in &s {
        out.push_str(&format!(
            "  - {}\n",
            serde_json::to_string(row).expect("numbers serialise")
        ));
    }
    out
}

/// Loads a synergy file for `hand` (the `synergies: {file: PATH}` entry of
/// scenarios and the node config; relative paths from `base_dir`). The file's
/// `hand` must name the model and its rows match the joints; q0 is the file's (the
/// caller may replace it by its own posture).
///
/// # Errors
/// Unreadable or malformed file, or synergies of another hand; `field` is named.
pub fn load_synergy_file(
    path: &str,
    base_dir: Option<&Path>,
    hand: &HandModel,
    field: &str,
) -> InputResult<Synergies> {
    let mut p = std::path::PathBuf::from(path);
    if p.is_relative() {
        if let Some(dir) = base_dir {
            p = dir.join(p);
        }
    }
    let file = parse_synergies(&read(&p)?, &p.display().to_string())?;
    if file.hand != hand.name {
        return Err(invalid(
            field,
            format!(
                "{} holds synergies of hand `{}`, the hand is `{}`",
                p.display(),
                file.hand,
                hand.name
            ),
        ));
    }
    if file.s.len() != hand.nq || file.q0.len() != hand.nq {
        return Err(invalid(
            field,
            format!(
                "{} has {} rows of S and {} values of q0, hand `{}` has {} joints",
                p.display(),
                file.s.len(),
                file.q0.len(),
                hand.name,
                hand.nq
            ),
        ));
    }
    file.synergies(None).map_err(|e| match e {
        InputError::Invalid { field: f, message } => invalid(&format!("{field}: {f}"), message),
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synergy_file_round_trips_exactly() {
        let s = DMatrix::from_row_slice(
            3,
            2,
            &[1e-20, -0.1, 1.0 / 3.0, 2.5e10, -7.0, std::f64::consts::PI],
        );
        let syn = Synergies::new(s, nalgebra::DVector::from_vec(vec![0.0, -1e-300, 0.25])).unwrap();
        for json_format in [false, true] {
            let text = synergy_file_text("my hand: \"x\"", &syn, "mapped\nby test", json_format);
            let file = parse_synergies(&text, "test").unwrap();
            assert_eq!(file.hand, "my hand: \"x\"");
            let back = file.synergies(None).unwrap();
            assert_eq!(back, syn, "{text}");
        }
    }
}
