//! One grasp update, end to end: kinematics → contacts, H, G, J → quality metrics →
//! stiffness → quasi-static maps and controllable internal forces ([`Stage`]).
//!
//! [`GraspWorkspace`] bundles the per-stage data; [`update`] runs every stage
//! ([`update_with`] can leave the subspace bases for later).

pub mod manipulability;
pub mod quasistatic;
pub mod slide;
pub mod stiffness;
pub mod subspace;

use crate::analysis::quasistatic::{
    quasistatic_maps, spd_inverse6, QuasiStaticData, QuasiStaticStatus,
};
use crate::analysis::stiffness::{grasp_stiffness, StiffnessData};
use crate::analysis::subspace::ControllableSubspaces;
use crate::error::GraspResult;
use crate::model::grasp::{contact_geometry, grasp_matrices, GraspData, GraspModel};
use crate::model::kinematics::forward_kinematics;
use crate::quality::{quality_metrics, QualityData, QualityMetrics};

/// Outcome of an update. A singular grasp is an outcome, not an error: the
/// geometry (points, normals, G, J) is valid, the maps and stiffness are not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspStatus {
    /// Everything computed.
    Ok,
    /// G·Kc·Gᵀ is singular: the contacts leave some object motion unconstrained.
    SingularGrasp,
    /// The hand's compliance matrices are not positive definite.
    SingularHand,
}

/// How much of the controllable subspaces an update computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SubspaceDetail {
    /// The bases of R(P), N(P) and N(P)^⊥ (an SVD of P with both factors).
    #[default]
    Bases,
    /// Their dimensions only (the rank of P: a bidiagonalisation and a count,
    /// about a tenth of the SVD of a 15 × 20 P); the bases follow on request,
    /// [`GraspWorkspace::ensure_subspace_bases`]. For a stream that publishes the
    /// dimensions at every update and needs E only at its force solves.
    RankOnly,
}

/// Every buffer of an update.
#[derive(Debug, Clone)]
pub struct GraspWorkspace {
    /// Geometry: kinematics, contacts, H, G, J.
    pub grasp: GraspData,
    /// Quasi-static maps.
    pub qs: QuasiStaticData,
    /// Grasp stiffness.
    pub stiffness: StiffnessData,
    /// Quality metrics buffers and results.
    pub quality: QualityData,
    /// Controllable internal forces and rigid-body synergy motions.
    pub subspaces: ControllableSubspaces,
    /// Status of the last update.
    pub status: GraspStatus,
    /// [`GraspModel`]'s identity: the workspace is sized for that model only.
    model_id: u64,
}

impl GraspWorkspace {
    /// Allocates every buffer for `model`.
    pub fn new(model: &GraspModel) -> Self {
        GraspWorkspace {
            grasp: GraspData::new(model),
            qs: QuasiStaticData::new(model),
            stiffness: StiffnessData::new(model),
            quality: QualityData::new(model.nq()),
            subspaces: ControllableSubspaces::new(model.nl, model.nz()),
            status: GraspStatus::Ok,
            model_id: model.id(),
        }
    }

    /// Whether this workspace was built for `model` (or a clone of it).
    pub fn belongs_to(&self, model: &GraspModel) -> bool {
        self.model_id == model.id()
    }

    /// Computes the subspace bases for the last update if it was a
    /// [`SubspaceDetail::RankOnly`] one (nothing to do otherwise, or when the
    /// update was not `Ok`: there are no maps). The rank stays what the update
    /// counted (the same count on the same P).
    pub fn ensure_subspace_bases(&mut self) {
        if self.status == GraspStatus::Ok && !self.subspaces.has_bases() {
            self.subspaces.update(&self.qs.p);
        }
    }

    /// Forms the rigid-hand maps Vq and Pq ([`QuasiStaticData::vq`]) of the last
    /// update if it did not (a fully actuated hand's update leaves them out);
    /// nothing to do when the update was not `Ok`.
    ///
    /// [`QuasiStaticData::vq`]: crate::analysis::quasistatic::QuasiStaticData::vq
    pub fn ensure_rigid_hand_maps(&mut self, model: &GraspModel) {
        if self.status == GraspStatus::Ok {
            crate::analysis::quasistatic::rigid_hand_maps(model, &self.grasp, &mut self.qs);
        }
    }

    /// Quality metrics of the last update.
    pub fn metrics(&self) -> QualityMetrics {
        self.quality.metrics
    }
}

/// The stages of one update, in the order [`update`] runs them; `graspkit bench` times
/// each one through [`run_stage`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Forward kinematics: joint frames and link points.
    Kinematics,
    /// Contact points and normals, H, G and J.
    Contacts,
    /// The matrix quality metrics.
    Metrics,
    /// The grasp stiffness K (for S = I also the equivalent contact stiffness
    /// times J, which the maps of a fully actuated hand are built on).
    Stiffness,
    /// The quasi-static maps and the controllable subspaces (E).
    QuasiStatic,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 5] = [
        Stage::Kinematics,
        Stage::Contacts,
        Stage::Metrics,
        Stage::Stiffness,
        Stage::QuasiStatic,
    ];

    /// The stage's name in `graspkit bench`'s report.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Kinematics => "kinematics",
            Stage::Contacts => "contacts_h_g_j",
            Stage::Metrics => "metrics",
            Stage::QuasiStatic => "quasistatic_maps_and_e",
            Stage::Stiffness => "stiffness",
        }
    }
}

/// Runs one stage of the update for joint values `q` (read by
/// [`Stage::Kinematics`] only), on the results of the stages before it. The
/// stiffness stage sets `ws.status` (`SingularHand` where the equivalent
/// compliance is not positive definite); the quasi-static stage runs only when
/// that is `Ok` and may turn it into `SingularGrasp` or `SingularHand`.
///
/// # Errors
/// As [`update`], from the kinematics and contacts stages.
pub fn run_stage(
    model: &GraspModel,
    ws: &mut GraspWorkspace,
    q: &[f64],
    stage: Stage,
    detail: SubspaceDetail,
) -> GraspResult<()> {
    match stage {
        Stage::Kinematics => forward_kinematics(&model.hand, &mut ws.grasp.kin, q)?,
        Stage::Contacts => {
            contact_geometry(model, &mut ws.grasp)?;
            grasp_matrices(model, &mut ws.grasp);
        }
        Stage::Metrics => {
            let ggt_inv = spd_inverse6(&ws.grasp.ggt);
            quality_metrics(&ws.grasp, ggt_inv.as_ref(), &ws.grasp.j, &mut ws.quality);
        }
        Stage::Stiffness => {
            ws.status = if grasp_stiffness(model, &ws.grasp, &mut ws.stiffness) {
                GraspStatus::Ok
            } else {
                GraspStatus::SingularHand
            };
        }
        Stage::QuasiStatic => {
            if ws.status != GraspStatus::Ok {
                ws.qs.clear_rigid();
                return Ok(());
            }
            ws.status = match quasistatic_maps(model, &ws.grasp, &ws.stiffness, &mut ws.qs) {
                QuasiStaticStatus::Ok => GraspStatus::Ok,
                QuasiStaticStatus::SingularGrasp => GraspStatus::SingularGrasp,
                QuasiStaticStatus::SingularHand => GraspStatus::SingularHand,
            };
            if ws.status == GraspStatus::Ok {
                match detail {
                    SubspaceDetail::Bases => ws.subspaces.update(&ws.qs.p),
                    SubspaceDetail::RankOnly => ws.subspaces.update_rank(&ws.qs.p),
                }
            }
        }
    }
    Ok(())
}

/// Full update for joint values `q`.
///
/// # Errors
/// `q` of the wrong size or not finite; a contact at the object centre.
pub fn update(model: &GraspModel, ws: &mut GraspWorkspace, q: &[f64]) -> GraspResult<GraspStatus> {
    update_with(model, ws, q, SubspaceDetail::Bases)
}

/// [`update`] computing the subspaces to `detail`.
///
/// # Errors
/// As [`update`].
pub fn update_with(
    model: &GraspModel,
    ws: &mut GraspWorkspace,
    q: &[f64],
    detail: SubspaceDetail,
) -> GraspResult<GraspStatus> {
    debug_assert!(
        ws.belongs_to(model),
        "GraspWorkspace used with a GraspModel it was not built for"
    );
    for stage in Stage::ALL {
        run_stage(model, ws, q, stage, detail)?;
    }
    Ok(ws.status)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tripod() -> GraspModel {
        let text = include_str!("../../config/scenarios/tripod.json");
        let scenario = crate::formats::scenario::Scenario::from_json(text).unwrap();
        scenario.build().unwrap().0
    }

    #[test]
    fn a_workspace_belongs_to_its_model_and_its_clones() {
        let model = tripod();
        let ws = GraspWorkspace::new(&model);
        assert!(ws.belongs_to(&model));
        assert!(ws.belongs_to(&model.clone()));
        assert!(!ws.belongs_to(&tripod()));
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "not built for")]
    fn an_update_with_another_models_workspace_is_caught_in_debug_builds() {
        let (a, b) = (tripod(), tripod());
        let mut ws = GraspWorkspace::new(&a);
        let q = vec![0.0; b.nq()];
        let _ = update(&b, &mut ws, &q);
    }
}
