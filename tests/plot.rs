//! Figures of the built-in tripod scenario: every figure kind to SVG and PNG,
//! valid and non-trivial files, the projection math, determinism.

use graspkit::analysis::{update, GraspWorkspace};
use graspkit::io::scenario::Scenario;
use graspkit::plot::figure::{scenario_figure, FINGERTIP};
use graspkit::plot::scene::{Color, Layer, Scene, Shape};
use graspkit::plot::{
    parse_show, parse_views, Figure, PixelRect, PlotError, PlotOptions, Projection, Show, View,
};
use nalgebra::{Point3, Vector3};

fn tripod() -> Scenario {
    Scenario::from_path(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config/scenarios/tripod.json")
            .as_path(),
    )
    .unwrap()
}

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
    let s = tripod();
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

/// With the hand alone, the pixel where a fingertip projects has the
/// fingertip marker's colour (the marker is drawn there, not just anything).
#[test]
fn fingertip_markers_land_on_projected_fingertips() {
    let s = tripod();
    let tips = fingertips(&s);
    let fig = scenario_figure(&s, &options(vec![Show::Hand], View::ALL.to_vec())).unwrap();
    let img = decode_png(&fig.to_png().unwrap());
    let want = [FINGERTIP.r, FINGERTIP.g, FINGERTIP.b];
    let mut exact = 0;
    for panel in fig.layout() {
        for tip in &tips {
            let (x, y) = panel.projection.to_pixel(tip);
            let p = img.pixel(x, y);
            // A fingertip may sit behind another finger's marker in some view; the
            // rest must show the marker itself.
            if p == want {
                exact += 1;
            }
        }
    }
    assert!(
        exact >= 4 * tips.len() - 3,
        "only {exact} of {} fingertip pixels have the marker colour",
        4 * tips.len()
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
    let s = tripod();
    let opts = options(Show::ALL.to_vec(), View::ALL.to_vec());
    let a = scenario_figure(&s, &opts).unwrap();
    let b = scenario_figure(&s, &opts).unwrap();
    assert_eq!(a.to_svg().unwrap(), b.to_svg().unwrap());
    assert_eq!(a.to_png().unwrap(), b.to_png().unwrap());
}

#[test]
fn views_share_one_scale_and_fit_the_content() {
    let s = tripod();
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
    let s = tripod();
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
    let s = tripod();
    for spec in ["box:40,30,20", "sphere:20", "cylinder:15,40"] {
        let kind = graspkit::object::GraspObject::parse(spec).unwrap().kind;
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
    let mut s = tripod();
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
    use graspkit::manipulability::{homogeneous_solution, kinematic_manipulability};
    use graspkit::quasistatic::quasistatic_solution;
    let s = tripod();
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
