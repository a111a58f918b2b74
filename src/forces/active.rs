//! A warm active-set Newton method for the force problem's cone programs
//! (min cᵀx subject to A x + s = b, s in one nonnegative orthant and
//! second-order cones, the form of [`super::ipm`]).
//!
//! From the previous optimum it takes which constraints were active — an
//! orthant row at zero, a second-order cone with s on its boundary (s ≠ 0), a
//! cone with s at its apex (s = 0; the margin objective's limiting contact
//! without tangential force) — and solves the optimality conditions of those
//! constraints by a damped Newton method (each step halved until the largest
//! scaled residual falls): Aᵀz + c = 0 with z free on the rows held at
//! zero (sᵢ = 0: the active orthant rows and the apex cones' rows) and
//! zⱼ = βⱼ φⱼ, φⱼ = (1, −uⱼ), uⱼ = s̄ⱼ/‖s̄ⱼ‖ on the boundary cones (sⱼ = (sⱼ₀, s̄ⱼ))
//! with sⱼ₀ − ‖s̄ⱼ‖ = 0, s = b − A x. The system is square and symmetric,
//!
//! ```text
//! [ Σ βⱼ/‖s̄ⱼ‖ Āⱼᵀ(I − uⱼuⱼᵀ)Āⱼ   aᵢ   gⱼ ] [Δx ]   [ −(Aᵀz + c)   ]
//! [  aᵢᵀ                          0    0  ] [Δzᵢ] = [  sᵢ          ]
//! [  gⱼᵀ                          0    0  ] [Δβⱼ]   [ sⱼ₀ − ‖s̄ⱼ‖   ]
//! ```
//!
//! (aᵢ a row of A, Āⱼ the cone's rows after its first, gⱼ = Aⱼᵀφⱼ), solved
//! densely by LU with partial pivoting. The boundary is written as
//! sⱼ₀ = ‖s̄ⱼ‖, whose gradient φⱼ has unit size at every boundary point, rather
//! than as ½ sⱼᵀJ̄sⱼ = 0 (J̄ = diag(1, −1, …, −1)), whose gradient J̄sⱼ shrinks
//! with sⱼ: near a cone's apex the quadratic form's Newton steps overshoot, and
//! the damping then crawls.
//! The factors are kept for chord steps (the same matrix, F at the new point),
//! within a solve and into the next one while the active constraints are the
//! same, as long as each step cuts the residual by at least [`CHORD_RATE`];
//! otherwise the matrix is factorised afresh at the current point.
//! Where Newton's method from the warm point does not converge (a warm point
//! far from the root), it follows the path F(x) = (1 − θ) F(x₀) of the
//! conditions F from the warm point x₀ (θ = 0) to the root (θ = 1) in steps of
//! θ, halved where a step's Newton iteration does not converge.
//! A point is answered only with a primal–dual certificate: s = b − A x in
//! every cone, z in every dual cone, ‖Aᵀz + c‖ and the duality gap sᵀz within
//! the tolerances of the interior-point method (which weak duality turns into a
//! bound on the distance to the optimum). Where that fails it drops the
//! constraints whose multipliers came out negative, adds those s violates, and
//! tries again a few times; then it says so, and the interior-point method
//! decides (and its optimum warms the method for the next solve).

// Index loops read as the formulas do; negated comparisons make NaN fail.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use super::ipm::{amax, cone_rows, dot, norm, Tolerances};

/// Newton steps (factorisations) per call of `ActiveSet::newton` (one θ of
/// the path).
const MAX_NEWTON: u32 = 12;
/// Steps per call of `ActiveSet::newton`, chord steps included.
const MAX_STEPS: u32 = 24;
/// A chord step (the factors of an earlier point) is kept where it multiplies
/// the residual by at most this.
const CHORD_RATE: f64 = 0.25;
/// Smallest fraction of a Newton step the damping tries.
const MIN_STEP: f64 = 1.0 / 16.0;
/// The residual at which Newton's method from the warm point has converged;
/// above it the method follows the path from the warm point instead.
const CONVERGED: f64 = 1e-13;
/// The residual to which each intermediate point of the path is solved.
const PATH_TOL: f64 = 1e-9;
/// Smallest step of θ along the path.
const MIN_PATH_STEP: f64 = 1.0 / 4.0;
/// Newton steps (factorisations) per solve after which the path is given up.
const MAX_PATH_NEWTON: u32 = 30;
/// Active sets tried per solve.
const MAX_ROUNDS: u32 = 4;

/// The method's warm state and buffers for one problem structure.
pub(super) struct ActiveSet {
    m: usize,
    n: usize,
    nonneg: usize,
    /// (first row, length) of each second-order cone.
    soc: Vec<(usize, usize)>,
    /// Whether the state below comes from an optimum of this structure.
    warm: bool,
    /// The point: x, the multipliers of the rows held at zero (active orthant
    /// rows, the rows of cones at their apex; by row) and the boundary cones'
    /// β (zⱼ₀; see the module's system).
    pub x: Vec<f64>,
    zr: Vec<f64>,
    beta: Vec<f64>,
    /// Active orthant rows, and each cone's state.
    act_r: Vec<bool>,
    mode: Vec<Mode>,
    /// Work: s = b − A x, z, the rows held at zero, the boundary cones, the
    /// KKT matrix (column-major, at most N × N) and right-hand side, gⱼ (n
    /// per cone).
    s: Vec<f64>,
    z: Vec<f64>,
    rows: Vec<usize>,
    cones: Vec<usize>,
    /// Every row of the active constraints (the held rows and the boundary
    /// cones' rows), ascending: the rows where z can be nonzero and the only
    /// ones of s that F reads.
    live: Vec<usize>,
    /// Aᵀz.
    atz: Vec<f64>,
    kkt: Vec<f64>,
    rhs: Vec<f64>,
    g: Vec<f64>,
    /// Āⱼᵀuⱼ of one boundary cone.
    ua: Vec<f64>,
    /// The active conditions F at the current point and at the round's start
    /// (the Newton system's order: stationarity, held rows, boundary cones).
    f: Vec<f64>,
    f0: Vec<f64>,
    /// A point to go back to.
    x_save: Vec<f64>,
    /// A row-major (m × n).
    at: Vec<f64>,
    zr_save: Vec<f64>,
    beta_save: Vec<f64>,
    /// The point, s, z and F before the current Newton step.
    step_start: StepStart,
    /// Row interchanges of the factorised `kkt`; whether `kkt` holds factors,
    /// and the active rows and cones they are of.
    piv: Vec<usize>,
    factored: bool,
    factored_rows: Vec<usize>,
    factored_cones: Vec<usize>,
    /// Steps (Newton and chord) and factorisations of the last solve.
    pub iterations: u32,
    factorizations: u32,
}

impl ActiveSet {
    /// Buffers for m rows (the first `nonneg` the orthant, then the cones of
    /// `soc_lens`) and n variables; cold.
    pub fn new(m: usize, n: usize, nonneg: usize, soc_lens: &[usize]) -> Self {
        let soc = cone_rows(m, nonneg, soc_lens);
        let nc = soc.len();
        let big = n + m;
        ActiveSet {
            m,
            n,
            nonneg,
            soc,
            warm: false,
            x: vec![0.0; n],
            zr: vec![0.0; m],
            beta: vec![0.0; nc],
            act_r: vec![false; nonneg],
            mode: vec![Mode::Inactive; nc],
            s: vec![0.0; m],
            z: vec![0.0; m],
            rows: Vec::with_capacity(m),
            cones: Vec::with_capacity(nc),
            live: Vec::with_capacity(m),
            atz: vec![0.0; n],
            kkt: vec![0.0; big * big],
            rhs: vec![0.0; big],
            g: vec![0.0; n * nc],
            ua: vec![0.0; n],
            f: vec![0.0; big],
            f0: vec![0.0; big],
            x_save: vec![0.0; n],
            at: vec![0.0; m * n],
            zr_save: vec![0.0; m],
            beta_save: vec![0.0; nc],
            step_start: StepStart {
                x: vec![0.0; n],
                zr: vec![0.0; m],
                beta: vec![0.0; nc],
                s: vec![0.0; m],
                z: vec![0.0; m],
                f: vec![0.0; big],
            },
            piv: vec![0; big],
            factored: false,
            factored_rows: Vec::with_capacity(m),
            factored_cones: Vec::with_capacity(nc),
            iterations: 0,
            factorizations: 0,
        }
    }

    /// Takes the active set and the point from a certified optimum (x, s, z) of
    /// the same structure: a row or cone is active where its z is further from
    /// zero than its s from the cone's boundary (the two differ by orders of
    /// magnitude at a strictly complementary optimum); an active cone whose s
    /// is within 1e-7 (relative) of zero is at its apex. An active cone that is
    /// neither (near its apex with z on the dual cone's boundary) leaves the
    /// method cold.
    pub fn warm_from(&mut self, x: &[f64], s: &[f64], z: &[f64]) {
        self.warm = false;
        if x.iter().chain(s).chain(z).any(|v| !v.is_finite()) {
            return;
        }
        let bs = 1.0 + amax(s);
        self.x.copy_from_slice(x);
        for i in 0..self.nonneg {
            let active = z[i] > s[i].max(0.0) / bs;
            self.act_r[i] = active;
            self.zr[i] = if active { z[i] } else { 0.0 };
        }
        for (j, &(r, len)) in self.soc.iter().enumerate() {
            let (sj, zj) = (&s[r..r + len], &z[r..r + len]);
            let dist = (sj[0] - norm(&sj[1..])).max(0.0) / bs;
            self.beta[j] = 0.0;
            self.mode[j] = if !(zj[0] > dist) {
                Mode::Inactive
            } else if sj[0] <= 1e-7 * bs {
                if !(zj[0] - norm(&zj[1..]) > 1e-9 * zj[0]) {
                    return;
                }
                self.zr[r..r + len].copy_from_slice(zj);
                Mode::Apex
            } else {
                self.beta[j] = zj[0];
                Mode::Boundary
            };
        }
        self.warm = true;
    }

    /// Forgets the warm state.
    pub fn cool(&mut self) {
        self.warm = false;
    }

    /// Solves from the warm state for A (column-major m × n), b and c; `true`
    /// with a certified optimum in `x`. A failed solve leaves the method cold.
    pub fn solve(&mut self, a: &[f64], b: &[f64], c: &[f64], tol: &Tolerances) -> bool {
        self.iterations = 0;
        self.factorizations = 0;
        if !self.warm {
            return false;
        }
        self.warm = false;
        let bnorm = 1.0 + amax(b);
        let cnorm = 1.0 + amax(c);
        let (m, n) = (self.m, self.n);
        for j in 0..n {
            for i in 0..m {
                self.at[i * n + j] = a[j * m + i];
            }
        }
        for _round in 0..MAX_ROUNDS {
            self.collect();
            let res0 = self.residual(b, c, bnorm, cnorm, 1.0);
            if !res0.is_finite() {
                return false;
            }
            let big = self.n + self.rows.len() + self.cones.len();
            self.f0[..big].copy_from_slice(&self.f[..big]);
            self.save_point();
            let Some(res) = self.newton(a, b, c, (bnorm, cnorm), 1.0) else {
                return false;
            };
            if !(res <= CONVERGED) {
                // Newton from the warm point did not get there: follow the path
                // F(x) = (1 − θ) F(x₀) from θ = 0 (the warm point) to θ = 1.
                self.restore_point();
                let (mut theta, mut dt) = (0.0_f64, 0.5_f64);
                while theta < 1.0 && dt >= MIN_PATH_STEP && self.factorizations < MAX_PATH_NEWTON {
                    let next = (theta + dt).min(1.0);
                    let target = if next < 1.0 { PATH_TOL } else { CONVERGED };
                    self.save_point();
                    match self.newton(a, b, c, (bnorm, cnorm), next) {
                        Some(r) if r <= target => theta = next,
                        _ => {
                            self.restore_point();
                            dt *= 0.5;
                        }
                    }
                }
                if theta < 1.0 {
                    return false;
                }
                self.residual(b, c, bnorm, cnorm, 1.0);
            }
            self.full_slack(a, b);
            match self.certify(a, c, tol, bnorm, cnorm) {
                Verdict::Optimal => {
                    self.warm = true;
                    return true;
                }
                Verdict::Fail => return false,
                Verdict::Adjust => {}
            }
        }
        false
    }

    /// Damped Newton steps and chord steps on F(x) = (1 − θ) F₀ (F₀ in `f0`)
    /// until the largest scaled residual is at most [`PATH_TOL`] (θ < 1) or
    /// rounding level (θ = 1), stops falling, or after [`MAX_NEWTON`]
    /// factorisations or [`MAX_STEPS`] steps; the last
    /// residual, `None` on a singular system or a non-finite value. s and z are
    /// left at the last point.
    fn newton(
        &mut self,
        a: &[f64],
        b: &[f64],
        c: &[f64],
        (bnorm, cnorm): (f64, f64),
        theta: f64,
    ) -> Option<f64> {
        let stop = if theta < 1.0 { PATH_TOL } else { CONVERGED };
        let mut res = self.residual(b, c, bnorm, cnorm, theta);
        // Whether `kkt` holds the factors of an earlier point for these active
        // constraints (of this solve or an earlier one: the previous optimum's
        // Jacobian is close to this one's), and how many factorisations this
        // call made.
        let mut factors =
            self.factored && self.factored_rows == self.rows && self.factored_cones == self.cones;
        let mut factorized = 0;
        for _ in 0..MAX_STEPS {
            if !res.is_finite() {
                return None;
            }
            if res <= stop {
                break;
            }
            // At the root's rounding level (θ = 1, the residual at most
            // CONVERGED) a full step that does not help ends the iteration:
            // shorter ones, or a fresh factorisation, would only change the
            // rounding.
            let rounding = theta >= 1.0 && res <= CONVERGED;
            if factors {
                // A chord step: the factors of the earlier point, F at this
                // one. Kept where it cuts the residual by CHORD_RATE (any cut at
                // the rounding level); otherwise a Newton step from here.
                self.solve_direction(theta);
                self.iterations += 1;
                self.keep_step_start();
                self.apply_step(1.0);
                let next = self.residual(b, c, bnorm, cnorm, theta);
                if next <= CHORD_RATE * res || (rounding && next < res) {
                    res = next;
                    continue;
                }
                self.back_to_step_start();
                if rounding {
                    break;
                }
            }
            if factorized == MAX_NEWTON {
                break;
            }
            if !self.factor(a) {
                self.factored = false;
                return None;
            }
            self.factored = true;
            self.factored_rows.clone_from(&self.rows);
            self.factored_cones.clone_from(&self.cones);
            factors = true;
            factorized += 1;
            self.factorizations += 1;
            self.solve_direction(theta);
            self.iterations += 1;
            self.keep_step_start();
            // Damped: the step halved until the residual falls (a full step
            // from a point far from the root can overshoot).
            self.apply_step(1.0);
            let mut step = 1.0;
            let mut next = self.residual(b, c, bnorm, cnorm, theta);
            while !(next < res) && step > MIN_STEP && !rounding {
                self.apply_step(-0.5 * step);
                step *= 0.5;
                next = self.residual(b, c, bnorm, cnorm, theta);
            }
            if !(next < res) {
                // No progress: back to the best point (and its s, z and F).
                self.back_to_step_start();
                break;
            }
            res = next;
        }
        res.is_finite().then_some(res)
    }

    /// Keeps the point (x, the row multipliers, the cones' β) to go back to.
    fn save_point(&mut self) {
        self.x_save.copy_from_slice(&self.x);
        self.zr_save.copy_from_slice(&self.zr);
        self.beta_save.copy_from_slice(&self.beta);
    }

    /// Keeps the point with its s, z and F before a Newton step.
    fn keep_step_start(&mut self) {
        let big = self.n + self.rows.len() + self.cones.len();
        let st = &mut self.step_start;
        st.x.copy_from_slice(&self.x);
        st.zr.copy_from_slice(&self.zr);
        st.beta.copy_from_slice(&self.beta);
        st.s.copy_from_slice(&self.s);
        st.z.copy_from_slice(&self.z);
        st.f[..big].copy_from_slice(&self.f[..big]);
    }

    /// Goes back to the point of the last [`Self::keep_step_start`], with the
    /// s, z and F [`Self::residual`] left there.
    fn back_to_step_start(&mut self) {
        let big = self.n + self.rows.len() + self.cones.len();
        let st = &self.step_start;
        self.x.copy_from_slice(&st.x);
        self.zr.copy_from_slice(&st.zr);
        self.beta.copy_from_slice(&st.beta);
        self.s.copy_from_slice(&st.s);
        self.z.copy_from_slice(&st.z);
        self.f[..big].copy_from_slice(&st.f[..big]);
    }

    /// Goes back to the point of the last [`Self::save_point`].
    fn restore_point(&mut self) {
        self.x.copy_from_slice(&self.x_save);
        self.zr.copy_from_slice(&self.zr_save);
        self.beta.copy_from_slice(&self.beta_save);
    }

    /// The indices of the active rows and cones.
    fn collect(&mut self) {
        self.rows.clear();
        self.cones.clear();
        self.live.clear();
        for i in 0..self.nonneg {
            if self.act_r[i] {
                self.rows.push(i);
                self.live.push(i);
            }
        }
        for (j, &(r, len)) in self.soc.iter().enumerate() {
            match self.mode[j] {
                Mode::Boundary => self.cones.push(j),
                Mode::Apex => self.rows.extend(r..r + len),
                Mode::Inactive => continue,
            }
            self.live.extend(r..r + len);
        }
    }

    /// s = b − A x on every row (the residual computes it on the live rows
    /// only).
    fn full_slack(&mut self, a: &[f64], b: &[f64]) {
        let m = self.m;
        self.s.copy_from_slice(b);
        for (j, &xj) in self.x.iter().enumerate() {
            for (si, &aij) in self.s.iter_mut().zip(&a[j * m..(j + 1) * m]) {
                *si -= aij * xj;
            }
        }
    }

    /// s = b − A x on the live rows, z from the multipliers, the active
    /// conditions F in `f` (−(Aᵀz + c), the held rows' sᵢ, the boundary cones'
    /// sⱼ₀ − ‖s̄ⱼ‖) and the largest scaled residual of F − (1 − θ) F₀
    /// (stationarity relative to 1 + ‖c‖, the constraints relative to
    /// 1 + ‖b‖). The other rows' s are left as they were ([`Self::full_slack`]
    /// before the certificate). The sums run in the order of the dense
    /// products (row order; the rows left out contribute exact zeros), so the
    /// numbers are the dense ones'.
    fn residual(&mut self, b: &[f64], c: &[f64], bnorm: f64, cnorm: f64, theta: f64) -> f64 {
        let n = self.n;
        let k1 = self.rows.len();
        let w0 = 1.0 - theta;
        for &i in &self.live {
            let row = &self.at[i * n..(i + 1) * n];
            let mut si = b[i];
            for (&aij, &xj) in row.iter().zip(&self.x) {
                si -= aij * xj;
            }
            self.s[i] = si;
        }
        self.z.iter_mut().for_each(|v| *v = 0.0);
        let mut worst = 0.0_f64;
        for (q, &i) in self.rows.iter().enumerate() {
            self.z[i] = self.zr[i];
            let f = self.s[i];
            self.f[n + q] = f;
            worst = worst.max((f - w0 * self.f0[n + q]).abs() / bnorm);
        }
        for (q, &j) in self.cones.iter().enumerate() {
            let (r, len) = self.soc[j];
            let be = self.beta[j];
            let sj = &self.s[r..r + len];
            // s̄ = 0 leaves φ undefined (0/0: NaN in z, so in Aᵀz and F).
            let nt = norm(&sj[1..]);
            self.z[r] = be;
            for k in 1..len {
                self.z[r + k] = -be * sj[k] / nt;
            }
            let f = sj[0] - nt;
            self.f[n + k1 + q] = f;
            worst = worst.max((f - w0 * self.f0[n + k1 + q]).abs() / bnorm);
        }
        self.atz.iter_mut().for_each(|v| *v = 0.0);
        for &i in &self.live {
            let zi = self.z[i];
            for (g, &aij) in self.atz.iter_mut().zip(&self.at[i * n..(i + 1) * n]) {
                *g += aij * zi;
            }
        }
        for j in 0..n {
            let f = -(self.atz[j] + c[j]);
            self.f[j] = f;
            worst = worst.max((f - w0 * self.f0[j]).abs() / cnorm);
        }
        // f64::max drops a NaN operand: a non-finite F is reported as such.
        if !self.f[..n + k1 + self.cones.len()]
            .iter()
            .all(|v| v.is_finite())
        {
            return f64::NAN;
        }
        worst
    }

    /// The Jacobian of the active conditions at the current s, z, factorised
    /// into `kkt` and `piv`; `false` if it is singular.
    fn factor(&mut self, a: &[f64]) -> bool {
        let (m, n) = (self.m, self.n);
        let (k1, k2) = (self.rows.len(), self.cones.len());
        let big = n + k1 + k2;
        let kkt = &mut self.kkt[..big * big];
        kkt.iter_mut().for_each(|v| *v = 0.0);
        // Kxx = Σ βⱼ/‖s̄ⱼ‖ Āⱼᵀ(I − uⱼuⱼᵀ)Āⱼ and gⱼ = Aⱼᵀφⱼ (Āⱼ the cone's rows
        // after its first, uⱼ = s̄ⱼ/‖s̄ⱼ‖, φⱼ = (1, −uⱼ)), row by row of Aⱼ
        // (rows of `at`); the lower triangle, mirrored below.
        for (q, &j) in self.cones.iter().enumerate() {
            let (r, len) = self.soc[j];
            let nt = norm(&self.s[r + 1..r + len]);
            if !(nt > 0.0) {
                return false;
            }
            let w = self.beta[j] / nt;
            let g = &mut self.g[q * n..(q + 1) * n];
            let ua = &mut self.ua[..n];
            ua.iter_mut().for_each(|v| *v = 0.0);
            for k in 1..len {
                let uk = self.s[r + k] / nt;
                let row = &self.at[(r + k) * n..(r + k + 1) * n];
                for p in 0..n {
                    ua[p] += uk * row[p];
                    let v = w * row[p];
                    let col = &mut kkt[p * big + p..p * big + n];
                    for (c, &rl) in col.iter_mut().zip(&row[p..]) {
                        *c += v * rl;
                    }
                }
            }
            let row0 = &self.at[r * n..(r + 1) * n];
            for p in 0..n {
                g[p] = row0[p] - ua[p];
                let v = w * ua[p];
                let col = &mut kkt[p * big + p..p * big + n];
                for (c, &ul) in col.iter_mut().zip(&ua[p..]) {
                    *c -= v * ul;
                }
            }
        }
        for p in 0..n {
            for l in p + 1..n {
                kkt[l * big + p] = kkt[p * big + l];
            }
        }
        for (q, &i) in self.rows.iter().enumerate() {
            let col = n + q;
            for p in 0..n {
                let v = a[p * m + i];
                kkt[col * big + p] = v;
                kkt[p * big + col] = v;
            }
        }
        for q in 0..k2 {
            let col = n + k1 + q;
            for p in 0..n {
                let v = self.g[q * n + p];
                kkt[col * big + p] = v;
                kkt[p * big + col] = v;
            }
        }
        lu_factor(kkt, big, &mut self.piv[..big])
    }

    /// The direction of the factorised Jacobian for F − (1 − θ) F₀ (F as
    /// [`Self::residual`] left it), into `rhs`.
    fn solve_direction(&mut self, theta: f64) {
        let big = self.n + self.rows.len() + self.cones.len();
        let rhs = &mut self.rhs[..big];
        let w0 = 1.0 - theta;
        for k in 0..big {
            rhs[k] = self.f[k] - w0 * self.f0[k];
        }
        lu_solve(&self.kkt[..big * big], big, &self.piv[..big], rhs);
    }

    /// Adds `t` times the direction of [`Self::solve_direction`] to the point.
    fn apply_step(&mut self, t: f64) {
        let (n, k1) = (self.n, self.rows.len());
        let rhs = &self.rhs;
        for p in 0..n {
            self.x[p] += t * rhs[p];
        }
        for (q, &i) in self.rows.iter().enumerate() {
            self.zr[i] += t * rhs[n + q];
        }
        for (q, &j) in self.cones.iter().enumerate() {
            self.beta[j] += t * rhs[n + k1 + q];
        }
    }

    /// The certificate at the current point (s, z as [`Self::residual`] left
    /// them): optimal, or which constraints to change.
    fn certify(
        &mut self,
        a: &[f64],
        c: &[f64],
        tol: &Tolerances,
        bnorm: f64,
        cnorm: f64,
    ) -> Verdict {
        let m = self.m;
        let eps_p = tol.feas * bnorm;
        let eps_d = tol.feas * cnorm;
        let mut adjust = false;
        // Primal: s in every cone; dual: every multiplier nonnegative.
        for i in 0..self.nonneg {
            if self.act_r[i] {
                if !(self.zr[i] >= -eps_d) {
                    self.act_r[i] = false;
                    self.zr[i] = 0.0;
                    adjust = true;
                }
            } else if !(self.s[i] >= -eps_p) {
                self.act_r[i] = true;
                self.zr[i] = 0.0;
                adjust = true;
            }
        }
        for (j, &(r, len)) in self.soc.iter().enumerate() {
            let sj = &self.s[r..r + len];
            let viol = norm(&sj[1..]) - sj[0];
            match self.mode[j] {
                Mode::Boundary => {
                    if !(sj[0] > 0.0) {
                        return Verdict::Fail;
                    }
                    if !(self.beta[j] >= 0.0) {
                        self.mode[j] = Mode::Inactive;
                        self.beta[j] = 0.0;
                        adjust = true;
                    } else if !(viol <= eps_p) {
                        return Verdict::Fail;
                    }
                }
                Mode::Apex => {
                    if !(viol <= eps_p) {
                        return Verdict::Fail;
                    }
                }
                Mode::Inactive => {
                    if !(viol <= eps_p) {
                        self.mode[j] = Mode::Boundary;
                        self.beta[j] = 0.0;
                        adjust = true;
                    }
                }
            }
        }
        if adjust {
            return Verdict::Adjust;
        }
        // z in the dual cones (the orthant's checked above; a boundary cone's
        // z = β φ is on the dual cone's boundary to rounding; an apex cone's
        // is free in the Newton system).
        for &(r, len) in &self.soc {
            let zj = &self.z[r..r + len];
            if !(norm(&zj[1..]) - zj[0] <= eps_d) {
                return Verdict::Fail;
            }
        }
        // Dual residual and gap.
        let n = self.n;
        for j in 0..n {
            let d = dot(&a[j * m..(j + 1) * m], &self.z) + c[j];
            if !(d.abs() <= eps_d) {
                return Verdict::Fail;
            }
        }
        let gap = dot(&self.s, &self.z).abs();
        let pcost = dot(c, &self.x);
        let rel = gap / pcost.abs().max(1e-300);
        if gap <= tol.gap_abs || rel <= tol.gap_rel {
            Verdict::Optimal
        } else {
            Verdict::Fail
        }
    }
}

/// The state before a Newton step (see [`ActiveSet::keep_step_start`]).
struct StepStart {
    x: Vec<f64>,
    zr: Vec<f64>,
    beta: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    f: Vec<f64>,
}

/// A cone's part in the active set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// s inside, z = 0.
    Inactive,
    /// s on the boundary, s ≠ 0: z = β (1, −s̄/‖s̄‖).
    Boundary,
    /// s = 0, z free (checked to be in the cone).
    Apex,
}

enum Verdict {
    Optimal,
    Adjust,
    Fail,
}

/// Factorises K (column-major, n × n) in place into P K = L U by Gaussian
/// elimination with partial pivoting (row j swapped with row `piv[j]`, L unit
/// lower triangular below the diagonal, U on and above it); `false` if K is
/// numerically singular.
fn lu_factor(k: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    let mut scale = 0.0_f64;
    for v in k.iter() {
        scale = scale.max(v.abs());
    }
    let tiny = 1e-14 * scale;
    for j in 0..n {
        let mut p = j;
        let mut best = k[j * n + j].abs();
        for i in j + 1..n {
            let v = k[j * n + i].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > tiny) {
            return false;
        }
        piv[j] = p;
        if p != j {
            for col in 0..n {
                k.swap(col * n + j, col * n + p);
            }
        }
        let d = k[j * n + j];
        for v in &mut k[j * n + j + 1..(j + 1) * n] {
            *v /= d;
        }
        // The columns right of j, less the multipliers times their row j.
        let (head, tail) = k.split_at_mut((j + 1) * n);
        let lj = &head[j * n + j + 1..];
        for col in tail.chunks_exact_mut(n) {
            let f = col[j];
            if f != 0.0 {
                for (v, &l) in col[j + 1..].iter_mut().zip(lj) {
                    *v -= l * f;
                }
            }
        }
    }
    true
}

/// Solves K x = r in place for the factors of [`lu_factor`].
fn lu_solve(k: &[f64], n: usize, piv: &[usize], r: &mut [f64]) {
    // The interchanges first: L's columns are stored in the final row order.
    for j in 0..n {
        r.swap(j, piv[j]);
    }
    for j in 0..n {
        let rj = r[j];
        if rj != 0.0 {
            for (v, &l) in r[j + 1..n].iter_mut().zip(&k[j * n + j + 1..(j + 1) * n]) {
                *v -= l * rj;
            }
        }
    }
    for j in (0..n).rev() {
        let v = r[j] / k[j * n + j];
        r[j] = v;
        for (ri, &u) in r[..j].iter_mut().zip(&k[j * n..j * n + j]) {
            *ri -= u * v;
        }
    }
}
