//! The figure of a planned grasp (`graspkit plan --figure`): the closed hand at its
//! pose, the contacts with their inward normals, and the object with its pose.

use super::draw::Figure;
use super::figure::{
    add_hand, add_object_frame, add_posed_object, file_name, fmt, hand_size, CONTACT, NORMAL,
};
use super::scene::{Layer, LegendKind, Scene, Shape};
use super::View;
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::object::{GraspObject, ObjectKind};
use crate::planning::{Metric, PlannedGrasp};

/// The figure of one planned grasp.
///
/// # Errors
/// The grasp's joint values do not fit the hand (a programming error upstream).
pub fn plan_figure(
    hand: &HandModel,
    object: &GraspObject,
    grasp: &PlannedGrasp,
    metric: Metric,
    views: Vec<View>,
) -> crate::error::GraspResult<Figure> {
    let mut kin = HandData::new(hand);
    kin.world_from_hand = grasp.hand.pose;
    forward_kinematics(hand, &mut kin, grasp.hand.q.as_slice())?;
    let mut scene = Scene::default();
    add_posed_object(&mut scene, object);
    add_hand(&mut scene, hand, &kin, 0.0);
    let size = hand_size(&kin);
    add_object_frame(
        &mut scene,
        &object.pose,
        0.1 * size,
        "object frame x, y, z (its pose)",
    );
    for c in &grasp.hand.contacts {
        scene.push(
            Layer::Marker,
            CONTACT,
            Shape::Dot {
                p: c.object_point,
                radius: 5.5,
                outline: false,
            },
        );
        scene.push(
            Layer::Arrow,
            NORMAL,
            Shape::Arrow {
                from: c.object_point,
                vector: -c.object_normal * (0.12 * size),
                width: 2.0,
            },
        );
    }
    scene.legend("contacts (on the object)", CONTACT, LegendKind::Dot);
    scene.legend("inward contact normals", NORMAL, LegendKind::Arrow);
    let value = grasp.metric(metric).map_or("n/a".to_string(), fmt);
    let size_px = if views.len() <= 1 {
        (1100, 800)
    } else {
        (1500, 1150)
    };
    Ok(Figure {
        title: format!("best grasp: {} on {}", hand.name, object_label(object)),
        subtitle: format!(
            "pregrasp {} · {} contacts · {} = {} · ε = {}",
            grasp.index,
            grasp.hand.contacts.len(),
            metric.name(),
            value,
            grasp.epsilon.map_or("n/a".to_string(), fmt)
        ),
        unit: hand.length_unit.clone(),
        scene,
        views,
        size: size_px,
    })
}

fn object_label(o: &GraspObject) -> String {
    match &o.kind {
        ObjectKind::Sphere { .. } => "a sphere".into(),
        ObjectKind::Box { .. } => "a box".into(),
        ObjectKind::Cylinder { .. } => "a cylinder".into(),
        ObjectKind::Mesh { source, .. } => file_name(source),
    }
}
