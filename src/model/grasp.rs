//! Grasp definition: contacts on the hand, the object, and the matrices H, G̃, G, J.
//!
//! [`GraspModel`] is the immutable description (hand, synergies, contacts,
//! stiffness, object policy); [`GraspData`] holds every buffer of one update and is
//! reused, so a control loop updates without allocating.

use crate::error::{check_finite, GraspError, GraspResult};
use crate::model::contact::{Contact, ContactType};
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::synergy::Synergies;
use nalgebra::{Cholesky, DMatrix, Matrix6, Point3, Vector3};

/// A stiffness given as a scalar (k·I) or a full matrix.
#[derive(Debug, Clone, PartialEq)]
pub enum Stiffness {
    /// `k · I`.
    Scalar(f64),
    /// A full symmetric positive definite matrix.
    Matrix(DMatrix<f64>),
}

impl Default for Stiffness {
    fn default() -> Self {
        Stiffness::Scalar(1.0)
    }
}

impl Stiffness {
    /// The matrix of size n × n, validated and with its inverse.
    fn materialize(&self, which: &str, n: usize) -> GraspResult<(DMatrix<f64>, DMatrix<f64>)> {
        let bad = |reason: String| GraspError::BadStiffness {
            which: which.to_string(),
            reason,
        };
        let m = match self {
            Stiffness::Scalar(k) => {
                if !k.is_finite() || *k <= 0.0 {
                    return Err(bad(format!("scalar {k} must be positive and finite")));
                }
                DMatrix::identity(n, n) * *k
            }
            Stiffness::Matrix(m) => {
                if m.nrows() != n || m.ncols() != n {
                    return Err(bad(format!(
                        "matrix is {}×{}, must be {n}×{n}",
                        m.nrows(),
                        m.ncols()
                    )));
                }
                check_finite(which, m.as_slice())?;
                let scale = m.amax().max(f64::MIN_POSITIVE);
                if (m - m.transpose()).amax() > 1e-12 * scale {
                    return Err(bad("matrix is not symmetric".into()));
                }
                m.clone()
            }
        };
        let inv = Cholesky::new(m.clone())
            .ok_or_else(|| bad("matrix is not positive definite".into()))?
            .inverse();
        Ok((m, inv))
    }
}

/// The stiffness of a grasp, as given by the user.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StiffnessSpec {
    /// Contact stiffness Kc (nl × nl).
    pub contact: Stiffness,
    /// Joint stiffness Kq (nq × nq).
    pub joint: Stiffness,
    /// Synergy stiffness Kz (nz × nz).
    pub synergy: Stiffness,
    /// Wrist stiffness Kw (6 × 6), for environment-constrained analyses.
    pub wrist: Stiffness,
}

/// How the object is defined from the contacts (SynGrasp's `SGmakeObject`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectSpec {
    /// Object centre; `None`: the centroid of the contact points.
    pub center: Option<Point3<f64>>,
    /// Inward contact normals (unit length is enforced); `None`: toward the centre.
    pub normals: Option<Vec<Vector3<f64>>>,
}

/// An immutable grasp model.
#[derive(Debug, Clone)]
pub struct GraspModel {
    /// The hand.
    pub hand: HandModel,
    /// The synergies (S = I for a fully actuated hand).
    pub synergies: Synergies,
    /// The contacts.
    pub contacts: Vec<Contact>,
    /// The object definition.
    pub object: ObjectSpec,
    /// Contact stiffness Kc (nl × nl).
    pub kc: DMatrix<f64>,
    /// Kc⁻¹ (cached: [`GraspModel::kc_inv`]).
    kc_inv: DMatrix<f64>,
    /// Joint stiffness Kq (nq × nq).
    pub kq: DMatrix<f64>,
    /// Kq⁻¹ (cached: [`GraspModel::kq_inv`]).
    kq_inv: DMatrix<f64>,
    /// Synergy stiffness Kz (nz × nz).
    pub kz: DMatrix<f64>,
    /// Kz⁻¹ (cached: [`GraspModel::kz_inv`]).
    kz_inv: DMatrix<f64>,
    /// Wrist stiffness Kw (6 × 6).
    pub kw: DMatrix<f64>,
    /// For S = I, Kq⁻¹ + Kz⁻¹ (nq × nq); empty otherwise
    /// ([`GraspModel::series_compliance`]).
    ks_inv: DMatrix<f64>,
    /// The diagonals of Kq⁻¹ + Kz⁻¹ (S = I), Kc, Kq⁻¹ and Kz⁻¹ where those are
    /// diagonal ([`GraspModel::series_diagonals`]).
    ks_inv_diag: Option<Vec<f64>>,
    kc_diag: Option<Vec<f64>>,
    kq_inv_diag: Option<Vec<f64>>,
    kz_inv_diag: Option<Vec<f64>>,
    /// Number of contact force/moment components: the rows of H.
    pub nl: usize,
    /// Row offset in λ of each contact's moment components (after all force rows).
    pub moment_offsets: Vec<usize>,
    /// Identity of this model (kept by clones), so that an update can check in debug
    /// builds that a workspace was built for it.
    id: u64,
}

impl GraspModel {
    /// Builds and validates a grasp model.
    ///
    /// # Errors
    /// No contacts, a finger or link out of range, alpha outside `[0, 1]`, a palm
    /// contact with a non-finite point or a link offset, synergies that do not
    /// match the hand, stiffness that is not SPD or of the wrong size.
    pub fn new(
        hand: HandModel,
        synergies: Synergies,
        contacts: Vec<Contact>,
        object: ObjectSpec,
        stiffness: &StiffnessSpec,
    ) -> GraspResult<Self> {
        if contacts.is_empty() {
            return Err(GraspError::NoContacts);
        }
        if synergies.nq() != hand.nq {
            return Err(GraspError::SizeMismatch {
                input: "synergy matrix rows".into(),
                required: hand.nq,
                actual: synergies.nq(),
            });
        }
        for (i, c) in contacts.iter().enumerate() {
            if let Some(point) = c.palm_point() {
                check_finite(&format!("contacts[{i}].palm"), point.coords.as_slice())?;
                if c.offset != Vector3::zeros() {
                    return Err(GraspError::InvalidParameter {
                        name: format!("contacts[{i}].offset"),
                        reason: "a palm contact has no link offset: its point is given in the hand frame".into(),
                    });
                }
                continue;
            }
            let finger = hand
                .fingers
                .get(c.finger)
                .ok_or_else(|| GraspError::UnknownFinger {
                    contact: i,
                    hand: hand.name.clone(),
                    finger: c.finger.to_string(),
                    count: hand.fingers.len(),
                })?;
            if c.link >= finger.joints.len() {
                return Err(GraspError::LinkOutOfRange {
                    contact: i,
                    finger: c.finger,
                    link: c.link,
                    count: finger.joints.len(),
                });
            }
            if !(0.0..=1.0).contains(&c.alpha) {
                return Err(GraspError::AlphaOutOfRange {
                    contact: i,
                    alpha: c.alpha,
                });
            }
            check_finite("contact offset", c.offset.as_slice())?;
        }
        if let Some(c) = object.center {
            check_finite("object center", c.coords.as_slice())?;
        }
        if let Some(n) = &object.normals {
            if n.len() != contacts.len() {
                return Err(GraspError::SizeMismatch {
                    input: "object normals".into(),
                    required: contacts.len(),
                    actual: n.len(),
                });
            }
            for (i, v) in n.iter().enumerate() {
                check_finite("object normals", v.as_slice())?;
                if v.norm() < 1e-12 {
                    return Err(GraspError::ContactAtCenter { contact: i });
                }
            }
        }
        let nc = contacts.len();
        let nl: usize = contacts.iter().map(|c| c.kind.rows()).sum();
        let mut moment_offsets = Vec::with_capacity(nc);
        let mut off = 3 * nc;
        for c in &contacts {
            moment_offsets.push(off);
            off += c.kind.moment_rows();
        }
        let (kc, kc_inv) = stiffness.contact.materialize("contact", nl)?;
        let (kq, kq_inv) = stiffness.joint.materialize("joint", hand.nq)?;
        let (kz, kz_inv) = stiffness.synergy.materialize("synergy", synergies.nz())?;
        let (kw, _) = stiffness.wrist.materialize("wrist", 6)?;
        let ks_inv = if synergies.is_identity() {
            &kq_inv + &kz_inv
        } else {
            DMatrix::zeros(0, 0)
        };
        let diagonal = |m: &DMatrix<f64>| {
            let off = m
                .iter()
                .enumerate()
                .any(|(k, &v)| v != 0.0 && k % m.nrows() != k / m.nrows());
            (!off).then(|| m.diagonal().iter().copied().collect::<Vec<_>>())
        };
        let ks_inv_diag = if synergies.is_identity() {
            diagonal(&ks_inv)
        } else {
            None
        };
        let (kq_inv_diag, kz_inv_diag) = (diagonal(&kq_inv), diagonal(&kz_inv));
        let kc_diag = diagonal(&kc);
        Ok(GraspModel {
            hand,
            synergies,
            contacts,
            object,
            kc,
            kc_inv,
            kq,
            kq_inv,
            kz,
            kz_inv,
            kw,
            ks_inv,
            ks_inv_diag,
            kc_diag,
            kq_inv_diag,
            kz_inv_diag,
            nl,
            moment_offsets,
            id: {
                static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
                NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            },
        })
    }

    /// Kc⁻¹, the contact compliance (computed once when the model is built).
    pub fn kc_inv(&self) -> &DMatrix<f64> {
        &self.kc_inv
    }

    /// Kq⁻¹, the joint compliance.
    pub fn kq_inv(&self) -> &DMatrix<f64> {
        &self.kq_inv
    }

    /// Kz⁻¹, the synergy compliance.
    pub fn kz_inv(&self) -> &DMatrix<f64> {
        &self.kz_inv
    }

    /// For a fully actuated hand (S = I), Kq⁻¹ + Kz⁻¹, the compliance of the joint
    /// and actuator springs in series, on which the stiffness and the quasi-static
    /// maps are built. `None` for synergies.
    pub fn series_compliance(&self) -> Option<&DMatrix<f64>> {
        self.synergies.is_identity().then_some(&self.ks_inv)
    }

    /// For S = I with diagonal joint and synergy compliances (the usual case):
    /// the diagonals of [`series_compliance`](Self::series_compliance) and of
    /// [`kz_inv`](Self::kz_inv).
    pub fn series_diagonals(&self) -> Option<(&[f64], &[f64])> {
        self.ks_inv_diag.as_deref().zip(self.kz_inv_diag.as_deref())
    }

    /// The diagonal of Kc where it is diagonal (the usual case).
    pub fn kc_diagonal(&self) -> Option<&[f64]> {
        self.kc_diag.as_deref()
    }

    /// The diagonals of [`kq_inv`](Self::kq_inv) and [`kz_inv`](Self::kz_inv)
    /// where both are diagonal (the usual case).
    pub fn compliance_diagonals(&self) -> Option<(&[f64], &[f64])> {
        self.kq_inv_diag.as_deref().zip(self.kz_inv_diag.as_deref())
    }

    /// The identity a workspace built for this model (or a clone of it) records.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    /// Number of joints.
    pub fn nq(&self) -> usize {
        self.hand.nq
    }

    /// Number of synergies.
    pub fn nz(&self) -> usize {
        self.synergies.nz()
    }

    /// Number of contacts.
    pub fn nc(&self) -> usize {
        self.contacts.len()
    }
}

/// Every buffer of one grasp update.
#[derive(Debug, Clone)]
pub struct GraspData {
    /// Kinematics of the hand.
    pub kin: HandData,
    /// Contact points, world.
    pub contact_points: Vec<Point3<f64>>,
    /// Inward unit contact normals, world.
    pub contact_normals: Vec<Vector3<f64>>,
    /// Object centre, world.
    pub object_center: Point3<f64>,
    /// Selection matrix H (nl × 6nc). H, G̃ and J̃ are updated on the model's
    /// pattern of nonzeros only; the other entries keep the zeros of
    /// [`GraspData::new`].
    pub h: DMatrix<f64>,
    /// G̃ (6 × 6nc).
    pub gtilde: DMatrix<f64>,
    /// Grasp matrix G = (H G̃ᵀ)ᵀ (6 × nl).
    pub g: DMatrix<f64>,
    /// Gᵀ (nl × 6), kept for allocation-free products.
    pub gt: DMatrix<f64>,
    /// J̃ (6nc × nq): contact point velocities then link angular velocities.
    pub jtilde: DMatrix<f64>,
    /// Hand Jacobian J = H J̃ (nl × nq).
    pub j: DMatrix<f64>,
    /// J S (nl × nz).
    pub js: DMatrix<f64>,
    /// Jᵀ (nq × nl).
    pub jt: DMatrix<f64>,
    /// (J S)ᵀ (nz × nl).
    pub jst: DMatrix<f64>,
    /// G G ᵀ (6 × 6).
    pub ggt: Matrix6<f64>,
}

impl GraspData {
    /// Allocates every buffer for `model`.
    pub fn new(model: &GraspModel) -> Self {
        let (nc, nl, nq, nz) = (model.nc(), model.nl, model.nq(), model.nz());
        GraspData {
            kin: HandData::new(&model.hand),
            contact_points: vec![Point3::origin(); nc],
            contact_normals: vec![Vector3::zeros(); nc],
            object_center: Point3::origin(),
            h: DMatrix::zeros(nl, 6 * nc),
            gtilde: DMatrix::zeros(6, 6 * nc),
            g: DMatrix::zeros(6, nl),
            gt: DMatrix::zeros(nl, 6),
            jtilde: DMatrix::zeros(6 * nc, nq),
            j: DMatrix::zeros(nl, nq),
            js: DMatrix::zeros(nl, nz),
            jt: DMatrix::zeros(nq, nl),
            jst: DMatrix::zeros(nz, nl),
            ggt: Matrix6::zeros(),
        }
    }
}

/// Places the contacts and the object for the current kinematics: contact points,
/// object centre (given or centroid) and inward normals (given or toward the centre).
///
/// # Errors
/// [`GraspError::ContactAtCenter`] when a contact coincides with the centre.
pub fn contact_geometry(model: &GraspModel, data: &mut GraspData) -> GraspResult<()> {
    let nc = model.nc();
    let mut sum = Vector3::zeros();
    for (i, c) in model.contacts.iter().enumerate() {
        let p = if let Some(point) = c.palm_point() {
            // Fixed in the hand frame: only the wrist pose moves it.
            data.kin.world_from_hand * point
        } else {
            // A zero offset adds exact zeros: SynGrasp's on-axis point, bit for bit.
            data.kin
                .link_point_offset(&model.hand, c.finger, c.link, c.alpha, &c.offset)
        };
        data.contact_points[i] = p;
        sum += p.coords;
    }
    data.object_center = model
        .object
        .center
        .unwrap_or_else(|| Point3::from(sum / nc as f64));
    let scale = data
        .contact_points
        .iter()
        .map(|p| p.coords.amax())
        .fold(1.0_f64, f64::max);
    for i in 0..nc {
        let n = match &model.object.normals {
            Some(given) => given[i],
            None => data.object_center - data.contact_points[i],
        };
        let len = n.norm();
        if len <= 1e-12 * scale {
            return Err(GraspError::ContactAtCenter { contact: i });
        }
        data.contact_normals[i] = if len.is_finite() {
            n / len
        } else {
            // ‖n‖² overflows (a centre near ±1e154 or beyond): scale first.
            let m = n / n.amax();
            m / m.norm()
        };
    }
    Ok(())
}

/// Fills H, G̃, G, J̃, J and J·S (SynGrasp's `SGselectionMatrix`, `SGgraspMatrix`,
/// `SGjacobianMatrix`), from the contact geometry.
///
/// Row order of H, G's columns and J's rows (as SynGrasp): the three force
/// components of every contact, then the moment components (one for a soft finger,
/// along its normal; three for a complete constraint), contact by contact.
///
/// A palm contact's rows of J̃ and J are zero (the palm has no joints).
///
/// J is world-aligned at the contact point. Its translational rows are exactly
/// ∂p/∂q (also under a reflected finger base, where SynGrasp's sign is wrong); its
/// rotational rows are the joint axes as they act on the link.
pub fn grasp_matrices(model: &GraspModel, data: &mut GraspData) {
    let nc = model.nc();
    let o = data.object_center;
    // G̃ = [I … 0; [p−o]× … I]. G̃, H and J̃ are written on the model's
    // pattern only (which entries an update writes follows from the contacts'
    // kinds, fingers and links): every other entry is zero from
    // `GraspData::new` and is never written, so nothing is cleared here.
    for (i, p) in data.contact_points.iter().enumerate() {
        let r = p - o;
        for k in 0..3 {
            data.gtilde[(k, 3 * i + k)] = 1.0;
            data.gtilde[(3 + k, 3 * nc + 3 * i + k)] = 1.0;
        }
        // [r]× in rows 3..6, force columns of contact i
        let c = 3 * i;
        data.gtilde[(3, c + 1)] = -r.z;
        data.gtilde[(3, c + 2)] = r.y;
        data.gtilde[(4, c)] = r.z;
        data.gtilde[(4, c + 2)] = -r.x;
        data.gtilde[(5, c)] = -r.y;
        data.gtilde[(5, c + 1)] = r.x;
    }
    // H
    for i in 0..nc {
        for k in 0..3 {
            data.h[(3 * i + k, 3 * i + k)] = 1.0;
        }
    }
    for (i, c) in model.contacts.iter().enumerate() {
        let row = model.moment_offsets[i];
        let col = 3 * nc + 3 * i;
        match c.kind {
            ContactType::HardFinger => {}
            ContactType::SoftFinger => {
                let n = data.contact_normals[i];
                for k in 0..3 {
                    data.h[(row, col + k)] = n[k];
                }
            }
            ContactType::Complete => {
                for k in 0..3 {
                    data.h[(row + k, col + k)] = 1.0;
                }
            }
        }
    }
    // G = G̃ Hᵀ and (below) J = H J̃, built row by row from H's structure rather
    // than by dense products with the mostly-zero H.
    select_rows(
        model,
        &data.contact_normals,
        &data.gtilde,
        &mut data.g,
        true,
    );
    data.g.transpose_to(&mut data.gt);
    // J̃
    for (i, c) in model.contacts.iter().enumerate() {
        if c.is_on_palm() {
            // No joint moves the palm: the contact's rows stay zero.
            continue;
        }
        let finger = &model.hand.fingers[c.finger];
        let p = data.contact_points[i];
        for k in 0..=c.link {
            let jq = finger.first_joint + k;
            let (v, w) = crate::model::kinematics::joint_twist(&model.hand, &data.kin, jq, &p);
            for a in 0..3 {
                data.jtilde[(3 * i + a, jq)] = v[a];
                data.jtilde[(3 * nc + 3 * i + a, jq)] = w[a];
            }
        }
    }
    select_rows(
        model,
        &data.contact_normals,
        &data.jtilde,
        &mut data.j,
        false,
    );
    data.j.transpose_to(&mut data.jt);
    // (J S)ᵀ = Sᵀ Jᵀ: the sparse Jᵀ as right factor lets the kernel skip its zeros.
    if model.synergies.is_identity() {
        crate::math::linalg::copy_to(&data.jt, &mut data.jst);
        crate::math::linalg::copy_to(&data.j, &mut data.js);
    } else {
        crate::math::linalg::mul_to(model.synergies.st(), &data.jt, &mut data.jst);
        data.jst.transpose_to(&mut data.js);
    }
    crate::math::linalg::mul_to(&data.g, &data.gt, &mut data.ggt);
}

/// Applies H: for `columns == false`, `out = H · src` (src with 6nc rows); for
/// `columns == true`, `out = src · Hᵀ` (src with 6nc columns).
fn select_rows(
    model: &GraspModel,
    normals: &[Vector3<f64>],
    src: &DMatrix<f64>,
    out: &mut DMatrix<f64>,
    columns: bool,
) {
    let nc = model.nc();
    let copy = |out: &mut DMatrix<f64>, dst: usize, from: usize| {
        if columns {
            out.column_mut(dst).copy_from(&src.column(from));
        } else {
            out.row_mut(dst).copy_from(&src.row(from));
        }
    };
    for i in 0..nc {
        for a in 0..3 {
            copy(out, 3 * i + a, 3 * i + a);
        }
    }
    for (i, c) in model.contacts.iter().enumerate() {
        let dst = model.moment_offsets[i];
        let base = 3 * nc + 3 * i;
        match c.kind {
            ContactType::HardFinger => {}
            ContactType::SoftFinger => {
                let n = normals[i];
                if columns {
                    for r in 0..src.nrows() {
                        out[(r, dst)] = n.x * src[(r, base)]
                            + n.y * src[(r, base + 1)]
                            + n.z * src[(r, base + 2)];
                    }
                } else {
                    for col in 0..src.ncols() {
                        out[(dst, col)] = n.x * src[(base, col)]
                            + n.y * src[(base + 1, col)]
                            + n.z * src[(base + 2, col)];
                    }
                }
            }
            ContactType::Complete => {
                for a in 0..3 {
                    copy(out, dst + a, base + a);
                }
            }
        }
    }
}

/// Moves the hand to `q` and recomputes kinematics, contact geometry and the grasp
/// matrices.
///
/// # Errors
/// Wrong `q`, or a contact at the object centre.
pub fn update_geometry(model: &GraspModel, data: &mut GraspData, q: &[f64]) -> GraspResult<()> {
    forward_kinematics(&model.hand, &mut data.kin, q)?;
    contact_geometry(model, data)?;
    grasp_matrices(model, data);
    Ok(())
}
