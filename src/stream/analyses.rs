//! Where an update's analyses come from.
//!
//! The [`Pipeline`](super::Pipeline) asks an [`Analyses`] source for the grasp
//! analysis of its inputs and, when ε falls due, for the Ferrari–Canny ε of that
//! analysis; at the end of the update it tells the source what its rate-limited
//! stages did. [`Inline`] computes everything on the caller's thread; the prefetch
//! worker ([`super::prefetch`]) hands over what it computed ahead when it is the
//! analysis asked for, and computes inline otherwise. Both give the same numbers:
//! the grasp analysis is a pure function of (model, q) and ε of the analysis and
//! its settings, and both compute them with the functions of this module.

use crate::analysis::{update_with, GraspStatus, GraspWorkspace, SubspaceDetail};
use crate::error::GraspResult;
use crate::model::grasp::GraspModel;
use crate::quality::epsilon::{ferrari_canny, Epsilon, EpsilonSettings};
use nalgebra::DVector;
use std::time::Instant;

/// The grasp analysis of one update (on whichever thread). `detail`: the
/// subspace bases (E for the force optimiser) for an update with a force solve,
/// their dimensions only otherwise (GraspState carries the dimensions); counting
/// the rank first and decomposing again at the solve would do the work twice.
pub(crate) fn analyse(
    model: &GraspModel,
    ws: &mut GraspWorkspace,
    q: &[f64],
    detail: SubspaceDetail,
) -> GraspResult<GraspStatus> {
    update_with(model, ws, q, detail)
}

/// A Ferrari–Canny evaluation and its wall time.
#[derive(Debug, Clone)]
pub(crate) struct TimedEpsilon {
    pub result: GraspResult<Epsilon>,
    /// Computation time, µs.
    pub time_us: f64,
}

/// Ferrari–Canny ε of the analysis in `ws` (on whichever thread), timed.
pub(crate) fn evaluate_epsilon(
    model: &GraspModel,
    ws: &GraspWorkspace,
    settings: &EpsilonSettings,
) -> TimedEpsilon {
    let t = Instant::now();
    let result = ferrari_canny(model, &ws.grasp, settings);
    TimedEpsilon {
        result,
        time_us: t.elapsed().as_secs_f64() * 1e6,
    }
}

/// What the rate-limited stages of an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Stages {
    /// Whether ε was evaluated at this update; `None`: ε is off.
    pub epsilon: Option<bool>,
    /// Whether the force stage ran.
    pub solved: bool,
}

/// The source of an update's analyses. Per update: [`Analyses::analyse`], then
/// [`Analyses::epsilon`] if ε is due, then [`Analyses::finish`].
pub(crate) trait Analyses {
    /// The grasp analysis of `q` for the contact set of `model` (`model_id`
    /// identifies it) in `ws`, with the subspaces to `detail` where it is computed
    /// here; the source may replace `ws` by a workspace of the same model holding
    /// that analysis (with or without the bases).
    fn analyse(
        &mut self,
        model: &GraspModel,
        model_id: u64,
        ws: &mut Box<GraspWorkspace>,
        q: &DVector<f64>,
        detail: SubspaceDetail,
    ) -> GraspResult<GraspStatus>;

    /// Ferrari–Canny ε of the analysis in `ws` with `settings`.
    fn epsilon(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        settings: &EpsilonSettings,
    ) -> TimedEpsilon {
        evaluate_epsilon(model, ws, settings)
    }

    /// The update analysed last is over; `stages`: what it did beyond the analysis.
    fn finish(&mut self, _stages: Stages) {}
}

/// Every analysis computed on the caller's thread (the live node, and replay with
/// `--sequential`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Inline;

impl Analyses for Inline {
    fn analyse(
        &mut self,
        model: &GraspModel,
        _model_id: u64,
        ws: &mut Box<GraspWorkspace>,
        q: &DVector<f64>,
        detail: SubspaceDetail,
    ) -> GraspResult<GraspStatus> {
        analyse(model, ws, q.as_slice(), detail)
    }
}
