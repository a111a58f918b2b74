//! The JSON answers of the commands (`analyze`, `optimize`, `plan`, `map-synergies`,
//! `bench`): a scenario or a set of options in, a `serde_json::Value` out, shared by the
//! command line and any other front end.

pub mod analyze;
pub mod bench;
pub mod mapping;
pub mod optimize;
pub mod plan;

use crate::formats::{InputError, InputResult};
use serde_json::Value;

/// Where a report may hold `null` on purpose, and which input feeds which output.
///
/// `serde_json` writes a non-finite number as `null`, so a `null` outside the
/// report's documented places is a number that overflowed or is undefined.
#[derive(Debug, Clone, Copy, Default)]
pub struct FiniteCheck<'a> {
    /// Paths whose value (and everything below it) may be `null`: keys joined by
    /// `.`, array indices written `[]` (`grasps[].metrics`).
    pub nullable: &'a [&'a str],
    /// Output paths (same form, prefixes; `""`: every path) and the input that
    /// drives them, named in the error: (`delta_u`, `delta_zr`).
    pub inputs: &'a [(&'a str, &'a str)],
}

/// Checks that every number of `report` is finite: a `null` outside
/// `check.nullable` is an error naming the first such field (`delta_u[2]`) and,
/// where `check.inputs` knows it, the input to scale down.
///
/// # Errors
/// [`InputError::Invalid`] naming the field.
pub fn ensure_finite(report: &Value, check: &FiniteCheck) -> InputResult<()> {
    // Iterative walk (no recursion at all is cheaper to trust) over the path's
    // segments; the path strings are written only at a `null`, which is rare.
    let mut stack: Vec<(usize, Segment, &Value)> = vec![(0, Segment::Root, report)];
    let mut path: Vec<Segment> = Vec::new();
    while let Some((depth, segment, v)) = stack.pop() {
        path.truncate(depth);
        path.push(segment);
        match v {
            Value::Null => {
                if let Some(e) = null_error(&path, check) {
                    return Err(e);
                }
            }
            Value::Array(items) => {
                for (i, item) in items.iter().enumerate().rev() {
                    stack.push((depth + 1, Segment::Index(i), item));
                }
            }
            Value::Object(map) => {
                for (k, item) in map.iter().rev() {
                    stack.push((depth + 1, Segment::Key(k), item));
                }
            }
            Value::Bool(_) | Value::Number(_) | Value::String(_) => {}
        }
    }
    Ok(())
}

/// One step of a path into a report.
#[derive(Debug, Clone, Copy)]
enum Segment<'a> {
    Root,
    Key(&'a str),
    Index(usize),
}

/// The error of a `null` at `path`, or `None` when the path or one of its
/// ancestors is nullable.
fn null_error(path: &[Segment], check: &FiniteCheck) -> Option<InputError> {
    let (mut field, mut pattern) = (String::new(), String::new());
    let nullable = |p: &str| check.nullable.contains(&p);
    for segment in path {
        match segment {
            Segment::Root => {}
            Segment::Key(k) => {
                for s in [&mut field, &mut pattern] {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
            }
            Segment::Index(i) => {
                field.push_str(&format!("[{i}]"));
                pattern.push_str("[]");
            }
        }
        if nullable(&pattern) {
            return None;
        }
    }
    let cause = check
        .inputs
        .iter()
        .find(|(out, _)| {
            out.is_empty()
                || pattern == *out
                || pattern
                    .strip_prefix(out)
                    .is_some_and(|r| r.starts_with(['.', '[']))
        })
        .map_or_else(
            || "an input value is too large (the result exceeds ±1.8e308)".to_string(),
            |(_, input)| format!("`{input}` is too large (the result exceeds ±1.8e308)"),
        );
    Some(InputError::Invalid {
        field,
        message: format!("the result is not a finite number: {cause}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_null_outside_the_nullable_places_names_its_field_and_input() {
        let r = json!({"a": [1.0, 2.0], "delta_u": [0.0, f64::INFINITY], "m": [{"x": null}]});
        let check = FiniteCheck {
            nullable: &["m[].x"],
            inputs: &[("delta", "delta_zr")],
        };
        assert!(ensure_finite(
            &r,
            &FiniteCheck {
                nullable: &["m[].x", "delta_u"],
                ..check
            }
        )
        .is_ok());
        let e = ensure_finite(&r, &check).unwrap_err().to_string();
        assert!(e.starts_with("delta_u[1]: "), "{e}");
        // `delta` is not a path prefix of `delta_u`: no input named.
        assert!(!e.contains("delta_zr"), "{e}");
        let check = FiniteCheck {
            inputs: &[("delta_u", "delta_zr")],
            ..check
        };
        let e = ensure_finite(&r, &check).unwrap_err().to_string();
        assert!(e.contains("`delta_zr` is too large"), "{e}");
        let e = ensure_finite(&r, &FiniteCheck::default())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("delta_u[1]"), "{e}");
    }
}
