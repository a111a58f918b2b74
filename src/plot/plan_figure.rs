//! The figure of a planned grasp (`graspkit plan --figure`): the closed hand at its
//! pose, the contacts with their inward normals, and the object with its pose.

use super::draw::Figure;
use super::figure::{add_hand, fmt, hand_size, CONTACT};
use super::scene::{Color, Layer, LegendKind, Scene, Shape};
use super::View;
use crate::hand::HandModel;
use crate::kinematics::{forward_kinematics, HandData};
use crate::object::{GraspObject, ObjectKind};
use crate::planner::{Metric, PlannedGrasp};
use nalgebra::{Matrix3, Point3, Vector3};

const OBJECT: Color = Color::rgb(120, 150, 200);
const NORMAL: Color = Color::rgb(110, 60, 170);

/// Adds `object` with its pose: box corners, sphere, cylinder rims, or the
/// silhouette of a mesh's vertices (exact for a convex mesh).
pub fn add_posed_object(scene: &mut Scene, object: &GraspObject) {
    let color = OBJECT.alpha(0.35);
    let pose = object.pose;
    let (points, edges, label): (Vec<Point3<f64>>, Vec<(usize, usize)>, String) = match &object.kind
    {
        ObjectKind::Sphere { radius } => {
            scene.push(
                Layer::Solid,
                color,
                Shape::Ellipsoid {
                    center: object.center(),
                    axes: Matrix3::identity() * *radius,
                },
            );
            scene.legend(
                format!("object: sphere r = {}", fmt(*radius)),
                color,
                LegendKind::Fill,
            );
            return;
        }
        ObjectKind::Box { size } => {
            let h = Vector3::from(*size) * 0.5;
            let pts = (0..8)
                .map(|i| {
                    let s = |b: usize| if i & (1 << b) != 0 { 1.0 } else { -1.0 };
                    pose * Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z)
                })
                .collect();
            let mut edges = Vec::new();
            for i in 0..8usize {
                for b in 0..3 {
                    let k = i ^ (1 << b);
                    if i < k {
                        edges.push((i, k));
                    }
                }
            }
            let label = format!(
                "object: box {} × {} × {}",
                fmt(size[0]),
                fmt(size[1]),
                fmt(size[2])
            );
            (pts, edges, label)
        }
        ObjectKind::Cylinder { radius, height } => {
            let n = 48;
            let mut pts = Vec::with_capacity(2 * n);
            for z in [-height / 2.0, height / 2.0] {
                for k in 0..n {
                    let t = std::f64::consts::TAU * k as f64 / n as f64;
                    pts.push(pose * Point3::new(radius * t.cos(), radius * t.sin(), z));
                }
            }
            let mut edges: Vec<(usize, usize)> = (0..n).map(|k| (k, (k + 1) % n)).collect();
            edges.extend((0..n).map(|k| (n + k, n + (k + 1) % n)));
            let label = format!(
                "object: cylinder r = {}, h = {}",
                fmt(*radius),
                fmt(*height)
            );
            (pts, edges, label)
        }
        ObjectKind::Mesh { source, convex, .. } => {
            let sp = object.shape_pose();
            let shape = object.shape();
            let local: Vec<Point3<f64>> = if let Some(c) = shape.as_convex_polyhedron() {
                c.points().to_vec()
            } else if let Some(m) = shape.as_trimesh() {
                m.vertices().to_vec()
            } else {
                Vec::new()
            };
            let pts = local.iter().map(|p| sp * p).collect();
            let name = std::path::Path::new(source)
                .file_name()
                .map_or(source.clone(), |f| f.to_string_lossy().into_owned());
            let what = if *convex {
                "convex hull"
            } else {
                "silhouette of the hull"
            };
            (pts, Vec::new(), format!("object: mesh {name} ({what})"))
        }
    };
    scene.push(Layer::Solid, color, Shape::Hull { points, edges });
    scene.legend(label, color, LegendKind::Fill);
}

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
) -> crate::GraspResult<Figure> {
    let mut kin = HandData::new(hand);
    kin.world_from_hand = grasp.hand.pose;
    forward_kinematics(hand, &mut kin, grasp.hand.q.as_slice())?;
    let mut scene = Scene::default();
    add_posed_object(&mut scene, object);
    add_hand(&mut scene, hand, &kin, 0.0);
    let size = hand_size(&kin);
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
        ObjectKind::Mesh { source, .. } => std::path::Path::new(source)
            .file_name()
            .map_or(source.clone(), |f| f.to_string_lossy().into_owned()),
    }
}
