//! A dense primal–dual interior-point method for the force problem's small cone
//! programs: min cᵀx subject to A x + s = b, s in a product of one nonnegative
//! orthant and second-order cones (the standard form clarabel takes, with no
//! quadratic cost).
//!
//! The problems have a few dozen rows and about ten variables, so the Newton
//! system is reduced to the normal equations (Aᵀ W⁻² A) Δx = r with the
//! Nesterov–Todd scaling W of the current iterate and solved by a dense Cholesky
//! factorisation of that n × n matrix; the steps are Mehrotra's
//! predictor–corrector (Vandenberghe, "The CVXOPT linear and quadratic cone
//! program solvers", 2010, §§ 3, 6, 8). Every buffer is sized once for the
//! problem's structure, so a solve allocates nothing.
//!
//! The method is not a homogeneous self-dual embedding: it certifies optimality
//! only (a primal point and a dual point, both strictly inside their cones, with
//! small residuals and duality gap: weak duality bounds the distance to the
//! optimum). Each combined direction is refined once against the unscaled
//! linear equations, which keeps the residuals at rounding level to gaps of
//! 1e-13. Where it does not get there — an infeasible problem, an iteration
//! limit, a stalled step — it says so, and clarabel decides.

// The kernels index several slices of one length in step: index loops read as
// the formulas do. Negated comparisons make NaN fail.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

/// Stopping tolerances of the dense method (tighter than clarabel's defaults:
/// the margin objective is flat in λ near its optimum, so λ is fixed to 1e-6 N
/// only by a gap well below that).
#[derive(Debug, Clone, Copy)]
pub(super) struct Tolerances {
    /// ‖A x + s − b‖∞ and ‖Aᵀz + c‖∞, relative to 1 + ‖b‖∞ and 1 + ‖c‖∞.
    pub feas: f64,
    /// Absolute duality gap sᵀz.
    pub gap_abs: f64,
    /// Duality gap relative to the smaller of |cᵀx|, |bᵀz|.
    pub gap_rel: f64,
    /// Iteration limit.
    pub max_iter: u32,
    /// Where the method cannot go on (iteration limit, a step that leaves a
    /// cone, a singular normal matrix), an iterate meeting `feas` with a gap
    /// below `stall_gap` (absolute or relative) is still accepted.
    pub stall_gap: f64,
}

/// Tolerances of the fast path.
pub(super) const TOLERANCES: Tolerances = Tolerances {
    feas: 1e-12,
    gap_abs: 1e-13,
    gap_rel: 1e-13,
    max_iter: 40,
    stall_gap: 1e-12,
};

/// Refinement steps of each normal-equation solve.
const REFINE_STEPS: usize = 2;

/// Refinement steps of the combined direction against the unscaled equations.
const KKT_REFINE_STEPS: usize = 1;

/// The direction is refined only where it leaves a residual of the linear
/// equations above this fraction of the feasibility tolerance: below it the
/// step changes the residuals by less than a thousandth of what the stopping
/// test accepts.
const REFINE_BELOW: f64 = 1e-3;

/// Outcome of a dense solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum IpmStatus {
    /// A certified optimum: primal and dual points strictly inside their cones
    /// meeting the tolerances.
    Optimal,
    /// No certificate: the iteration limit, a stalled step, a singular
    /// normal matrix or a non-finite value. The caller asks clarabel.
    NotCertified,
}

/// The dense interior-point method's buffers for one problem structure.
pub(super) struct DenseIpm {
    /// Rows and columns of A.
    m: usize,
    n: usize,
    /// Rows of the nonnegative orthant (the first rows).
    nonneg: usize,
    /// (first row, length) of each second-order cone.
    soc: Vec<(usize, usize)>,
    /// A, column-major (m × n).
    pub a: Vec<f64>,
    /// The iterate.
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub z: Vec<f64>,
    /// Scaling: the orthant's W = diag(sqrt(s/z)); each cone's η (at its first row)
    /// and v (its rows), W = η (2 v vᵀ − J).
    wd: Vec<f64>,
    eta: Vec<f64>,
    wbar: Vec<f64>,
    /// λ = W z = W⁻¹ s.
    lam: Vec<f64>,
    /// B = W⁻¹ A (m × n, column-major), H = BᵀB (n × n, its Cholesky factor in
    /// the lower triangle after factorisation).
    bm: Vec<f64>,
    h: Vec<f64>,
    /// Residuals: A x + s − b (m), Aᵀz + c (n).
    rp: Vec<f64>,
    rd: Vec<f64>,
    /// Directions: Δx, scaled Δz̃ = W Δz and Δs̃ = W⁻¹ Δs; the affine ones.
    dx: Vec<f64>,
    dzt: Vec<f64>,
    dst: Vec<f64>,
    dzt_a: Vec<f64>,
    dst_a: Vec<f64>,
    /// The combined direction unscaled (Δs = W Δs̃, Δz = W⁻¹ Δz̃), the residuals
    /// of the linearised equations it leaves (A Δx + Δs + rp, AᵀΔz + rd), and a
    /// copy of the direction while it is refined.
    ds: Vec<f64>,
    dz: Vec<f64>,
    ep: Vec<f64>,
    ed: Vec<f64>,
    save_dx: Vec<f64>,
    save_dzt: Vec<f64>,
    save_dst: Vec<f64>,
    /// Work vectors (m, m, n).
    t1: Vec<f64>,
    t2: Vec<f64>,
    tn: Vec<f64>,
    rn: Vec<f64>,
    /// Iterations of the last solve.
    pub iterations: u32,
}

impl DenseIpm {
    /// Buffers for m rows (the first `nonneg` of them the orthant, then the cones
    /// of `soc_lens` in order) and n variables.
    pub fn new(m: usize, n: usize, nonneg: usize, soc_lens: &[usize]) -> Self {
        let soc = cone_rows(m, nonneg, soc_lens);
        let v = |k: usize| vec![0.0; k];
        DenseIpm {
            m,
            n,
            nonneg,
            soc,
            a: v(m * n),
            x: v(n),
            s: v(m),
            z: v(m),
            wd: v(nonneg),
            eta: v(m),
            wbar: v(m),
            lam: v(m),
            bm: v(m * n),
            h: v(n * n),
            rp: v(m),
            rd: v(n),
            dx: v(n),
            dzt: v(m),
            dst: v(m),
            dzt_a: v(m),
            dst_a: v(m),
            ds: v(m),
            dz: v(m),
            ep: v(m),
            ed: v(n),
            save_dx: v(n),
            save_dzt: v(m),
            save_dst: v(m),
            t1: v(m),
            t2: v(m),
            tn: v(n),
            rn: v(n),
            iterations: 0,
        }
    }

    /// The cones' degree (orthant rows plus one per second-order cone).
    fn degree(&self) -> f64 {
        (self.nonneg + self.soc.len()) as f64
    }

    /// Solves min cᵀx s.t. A x + s = b, s ∈ K for the A in `self.a`, from the
    /// standard cold start.
    pub fn solve(&mut self, b: &[f64], c: &[f64], tol: &Tolerances) -> IpmStatus {
        debug_assert!(b.len() == self.m && c.len() == self.n);
        self.iterations = 0;
        if !self.start(b, c) {
            return IpmStatus::NotCertified;
        }
        let nu = self.degree();
        let bnorm = 1.0 + amax(b);
        let cnorm = 1.0 + amax(c);
        loop {
            self.residuals(b, c);
            let pres = amax(&self.rp) / bnorm;
            let dres = amax(&self.rd) / cnorm;
            let gap = dot(&self.s, &self.z);
            let pcost = dot(c, &self.x);
            let dcost = -dot(b, &self.z);
            if !(pres.is_finite() && dres.is_finite() && gap.is_finite()) {
                return IpmStatus::NotCertified;
            }
            let rel = gap / pcost.abs().min(dcost.abs()).max(1e-300);
            let feasible = pres <= tol.feas && dres <= tol.feas;
            if feasible && (gap <= tol.gap_abs || rel <= tol.gap_rel) {
                return IpmStatus::Optimal;
            }
            // What to answer if this iterate is the last.
            let stalled = if feasible && (gap <= tol.stall_gap || rel <= tol.stall_gap) {
                IpmStatus::Optimal
            } else {
                IpmStatus::NotCertified
            };
            if self.iterations >= tol.max_iter {
                return stalled;
            }
            self.iterations += 1;
            if !self.scaling() || !self.factor() {
                return stalled;
            }
            let mu = gap / nu;
            // Affine direction: λ∘(Δs̃ + Δz̃) = −λ∘λ, so d = −λ.
            for k in 0..self.m {
                self.t1[k] = -self.lam[k];
            }
            self.newton();
            self.dst_a.copy_from_slice(&self.dst);
            self.dzt_a.copy_from_slice(&self.dzt);
            let alpha_a = self
                .max_step(&self.dst_a)
                .min(self.max_step(&self.dzt_a))
                .min(1.0);
            // σ from the gap the affine step would leave (on λ: sᵀz = λᵀλ).
            let mut gap_a = 0.0;
            for k in 0..self.m {
                gap_a += (self.lam[k] + alpha_a * self.dst_a[k])
                    * (self.lam[k] + alpha_a * self.dzt_a[k]);
            }
            let sigma = (gap_a / gap).clamp(0.0, 1.0).powi(3);
            // Combined direction: λ∘(Δs̃ + Δz̃) = −λ∘λ − Δs̃ₐ∘Δz̃ₐ + σμe.
            self.jordan_rhs(sigma * mu);
            self.newton();
            self.unscale_direction();
            for _ in 0..KKT_REFINE_STEPS {
                if !self.refine_direction(tol.feas * REFINE_BELOW, bnorm, cnorm) {
                    break;
                }
            }
            let alpha = (0.99 * self.max_step(&self.dst).min(self.max_step(&self.dzt))).min(1.0);
            if !(alpha > 1e-10) {
                return stalled;
            }
            for k in 0..self.m {
                self.s[k] += alpha * self.ds[k];
                self.z[k] += alpha * self.dz[k];
            }
            for j in 0..self.n {
                self.x[j] += alpha * self.dx[j];
            }
        }
    }

    /// The cold start: x minimising ‖A x − b‖, s = b − A x; z minimising ‖z‖
    /// with Aᵀz + c = 0; each shifted into its cone's interior.
    fn start(&mut self, b: &[f64], c: &[f64]) -> bool {
        let (m, n) = (self.m, self.n);
        // H = AᵀA.
        self.bm.copy_from_slice(&self.a);
        if !self.gram_factor() {
            return false;
        }
        // x = (AᵀA)⁻¹ Aᵀ b.
        for j in 0..n {
            self.x[j] = dot(&self.a[j * m..(j + 1) * m], b);
        }
        chol_solve(&self.h, n, &mut self.x);
        self.s.copy_from_slice(b);
        for j in 0..n {
            let xj = self.x[j];
            let col = &self.a[j * m..(j + 1) * m];
            for i in 0..m {
                self.s[i] -= col[i] * xj;
            }
        }
        // z = −A (AᵀA)⁻¹ c.
        self.tn.copy_from_slice(c);
        chol_solve(&self.h, n, &mut self.tn);
        self.z.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            let tj = self.tn[j];
            let col = &self.a[j * m..(j + 1) * m];
            for i in 0..m {
                self.z[i] -= col[i] * tj;
            }
        }
        let shift_s = self.interior_shift(true);
        let shift_z = self.interior_shift(false);
        self.add_identity(true, shift_s);
        self.add_identity(false, shift_z);
        true
    }

    /// How much of the identity e must be added to s (or z) to reach the cone's
    /// interior: 0 if it is strictly inside, else 1 + the smallest α with
    /// v + αe ∈ K.
    fn interior_shift(&self, primal: bool) -> f64 {
        let v = if primal { &self.s } else { &self.z };
        let mut alpha = f64::NEG_INFINITY;
        for &x in &v[..self.nonneg] {
            alpha = alpha.max(-x);
        }
        for &(r, len) in &self.soc {
            alpha = alpha.max(norm(&v[r + 1..r + len]) - v[r]);
        }
        if alpha < 0.0 {
            0.0
        } else {
            1.0 + alpha
        }
    }

    fn add_identity(&mut self, primal: bool, alpha: f64) {
        let v = if primal { &mut self.s } else { &mut self.z };
        for x in &mut v[..self.nonneg] {
            *x += alpha;
        }
        for &(r, _) in &self.soc {
            v[r] += alpha;
        }
    }

    /// rp = A x + s − b, rd = Aᵀz + c.
    fn residuals(&mut self, b: &[f64], c: &[f64]) {
        let m = self.m;
        for i in 0..m {
            self.rp[i] = self.s[i] - b[i];
        }
        for j in 0..self.n {
            let col = &self.a[j * m..(j + 1) * m];
            let xj = self.x[j];
            for i in 0..m {
                self.rp[i] += col[i] * xj;
            }
            self.rd[j] = dot(col, &self.z) + c[j];
        }
    }

    /// The Nesterov–Todd scaling of (s, z) and λ = W z. `false` if either is
    /// not strictly inside its cone.
    fn scaling(&mut self) -> bool {
        for k in 0..self.nonneg {
            let (s, z) = (self.s[k], self.z[k]);
            if !(s > 0.0 && z > 0.0) {
                return false;
            }
            self.wd[k] = (s / z).sqrt();
            self.lam[k] = (s * z).sqrt();
        }
        for &(r, len) in &self.soc {
            let s = &self.s[r..r + len];
            let z = &self.z[r..r + len];
            let sn = soc_jnorm(s);
            let zn = soc_jnorm(z);
            if !(sn > 0.0 && zn > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
                return false;
            }
            // s̄ = s/‖s‖_J, z̄ = z/‖z‖_J, γ = sqrt((1 + s̄ᵀz̄)/2),
            // w̄ = (s̄ + J z̄)/(2γ), η = sqrt(‖s‖_J/‖z‖_J) (Vandenberghe § 8).
            let mut sz = 0.0;
            for k in 0..len {
                sz += s[k] * z[k];
            }
            let gamma = ((1.0 + sz / (sn * zn)) / 2.0).sqrt();
            // W = η (2 v vᵀ − J), v = (w̄ + e)/sqrt(2 (w̄₀ + 1)) (W² = η² (2 w̄ w̄ᵀ − J)).
            let w = &mut self.wbar[r..r + len];
            let w0 = (s[0] / sn + z[0] / zn) / (2.0 * gamma);
            let scale = 1.0 / (2.0 * (w0 + 1.0)).sqrt();
            w[0] = (w0 + 1.0) * scale;
            for k in 1..len {
                w[k] = (s[k] / sn - z[k] / zn) / (2.0 * gamma) * scale;
            }
            let eta = (sn / zn).sqrt();
            self.eta[r] = eta;
            // λ = W z = η (2 (vᵀz) v − J z).
            let mut wz = 0.0;
            for k in 0..len {
                wz += w[k] * z[k];
            }
            let lam = &mut self.lam[r..r + len];
            lam[0] = eta * (2.0 * wz * w[0] - z[0]);
            for k in 1..len {
                lam[k] = eta * (2.0 * wz * w[k] + z[k]);
            }
        }
        true
    }

    /// B = W⁻¹ A and the Cholesky factor of H = BᵀB.
    fn factor(&mut self) -> bool {
        let m = self.m;
        for j in 0..self.n {
            apply_scaling(
                &self.wd,
                &self.soc,
                &self.eta,
                &self.wbar,
                true,
                &self.a[j * m..(j + 1) * m],
                &mut self.bm[j * m..(j + 1) * m],
            );
        }
        self.gram_factor()
    }

    /// H = BᵀB and its Cholesky factor; where H is not numerically positive
    /// definite (a direction no constraint limits), H shifted by 1e-13 of its
    /// largest diagonal. The refinement of each solve is against BᵀB itself.
    fn gram_factor(&mut self) -> bool {
        for shift in [0.0, 1e-13] {
            let (m, n) = (self.m, self.n);
            let mut dmax = 0.0_f64;
            for j in 0..n {
                let cj = &self.bm[j * m..(j + 1) * m];
                for i in j..n {
                    let ci = &self.bm[i * m..(i + 1) * m];
                    self.h[j * n + i] = dot(ci, cj);
                }
                dmax = dmax.max(self.h[j * n + j]);
            }
            for j in 0..n {
                self.h[j * n + j] += shift * dmax;
            }
            if chol_factor(&mut self.h, n) {
                return true;
            }
        }
        false
    }

    /// The Newton direction for the scaled complementarity right-hand side d
    /// (in `t1`): Δx, Δz̃ = B Δx + W⁻¹ rp + d, Δs̃ = d − Δz̃, from
    /// H Δx = −rd − Bᵀ(W⁻¹ rp + d).
    fn newton(&mut self) {
        let (m, n) = (self.m, self.n);
        // t2 = W⁻¹ rp; then t2 += d.
        let d = std::mem::take(&mut self.t1);
        apply_scaling(
            &self.wd,
            &self.soc,
            &self.eta,
            &self.wbar,
            true,
            &self.rp,
            &mut self.t2,
        );
        for i in 0..m {
            self.t2[i] += d[i];
        }
        for j in 0..n {
            self.tn[j] = -self.rd[j] - dot(&self.bm[j * m..(j + 1) * m], &self.t2);
        }
        self.dx.copy_from_slice(&self.tn);
        chol_solve(&self.h, n, &mut self.dx);
        // Iterative refinement against BᵀB itself (H is ill-conditioned near the
        // optimum, and carries a shift): rhs − Bᵀ(B Δx), solved again.
        for _ in 0..REFINE_STEPS {
            self.dzt.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..n {
                let xj = self.dx[j];
                let col = &self.bm[j * m..(j + 1) * m];
                for i in 0..m {
                    self.dzt[i] += col[i] * xj;
                }
            }
            for j in 0..n {
                self.rn[j] = self.tn[j] - dot(&self.bm[j * m..(j + 1) * m], &self.dzt);
            }
            chol_solve(&self.h, n, &mut self.rn);
            for j in 0..n {
                self.dx[j] += self.rn[j];
            }
        }
        self.dzt.copy_from_slice(&self.t2);
        for j in 0..n {
            let xj = self.dx[j];
            let col = &self.bm[j * m..(j + 1) * m];
            for i in 0..m {
                self.dzt[i] += col[i] * xj;
            }
        }
        for i in 0..m {
            self.dst[i] = d[i] - self.dzt[i];
        }
        self.t1 = d;
    }

    /// Δs = W Δs̃ and Δz = W⁻¹ Δz̃ into `ds`, `dz`.
    fn unscale_direction(&mut self) {
        apply_scaling(
            &self.wd,
            &self.soc,
            &self.eta,
            &self.wbar,
            false,
            &self.dst,
            &mut self.ds,
        );
        apply_scaling(
            &self.wd,
            &self.soc,
            &self.eta,
            &self.wbar,
            true,
            &self.dzt,
            &mut self.dz,
        );
    }

    /// One step of iterative refinement of the combined direction against the
    /// unscaled linear equations A Δx + Δs = −rp and AᵀΔz = −rd: their residuals
    /// are solved for with the same factorisation (a zero complementarity
    /// right-hand side) and the correction added; `false` (and no step) where
    /// both residuals are already at most `below` relative to 1 + ‖b‖∞ and
    /// 1 + ‖c‖∞. The normal equations lose
    /// accuracy as the scaling grows ill-conditioned near the optimum; this keeps
    /// the residuals falling to the end.
    fn refine_direction(&mut self, below: f64, bnorm: f64, cnorm: f64) -> bool {
        let (m, n) = (self.m, self.n);
        for i in 0..m {
            self.ep[i] = self.ds[i] + self.rp[i];
        }
        for j in 0..n {
            let col = &self.a[j * m..(j + 1) * m];
            let xj = self.dx[j];
            for i in 0..m {
                self.ep[i] += col[i] * xj;
            }
            self.ed[j] = dot(col, &self.dz) + self.rd[j];
        }
        if amax(&self.ep) <= below * bnorm && amax(&self.ed) <= below * cnorm {
            return false;
        }
        self.save_dx.copy_from_slice(&self.dx);
        self.save_dzt.copy_from_slice(&self.dzt);
        self.save_dst.copy_from_slice(&self.dst);
        std::mem::swap(&mut self.rp, &mut self.ep);
        std::mem::swap(&mut self.rd, &mut self.ed);
        self.t1.iter_mut().for_each(|v| *v = 0.0);
        self.newton();
        std::mem::swap(&mut self.rp, &mut self.ep);
        std::mem::swap(&mut self.rd, &mut self.ed);
        for j in 0..n {
            self.dx[j] += self.save_dx[j];
        }
        for i in 0..m {
            self.dzt[i] += self.save_dzt[i];
            self.dst[i] += self.save_dst[i];
        }
        self.unscale_direction();
        true
    }

    /// t1 = λ \ (−λ∘λ − Δs̃ₐ∘Δz̃ₐ + σμ e): the combined step's scaled right-hand side.
    fn jordan_rhs(&mut self, sigma_mu: f64) {
        for k in 0..self.nonneg {
            let r = -self.lam[k] * self.lam[k] - self.dst_a[k] * self.dzt_a[k] + sigma_mu;
            self.t1[k] = r / self.lam[k];
        }
        for &(r0, len) in &self.soc {
            let l = &self.lam[r0..r0 + len];
            let (a, bz) = (&self.dst_a[r0..r0 + len], &self.dzt_a[r0..r0 + len]);
            // v = −λ∘λ − a∘b + σμe (u∘v = (uᵀv, u₀v₁ + v₀u₁)).
            let v = &mut self.t2[r0..r0 + len];
            v[0] = -dot(l, l) - dot(a, bz) + sigma_mu;
            for k in 1..len {
                v[k] = -2.0 * l[0] * l[k] - (a[0] * bz[k] + bz[0] * a[k]);
            }
            // x = λ \ v: x₀ = (λ₀v₀ − λ₁ᵀv₁)/det λ, x₁ = (v₁ − x₀λ₁)/λ₀.
            let det = soc_det(l);
            let mut l1v1 = 0.0;
            for k in 1..len {
                l1v1 += l[k] * v[k];
            }
            let x0 = (l[0] * v[0] - l1v1) / det;
            let out = &mut self.t1[r0..r0 + len];
            out[0] = x0;
            for k in 1..len {
                out[k] = (v[k] - x0 * l[k]) / l[0];
            }
        }
    }

    /// Largest α ≤ ∞ with λ + α d in the cones (λ strictly inside).
    fn max_step(&self, d: &[f64]) -> f64 {
        let mut alpha = f64::INFINITY;
        for k in 0..self.nonneg {
            if d[k] < 0.0 {
                alpha = alpha.min(-self.lam[k] / d[k]);
            }
        }
        for &(r, len) in &self.soc {
            let u = &self.lam[r..r + len];
            let v = &d[r..r + len];
            // det(u + αv) = c + 2bα + aα²: a = det v, b = uᵀJv, c = det u > 0.
            let c = soc_det(u);
            let mut b = u[0] * v[0];
            let mut vv = 0.0;
            for k in 1..len {
                b -= u[k] * v[k];
                vv += v[k] * v[k];
            }
            let a = v[0] * v[0] - vv;
            if a >= 0.0 && b >= 0.0 && v[0] >= 0.0 {
                continue;
            }
            let disc = b * b - a * c;
            if a > 0.0 && (disc < 0.0 || b >= 0.0) {
                // Both roots complex or negative: the line stays inside.
                continue;
            }
            let root = c / (disc.max(0.0).sqrt() - b);
            if root > 0.0 {
                alpha = alpha.min(root);
            }
        }
        alpha
    }
}

/// out = W v (`inverse`: W⁻¹ v), cone by cone.
fn apply_scaling(
    wd: &[f64],
    soc: &[(usize, usize)],
    eta: &[f64],
    wbar: &[f64],
    inverse: bool,
    v: &[f64],
    out: &mut [f64],
) {
    for k in 0..wd.len() {
        out[k] = if inverse { v[k] / wd[k] } else { v[k] * wd[k] };
    }
    for &(r, len) in soc {
        let w = &wbar[r..r + len];
        let vi = &v[r..r + len];
        let o = &mut out[r..r + len];
        if inverse {
            // W⁻¹ = (2 J v vᵀ J − J)/η.
            let mut jw_v = w[0] * vi[0];
            for k in 1..len {
                jw_v -= w[k] * vi[k];
            }
            let e = 1.0 / eta[r];
            o[0] = e * (2.0 * jw_v * w[0] - vi[0]);
            for k in 1..len {
                o[k] = e * (-2.0 * jw_v * w[k] + vi[k]);
            }
        } else {
            // W = η (2 v vᵀ − J).
            let mut wv = 0.0;
            for k in 0..len {
                wv += w[k] * vi[k];
            }
            let e = eta[r];
            o[0] = e * (2.0 * wv * w[0] - vi[0]);
            for k in 1..len {
                o[k] = e * (2.0 * wv * w[k] + vi[k]);
            }
        }
    }
}

/// In-place Cholesky factorisation of the n × n symmetric matrix whose lower
/// triangle is in `h` (column-major); `false` if it is not numerically positive
/// definite.
fn chol_factor(h: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = h[j * n + j];
        for k in 0..j {
            d -= h[k * n + j] * h[k * n + j];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        h[j * n + j] = d;
        for i in j + 1..n {
            let mut v = h[j * n + i];
            for k in 0..j {
                v -= h[k * n + i] * h[k * n + j];
            }
            h[j * n + i] = v / d;
        }
    }
    true
}

/// Solves L Lᵀ x = r in place with the factor of [`chol_factor`].
fn chol_solve(l: &[f64], n: usize, r: &mut [f64]) {
    for j in 0..n {
        let v = r[j] / l[j * n + j];
        r[j] = v;
        for i in j + 1..n {
            r[i] -= l[j * n + i] * v;
        }
    }
    for j in (0..n).rev() {
        let mut v = r[j];
        for i in j + 1..n {
            v -= l[j * n + i] * r[i];
        }
        r[j] = v / l[j * n + j];
    }
}

/// The (first row, length) of each second-order cone of m rows whose first
/// `nonneg` rows are the orthant and the rest the cones of `soc_lens` in order.
pub(super) fn cone_rows(m: usize, nonneg: usize, soc_lens: &[usize]) -> Vec<(usize, usize)> {
    let mut soc = Vec::with_capacity(soc_lens.len());
    let mut r = nonneg;
    for &len in soc_lens {
        soc.push((r, len));
        r += len;
    }
    debug_assert_eq!(r, m, "the cones cover the rows");
    soc
}

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(super) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

pub(super) fn amax(a: &[f64]) -> f64 {
    a.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// det u = u₀² − ‖u₁‖², as (u₀ − ‖u₁‖)(u₀ + ‖u₁‖) (no cancellation near the
/// boundary beyond that of the first factor).
fn soc_det(u: &[f64]) -> f64 {
    let t = norm(&u[1..]);
    (u[0] - t) * (u[0] + t)
}

/// ‖u‖_J = sqrt(det u), 0 outside the cone.
fn soc_jnorm(u: &[f64]) -> f64 {
    soc_det(u).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// max t s.t. ‖x‖ ≤ 1 − t, t ≥ 0 (x ∈ R²): the optimum is x = 0, t = 1.
    #[test]
    fn solves_a_small_cone_program() {
        // Rows: t ≥ 0 (nonneg), then (1 − t, x) in the SOC.
        let (m, n) = (4, 3);
        let mut ipm = DenseIpm::new(m, n, 1, &[3]);
        // Columns x₁, x₂, t; slack s = b − A x.
        let a_rows = [
            [0.0, 0.0, -1.0], // s₀ = t
            [0.0, 0.0, 1.0],  // s₁ = 1 − t
            [-1.0, 0.0, 0.0], // s₂ = x₁
            [0.0, -1.0, 0.0], // s₃ = x₂
        ];
        for i in 0..m {
            for j in 0..n {
                ipm.a[j * m + i] = a_rows[i][j];
            }
        }
        let b = [0.0, 1.0, 0.0, 0.0];
        let c = [0.0, 0.0, -1.0];
        assert_eq!(ipm.solve(&b, &c, &TOLERANCES), IpmStatus::Optimal);
        assert!((ipm.x[2] - 1.0).abs() < 1e-9, "{:?}", ipm.x);
        assert!(ipm.x[0].abs() < 1e-9 && ipm.x[1].abs() < 1e-9);
    }

    /// t ≥ 0 and t ≤ −1 (infeasible): no certificate of optimality.
    #[test]
    fn an_infeasible_program_is_not_certified() {
        let mut ipm = DenseIpm::new(2, 1, 2, &[]);
        ipm.a.copy_from_slice(&[-1.0, 1.0]);
        let status = ipm.solve(&[0.0, -1.0], &[1.0], &TOLERANCES);
        assert_eq!(status, IpmStatus::NotCertified);
    }
}
