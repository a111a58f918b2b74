//! The reusable optimiser: the particular solution λ₀, the orthonormal basis E
//! of the controllable internal forces, clarabel set up once per structure and
//! re-solved with data updates.

use super::active::ActiveSet;
use super::certificate::{certificate, BindingConstraint};
use super::error::invalid;
use super::ipm::{DenseIpm, IpmStatus, TOLERANCES};
use super::problem::{frictional, Problem};
use super::{
    ForceObjective, ForceSettings, ForceSolution, ForceSolver, ForceStatus, OptimizeError,
    ParticularSolution, Refinement, SolverChoice,
};
use crate::analysis::quasistatic::spd_inverse6;
use crate::analysis::{GraspStatus, GraspWorkspace};
use crate::model::contact::ContactType;
use crate::model::grasp::GraspModel;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};
use nalgebra::{DMatrix, DVector, Vector6};
use std::time::Instant;

/// Largest accepted constraint violation of an optimum, relative to 1 + fmax.
pub const ACCEPT_VIOLATION: f64 = 1e-6;

/// A reusable internal-force optimiser for one grasp model and settings.
///
/// # Re-solving
/// The optimiser builds the problem structure (cones and the sparsity pattern of
/// A) once per contact set, objective and nh, and for later updates only
/// overwrites the numbers of A and b through clarabel's `update_A` / `update_b`
/// (presolve off, structural zeros kept). A change of nh (the rank of P changes
/// with the configuration, rarely) rebuilds it; [`ForceOptimizer::builds`]
/// counts those. clarabel keeps the equilibration (row and column scaling) it
/// computed at set-up; the tests check that later solves stay as exact as a
/// fresh set-up when the load changes by orders of magnitude.
///
/// Measured on the project's 2-core machine (`benches/optimize.rs`,
/// `margin_replay_trajectory`, docs/benchmarks.md): along the replay
/// benchmark's trajectory (5 fingertip contacts) the default solve has a median
/// of 15–25 µs (the warm active-set method certifies 448 of 499 solves), clarabel's
/// re-solve through its data update about 200 µs (8–13 interior-point
/// iterations); SynGrasp's fminsearch takes 118 ms for the tripod. clarabel
/// solves the margin objective without its iterative refinement
/// ([`Refinement::Auto`]): on the replay
/// benchmark's grasp (paradigmatic hand, 5 fingertip contacts) 2.04 M instead of
/// 3.01 M instructions per solve (callgrind, `examples/force_tuning.rs`) with the
/// same residuals; `tests/optimize_refinement.rs` pins the forces to the refined
/// solve's.
///
/// # Example
/// ```
/// use graspkit::analysis::{update, GraspWorkspace};
/// use graspkit::formats::scenario::Scenario;
/// use graspkit::forces::{ForceOptimizer, ForceSettings};
/// let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/tripod.json")).unwrap();
/// let (model, q) = Scenario::from_json(&text).unwrap().build().unwrap();
/// let mut ws = GraspWorkspace::new(&model);
/// update(&model, &mut ws, q.as_slice()).unwrap();
/// let mut opt = ForceOptimizer::new(&model, ForceSettings::default()).unwrap();
/// let sol = opt.solve(&model, &ws, &[0.0; 6]).unwrap();
/// assert!(sol.is_optimal());
/// assert!(sol.friction_margin > 0.0);
/// ```
pub struct ForceOptimizer {
    settings: ForceSettings,
    clarabel_settings: DefaultSettings<f64>,
    /// The problem of the current nh; `None` before the first solve.
    problem: Option<Problem>,
    /// clarabel set up for `problem`; `None` until the first solve of it.
    solver: Option<DefaultSolver<f64>>,
    /// The dense interior-point method's buffers for `problem`
    /// ([`SolverChoice::Auto`]).
    ipm: Option<DenseIpm>,
    /// The warm active-set Newton method in front of it, started from the last
    /// optimum's active set.
    active: Option<ActiveSet>,
    warm_start: bool,
    builds: usize,
    /// Solves the dense method did not certify, answered by clarabel.
    fallbacks: usize,
    /// Whether `problem` holds the data of the last solve.
    filled: bool,

    /// Solves repeated with refinement on ([`Refinement::Auto`]).
    refinement_retries: usize,
    /// Contact models of the model the optimiser was built for.
    kinds: Vec<ContactType>,
    /// Orthonormal basis of R(P) used for λ = λ₀ + E y (nl × nh, in the first
    /// nh columns of an nl × nz buffer).
    basis: DMatrix<f64>,
    /// P V = E R: R upper triangular (nh × nh block of an nz × nz buffer).
    r: DMatrix<f64>,
    /// R⁻¹ y.
    u: DVector<f64>,
    solution: ForceSolution,
}

impl std::fmt::Debug for ForceOptimizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ForceOptimizer")
            .field("settings", &self.settings)
            .field("builds", &self.builds)
            .finish_non_exhaustive()
    }
}

impl ForceOptimizer {
    /// An optimiser for `model` with `settings`.
    ///
    /// # Errors
    /// Invalid settings ([`ForceSettings::validate`]), a `contact_mu` whose
    /// length is not the number of contacts, or
    /// [`OptimizeError::NoFrictionalContact`] for the margin objective on a grasp
    /// of bonded contacts only.
    pub fn new(model: &GraspModel, settings: ForceSettings) -> Result<Self, OptimizeError> {
        settings.validate()?;
        if let Some(m) = &settings.contact_mu {
            if m.len() != model.nc() {
                return Err(invalid(
                    "contact_mu",
                    format!(
                        "has {} values, the grasp has {} contacts",
                        m.len(),
                        model.nc()
                    ),
                ));
            }
        }
        if settings.objective == ForceObjective::Margin
            && !model.contacts.iter().any(|c| frictional(c.kind))
        {
            return Err(OptimizeError::NoFrictionalContact);
        }
        let nl = model.nl;
        Ok(ForceOptimizer {
            clarabel_settings: settings.clarabel(),
            solution: ForceSolution::new(model, settings.objective),
            settings,
            problem: None,
            solver: None,
            ipm: None,
            active: None,
            warm_start: true,
            builds: 0,
            fallbacks: 0,
            filled: false,

            refinement_retries: 0,
            kinds: model.contacts.iter().map(|c| c.kind).collect(),
            basis: DMatrix::zeros(nl, model.nz()),
            r: DMatrix::zeros(model.nz(), model.nz()),
            u: DVector::zeros(model.nz()),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ForceSettings {
        &self.settings
    }

    /// clarabel's settings, before the first solve (experiments only, as in
    /// `examples/force_tuning.rs`: they bypass [`ForceSettings::validate`]).
    #[doc(hidden)]
    pub fn clarabel_settings_mut(&mut self) -> &mut DefaultSettings<f64> {
        &mut self.clarabel_settings
    }

    /// Turns the warm active-set method of [`SolverChoice::Auto`] off or on
    /// (experiments only: `examples/force_tuning.rs` measures the
    /// interior-point method alone with it).
    #[doc(hidden)]
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
        if let Some(act) = self.active.as_mut() {
            act.cool();
        }
    }

    /// clarabel's information on the last solve (experiments only).
    #[doc(hidden)]
    pub fn clarabel_info(&self) -> Option<&clarabel::solver::DefaultInfo<f64>> {
        self.solver.as_ref().map(|s| &s.info)
    }

    /// The last solution.
    pub fn solution(&self) -> &ForceSolution {
        &self.solution
    }

    /// How many times the conic problem's structure was built (once, plus once
    /// per change of the internal-force dimension nh); clarabel is set up for a
    /// structure at its first solve that the dense method does not certify.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// How many solves of [`SolverChoice::Auto`] the dense interior-point method
    /// did not certify, so that clarabel answered them (every infeasible one).
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// How many solves without iterative refinement ([`Refinement::Auto`], margin
    /// objective) clarabel did not finish, so that they were repeated with it.
    pub fn refinement_retries(&self) -> usize {
        self.refinement_retries
    }

    /// The cone program of the last solve, for other solvers and tools: `None`
    /// when that solve stopped before it (bad input, a grasp not ready, a
    /// rank-deficient basis). The variables are x = (y, t), λ = λ₀ + E y
    /// ([`ForceSolution::basis`], [`ForceSolution::lambda0`]), t the objective's
    /// variable. Allocates.
    pub fn conic_program(&self) -> Option<ConicProgram> {
        let p = self.problem.as_ref().filter(|_| self.filled)?;
        let cols = p.nh + 1;
        let mut a = vec![0.0; p.m * cols];
        p.dense_a(&mut a);
        Some(ConicProgram {
            rows: p.m,
            cols,
            a,
            b: p.b.clone(),
            q: p.q.clone(),
            nonneg: p.nonneg,
            soc: p.soc_lens().collect(),
        })
    }

    /// Builds (or rebuilds) the problem for `nh` and sizes the solution's `y`
    /// and basis.
    fn ensure_problem(&mut self, model: &GraspModel, nh: usize) {
        if self.problem.as_ref().is_some_and(|p| p.nh == nh) {
            return;
        }
        let problem = Problem::new(model, self.settings.objective, nh);
        // min_torque stays clarabel's: its optimum is flat in λ, and the dense
        // method's λ differed from clarabel's (at 1e-12 tolerances) by up to
        // 1.4e-5 relative where the objectives agreed to 1e-9.
        let dense = self.settings.solver == SolverChoice::Auto
            && self.settings.objective != ForceObjective::MinTorque;
        let lens: Vec<usize> = problem.soc_lens().collect();
        self.ipm = dense.then(|| DenseIpm::new(problem.m, nh + 1, problem.nonneg, &lens));
        self.active = dense.then(|| ActiveSet::new(problem.m, nh + 1, problem.nonneg, &lens));
        self.problem = Some(problem);
        self.builds += 1;
        self.solver = None;
        self.solution.y = DVector::zeros(nh);
        self.solution.basis = DMatrix::zeros(model.nl, nh);
    }

    /// λ₀ for the wrench `w` into `self.solution.lambda0`.
    fn particular(&mut self, ws: &GraspWorkspace, w: &Vector6<f64>) -> Result<(), OptimizeError> {
        let l0 = &mut self.solution.lambda0;
        if w.iter().all(|&v| v == 0.0) {
            l0.fill(0.0);
            return Ok(());
        }
        let singular = || OptimizeError::GraspNotReady(GraspStatus::SingularGrasp);
        match self.settings.particular {
            ParticularSolution::PseudoInverse => {
                let inv = spd_inverse6(&ws.grasp.ggt).ok_or_else(singular)?;
                let v = inv * w;
                ws.grasp.gt.mul_to(&v, l0);
            }
            ParticularSolution::ContactStiffness => {
                let inv = ws.qs.gkg_inv().ok_or_else(singular)?;
                let v = inv * w;
                ws.qs.kc_gt.mul_to(&v, l0);
            }
            ParticularSolution::GraspStiffness => {
                // X = Ceq⁻¹ Gᵀ and K = G X (the grasp stiffness), both from the
                // update's stiffness stage, and K⁻¹ from its maps (`solve` runs
                // on an `Ok` update only); λ₀ = −X K⁻¹ w.
                let inv = ws.qs.k_inv().ok_or_else(singular)?;
                let v = inv * w;
                ws.stiffness.kceq_gt().mul_to(&v, l0);
            }
        }
        l0.neg_mut();
        Ok(())
    }

    /// Solves the force problem for the grasp analysed in `ws` (by
    /// [`crate::analysis::update`] with `model`) under the external wrench `w`
    /// (6: force, then moment about the object centre, in the model's units).
    ///
    /// # Errors
    /// A wrench of the wrong length or not finite (field `w`), a workspace without
    /// a valid analysis, or a workspace of another model. An infeasible problem
    /// is a [`ForceStatus`], not an error.
    ///
    /// # Performance
    /// The first call, and a call after the dimension of the internal forces
    /// changed, sets clarabel up; every other call only overwrites its data and
    /// allocates once, inside clarabel's own `solve` (as a bare clarabel re-solve
    /// does; `tests/optimize_alloc.rs` counts it). An infeasible result also
    /// allocates its list of constraints.
    pub fn solve(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        w: &[f64],
    ) -> Result<&ForceSolution, OptimizeError> {
        let start = Instant::now();
        self.filled = false;
        if w.len() != 6 {
            return Err(invalid(
                "w",
                format!("has {} values, a wrench has 6", w.len()),
            ));
        }
        if let Some(i) = w.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("w[{i}]"), format!("not finite ({})", w[i])));
        }
        if ws.grasp.g.ncols() != model.nl
            || ws.grasp.contact_normals.len() != model.nc()
            || ws.grasp.j.ncols() != model.nq()
            || ws.qs.p.ncols() != model.nz()
            || self.solution.lambda.len() != model.nl
            || !model
                .contacts
                .iter()
                .map(|c| c.kind)
                .eq(self.kinds.iter().copied())
        {
            return Err(OptimizeError::ModelMismatch(format!(
                "the optimiser was built for {} contacts of types {:?}; model has {} contacts, nl = {}, nq = {}, nz = {}, workspace nl = {}",
                self.kinds.len(),
                self.kinds,
                model.nc(),
                model.nl,
                model.nq(),
                model.nz(),
                ws.grasp.g.ncols()
            )));
        }
        if ws.status != GraspStatus::Ok {
            return Err(OptimizeError::GraspNotReady(ws.status));
        }
        if !ws.subspaces.has_bases() {
            return Err(OptimizeError::NoBasis);
        }
        let w = Vector6::from_column_slice(w);
        self.particular(ws, &w)?;
        let nh = ws.subspaces.internal_forces_dim();
        if !self.orthonormal_basis(ws, nh) {
            self.ensure_problem(model, nh);
            self.solution
                .fail("the internal-force basis P·V is rank deficient".into());
            self.solution.solver = None;
            self.solution.solve_time = start.elapsed();
            return Ok(&self.solution);
        }
        self.ensure_problem(model, nh);
        let problem = self.problem.as_mut().expect("problem built");
        problem.fill_rows(model, ws, &self.settings);
        problem.fill_data(
            &self.basis.as_slice()[..model.nl * nh],
            model.nl,
            &self.solution.lambda0,
        );
        self.filled = true;
        if let (Some(ipm), Some(act)) = (self.ipm.as_mut(), self.active.as_mut()) {
            problem.dense_a(&mut ipm.a);
            // The warm active-set method first, then the interior-point method
            // from its cold start; each answer only with its certificate.
            // The previous optimum's forces in this solve's coordinates: E and
            // λ₀ change with the configuration (and E's columns may turn), the
            // forces and multipliers little.
            if self.warm_start && self.solution.status == ForceStatus::Optimal {
                let e = self.basis.columns(0, nh);
                for j in 0..nh {
                    let mut v = 0.0;
                    for i in 0..model.nl {
                        v += e[(i, j)] * (self.solution.lambda[i] - self.solution.lambda0[i]);
                    }
                    act.x[j] = v;
                }
            }
            let answered =
                if self.warm_start && act.solve(&ipm.a, &problem.b, &problem.q, &TOLERANCES) {
                    Some((ForceSolver::ActiveSet, &act.x, act.iterations))
                } else if ipm.solve(&problem.b, &problem.q, &TOLERANCES) == IpmStatus::Optimal {
                    if self.warm_start {
                        act.warm_from(&ipm.x, &ipm.s, &ipm.z);
                    }
                    Some((ForceSolver::DenseIpm, &ipm.x, ipm.iterations))
                } else {
                    None
                };
            if let Some((by, x, iterations)) = answered {
                self.solution.y.as_mut_slice().copy_from_slice(&x[..nh]);
                self.solution.objective_value = x[nh];
                self.solution.fill_from_y(
                    model,
                    ws,
                    &self.settings,
                    self.basis.columns(0, nh),
                    &self.r,
                    &mut self.u,
                );
                let violation =
                    problem.max_violation(&self.solution.lambda, self.solution.objective_value);
                if violation <= ACCEPT_VIOLATION * (1.0 + self.settings.fmax) {
                    self.solution.status = ForceStatus::Optimal;
                    self.solution.objective = self.settings.objective;
                    self.solution.reduced_accuracy = false;
                    self.solution.solver = Some(by);
                    self.solution.iterations = iterations;
                    self.solution.solve_time = start.elapsed();
                    return Ok(&self.solution);
                }
                act.cool();
            }
            self.fallbacks += 1;
        }
        let problem = self.problem.as_mut().expect("problem built");
        problem.fill_a_nz();
        let solver_ready = match self.solver.as_mut() {
            Some(solver) => {
                solver.update_A(&problem.a_nz).is_ok() && solver.update_b(&problem.b).is_ok()
            }
            None => false,
        };
        if !solver_ready {
            let (colptr, rowval) = problem.pattern();
            let n = nh + 1;
            let a = CscMatrix::new(problem.m, n, colptr, rowval, problem.a_nz.clone());
            let p = CscMatrix::zeros((n, n));
            let solver = DefaultSolver::new(
                &p,
                &problem.q,
                &a,
                &problem.b,
                &problem.cones,
                self.clarabel_settings.clone(),
            )
            .map_err(|e| OptimizeError::Solver(e.to_string()))?;
            self.solver = Some(solver);
        }
        let solver = self.solver.as_mut().expect("solver built");
        solver.solve();
        let mut status = solver.solution.status;
        let mut iterations = solver.solution.iterations;
        // Refinement off (Auto, margin objective) is as accurate where clarabel
        // finishes; where it does not, solve again as clarabel's default would.
        let retry = matches!(
            status,
            SolverStatus::NumericalError
                | SolverStatus::InsufficientProgress
                | SolverStatus::MaxIterations
                | SolverStatus::AlmostSolved
                | SolverStatus::AlmostPrimalInfeasible
                | SolverStatus::AlmostDualInfeasible
        );
        if retry
            && self.settings.iterative_refinement == Refinement::Auto
            && !self.clarabel_settings.iterative_refinement_enable
        {
            let mut refined = self.clarabel_settings.clone();
            refined.iterative_refinement_enable = true;
            // Only the refinement differs, which clarabel accepts as an update.
            if solver.update_settings(refined).is_ok() {
                solver.solve();
                status = solver.solution.status;
                iterations += solver.solution.iterations;
                self.refinement_retries += 1;
                let _ = solver.update_settings(self.clarabel_settings.clone());
            }
        }
        self.solution.iterations = iterations;
        self.solution.solver = Some(ForceSolver::Clarabel);
        self.solution.objective = self.settings.objective;
        self.solution.reduced_accuracy = status == SolverStatus::AlmostSolved;
        enum Next {
            Optimal,
            Infeasible(Vec<BindingConstraint>),
            Fail(String),
        }
        let next = match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = &solver.solution.x;
                if x.iter().any(|v| !v.is_finite()) {
                    Next::Fail("solver returned a non-finite point".into())
                } else {
                    self.solution.y.as_mut_slice().copy_from_slice(&x[..nh]);
                    self.solution.objective_value = x[nh];
                    if let Some(act) = self.active.as_mut() {
                        if status == SolverStatus::Solved && self.warm_start {
                            act.warm_from(x, &solver.solution.s, &solver.solution.z);
                        }
                    }
                    Next::Optimal
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                let problem = self.problem.as_ref().expect("problem built");
                Next::Infeasible(certificate(&problem.blocks, &solver.solution.z))
            }
            other => Next::Fail(format!("clarabel stopped with status {other:?}")),
        };
        match next {
            Next::Optimal => {
                self.solution.fill_from_y(
                    model,
                    ws,
                    &self.settings,
                    self.basis.columns(0, nh),
                    &self.r,
                    &mut self.u,
                );
                // Accept only a point that meets every cone and bound: clarabel's
                // "almost solved" (reduced tolerances) in particular.
                let violation = self.problem.as_ref().map_or(f64::INFINITY, |p| {
                    p.max_violation(&self.solution.lambda, self.solution.objective_value)
                });
                let limit = ACCEPT_VIOLATION * (1.0 + self.settings.fmax);
                if violation <= limit {
                    self.solution.status = ForceStatus::Optimal;
                } else {
                    self.solution.fail(format!(
                        "clarabel's point violates a constraint by {violation:.3e} (limit {limit:.3e})"
                    ));
                }
            }
            Next::Infeasible(binding) => {
                self.solution.clear();
                self.solution.status = ForceStatus::Infeasible { binding };
            }
            Next::Fail(reason) => self.solution.fail(reason),
        }
        self.solution.solve_time = start.elapsed();
        Ok(&self.solution)
    }

    /// E R = P V by modified Gram–Schmidt, twice (re-orthogonalisation keeps E
    /// orthonormal to rounding). `false` if a column of P V vanishes.
    ///
    /// On E's columns as slices, with nalgebra's arithmetic in its order (the dot
    /// products of [`dot`], y ← −d x + y, the norm as √(0 + x·x), the division by
    /// it): the same bits as nalgebra's column views (`Matrix::dot`, `axpy`,
    /// `norm`, `unscale_mut`), without their per-call overhead.
    fn orthonormal_basis(&mut self, ws: &GraspWorkspace, nh: usize) -> bool {
        let v = ws.subspaces.force_zr();
        let nl = self.basis.nrows();
        {
            let mut e = self.basis.columns_mut(0, nh);
            crate::math::linalg::mul_to(&ws.qs.p, &v, &mut e);
        }
        let scale = ws.qs.p.norm();
        gram_schmidt(
            &mut self.basis.as_mut_slice()[..nl * nh],
            nl,
            &mut self.r,
            1e-12 * scale,
        )
    }
}

/// E R = E₀ in place for the nl-row columns of `e` (column-major), by modified
/// Gram–Schmidt twice, R into the leading block of `r`; `false` (at once) if a
/// column's norm is not above `min_norm`.
fn gram_schmidt(e: &mut [f64], nl: usize, r: &mut DMatrix<f64>, min_norm: f64) -> bool {
    let nh = e.len() / nl.max(1);
    for j in 0..nh {
        for k in 0..j {
            r[(k, j)] = 0.0;
        }
        let (done, rest) = e.split_at_mut(j * nl);
        let ej = &mut rest[..nl];
        for _pass in 0..2 {
            for k in 0..j {
                let ek = &done[k * nl..(k + 1) * nl];
                let d = dot(ek, ej);
                r[(k, j)] += d;
                let a = -d;
                for (y, &x) in ej.iter_mut().zip(ek) {
                    *y += a * x;
                }
            }
        }
        let norm = (0.0 + dot(ej, ej)).sqrt();
        // Negated so that NaN also fails.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(norm > min_norm) {
            return false;
        }
        r[(j, j)] = norm;
        for y in ej.iter_mut() {
            *y /= norm;
        }
    }
    true
}

/// x·y as nalgebra's `Matrix::dot` sums it for a column of dynamic length: eight
/// partial sums over the rows in blocks of 8, added in pairs (0 + 4, 1 + 5, 2 + 6,
/// 3 + 7) to the total, then the remaining rows one at a time.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0_f64; 8];
    let blocks = n / 8;
    for (xb, yb) in x.chunks_exact(8).zip(y.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += xb[k] * yb[k];
        }
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in 8 * blocks..n {
        res += x[k] * y[k];
    }
    res
}

/// A force problem as a second-order cone program in the standard form of
/// conic solvers (clarabel, ECOS, SCS, MOSEK): minimise qᵀx subject to
/// A x + s = b, with s in the nonnegative orthant on the first `nonneg` rows and
/// in second-order cones {(s₀, s̄) : ‖s̄‖ ≤ s₀} on the following rows, of the
/// lengths `soc` in row order ([`ForceOptimizer::conic_program`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ConicProgram {
    /// Rows of A (constraints).
    pub rows: usize,
    /// Columns of A (variables).
    pub cols: usize,
    /// A, column-major (rows × cols).
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub q: Vec<f64>,
    /// Rows of the nonnegative orthant (the first rows).
    pub nonneg: usize,
    /// Lengths of the second-order cones, in row order after the orthant.
    pub soc: Vec<usize>,
}

/// One-shot convenience: builds a [`ForceOptimizer`] and solves once.
///
/// # Errors
/// As [`ForceOptimizer::new`] and [`ForceOptimizer::solve`].
pub fn optimize_forces(
    model: &GraspModel,
    ws: &GraspWorkspace,
    w: &[f64],
    settings: ForceSettings,
) -> Result<ForceSolution, OptimizeError> {
    let mut opt = ForceOptimizer::new(model, settings)?;
    opt.solve(model, ws, w).cloned()
}

#[cfg(test)]
mod tests {
    use super::{dot, gram_schmidt};
    use nalgebra::DMatrix;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// The Gram–Schmidt of `ForceOptimizer::orthonormal_basis` as it was written on
    /// nalgebra's column views.
    fn views(e: &mut DMatrix<f64>, r: &mut DMatrix<f64>) {
        r.fill(0.0);
        for j in 0..e.ncols() {
            for _pass in 0..2 {
                for k in 0..j {
                    let d = e.column(k).dot(&e.column(j));
                    r[(k, j)] += d;
                    let (ek, mut ej) = e.columns_range_pair_mut(k, j);
                    ej.axpy(-d, &ek, 1.0);
                }
            }
            let norm = e.column(j).norm();
            r[(j, j)] = norm;
            e.column_mut(j).unscale_mut(norm);
        }
    }

    #[test]
    fn the_slice_dot_and_gram_schmidt_are_nalgebras_bit_for_bit() {
        let mut rng = StdRng::seed_from_u64(22);
        for len in 0..40 {
            for _ in 0..20 {
                let x: Vec<f64> = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
                let y: Vec<f64> = (0..len).map(|_| rng.random_range(-1e3..1e3)).collect();
                let want = nalgebra::DVector::from_column_slice(&x)
                    .dot(&nalgebra::DVector::from_column_slice(&y));
                assert_eq!(dot(&x, &y).to_bits(), want.to_bits(), "length {len}");
            }
        }
        for (nl, nh) in [
            (9, 3),
            (12, 6),
            (15, 9),
            (15, 12),
            (20, 14),
            (24, 18),
            (36, 30),
        ] {
            for _ in 0..20 {
                let e0 = DMatrix::from_fn(nl, nh, |_, _| rng.random_range(-2.0..2.0));
                let (mut a, mut b) = (e0.clone(), e0);
                let mut ra = DMatrix::zeros(nh, nh);
                let mut rb = DMatrix::zeros(nh, nh);
                views(&mut a, &mut ra);
                let nl = b.nrows();
                assert!(gram_schmidt(b.as_mut_slice(), nl, &mut rb, 0.0));
                let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "E of {nl} × {nh}");
                assert_eq!(bits(&ra), bits(&rb), "R of {nl} × {nh}");
            }
        }
    }
}
