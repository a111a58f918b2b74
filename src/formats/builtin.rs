//! Built-in hand models and synergies, embedded in the binary so it runs from
//! any directory. Sources: `config/hands/*.yaml`, `config/synergies/*.yaml`.

use super::hand_file::{parse_hand, parse_synergies, SynergyFile};
use super::{InputError, InputResult};
use crate::model::hand::HandModel;
use std::sync::OnceLock;

/// Names and YAML text of the built-in hands.
pub const HANDS: &[(&str, &str)] = &[
    (
        "paradigmatic",
        include_str!("../../config/hands/paradigmatic.yaml"),
    ),
    ("human24", include_str!("../../config/hands/human24.yaml")),
    (
        "three_fingered",
        include_str!("../../config/hands/three_fingered.yaml"),
    ),
    ("modular", include_str!("../../config/hands/modular.yaml")),
    ("dlr_ii", include_str!("../../config/hands/dlr_ii.yaml")),
    (
        "underactuated1",
        include_str!("../../config/hands/underactuated1.yaml"),
    ),
];

/// Names and YAML text of the built-in synergy sets.
pub const SYNERGIES: &[(&str, &str)] = &[(
    "santello",
    include_str!("../../config/synergies/santello.yaml"),
)];

/// Names of the built-in hands.
pub fn hand_names() -> Vec<&'static str> {
    HANDS.iter().map(|(n, _)| *n).collect()
}

/// Each built-in hand and synergy set, parsed once per process (a clone is far
/// cheaper than the YAML parse: a GUI or Python update builds its scenario anew).
static HAND_MODELS: [OnceLock<HandModel>; HANDS.len()] = [const { OnceLock::new() }; HANDS.len()];
static SYNERGY_FILES: [OnceLock<SynergyFile>; SYNERGIES.len()] =
    [const { OnceLock::new() }; SYNERGIES.len()];

/// The parsed value of `cell`, parsing it on first use (a failed parse is not kept).
fn parsed<T: Clone>(cell: &OnceLock<T>, parse: impl FnOnce() -> InputResult<T>) -> InputResult<T> {
    if let Some(v) = cell.get() {
        return Ok(v.clone());
    }
    let v = parse()?;
    Ok(cell.get_or_init(|| v).clone())
}

/// The built-in hand `name`.
///
/// # Errors
/// [`InputError::Invalid`] listing the known names.
pub fn hand(name: &str) -> InputResult<HandModel> {
    let (i, (_, text)) = HANDS
        .iter()
        .enumerate()
        .find(|(_, (n, _))| *n == name)
        .ok_or_else(|| InputError::Invalid {
            field: "hand".into(),
            message: format!(
                "unknown hand `{name}` (built-in hands: {})",
                hand_names().join(", ")
            ),
        })?;
    parsed(&HAND_MODELS[i], || {
        parse_hand(text, &format!("built-in hand {name}"))
    })
}

/// The built-in synergy set `name`.
///
/// # Errors
/// [`InputError::Invalid`] for an unknown name.
pub fn synergies(name: &str) -> InputResult<SynergyFile> {
    let (i, (_, text)) = SYNERGIES
        .iter()
        .enumerate()
        .find(|(_, (n, _))| *n == name)
        .ok_or_else(|| InputError::Invalid {
            field: "synergies".into(),
            message: format!("unknown synergy set `{name}` (built-in: santello)"),
        })?;
    parsed(&SYNERGY_FILES[i], || {
        parse_synergies(text, &format!("built-in synergies {name}"))
    })
}
