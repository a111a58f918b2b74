//! Conversions between ROS messages and the pipeline's inputs and outputs: contact
//! messages (graspkit's and Gazebo's) in, GraspState out. The message's encodings
//! live here: status codes, G and K flattened row-major, and the sentinels of what
//! was not evaluated (`ferrari_canny` 0 with age −1, `forces_age_s` −1).

use super::config::GazeboConfig;
use super::msgs::*;
use crate::model::contact::ContactType;
use crate::stream::{
    ContactInput, ContactSetInput, ForcesStatus, GraspOutput, InputRejection, LocatedContact,
    OutputStatus, RejectReason,
};

/// Converts a ros_gz contact message into located contacts on hand links: each
/// `Contact` whose collision1 or collision2 is a mapped hand collision becomes one
/// contact at the mean of its positions, with the mean of its normals. Returns the
/// contacts and the number of `Contact`s ignored (no hand collision, or both).
///
/// # Errors
/// A `Contact` with different numbers of positions and normals.
pub fn gz_located_contacts(
    msg: &GzContacts,
    gz: &GazeboConfig,
) -> Result<(Vec<LocatedContact>, usize), InputRejection> {
    let mut out = Vec::new();
    let mut ignored = 0;
    for (i, c) in msg.contacts.iter().enumerate() {
        let link = match (
            gz.collisions.get(&c.collision1.name),
            gz.collisions.get(&c.collision2.name),
        ) {
            (Some(l), None) | (None, Some(l)) => l,
            _ => {
                ignored += 1;
                continue;
            }
        };
        if c.positions.len() != c.normals.len() {
            return Err(InputRejection {
                reason: RejectReason::LengthMismatch,
                message: format!(
                    "contacts[{i}]: {} positions but {} normals",
                    c.positions.len(),
                    c.normals.len()
                ),
            });
        }
        if c.positions.is_empty() {
            ignored += 1;
            continue;
        }
        let n = c.positions.len() as f64;
        let mean = |v: &[Vector3]| {
            let s = v
                .iter()
                .fold([0.0; 3], |s, p| [s[0] + p.x, s[1] + p.y, s[2] + p.z]);
            [s[0] / n, s[1] / n, s[2] / n]
        };
        out.push(LocatedContact {
            finger: link.finger.clone(),
            link: link.link,
            position: mean(&c.positions),
            normal: mean(&c.normals),
        });
    }
    Ok((out, ignored))
}

fn contact_type(code: u8) -> Option<ContactType> {
    match code {
        HandContact::HARD_FINGER => Some(ContactType::HardFinger),
        HandContact::SOFT_FINGER => Some(ContactType::SoftFinger),
        HandContact::COMPLETE => Some(ContactType::Complete),
        _ => None,
    }
}

fn contact_code(kind: ContactType) -> u8 {
    match kind {
        ContactType::HardFinger => HandContact::HARD_FINGER,
        ContactType::SoftFinger => HandContact::SOFT_FINGER,
        ContactType::Complete => HandContact::COMPLETE,
    }
}

/// Converts a contact message into the pipeline's input.
///
/// # Errors
/// An unknown contact type code.
pub fn contact_set(msg: &HandContactArray) -> Result<ContactSetInput, InputRejection> {
    let mut contacts = Vec::with_capacity(msg.contacts.len());
    for (i, c) in msg.contacts.iter().enumerate() {
        let kind = contact_type(c.kind).ok_or_else(|| InputRejection {
            reason: RejectReason::UnknownContactType,
            message: format!(
                "contacts[{i}].type: {} is not HARD_FINGER (0), SOFT_FINGER (1) or COMPLETE (2)",
                c.kind
            ),
        })?;
        contacts.push(ContactInput {
            finger: c.finger.clone(),
            link: c.link as usize,
            alpha: c.alpha,
            kind,
            mu: c.friction,
            offset: [0.0; 3],
        });
    }
    let p = msg.object_center;
    Ok(ContactSetInput {
        contacts,
        object_center: msg.has_object_center.then_some([p.x, p.y, p.z]),
        normals: None,
    })
}

/// The `status` code of GraspState.
pub fn status_code(status: OutputStatus) -> u8 {
    match status {
        OutputStatus::Ok => GraspState::OK,
        OutputStatus::NoContacts => GraspState::NO_CONTACTS,
        OutputStatus::Singular => GraspState::SINGULAR,
        OutputStatus::ForceInfeasible => GraspState::FORCE_INFEASIBLE,
        OutputStatus::InvalidInput => GraspState::INVALID_INPUT,
    }
}

/// The `forces_status` code of GraspState.
pub fn forces_status_code(status: ForcesStatus) -> u8 {
    match status {
        ForcesStatus::NotComputed => GraspState::FORCES_NOT_COMPUTED,
        ForcesStatus::Optimal => GraspState::FORCES_OPTIMAL,
        ForcesStatus::Infeasible => GraspState::FORCES_INFEASIBLE,
        ForcesStatus::NumericalFailure => GraspState::FORCES_NUMERICAL_FAILURE,
    }
}

/// Fills a GraspState from a pipeline output (reusing `msg`'s buffers).
pub fn fill_grasp_state(
    out: &GraspOutput,
    joint_names: &[String],
    header: &Header,
    msg: &mut GraspState,
) {
    msg.header.clone_from(header);
    msg.status = status_code(out.status);
    msg.status_message.clone_from(&out.message);
    msg.contacts.clear();
    msg.contacts
        .extend(out.contacts.iter().map(|c| HandContact {
            finger: c.finger.clone(),
            link: c.link as u32,
            alpha: c.alpha,
            kind: contact_code(c.kind),
            friction: c.mu,
        }));
    // Joint names never change: copy them once.
    if msg.joint_names.as_slice() != joint_names {
        msg.joint_names = joint_names.to_vec();
    }
    msg.joint_positions.clear();
    msg.joint_positions.extend_from_slice(&out.joint_positions);
    msg.contact_points.clear();
    msg.contact_points
        .extend(out.contact_points.iter().map(|p| Point::from(*p)));
    msg.contact_normals.clear();
    msg.contact_normals
        .extend(out.contact_normals.iter().map(|p| Vector3::from(*p)));
    msg.object_center = out.object_center.into();
    // G row-major, its columns counted apart; K row-major.
    let g = &out.grasp_matrix;
    msg.grasp_matrix_cols = g.ncols() as u32;
    msg.grasp_matrix.clear();
    for r in 0..g.nrows() {
        msg.grasp_matrix.extend(g.row(r).iter());
    }
    msg.stiffness = F64x36(std::array::from_fn(|i| out.stiffness[(i / 6, i % 6)]));
    msg.internal_forces_dim = out.internal_forces_dim as u32;
    msg.rigid_body_motions_dim = out.rigid_body_motions_dim as u32;
    msg.min_singular_value_g = out.min_singular_value_g;
    msg.isotropy_index = out.isotropy_index;
    msg.manipulability_ellipsoid_volume = out.manipulability_ellipsoid_volume;
    msg.dist_singular_configuration = out.dist_singular_configuration;
    msg.uniformity_of_transformation = out.uniformity_of_transformation;
    // Not evaluated: ε 0, age −1.
    (msg.ferrari_canny, msg.ferrari_canny_age_s) = out
        .ferrari_canny
        .map_or((0.0, -1.0), |e| (e.epsilon, e.age.as_secs_f64()));
    msg.forces_status = forces_status_code(out.forces_status);
    msg.contact_forces.clear();
    msg.contact_forces
        .extend(out.contact_forces.iter().map(|f| Vector3::from(*f)));
    msg.contact_moments.clear();
    msg.contact_moments
        .extend(out.contact_moments.iter().map(|f| Vector3::from(*f)));
    msg.friction_margin = out.friction_margin;
    // No forces: age −1.
    msg.forces_age_s = out.forces_age.map_or(-1.0, |a| a.as_secs_f64());
    msg.force_solve_time_us = out.force_solve_time_us;
    msg.synergy_reference.clear();
    msg.synergy_reference
        .extend_from_slice(&out.synergy_reference);
    msg.compute_time_us = out.compute_time_us;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::config::NodeConfig;
    use crate::stream::FerrariCanny;
    use std::time::Duration;

    #[test]
    fn codes_are_those_of_the_message() {
        let status = [
            (OutputStatus::Ok, 0),
            (OutputStatus::NoContacts, 1),
            (OutputStatus::Singular, 2),
            (OutputStatus::ForceInfeasible, 3),
            (OutputStatus::InvalidInput, 4),
        ];
        for (s, code) in status {
            assert_eq!(status_code(s), code, "{s:?}");
        }
        let forces = [
            (ForcesStatus::NotComputed, 0),
            (ForcesStatus::Optimal, 1),
            (ForcesStatus::Infeasible, 2),
            (ForcesStatus::NumericalFailure, 3),
        ];
        for (s, code) in forces {
            assert_eq!(forces_status_code(s), code, "{s:?}");
        }
    }

    #[test]
    fn grasp_state_is_row_major_with_sentinels() {
        let config = NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "default").unwrap();
        let mut p = config.build_pipeline().unwrap();
        let mut out = p.update().clone();
        assert_eq!(out.status, OutputStatus::Ok, "{}", out.message);
        let mut msg = GraspState::default();
        fill_grasp_state(&out, p.joint_names(), &Header::default(), &mut msg);
        assert_eq!(msg.status, GraspState::OK);
        let g = &out.grasp_matrix;
        let cols = g.ncols();
        assert!(cols > 0);
        assert_eq!(msg.grasp_matrix_cols as usize, cols);
        assert_eq!(msg.grasp_matrix.len(), 6 * cols);
        for r in 0..6 {
            for c in 0..cols {
                assert_eq!(
                    msg.grasp_matrix[r * cols + c].to_bits(),
                    g[(r, c)].to_bits()
                );
            }
            for c in 0..6 {
                assert_eq!(
                    msg.stiffness.0[6 * r + c].to_bits(),
                    out.stiffness[(r, c)].to_bits()
                );
            }
        }
        assert!(out.stiffness.iter().any(|k| *k != 0.0));
        // Values with their ages, and the sentinels of what is not there.
        out.ferrari_canny = Some(FerrariCanny {
            epsilon: 0.25,
            age: Duration::from_millis(1500),
        });
        out.forces_status = ForcesStatus::Optimal;
        out.forces_age = Some(Duration::from_millis(20));
        fill_grasp_state(&out, p.joint_names(), &Header::default(), &mut msg);
        assert_eq!((msg.ferrari_canny, msg.ferrari_canny_age_s), (0.25, 1.5));
        assert_eq!((msg.forces_status, msg.forces_age_s), (1, 0.02));
        out.ferrari_canny = None;
        out.forces_status = ForcesStatus::NotComputed;
        out.forces_age = None;
        out.status = OutputStatus::InvalidInput;
        fill_grasp_state(&out, p.joint_names(), &Header::default(), &mut msg);
        assert_eq!((msg.ferrari_canny, msg.ferrari_canny_age_s), (0.0, -1.0));
        assert_eq!((msg.forces_status, msg.forces_age_s), (0, -1.0));
        assert_eq!(msg.status, GraspState::INVALID_INPUT);
    }
}
