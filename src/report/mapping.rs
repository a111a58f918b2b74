//! `graspkit map-synergies`: maps human synergies onto a robot hand
//! ([`crate::mapping`]) from command-line values, reports the result as JSON and
//! writes synergy files (the format of `config/synergies/santello.yaml`) that
//! scenarios and the node load with `synergies: {file: PATH}`.

use crate::error::GraspError;
use crate::formats::hand_file::{load_hand, parse_synergies, read};
use crate::formats::{builtin, InputError, InputResult};
use crate::mapping::{map_synergies, MappingMethod, MappingSettings, MappingSide, ReferencePoint};
use crate::model::hand::HandModel;
use crate::model::synergy::Synergies;
use nalgebra::DMatrix;
use serde_json::{json, Value};
use std::path::Path;

/// What `map-synergies` was asked to do, as given on the command line.
#[derive(Debug, Clone)]
pub struct MapOptions {
    /// Human hand: built-in name or hand file.
    pub human: String,
    /// Human posture: `santello_mean` or comma-separated joint values (rad).
    pub human_q: String,
    /// Human synergy set: `santello` or a synergy file.
    pub human_synergies: String,
    /// Number of human synergies to map (the first N); `None`: all.
    pub synergies: Option<usize>,
    /// Robot hand: built-in name or hand file.
    pub robot: String,
    /// Robot posture: comma-separated joint values (rad), or `santello_mean` for a
    /// paradigmatic robot.
    pub robot_q: String,
    /// Human reference points `finger:link:alpha,...` (finger by index or name);
    /// `None`: the fingertips.
    pub human_points: Option<String>,
    /// Robot reference points, as `human_points`.
    pub robot_points: Option<String>,
    /// Sphere or transformation.
    pub method: MappingMethod,
}

/// The result: the JSON report and the mapped synergies with the robot's name.
#[derive(Debug, Clone)]
pub struct MapRun {
    /// The JSON report.
    pub report: Value,
    /// The mapped synergies (q0 = the robot posture).
    pub synergies: Synergies,
    /// Name of the robot hand model (the `hand` of a written synergy file).
    pub robot_name: String,
}

fn invalid(field: &str, message: String) -> InputError {
    InputError::Invalid {
        field: field.into(),
        message,
    }
}

/// Joint values from `santello_mean` or a comma-separated list.
fn parse_q(text: &str, hand: &HandModel, flag: &str) -> InputResult<Vec<f64>> {
    let t = text.trim();
    if t == "santello_mean" {
        if hand.name != "paradigmatic" || hand.nq != 20 {
            return Err(invalid(
                flag,
                format!(
                    "santello_mean is a posture of the 20-joint paradigmatic hand, not of `{}`",
                    hand.name
                ),
            ));
        }
        return Ok(builtin::synergies("santello")?.q0);
    }
    let mut q = Vec::new();
    for (i, part) in t.split(',').enumerate() {
        let v: f64 = part
            .trim()
            .parse()
            .map_err(|_| invalid(flag, format!("value {i} `{}` is not a number", part.trim())))?;
        if !v.is_finite() {
            return Err(invalid(flag, format!("value {i} is not finite")));
        }
        q.push(v);
    }
    if q.len() != hand.nq {
        return Err(invalid(
            flag,
            format!(
                "hand `{}` has {} joints, {} values given",
                hand.name,
                hand.nq,
                q.len()
            ),
        ));
    }
    Ok(q)
}

/// Reference points `finger:link:alpha` separated by commas; `finger` is an index
/// or a finger name; `link` may be `tip` (the last link, alpha 1 if omitted).
pub fn parse_reference_points(
    text: &str,
    hand: &HandModel,
    flag: &str,
) -> InputResult<Vec<ReferencePoint>> {
    let mut out = Vec::new();
    for (i, item) in text.split(',').enumerate() {
        let parts: Vec<&str> = item.trim().split(':').map(str::trim).collect();
        let field = format!("{flag}[{i}]");
        let finger = match parts[0].parse::<usize>() {
            Ok(f) => f,
            Err(_) => hand.finger_by_name(parts[0]).ok_or_else(|| {
                invalid(
                    &field,
                    format!(
                        "finger `{}` is neither an index nor a finger of `{}` ({})",
                        parts[0],
                        hand.name,
                        hand.fingers
                            .iter()
                            .map(|f| f.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?,
        };
        let (link, alpha) = match parts.as_slice() {
            [_] => (usize::MAX, 1.0),
            [_, link] | [_, link, _] => {
                let l = match *link {
                    "tip" => usize::MAX,
                    l => l.parse::<usize>().map_err(|_| {
                        invalid(&field, format!("link `{l}` is neither an index nor `tip`"))
                    })?,
                };
                let a = match parts.get(2) {
                    None => 1.0,
                    Some(a) => a
                        .parse::<f64>()
                        .map_err(|_| invalid(&field, format!("alpha `{a}` is not a number")))?,
                };
                (l, a)
            }
            _ => {
                return Err(invalid(
                    &field,
                    format!("`{}` is not finger:link:alpha", item.trim()),
                ))
            }
        };
        // `tip`: the last link of the finger (checked by the core when out of range).
        let link = if link == usize::MAX {
            hand.fingers
                .get(finger)
                .map_or(0, |f| f.joints.len().saturating_sub(1))
        } else {
            link
        };
        out.push(ReferencePoint {
            finger,
            link,
            alpha,
        });
    }
    Ok(out)
}

fn human_synergy_matrix(opts: &MapOptions, hand: &HandModel) -> InputResult<DMatrix<f64>> {
    let file = if opts.human_synergies == "santello" {
        builtin::synergies("santello")?
    } else {
        let path = Path::new(&opts.human_synergies);
        parse_synergies(&read(path)?, &path.display().to_string())?
    };
    if file.hand != hand.name || file.s.len() != hand.nq {
        return Err(invalid(
            "--human-synergies",
            format!(
                "the synergies `{}` are defined for hand `{}` ({} joints), the human hand is `{}` ({} joints)",
                opts.human_synergies,
                file.hand,
                file.s.len(),
                hand.name,
                hand.nq
            ),
        ));
    }
    let all = file.synergies(None)?;
    let n = opts.synergies.unwrap_or(all.nz());
    if n == 0 || n > all.nz() {
        return Err(invalid(
            "--synergies",
            format!(
                "{n} synergies asked for, between 1 and {} available",
                all.nz()
            ),
        ));
    }
    Ok(all.s().columns(0, n).into_owned())
}

/// Maps the core's field names onto the command line's flags.
fn cli_error(e: GraspError) -> InputError {
    if let GraspError::Mapping { field, reason } = &e {
        let flag = [
            ("human.q", "--human-q"),
            ("robot.q", "--robot-q"),
            ("human.reference_points", "--human-points"),
            ("robot.reference_points", "--robot-points"),
            ("human.synergies", "--synergies"),
        ]
        .iter()
        .find_map(|(core, flag)| field.strip_prefix(core).map(|rest| format!("{flag}{rest}")));
        if let Some(f) = flag {
            return invalid(&f, reason.clone());
        }
    }
    InputError::Grasp(e)
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn points_json(p: &[nalgebra::Point3<f64>]) -> Vec<[f64; 3]> {
    p.iter().map(|p| [p.x, p.y, p.z]).collect()
}

/// Runs the mapping.
///
/// # Errors
/// Unknown hands, malformed values, and every mapping error, naming the flag.
pub fn run_mapping(opts: &MapOptions) -> InputResult<MapRun> {
    let human = load_hand(&opts.human, None).map_err(|e| flag_error(e, "--human"))?;
    let robot = load_hand(&opts.robot, None).map_err(|e| flag_error(e, "--robot"))?;
    let q_h = parse_q(&opts.human_q, &human, "--human-q")?;
    let q_r = parse_q(&opts.robot_q, &robot, "--robot-q")?;
    let s_h = human_synergy_matrix(opts, &human)?;
    let pts_h = match &opts.human_points {
        Some(t) => parse_reference_points(t, &human, "--human-points")?,
        None => ReferencePoint::fingertips(&human),
    };
    let pts_r = match &opts.robot_points {
        Some(t) => parse_reference_points(t, &robot, "--robot-points")?,
        None => ReferencePoint::fingertips(&robot),
    };
    let settings = MappingSettings {
        method: opts.method,
        ..Default::default()
    };
    let m = map_synergies(
        &MappingSide {
            hand: &human,
            q: &q_h,
            reference_points: &pts_h,
        },
        &s_h,
        &MappingSide {
            hand: &robot,
            q: &q_r,
            reference_points: &pts_r,
        },
        &settings,
    )
    .map_err(cli_error)?;
    let parameters: Vec<&str> = match opts.method {
        MappingMethod::Sphere => vec![
            "vx",
            "vy",
            "vz",
            "wx",
            "wy",
            "wz",
            "radius_rate_over_radius",
        ],
        MappingMethod::Transformation => vec![
            "dx", "dy", "dz", "m11", "m21", "m31", "m12", "m22", "m32", "m13", "m23", "m33",
        ],
    };
    let c_h = m.human.sphere.center;
    let c_r = m.robot.sphere.center;
    let report = json!({
        "method": opts.method.name(),
        "human_hand": human.name,
        "robot_hand": robot.name,
        "length_unit": {"human": human.length_unit, "robot": robot.length_unit},
        "synergies": s_h.ncols(),
        "human_q": q_h,
        "robot_q": q_r,
        "robot_joint_names": robot.joint_names().collect::<Vec<_>>(),
        "human_points": points_json(&m.human.points),
        "robot_points": points_json(&m.robot.points),
        "human_sphere_center": [c_h.x, c_h.y, c_h.z],
        "human_sphere_radius": m.human.sphere.radius,
        "human_sphere_support": m.human.sphere.support,
        "robot_sphere_center": [c_r.x, c_r.y, c_r.z],
        "robot_sphere_radius": m.robot.sphere.radius,
        "robot_sphere_support": m.robot.sphere.support,
        "scale": m.scale,
        "scale_matrix_diagonal": m.scale_matrix.diagonal().as_slice(),
        "motion_parameters": parameters,
        "human_object_motion": rows(&m.human_object_motion),
        "S_r": rows(&m.s_r),
        "robot_jacobian_rank": m.robot_jacobian_rank,
        "robot_motion_rank": m.robot_motion_rank,
        "tracking_residual": m.tracking_residual,
        "human_fit_residual": m.human_fit_residual,
    });
    super::ensure_finite(&report, &super::FiniteCheck::default())?;
    Ok(MapRun {
        report,
        synergies: m.synergies()?,
        robot_name: robot.name.clone(),
    })
}

fn flag_error(e: InputError, flag: &str) -> InputError {
    match e {
        InputError::Invalid { message, .. } => invalid(flag, message),
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_points_parse_names_and_tips() {
        let hand = builtin::hand("modular").unwrap();
        let pts = parse_reference_points("0:2:1, 1:tip, 2:1:0.5", &hand, "--robot-points").unwrap();
        assert_eq!(pts.len(), 3);
        assert_eq!((pts[1].finger, pts[1].link, pts[1].alpha), (1, 2, 1.0));
        assert_eq!((pts[2].link, pts[2].alpha), (1, 0.5));
        let e = parse_reference_points("0:x", &hand, "--robot-points").unwrap_err();
        assert!(e.to_string().starts_with("--robot-points[0]"), "{e}");
        let e = parse_reference_points("nope:1", &hand, "--robot-points").unwrap_err();
        assert!(e.to_string().contains("neither an index"), "{e}");
        // `tip` with an alpha: the last link at that alpha.
        let pts = parse_reference_points("1:tip:0.5", &hand, "--robot-points").unwrap();
        assert_eq!((pts[0].link, pts[0].alpha), (2, 0.5));
    }
}
