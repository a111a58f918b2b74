//! The homogeneous solution Γ of the quasi-static system and manipulability
//! (SynGrasp's `SGquasistaticHsolution`, `SGkinManipulability`,
//! `SGforceManipulability`).
//!
//! Unknowns `(w, λ, τ, σ, u, q, z, z_r)`, equations
//! `w + Gλ = 0`, `τ = Jᵀλ`, `σ = Sᵀτ`, `λ = Kc(J q − Gᵀ u)`, `τ = Kq(S z − q)`,
//! `σ = Kz(z_r − z)`. The solutions form a space of dimension 6 + nz, spanned by
//! three groups of columns: *coordinated* (one per unit external wrench w, with
//! z_r = 0), *internal* (z_r in N(P)^⊥: they change the contact forces) and
//! *rigid-body* (z_r in N(P): the object moves, no force changes). SynGrasp
//! takes a kernel basis and assumes this column order, and writes the last
//! equation with the sign of z_r flipped; here each group is built explicitly.

use crate::analysis::quasistatic::QuasiStaticData;
use crate::analysis::subspace::{range_null, rank_tolerance};
use crate::model::grasp::{GraspData, GraspModel};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Γ, split by rows (variables) and columns (groups).
#[derive(Debug, Clone)]
pub struct HomogeneousSolution {
    /// All of Γ, rows `(w, λ, τ, σ, u, q, z, z_r)`, columns coordinated | internal | rigid-body.
    pub all: DMatrix<f64>,
    /// Number of coordinated columns (6).
    pub n_coordinated: usize,
    /// Number of internal-force columns nh.
    pub n_internal: usize,
    /// Number of rigid-body columns nrb.
    pub n_rigid_body: usize,
    /// Row offsets of `(w, λ, τ, σ, u, q, z, z_r)` and the total row count.
    pub row_offsets: [usize; 9],
}

/// The variables of Γ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variable {
    /// External wrench w.
    W = 0,
    /// Contact forces λ.
    Lambda,
    /// Joint torques τ.
    Tau,
    /// Synergy forces σ.
    Sigma,
    /// Object motion u.
    U,
    /// Joint motion q.
    Q,
    /// Synergy motion z.
    Z,
    /// Synergy reference z_r.
    Zr,
}

/// The column groups of Γ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Responses to external wrenches.
    Coordinated,
    /// Internal force changes by the synergies.
    Internal,
    /// Rigid-body motions.
    RigidBody,
}

impl HomogeneousSolution {
    /// The block of variable `v` and column group `g`.
    pub fn block(&self, v: Variable, g: Group) -> DMatrix<f64> {
        let r0 = self.row_offsets[v as usize];
        let r1 = self.row_offsets[v as usize + 1];
        let (c0, n) = match g {
            Group::Coordinated => (0, self.n_coordinated),
            Group::Internal => (self.n_coordinated, self.n_internal),
            Group::RigidBody => (self.n_coordinated + self.n_internal, self.n_rigid_body),
        };
        self.all.view((r0, c0), (r1 - r0, n)).into_owned()
    }
}

fn offsets(nl: usize, nq: usize, nz: usize) -> [usize; 9] {
    let sizes = [6, nl, nq, nz, 6, nq, nz, nz];
    let mut o = [0; 9];
    for i in 0..8 {
        o[i + 1] = o[i] + sizes[i];
    }
    o
}

/// Residual matrix of the quasi-static equations for the columns of `gamma`
/// (rows as [`HomogeneousSolution::all`]); zero for a solution.
pub fn equation_residual(
    model: &GraspModel,
    grasp: &GraspData,
    gamma: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
    let o = offsets(nl, nq, nz);
    let r = |i: usize| gamma.rows(o[i], o[i + 1] - o[i]).into_owned();
    let (w, l, t, sg, u, q, z, zr) = (r(0), r(1), r(2), r(3), r(4), r(5), r(6), r(7));
    let s = model.synergies.s();
    let e1 = &w + &grasp.g * &l;
    let e2 = &t - grasp.j.transpose() * &l;
    let e3 = &sg - s.transpose() * &t;
    let e4 = &l - &model.kc * (&grasp.j * &q - grasp.g.transpose() * &u);
    let e5 = &t - &model.kq * (s * &z - &q);
    let e6 = &sg - &model.kz * (&zr - &z);
    let mut out = DMatrix::zeros(6 + nq + nz + nl + nq + nz, gamma.ncols());
    let mut row = 0;
    for e in [e1, e2, e3, e4, e5, e6] {
        out.rows_mut(row, e.nrows()).copy_from(&e);
        row += e.nrows();
    }
    out
}

/// Builds Γ from the quasi-static maps. Returns `None` when the system for the
/// external-wrench responses is singular (a singular grasp).
pub fn homogeneous_solution(
    model: &GraspModel,
    grasp: &GraspData,
    qs: &QuasiStaticData,
) -> Option<HomogeneousSolution> {
    let (nl, nq, nz) = (model.nl, model.nq(), model.nz());
    let o = offsets(nl, nq, nz);
    let s = model.synergies.s();
    // Coordinated columns: solve for (λ, τ, σ, u, q, z) with z_r = 0, w = e_k.
    let n = nl + nq + nz + 6 + nq + nz;
    let (cl, ct, cs, cu, cq, cz) = (
        0,
        nl,
        nl + nq,
        nl + nq + nz,
        nl + nq + nz + 6,
        nl + 2 * nq + nz + 6,
    );
    let mut m = DMatrix::zeros(n, n);
    let mut row = 0;
    // G λ = −w
    m.view_mut((row, cl), (6, nl)).copy_from(&grasp.g);
    row += 6;
    // τ − Jᵀ λ = 0
    m.view_mut((row, ct), (nq, nq)).fill_with_identity();
    m.view_mut((row, cl), (nq, nl))
        .copy_from(&(-grasp.j.transpose()));
    row += nq;
    // σ − Sᵀ τ = 0
    m.view_mut((row, cs), (nz, nz)).fill_with_identity();
    m.view_mut((row, ct), (nz, nq)).copy_from(&(-s.transpose()));
    row += nz;
    // λ + Kc Gᵀ u − Kc J q = 0
    m.view_mut((row, cl), (nl, nl)).fill_with_identity();
    m.view_mut((row, cu), (nl, 6))
        .copy_from(&(&model.kc * grasp.g.transpose()));
    m.view_mut((row, cq), (nl, nq))
        .copy_from(&(-(&model.kc * &grasp.j)));
    row += nl;
    // τ + Kq q − Kq S z = 0
    m.view_mut((row, ct), (nq, nq)).fill_with_identity();
    m.view_mut((row, cq), (nq, nq)).copy_from(&model.kq);
    m.view_mut((row, cz), (nq, nz))
        .copy_from(&(-(&model.kq * s)));
    row += nq;
    // σ + Kz z = Kz z_r (= 0)
    m.view_mut((row, cs), (nz, nz)).fill_with_identity();
    m.view_mut((row, cz), (nz, nz)).copy_from(&model.kz);
    let mut rhs = DMatrix::zeros(n, 6);
    for k in 0..6 {
        rhs[(k, k)] = -1.0;
    }
    let lu = m.lu();
    let sol = lu.solve(&rhs)?;
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    // z_r groups from the SVD of P.
    let rn = range_null(&qs.p, rank_tolerance(&qs.p));
    // Right singular vectors of the nonzero singular values: N(P)^⊥.
    let svd_v = &rn.corange;
    let zr_cols = {
        let mut c = DMatrix::zeros(nz, svd_v.ncols() + rn.null.ncols());
        c.columns_mut(0, svd_v.ncols()).copy_from(svd_v);
        c.columns_mut(svd_v.ncols(), rn.null.ncols())
            .copy_from(&rn.null);
        c
    };
    let ncols = 6 + zr_cols.ncols();
    let mut all = DMatrix::zeros(o[8], ncols);
    for k in 0..6 {
        all[(k, k)] = 1.0;
    }
    let blocks = [
        (1, cl, nl),
        (2, ct, nq),
        (3, cs, nz),
        (4, cu, 6),
        (5, cq, nq),
        (6, cz, nz),
    ];
    for &(var, c0, len) in &blocks {
        all.view_mut((o[var], 0), (len, 6))
            .copy_from(&sol.rows(c0, len));
    }
    let zc = &zr_cols;
    let dz = &qs.y * zc;
    let maps: [(usize, DMatrix<f64>); 7] = [
        (1, &qs.p * zc),
        (2, &qs.t * zc),
        (3, &model.kz * (zc - &dz)),
        (4, &qs.v * zc),
        (5, &qs.q * zc),
        (6, dz.clone()),
        (7, zc.clone()),
    ];
    for (var, block) in maps.iter() {
        all.view_mut((o[*var], 6), (block.nrows(), block.ncols()))
            .copy_from(block);
    }
    Some(HomogeneousSolution {
        all,
        n_coordinated: 6,
        n_internal: svd_v.ncols(),
        n_rigid_body: rn.null.ncols(),
        row_offsets: o,
    })
}

/// Principal axes of a manipulability ellipsoid.
#[derive(Debug, Clone)]
pub struct Manipulability {
    /// Generalised eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    /// Principal directions in the input space, one column per eigenvalue.
    pub input_directions: DMatrix<f64>,
    /// Principal directions in the output space, one column per eigenvalue.
    pub output_directions: DMatrix<f64>,
}

/// Eigen-decomposition of `A x = λ B x` for symmetric A and symmetric positive
/// definite B, through B = L Lᵀ. `None` when B is not positive definite.
pub fn generalized_symmetric_eigen(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let ch = b.clone().cholesky()?;
    let l = ch.l();
    let linv = l.clone().try_inverse()?;
    let c = &linv * a * linv.transpose();
    let c = (&c + c.transpose()) * 0.5;
    let eig = SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &k| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[k]));
    let vals = DVector::from_iterator(order.len(), order.iter().map(|&i| eig.eigenvalues[i]));
    let mut vecs = DMatrix::zeros(a.nrows(), order.len());
    for (c, &i) in order.iter().enumerate() {
        vecs.column_mut(c).copy_from(&eig.eigenvectors.column(i));
    }
    // x = L⁻ᵀ y
    Some((vals, linv.transpose() * vecs))
}

/// Kinematic manipulability of the rigid-body motions (`SGkinManipulability`):
/// object motions u = Γ_u x reachable with synergy references z_r = Γ_zr x,
/// `uᵀ W_u u = λ z_rᵀ W_z z_r`. Identity weights when `None`. `None` when there are
/// no rigid-body motions.
pub fn kinematic_manipulability(
    gamma: &HomogeneousSolution,
    wu: Option<&DMatrix<f64>>,
    wz: Option<&DMatrix<f64>>,
) -> Option<Manipulability> {
    if gamma.n_rigid_body == 0 {
        return None;
    }
    let gu = gamma.block(Variable::U, Group::RigidBody);
    let gz = gamma.block(Variable::Zr, Group::RigidBody);
    let a = match wu {
        Some(w) => gu.transpose() * w * &gu,
        None => gu.transpose() * &gu,
    };
    let b = match wz {
        Some(w) => gz.transpose() * w * &gz,
        None => gz.transpose() * &gz,
    };
    let (vals, x) = generalized_symmetric_eigen(&a, &b)?;
    Some(Manipulability {
        eigenvalues: vals.iter().copied().collect(),
        input_directions: &gz * &x,
        output_directions: &gu * &x,
    })
}

/// Force manipulability (`SGforceManipulability`) over the coordinated columns:
/// for each principal external wrench w = Γ_w x, the synergy forces σ = Γ_σ x it
/// requires, `σᵀ W_σ σ = μ wᵀ W_w w`. The eigenvalues μ are "synergy effort per
/// unit wrench" (SynGrasp's ratio is their reciprocal, infinite for wrenches the
/// hand resists structurally, without synergy forces).
pub fn force_manipulability(
    gamma: &HomogeneousSolution,
    ww: Option<&DMatrix<f64>>,
    ws: Option<&DMatrix<f64>>,
) -> Option<Manipulability> {
    let gw = gamma.block(Variable::W, Group::Coordinated);
    let gs = gamma.block(Variable::Sigma, Group::Coordinated);
    let a = match ws {
        Some(w) => gs.transpose() * w * &gs,
        None => gs.transpose() * &gs,
    };
    let b = match ww {
        Some(w) => gw.transpose() * w * &gw,
        None => gw.transpose() * &gw,
    };
    let (vals, x) = generalized_symmetric_eigen(&a, &b)?;
    Some(Manipulability {
        eigenvalues: vals.iter().copied().collect(),
        input_directions: &gw * &x,
        output_directions: &gs * &x,
    })
}
