//! Orthographic views and the world → pixel map of one figure panel.
//!
//! A [`View`] is a fixed rotation whose rows are the screen's right, up and
//! toward-the-viewer directions in world coordinates; [`Projection`] adds the
//! uniform scale and offset that fit a bounding box into a pixel rectangle.
//! Pixels grow right and down, as in both plotters backends.

use nalgebra::{Matrix3, Point3, Vector2, Vector3};

/// An orthographic view direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum View {
    /// MATLAB's default 3-D view (`view(3)`: azimuth −37.5°, elevation 30°), as SynGrasp's figures.
    Iso,
    /// Looking along +y: x to the right, z up.
    Front,
    /// Looking down along −z: x to the right, y up.
    Top,
    /// Looking along −x: y to the right, z up.
    Side,
}

impl View {
    /// Every view, in the order of `--view all`.
    pub const ALL: [View; 4] = [View::Iso, View::Front, View::Top, View::Side];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            View::Iso => "iso",
            View::Front => "front",
            View::Top => "top",
            View::Side => "side",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<View> {
        View::ALL.into_iter().find(|v| v.name() == s)
    }

    /// World → screen rotation: rows are the screen's right, up and
    /// toward-the-viewer unit vectors in world coordinates (a proper rotation).
    pub fn rotation(self) -> Matrix3<f64> {
        match self {
            View::Front => Matrix3::new(
                1.0, 0.0, 0.0, //
                0.0, 0.0, 1.0, //
                0.0, -1.0, 0.0,
            ),
            View::Top => Matrix3::identity(),
            View::Side => Matrix3::new(
                0.0, 1.0, 0.0, //
                0.0, 0.0, 1.0, //
                1.0, 0.0, 0.0,
            ),
            View::Iso => azimuth_elevation(-37.5_f64.to_radians(), 30.0_f64.to_radians()),
        }
    }

    /// The world axes along the screen's horizontal and vertical directions, for
    /// axis labels; `None` for an oblique view.
    pub fn axis_names(self) -> Option<(&'static str, &'static str)> {
        match self {
            View::Front => Some(("x", "z")),
            View::Top => Some(("x", "y")),
            View::Side => Some(("y", "z")),
            View::Iso => None,
        }
    }
}

/// MATLAB's `view(az, el)` as a rotation: the camera looks from azimuth `az`
/// (about +z, from −y) and elevation `el` toward the origin, z up on screen.
pub fn azimuth_elevation(az: f64, el: f64) -> Matrix3<f64> {
    let (sa, ca) = az.sin_cos();
    let (se, ce) = el.sin_cos();
    let right = Vector3::new(ca, sa, 0.0);
    let toward = Vector3::new(sa * ce, -ca * ce, se);
    let up = toward.cross(&right);
    Matrix3::from_rows(&[right.transpose(), up.transpose(), toward.transpose()])
}

/// A pixel rectangle: left, top, width, height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelRect {
    /// Left edge, pixels.
    pub left: f64,
    /// Top edge, pixels.
    pub top: f64,
    /// Width, pixels.
    pub width: f64,
    /// Height, pixels.
    pub height: f64,
}

impl PixelRect {
    /// Centre of the rectangle.
    pub fn center(&self) -> (f64, f64) {
        (self.left + 0.5 * self.width, self.top + 0.5 * self.height)
    }
}

/// World → pixel map of one panel: `pixel = c + s (Π R (p − m))` with the screen
/// y axis flipped, Π dropping the depth row, m the centre of the fitted box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The view.
    pub view: View,
    /// World → screen rotation ([`View::rotation`]).
    pub rotation: Matrix3<f64>,
    /// Pixels per model length unit (the same on both screen axes).
    pub scale: f64,
    /// Screen coordinates (model units) drawn at the rectangle's centre.
    pub screen_center: Vector2<f64>,
    /// The pixel rectangle of the plot.
    pub rect: PixelRect,
}

impl Projection {
    /// Fits the points into `rect` (uniform scale, centred), leaving `margin`
    /// (a fraction of the extent, on each side) free. Degenerate sets (one point,
    /// none) get a 1-unit extent so the scale stays finite.
    pub fn fit<'a>(
        view: View,
        points: impl IntoIterator<Item = &'a Point3<f64>>,
        rect: PixelRect,
        margin: f64,
    ) -> Projection {
        let rotation = view.rotation();
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for p in points {
            let s = rotation * p.coords;
            lo = lo.inf(&s.xy());
            hi = hi.sup(&s.xy());
        }
        if !lo.x.is_finite() {
            lo = Vector2::zeros();
            hi = Vector2::zeros();
        }
        let extent = (hi - lo).map(|e| e.max(1e-9));
        let extent = if extent.max() <= 1e-9 {
            Vector2::repeat(1.0)
        } else {
            extent
        };
        let usable = 1.0 / (1.0 + 2.0 * margin);
        let scale = (rect.width * usable / extent.x).min(rect.height * usable / extent.y);
        Projection {
            view,
            rotation,
            scale,
            screen_center: (lo + hi) * 0.5,
            rect,
        }
    }

    /// Screen coordinates (right, up, toward the viewer) of a world point, model units.
    pub fn screen(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.rotation * p.coords
    }

    /// Depth of a world point: larger is nearer the viewer.
    pub fn depth(&self, p: &Point3<f64>) -> f64 {
        self.rotation.row(2).transpose().dot(&p.coords)
    }

    /// Pixel position (x right, y down) of a world point, unrounded.
    pub fn to_pixel_f(&self, p: &Point3<f64>) -> (f64, f64) {
        let s = self.screen(p);
        self.screen_to_pixel_f(s.x, s.y)
    }

    /// Pixel position of screen coordinates (model units).
    pub fn screen_to_pixel_f(&self, u: f64, v: f64) -> (f64, f64) {
        let (cx, cy) = self.rect.center();
        (
            cx + self.scale * (u - self.screen_center.x),
            cy - self.scale * (v - self.screen_center.y),
        )
    }

    /// Pixel of a world point, rounded as the backends round coordinates.
    pub fn to_pixel(&self, p: &Point3<f64>) -> (i32, i32) {
        let (x, y) = self.to_pixel_f(p);
        (x.round() as i32, y.round() as i32)
    }

    /// Screen coordinate (model units) of a pixel column and row: the inverse map
    /// restricted to the screen plane.
    pub fn pixel_to_screen(&self, x: f64, y: f64) -> (f64, f64) {
        let (cx, cy) = self.rect.center();
        (
            self.screen_center.x + (x - cx) / self.scale,
            self.screen_center.y - (y - cy) / self.scale,
        )
    }

    /// The 2 × 3 matrix that maps a world vector to its screen displacement
    /// (model units, y up).
    pub fn screen_matrix(&self) -> nalgebra::Matrix2x3<f64> {
        self.rotation.fixed_rows::<2>(0).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotations_are_proper() {
        for v in View::ALL {
            let r = v.rotation();
            assert!(
                (r * r.transpose() - Matrix3::identity()).norm() < 1e-12,
                "{v:?}"
            );
            assert!((r.determinant() - 1.0).abs() < 1e-12, "{v:?}");
        }
    }

    #[test]
    fn iso_is_matlab_view3() {
        // MATLAB view(3): the camera sits at az −37.5°, el 30°, i.e. at −x, −y, +z.
        let r = View::Iso.rotation();
        let toward = r.row(2);
        assert!(toward[0] < 0.0 && toward[1] < 0.0 && toward[2] > 0.0);
        // The world z axis projects straight up.
        let z = r * Vector3::z();
        assert!(z.x.abs() < 1e-12 && z.y > 0.0);
    }
}
