//! `graspkit._native`: the Python bindings of graspkit. The pure-Python package
//! `graspkit` (python/graspkit/) re-exports these names and adds the helpers that
//! build scenarios, and `graspkit.distributed` (Ray).
//!
//! Matrices of an analysis are numpy views of the Rust workspace that computed them
//! (read-only, Fortran order, kept alive by the `Analysis` object); everything else
//! is converted once. Long calls release the GIL. Bad input raises
//! `graspkit.InputError` (a `ValueError`) whose `field` names the field at fault.

use graspkit::analysis::manipulability::{
    force_manipulability, homogeneous_solution, kinematic_manipulability, Manipulability,
};
use graspkit::analysis::quasistatic::{joint_map, quasistatic_solution};
use graspkit::analysis::subspace::{grasp_analysis, rigid_body_motions};
use graspkit::formats::scenario::{default_torsional_coefficient, JointValues};
use graspkit::formats::InputError as GkInputError;
use graspkit::quality::epsilon::{ferrari_canny, EpsilonSettings};
use graspkit::{update, GraspModel, GraspStatus, GraspWorkspace, HandModel, Scenario};
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use numpy::ndarray::{Array2, ArrayView2, ShapeBuilder};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use serde_json::Value;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

pyo3::create_exception!(
    graspkit,
    InputError,
    PyValueError,
    "Bad input (a scenario, hand, setting or file): the message names the field, \
     and `field` holds it (None when the parser's message names it)."
);

fn field_error(message: String, field: Option<String>) -> PyErr {
    Python::attach(|py| {
        let err = InputError::new_err(message);
        let _ = err.value(py).setattr("field", field);
        err
    })
}

fn input_error(e: GkInputError) -> PyErr {
    let field = match &e {
        GkInputError::Read { .. } => return PyOSError::new_err(e.to_string()),
        GkInputError::Invalid { field, .. } => Some(field.clone()),
        GkInputError::Grasp(g) => g.field(),
        GkInputError::Parse { .. } | GkInputError::SingularGrasp(_) => None,
    };
    field_error(e.to_string(), field)
}

fn invalid(field: &str, message: impl std::fmt::Display) -> PyErr {
    field_error(format!("{field}: {message}"), Some(field.to_string()))
}

// ---------------------------------------------------------------- conversions

/// A column-major matrix as a read-only numpy view owned by `owner`.
///
/// # Safety
/// `data` must live, unmoved and unchanged, as long as `owner`.
unsafe fn view<'py>(
    owner: &Bound<'py, PyAny>,
    rows: usize,
    cols: usize,
    data: &[f64],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = ArrayView2::from_shape((rows, cols).f(), data)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let a = PyArray2::borrow_from_array(&v, owner.clone());
    a.readwrite().make_nonwriteable();
    Ok(a)
}

fn mat<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)]).into_pyarray(py)
}

fn vect<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

fn rows3<'py>(
    py: Python<'py>,
    p: impl ExactSizeIterator<Item = [f64; 3]>,
) -> Bound<'py, PyArray2<f64>> {
    let n = p.len();
    let flat: Vec<f64> = p.flat_map(|x| x.into_iter()).collect();
    Array2::from_shape_vec((n, 3), flat)
        .expect("n × 3 entries")
        .into_pyarray(py)
}

fn points<'py>(py: Python<'py>, p: &[Point3<f64>]) -> Bound<'py, PyArray2<f64>> {
    rows3(py, p.iter().map(|p| [p.x, p.y, p.z]))
}

fn vectors<'py>(py: Python<'py>, p: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    rows3(py, p.iter().map(|p| [p.x, p.y, p.z]))
}

/// A JSON value as Python: arrays of numbers become numpy arrays (float64, or int64
/// when every entry is an integer), arrays of equal-length number arrays 2-D arrays,
/// arrays of `{x, y, z}` objects n × 3 arrays; the rest lists, dicts and scalars.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            if let Some(arr) = number_array(py, a) {
                return Ok(arr);
            }
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn number_array<'py>(py: Python<'py>, a: &[Value]) -> Option<Bound<'py, PyAny>> {
    if a.is_empty() {
        return None;
    }
    if a.iter().all(Value::is_number) {
        if a.iter().all(|x| x.is_i64()) {
            let v: Vec<i64> = a.iter().filter_map(Value::as_i64).collect();
            return Some(PyArray1::from_vec(py, v).into_any());
        }
        let v: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
        return Some(PyArray1::from_vec(py, v).into_any());
    }
    let xyz = |x: &Value| -> Option<[f64; 3]> {
        let o = x.as_object()?;
        if o.len() != 3 {
            return None;
        }
        Some([
            o.get("x")?.as_f64()?,
            o.get("y")?.as_f64()?,
            o.get("z")?.as_f64()?,
        ])
    };
    if let Some(p) = a.iter().map(xyz).collect::<Option<Vec<_>>>() {
        return Some(rows3(py, p.into_iter()).into_any());
    }
    let cols = a[0].as_array()?.len();
    if cols == 0 {
        return None;
    }
    let mut flat = Vec::with_capacity(a.len() * cols);
    for row in a {
        let row = row.as_array()?;
        if row.len() != cols {
            return None;
        }
        for x in row {
            flat.push(x.as_f64()?);
        }
    }
    Some(
        Array2::from_shape_vec((a.len(), cols), flat)
            .ok()?
            .into_pyarray(py)
            .into_any(),
    )
}

/// A str or os.PathLike as a string (hand names and paths).
fn name_or_path(v: &Bound<'_, PyAny>, field: &str) -> PyResult<String> {
    if let Ok(h) = v.cast::<Hand>() {
        return Ok(h.get().source.clone());
    }
    v.extract::<PathBuf>()
        .map(|p| p.to_string_lossy().into_owned())
        .map_err(|_| invalid(field, "must be a str, an os.PathLike or a graspkit.Hand"))
}

/// Joint values from a numpy array (no copy of a contiguous float64 one) or a
/// sequence of numbers.
fn joint_values(v: &Bound<'_, PyAny>, field: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.extract::<PyReadonlyArray1<f64>>() {
        if let Ok(s) = a.as_slice() {
            return Ok(s.to_vec());
        }
        return Ok(a.as_array().to_vec());
    }
    v.extract::<Vec<f64>>()
        .map_err(|_| invalid(field, "must be a 1-D array or a sequence of numbers"))
}

// ---------------------------------------------------------------- Hand

/// A hand model: a built-in SynGrasp hand by name, a hand file (YAML/JSON: DH or a
/// URDF hand description) or a `.urdf` file. Lengths are in the model's unit
/// (`length_unit`: mm for the built-in hands, m for URDF).
#[pyclass(frozen, module = "graspkit")]
struct Hand {
    model: Arc<HandModel>,
    source: String,
}

#[pymethods]
impl Hand {
    #[new]
    fn new(hand: &Bound<'_, PyAny>) -> PyResult<Self> {
        let source = name_or_path(hand, "hand")?;
        let model = graspkit::load_hand(&source, None).map_err(input_error)?;
        Ok(Hand {
            model: Arc::new(model),
            source,
        })
    }
    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }
    /// What the hand was loaded from (a built-in name or a path).
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }
    /// Number of joints.
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }
    /// Number of fingers.
    #[getter]
    fn n_fingers(&self) -> usize {
        self.model.fingers.len()
    }
    /// Length unit of the model (`mm` or `m`).
    #[getter]
    fn length_unit(&self) -> &str {
        &self.model.length_unit
    }
    /// Joint names, in model order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        (0..self.model.nq)
            .map(|j| self.model.joint(j).name.clone())
            .collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "Hand({:?}: {} joints, {} fingers, {})",
            self.model.name,
            self.model.nq,
            self.model.fingers.len(),
            self.model.length_unit
        )
    }
}

/// The names of the built-in hands.
#[pyfunction]
fn hand_names() -> Vec<&'static str> {
    graspkit::formats::builtin::hand_names()
}

/// A synergy matrix and its reference posture.
type SynergyArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The Santello synergies of the paradigmatic hand: (S, q0), S is 20 × n (all 15
/// when `n` is None), q0 the mean posture (rad).
#[pyfunction]
#[pyo3(signature = (n=None))]
fn santello<'py>(py: Python<'py>, n: Option<usize>) -> PyResult<SynergyArrays<'py>> {
    let all = graspkit::formats::builtin::synergies("santello").map_err(input_error)?;
    let available = all.s.first().map_or(0, Vec::len);
    if let Some(k) = n {
        if k == 0 || k > available {
            return Err(invalid(
                "n",
                format!("{k} synergies asked for, between 1 and {available} available"),
            ));
        }
    }
    let s = all.synergies(n).map_err(input_error)?;
    Ok((mat(py, s.s()), vect(py, s.q0.as_slice())))
}

// ---------------------------------------------------------------- Grasp

/// A grasp model: a hand, its synergies, contacts, object and stiffness, built
/// from a scenario (a file path or a dict in the scenario format of
/// `graspkit analyze`; `graspkit.grasp()` writes that dict for you).
#[pyclass(frozen, module = "graspkit")]
struct Grasp {
    scenario: Scenario,
    model: Arc<GraspModel>,
    q: DVector<f64>,
    pool: Pool,
}

/// Workspaces of dropped analyses of one grasp, reused by later ones (warm, and no
/// allocation per `analyze`).
type Pool = Arc<Mutex<Vec<Box<GraspWorkspace>>>>;

/// The most workspaces a pool keeps.
const POOL_SIZE: usize = 8;

fn scenario_of(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if scenario.is_instance_of::<PyDict>() {
        let text: String = py
            .import("graspkit._scenario")?
            .call_method1("to_json", (scenario,))?
            .extract()?;
        let base: Option<PathBuf> = scenario
            .get_item("base_dir")
            .ok()
            .and_then(|b| b.extract().ok());
        let text = if base.is_some() {
            // `base_dir` is the Python helper's, not the format's.
            let mut v: Value =
                serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
            if let Some(o) = v.as_object_mut() {
                o.remove("base_dir");
            }
            v.to_string()
        } else {
            text
        };
        let mut s = Scenario::from_json(&text).map_err(input_error)?;
        s.base_dir = base;
        Ok(s)
    } else {
        let path: PathBuf = scenario
            .extract()
            .map_err(|_| invalid("scenario", "must be a dict, a str or an os.PathLike"))?;
        Scenario::from_path(&path).map_err(input_error)
    }
}

impl Grasp {
    fn joints(&self, q: Option<&Bound<'_, PyAny>>) -> PyResult<DVector<f64>> {
        let Some(q) = q else {
            return Ok(self.q.clone());
        };
        let v = joint_values(q, "q")?;
        let hand = &self.model.hand;
        let nq = hand.nq;
        let actuated = hand.actuated_joints().len();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(invalid(&format!("q[{i}]"), "not finite"));
        }
        if v.len() == nq {
            if let Some((j, want)) = hand.mimic_mismatch(&v) {
                return Err(invalid(
                    &format!("q[{j}]"),
                    format!(
                        "joint `{}` mimics another joint: it must be {want}",
                        hand.joint(j).name
                    ),
                ));
            }
            let mut q = DVector::from_vec(v);
            hand.apply_mimics(q.as_mut_slice());
            Ok(q)
        } else if v.len() == actuated {
            let (c, offset) = hand.coupling();
            Ok(c * DVector::from_column_slice(&v) + offset)
        } else {
            Err(invalid(
                "q",
                format!(
                    "hand `{}` has {nq} joints ({actuated} actuated), q has {} values",
                    hand.name,
                    v.len()
                ),
            ))
        }
    }

    fn epsilon_friction(&self) -> (f64, f64) {
        let unit = self.model.hand.length_unit.as_str();
        match &self.scenario.force {
            Some(f) => (f.mu, f.torsional_coefficient_or_default(unit)),
            None => (
                graspkit::report::analyze::DEFAULT_EPSILON_MU,
                default_torsional_coefficient(unit),
            ),
        }
    }
}

#[pymethods]
impl Grasp {
    #[new]
    fn new(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scenario = scenario_of(py, scenario)?;
        let (model, q) = py.detach(|| scenario.build()).map_err(input_error)?;
        Ok(Grasp {
            scenario,
            model: Arc::new(model),
            q,
            pool: Arc::default(),
        })
    }
    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }
    /// The hand (name or path) of the scenario.
    #[getter]
    fn hand(&self) -> &str {
        &self.scenario.hand
    }
    /// The hand's length unit.
    #[getter]
    fn length_unit(&self) -> &str {
        &self.model.hand.length_unit
    }
    /// Joints, synergies, contact force components (rows of H).
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq()
    }
    #[getter]
    fn nz(&self) -> usize {
        self.model.nz()
    }
    #[getter]
    fn nl(&self) -> usize {
        self.model.nl
    }
    /// Number of contacts.
    #[getter]
    fn nc(&self) -> usize {
        self.scenario.contacts.len()
    }
    /// The scenario's joint values (rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vect(py, self.q.as_slice())
    }
    /// The scenario's synergy reference variation (None when it has none).
    #[getter]
    fn delta_zr<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.scenario.delta_zr.as_deref().map(|d| vect(py, d))
    }
    /// The synergy matrix S (nq × nz).
    #[getter(S)]
    fn s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat(py, self.model.synergies.s())
    }

    /// The whole analysis at joint values `q` (rad; all joints, or the actuated
    /// ones of a coupled hand; default: the scenario's). Releases the GIL.
    #[pyo3(signature = (q=None))]
    fn analyze(&self, py: Python<'_>, q: Option<&Bound<'_, PyAny>>) -> PyResult<Analysis> {
        let q = self.joints(q)?;
        let model = Arc::clone(&self.model);
        let reused = self.pool.lock().ok().and_then(|mut p| p.pop());
        let (ws, status) = py
            .detach(|| {
                let mut ws = reused.unwrap_or_else(|| Box::new(GraspWorkspace::new(&model)));
                let status = update(&model, &mut ws, q.as_slice())?;
                ws.ensure_rigid_hand_maps(&model);
                Ok::<_, graspkit::GraspError>((ws, status))
            })
            .map_err(|e| input_error(e.into()))?;
        let (mu, tc) = self.epsilon_friction();
        Ok(Analysis {
            model,
            ws: Some(ws),
            pool: Arc::clone(&self.pool),
            status,
            q,
            epsilon_mu: mu,
            epsilon_torsional: tc,
            epsilon_edges: self.scenario.ferrari_canny.as_ref().and_then(|f| f.edges),
        })
    }

    /// Optimal contact forces under the scenario's `force` block (friction, force
    /// bounds, load `w`), as `graspkit optimize` computes them, at `q` (default:
    /// the scenario's). Objective `margin`, `min_normal` or `min_torque`;
    /// particular solution `grasp_stiffness` or `pseudo_inverse`. Returns a dict
    /// (numpy arrays for vectors and matrices); an infeasible problem is a result
    /// with `status` and the binding constraints; `solver` (`auto`: graspkit's
    /// certified fast path, clarabel where it does not certify; or `clarabel`) is
    /// `graspkit optimize --solver`, and the result's `solver` names the one that
    /// answered. Releases the GIL.
    #[pyo3(signature = (q=None, objective="margin", particular="grasp_stiffness", safety_angle=None, torsional_coefficient=None, solver="auto"))]
    fn optimize<'py>(
        &self,
        py: Python<'py>,
        q: Option<&Bound<'py, PyAny>>,
        objective: &str,
        particular: &str,
        safety_angle: Option<f64>,
        torsional_coefficient: Option<f64>,
        solver: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut scenario = self.scenario.clone();
        if let Some(q) = q {
            scenario.q = JointValues::Values(self.joints(Some(q))?.as_slice().to_vec());
        }
        let options = graspkit::report::optimize::OptimizeOptions {
            objective: objective.parse().map_err(|e| invalid("objective", e))?,
            particular: particular.parse().map_err(|e| invalid("particular", e))?,
            safety_angle,
            torsional_coefficient,
            solver: solver.parse().map_err(|e| invalid("solver", e))?,
            resolve: true,
        };
        let report = py
            .detach(|| graspkit::report::optimize::optimize(&scenario, &options))
            .map_err(input_error)?;
        to_py(py, &report)
    }

    /// Median nanoseconds of each stage of the Rust update and of the whole
    /// update over `iterations` updates, as `graspkit bench` prints them (the same
    /// code, in this build). Releases the GIL.
    #[pyo3(signature = (iterations=2000))]
    fn bench<'py>(&self, py: Python<'py>, iterations: usize) -> PyResult<Bound<'py, PyAny>> {
        let report = py
            .detach(|| graspkit::report::bench::bench(&self.scenario, iterations))
            .map_err(input_error)?;
        to_py(py, &report)
    }

    fn __repr__(&self) -> String {
        format!(
            "Grasp({:?}: hand {:?}, {} contacts, nq {}, nz {}, nl {})",
            self.scenario.name,
            self.scenario.hand,
            self.scenario.contacts.len(),
            self.model.nq(),
            self.model.nz(),
            self.model.nl
        )
    }
}

// ---------------------------------------------------------------- Analysis

/// The analysis of a grasp at one configuration (`Grasp.analyze(q)`).
///
/// Matrices are read-only numpy views of the workspace that computed them. Lengths
/// in the hand's unit, angles in rad, forces in N. The quasi-static maps,
/// subspaces and stiffness are valid when `status == "ok"`; on a singular grasp
/// the subspace attributes raise RuntimeError.
#[pyclass(frozen, module = "graspkit")]
struct Analysis {
    model: Arc<GraspModel>,
    /// Present until the analysis is dropped, when it goes back to `pool`.
    /// (Boxed: moving an analysis moves a pointer, not the workspace.)
    ws: Option<Box<GraspWorkspace>>,
    pool: Pool,
    status: GraspStatus,
    q: DVector<f64>,
    epsilon_mu: f64,
    /// The scenario's `ferrari_canny.edges`, if it gives them.
    epsilon_edges: Option<usize>,
    epsilon_torsional: f64,
}

/// A matrix of the analysis's workspace as a read-only view.
fn ws_view<'py>(
    this: &Bound<'py, Analysis>,
    m: &DMatrix<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    // SAFETY: `m` lies in the workspace inside `this`, which is frozen: the matrix
    // is neither changed nor moved while the view (which holds `this`) exists.
    unsafe { view(this.as_any(), m.nrows(), m.ncols(), m.as_slice()) }
}

fn manipulability_dict<'py>(py: Python<'py>, m: &Manipulability) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("eigenvalues", vect(py, &m.eigenvalues))?;
    d.set_item("input_directions", mat(py, &m.input_directions))?;
    d.set_item("output_directions", mat(py, &m.output_directions))?;
    Ok(d)
}

impl Drop for Analysis {
    fn drop(&mut self) {
        if let (Some(ws), Ok(mut pool)) = (self.ws.take(), self.pool.lock()) {
            if pool.len() < POOL_SIZE {
                pool.push(ws);
            }
        }
    }
}

impl Analysis {
    fn ws(&self) -> &GraspWorkspace {
        self.ws
            .as_ref()
            .expect("the workspace is taken only by drop")
    }

    fn need_bases(&self, what: &str) -> PyResult<()> {
        if self.status != GraspStatus::Ok || !self.ws().subspaces.has_bases() {
            return Err(PyRuntimeError::new_err(format!(
                "{what}: the grasp is singular at this configuration (status {})",
                status_name(self.status)
            )));
        }
        Ok(())
    }
}

fn status_name(s: GraspStatus) -> &'static str {
    match s {
        GraspStatus::Ok => "ok",
        GraspStatus::SingularGrasp => "singular_grasp",
        GraspStatus::SingularHand => "singular_hand",
    }
}

#[pymethods]
impl Analysis {
    /// Selection matrix H (nl × 6nc).
    #[getter(H)]
    fn h<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().grasp.h)
    }
    /// Grasp matrix G (6 × nl).
    #[getter(G)]
    fn g<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().grasp.g)
    }
    /// Hand Jacobian J (nl × nq).
    #[getter(J)]
    fn j<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().grasp.j)
    }
    /// J·S (nl × nz).
    #[getter(JS)]
    fn js<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().grasp.js)
    }
    /// Δz_r → object displacement (6 × nz).
    #[getter(V)]
    fn v<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().qs.v)
    }
    /// Δz_r → contact forces (nl × nz).
    #[getter(P)]
    fn p<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().qs.p)
    }
    /// Δz_r → joint displacement (nq × nz).
    #[getter(Q)]
    fn qmap<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().qs.q)
    }
    /// Δz_r → joint torques (nq × nz).
    #[getter(T)]
    fn t<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().qs.t)
    }
    /// Δz_r → actual synergy displacement (nz × nz).
    #[getter(Y)]
    fn y<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        ws_view(this, &a.ws().qs.y)
    }
    /// Δq_r → object displacement (6 × nq).
    #[getter(Vq)]
    fn vq<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        match a.ws().qs.vq() {
            Some(m) => ws_view(this, m),
            None => Err(PyRuntimeError::new_err(format!(
                "Vq: the grasp is singular at this configuration (status {})",
                status_name(a.status)
            ))),
        }
    }
    /// Δq_r → contact forces (nl × nq).
    #[getter(Pq)]
    fn pq<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        match a.ws().qs.pq() {
            Some(m) => ws_view(this, m),
            None => Err(PyRuntimeError::new_err(format!(
                "Pq: the grasp is singular at this configuration (status {})",
                status_name(a.status)
            ))),
        }
    }
    /// `ok`, `singular_grasp` (G·Kc·Gᵀ singular) or `singular_hand` (the hand
    /// compliance is not positive definite).
    #[getter]
    fn status(&self) -> &'static str {
        status_name(self.status)
    }
    /// The joint values analysed (rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vect(py, self.q.as_slice())
    }
    /// Synergy matrix S (nq × nz).
    #[getter(S)]
    fn s<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = this.get().model.synergies.s();
        // SAFETY: the model is shared (Arc) and immutable, and `this` holds it.
        unsafe { view(this.as_any(), m.nrows(), m.ncols(), m.as_slice()) }
    }
    /// Grasp stiffness K (6 × 6).
    #[getter(K)]
    fn k<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let k = &this.get().ws().stiffness.k;
        // SAFETY: as the other views.
        unsafe { view(this.as_any(), 6, 6, k.as_slice()) }
    }
    /// X = (Uq + Kq)⁻¹ Kq (nq × nq): reference joint motion → joint motion without
    /// synergies (None when Uq + Kq is singular). Computed (allocated) when read.
    #[getter(X)]
    fn x<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        joint_map(&self.model, &self.ws().grasp, &self.ws().qs).map(|x| mat(py, &x))
    }
    /// Fingertip positions (fingers × 3).
    #[getter]
    fn fingertips<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points(py, &self.ws().grasp.kin.fingertips)
    }
    /// Contact points (nc × 3).
    #[getter]
    fn contact_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points(py, &self.ws().grasp.contact_points)
    }
    /// Inward unit contact normals (nc × 3).
    #[getter]
    fn contact_normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, &self.ws().grasp.contact_normals)
    }
    /// Object centre (3).
    #[getter]
    fn object_center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let c = self.ws().grasp.object_center;
        vect(py, &[c.x, c.y, c.z])
    }
    /// An orthonormal basis E of the controllable internal forces R(P) (nl × dim).
    #[getter(E)]
    fn e<'py>(this: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = this.get();
        a.need_bases("E")?;
        let sub = &a.ws().subspaces;
        let e = sub.internal_forces();
        let (rows, cols) = (e.nrows(), e.ncols());
        if cols == 0 {
            return Ok(PyArray2::zeros(this.py(), (rows, 0), true));
        }
        // The first columns of a column-major matrix, all rows: contiguous.
        assert_eq!(e.strides(), (1, rows), "E is a block of whole columns");
        // SAFETY: `rows * cols` entries from the view's start lie in the basis
        // matrix (whole columns, column stride `rows`), which lives in `this` as
        // the other views' matrices do.
        unsafe {
            let data = std::slice::from_raw_parts(e.as_ptr(), rows * cols);
            view(this.as_any(), rows, cols, data)
        }
    }
    /// Dimension of the controllable internal forces.
    #[getter]
    fn internal_forces_dim(&self) -> PyResult<usize> {
        self.need_bases("internal_forces_dim")?;
        Ok(self.ws().subspaces.internal_forces_dim())
    }
    /// Rigid-body motions: a basis `Zrb` of N(P) (nz × dim) and its images `Urb`
    /// (object), `Qrb` (joints), `Lrb` (contact forces), `Trb` (torques); `dim`.
    fn rigid_body_motions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.need_bases("rigid_body_motions")?;
        let rb = rigid_body_motions(&self.ws().qs, &self.ws().subspaces.rb_zr().into_owned());
        let d = PyDict::new(py);
        d.set_item("dim", rb.zrb.ncols())?;
        d.set_item("Zrb", mat(py, &rb.zrb))?;
        d.set_item("Urb", mat(py, &rb.urb))?;
        d.set_item("Qrb", mat(py, &rb.qrb))?;
        d.set_item("Zarb", mat(py, &rb.zarb))?;
        d.set_item("Lrb", mat(py, &rb.lrb))?;
        d.set_item("Trb", mat(py, &rb.trb))?;
        Ok(d)
    }
    /// The quasi-static solution for a synergy reference variation Δz_r (nz):
    /// `delta_u`, `delta_lambda`, `delta_tau`, `delta_q`, `delta_sigma`,
    /// `delta_z`, `delta_qr`.
    fn quasistatic_solution<'py>(
        &self,
        py: Python<'py>,
        delta_zr: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dz = joint_values(delta_zr, "delta_zr")?;
        if dz.len() != self.model.nz() {
            return Err(invalid(
                "delta_zr",
                format!(
                    "has {} values, the grasp has {} synergies",
                    dz.len(),
                    self.model.nz()
                ),
            ));
        }
        if let Some(i) = dz.iter().position(|x| !x.is_finite()) {
            return Err(invalid(&format!("delta_zr[{i}]"), "not finite"));
        }
        if self.status != GraspStatus::Ok {
            return Err(PyRuntimeError::new_err(format!(
                "quasistatic_solution: the grasp is singular (status {})",
                status_name(self.status)
            )));
        }
        let sol = quasistatic_solution(&self.model, &self.ws().qs, &DVector::from_vec(dz));
        let d = PyDict::new(py);
        for (k, v) in [
            ("delta_u", &sol.delta_u),
            ("delta_lambda", &sol.delta_lambda),
            ("delta_tau", &sol.delta_tau),
            ("delta_q", &sol.delta_q),
            ("delta_sigma", &sol.delta_sigma),
            ("delta_z", &sol.delta_z),
            ("delta_qr", &sol.delta_qr),
        ] {
            d.set_item(k, vect(py, v.as_slice()))?;
        }
        Ok(d)
    }
    /// The five quality metrics (`min_singular_value_G`, `isotropy_index`,
    /// `dist_singular_configuration`, `manipulability_ellipsoid_volume`,
    /// `uniformity_of_transformation`) and `singular_configuration`.
    #[getter]
    fn quality<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.ws().metrics();
        let d = PyDict::new(py);
        d.set_item("min_singular_value_G", m.min_singular_value_g)?;
        d.set_item("isotropy_index", m.isotropy_index)?;
        d.set_item("dist_singular_configuration", m.dist_singular_configuration)?;
        d.set_item(
            "manipulability_ellipsoid_volume",
            m.manipulability_ellipsoid_volume,
        )?;
        d.set_item(
            "uniformity_of_transformation",
            m.uniformity_of_transformation,
        )?;
        d.set_item("singular_configuration", m.singular_configuration)?;
        Ok(d)
    }
    /// Kinematic manipulability over the rigid-body motions (identity weights):
    /// `eigenvalues`, `input_directions` (Δz_r), `output_directions` (object);
    /// None when there are no rigid-body motions.
    fn kinematic_manipulability<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        if self.status != GraspStatus::Ok {
            return Ok(None);
        }
        let g = &self.ws().grasp;
        homogeneous_solution(&self.model, g, &self.ws().qs)
            .and_then(|gamma| kinematic_manipulability(&gamma, None, None))
            .map(|m| manipulability_dict(py, &m))
            .transpose()
    }
    /// Force manipulability (identity weights), as `kinematic_manipulability`.
    fn force_manipulability<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if self.status != GraspStatus::Ok {
            return Ok(None);
        }
        let g = &self.ws().grasp;
        homogeneous_solution(&self.model, g, &self.ws().qs)
            .and_then(|gamma| force_manipulability(&gamma, None, None))
            .map(|m| manipulability_dict(py, &m))
            .transpose()
    }
    /// SynGrasp's `SGgraspAnalysis` bases: `active_internal_forces`,
    /// `internal_motions`, `structural_forces`.
    fn grasp_analysis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let ga = grasp_analysis(&self.ws().grasp.g, &self.ws().grasp.j);
        let d = PyDict::new(py);
        d.set_item(
            "active_internal_forces",
            mat(py, &ga.active_internal_forces),
        )?;
        d.set_item("internal_motions", mat(py, &ga.internal_motions))?;
        d.set_item("structural_forces", mat(py, &ga.structural_forces))?;
        Ok(d)
    }
    /// The Ferrari–Canny ε of the linearised friction cones: `epsilon`,
    /// `force_closure`, `mu`, `torsional_coefficient`, `edges`,
    /// `characteristic_length`, `weakest_direction` (6). Friction defaults to the
    /// scenario's `force.mu` (0.5 without a force block), the torsional
    /// coefficient to the scenario's (2 mm in the hand's unit), the edges to the
    /// scenario's `ferrari_canny.edges` (8 without). Releases the GIL.
    #[pyo3(signature = (mu=None, torsional_coefficient=None, edges=None))]
    fn ferrari_canny<'py>(
        &self,
        py: Python<'py>,
        mu: Option<f64>,
        torsional_coefficient: Option<f64>,
        edges: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let tc = torsional_coefficient.unwrap_or(self.epsilon_torsional);
        let mut settings = EpsilonSettings::with_friction(mu.unwrap_or(self.epsilon_mu), tc);
        if let Some(e) = edges.or(self.epsilon_edges) {
            settings.edges = e;
        }
        settings.validate().map_err(|e| {
            let field = e.field.clone();
            field_error(e.to_string(), Some(field))
        })?;
        let eps = py
            .detach(|| ferrari_canny(&self.model, &self.ws().grasp, &settings))
            .map_err(|e| input_error(e.into()))?;
        let d = PyDict::new(py);
        d.set_item("epsilon", eps.epsilon)?;
        d.set_item("force_closure", eps.force_closure)?;
        d.set_item("mu", settings.mu)?;
        d.set_item("torsional_coefficient", tc)?;
        d.set_item("edges", settings.edges)?;
        d.set_item("characteristic_length", eps.characteristic_length)?;
        d.set_item(
            "weakest_direction",
            vect(py, eps.weakest_direction.as_slice()),
        )?;
        Ok(d)
    }
    /// ε with the scenario's friction (`ferrari_canny()["epsilon"]`).
    #[getter]
    fn epsilon(&self, py: Python<'_>) -> PyResult<f64> {
        let d = self.ferrari_canny(py, None, None, None)?;
        d.get_item("epsilon")?
            .ok_or_else(|| PyRuntimeError::new_err("no epsilon"))?
            .extract()
    }
    fn __repr__(&self) -> String {
        format!(
            "Analysis(status {}, nq {}, nz {}, nl {})",
            status_name(self.status),
            self.model.nq(),
            self.model.nz(),
            self.model.nl
        )
    }
}

// ---------------------------------------------------------------- plan, mapping

/// SynGrasp's grasp planner (`graspkit plan`): pregrasps around `object`
/// (`box:X,Y,Z`, `sphere:R`, `cylinder:R,H` in the hand's unit, or a mesh or
/// object file), approach, close, rank by `metric`. The same seed gives the same
/// plan, on any number of `threads` (None: all cores). `torsional_coefficient`
/// (the hand's unit) and `epsilon_edges` are those of `plan
/// --torsional-coefficient` and `--epsilon-edges`. Returns the report as a dict
/// (numpy arrays for vectors and matrices). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (hand, object, samples=100, metric="isotropy", seed=1, mu=0.5, fmin=1.0, fmax=30.0, step=0.02, contact="hard_finger", threads=None, torsional_coefficient=2.0, epsilon_edges=8))]
#[allow(clippy::too_many_arguments)]
fn plan<'py>(
    py: Python<'py>,
    hand: &Bound<'py, PyAny>,
    object: &Bound<'py, PyAny>,
    samples: usize,
    metric: &str,
    seed: u64,
    mu: f64,
    fmin: f64,
    fmax: f64,
    step: f64,
    contact: &str,
    threads: Option<usize>,
    torsional_coefficient: f64,
    epsilon_edges: usize,
) -> PyResult<Bound<'py, PyAny>> {
    use graspkit::planning::{Metric, PlannerSettings};
    let hand = name_or_path(hand, "hand")?;
    let object = name_or_path(object, "object")?;
    let metric = Metric::parse(metric).ok_or_else(|| {
        invalid(
            "metric",
            format!("unknown metric `{metric}` (min_singular_value, isotropy, ellipsoid_volume, dist_singular, uniformity, epsilon, force_margin)"),
        )
    })?;
    let contact: graspkit::ContactType = serde_json::from_value(Value::String(contact.into()))
        .map_err(|_| {
            invalid(
                "contact",
                format!("unknown contact type `{contact}` (hard_finger, soft_finger, complete)"),
            )
        })?;
    let settings = PlannerSettings {
        contact,
        samples,
        seed,
        metric,
        mu,
        fmin,
        fmax,
        step,
        torsional_coefficient,
        epsilon_edges,
        ..Default::default()
    };
    settings
        .validate()
        .map_err(|e| field_error(e.to_string(), Some(e.field.clone())))?;
    if threads == Some(0) {
        return Err(invalid("threads", "must be at least 1"));
    }
    let report = py.detach(|| {
        let run = || graspkit::report::plan::plan_report(&hand, &object, &settings, &|| {});
        match threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| GkInputError::Invalid {
                    field: "threads".into(),
                    message: e.to_string(),
                })?
                .install(run),
            None => run(),
        }
    });
    to_py(py, &report.map_err(input_error)?)
}

/// Human → robot synergy mapping through a virtual object (`graspkit
/// map-synergies`). Returns the report as a dict, with the mapped synergy matrix
/// `S` (robot nq × nz) and the robot posture `q0`. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (robot, robot_q, human=None, human_q=None, human_synergies="santello", synergies=None, human_points=None, robot_points=None, method="sphere"))]
#[allow(clippy::too_many_arguments)]
fn map_synergies<'py>(
    py: Python<'py>,
    robot: &Bound<'py, PyAny>,
    robot_q: &Bound<'py, PyAny>,
    human: Option<&Bound<'py, PyAny>>,
    human_q: Option<&Bound<'py, PyAny>>,
    human_synergies: &str,
    synergies: Option<usize>,
    human_points: Option<String>,
    robot_points: Option<String>,
    method: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let posture = |v: &Bound<'py, PyAny>, field: &str| -> PyResult<String> {
        if let Ok(s) = v.extract::<String>() {
            return Ok(s);
        }
        let q = joint_values(v, field)?;
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(invalid(&format!("{field}[{i}]"), "not finite"));
        }
        Ok(q.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(","))
    };
    let opts = graspkit::report::mapping::MapOptions {
        human: match human {
            Some(h) => name_or_path(h, "human")?,
            None => "paradigmatic".into(),
        },
        human_q: match human_q {
            Some(q) => posture(q, "human_q")?,
            None => "santello_mean".into(),
        },
        human_synergies: human_synergies.to_string(),
        synergies,
        robot: name_or_path(robot, "robot")?,
        robot_q: posture(robot_q, "robot_q")?,
        human_points,
        robot_points,
        method: method.parse().map_err(|e| invalid("method", e))?,
    };
    let run = py
        .detach(|| graspkit::report::mapping::run_mapping(&opts))
        .map_err(|e| match e {
            // The command line's flags are this function's arguments.
            GkInputError::Invalid { field, message } => {
                let f = field.trim_start_matches("--").replace('-', "_");
                invalid(&f, message)
            }
            other => input_error(other),
        })?;
    let d = to_py(py, &run.report)?;
    d.set_item("S", mat(py, run.synergies.s()))?;
    d.set_item("q0", vect(py, run.synergies.q0.as_slice()))?;
    Ok(d)
}

// ---------------------------------------------------------------- recordings

fn decode(schema: &str, data: &[u8]) -> Option<Value> {
    use graspkit::record::decode_cdr;
    use graspkit::ros::msgs::*;
    fn json<T: serde::Serialize + serde::de::DeserializeOwned>(data: &[u8]) -> Option<Value> {
        decode_cdr::<T>(data)
            .ok()
            .and_then(|m| serde_json::to_value(m).ok())
    }
    let schema = graspkit::record::schemas::full_type_name(schema);
    match schema.as_str() {
        s if s == JointState::TYPE => json::<JointState>(data),
        s if s == WrenchStamped::TYPE => json::<WrenchStamped>(data),
        s if s == DiagnosticArray::TYPE => json::<DiagnosticArray>(data),
        s if s == HandContactArray::TYPE => json::<HandContactArray>(data),
        s if s == GraspState::TYPE => json::<GraspState>(data),
        s if s == MarkerArray::TYPE => json::<MarkerArray>(data),
        s if s == GzContacts::TYPE => json::<GzContacts>(data),
        s if s == TfMessage::TYPE => json::<TfMessage>(data),
        _ => None,
    }
}

/// A message read in the background: (topic, log time in ns, schema, the decoded
/// message or its CDR bytes), or the error that ended the read.
enum ReadItem {
    Message(String, u64, String, Result<Value, Vec<u8>>),
    Failed(String),
}

/// Messages read ahead of the consumer: enough to keep the reading thread busy
/// while Python converts, few enough that a large recording is never held decoded.
const READ_AHEAD: usize = 1024;

/// The messages of a recording, read by a thread of its own while Python iterates
/// (`read_recording`). Holds at most [`READ_AHEAD`] decoded messages; dropping it
/// (or `close()`) stops the thread's decoding.
#[pyclass(module = "graspkit._native")]
struct RecordingReader {
    rx: Mutex<Option<std::sync::mpsc::Receiver<ReadItem>>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    path: PathBuf,
}

impl RecordingReader {
    fn finish(&self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        *self.rx.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

impl Drop for RecordingReader {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

#[pymethods]
impl RecordingReader {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    /// The next (topic, log time in ns, schema, message); waits for the reading
    /// thread without the GIL. Raises `OSError` where the read failed (a later file
    /// of a bag that cannot be read), after the messages read before it.
    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let item = py.detach(|| {
            let rx = self.rx.lock().unwrap_or_else(|e| e.into_inner());
            rx.as_ref().and_then(|rx| rx.recv().ok())
        });
        match item {
            None => {
                self.finish();
                Ok(None)
            }
            Some(ReadItem::Failed(e)) => {
                self.finish();
                Err(PyOSError::new_err(format!("{}: {e}", self.path.display())))
            }
            Some(ReadItem::Message(topic, time, schema, msg)) => {
                let msg = match msg {
                    Ok(v) => to_py(py, &v)?,
                    Err(bytes) => PyBytes::new(py, &bytes).into_any(),
                };
                Ok(Some(
                    (topic, time, schema, msg).into_pyobject(py)?.into_any(),
                ))
            }
        }
    }

    /// Stops the read: the thread decodes no further message and the iterator ends.
    fn close(&self) {
        self.finish();
    }
}

/// Every message of a recording (MCAP file, rosbag2 bag directory, sqlite3 bag), as
/// an iterator of (topic, log time in ns, schema, message) read ahead by a thread of
/// its own. A message of a type graspkit knows (its inputs and outputs) is a dict
/// (numpy arrays for numeric arrays); any other, or one that does not decode, its
/// CDR bytes. Damaged chunks are skipped as `graspkit replay` skips them. A path
/// that is not a recording raises `OSError` here; a later file of a bag that cannot
/// be read raises it from the iteration.
#[pyfunction]
fn read_recording(py: Python<'_>, path: PathBuf) -> PyResult<RecordingReader> {
    py.detach(|| graspkit::record::reader::input_files(&path))
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
    let (tx, rx) = std::sync::mpsc::sync_channel(READ_AHEAD);
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let thread_stop = Arc::clone(&stop);
    let thread_path = path.clone();
    std::thread::Builder::new()
        .name("graspkit-read".into())
        .spawn(move || {
            let mut open = true;
            let read = graspkit::record::reader::read_path(&thread_path, |m| {
                if !open || thread_stop.load(std::sync::atomic::Ordering::Relaxed) {
                    open = false;
                    return;
                }
                let decoded = decode(m.schema, m.data).ok_or_else(|| m.data.to_vec());
                let item = ReadItem::Message(
                    m.topic.to_string(),
                    m.log_time,
                    m.schema.to_string(),
                    decoded,
                );
                open = tx.send(item).is_ok();
            });
            if let (Err(e), true) = (read, open) {
                let _ = tx.send(ReadItem::Failed(e.to_string()));
            }
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a reading thread: {e}")))?;
    Ok(RecordingReader {
        rx: Mutex::new(Some(rx)),
        stop,
        path,
    })
}

struct Collect {
    states: Vec<(u64, Value)>,
}

impl graspkit::ros::processor::OutputSink for Collect {
    fn grasp_state(
        &mut self,
        clock: &graspkit::ros::processor::Clock,
        msg: &graspkit::ros::msgs::GraspState,
    ) -> Result<(), String> {
        let v = serde_json::to_value(msg).map_err(|e| e.to_string())?;
        self.states.push((clock.time_ns, v));
        Ok(())
    }
    fn object_wrench(
        &mut self,
        _: &graspkit::ros::processor::Clock,
        _: &graspkit::ros::msgs::WrenchStamped,
    ) -> Result<(), String> {
        Ok(())
    }
    fn markers(
        &mut self,
        _: &graspkit::ros::processor::Clock,
        _: &graspkit::ros::msgs::MarkerArray,
    ) -> Result<(), String> {
        Ok(())
    }
}

impl graspkit::replay::ReplayTap for Collect {
    fn input(
        &mut self,
        _: &graspkit::ros::processor::Clock,
        _: &str,
        _: graspkit::replay::InputMessage<'_>,
    ) {
    }
    fn sent(&self) -> (std::collections::BTreeMap<String, u64>, u64) {
        Default::default()
    }
}

/// Replays a recording through the node's pipeline offline, as `graspkit replay`
/// does: returns (list of (recorded time in ns, GraspState dict), summary dict).
/// `config`: a node config file path, or a dict of config keys; None: the config
/// recorded in the file, else the built-in default. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (path, config=None))]
fn replay<'py>(
    py: Python<'py>,
    path: PathBuf,
    config: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyAny>)> {
    use graspkit::ros::config::NodeConfig;
    let (cfg, source) = match config {
        Some(c) if c.is_instance_of::<PyDict>() => {
            let text: String = py.import("json")?.call_method1("dumps", (c,))?.extract()?;
            (
                NodeConfig::from_yaml(&text, "config").map_err(input_error)?,
                ("config dict".to_string(), text),
            )
        }
        Some(c) => {
            let p: PathBuf = c
                .extract()
                .map_err(|_| invalid("config", "must be a dict, a str or an os.PathLike"))?;
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            (
                NodeConfig::from_path(&p).map_err(input_error)?,
                (p.display().to_string(), text),
            )
        }
        None => match graspkit::replay::recorded_config(&path)
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?
        {
            Some((cfg, text)) => (cfg, ("recorded in the input".to_string(), text)),
            None => (
                NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")
                    .map_err(input_error)?,
                (
                    "built-in config/node.yaml".to_string(),
                    NodeConfig::DEFAULT_YAML.to_string(),
                ),
            ),
        },
    };
    let result = py.detach(|| -> Result<_, String> {
        let robot_description = if cfg.hand_from_robot_description() {
            let urdf = graspkit::replay::recorded_robot_description(&path, &cfg)
                .map_err(|e| e.to_string())?
                .ok_or_else(|| {
                    format!(
                        "hand: robot_description: {} holds no URDF on {}",
                        path.display(),
                        cfg.robot_description_config().topic
                    )
                })?;
            Some(urdf)
        } else {
            None
        };
        let pipeline = match &robot_description {
            Some(urdf) => cfg
                .robot_description_hand(urdf)
                .and_then(|h| cfg.build_pipeline_with_hand(h)),
            None => cfg.build_pipeline(),
        }
        .map_err(|e| e.to_string())?;
        let options = graspkit::replay::ReplayOptions {
            config_source: Some(source),
            robot_description,
            ..Default::default()
        };
        let mut tap = Collect { states: Vec::new() };
        let summary = graspkit::replay::replay_with(
            &path,
            &cfg,
            pipeline,
            &options,
            &mut |_| {},
            Some(&mut tap),
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok((tap.states, summary.to_json()))
    });
    let (states, summary) = result.map_err(PyOSError::new_err)?;
    let list = PyList::empty(py);
    for (t, v) in states {
        list.append((t, to_py(py, &v)?))?;
    }
    Ok((list, to_py(py, &summary)?))
}

/// The version of the graspkit library this module was built from.
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("__version__", VERSION)?;
    m.add_class::<Hand>()?;
    m.add_class::<Grasp>()?;
    m.add_class::<Analysis>()?;
    m.add_function(wrap_pyfunction!(hand_names, m)?)?;
    m.add_function(wrap_pyfunction!(santello, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(map_synergies, m)?)?;
    m.add_function(wrap_pyfunction!(read_recording, m)?)?;
    m.add_class::<RecordingReader>()?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    Ok(())
}
