//! Random grasps of the six built-in hands for the ε census
//! (`examples/epsilon_census.rs`) and its bounded test (`tests/epsilon.rs`,
//! included with `#[path]`): a random configuration within the joint limits, 3–5
//! contacts at distinct points (each a fingertip or a random point of a random
//! link), hard or soft, the object centre at their centroid with inward normals
//! towards it (SynGrasp's `SGmakeObject`) tilted by up to 45° in a random
//! direction, μ in [0.2, 1], 4–12 cone edges and a
//! torsional coefficient of 0.5–5 mm. Deterministic for a seed. [`check`] compares
//! `wrench_space::epsilon` of a wrench set with the exact search.
#![allow(dead_code)]

use graspkit::formats::builtin;
use graspkit::model::contact::ContactType;
use graspkit::model::hand::HandModel;
use graspkit::model::kinematics::{forward_kinematics, HandData};
use graspkit::quality::epsilon::{
    epsilon_with_path, primitive_wrenches, EpsilonPath, EpsilonSettings,
};
use graspkit::quality::hull_distance::HullDistance;
use nalgebra::{DMatrix, Point3, Vector3};

/// splitmix64: a seeded, dependency-free generator.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// An integer in `lo..=hi`.
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }
}

/// One random grasp's wrench set.
pub struct RandomGrasp {
    pub hand: &'static str,
    pub contacts: usize,
    pub soft: usize,
    pub settings: EpsilonSettings,
    /// The primitive wrenches (6 × m).
    pub wrenches: DMatrix<f64>,
}

/// A stream of random grasps, the hands in turn.
pub struct Grasps {
    hands: Vec<(&'static str, HandModel, HandData)>,
    rng: Rng,
    count: usize,
}

impl Grasps {
    pub fn new(seed: u64) -> Self {
        let hands = builtin::HANDS
            .iter()
            .map(|(name, _)| {
                let hand = builtin::hand(name).unwrap();
                let data = HandData::new(&hand);
                (*name, hand, data)
            })
            .collect();
        Grasps {
            hands,
            rng: Rng(seed),
            count: 0,
        }
    }

    /// The names of the hands, in the order they take turns.
    pub fn hand_names(&self) -> Vec<&'static str> {
        self.hands.iter().map(|h| h.0).collect()
    }

    /// The next grasp (hand `count % 6`).
    pub fn next_grasp(&mut self) -> RandomGrasp {
        let k = self.count % self.hands.len();
        self.count += 1;
        let rng = &mut self.rng;
        let (name, hand, data) = &mut self.hands[k];
        let q: Vec<f64> = hand
            .joint_limits()
            .iter()
            .map(|&(lo, hi)| rng.uniform(lo, hi))
            .collect();
        forward_kinematics(hand, data, &q).unwrap();
        let size = data
            .link_segments
            .iter()
            .map(|(a, b)| (b - a).norm())
            .fold(0.0, f64::max);
        loop {
            let nc = rng.int(3, 5);
            let mut points: Vec<Point3<f64>> = Vec::new();
            let mut attempts = 0;
            while points.len() < nc && attempts < 100 {
                attempts += 1;
                let f = rng.int(0, hand.fingers.len() - 1);
                let links = hand.fingers[f].joints.len();
                let p = if rng.uniform(0.0, 1.0) < 0.5 {
                    data.fingertips[f]
                } else {
                    let link = rng.int(0, links - 1);
                    let alpha = rng.uniform(0.0, 1.0);
                    data.link_point(hand, f, link, alpha)
                };
                if points.iter().all(|o| (o - p).norm() > 1e-6 * size) {
                    points.push(p);
                }
            }
            if points.len() < nc {
                continue;
            }
            let centre =
                Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / nc as f64);
            if points.iter().any(|p| (centre - p).norm() <= 1e-6 * size) {
                continue;
            }
            // Towards the centre, tilted by up to 45° about a random axis: an
            // object surface that does not face its centroid, so that some grasps
            // lack force closure and some have the origin near a facet.
            let normals: Vec<_> = points
                .iter()
                .map(|p| {
                    let n = (centre - p).normalize();
                    let u = Vector3::new(
                        rng.uniform(-1.0, 1.0),
                        rng.uniform(-1.0, 1.0),
                        rng.uniform(-1.0, 1.0),
                    );
                    let t = u - n * n.dot(&u);
                    let tilt = rng.uniform(0.0, std::f64::consts::FRAC_PI_4);
                    if t.norm() > 1e-3 {
                        tilt.cos() * n + tilt.sin() * t.normalize()
                    } else {
                        n
                    }
                })
                .collect();
            let kinds: Vec<ContactType> = (0..nc)
                .map(|_| {
                    if rng.uniform(0.0, 1.0) < 0.5 {
                        ContactType::HardFinger
                    } else {
                        ContactType::SoftFinger
                    }
                })
                .collect();
            let settings = EpsilonSettings {
                mu: rng.uniform(0.2, 1.0),
                edges: rng.int(4, 12),
                torsional: rng.uniform(0.5, 5.0),
                ..EpsilonSettings::default()
            };
            let (wrenches, _) =
                primitive_wrenches(&points, &normals, &kinds, &centre, &settings).unwrap();
            return RandomGrasp {
                hand: name,
                contacts: nc,
                soft: kinds
                    .iter()
                    .filter(|&&k| k == ContactType::SoftFinger)
                    .count(),
                settings,
                wrenches,
            };
        }
    }
}

/// What [`check`] found for one wrench set.
pub struct Checked {
    /// The computation that decided ε, or the error when none did.
    pub path: Result<EpsilonPath, String>,
    /// ε from `wrench_space::epsilon`.
    pub epsilon: f64,
    /// The exact search's ε (zero without force closure).
    pub reference: f64,
    /// `|ε − reference|` over the largest coordinate.
    pub deviation: f64,
    /// Why the answer is wrong, if it is.
    pub wrong: Option<String>,
    /// Seconds in `wrench_space::epsilon`.
    pub seconds: f64,
}

/// `wrench_space::epsilon` of `w` against the exact search (`HullDistance::exact`,
/// run on its own): the same force closure and ε to within 1e-9 of the largest
/// coordinate, finite, and with force closure a unit weakest direction along
/// which the support of the set is ε (the facet supports the set).
pub fn check(w: &DMatrix<f64>) -> Checked {
    let scale = w.amax();
    let t = std::time::Instant::now();
    let result = epsilon_with_path(w);
    let seconds = t.elapsed().as_secs_f64();
    let reference = match HullDistance::exact(w) {
        HullDistance::Inside { distance, .. } if distance > 1e-12 * scale => distance,
        HullDistance::Inside { .. } | HullDistance::NotInside => 0.0,
        HullDistance::Undecided => f64::NAN,
    };
    let ((epsilon, closure, normal, _), path) = match result {
        Ok(r) => r,
        Err(e) => {
            return Checked {
                path: Err(e.to_string()),
                epsilon: f64::NAN,
                reference,
                deviation: 0.0,
                wrong: None,
                seconds,
            }
        }
    };
    let deviation = (epsilon - reference).abs() / scale;
    let support = w
        .column_iter()
        .map(|c| normal.dot(&c))
        .fold(f64::NEG_INFINITY, f64::max);
    let wrong = if !reference.is_finite() {
        Some("the exact search is undecided".to_string())
    } else if !epsilon.is_finite() {
        Some(format!("ε = {epsilon}"))
    } else if deviation > 1e-9 {
        Some(format!("ε {epsilon:e}, exact {reference:e} ({path:?})"))
    } else if closure != (epsilon > 0.0) {
        Some(format!("force closure {closure} with ε {epsilon:e}"))
    } else if closure && ((normal.norm() - 1.0).abs() > 1e-12 || support - epsilon > 1e-10 * scale)
    {
        Some(format!(
            "support {support:e} along the normal, ε {epsilon:e}"
        ))
    } else {
        None
    };
    Checked {
        path: Ok(path),
        epsilon,
        reference,
        deviation,
        wrong,
        seconds,
    }
}
