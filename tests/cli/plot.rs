//! Figures of the built-in tripod scenario: every figure kind to SVG and PNG,
//! valid and non-trivial files, the projection math, determinism.

use crate::common;
use graspkit::analysis::{update, GraspWorkspace};
use graspkit::formats::scenario::Scenario;
use graspkit::plot::figure::{scenario_figure, FINGERTIP};
use graspkit::plot::scene::{Color, Layer, Scene, Shape};
use graspkit::plot::{
    parse_show, parse_views, Figure, PixelRect, PlotError, PlotOptions, Projection, Show, View,
};
use nalgebra::{Point3, Vector3};

fn fingertips(s: &Scenario) -> Vec<Point3<f64>> {
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    ws.grasp.kin.fingertips.clone()
}

struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn pixel(&self, x: i32, y: i32) -> [u8; 3] {
        assert!(x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height);
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    fn drawn_pixels(&self) -> usize {
        self.rgb.chunks(3).filter(|p| *p != [255, 255, 255]).count()
    }
}

fn decode_png(bytes: &[u8]) -> Image {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    Image {
        width: info.width,
        height: info.height,
        rgb: buf,
    }
}

fn check_svg(text: &str, size: (u32, u32)) -> usize {
    let doc = roxmltree::Document::parse(text).expect("SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("width"), Some(size.0.to_string().as_str()));
    assert_eq!(root.attribute("height"), Some(size.1.to_string().as_str()));
    root.descendants().filter(|n| n.is_element()).count()
}

fn options(show: Vec<Show>, views: Vec<View>) -> PlotOptions {
    PlotOptions {
        views,
        show,
        ..Default::default()
    }
}

/// Every figure kind, alone and with the hand, in every view: valid SVG and PNG,
/// and the PNG has ink where each fingertip projects.
#[test]
fn every_figure_kind_renders_to_svg_and_png() {
    let s = common::tripod();
    let tips = fingertips(&s);
    for item in Show::ALL {
        let show = if item == Show::Hand {
            vec![Show::Hand]
        } else {
            vec![Show::Hand, item]
        };
        let fig = scenario_figure(&s, &options(show.clone(), View::ALL.to_vec()))
            .unwrap_or_else(|e| panic!("{item:?}: {e}"));
        let svg = fig.to_svg().unwrap();
        let elements = check_svg(&svg, fig.size);
        assert!(elements > 100, "{item:?}: only {elements} SVG elements");
        assert!(
            svg.contains(&s.name),
            "{item:?}: title missing from the SVG"
        );
        let img = decode_png(&fig.to_png().unwrap());
        assert_eq!((img.width, img.height), fig.size);
        assert!(
            img.drawn_pixels() > 20_000,
            "{item:?}: {} drawn pixels",
            img.drawn_pixels()
        );
        for panel in fig.layout() {
            for (k, tip) in tips.iter().enumerate() {
                let (x, y) = panel.projection.to_pixel(tip);
                let p = img.pixel(x, y);
                assert_ne!(
                    p,
                    [255, 255, 255],
                    "{item:?}, {:?} view, fingertip {k} at ({x}, {y}) is blank",
                    panel.view
                );
            }
        }
    }
}

/// Distance from pixel `q` to the segment `a`–`b`.
fn dist_to_segment(q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((q.0 - a.0) * dx + (q.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((q.0 - a.0 - t * dx).powi(2) + (q.1 - a.1 - t * dy).powi(2)).sqrt()
}

/// With the hand alone, the pixel where a fingertip projects has the fingertip
/// marker's colour unless a primitive drawn later (nearer, by the depth order)
/// covers it: then it has not. Hidden or not is decided from the fragment list
/// geometrically, so this checks the drawing against the depth order on a real
/// hand.
#[test]
fn fingertip_markers_land_on_projected_fingertips() {
    use graspkit::plot::draw::Prim;
    let s = common::tripod();
    let tips = fingertips(&s);
    let fig = scenario_figure(&s, &options(vec![Show::Hand], View::ALL.to_vec())).unwrap();
    let img = decode_png(&fig.to_png().unwrap());
    let want = [FINGERTIP.r, FINGERTIP.g, FINGERTIP.b];
    let (mut visible, mut hidden) = (0, 0);
    for panel in fig.layout() {
        let proj = panel.projection;
        let frags = fig.fragments(&proj);
        for tip in &tips {
            let c = proj.to_pixel_f(tip);
            let (x, y) = proj.to_pixel(tip);
            let q = (x as f64, y as f64);
            let i = frags
                .iter()
                .position(|f| matches!(&f.prim, Prim::Disc { center, color, .. } if *center == c && *color == FINGERTIP))
                .expect("fingertip marker fragment");
            // Does a later fragment cover the pixel? `margin` > 0: surely covers;
            // < 0: maybe (the backends round coordinates).
            let covered = |margin: f64| {
                frags[i + 1..].iter().any(|f| match &f.prim {
                    Prim::Disc { center, radius, .. } => {
                        dist_to_segment(q, *center, *center) <= radius - margin
                    }
                    Prim::Line { points, width, .. } => points
                        .windows(2)
                        .any(|w| dist_to_segment(q, w[0], w[1]) <= width / 2.0 - margin),
                    // A translucent fill over the marker tints it: "maybe" only.
                    Prim::Polygon { points, .. } => {
                        margin < 0.0
                            && points.iter().any(|p| p.0 <= q.0)
                            && points.iter().any(|p| p.0 >= q.0)
                            && points.iter().any(|p| p.1 <= q.1)
                            && points.iter().any(|p| p.1 >= q.1)
                    }
                    Prim::Square { .. } => false,
                })
            };
            if !covered(-1.5) {
                assert_eq!(
                    img.pixel(x, y),
                    want,
                    "{:?}: visible fingertip at ({x}, {y})",
                    panel.view
                );
                visible += 1;
            } else if covered(1.5) {
                assert_ne!(
                    img.pixel(x, y),
                    want,
                    "{:?}: hidden fingertip at ({x}, {y})",
                    panel.view
                );
                hidden += 1;
            }
        }
    }
    assert!(
        visible >= 2 * tips.len(),
        "only {visible} fingertips visible ({hidden} hidden)"
    );
    // Far away from every fingertip, at the corner of the plot area, there is no marker colour.
    let panel = fig.layout()[0];
    let r = panel.projection.rect;
    assert_ne!(img.pixel(r.left as i32 + 3, r.top as i32 + 3), want);
}

#[test]
fn projection_maps_known_points_to_known_pixels() {
    let rect = PixelRect {
        left: 100.0,
        top: 50.0,
        width: 200.0,
        height: 200.0,
    };
    let pts = [Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 7.0, 10.0)];
    // Front view: x right, z up; extent 10 × 10 fills 200 px, so 20 px per unit.
    let p = Projection::fit(View::Front, pts.iter(), rect, 0.0);
    assert!((p.scale - 20.0).abs() < 1e-12);
    assert_eq!(p.to_pixel(&pts[0]), (100, 250));
    assert_eq!(p.to_pixel(&pts[1]), (300, 50));
    // y is the depth axis of the front view: it does not move the pixel.
    assert_eq!(p.to_pixel(&Point3::new(5.0, -40.0, 5.0)), (200, 150));
    // Top view: x right, y up; extent 10 × 7 → scale 20, centred vertically.
    let t = Projection::fit(View::Top, pts.iter(), rect, 0.0);
    assert_eq!(t.to_pixel(&Point3::new(0.0, 0.0, 3.0)), (100, 220));
    assert_eq!(t.to_pixel(&Point3::new(10.0, 7.0, -3.0)), (300, 80));
    // Side view: y right, z up; extent 7 × 10 → 20 px per unit.
    let sd = Projection::fit(View::Side, pts.iter(), rect, 0.0);
    assert_eq!(sd.to_pixel(&Point3::new(0.0, 0.0, 0.0)), (130, 250));
    // Iso view (MATLAB view(3), camera at −x, −y, +z): world z is screen up, the
    // x axis runs right and up, y left and up; a 10 % margin keeps both points
    // inside the rect.
    let iso = Projection::fit(View::Iso, pts.iter(), rect, 0.1);
    let o = iso.to_pixel_f(&Point3::origin());
    let z = iso.to_pixel_f(&Point3::new(0.0, 0.0, 1.0));
    let x = iso.to_pixel_f(&Point3::new(1.0, 0.0, 0.0));
    let y = iso.to_pixel_f(&Point3::new(0.0, 1.0, 0.0));
    assert!((z.0 - o.0).abs() < 1e-9 && z.1 < o.1);
    assert!(x.0 > o.0 && x.1 < o.1);
    assert!(y.0 < o.0 && y.1 < o.1);
    let az = (-37.5f64).to_radians();
    let el = 30f64.to_radians();
    assert!(((x.0 - o.0) / iso.scale - az.cos()).abs() < 1e-12);
    assert!(((x.1 - o.1) / iso.scale - az.sin() * el.sin()).abs() < 1e-12);
    for q in &pts {
        let (px, py) = iso.to_pixel_f(q);
        assert!(px >= rect.left && px <= rect.left + rect.width);
        assert!(py >= rect.top && py <= rect.top + rect.height);
    }
    // pixel_to_screen inverts the map in the screen plane.
    let (u, v) = p.pixel_to_screen(300.0, 50.0);
    assert!((u - 10.0).abs() < 1e-12 && (v - 10.0).abs() < 1e-12);
}

/// A figure with a single dot: the drawn pixel is where the projection says.
#[test]
fn a_dot_is_drawn_at_its_projected_pixel() {
    let mut scene = Scene::default();
    let red = Color::rgb(255, 0, 0);
    scene.push(
        Layer::Marker,
        red,
        Shape::Dot {
            p: Point3::new(3.0, 1.0, 2.0),
            radius: 3.0,
            outline: false,
        },
    );
    scene.extra_bounds = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 10.0, 10.0)];
    let fig = Figure {
        title: "dot".into(),
        subtitle: String::new(),
        unit: "mm".into(),
        scene,
        views: vec![View::Front],
        size: (600, 500),
    };
    let panel = fig.layout()[0];
    let proj = panel.projection;
    let (x, y) = proj.to_pixel(&Point3::new(3.0, 1.0, 2.0));
    // The same pixel by hand: front view u = x, v = z, centred on the box (5, 5).
    let (cx, cy) = proj.rect.center();
    assert_eq!(
        (x, y),
        (
            (cx + proj.scale * (3.0 - 5.0)).round() as i32,
            (cy - proj.scale * (2.0 - 5.0)).round() as i32
        )
    );
    let img = decode_png(&fig.to_png().unwrap());
    assert_eq!(img.pixel(x, y), [255, 0, 0]);
    assert_eq!(img.pixel(x + 6, y), [255, 255, 255]);
    let svg = fig.to_svg().unwrap();
    check_svg(&svg, fig.size);
    assert!(
        svg.contains(&format!("cx=\"{x}\" cy=\"{y}\"")),
        "SVG circle not at ({x}, {y})"
    );
}

#[test]
fn figures_are_deterministic() {
    let s = common::tripod();
    let opts = options(Show::ALL.to_vec(), View::ALL.to_vec());
    let a = scenario_figure(&s, &opts).unwrap();
    let b = scenario_figure(&s, &opts).unwrap();
    assert_eq!(a.to_svg().unwrap(), b.to_svg().unwrap());
    assert_eq!(a.to_png().unwrap(), b.to_png().unwrap());
}

#[test]
fn views_share_one_scale_and_fit_the_content() {
    let s = common::tripod();
    let fig = scenario_figure(&s, &options(Show::defaults(), View::ALL.to_vec())).unwrap();
    let panels = fig.layout();
    assert_eq!(panels.len(), 4);
    let scale = panels[0].projection.scale;
    for p in &panels {
        assert_eq!(p.projection.scale, scale);
        let r = p.projection.rect;
        for q in fig.scene.bounds_points() {
            let (x, y) = p.projection.to_pixel_f(&q);
            assert!(
                x >= r.left - 1e-9 && x <= r.left + r.width + 1e-9,
                "{:?}",
                p.view
            );
            assert!(
                y >= r.top - 1e-9 && y <= r.top + r.height + 1e-9,
                "{:?}",
                p.view
            );
        }
    }
}

#[test]
fn synergy_figure_moves_the_hand() {
    let s = common::tripod();
    let tips0 = fingertips(&s);
    let opts = PlotOptions {
        show: vec![Show::Synergy],
        views: vec![View::Front],
        synergy_z: Some(vec![1.5, 0.0, 0.0, 0.0]),
        ..Default::default()
    };
    let fig = scenario_figure(&s, &opts).unwrap();
    // Two hands: twice the fingertip markers, half of them at q0 (faded).
    let tip_dots: Vec<Point3<f64>> = fig
        .scene
        .items
        .iter()
        .filter_map(|it| match it.shape {
            Shape::Dot { p, radius: 4.5, .. } => Some(p),
            _ => None,
        })
        .collect();
    assert_eq!(tip_dots.len(), 2 * tips0.len());
    let moved = tip_dots[tips0.len()..]
        .iter()
        .zip(&tips0)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(
        moved > 1.0,
        "the synergy moved the fingertips by {moved} mm only"
    );
    let bad = PlotOptions {
        synergy_z: Some(vec![1.0]),
        ..opts
    };
    let e = scenario_figure(&s, &bad).unwrap_err().to_string();
    assert!(e.contains("--z") && e.contains("4 synergies"), "{e}");
}

#[test]
fn planner_object_shapes_are_drawn() {
    let s = common::tripod();
    for spec in ["box:40,30,20", "sphere:20", "cylinder:15,40"] {
        let kind = graspkit::model::object::GraspObject::parse(spec)
            .unwrap()
            .kind;
        let opts = PlotOptions {
            show: vec![Show::Object],
            views: vec![View::Iso],
            object: Some(kind),
            ..Default::default()
        };
        let fig = scenario_figure(&s, &opts).unwrap();
        assert!(
            fig.scene
                .legend
                .iter()
                .any(|e| e.label.starts_with("object: ")),
            "{spec}"
        );
        check_svg(&fig.to_svg().unwrap(), fig.size);
        let img = decode_png(&fig.to_png().unwrap());
        // The object's fill covers its centre.
        let (model, q) = s.build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        update(&model, &mut ws, q.as_slice()).unwrap();
        let c = ws.grasp.object_center + Vector3::new(0.0, 0.0, 0.0);
        let (x, y) = fig.layout()[0].projection.to_pixel(&c);
        assert_ne!(img.pixel(x + 8, y + 8), [255, 255, 255], "{spec}");
    }
}

#[test]
fn bad_names_are_errors_naming_them() {
    assert!(
        matches!(parse_views("iso,diagonal"), Err(PlotError::UnknownView(v)) if v == "diagonal")
    );
    assert_eq!(parse_views("all").unwrap(), View::ALL.to_vec());
    assert_eq!(
        parse_views("top,iso,top").unwrap(),
        vec![View::Top, View::Iso]
    );
    let e = parse_show("hand,hands").unwrap_err();
    assert!(e.to_string().contains("`hands`") && e.to_string().contains("manipulability"));
    assert_eq!(parse_show("all").unwrap(), Show::ALL.to_vec());
    assert!(graspkit::plot::ImageFormat::from_path("a.jpg".as_ref()).is_err());
    assert!(graspkit::plot::parse_size("100x100").is_err());
    assert_eq!(graspkit::plot::parse_size("800x600").unwrap(), (800, 600));
}

#[test]
fn analysis_items_need_their_inputs() {
    let mut s = common::tripod();
    s.delta_zr = None;
    let e = scenario_figure(&s, &options(vec![Show::Motion], vec![View::Iso]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("delta_zr:"), "{e}");
    s.force = None;
    let e = scenario_figure(&s, &options(vec![Show::Forces], vec![View::Iso]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("force:"), "{e}");
}

/// The drawn analysis results are the analysis's: the Δu arrow is parallel to
/// the quasi-static Δu, and the manipulability ellipsoid's axis to the
/// translation of the rigid-body motion reachable by the synergies.
#[test]
fn drawn_results_match_the_analysis() {
    use graspkit::analysis::manipulability::{homogeneous_solution, kinematic_manipulability};
    use graspkit::analysis::quasistatic::quasistatic_solution;
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let c = ws.grasp.object_center;
    let dz = nalgebra::DVector::from_vec(s.delta_zr.clone().unwrap());
    let du = quasistatic_solution(&model, &ws.qs, &dz).delta_u;
    let du_t = Vector3::new(du[0], du[1], du[2]);
    let fig = scenario_figure(
        &s,
        &options(vec![Show::Motion, Show::Manipulability], vec![View::Iso]),
    )
    .unwrap();
    let arrow = fig
        .scene
        .items
        .iter()
        .find_map(|it| match it.shape {
            Shape::Arrow {
                from,
                vector,
                width,
            } if from == c && width == 4.0 => Some(vector),
            _ => None,
        })
        .expect("Δu arrow at the object centre");
    assert!(arrow.normalize().dot(&du_t.normalize()) > 1.0 - 1e-12);
    let gamma = homogeneous_solution(&model, &ws.grasp, &ws.qs).unwrap();
    let km = kinematic_manipulability(&gamma, None, None).unwrap();
    assert_eq!(
        km.eigenvalues.len(),
        1,
        "the tripod has one rigid-body motion"
    );
    let u = km.output_directions.column(0);
    let ut = Vector3::new(u[0], u[1], u[2]);
    let axes = fig
        .scene
        .items
        .iter()
        .find_map(|it| match it.shape {
            Shape::Ellipsoid { center, axes } if center == c => Some(axes),
            _ => None,
        })
        .expect("ellipsoid at the object centre");
    let a0 = axes.column(0).into_owned();
    assert!(a0.normalize().dot(&ut.normalize()).abs() > 1.0 - 1e-9);
    // One motion: the other two axes are flat.
    assert!(axes.column(1).norm() < 1e-9 * a0.norm() && axes.column(2).norm() < 1e-9 * a0.norm());
    let label = &fig
        .scene
        .legend
        .iter()
        .find(|e| e.label.starts_with("kinematic"))
        .unwrap()
        .label;
    assert!(
        label.contains(&format!("[{:.2}]", ut.norm())),
        "{label} vs {}",
        ut.norm()
    );
}

/// The tripod with a soft-finger and a complete contact.
fn mixed_tripod() -> Scenario {
    let mut s = common::tripod();
    s.name = "mixed_tripod".into();
    s.contacts[1].kind = graspkit::model::contact::ContactType::SoftFinger;
    s.contacts[2].kind = graspkit::model::contact::ContactType::Complete;
    s
}

fn hex(c: Color) -> String {
    format!("#{:02X}{:02X}{:02X}", c.r, c.g, c.b)
}

/// SVG elements with tag `tag` whose `attr` is the colour `c` (any case).
fn svg_elements<'a>(
    doc: &'a roxmltree::Document<'a>,
    tag: &str,
    attr: &str,
    c: Color,
) -> Vec<roxmltree::Node<'a, 'a>> {
    let want = hex(c);
    doc.descendants()
        .filter(|n| n.tag_name().name() == tag)
        .filter(|n| {
            n.attribute(attr)
                .is_some_and(|v| v.eq_ignore_ascii_case(&want))
        })
        .collect()
}

fn attr_f(n: &roxmltree::Node, a: &str) -> f64 {
    n.attribute(a).unwrap().parse().unwrap()
}

/// Hard, soft and complete contacts have their own markers, at the projected
/// contact points, and the optimal soft-finger and complete-contact moments are
/// drawn as double-headed arrows equal (up to the drawing scale) to the optimiser's.
#[test]
fn contact_types_are_distinguished_and_moments_drawn() {
    use graspkit::forces::{ForceOptimizer, ForceSettings};
    use graspkit::plot::figure::{COMPLETE_CONTACT, CONTACT, MOMENT, SOFT_CONTACT};
    let s = mixed_tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let pts = ws.grasp.contact_points.clone();
    let fig = scenario_figure(
        &s,
        &options(vec![Show::Contacts, Show::Forces], vec![View::Front]),
    )
    .unwrap();
    let proj = fig.layout()[0].projection;
    let svg = fig.to_svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let near = |n: &roxmltree::Node, x: f64, y: f64| {
        let (px, py) = (attr_f(n, "cx"), attr_f(n, "cy"));
        (px - x).abs() <= 1.0 && (py - y).abs() <= 1.0
    };
    let (x0, y0) = proj.to_pixel_f(&pts[0]);
    assert!(svg_elements(&doc, "circle", "fill", CONTACT)
        .iter()
        .any(|n| near(n, x0, y0)));
    let (x1, y1) = proj.to_pixel_f(&pts[1]);
    assert!(svg_elements(&doc, "circle", "fill", SOFT_CONTACT)
        .iter()
        .any(|n| near(n, x1, y1)));
    // The soft contact's patch: a ring around the point.
    assert!(!svg_elements(&doc, "polyline", "stroke", SOFT_CONTACT).is_empty());
    let (x2, y2) = proj.to_pixel_f(&pts[2]);
    let squares = svg_elements(&doc, "rect", "fill", COMPLETE_CONTACT);
    assert!(
        squares.iter().any(|n| {
            let cx = attr_f(n, "x") + 0.5 * attr_f(n, "width");
            let cy = attr_f(n, "y") + 0.5 * attr_f(n, "height");
            (cx - x2).abs() <= 1.5 && (cy - y2).abs() <= 1.5
        }),
        "no square at the complete contact ({x2}, {y2})"
    );
    // No hard-contact marker at the soft or complete contact.
    assert!(!svg_elements(&doc, "circle", "fill", CONTACT)
        .iter()
        .any(|n| near(n, x2, y2) || near(n, x1, y1)));
    for label in [
        "hard-finger contacts",
        "soft-finger contacts",
        "complete (bonded) contacts",
    ] {
        assert!(
            fig.scene.legend.iter().any(|e| e.label.starts_with(label)),
            "legend lacks {label}"
        );
    }
    // Moments: the optimiser's, at the soft and the complete contact.
    let f = s.force.as_ref().unwrap();
    let settings = ForceSettings {
        mu: f.mu,
        fmin: f.fmin,
        fmax: f.fmax,
        ..ForceSettings::default()
    };
    let mut opt = ForceOptimizer::new(&model, settings).unwrap();
    let sol = opt.solve(&model, &ws, &[0.0; 6]).unwrap();
    assert!(sol.is_optimal());
    let moments: Vec<(Point3<f64>, Vector3<f64>)> = fig
        .scene
        .items
        .iter()
        .filter_map(|it| match it.shape {
            Shape::MomentArrow { from, vector, .. } if it.color == MOMENT => Some((from, vector)),
            _ => None,
        })
        .collect();
    assert_eq!(moments.len(), 2, "one moment per soft / complete contact");
    let k = moments[0].1.norm() / sol.contacts[1].moment.norm();
    for (i, (from, v)) in [1, 2].into_iter().zip(&moments) {
        assert_eq!(*from, pts[i]);
        let m = sol.contacts[i].moment;
        assert!(
            (v - m * k).norm() < 1e-9 * v.norm().max(1e-12),
            "contact {i}"
        );
    }
    // The soft finger's moment acts about its normal.
    let n1 = ws.grasp.contact_normals[1];
    assert!(moments[0].1.normalize().dot(&n1).abs() > 1.0 - 1e-9);
    // Double heads: the moment arrows' SVG polygons (two per arrow) are in MOMENT.
    assert!(svg_elements(&doc, "polygon", "fill", MOMENT).len() >= 4);
}

/// `objective` selects the optimiser's objective; the drawn forces are its optimum.
#[test]
fn objective_chooses_the_drawn_optimal_forces() {
    use graspkit::forces::{ForceObjective, ForceOptimizer, ForceSettings};
    use graspkit::plot::figure::FORCE;
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let f = s.force.as_ref().unwrap();
    let mut drawn_sets = Vec::new();
    for (objective, words) in [
        (ForceObjective::Margin, "max friction margin"),
        (ForceObjective::MinNormal, "min Σ normal forces"),
        (ForceObjective::MinTorque, "min joint torques"),
    ] {
        let opts = PlotOptions {
            objective,
            ..options(vec![Show::Forces], vec![View::Iso])
        };
        let fig = scenario_figure(&s, &opts).unwrap();
        assert!(
            fig.scene.legend.iter().any(|e| e.label.contains(words)),
            "{objective:?}"
        );
        let drawn: Vec<Vector3<f64>> = fig
            .scene
            .items
            .iter()
            .filter_map(|it| match it.shape {
                Shape::Arrow { vector, .. } if it.color == FORCE => Some(vector),
                _ => None,
            })
            .collect();
        assert_eq!(drawn.len(), 3);
        let settings = ForceSettings {
            objective,
            mu: f.mu,
            fmin: f.fmin,
            fmax: f.fmax,
            ..ForceSettings::default()
        };
        let mut opt = ForceOptimizer::new(&model, settings).unwrap();
        let sol = opt.solve(&model, &ws, &[0.0; 6]).unwrap();
        let lam: Vec<Vector3<f64>> = (0..3)
            .map(|i| {
                Vector3::new(
                    sol.lambda[3 * i],
                    sol.lambda[3 * i + 1],
                    sol.lambda[3 * i + 2],
                )
            })
            .collect();
        assert_eq!(drawn.len(), lam.len(), "one force arrow per contact");
        let k = drawn[0].norm() / lam[0].norm();
        for (d, l) in drawn.iter().zip(&lam) {
            assert!((d - l * k).norm() < 1e-9 * d.norm(), "{objective:?}");
        }
        drawn_sets.push(lam);
    }
    let diff = (drawn_sets[0][0] - drawn_sets[1][0]).norm();
    assert!(diff > 1e-3, "margin and min_normal forces coincide");
}

/// The scenario's given contact forces `force.lambda` are drawn at the contacts,
/// on the same scale as the optimal forces; without them the item is an error.
#[test]
fn given_forces_are_drawn() {
    use graspkit::plot::figure::{FORCE, GIVEN_FORCE};
    let mut s = common::tripod();
    let tips = fingertips(&s);
    let lambda = s.force.as_ref().unwrap().lambda.clone().unwrap();
    let fig = scenario_figure(
        &s,
        &options(vec![Show::GivenForces, Show::Forces], vec![View::Front]),
    )
    .unwrap();
    let arrows = |color: Color| -> Vec<(Point3<f64>, Vector3<f64>)> {
        fig.scene
            .items
            .iter()
            .filter_map(|it| match it.shape {
                Shape::Arrow { from, vector, .. } if it.color == color => Some((from, vector)),
                _ => None,
            })
            .collect()
    };
    let given = arrows(GIVEN_FORCE);
    assert_eq!(given.len(), 3);
    let k = given[0].1.norm() / Vector3::new(lambda[0], lambda[1], lambda[2]).norm();
    for (i, (from, v)) in given.iter().enumerate() {
        // Contacts at alpha = 1 on the last links: the fingertips.
        assert!((from - tips[i]).norm() < 1e-9);
        let l = Vector3::new(lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]);
        assert!((v - l * k).norm() < 1e-9 * v.norm());
    }
    // One scale for both sets: the longest arrow of either is the target length.
    let longest = given
        .iter()
        .chain(arrows(FORCE).iter())
        .map(|(_, v)| v.norm())
        .fold(0.0, f64::max);
    let size = graspkit::plot::figure::hand_size(&{
        let (model, q) = s.build().unwrap();
        let mut ws = GraspWorkspace::new(&model);
        update(&model, &mut ws, q.as_slice()).unwrap();
        ws.grasp.kin
    });
    assert!((longest - 0.3 * size).abs() < 1e-9 * size);
    // Ink of the given-force colour along the first arrow's shaft.
    let img = decode_png(&fig.to_png().unwrap());
    let proj = fig.layout()[0].projection;
    let mid = given[0].0 + given[0].1 * 0.4;
    let (x, y) = proj.to_pixel(&mid);
    let want = [GIVEN_FORCE.r, GIVEN_FORCE.g, GIVEN_FORCE.b];
    let found = (-1..=1).any(|dx| (-1..=1).any(|dy| img.pixel(x + dx, y + dy) == want));
    assert!(found, "no given-force ink at ({x}, {y})");
    s.force.as_mut().unwrap().lambda = None;
    let e = scenario_figure(&s, &options(vec![Show::GivenForces], vec![View::Iso]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("force.lambda:"), "{e}");
}

/// SGkinManipulability's two ellipsoids: translation and rotation, in distinct
/// colours, each along the rigid-body motion's own part.
#[test]
fn rotational_manipulability_ellipsoid_is_drawn_distinctly() {
    use graspkit::analysis::manipulability::{homogeneous_solution, kinematic_manipulability};
    use graspkit::plot::figure::{ELLIPSOID, ROT_ELLIPSOID};
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let gamma = homogeneous_solution(&model, &ws.grasp, &ws.qs).unwrap();
    let km = kinematic_manipulability(&gamma, None, None).unwrap();
    let u = km.output_directions.column(0);
    let ur = Vector3::new(u[3], u[4], u[5]);
    let fig = scenario_figure(&s, &options(vec![Show::Manipulability], vec![View::Iso])).unwrap();
    let find = |color: Color| {
        fig.scene.items.iter().find_map(|it| match it.shape {
            Shape::Ellipsoid { center, axes } if it.color.r == color.r && it.color.g == color.g => {
                Some((center, axes))
            }
            _ => None,
        })
    };
    let (ct, _) = find(ELLIPSOID).expect("translational ellipsoid");
    let (cr, axes) = find(ROT_ELLIPSOID).expect("rotational ellipsoid");
    assert_eq!(ct, ws.grasp.object_center);
    assert_eq!(cr, ws.grasp.object_center);
    assert!(axes.column(0).normalize().dot(&ur.normalize()).abs() > 1.0 - 1e-9);
    let label = &fig
        .scene
        .legend
        .iter()
        .find(|e| e.label.contains("(rotation)"))
        .expect("rotation legend")
        .label;
    let semi = graspkit::plot::figure::fmt(ur.norm());
    assert!(
        label.contains(&format!("semi-axes [{semi}] rad")),
        "{label}"
    );
    assert!(label.contains("rad per unit z_r"), "{label}");
    // Drawn: the rotational ellipsoid's outline colour is in the SVG.
    let svg = fig.to_svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(!svg_elements(&doc, "polyline", "stroke", ROT_ELLIPSOID.darken()).is_empty());
    assert!(!svg_elements(&doc, "polyline", "stroke", ELLIPSOID.darken()).is_empty());
}

fn front_figure(scene: Scene) -> Figure {
    Figure {
        title: "depth".into(),
        subtitle: String::new(),
        unit: "mm".into(),
        scene,
        views: vec![View::Front],
        size: (600, 500),
    }
}

/// Depth order is per piece of a line, not per item: a red segment that runs
/// from the front (y = −10) to the back (y = +10) crosses two blue verticals at
/// depth 0; it is in front of the first and behind the second, in either scene
/// order. A dot behind a link is hidden by it; one in front is not.
#[test]
fn occlusion_follows_depth_per_piece() {
    let red = Color::rgb(255, 0, 0);
    let blue = Color::rgb(0, 0, 255);
    let green = Color::rgb(0, 200, 0);
    let slanted = (
        red,
        Shape::Segment {
            a: Point3::new(0.0, -10.0, 5.0),
            b: Point3::new(10.0, 10.0, 5.0),
            width: 7.0,
        },
    );
    let vertical = |x: f64| {
        (
            blue,
            Shape::Segment {
                a: Point3::new(x, 0.0, 0.0),
                b: Point3::new(x, 0.0, 10.0),
                width: 7.0,
            },
        )
    };
    let dot = |y: f64, z: f64| {
        (
            green,
            Shape::Dot {
                p: Point3::new(5.0, y, z),
                radius: 3.0,
                outline: false,
            },
        )
    };
    // A horizontal blue link at z = 8, y = 0, and green dots under it: one at y = 3
    // (behind, front view looks along +y), one at y = −3 (in front).
    let bar = (
        blue,
        Shape::Segment {
            a: Point3::new(3.0, 0.0, 8.0),
            b: Point3::new(7.0, 0.0, 8.0),
            width: 9.0,
        },
    );
    let items = vec![
        slanted,
        vertical(2.5),
        vertical(7.5),
        bar,
        dot(3.0, 8.0),
        dot(-3.0, 2.0),
    ];
    let dot_front_bar = (
        blue,
        Shape::Segment {
            a: Point3::new(3.0, 0.0, 2.0),
            b: Point3::new(7.0, 0.0, 2.0),
            width: 9.0,
        },
    );
    for reversed in [false, true] {
        let mut list = items.clone();
        list.push(dot_front_bar.clone());
        if reversed {
            list.reverse();
        }
        let mut scene = Scene::default();
        for (c, shape) in list {
            scene.push(Layer::Hand, c, shape);
        }
        scene.extra_bounds = vec![Point3::new(-1.0, 0.0, -1.0), Point3::new(11.0, 0.0, 11.0)];
        let fig = front_figure(scene);
        let proj = fig.layout()[0].projection;
        let img = decode_png(&fig.to_png().unwrap());
        let at = |x: f64, z: f64| {
            let (px, py) = proj.to_pixel(&Point3::new(x, 0.0, z));
            img.pixel(px, py)
        };
        // Red crosses x = 2.5 at depth +5 (in front), x = 7.5 at depth −5 (behind).
        assert_eq!(at(2.5, 5.0), [255, 0, 0], "reversed = {reversed}");
        assert_eq!(at(7.5, 5.0), [0, 0, 255], "reversed = {reversed}");
        // The dot at y = 3 is behind the bar at z = 8; the one at y = −3 in front of
        // the bar at z = 2.
        assert_eq!(at(5.0, 8.0), [0, 0, 255], "reversed = {reversed}");
        assert_eq!(at(5.0, 2.0), [0, 200, 0], "reversed = {reversed}");
        // The SVG draws the same order: the last element covering the crossing
        // points is the front one.
        let frags = fig.fragments(&proj);
        assert!(frags.windows(2).all(|w| w[0].depth <= w[1].depth));
    }
}

/// The object item draws the object frame: segments along the world axes from the
/// object centre (the frame of G's wrench); the planner figure draws an object's pose.
#[test]
fn object_frame_is_drawn_at_the_centre() {
    use graspkit::plot::draw::{AXIS_X, AXIS_Z};
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let c = ws.grasp.object_center;
    let fig = scenario_figure(&s, &options(vec![Show::Object], vec![View::Front])).unwrap();
    let frame: Vec<(Color, Vector3<f64>)> = fig
        .scene
        .items
        .iter()
        .filter_map(|it| match it.shape {
            Shape::Segment { a, b, width } if a == c && width == 3.0 => Some((it.color, b - a)),
            _ => None,
        })
        .collect();
    assert_eq!(frame.len(), 3);
    for (k, (_, v)) in frame.iter().enumerate() {
        assert!(v.normalize().dot(&Vector3::ith(k, 1.0)) > 1.0 - 1e-12);
    }
    let img = decode_png(&fig.to_png().unwrap());
    let proj = fig.layout()[0].projection;
    // Front view: x runs right, z up; y is seen end-on.
    let (x, y) = proj.to_pixel(&(c + frame[0].1 * 0.4));
    assert_eq!(img.pixel(x, y), [AXIS_X.r, AXIS_X.g, AXIS_X.b]);
    let (x, y) = proj.to_pixel(&(c + frame[2].1 * 0.4));
    assert_eq!(img.pixel(x, y), [AXIS_Z.r, AXIS_Z.g, AXIS_Z.b]);
    assert!(fig
        .scene
        .legend
        .iter()
        .any(|e| e.label.starts_with("object frame")));
}

/// SGhandFrames: one frame per joint plus the wrist, z along the joint axis.
#[test]
fn frames_item_draws_every_joint_frame() {
    use graspkit::plot::draw::{AXIS_X, AXIS_Y, AXIS_Z};
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let fig = scenario_figure(&s, &options(vec![Show::Frames], vec![View::Iso])).unwrap();
    let z_axes: Vec<(Point3<f64>, Vector3<f64>)> = fig
        .scene
        .items
        .iter()
        .filter_map(|it| match it.shape {
            Shape::Segment { a, b, .. } if it.color == AXIS_Z => Some((a, b - a)),
            _ => None,
        })
        .collect();
    assert_eq!(z_axes.len(), model.nq() + 1);
    for (j, (o, z)) in z_axes[1..].iter().enumerate() {
        assert!(
            (o - ws.grasp.kin.origin_world[j]).norm() < 1e-9,
            "joint {j}"
        );
        let axis = ws.grasp.kin.axis_world[j];
        assert!(z.normalize().dot(&axis).abs() > 1.0 - 1e-9, "joint {j}");
    }
    let svg = fig.to_svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    for c in [AXIS_X, AXIS_Y, AXIS_Z] {
        assert!(svg_elements(&doc, "polyline", "stroke", c).len() > model.nq());
    }
}

/// Title, view names, axes in the model's unit and the legend are in the figure.
#[test]
fn figure_has_title_views_units_and_legend() {
    let s = mixed_tripod();
    let fig = scenario_figure(
        &s,
        &options(
            vec![Show::Hand, Show::Contacts, Show::Object],
            View::ALL.to_vec(),
        ),
    )
    .unwrap();
    let svg = fig.to_svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    for want in [
        "mixed_tripod",
        "iso view",
        "front view",
        "top view",
        "side view",
        "x [mm]",
        "z [mm]",
        "y [mm]",
        "complete (bonded) contacts",
        "object centre",
    ] {
        assert!(
            texts.iter().any(|t| t == want),
            "no text `{want}` in {texts:?}"
        );
    }
    // The iso view has a scale bar in mm.
    assert!(texts
        .iter()
        .any(|t| t.ends_with(" mm") && t.chars().next().unwrap().is_ascii_digit()));
}

/// An object given with its pose (the GUI's export) is drawn rotated, and a mesh
/// object is drawn (the hull of its vertices), not only named.
#[test]
fn posed_objects_keep_their_rotation_and_meshes() {
    use graspkit::model::object::GraspObject;
    use nalgebra::{Isometry3, UnitQuaternion};
    let s = common::tripod();
    let (model, q) = s.build().unwrap();
    let mut ws = GraspWorkspace::new(&model);
    update(&model, &mut ws, q.as_slice()).unwrap();
    let c = ws.grasp.object_center;
    let rotation = UnitQuaternion::from_euler_angles(0.3, -0.5, 0.9);
    let pose = Isometry3::from_parts(c.coords.into(), rotation);
    let hulls = |object: GraspObject| {
        let opts = PlotOptions {
            show: vec![Show::Object],
            views: vec![View::Iso],
            posed_object: Some(object),
            ..Default::default()
        };
        let fig = scenario_figure(&s, &opts).unwrap();
        check_svg(&fig.to_svg().unwrap(), fig.size);
        let labels: Vec<String> = fig.scene.legend.iter().map(|e| e.label.clone()).collect();
        let points: Vec<Vec<Point3<f64>>> = fig
            .scene
            .items
            .iter()
            .filter_map(|i| match &i.shape {
                Shape::Hull { points, .. } => Some(points.clone()),
                _ => None,
            })
            .collect();
        (labels, points)
    };
    let boxed = GraspObject::new(
        graspkit::model::object::ObjectKind::Box {
            size: [40.0, 30.0, 20.0],
        },
        pose,
    )
    .unwrap();
    let (labels, hulls_drawn) = hulls(boxed);
    assert!(
        labels.iter().any(|l| l.starts_with("object: box")),
        "{labels:?}"
    );
    assert_eq!(hulls_drawn.len(), 1);
    // The corner (+x, +y, +z) of the box, rotated: drawn where the pose puts it,
    // not where a world-aligned box would have it.
    let corner = pose * Point3::new(20.0, 15.0, 10.0);
    let aligned = c + Vector3::new(20.0, 15.0, 10.0);
    assert!(hulls_drawn[0].iter().any(|p| (p - corner).norm() < 1e-9));
    assert!(hulls_drawn[0].iter().all(|p| (p - aligned).norm() > 1.0));
    // A tetrahedron as an ASCII STL, posed the same way.
    let stl = "solid t\n\
        facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 10 0\nvertex 10 0 0\nendloop\nendfacet\n\
        facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 0 10\nendloop\nendfacet\n\
        facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 10\nvertex 0 10 0\nendloop\nendfacet\n\
        facet normal 1 1 1\nouter loop\nvertex 10 0 0\nvertex 0 10 0\nvertex 0 0 10\nendloop\nendfacet\n\
        endsolid t\n";
    let mesh =
        GraspObject::mesh_from_bytes(stl.as_bytes(), "stl", 1.0, false, "t.stl", pose).unwrap();
    let apex = mesh.shape_pose() * Point3::new(10.0, 0.0, 0.0);
    let (labels, hulls_drawn) = hulls(mesh);
    assert!(
        labels.iter().any(|l| l.starts_with("object: mesh t.stl")),
        "{labels:?}"
    );
    assert_eq!(hulls_drawn.len(), 1);
    assert!(hulls_drawn[0].iter().any(|p| (p - apex).norm() < 1e-9));
}
