//! Conversions between ROS messages and the pipeline's inputs and outputs: contact
//! messages (graspkit's and Gazebo's) in, GraspState out.

use super::config::GazeboConfig;
use super::msgs::*;
use crate::model::contact::ContactType;
use crate::stream::{
    ContactInput, ContactSetInput, GraspOutput, InputRejection, LocatedContact, RejectReason,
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
            friction: c.friction,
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

/// Fills a GraspState from a pipeline output (reusing `msg`'s buffers).
pub fn fill_grasp_state(
    out: &GraspOutput,
    joint_names: &[String],
    header: &Header,
    msg: &mut GraspState,
) {
    msg.header.clone_from(header);
    msg.status = out.status.code();
    msg.status_message.clone_from(&out.message);
    msg.contacts.clear();
    msg.contacts
        .extend(out.contacts.iter().map(|c| HandContact {
            finger: c.finger.clone(),
            link: c.link as u32,
            alpha: c.alpha,
            kind: contact_code(c.kind),
            friction: c.friction,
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
    msg.grasp_matrix_cols = out.grasp_matrix_cols as u32;
    msg.grasp_matrix.clear();
    msg.grasp_matrix.extend_from_slice(&out.grasp_matrix);
    msg.stiffness = F64x36(out.stiffness);
    msg.internal_forces_dim = out.internal_forces_dim as u32;
    msg.rigid_body_motions_dim = out.rigid_body_motions_dim as u32;
    msg.min_singular_value_g = out.min_singular_value_g;
    msg.isotropy_index = out.isotropy_index;
    msg.manipulability_ellipsoid_volume = out.manipulability_ellipsoid_volume;
    msg.dist_singular_configuration = out.dist_singular_configuration;
    msg.uniformity_of_transformation = out.uniformity_of_transformation;
    msg.ferrari_canny = out.ferrari_canny;
    msg.ferrari_canny_age_s = out.ferrari_canny_age_s;
    msg.forces_status = out.forces_status.code();
    msg.contact_forces.clear();
    msg.contact_forces
        .extend(out.contact_forces.iter().map(|f| Vector3::from(*f)));
    msg.contact_moments.clear();
    msg.contact_moments
        .extend(out.contact_moments.iter().map(|f| Vector3::from(*f)));
    msg.friction_margin = out.friction_margin;
    msg.forces_age_s = out.forces_age_s;
    msg.force_solve_time_us = out.force_solve_time_us;
    msg.synergy_reference.clear();
    msg.synergy_reference
        .extend_from_slice(&out.synergy_reference);
    msg.compute_time_us = out.compute_time_us;
}
