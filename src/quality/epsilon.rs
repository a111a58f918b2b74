//! The grasp wrench space and the Ferrari–Canny ε metric (Ferrari & Canny 1992,
//! the L1 variant of Miller & Allen 1999, as GraspIt! computes it).
//!
//! Each contact's friction cone is linearised by `s` edges with unit normal force,
//! `f_j = n + μ (cos θ_j t₁ + sin θ_j t₂)`, θ_j = 2πj/s, j = 0…s−1: the first edge
//! lies along t₁, where (t₁, t₂, n) is the right-handed basis of
//! [`crate::math::frames::tangent_basis`] (t₁ = n × x̂ / ‖n × x̂‖, or n × ŷ when n is
//! within about 25° of x̂). ε depends on the inscribed polygon's phase (the
//! cone's true value lies above every phase's); it is fixed so that every front
//! end gets the same ε. A soft-finger or complete contact adds
//! two torsional edges `(n, ±μ e n)` (points of the boundary of its elliptic limit
//! surface ‖(λₜ, m/e)‖ ≤ μ λₙ, the force optimiser's cone, so the linearisation
//! stays inside it); [`EpsilonSettings::with_friction`] is the one rule that turns
//! μ and the torsional coefficient e into the settings. A primitive wrench is
//! `[f; ((p − c) × f + m n) / L]` with `L` a characteristic length, so forces and
//! scaled torques share one unit. The L1 grasp wrench space is the convex hull of
//! all primitive wrenches: the wrenches the grasp resists when the contact normal
//! forces sum to at most one. ε is the radius of the largest origin-centred ball
//! inside it (the weakest wrench direction), zero when the origin is not strictly
//! inside (no force closure). A palm contact counts like any contact of its type
//! (ε looks at the contact points and normals only, not at J).
//!
//! SynGrasp 2.2 documents this metric but does not implement it. It is computed on
//! request, not in the allocation-free update: the nearest-facet search allocates
//! and costs far more than the matrix metrics.

use crate::error::{GraspError, GraspResult, Rule, SettingError};
use crate::model::contact::ContactType;
use crate::model::grasp::{GraspData, GraspModel};
use crate::quality::hull_distance::{hull_distance, HullDistance};
use nalgebra::{DMatrix, Point3, Vector3, Vector6};

/// How torques are made commensurate with forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TorqueScale {
    /// `L` = the largest contact distance from the object centre (GraspIt! uses the
    /// object's largest radius; with only contacts known this is its best proxy).
    MaxContactDistance,
    /// A given characteristic length, in the model's length unit.
    Length(f64),
}

/// Settings of the Ferrari–Canny metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpsilonSettings {
    /// Coulomb friction coefficient μ ≥ 0.
    pub mu: f64,
    /// Number of friction-cone edges per contact, `s` ≥ 3 (GraspIt! default 8).
    pub edges: usize,
    /// Largest torsional moment per unit normal force of soft-finger and complete
    /// contacts (a length): μ·e for the force optimiser's torsional coefficient e
    /// ([`EpsilonSettings::with_friction`]).
    pub torsional: f64,
    /// Torque scaling.
    pub torque_scale: TorqueScale,
}

impl Default for EpsilonSettings {
    fn default() -> Self {
        EpsilonSettings {
            mu: 0.5,
            edges: 8,
            torsional: 0.0,
            torque_scale: TorqueScale::MaxContactDistance,
        }
    }
}

/// The Ferrari–Canny metric of one grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Epsilon {
    /// ε: the radius of the largest origin-centred ball inside the L1 grasp wrench
    /// space (forces and torques/L); zero without force closure. Larger is better.
    pub epsilon: f64,
    /// Whether the origin lies strictly inside the wrench space (force closure of
    /// the linearised cones).
    pub force_closure: bool,
    /// The characteristic length `L` used.
    pub characteristic_length: f64,
    /// Outward unit normal of the hull facet nearest the origin (the weakest wrench
    /// direction); zero without force closure.
    pub weakest_direction: Vector6<f64>,
    /// Number of primitive wrenches.
    pub primitive_wrenches: usize,
    /// Number of facets of the polytope searched (see [`epsilon`]): part of the
    /// hull (all of it when Qhull's hull was the fallback, feature `qhull`).
    pub facets: usize,
}

/// The primitive wrenches of a grasp: one column per cone edge (6 × m).
///
/// `points` and `normals` (inward, unit) are per contact; `center` is the torque
/// reference. Returns the wrench matrix and the characteristic length used.
///
/// # Errors
/// Invalid settings (μ < 0, fewer than 3 edges, non-positive length, negative
/// torsional coefficient), mismatched lengths, or non-finite input.
pub fn primitive_wrenches(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    kinds: &[ContactType],
    center: &Point3<f64>,
    settings: &EpsilonSettings,
) -> GraspResult<(DMatrix<f64>, f64)> {
    validate(settings)?;
    let nc = points.len();
    if nc == 0 {
        return Err(GraspError::NoContacts);
    }
    crate::error::check_len("normals", normals.len(), nc)?;
    crate::error::check_len("contact types", kinds.len(), nc)?;
    for (i, (p, n)) in points.iter().zip(normals).enumerate() {
        crate::error::check_finite(&format!("contact {i} point"), p.coords.as_slice())?;
        crate::error::check_finite(&format!("contact {i} normal"), n.as_slice())?;
        if n.norm() < 1e-12 {
            return Err(GraspError::InvalidParameter {
                name: format!("contact {i} normal"),
                reason: "zero vector".into(),
            });
        }
    }
    let length = match settings.torque_scale {
        TorqueScale::Length(l) => l,
        TorqueScale::MaxContactDistance => points
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max),
    };
    if !(length > 0.0 && length.is_finite()) {
        return Err(GraspError::InvalidParameter {
            name: "characteristic length".into(),
            reason: format!("must be positive, is {length} (all contacts at the centre?)"),
        });
    }
    let s = settings.edges;
    let per_contact = |k: ContactType| match k {
        ContactType::HardFinger => s,
        ContactType::SoftFinger | ContactType::Complete => s + 2,
    };
    let m: usize = kinds.iter().map(|&k| per_contact(k)).sum();
    let mut w = DMatrix::zeros(6, m);
    let mut col = 0;
    for i in 0..nc {
        let n = normals[i].normalize();
        // Any tangent basis: the cone is symmetric, and ε is independent of the
        // edges' phase only in the limit s → ∞; fix it deterministically.
        let (t1, t2) = crate::math::frames::tangent_basis(&n);
        let r = points[i] - center;
        let mut push = |f: Vector3<f64>, moment: f64, col: &mut usize| {
            let tau = (r.cross(&f) + n * moment) / length;
            w.fixed_view_mut::<3, 1>(0, *col).copy_from(&f);
            w.fixed_view_mut::<3, 1>(3, *col).copy_from(&tau);
            *col += 1;
        };
        for j in 0..s {
            let th = 2.0 * std::f64::consts::PI * j as f64 / s as f64;
            let f = n + settings.mu * (th.cos() * t1 + th.sin() * t2);
            push(f, 0.0, &mut col);
        }
        if kinds[i] != ContactType::HardFinger {
            push(n, settings.torsional, &mut col);
            push(n, -settings.torsional, &mut col);
        }
    }
    Ok((w, length))
}

/// ε of a wrench set given as the columns of a 6 × m matrix: the distance from the
/// origin to the nearest facet of their convex hull, zero when the origin is not
/// strictly inside. Returns `(ε, force_closure, weakest direction, facets)`.
///
/// The nearest facet is found by an expanding polytope search
/// ([`crate::quality::hull_distance`]), which builds only the part of the hull near the
/// origin; `facets` counts that polytope's facets. Its answer carries a
/// certificate (its facet supports the set). When round-off makes the
/// floating-point search undecided, the same search runs in exact arithmetic
/// ([`HullDistance::exact`]), which decides every finite set; its ε is the exact
/// one rounded to `f64`, counted as no force closure at or below 1e-12 of the
/// largest coordinate (the floating-point search's tolerance). See
/// [`epsilon_with_path`] for which of them answered.
///
/// # Errors
/// [`GraspError::Geometry`] if neither search decides (not expected: the exact
/// search decides every finite set; with the `qhull` feature, Qhull's whole hull
/// is tried first).
pub fn epsilon(wrenches: &DMatrix<f64>) -> GraspResult<(f64, bool, Vector6<f64>, usize)> {
    epsilon_with_path(wrenches).map(|(e, _)| e)
}

/// Which computation decided [`epsilon`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpsilonPath {
    /// The wrenches do not span R⁶: ε = 0 without a search.
    Rank,
    /// The floating-point nearest-facet search.
    Search,
    /// The exact search, after the floating-point one was undecided.
    Exact,
    /// Qhull's whole hull, after both searches were undecided (feature `qhull`).
    #[cfg(feature = "qhull")]
    Qhull,
}

/// [`epsilon`] and the computation that decided it.
///
/// # Errors
/// As [`epsilon`].
#[allow(clippy::type_complexity)]
pub fn epsilon_with_path(
    wrenches: &DMatrix<f64>,
) -> GraspResult<((f64, bool, Vector6<f64>, usize), EpsilonPath)> {
    if !spans_wrench_space(wrenches) {
        return Ok(((0.0, false, Vector6::zeros(), 0), EpsilonPath::Rank));
    }
    match hull_distance(wrenches) {
        HullDistance::Inside {
            distance,
            normal,
            facets,
            ..
        } => Ok(((distance, true, normal, facets), EpsilonPath::Search)),
        HullDistance::NotInside => Ok(((0.0, false, Vector6::zeros(), 0), EpsilonPath::Search)),
        HullDistance::Undecided => match HullDistance::exact(wrenches) {
            HullDistance::Inside {
                distance,
                normal,
                facets,
                ..
            } if distance > 1e-12 * wrenches.amax() => {
                Ok(((distance, true, normal, facets), EpsilonPath::Exact))
            }
            HullDistance::Inside { .. } | HullDistance::NotInside => {
                Ok(((0.0, false, Vector6::zeros(), 0), EpsilonPath::Exact))
            }
            #[cfg(feature = "qhull")]
            HullDistance::Undecided => {
                whole_hull_epsilon(wrenches).map(|e| (e, EpsilonPath::Qhull))
            }
            #[cfg(not(feature = "qhull"))]
            HullDistance::Undecided => Err(GraspError::Geometry {
                what: "grasp wrench space".into(),
                reason: "the nearest-facet search is undecided, also in exact arithmetic".into(),
            }),
        },
    }
}

/// Whether the columns span R⁶: a set that does not cannot contain a ball around
/// the origin (and a hull of a flat set has no facets).
fn spans_wrench_space(wrenches: &DMatrix<f64>) -> bool {
    if wrenches.nrows() != 6 || wrenches.ncols() < 7 {
        return false;
    }
    let scale = wrenches.amax();
    let sv = crate::math::linalg::checked_svd(wrenches).s;
    sv.min() > 1e-9 * scale
}

/// [`epsilon`] from the whole convex hull (Qhull, feature `qhull`): a reference the
/// search is tested against, and the last fallback. `facets` counts the hull's
/// facets. Qhull joggles its input (option QJ), so its ε differs from the
/// search's by up to about 1e-9 of the largest coordinate.
///
/// # Errors
/// [`GraspError::Geometry`] when Qhull fails on a full-rank set.
#[cfg(feature = "qhull")]
pub fn hull_epsilon(wrenches: &DMatrix<f64>) -> GraspResult<(f64, bool, Vector6<f64>, usize)> {
    if !spans_wrench_space(wrenches) {
        return Ok((0.0, false, Vector6::zeros(), 0));
    }
    whole_hull_epsilon(wrenches)
}

/// [`hull_epsilon`] of a set known to span R⁶.
#[cfg(feature = "qhull")]
fn whole_hull_epsilon(wrenches: &DMatrix<f64>) -> GraspResult<(f64, bool, Vector6<f64>, usize)> {
    let scale = wrenches.amax();
    let points = wrenches
        .column_iter()
        .map(|c| c.iter().copied().collect::<Vec<f64>>());
    // QJ: joggle the input (by ~1e-11 relative) instead of merging coplanar facets:
    // every facet is simplicial, no precision error is possible, and it is a fifth
    // faster; ε moves by the joggle only. Standard output is not used (no capture
    // file); errors are captured into the returned message.
    let qh = qhull::Qh::builder()
        .capture_stdout(false)
        .capture_stderr(true)
        .qhull_args(["QJ"])
        .map_err(|e| GraspError::Geometry {
            what: "grasp wrench space hull".into(),
            reason: e.to_string(),
        })?
        .build_from_iter(points)
        .map_err(|e| GraspError::Geometry {
            what: "grasp wrench space hull".into(),
            reason: e.to_string(),
        })?;
    let mut best = f64::INFINITY;
    let mut dir = Vector6::zeros();
    let mut facets = 0;
    for f in qh.facets() {
        let Some(normal) = f.normal() else { continue };
        facets += 1;
        // Qhull's facet plane: normal·x + offset = 0, outward unit normal, so the
        // origin's signed distance below the facet is −offset.
        let d = -f.offset();
        if d < best {
            best = d;
            dir = Vector6::from_iterator(normal.iter().copied());
        }
    }
    if facets == 0 || !best.is_finite() {
        return Err(GraspError::Geometry {
            what: "grasp wrench space hull".into(),
            reason: "Qhull returned no facets".into(),
        });
    }
    // The origin on (or within round-off of) the boundary is not force closure.
    if best <= 1e-12 * scale {
        return Ok((0.0, false, Vector6::zeros(), facets));
    }
    Ok((best, true, dir, facets))
}

/// The Ferrari–Canny ε of the grasp in `data` (contact points, inward normals and
/// object centre of the last update).
///
/// # Errors
/// Invalid settings (see [`primitive_wrenches`]) or an undecided search (see [`epsilon`]).
pub fn ferrari_canny(
    model: &GraspModel,
    data: &GraspData,
    settings: &EpsilonSettings,
) -> GraspResult<Epsilon> {
    let kinds: Vec<ContactType> = model.contacts.iter().map(|c| c.kind).collect();
    let (w, length) = primitive_wrenches(
        &data.contact_points,
        &data.contact_normals,
        &kinds,
        &data.object_center,
        settings,
    )?;
    let (value, force_closure, weakest_direction, facets) = epsilon(&w)?;
    Ok(Epsilon {
        epsilon: value,
        force_closure,
        characteristic_length: length,
        weakest_direction,
        primitive_wrenches: w.ncols(),
        facets,
    })
}

impl EpsilonSettings {
    /// The settings of ε for friction μ and the torsional coefficient `e` of the
    /// soft-finger model ‖(λₜ, m/e)‖ ≤ μ λₙ (a length, the force optimiser's
    /// `forces::ForceSettings::torsional_coefficient`): torsional edges at
    /// ±μ·e, the other settings at their defaults. `analyze`, the node and replay
    /// all build their settings here, so one grasp has one ε.
    ///
    /// # Example
    /// ```
    /// use graspkit::EpsilonSettings;
    /// let s = EpsilonSettings::with_friction(0.5, 2.0);
    /// assert_eq!((s.mu, s.torsional, s.edges), (0.5, 1.0, 8));
    /// ```
    pub fn with_friction(mu: f64, torsional_coefficient: f64) -> Self {
        EpsilonSettings {
            mu,
            torsional: mu * torsional_coefficient,
            ..EpsilonSettings::default()
        }
    }

    /// Most friction-cone edges per contact (a hull of 1000 edges per contact is
    /// already far slower than the node's rates allow).
    pub const MAX_EDGES: usize = 1000;
    /// Fewest friction-cone edges per contact (a pyramid).
    pub const MIN_EDGES: usize = 3;

    /// Checks every value against its rule: `mu` and `torsional` finite and ≥ 0,
    /// `edges` between [`EpsilonSettings::MIN_EDGES`] and [`EpsilonSettings::MAX_EDGES`], a given characteristic
    /// length finite and > 0.
    ///
    /// # Errors
    /// The first value that breaks its rule, naming the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        Rule::NonNegative.check("mu", self.mu)?;
        Rule::Count {
            min: Self::MIN_EDGES,
            max: Self::MAX_EDGES,
        }
        .check("edges", self.edges as f64)?;
        Rule::NonNegative.check("torsional", self.torsional)?;
        if let TorqueScale::Length(l) = self.torque_scale {
            Rule::Positive.check("characteristic length", l)?;
        }
        Ok(())
    }
}

fn validate(s: &EpsilonSettings) -> GraspResult<()> {
    Ok(s.validate()?)
}
