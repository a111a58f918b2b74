//! Drawing a [`Figure`] with plotters, on any [`DrawingBackend`]: the SVG
//! backend for vector output and the RGB bitmap backend (encoded by `png`).
//!
//! Everything is drawn in pixel coordinates computed by
//! [`super::projection::Projection`], so a test can predict where a world point
//! lands. Text uses DejaVu Sans, embedded in the binary (the `dejavu` crate) and
//! registered with plotters' `ab_glyph` font support: no system fonts or
//! fontconfig are needed.

use super::projection::{PixelRect, Projection, View};
use super::scene::{Color, Item, LegendKind, Scene, Shape};
use super::PlotError;
use nalgebra::{Matrix2, Point3, SymmetricEigen, Vector2, Vector3};
use plotters::backend::{BitMapBackend, DrawingBackend, SVGBackend};
use plotters::coord::Shift;
use plotters::drawing::DrawingArea;
use plotters::drawing::IntoDrawingArea;
use plotters::element::{Circle, PathElement, Polygon, Rectangle, Text};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, IntoFont, RGBAColor, ShapeStyle, TextStyle};

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics (8-bit RGB).
    Png,
}

impl ImageFormat {
    /// The format of a file name's extension (`.svg` or `.png`, any case).
    ///
    /// # Errors
    /// [`PlotError::UnknownFormat`] for any other extension.
    pub fn from_path(path: &std::path::Path) -> Result<ImageFormat, PlotError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("svg") => Ok(ImageFormat::Svg),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(PlotError::UnknownFormat(path.display().to_string())),
        }
    }
}

/// A complete figure: a scene, the views to show it in, a title, a size.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title (the scenario name).
    pub title: String,
    /// Second title line (hand, what is shown).
    pub subtitle: String,
    /// Length unit of the model, for axes and scale bars.
    pub unit: String,
    /// The content.
    pub scene: Scene,
    /// Views, one panel each, in a grid.
    pub views: Vec<View>,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

/// One panel of the figure's grid: its cell, and the projection of its plot area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Panel {
    /// The view.
    pub view: View,
    /// The panel's whole cell.
    pub cell: PixelRect,
    /// The world → pixel map of the plot area inside the cell.
    pub projection: Projection,
}

impl Panel {
    /// `Ok` when the panel's world → pixel map is finite: a positive normal scale,
    /// a finite centre and a finite world width (what the axes and the scale bar
    /// are computed from).
    ///
    /// # Errors
    /// [`PlotError::Extent`] with the scene's extent.
    pub fn check_drawable(&self, unit: &str) -> Result<(), PlotError> {
        let p = &self.projection;
        let extent = p.rect.width.max(p.rect.height) / p.scale;
        if p.scale.is_normal()
            && extent.is_finite()
            && p.screen_center.iter().all(|c| c.is_finite())
        {
            Ok(())
        } else {
            Err(PlotError::Extent {
                extent,
                unit: unit.to_string(),
            })
        }
    }
}

/// Height of the title band, pixels.
const TITLE_HEIGHT: f64 = 58.0;
/// Width of the legend column, pixels.
const LEGEND_WIDTH: f64 = 270.0;
/// Margins of a plot area inside its cell: left, right, top, bottom.
const MARGINS: (f64, f64, f64, f64) = (66.0, 14.0, 28.0, 46.0);
/// Free space around the content inside a plot area (fraction of the extent per side).
const FIT_MARGIN: f64 = 0.04;
const BACKGROUND: RGBAColor = RGBAColor(255, 255, 255, 1.0);
const INK: RGBAColor = RGBAColor(20, 20, 20, 1.0);
const GRID: RGBAColor = RGBAColor(225, 225, 225, 1.0);
const FONT: &str = "sans-serif";

fn register_font() -> Result<(), PlotError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw(
            "the embedded DejaVu Sans font does not load".into(),
        ))
    }
}

impl Figure {
    /// The grid of panels: one column for one view, two columns otherwise; every
    /// panel at the same scale (the largest that fits all), so views compare.
    pub fn layout(&self) -> Vec<Panel> {
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        let legend = if self.scene.legend.is_empty() {
            0.0
        } else {
            LEGEND_WIDTH
        };
        let n = self.views.len().max(1);
        let cols = if n == 1 { 1 } else { 2 };
        let rows = n.div_ceil(cols);
        let cw = (w - legend) / cols as f64;
        let ch = (h - TITLE_HEIGHT) / rows as f64;
        let points = self.scene.bounds_points();
        let (ml, mr, mt, mb) = MARGINS;
        let mut panels: Vec<Panel> = self
            .views
            .iter()
            .enumerate()
            .map(|(i, &view)| {
                let cell = PixelRect {
                    left: (i % cols) as f64 * cw,
                    top: TITLE_HEIGHT + (i / cols) as f64 * ch,
                    width: cw,
                    height: ch,
                };
                let rect = PixelRect {
                    left: cell.left + ml,
                    top: cell.top + mt,
                    width: (cw - ml - mr).max(10.0),
                    height: (ch - mt - mb).max(10.0),
                };
                Panel {
                    view,
                    cell,
                    projection: Projection::fit(view, points.iter(), rect, FIT_MARGIN),
                }
            })
            .collect();
        let scale = panels
            .iter()
            .map(|p| p.projection.scale)
            .fold(f64::INFINITY, f64::min);
        for p in &mut panels {
            p.projection.scale = scale;
        }
        panels
    }

    /// Renders to SVG text.
    ///
    /// # Errors
    /// A drawing failure of plotters (reported with its message).
    pub fn to_svg(&self) -> Result<String, PlotError> {
        register_font()?;
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, self.size).into_drawing_area();
            self.draw_on(&root)?;
            root.present().map_err(draw_err)?;
        }
        Ok(out)
    }

    /// Renders to PNG bytes (8-bit RGB).
    ///
    /// # Errors
    /// A drawing or encoding failure.
    pub fn to_png(&self) -> Result<Vec<u8>, PlotError> {
        register_font()?;
        let (w, h) = self.size;
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, self.size).into_drawing_area();
            self.draw_on(&root)?;
            root.present().map_err(draw_err)?;
        }
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc
                .write_header()
                .map_err(|e| PlotError::Draw(format!("PNG encoding: {e}")))?;
            writer
                .write_image_data(&rgb)
                .map_err(|e| PlotError::Draw(format!("PNG encoding: {e}")))?;
        }
        Ok(out)
    }

    /// Renders in `format`.
    ///
    /// # Errors
    /// As [`Figure::to_svg`] and [`Figure::to_png`].
    pub fn render(&self, format: ImageFormat) -> Result<Vec<u8>, PlotError> {
        match format {
            ImageFormat::Svg => self.to_svg().map(String::into_bytes),
            ImageFormat::Png => self.to_png(),
        }
    }

    /// Draws the whole figure on a plotters drawing area of [`Figure::size`].
    ///
    /// # Errors
    /// A drawing failure of the backend.
    pub fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), PlotError> {
        register_font()?;
        root.fill(&BACKGROUND).map_err(draw_err)?;
        let (w, _) = self.size;
        let title = TextStyle::from((FONT, 22).into_font())
            .color(&INK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(self.title.clone(), (w as i32 / 2, 8), title))
            .map_err(draw_err)?;
        let sub = TextStyle::from((FONT, 15).into_font())
            .color(&RGBAColor(80, 80, 80, 1.0))
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(self.subtitle.clone(), (w as i32 / 2, 34), sub))
            .map_err(draw_err)?;
        let panels = self.layout();
        for panel in &panels {
            panel.check_drawable(&self.unit)?;
        }
        for panel in &panels {
            self.draw_panel(root, panel)?;
        }
        self.draw_legend(root)?;
        Ok(())
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> Result<(), PlotError> {
        let proj = &panel.projection;
        let r = proj.rect;
        let label = TextStyle::from((FONT, 15).into_font())
            .color(&INK)
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        root.draw(&Text::new(
            format!("{} view", panel.view.name()),
            ((r.left + 0.5 * r.width) as i32, (r.top - 6.0) as i32),
            label,
        ))
        .map_err(draw_err)?;
        let frame = [
            (r.left.round() as i32, r.top.round() as i32),
            (
                (r.left + r.width).round() as i32,
                (r.top + r.height).round() as i32,
            ),
        ];
        match panel.view.axis_names() {
            Some(names) => self.draw_axes(root, proj, names)?,
            None => self.draw_triad_and_scale(root, proj)?,
        }
        root.draw(&Rectangle::new(
            frame,
            ShapeStyle::from(&INK).stroke_width(1),
        ))
        .map_err(draw_err)?;
        for f in self.fragments(proj) {
            f.draw(root)?;
        }
        Ok(())
    }

    /// The panel's content as 2-D primitives in drawing order (far to near).
    ///
    /// Painter's algorithm with depth per primitive rather than per item: lines
    /// (links, polylines, edges of solids, arrow shafts, ellipsoid axes) are cut
    /// into pieces spanning at most [`PIECE_DEPTH_PX`] of depth, each sorted by
    /// its own mid-depth, so a link that passes behind one finger and in front of
    /// another is drawn correctly at both crossings. Dots and arrow heads sort
    /// at their point, fills of translucent solids at the centroid of their
    /// points. The sort key adds [`super::scene::Layer::depth_bias_px`]; ties keep the scene's
    /// order (stable sort), so the output is deterministic.
    pub fn fragments(&self, proj: &Projection) -> Vec<Fragment> {
        let mut out = Vec::new();
        for (i, item) in self.scene.items.iter().enumerate() {
            item_fragments(proj, item, i, &mut out);
        }
        out.sort_by(|a, b| a.depth.total_cmp(&b.depth));
        out
    }

    fn draw_axes<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        proj: &Projection,
        (hname, vname): (&str, &str),
    ) -> Result<(), PlotError> {
        let r = proj.rect;
        let (u0, v1) = proj.pixel_to_screen(r.left, r.top);
        let (u1, v0) = proj.pixel_to_screen(r.left + r.width, r.top + r.height);
        let font = (FONT, 13).into_font();
        let grid = ShapeStyle::from(&GRID).stroke_width(1);
        let ink = ShapeStyle::from(&INK).stroke_width(1);
        let step = nice_step(u1 - u0, r.width / 90.0).max(nice_step(v1 - v0, r.height / 60.0));
        let bottom = (r.top + r.height).round() as i32;
        let left = r.left.round() as i32;
        for u in ticks(u0, u1, step) {
            let (x, _) = proj.screen_to_pixel_f(u, 0.0);
            let x = x.round() as i32;
            root.draw(&PathElement::new(
                vec![(x, r.top.round() as i32), (x, bottom)],
                grid,
            ))
            .map_err(draw_err)?;
            root.draw(&PathElement::new(vec![(x, bottom), (x, bottom + 5)], ink))
                .map_err(draw_err)?;
            let style = TextStyle::from(font.clone())
                .color(&INK)
                .pos(Pos::new(HPos::Center, VPos::Top));
            root.draw(&Text::new(format_tick(u, step), (x, bottom + 7), style))
                .map_err(draw_err)?;
        }
        for v in ticks(v0, v1, step) {
            let (_, y) = proj.screen_to_pixel_f(0.0, v);
            let y = y.round() as i32;
            root.draw(&PathElement::new(
                vec![(left, y), ((r.left + r.width).round() as i32, y)],
                grid,
            ))
            .map_err(draw_err)?;
            root.draw(&PathElement::new(vec![(left - 5, y), (left, y)], ink))
                .map_err(draw_err)?;
            let style = TextStyle::from(font.clone())
                .color(&INK)
                .pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(format_tick(v, step), (left - 7, y), style))
                .map_err(draw_err)?;
        }
        let style = TextStyle::from(font.clone())
            .color(&INK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(
            format!("{hname} [{}]", self.unit),
            ((r.left + 0.5 * r.width) as i32, bottom + 26),
            style,
        ))
        .map_err(draw_err)?;
        let style = TextStyle::from(font)
            .color(&INK)
            .pos(Pos::new(HPos::Right, VPos::Bottom));
        root.draw(&Text::new(
            format!("{vname} [{}]", self.unit),
            (left - 4, r.top.round() as i32 - 6),
            style,
        ))
        .map_err(draw_err)?;
        Ok(())
    }

    /// Oblique views have no meaningful axes: a world-axes triad and a scale bar.
    fn draw_triad_and_scale<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        proj: &Projection,
    ) -> Result<(), PlotError> {
        let r = proj.rect;
        let origin = (r.left + 34.0, r.top + r.height - 34.0);
        let m = proj.screen_matrix();
        let font = (FONT, 13).into_font();
        for (k, (name, color)) in [("x", AXIS_X), ("y", AXIS_Y), ("z", AXIS_Z)]
            .into_iter()
            .enumerate()
        {
            let d = m.column(k);
            let tip = (origin.0 + 24.0 * d.x, origin.1 - 24.0 * d.y);
            draw_arrow_px(root, origin, tip, to_rgba(color), 2.0)?;
            let style = TextStyle::from(font.clone())
                .color(&INK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            root.draw(&Text::new(
                name.to_string(),
                (
                    (origin.0 + 33.0 * d.x).round() as i32,
                    (origin.1 - 33.0 * d.y).round() as i32,
                ),
                style,
            ))
            .map_err(draw_err)?;
        }
        // Scale bar: a round length near a fifth of the plot width.
        let len = nice_step(r.width / proj.scale, 5.0);
        let px = len * proj.scale;
        let y = (r.top + r.height - 14.0).round() as i32;
        let x1 = (r.left + r.width - 14.0).round() as i32;
        let x0 = (r.left + r.width - 14.0 - px).round() as i32;
        let ink = ShapeStyle::from(&INK).stroke_width(2);
        root.draw(&PathElement::new(vec![(x0, y), (x1, y)], ink))
            .map_err(draw_err)?;
        for x in [x0, x1] {
            root.draw(&PathElement::new(vec![(x, y - 5), (x, y + 5)], ink))
                .map_err(draw_err)?;
        }
        let style = TextStyle::from(font)
            .color(&INK)
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        root.draw(&Text::new(
            format!("{} {}", format_tick(len, len), self.unit),
            ((x0 + x1) / 2, y - 7),
            style,
        ))
        .map_err(draw_err)?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), PlotError> {
        if self.scene.legend.is_empty() {
            return Ok(());
        }
        let x0 = self.size.0 as f64 - LEGEND_WIDTH + 12.0;
        let mut y = TITLE_HEIGHT + 30.0;
        let font = (FONT, 13).into_font();
        for e in &self.scene.legend {
            let c = to_rgba(e.color);
            let yc = y.round() as i32;
            let xs = x0.round() as i32;
            match e.kind {
                LegendKind::Line => {
                    root.draw(&PathElement::new(
                        vec![(xs, yc), (xs + 26, yc)],
                        ShapeStyle::from(&c).stroke_width(5),
                    ))
                    .map_err(draw_err)?;
                }
                LegendKind::Dot => {
                    root.draw(&Circle::new(
                        (xs + 13, yc),
                        5,
                        ShapeStyle::from(&c).filled(),
                    ))
                    .map_err(draw_err)?;
                    root.draw(&Circle::new(
                        (xs + 13, yc),
                        5,
                        ShapeStyle::from(&INK).stroke_width(1),
                    ))
                    .map_err(draw_err)?;
                }
                LegendKind::Fill => {
                    root.draw(&Rectangle::new(
                        [(xs + 2, yc - 7), (xs + 24, yc + 7)],
                        ShapeStyle::from(&c).filled(),
                    ))
                    .map_err(draw_err)?;
                    root.draw(&Rectangle::new(
                        [(xs + 2, yc - 7), (xs + 24, yc + 7)],
                        ShapeStyle::from(&to_rgba(e.color.darken())).stroke_width(1),
                    ))
                    .map_err(draw_err)?;
                }
                LegendKind::Arrow => {
                    draw_arrow_px(root, (x0, y), (x0 + 26.0, y), c, 2.0)?;
                }
                LegendKind::MomentArrow => {
                    draw_arrow_px(root, (x0, y), (x0 + 26.0, y), c, 2.0)?;
                    // The second head, as Sink::arrow places it.
                    let (tip, base) = (x0 + 26.0 - 0.75 * 11.7, x0 + 26.0 - 1.75 * 11.7);
                    root.draw(&Polygon::new(
                        vec![px((tip, y)), px((base, y - 5.3)), px((base, y + 5.3))],
                        ShapeStyle::from(&c).filled(),
                    ))
                    .map_err(draw_err)?;
                }
                LegendKind::Square => {
                    let corners = [(xs + 8, yc - 5), (xs + 18, yc + 5)];
                    root.draw(&Rectangle::new(corners, ShapeStyle::from(&c).filled()))
                        .map_err(draw_err)?;
                    root.draw(&Rectangle::new(
                        corners,
                        ShapeStyle::from(&INK).stroke_width(1),
                    ))
                    .map_err(draw_err)?;
                }
                LegendKind::Ring => {
                    root.draw(&Circle::new(
                        (xs + 13, yc),
                        5,
                        ShapeStyle::from(&c).filled(),
                    ))
                    .map_err(draw_err)?;
                    root.draw(&Circle::new(
                        (xs + 13, yc),
                        9,
                        ShapeStyle::from(&c).stroke_width(2),
                    ))
                    .map_err(draw_err)?;
                }
            }
            let style = TextStyle::from(font.clone())
                .color(&INK)
                .pos(Pos::new(HPos::Left, VPos::Center));
            // Long labels wrap at the legend width (about 30 characters).
            let lines = wrap(&e.label, 30);
            for (k, line) in lines.iter().enumerate() {
                root.draw(&Text::new(
                    line.clone(),
                    (xs + 34, yc + 16 * k as i32),
                    style.clone(),
                ))
                .map_err(draw_err)?;
            }
            y += 16.0 * lines.len() as f64 + 10.0;
        }
        Ok(())
    }
}

/// Colours of the world axes (x, y, z), as SynGrasp's frames.
pub const AXIS_X: Color = Color::rgb(214, 39, 40);
/// Colour of the world y axis.
pub const AXIS_Y: Color = Color::rgb(44, 160, 44);
/// Colour of the world z axis.
pub const AXIS_Z: Color = Color::rgb(31, 119, 180);

impl Color {
    /// A darker shade of the colour, opaque (outlines of solids).
    pub fn darken(self) -> Color {
        let f = |c: u8| (c as f64 * 0.6).round() as u8;
        Color::rgb(f(self.r), f(self.g), f(self.b))
    }
}

fn to_rgba(c: Color) -> RGBAColor {
    RGBAColor(c.r, c.g, c.b, c.a)
}

fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

fn px(p: (f64, f64)) -> (i32, i32) {
    (p.0.round() as i32, p.1.round() as i32)
}

/// Largest depth span of one line piece, in pixels (model units × scale): lines
/// are cut so that no piece spans more depth than this.
pub const PIECE_DEPTH_PX: f64 = 4.0;

/// Most pieces one line is cut into (a line spanning a whole panel in depth).
const MAX_PIECES: usize = 400;

/// A 2-D primitive of one panel, in pixels, with the key it is depth-sorted by.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragment {
    /// Sort key: depth toward the viewer (model units) plus the item layer's
    /// [`super::scene::Layer::depth_bias_px`] converted to model units.
    pub depth: f64,
    /// Index of the scene item the primitive belongs to.
    pub item: usize,
    /// What to draw.
    pub prim: Prim,
}

/// Pixel primitives (x right, y down, unrounded).
#[derive(Debug, Clone, PartialEq)]
pub enum Prim {
    /// An open polyline.
    Line {
        /// Vertices.
        points: Vec<(f64, f64)>,
        /// Stroke width, pixels.
        width: f64,
        /// Colour.
        color: Color,
    },
    /// A filled disc, optionally outlined in black.
    Disc {
        /// Centre.
        center: (f64, f64),
        /// Radius, pixels.
        radius: f64,
        /// Fill colour.
        color: Color,
        /// Black outline.
        outline: bool,
    },
    /// A filled axis-aligned square, optionally outlined in black.
    Square {
        /// Centre.
        center: (f64, f64),
        /// Half side, pixels.
        half: f64,
        /// Fill colour.
        color: Color,
        /// Black outline.
        outline: bool,
    },
    /// A filled polygon with an optional closed outline (colour, width).
    Polygon {
        /// Vertices.
        points: Vec<(f64, f64)>,
        /// Fill colour.
        color: Color,
        /// Outline colour and width.
        outline: Option<(Color, f64)>,
    },
}

impl Fragment {
    /// Draws the primitive.
    ///
    /// # Errors
    /// A drawing failure of the backend.
    pub fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        match &self.prim {
            Prim::Line {
                points,
                width,
                color,
            } => {
                let style =
                    ShapeStyle::from(&to_rgba(*color)).stroke_width(width.round().max(1.0) as u32);
                let pts: Vec<(i32, i32)> = points.iter().map(|p| px(*p)).collect();
                root.draw(&PathElement::new(pts, style)).map_err(draw_err)?;
            }
            Prim::Disc {
                center,
                radius,
                color,
                outline,
            } => {
                let c = px(*center);
                let r = radius.round().max(1.0) as i32;
                root.draw(&Circle::new(
                    c,
                    r,
                    ShapeStyle::from(&to_rgba(*color)).filled(),
                ))
                .map_err(draw_err)?;
                if *outline {
                    root.draw(&Circle::new(c, r, ShapeStyle::from(&INK).stroke_width(1)))
                        .map_err(draw_err)?;
                }
            }
            Prim::Square {
                center,
                half,
                color,
                outline,
            } => {
                let (x, y) = px(*center);
                let h = half.round().max(1.0) as i32;
                let corners = [(x - h, y - h), (x + h, y + h)];
                root.draw(&Rectangle::new(
                    corners,
                    ShapeStyle::from(&to_rgba(*color)).filled(),
                ))
                .map_err(draw_err)?;
                if *outline {
                    root.draw(&Rectangle::new(
                        corners,
                        ShapeStyle::from(&INK).stroke_width(1),
                    ))
                    .map_err(draw_err)?;
                }
            }
            Prim::Polygon {
                points,
                color,
                outline,
            } => {
                let poly: Vec<(i32, i32)> = points.iter().map(|p| px(*p)).collect();
                root.draw(&Polygon::new(
                    poly.clone(),
                    ShapeStyle::from(&to_rgba(*color)).filled(),
                ))
                .map_err(draw_err)?;
                if let Some((c, w)) = outline {
                    let mut closed = poly;
                    closed.push(closed[0]);
                    root.draw(&PathElement::new(
                        closed,
                        ShapeStyle::from(&to_rgba(*c)).stroke_width(w.round().max(1.0) as u32),
                    ))
                    .map_err(draw_err)?;
                }
            }
        }
        Ok(())
    }
}

/// Collects the fragments of one line piece by piece.
struct Sink<'a> {
    proj: &'a Projection,
    bias: f64,
    item: usize,
    out: &'a mut Vec<Fragment>,
}

impl Sink<'_> {
    fn push(&mut self, depth: f64, prim: Prim) {
        self.out.push(Fragment {
            depth: depth + self.bias,
            item: self.item,
            prim,
        });
    }

    fn at(&mut self, p: &Point3<f64>, prim: Prim) {
        let d = self.proj.depth(p);
        self.push(d, prim);
    }

    /// A line cut into pieces of bounded depth span.
    fn line(&mut self, a: &Point3<f64>, b: &Point3<f64>, width: f64, color: Color) {
        let (da, db) = (self.proj.depth(a), self.proj.depth(b));
        let span = (da - db).abs() * self.proj.scale / PIECE_DEPTH_PX;
        let n = if span.is_finite() {
            (span.ceil() as usize).clamp(1, MAX_PIECES)
        } else {
            1
        };
        let mut p0 = *a;
        for k in 1..=n {
            let p1 = if k == n {
                *b
            } else {
                a + (b - a) * (k as f64 / n as f64)
            };
            let d = 0.5 * (self.proj.depth(&p0) + self.proj.depth(&p1));
            let points = vec![self.proj.to_pixel_f(&p0), self.proj.to_pixel_f(&p1)];
            self.push(
                d,
                Prim::Line {
                    points,
                    width,
                    color,
                },
            );
            p0 = p1;
        }
    }

    /// An arrow with `heads` heads (1: a force, 2: a moment) of fixed pixel size.
    fn arrow(
        &mut self,
        from: &Point3<f64>,
        vector: &Vector3<f64>,
        width: f64,
        color: Color,
        heads: usize,
    ) {
        let to: Point3<f64> = from + vector;
        let (a, b) = (self.proj.to_pixel_f(from), self.proj.to_pixel_f(&to));
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1.0 {
            // Seen end-on (or zero): a dot, so the item stays visible.
            self.at(
                from,
                Prim::Disc {
                    center: a,
                    radius: width + 1.0,
                    color,
                    outline: false,
                },
            );
            return;
        }
        let head = (8.0 + 2.5 * width).min(0.9 * len / (heads as f64 + 1.0));
        let (ux, uy) = (dx / len, dy / len);
        let half = 0.45 * head;
        // Heads back from the tip: the k-th head's tip sits 0.75 head lengths
        // behind the previous one's.
        let mut tip_back = 0.0;
        for _ in 0..heads {
            let t = (tip_back, tip_back + head);
            let tip = (b.0 - ux * t.0, b.1 - uy * t.0);
            let base = (b.0 - ux * t.1, b.1 - uy * t.1);
            let at = from + vector * (1.0 - t.0 / len);
            self.at(
                &at,
                Prim::Polygon {
                    points: vec![
                        tip,
                        (base.0 - uy * half, base.1 + ux * half),
                        (base.0 + uy * half, base.1 - ux * half),
                    ],
                    color,
                    outline: None,
                },
            );
            tip_back += 0.75 * head;
        }
        let shaft_end = from + vector * (1.0 - (tip_back + 0.25 * head) / len);
        self.line(from, &shaft_end, width, color);
    }
}

/// Appends the fragments of scene item `index` in the view of `proj`.
fn item_fragments(proj: &Projection, item: &Item, index: usize, out: &mut Vec<Fragment>) {
    let color = item.color;
    let mut sink = Sink {
        proj,
        bias: item.layer.depth_bias_px() / proj.scale,
        item: index,
        out,
    };
    match &item.shape {
        Shape::Segment { a, b, width } => {
            sink.line(a, b, *width, color);
            // Round caps for thick links (the backends draw butt ends).
            if *width >= 4.0 {
                for p in [a, b] {
                    sink.at(
                        p,
                        Prim::Disc {
                            center: proj.to_pixel_f(p),
                            radius: width / 2.0,
                            color,
                            outline: false,
                        },
                    );
                }
            }
        }
        Shape::Polyline { points, width } => {
            for w in points.windows(2) {
                sink.line(&w[0], &w[1], *width, color);
            }
        }
        Shape::Dot { p, radius, outline } => sink.at(
            p,
            Prim::Disc {
                center: proj.to_pixel_f(p),
                radius: *radius,
                color,
                outline: *outline,
            },
        ),
        Shape::Square { p, half, outline } => sink.at(
            p,
            Prim::Square {
                center: proj.to_pixel_f(p),
                half: *half,
                color,
                outline: *outline,
            },
        ),
        Shape::Hull { points, edges } => {
            let pts: Vec<(f64, f64)> = points.iter().map(|p| proj.to_pixel_f(p)).collect();
            let hull = convex_hull_2d(&pts);
            let outline = color.darken();
            let depth =
                points.iter().map(|p| proj.depth(p)).sum::<f64>() / points.len().max(1) as f64;
            if hull.len() >= 3 {
                sink.push(
                    depth,
                    Prim::Polygon {
                        points: hull,
                        color,
                        outline: Some((outline, 1.0)),
                    },
                );
            } else if hull.len() == 2 {
                sink.push(
                    depth,
                    Prim::Line {
                        points: hull,
                        width: 2.0,
                        color: outline,
                    },
                );
            }
            for &(i, k) in edges {
                if let (Some(a), Some(b)) = (points.get(i), points.get(k)) {
                    sink.line(a, b, 1.0, outline);
                }
            }
        }
        Shape::Ellipsoid { center, axes } => {
            // Silhouette of {c + A x : |x| ≤ 1} under the orthographic map M:
            // the ellipse {M c + L y : |y| ≤ 1} with L Lᵀ = M A Aᵀ Mᵀ.
            let m = proj.screen_matrix();
            let ma = m * axes;
            let q: Matrix2<f64> = ma * ma.transpose();
            let eig = SymmetricEigen::new(q);
            let c = proj.to_pixel_f(center);
            let outline = color.darken();
            let poly: Vec<(f64, f64)> = (0..72)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / 72.0;
                    let mut d = Vector2::zeros();
                    for i in 0..2 {
                        let s = eig.eigenvalues[i].max(0.0).sqrt();
                        let coef = if i == 0 { t.cos() } else { t.sin() };
                        d += eig.eigenvectors.column(i) * (s * coef);
                    }
                    (c.0 + proj.scale * d.x, c.1 - proj.scale * d.y)
                })
                .collect();
            sink.at(
                center,
                Prim::Polygon {
                    points: poly,
                    color,
                    outline: Some((outline, 2.0)),
                },
            );
            for k in 0..3 {
                let a = axes.column(k).into_owned();
                if a.norm() > 0.0 {
                    sink.line(&(center - a), &(center + a), 1.0, outline);
                }
            }
        }
        Shape::Arrow {
            from,
            vector,
            width,
        } => sink.arrow(from, vector, *width, color, 1),
        Shape::MomentArrow {
            from,
            vector,
            width,
        } => sink.arrow(from, vector, *width, color, 2),
    }
}

/// An arrow in pixel space; a head of fixed size (shorter for short arrows).
fn draw_arrow_px<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    from: (f64, f64),
    to: (f64, f64),
    color: RGBAColor,
    width: f64,
) -> Result<(), PlotError> {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let len = (dx * dx + dy * dy).sqrt();
    let style = ShapeStyle::from(&color).stroke_width(width.round().max(1.0) as u32);
    if len < 1.0 {
        // Seen end-on (or zero): a dot, so the item stays visible.
        root.draw(&Circle::new(px(from), (width + 1.0) as i32, style.filled()))
            .map_err(draw_err)?;
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = (8.0 + 2.5 * width).min(0.45 * len);
    let base = (to.0 - ux * head, to.1 - uy * head);
    root.draw(&PathElement::new(vec![px(from), px(base)], style))
        .map_err(draw_err)?;
    let half = 0.45 * head;
    let tri = vec![
        px(to),
        px((base.0 - uy * half, base.1 + ux * half)),
        px((base.0 + uy * half, base.1 - ux * half)),
    ];
    root.draw(&Polygon::new(tri, ShapeStyle::from(&color).filled()))
        .map_err(draw_err)?;
    Ok(())
}

/// Convex hull of 2-D points (Andrew's monotone chain), counter-clockwise in a
/// y-up frame, without collinear points. Deterministic for equal inputs.
pub fn convex_hull_2d(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|q| q.0.is_finite() && q.1.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// A round tick step (1, 2 or 5 × 10ᵏ) giving at most `max_ticks` ticks over `extent`.
pub fn nice_step(extent: f64, max_ticks: f64) -> f64 {
    let raw = (extent / max_ticks.max(1.0)).abs().max(1e-12);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag)
}

fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn format_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.decimals$}");
    // No "-0".
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_square_with_inner_point() {
        let h = convex_hull_2d(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&(0.5, 0.5)));
    }

    #[test]
    fn steps_are_round() {
        assert_eq!(nice_step(100.0, 5.0), 20.0);
        assert_eq!(nice_step(7.0, 10.0), 1.0);
        assert_eq!(nice_step(0.3, 5.0), 0.1);
        assert_eq!(format_tick(-0.0, 10.0), "0");
        assert_eq!(format_tick(0.25, 0.05), "0.25");
    }

    #[test]
    fn wraps_long_labels() {
        let w = wrap("a quite long legend label that must wrap", 20);
        assert!(w.len() >= 2 && w.iter().all(|l| l.chars().count() <= 20));
    }
}
