//! The JSON report of `graspkit optimize`: the optimal contact forces of a
//! scenario's grasp under its `force` block (mu, fmin, fmax, w).

use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::forces::{
    ForceObjective, ForceOptimizer, ForceSettings, ForceStatus, OptimizeError, ParticularSolution,
    SolverChoice,
};
use crate::formats::scenario::{ForceBlock, Scenario};
use crate::formats::{InputError, InputResult};
use nalgebra::DVector;
use serde_json::{json, Map, Value};

/// Choices of the command line beyond the scenario's `force` block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizeOptions {
    /// Objective.
    pub objective: ForceObjective,
    /// Particular solution λ₀.
    pub particular: ParticularSolution,
    /// Safety angle of min_normal / min_torque, radians (`None`: the default).
    pub safety_angle: Option<f64>,
    /// Soft-finger torsional coefficient, model length unit (`None`: the default).
    pub torsional_coefficient: Option<f64>,
    /// Which solver answers (default [`SolverChoice::Auto`]).
    pub solver: SolverChoice,
    /// Solve a second time with the same optimiser and report that solve's time as
    /// `resolve_time_us` (default); `false`: one solve, no `resolve_time_us`.
    pub resolve: bool,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions {
            objective: ForceObjective::Margin,
            particular: ParticularSolution::GraspStiffness,
            safety_angle: None,
            torsional_coefficient: None,
            solver: SolverChoice::Auto,
            resolve: true,
        }
    }
}

/// The force optimisation's settings of a scenario's force block (`mu`, `fmin`,
/// `fmax`, the rest at their defaults), checked by [`ForceSettings::validate`].
///
/// # Errors
/// A value that breaks its rule, named in the block (`force.fmin`; the other
/// settings of a rule by their names in the block: `exceeds fmax`).
pub fn force_settings(force: &ForceBlock, length_unit: &str) -> InputResult<ForceSettings> {
    let settings = ForceSettings {
        mu: force.mu,
        fmin: force.fmin,
        fmax: force.fmax,
        torsional_coefficient: force.torsional_coefficient_or_default(length_unit),
        ..ForceSettings::default()
    };
    settings.validate().map_err(|e| InputError::Invalid {
        field: format!("force.{}", e.field),
        message: e.message(),
    })?;
    Ok(settings)
}

fn vec(v: &DVector<f64>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

fn input_error(e: OptimizeError) -> InputError {
    match e {
        // Settings from the scenario's force block are named there, the others
        // by their flags.
        OptimizeError::Setting(e) => {
            let e = e.renamed(|f| match f {
                "mu" | "fmin" | "fmax" => format!("force.{f}"),
                "safety_angle" => "--safety-angle".into(),
                "torsional_coefficient" => "--torsional-coefficient".into(),
                other => other.into(),
            });
            InputError::Invalid {
                message: e.message(),
                field: e.field,
            }
        }
        OptimizeError::Invalid { field, message } => {
            let field = match field.as_str() {
                "w" => "force.w".into(),
                f if f.starts_with("w[") => format!("force.{f}"),
                _ => field,
            };
            InputError::Invalid { field, message }
        }
        OptimizeError::GraspNotReady(_) => InputError::SingularGrasp(e.to_string()),
        OptimizeError::NoFrictionalContact => InputError::Invalid {
            field: "contacts".into(),
            message: e.to_string(),
        },
        other => InputError::Invalid {
            field: "force".into(),
            message: other.to_string(),
        },
    }
}

/// Runs the scenario's analysis, then the force optimisation, and returns the
/// report. An infeasible problem is a report (`status: "infeasible"`), not an
/// error.
///
/// # Errors
/// Invalid scenario or settings (naming the field), a missing `force` block, a
/// singular grasp.
pub fn optimize(scenario: &Scenario, options: &OptimizeOptions) -> InputResult<Value> {
    let (model, q) = scenario.build()?;
    let force = scenario.force.as_ref().ok_or_else(|| InputError::Invalid {
        field: "force".into(),
        message: "optimize needs a force block {mu, fmin, fmax, w}".into(),
    })?;
    let mut settings = ForceSettings {
        objective: options.objective,
        particular: options.particular,
        solver: options.solver,
        ..force_settings(force, &model.hand.length_unit)?
    };
    if let Some(a) = options.safety_angle {
        settings.safety_angle = a;
    }
    if let Some(e) = options.torsional_coefficient {
        settings.torsional_coefficient = e;
    }
    let w = force.w.clone().unwrap_or_else(|| vec![0.0; 6]);
    let mut ws = GraspWorkspace::new(&model);
    match update(&model, &mut ws, q.as_slice())? {
        GraspStatus::Ok => {}
        GraspStatus::SingularGrasp => return Err(InputError::SingularGrasp(
            "G·Kc·Gᵀ is singular: the contacts do not constrain every object motion (add contacts, or use soft-finger/complete contacts)".into(),
        )),
        GraspStatus::SingularHand => {
            return Err(InputError::SingularGrasp(
                "the hand compliance is not positive definite".into(),
            ))
        }
    }
    let mut opt = ForceOptimizer::new(&model, settings).map_err(input_error)?;
    let first = opt.solve(&model, &ws, &w).map_err(input_error)?.clone();
    // A second solve of the same data reuses the optimiser (the dense method's
    // buffers, clarabel's data-update path): the time a control loop sees per
    // update.
    let resolve_us = if options.resolve {
        Some(
            opt.solve(&model, &ws, &w)
                .map_err(input_error)?
                .solve_time
                .as_secs_f64()
                * 1e6,
        )
    } else {
        None
    };
    let sol = first;
    let mut out = Map::new();
    out.insert("name".into(), json!(scenario.name));
    out.insert("status".into(), json!(sol.status.as_str()));
    out.insert("objective".into(), json!(sol.objective.as_str()));
    out.insert(
        "particular_solution".into(),
        json!(opt.settings().particular.as_str()),
    );
    let optimal = sol.is_optimal();
    let or_null = |v: Value| if optimal { v } else { Value::Null };
    out.insert("lambda".into(), or_null(vec(&sol.lambda)));
    out.insert("lambda0".into(), vec(&sol.lambda0));
    out.insert("y".into(), or_null(vec(&sol.y)));
    out.insert(
        "internal_forces_basis".into(),
        or_null(Value::Array(
            (0..sol.basis.nrows())
                .map(|r| Value::Array(sol.basis.row(r).iter().map(|x| json!(x)).collect()))
                .collect(),
        )),
    );
    out.insert("delta_zr".into(), or_null(vec(&sol.delta_zr)));
    out.insert("tau".into(), or_null(vec(&sol.tau)));
    out.insert(
        "contact_angles".into(),
        or_null(json!(sol
            .contacts
            .iter()
            .map(|c| c.angle)
            .collect::<Vec<_>>())),
    );
    out.insert(
        "friction_margin".into(),
        or_null(json!(sol.friction_margin)),
    );
    out.insert(
        "objective_value".into(),
        or_null(json!(sol.objective_value)),
    );
    out.insert(
        "contacts".into(),
        or_null(Value::Array(
            sol.contacts
                .iter()
                .map(|c| {
                    json!({
                        "type": c.kind,
                        "normal_force": c.normal_force,
                        "tangential_force": [c.tangential_force.x, c.tangential_force.y, c.tangential_force.z],
                        "moment": [c.moment.x, c.moment.y, c.moment.z],
                        "mu": c.mu,
                        "margin": c.margin,
                        "angle": c.angle,
                    })
                })
                .collect(),
        )),
    );
    match &sol.status {
        ForceStatus::Optimal => {}
        ForceStatus::Infeasible { binding } => {
            out.insert(
                "infeasible_constraints".into(),
                Value::Array(
                    binding
                        .iter()
                        .map(|b| {
                            json!({"constraint": b.kind.as_str(), "contact": b.contact, "weight": b.weight})
                        })
                        .collect(),
                ),
            );
        }
        ForceStatus::NumericalFailure { reason } => {
            out.insert("reason".into(), json!(reason));
        }
    }
    out.insert("solver".into(), json!(sol.solver.map(|s| s.as_str())));
    out.insert("reduced_accuracy".into(), json!(sol.reduced_accuracy));
    out.insert("iterations".into(), json!(sol.iterations));
    out.insert(
        "internal_forces_dim".into(),
        json!(ws.subspaces.internal_forces_dim()),
    );
    out.insert(
        "solve_time_us".into(),
        json!(sol.solve_time.as_secs_f64() * 1e6),
    );
    if let Some(us) = resolve_us {
        out.insert("resolve_time_us".into(), json!(us));
    }
    let report = Value::Object(out);
    // Every force follows from the load: an overflow is `force.w`'s.
    super::ensure_finite(
        &report,
        &super::FiniteCheck {
            nullable: if optimal { &[] } else { NULL_UNLESS_OPTIMAL },
            inputs: &[("", "force.w")],
        },
    )?;
    Ok(report)
}

/// The keys of the optimize report that are `null` when the problem has no optimum.
const NULL_UNLESS_OPTIMAL: &[&str] = &[
    "lambda",
    "y",
    "internal_forces_basis",
    "delta_zr",
    "tau",
    "contact_angles",
    "friction_margin",
    "objective_value",
    "contacts",
];
