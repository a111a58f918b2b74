//! The conic program of one contact set, objective and internal-force dimension
//! nh: its rows (one [`Block`] per constraint), cones and the sparsity pattern of
//! A, built once, and the numbers of A and b, refilled for every solve.
//!
//! Every row's slack is C λ + d t + e (λ = λ₀ + E y, t the objective variable),
//! so A = [−C E, −d] and b = C λ₀ + e.

use super::ForceObjective;
use super::ForceSettings;
use crate::analysis::GraspWorkspace;
use crate::model::contact::ContactType;
use crate::model::grasp::GraspModel;
use clarabel::solver::SupportedConeT;
use nalgebra::DVector;

/// Which constraint of the force problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintKind {
    /// λₙᵢ ≥ fmin.
    MinNormalForce,
    /// ‖fᵢ‖ ≤ fmax.
    MaxForce,
    /// The friction cone (soft finger: with the torsional moment), with the
    /// margin s for the margin objective.
    FrictionCone,
    /// s ≥ 0 of the margin objective: every force inside its cone.
    MarginNonnegative,
    /// The objective's epigraph (min_normal, min_torque).
    Objective,
}

impl ConstraintKind {
    /// Name used in reports (`min_normal_force`, `max_force`, `friction_cone`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ConstraintKind::MinNormalForce => "min_normal_force",
            ConstraintKind::MaxForce => "max_force",
            ConstraintKind::FrictionCone => "friction_cone",
            ConstraintKind::MarginNonnegative => "margin_nonnegative",
            ConstraintKind::Objective => "objective",
        }
    }
}

/// One conic constraint block.
#[derive(Debug, Clone, Copy)]
pub(super) struct Block {
    pub kind: ConstraintKind,
    pub contact: Option<usize>,
    pub start: usize,
    pub len: usize,
    pub soc: bool,
}

/// Whether a contact has a friction cone (a bonded, complete contact has none).
pub(super) fn frictional(kind: ContactType) -> bool {
    kind != ContactType::Complete
}

/// The problem for one structure: rows, cones, A's pattern and the data buffers.
pub(super) struct Problem {
    /// Internal-force directions (columns of E).
    pub nh: usize,
    /// Rows.
    pub m: usize,
    /// Rows of the nonnegative orthant (the first rows).
    pub nonneg: usize,
    pub blocks: Vec<Block>,
    /// Rows whose slack depends on λ (they get a nonzero per y column).
    lam_rows: Vec<usize>,
    /// Coefficient of t in each row's slack (structurally nonzero where ≠ 0).
    d: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
    /// Slack coefficients on λ, one sparse row per constraint row: row r's
    /// entries are `c_col[c_ptr[r]..c_ptr[r + 1]]` and `c_val` likewise.
    c_ptr: Vec<usize>,
    c_col: Vec<usize>,
    c_val: Vec<f64>,
    /// Constant of each row's slack.
    e: Vec<f64>,
    /// C E, column-major (m × nh).
    ce: Vec<f64>,
    /// The nonzeros of A, column by column.
    pub a_nz: Vec<f64>,
    pub b: Vec<f64>,
    /// The linear cost (y costs nothing; ±t).
    pub q: Vec<f64>,
}

impl Problem {
    /// Rows, cones and buffers of the problem for nh internal-force directions.
    pub fn new(model: &GraspModel, objective: ForceObjective, nh: usize) -> Self {
        let obj = objective;
        let mut blocks = Vec::new();
        let mut d = Vec::new();
        let mut lam = Vec::new();
        let mut push = |blocks: &mut Vec<Block>,
                        kind,
                        contact,
                        len: usize,
                        soc: bool,
                        dt: &[f64],
                        lr: &[bool]| {
            let start = d.len();
            blocks.push(Block {
                kind,
                contact,
                start,
                len,
                soc,
            });
            d.extend_from_slice(dt);
            lam.extend_from_slice(lr);
        };
        // Scalar rows first (one nonnegative cone), then the second-order cones.
        for (i, c) in model.contacts.iter().enumerate() {
            if frictional(c.kind) {
                push(
                    &mut blocks,
                    ConstraintKind::MinNormalForce,
                    Some(i),
                    1,
                    false,
                    &[0.0],
                    &[true],
                );
            }
        }
        match obj {
            ForceObjective::Margin => push(
                &mut blocks,
                ConstraintKind::MarginNonnegative,
                None,
                1,
                false,
                &[1.0],
                &[false],
            ),
            ForceObjective::MinNormal => push(
                &mut blocks,
                ConstraintKind::Objective,
                None,
                1,
                false,
                &[1.0],
                &[true],
            ),
            ForceObjective::MinTorque => {}
        }
        let n_nonneg = blocks.iter().map(|b: &Block| b.len).sum::<usize>();
        for (i, c) in model.contacts.iter().enumerate() {
            if frictional(c.kind) {
                let len = if c.kind == ContactType::SoftFinger {
                    4
                } else {
                    3
                };
                let mut dt = vec![0.0; len];
                if obj == ForceObjective::Margin {
                    dt[0] = -1.0;
                }
                push(
                    &mut blocks,
                    ConstraintKind::FrictionCone,
                    Some(i),
                    len,
                    true,
                    &dt,
                    &vec![true; len],
                );
            }
            push(
                &mut blocks,
                ConstraintKind::MaxForce,
                Some(i),
                4,
                true,
                &[0.0; 4],
                &[false, true, true, true],
            );
        }
        if obj == ForceObjective::MinTorque {
            let nq = model.nq();
            let mut dt = vec![0.0; nq + 1];
            dt[0] = 1.0;
            let mut lr = vec![true; nq + 1];
            lr[0] = false;
            push(
                &mut blocks,
                ConstraintKind::Objective,
                None,
                nq + 1,
                true,
                &dt,
                &lr,
            );
        }
        let m = d.len();
        let mut cones = Vec::new();
        if n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_nonneg));
        }
        for b in blocks.iter().filter(|b| b.soc) {
            cones.push(SupportedConeT::SecondOrderConeT(b.len));
        }
        let lam_rows: Vec<usize> = (0..m).filter(|&r| lam[r]).collect();
        let nnz_t = d.iter().filter(|&&v| v != 0.0).count();
        let mut q = vec![0.0; nh + 1];
        q[nh] = if obj == ForceObjective::Margin {
            -1.0
        } else {
            1.0
        };
        Problem {
            nh,
            m,
            nonneg: n_nonneg,
            a_nz: vec![0.0; nh * lam_rows.len() + nnz_t],
            blocks,
            lam_rows,
            d,
            cones,
            c_ptr: Vec::with_capacity(m + 1),
            c_col: Vec::with_capacity(m * model.nl),
            c_val: Vec::with_capacity(m * model.nl),
            e: vec![0.0; m],
            ce: vec![0.0; m * nh],
            b: vec![0.0; m],
            q,
        }
    }

    /// Fills the λ-coefficients `c` (row by row, sparse) and constants `e` of
    /// every row for the current geometry.
    pub fn fill_rows(&mut self, model: &GraspModel, ws: &GraspWorkspace, s: &ForceSettings) {
        self.c_ptr.clear();
        self.c_col.clear();
        self.c_val.clear();
        self.c_ptr.push(0);
        let shrink = s.objective != ForceObjective::Margin;
        let mut rows = SparseRows {
            ptr: &mut self.c_ptr,
            col: &mut self.c_col,
            val: &mut self.c_val,
        };
        for b in &self.blocks {
            let r = b.start;
            match (b.kind, b.contact) {
                (ConstraintKind::MinNormalForce, Some(i)) => {
                    let n = ws.grasp.contact_normals[i];
                    rows.push((0..3).map(|k| (3 * i + k, n[k])));
                    self.e[r] = -s.fmin;
                }
                (ConstraintKind::FrictionCone, Some(i)) => {
                    let n = ws.grasp.contact_normals[i];
                    let mu = s.mu_of(i);
                    let mu_eff = if shrink {
                        (mu.atan() - s.safety_angle).max(0.0).tan()
                    } else {
                        mu
                    };
                    let (t1, t2) = crate::math::frames::tangent_basis_least_aligned(&n);
                    rows.push((0..3).map(|k| (3 * i + k, mu_eff * n[k])));
                    rows.push((0..3).map(|k| (3 * i + k, t1[k])));
                    rows.push((0..3).map(|k| (3 * i + k, t2[k])));
                    if b.len == 4 {
                        rows.push(std::iter::once((
                            model.moment_offsets[i],
                            1.0 / s.torsional_coefficient,
                        )));
                    }
                    for k in 0..b.len {
                        self.e[r + k] = 0.0;
                    }
                }
                (ConstraintKind::MaxForce, Some(i)) => {
                    rows.push(std::iter::empty());
                    for k in 0..3 {
                        rows.push(std::iter::once((3 * i + k, 1.0)));
                    }
                    self.e[r] = s.fmax;
                    for k in 1..4 {
                        self.e[r + k] = 0.0;
                    }
                }
                (ConstraintKind::Objective, None) if !b.soc => {
                    // t − Σ λₙ ≥ 0 over the frictional contacts.
                    let normals = &ws.grasp.contact_normals;
                    rows.push(
                        model
                            .contacts
                            .iter()
                            .enumerate()
                            .filter(|(_, c)| frictional(c.kind))
                            .flat_map(|(i, _)| (0..3).map(move |k| (3 * i + k, -normals[i][k]))),
                    );
                    self.e[r] = 0.0;
                }
                (ConstraintKind::Objective, None) => {
                    // (t, Jᵀλ) in the second-order cone.
                    rows.push(std::iter::empty());
                    for k in 0..model.nq() {
                        rows.push((0..model.nl).map(|l| (l, ws.grasp.j[(l, k)])));
                    }
                    for k in 0..b.len {
                        self.e[r + k] = 0.0;
                    }
                }
                _ => {
                    for _ in 0..b.len {
                        rows.push(std::iter::empty());
                    }
                    for k in 0..b.len {
                        self.e[r + k] = 0.0;
                    }
                }
            }
        }
        debug_assert_eq!(self.c_ptr.len(), self.m + 1);
    }

    /// Row r of C: (λ index, coefficient).
    fn c_row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (lo, hi) = (self.c_ptr[r], self.c_ptr[r + 1]);
        self.c_col[lo..hi]
            .iter()
            .copied()
            .zip(self.c_val[lo..hi].iter().copied())
    }

    /// C λ of row r.
    #[inline]
    fn c_dot(&self, r: usize, lambda: &[f64]) -> f64 {
        self.c_row(r).map(|(l, v)| v * lambda[l]).sum()
    }

    /// C E and b = C λ₀ + e for the basis E (nl × nh, column-major in `basis`)
    /// and the particular solution λ₀; A = [−C E, −d] is then [`Problem::dense_a`]
    /// (dense) or [`Problem::fill_a_nz`] (its nonzeros).
    pub fn fill_data(&mut self, basis: &[f64], nl: usize, lambda0: &DVector<f64>) {
        let (m, nh) = (self.m, self.nh);
        let basis = &basis[..nh * nl];
        let ce = &mut self.ce[..m * nh];
        // Row by row (each row's entries read once), the sum of each entry of C E
        // as before: 0 + v₁ e₁ + v₂ e₂ + … in the row's order.
        for (r, w) in self.c_ptr.windows(2).enumerate().take(m) {
            let cols = &self.c_col[w[0]..w[1]];
            let vals = &self.c_val[w[0]..w[1]];
            let out = ce[r..].iter_mut().step_by(m);
            match (cols, vals) {
                ([], []) => out.for_each(|o| *o = 0.0),
                (&[l], &[v]) => {
                    for (o, e) in out.zip(basis.chunks_exact(nl)) {
                        *o = 0.0 + v * e[l];
                    }
                }
                (&[l0, l1, l2], &[v0, v1, v2]) => {
                    for (o, e) in out.zip(basis.chunks_exact(nl)) {
                        *o = 0.0 + v0 * e[l0] + v1 * e[l1] + v2 * e[l2];
                    }
                }
                _ => {
                    for (o, e) in out.zip(basis.chunks_exact(nl)) {
                        let mut acc = 0.0;
                        for (&l, &v) in cols.iter().zip(vals) {
                            acc += v * e[l];
                        }
                        *o = acc;
                    }
                }
            }
        }
        let l0 = lambda0.as_slice();
        for r in 0..m {
            self.b[r] = self.c_dot(r, l0) + self.e[r];
        }
    }

    /// The nonzeros of A = [−C E, −d] in the pattern's order, for the data of
    /// the last [`Problem::fill_data`] (clarabel's).
    pub fn fill_a_nz(&mut self) {
        let m = self.m;
        let mut k = 0;
        for j in 0..self.nh {
            for &r in &self.lam_rows {
                self.a_nz[k] = -self.ce[j * m + r];
                k += 1;
            }
        }
        for r in 0..m {
            if self.d[r] != 0.0 {
                self.a_nz[k] = -self.d[r];
                k += 1;
            }
        }
    }

    /// A = [−C E, −d] dense, column-major (m × (nh + 1)), for the data of the
    /// last [`Problem::fill_data`].
    pub fn dense_a(&self, out: &mut [f64]) {
        let m = self.m;
        for (o, &v) in out[..self.nh * m].iter_mut().zip(&self.ce) {
            *o = -v;
        }
        for r in 0..m {
            out[self.nh * m + r] = -self.d[r];
        }
    }

    /// The lengths of the second-order cones, in row order.
    pub fn soc_lens(&self) -> impl Iterator<Item = usize> + '_ {
        self.blocks.iter().filter(|b| b.soc).map(|b| b.len)
    }

    /// The CSC pattern of A.
    pub fn pattern(&self) -> (Vec<usize>, Vec<usize>) {
        let mut colptr = Vec::with_capacity(self.nh + 2);
        let mut rowval = Vec::with_capacity(self.a_nz.len());
        colptr.push(0);
        for _ in 0..self.nh {
            rowval.extend_from_slice(&self.lam_rows);
            colptr.push(rowval.len());
        }
        rowval.extend((0..self.m).filter(|&r| self.d[r] != 0.0));
        colptr.push(rowval.len());
        (colptr, rowval)
    }

    /// Largest violation of any cone or bound at the forces λ and objective
    /// variable t, from the rows themselves (slack = C λ + d t + e).
    pub fn max_violation(&self, lambda: &DVector<f64>, t: f64) -> f64 {
        let lambda = lambda.as_slice();
        let slack = |r: usize| self.c_dot(r, lambda) + self.d[r] * t + self.e[r];
        let mut worst = 0.0_f64;
        for b in &self.blocks {
            let v = if b.soc {
                let head = slack(b.start);
                let tail = (1..b.len)
                    .map(|k| slack(b.start + k).powi(2))
                    .sum::<f64>()
                    .sqrt();
                tail - head
            } else {
                -slack(b.start)
            };
            // Negated so that NaN counts as a violation.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(v <= worst) {
                worst = if v.is_nan() { f64::INFINITY } else { v };
            }
        }
        worst
    }
}

/// The rows of C being filled, one after another.
struct SparseRows<'a> {
    ptr: &'a mut Vec<usize>,
    col: &'a mut Vec<usize>,
    val: &'a mut Vec<f64>,
}

impl SparseRows<'_> {
    /// Appends one row's entries (λ index, coefficient).
    fn push(&mut self, entries: impl IntoIterator<Item = (usize, f64)>) {
        for (l, v) in entries {
            self.col.push(l);
            self.val.push(v);
        }
        self.ptr.push(self.col.len());
    }
}
