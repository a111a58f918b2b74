//! The 3-D content of a figure: primitives in world coordinates (model units),
//! independent of views and backends.
//!
//! Figures are built as a [`Scene`] (see [`super::figure`]) and drawn by
//! [`super::draw`] in every requested view.

use nalgebra::{Matrix3, Point3, Vector3};

/// An RGBA colour (alpha in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Opacity.
    pub a: f64,
}

impl Color {
    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b, a: 1.0 }
    }

    /// The same colour with opacity `a`.
    pub const fn alpha(self, a: f64) -> Color {
        Color { a, ..self }
    }

    /// The colour mixed with white by `t` (0: unchanged, 1: white), opaque.
    pub fn lighten(self, t: f64) -> Color {
        let mix = |c: u8| (c as f64 + (255.0 - c as f64) * t).round() as u8;
        Color::rgb(mix(self.r), mix(self.g), mix(self.b))
    }
}

/// What kind of primitive an item is, for depth ordering: primitives are drawn
/// far to near in every view (see [`super::draw`]); at (nearly) equal depth a
/// higher layer is drawn over a lower one, so a joint marker stays visible on
/// its own link and an arrow on the contact it starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Layer {
    /// Translucent solids (object, palm, cones, ellipsoids).
    Solid = 0,
    /// Hand links and joints.
    Hand = 1,
    /// Frames, contacts, markers.
    Marker = 2,
    /// Arrows of forces and motions.
    Arrow = 3,
}

impl Layer {
    /// Depth bias of the layer, in pixels toward the viewer: it breaks ties
    /// between primitives that touch (a marker on a link end, an arrow's tail on
    /// a marker) without reordering primitives that are really apart in depth.
    pub fn depth_bias_px(self) -> f64 {
        match self {
            Layer::Solid | Layer::Hand => 0.0,
            Layer::Marker => 5.0,
            Layer::Arrow => 7.0,
        }
    }
}

/// One primitive.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A straight segment of a given width in pixels.
    Segment {
        /// Start.
        a: Point3<f64>,
        /// End.
        b: Point3<f64>,
        /// Stroke width, pixels.
        width: f64,
    },
    /// A polyline (open) of a given width in pixels.
    Polyline {
        /// Vertices.
        points: Vec<Point3<f64>>,
        /// Stroke width, pixels.
        width: f64,
    },
    /// A disc of a given radius in pixels, optionally outlined in black.
    Dot {
        /// Centre.
        p: Point3<f64>,
        /// Radius, pixels.
        radius: f64,
        /// Black outline.
        outline: bool,
    },
    /// A square marker of half-side `half` pixels, optionally outlined in black
    /// (complete, bonded contacts).
    Square {
        /// Centre.
        p: Point3<f64>,
        /// Half side, pixels.
        half: f64,
        /// Black outline.
        outline: bool,
    },
    /// A convex solid drawn as the filled 2-D convex hull of its projected
    /// points (exact for convex solids under orthographic projection), plus
    /// optional edges.
    Hull {
        /// Points whose hull is the silhouette.
        points: Vec<Point3<f64>>,
        /// Edges drawn over the fill (index pairs into `points`).
        edges: Vec<(usize, usize)>,
    },
    /// An ellipsoid `{c + A x : |x| ≤ 1}` drawn by its exact silhouette and its
    /// principal axes.
    Ellipsoid {
        /// Centre.
        center: Point3<f64>,
        /// Linear map of the unit ball (columns may be zero for flat ellipsoids).
        axes: Matrix3<f64>,
    },
    /// An arrow from `from` along `vector` (world units), with a head of fixed pixel size.
    Arrow {
        /// Tail.
        from: Point3<f64>,
        /// Direction and length.
        vector: Vector3<f64>,
        /// Stroke width, pixels.
        width: f64,
    },
    /// A moment (axial vector) from `from` along `vector`: an arrow with a double
    /// head, the engineering convention for moments.
    MomentArrow {
        /// Tail.
        from: Point3<f64>,
        /// Direction (right-hand rule) and length.
        vector: Vector3<f64>,
        /// Stroke width, pixels.
        width: f64,
    },
}

/// A coloured primitive on a layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// The geometry.
    pub shape: Shape,
    /// Colour (fill colour for solids; their outline is darker and opaque).
    pub color: Color,
    /// Drawing layer.
    pub layer: Layer,
}

impl Item {
    /// Representative points, for fitting the views and for depth sorting.
    pub fn points(&self) -> Vec<Point3<f64>> {
        match &self.shape {
            Shape::Segment { a, b, .. } => vec![*a, *b],
            Shape::Polyline { points, .. } | Shape::Hull { points, .. } => points.clone(),
            Shape::Dot { p, .. } | Shape::Square { p, .. } => vec![*p],
            Shape::Ellipsoid { center, axes } => {
                let mut v = vec![*center];
                for k in 0..3 {
                    let a = axes.column(k).into_owned();
                    v.push(center + a);
                    v.push(center - a);
                }
                v
            }
            Shape::Arrow { from, vector, .. } | Shape::MomentArrow { from, vector, .. } => {
                vec![*from, from + vector]
            }
        }
    }
}

/// A legend entry: a swatch of `color` drawn as `kind`, and a label.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// Label text.
    pub label: String,
    /// Swatch colour.
    pub color: Color,
    /// Swatch style.
    pub kind: LegendKind,
}

/// Swatch styles of the legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendKind {
    /// A thick line.
    Line,
    /// A dot.
    Dot,
    /// A filled square.
    Fill,
    /// An arrow.
    Arrow,
    /// A double-headed arrow (a moment).
    MomentArrow,
    /// A square marker.
    Square,
    /// A dot with a ring around it (a soft-finger contact and its patch).
    Ring,
}

/// Everything a figure shows, in world coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    /// Primitives.
    pub items: Vec<Item>,
    /// Legend entries, in order.
    pub legend: Vec<LegendEntry>,
    /// Points that must be inside every view (in addition to the items).
    pub extra_bounds: Vec<Point3<f64>>,
}

impl Scene {
    /// Adds a primitive.
    pub fn push(&mut self, layer: Layer, color: Color, shape: Shape) {
        self.items.push(Item {
            shape,
            color,
            layer,
        });
    }

    /// Adds a legend entry (once per label).
    pub fn legend(&mut self, label: impl Into<String>, color: Color, kind: LegendKind) {
        let label = label.into();
        if !self.legend.iter().any(|e| e.label == label) {
            self.legend.push(LegendEntry { label, color, kind });
        }
    }

    /// Every point the views must contain.
    pub fn bounds_points(&self) -> Vec<Point3<f64>> {
        let mut v: Vec<Point3<f64>> = self.items.iter().flat_map(Item::points).collect();
        v.extend(self.extra_bounds.iter().copied());
        v
    }
}

/// Two unit vectors completing `n` (unit) to a right-handed orthonormal basis.
pub fn orthonormal_complement(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    crate::math::frames::tangent_basis(n)
}

/// Points of a circle of radius `r` about `center` in the plane normal to `n` (unit).
pub fn circle(center: &Point3<f64>, n: &Vector3<f64>, r: f64, segments: usize) -> Vec<Point3<f64>> {
    let (u, v) = orthonormal_complement(n);
    (0..segments)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / segments as f64;
            center + (u * t.cos() + v * t.sin()) * r
        })
        .collect()
}
