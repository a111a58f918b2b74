//! The analysis as RViz/Foxglove markers: links, contacts, friction cones, optimal
//! forces, object centre and stiffness ellipsoid.

use super::msgs::*;
use crate::stream::GraspOutput;

/// The translational stiffness ellipsoid: a sphere marker at the object centre whose
/// axes are the eigenvectors of K's force/displacement block, lengths proportional to
/// the eigenvalues (the largest 5 cm). `None` when that block is not positive definite.
fn stiffness_ellipsoid(out: &GraspOutput) -> Option<(Quaternion, Vector3)> {
    let k =
        nalgebra::Matrix3::from_fn(|r, c| 0.5 * (out.stiffness[(r, c)] + out.stiffness[(c, r)]));
    let eig = k.symmetric_eigen();
    let max = eig.eigenvalues.max();
    if max.is_nan() || max <= 0.0 || eig.eigenvalues.min() <= 0.0 {
        return None;
    }
    let mut rot = eig.eigenvectors;
    if rot.determinant() < 0.0 {
        rot.column_mut(2).neg_mut();
    }
    let q = nalgebra::UnitQuaternion::from_matrix(&rot);
    let s = |i: usize| 0.05 * eig.eigenvalues[i] / max;
    Some((
        Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
        Vector3 {
            x: s(0),
            y: s(1),
            z: s(2),
        },
    ))
}

/// Links, contact points, normals, friction cones, optimal forces (one arrow per
/// contact, ns `forces`, id = contact index, 5 mm per newton), object centre and the
/// stiffness ellipsoid for RViz/Foxglove. `stale_arrows`: how many force arrows the
/// previous message had (the ones beyond this message's are deleted).
pub fn markers(out: &GraspOutput, header: &Header, stale_arrows: usize) -> MarkerArray {
    let color = |r, g, b| ColorRGBA { r, g, b, a: 1.0 };
    let base = |ns: &str, kind: i32, scale: f64, c: ColorRGBA| Marker {
        header: header.clone(),
        ns: ns.into(),
        id: 0,
        kind,
        action: Marker::ADD,
        scale: Vector3 {
            x: scale,
            y: scale,
            z: scale,
        },
        color: c,
        ..Marker::default()
    };
    let mut points = base("contacts", Marker::SPHERE_LIST, 0.006, color(1.0, 0.2, 0.2));
    points.points = out.contact_points.iter().map(|p| Point::from(*p)).collect();
    // Normals 2 cm long.
    let mut normals = base("normals", Marker::LINE_LIST, 0.001, color(0.2, 0.4, 1.0));
    for (p, n) in out.contact_points.iter().zip(&out.contact_normals) {
        normals.points.push(Point::from(*p));
        normals.points.push(Point::from([
            p[0] + 0.02 * n[0],
            p[1] + 0.02 * n[1],
            p[2] + 0.02 * n[2],
        ]));
    }
    // The links as line segments.
    let mut links = base("links", Marker::LINE_LIST, 0.004, color(0.6, 0.6, 0.65));
    for [a, b] in &out.link_segments {
        links.points.push(Point::from(*a));
        links.points.push(Point::from(*b));
    }
    // Forces at 5 mm per newton, as arrows (points: tail, head; scale: shaft and head
    // diameter, head length).
    let mut arrows = Vec::with_capacity(out.contact_forces.len().max(stale_arrows));
    for (i, (p, f)) in out
        .contact_points
        .iter()
        .zip(&out.contact_forces)
        .enumerate()
    {
        let mut a = base("forces", Marker::ARROW, 0.0, color(0.1, 0.8, 0.1));
        a.id = i as i32;
        a.scale = Vector3 {
            x: 0.0015,
            y: 0.003,
            z: 0.004,
        };
        a.points.push(Point::from(*p));
        a.points.push(Point::from([
            p[0] + 0.005 * f[0],
            p[1] + 0.005 * f[1],
            p[2] + 0.005 * f[2],
        ]));
        arrows.push(a);
    }
    for i in out.contact_forces.len()..stale_arrows {
        let mut a = base("forces", Marker::ARROW, 0.0, color(0.1, 0.8, 0.1));
        a.id = i as i32;
        a.action = Marker::DELETE;
        arrows.push(a);
    }
    let mut center = base(
        "object_center",
        Marker::SPHERE_LIST,
        0.004,
        color(1.0, 1.0, 0.2),
    );
    center.points.push(Point::from(out.object_center));
    // Friction cones, 1.5 cm long, 8 generators each, opening into the object.
    let mut cones = base(
        "friction_cones",
        Marker::LINE_LIST,
        0.0005,
        color(0.9, 0.6, 0.1),
    );
    for ((p, n), c) in out
        .contact_points
        .iter()
        .zip(&out.contact_normals)
        .zip(&out.contacts)
    {
        let n = nalgebra::Vector3::from(*n);
        let (u, v) = crate::math::frames::tangent_basis(&n);
        for k in 0..8 {
            let a = std::f64::consts::TAU * k as f64 / 8.0;
            let g = (n + c.mu * (a.cos() * u + a.sin() * v)).normalize() * 0.015;
            cones.points.push(Point::from(*p));
            cones
                .points
                .push(Point::from([p[0] + g.x, p[1] + g.y, p[2] + g.z]));
        }
    }
    let mut ellipsoid = base(
        "stiffness_ellipsoid",
        Marker::SPHERE,
        0.0,
        ColorRGBA {
            r: 0.6,
            g: 0.2,
            b: 0.8,
            a: 0.4,
        },
    );
    ellipsoid.pose.position = Point::from(out.object_center);
    match stiffness_ellipsoid(out) {
        Some((q, scale)) => {
            ellipsoid.pose.orientation = q;
            ellipsoid.scale = scale;
        }
        // Nothing to show (singular grasp, no contacts): remove the last one.
        None => ellipsoid.action = Marker::DELETE,
    }
    let mut markers = vec![links, points, normals, center, cones, ellipsoid];
    markers.extend(arrows);
    for m in &mut markers {
        keep_finite(m);
    }
    MarkerArray { markers }
}

/// Every number of a marker (pose, scale, colour, points) is finite.
fn is_finite(m: &Marker) -> bool {
    let (p, o, c) = (&m.pose.position, &m.pose.orientation, &m.color);
    let fixed = [
        p.x,
        p.y,
        p.z,
        o.x,
        o.y,
        o.z,
        o.w,
        m.scale.x,
        m.scale.y,
        m.scale.z,
        f64::from(c.r),
        f64::from(c.g),
        f64::from(c.b),
        f64::from(c.a),
    ];
    fixed.iter().all(|v| v.is_finite())
        && m.points
            .iter()
            .all(|q| q.x.is_finite() && q.y.is_finite() && q.z.is_finite())
}

/// A marker with a number that is not finite (a geometry beyond f64's range) is
/// published as a deletion of that marker, with finite defaults: no message carries
/// NaN or infinity, and the viewer drops the stale shape.
fn keep_finite(m: &mut Marker) {
    if !is_finite(m) {
        m.action = Marker::DELETE;
        m.points.clear();
        m.pose = Pose::default();
        m.scale = Vector3::default();
        m.color = ColorRGBA::default();
    }
}
