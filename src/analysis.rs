//! One grasp update, end to end: kinematics → contacts, H, G, J → quasi-static
//! maps → controllable internal forces → stiffness → quality metrics.
//!
//! [`GraspWorkspace`] bundles the per-stage data; [`update`] runs every stage.

use crate::error::GraspResult;
use crate::grasp::{update_geometry, GraspData, GraspModel};
use crate::quality::{quality_metrics, QualityData, QualityMetrics};
use crate::quasistatic::{quasistatic_maps, spd_inverse6, QuasiStaticData, QuasiStaticStatus};
use crate::stiffness::{grasp_stiffness, StiffnessData};
use crate::subspace::ControllableSubspaces;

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
        }
    }

    /// Quality metrics of the last update.
    pub fn metrics(&self) -> QualityMetrics {
        self.quality.metrics
    }
}

/// Runs the analysis stages after the geometry (which `update` computes first).
pub fn update_analysis(model: &GraspModel, ws: &mut GraspWorkspace) -> GraspStatus {
    let ggt_inv = spd_inverse6(&ws.grasp.ggt);
    quality_metrics(&ws.grasp, ggt_inv.as_ref(), &ws.grasp.j, &mut ws.quality);
    ws.status = match quasistatic_maps(model, &ws.grasp, &mut ws.qs) {
        QuasiStaticStatus::Ok => GraspStatus::Ok,
        QuasiStaticStatus::SingularGrasp => GraspStatus::SingularGrasp,
        QuasiStaticStatus::SingularHand => GraspStatus::SingularHand,
    };
    if ws.status != GraspStatus::Ok {
        return ws.status;
    }
    ws.subspaces.update(&ws.qs.p);
    if !grasp_stiffness(model, &ws.grasp, &mut ws.stiffness) {
        ws.status = GraspStatus::SingularHand;
    }
    ws.status
}

/// Full update for joint values `q`.
///
/// # Errors
/// `q` of the wrong size or not finite; a contact at the object centre.
pub fn update(model: &GraspModel, ws: &mut GraspWorkspace, q: &[f64]) -> GraspResult<GraspStatus> {
    update_geometry(model, &mut ws.grasp, q)?;
    Ok(update_analysis(model, ws))
}
