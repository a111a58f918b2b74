//! The replay benchmark's grasp (bags/bench_paradigmatic_5contacts.yaml:
//! paradigmatic hand, full actuation, 5 fingertip hard contacts) along its
//! trajectory, Santello synergy 1 from open to closed. Shared by
//! `examples/force_tuning.rs` and `tests/optimize_refinement.rs` (included with
//! `#[path]`, as `support/mod.rs` is).

use graspkit::analysis::{update, GraspWorkspace};
use graspkit::grasp::GraspModel;
use graspkit::io::builtin;
use graspkit::io::node_config::NodeConfig;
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
