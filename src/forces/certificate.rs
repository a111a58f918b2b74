//! The constraints that make a force problem infeasible, from clarabel's Farkas
//! certificate.

use super::problem::Block;
use super::ConstraintKind;

/// A constraint named by an infeasibility certificate.
///
/// When no force satisfies the constraints, clarabel returns a Farkas
/// certificate: a dual ray z ∈ K* with Aᵀz = 0 and bᵀz < 0, i.e. a nonnegative
/// combination of the constraints that is contradictory. The constraints with a
/// nonzero share of that combination are the ones that make the problem
/// infeasible; [`ForceStatus::Infeasible`](super::ForceStatus::Infeasible) lists
/// them, largest share first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BindingConstraint {
    /// The constraint.
    pub kind: ConstraintKind,
    /// Its contact (`None` for constraints of the whole problem).
    pub contact: Option<usize>,
    /// Its share of the certificate's combination, in (0, 1]; the shares of
    /// all listed constraints sum to at most 1.
    pub weight: f64,
}

/// The constraints of a Farkas certificate z: each block's share of the dual
/// ray (a nonnegative row's z, a second-order cone's leading z component, which
/// bounds the rest), normalised, shares below 1e-6 dropped.
pub(super) fn certificate(blocks: &[Block], z: &[f64]) -> Vec<BindingConstraint> {
    let weights: Vec<f64> = blocks
        .iter()
        .map(|b| {
            let v = z.get(b.start).copied().unwrap_or(0.0);
            if v.is_finite() {
                v.max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = weights.iter().sum();
    if total <= 0.0 || !total.is_finite() {
        return Vec::new();
    }
    let mut out: Vec<BindingConstraint> = blocks
        .iter()
        .zip(&weights)
        .filter(|(b, _)| b.kind != ConstraintKind::MarginNonnegative)
        .map(|(b, &w)| BindingConstraint {
            kind: b.kind,
            contact: b.contact,
            weight: w / total,
        })
        .filter(|c| c.weight > 1e-6)
        .collect();
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    out
}
