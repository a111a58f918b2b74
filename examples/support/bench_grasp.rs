//! The replay benchmark's grasp (bags/bench_paradigmatic_5contacts.yaml:
//! paradigmatic hand, full actuation, 5 fingertip hard contacts) along its
//! trajectory, Santello synergy 1 from open to closed. Shared by
//! `examples/force_tuning.rs` and `tests/core/optimize_refinement.rs` (included with
//! `#[path]`, as `support/mod.rs` is), and by the ε bench and test; each uses a
//! part of it.
#![allow(dead_code)]

use graspkit::analysis::{update, GraspWorkspace};
use graspkit::forces::{ForceSettings, ForceSolution};
use graspkit::formats::builtin;
use graspkit::model::grasp::GraspModel;
use graspkit::ros::config::NodeConfig;
use std::path::Path;

/// The benchmark's grasp model and a workspace for it.
pub struct Trajectory {
    model: GraspModel,
    ws: GraspWorkspace,
    q0: Vec<f64>,
    s1: Vec<f64>,
}

impl Trajectory {
    /// The model as the replay's pipeline builds it from the config.
    pub fn new() -> Self {
        let cfg = NodeConfig::from_path(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/bench_paradigmatic_5contacts.yaml"),
        )
        .unwrap();
        let pipeline = cfg.build_pipeline().unwrap();
        let model = pipeline.grasp().expect("the config's contacts").0.clone();
        let syn = builtin::synergies("santello").unwrap();
        Trajectory {
            ws: GraspWorkspace::new(&model),
            model,
            q0: syn.q0.clone(),
            s1: syn.s.iter().map(|r| r[0]).collect(),
        }
    }

    /// Configuration `i` of `n`: make_recording's closure over half a cycle (1 s
    /// at a 2 s cycle), open to closed, both ends included; the full analysis
    /// (subspace bases included, as a force solve needs them).
    pub fn set(&mut self, i: usize, n: usize) -> (&GraspModel, &GraspWorkspace) {
        let t = i as f64 / (n - 1) as f64;
        let open = 1.5 * (0.5 + 0.5 * (std::f64::consts::PI * t).cos());
        let q: Vec<f64> = self
            .q0
            .iter()
            .zip(&self.s1)
            .map(|(q, s)| q - open * s)
            .collect();
        update(&self.model, &mut self.ws, &q).expect("the benchmark grasp");
        (&self.model, &self.ws)
    }
}

/// The force settings the pipeline's force stage builds from the benchmark config
/// (margin objective, default refinement).
pub fn force_settings() -> ForceSettings {
    ForceSettings {
        mu: 0.5,
        contact_mu: Some(vec![0.5; 5]),
        fmin: 1.0,
        fmax: 30.0,
        torsional_coefficient: 0.002,
        ..ForceSettings::default()
    }
}

/// ‖Gλ + w‖∞ (N and N·m).
pub fn equilibrium(ws: &GraspWorkspace, sol: &ForceSolution, w: &[f64]) -> f64 {
    let r = &ws.grasp.g * &sol.lambda;
    (0..6).map(|k| (r[k] + w[k]).abs()).fold(0.0, f64::max)
}

/// Largest violation of the margin SOCP's own constraints at (λ, s), N: the
/// margin cones ‖λₜ‖ ≤ μλₙ − s, λₙ ≥ fmin, ‖f‖ ≤ fmax, s ≥ 0.
pub fn violation(sol: &ForceSolution, s: &ForceSettings) -> f64 {
    let t = sol.objective_value;
    let mut v = (-t).max(0.0);
    for c in &sol.contacts {
        v = v.max(t - c.margin.unwrap());
        v = v.max(s.fmin - c.normal_force);
        v = v.max((c.normal_force.powi(2) + c.tangential_force.norm_squared()).sqrt() - s.fmax);
    }
    v
}
