//! Measures clarabel settings of the force optimisation on the replay benchmark's
//! problem (bags/bench_paradigmatic_5contacts.yaml: paradigmatic hand, full
//! actuation, 5 fingertip hard contacts, margin objective, μ 0.5, fmin 1 N, fmax
//! 30 N), along the benchmark's trajectory (Santello synergy 1, open → closed).
//!
//! ```sh
//! # accuracy of candidates against the defaults and a tight reference solve
//! cargo run --release --example force_tuning -- compare 'ir2:ir_max=2' 'rel10:ir_rel=1e-10'
//! # instructions per solve of one candidate (release code with debug info)
//! cargo build --profile profiling --example force_tuning
//! valgrind --tool=callgrind --toggle-collect='*measured_solve*' \
//!   target/profiling/examples/force_tuning measure 'ir2:ir_max=2'
//! ```
//!
//! ```sh
//! # the trajectory's cone programs as JSON, for other solvers (scripts/bench_ecos.py)
//! cargo run --release --example force_tuning -- -n 500 export /tmp/programs.json
//! ```
//!
//! A candidate is `NAME:key=value,...` on top of the optimiser's defaults; keys:
//! ir, ir_max, ir_rel, ir_abs, ir_stop, sreg, sreg_c, sreg_p, dreg, dreg_eps,
//! dreg_delta, eq, eq_max, eq_min, eq_maxs, method, tol, step (clarabel's), warm
//! (`warm=false`: the interior-point method from its cold start at every solve,
//! without the warm active-set method). `default` is the
//! optimiser as it is (margin: refinement off, repeated with it where clarabel
//! does not finish). `compare` also runs `refined` (refinement on) and a tight
//! reference (tolerances 1e-10, refinement to 1e-16; or `$TIGHT`).

use graspkit::analysis::GraspWorkspace;
use graspkit::forces::{ForceOptimizer, ForceSolution};
use graspkit::model::grasp::GraspModel;
use std::hint::black_box;
use std::time::Instant;

const W_ZERO: [f64; 6] = [0.0; 6];
/// A load on the object, SI (N, N·m): 2 N down, a little sideways, small moments.
const W_LOAD: [f64; 6] = [0.5, -0.3, -2.0, 0.01, -0.005, 0.002];

struct Candidate {
    name: String,
    spec: Vec<(String, String)>,
}

fn parse(s: &str) -> Candidate {
    let (name, rest) = s.split_once(':').unwrap_or((s, ""));
    let spec = rest
        .split(',')
        .filter(|kv| !kv.is_empty())
        .map(|kv| {
            let (k, v) = kv.split_once('=').expect("key=value");
            (k.to_string(), v.to_string())
        })
        .collect();
    Candidate {
        name: name.to_string(),
        spec,
    }
}

fn optimizer(model: &GraspModel, c: &Candidate) -> ForceOptimizer {
    let mut o = ForceOptimizer::new(model, settings()).unwrap();
    let mut warm = true;
    let s = o.clarabel_settings_mut();
    for (k, v) in &c.spec {
        let f = || v.parse::<f64>().expect("number");
        let b = || v.parse::<bool>().expect("true|false");
        let u = || v.parse::<u32>().expect("integer");
        match k.as_str() {
            "ir" => s.iterative_refinement_enable = b(),
            "ir_max" => s.iterative_refinement_max_iter = u(),
            "ir_rel" => s.iterative_refinement_reltol = f(),
            "ir_abs" => s.iterative_refinement_abstol = f(),
            "ir_stop" => s.iterative_refinement_stop_ratio = f(),
            "sreg" => s.static_regularization_enable = b(),
            "sreg_c" => s.static_regularization_constant = f(),
            "sreg_p" => s.static_regularization_proportional = f(),
            "dreg" => s.dynamic_regularization_enable = b(),
            "dreg_eps" => s.dynamic_regularization_eps = f(),
            "dreg_delta" => s.dynamic_regularization_delta = f(),
            "eq" => s.equilibrate_enable = b(),
            "eq_max" => s.equilibrate_max_iter = u(),
            "eq_min" => s.equilibrate_min_scaling = f(),
            "eq_maxs" => s.equilibrate_max_scaling = f(),
            "method" => s.direct_solve_method = v.clone(),
            "tol" => {
                s.tol_gap_abs = f();
                s.tol_gap_rel = f();
                s.tol_feas = f();
            }
            "step" => s.max_step_fraction = f(),
            "warm" => warm = b(),
            other => panic!("unknown key {other}"),
        }
    }
    o.set_warm_start(warm);
    o
}

#[path = "support/bench_grasp.rs"]
mod bench_grasp;
use bench_grasp::{equilibrium, force_settings as settings, violation, Trajectory};

#[inline(never)]
fn measured_solve(o: &mut ForceOptimizer, m: &GraspModel, ws: &GraspWorkspace, w: &[f64]) -> u32 {
    o.solve(m, ws, w).unwrap().iterations
}

#[inline(never)]
fn setup_solve(o: &mut ForceOptimizer, m: &GraspModel, ws: &GraspWorkspace, w: &[f64]) -> u32 {
    o.solve(m, ws, w).unwrap().iterations
}

#[derive(Default)]
struct Stats {
    solves: usize,
    optimal: usize,
    reduced: usize,
    retries: usize,
    iters: Vec<u32>,
    d_lambda_default: f64,
    d_margin_default: f64,
    d_lambda_ref: f64,
    d_margin_ref: f64,
    equilibrium: f64,
    violation: f64,
    res_primal: f64,
    res_dual: f64,
    gap_rel: f64,
    times: Vec<f64>,
}

fn compare(cands: Vec<Candidate>, n: usize) {
    // Columns _def compare with the first (clarabel's refinement, the optimiser's
    // default before Refinement::Auto), _ref with the second (tighter tolerances
    // and refinement, or $TIGHT).
    let mut all = vec![
        parse("refined:ir=true"),
        parse(&std::env::var("TIGHT").unwrap_or(
            "tight:tol=1e-10,ir=true,ir_max=50,ir_rel=1e-16,ir_abs=1e-16,ir_stop=1.000001".into(),
        )),
    ];
    all.extend(cands);
    let mut traj = Trajectory::new();
    let (m, _) = traj.set(0, n);
    let mut opts: Vec<[ForceOptimizer; 2]> = all
        .iter()
        .map(|c| [optimizer(m, c), optimizer(m, c)])
        .collect();
    let mut stats: Vec<Stats> = all.iter().map(|_| Stats::default()).collect();
    let s = settings();
    for i in 0..n {
        let (m, ws) = traj.set(i, n);
        for (wi, w) in [W_ZERO, W_LOAD].iter().enumerate() {
            let mut sols: Vec<ForceSolution> = Vec::new();
            for (k, o) in opts.iter_mut().enumerate() {
                let o = &mut o[wi];
                let t0 = Instant::now();
                let sol = o.solve(m, ws, w).unwrap().clone();
                let dt = t0.elapsed().as_secs_f64();
                let st = &mut stats[k];
                st.solves += 1;
                st.times.push(dt);
                st.iters.push(sol.iterations);
                if sol.is_optimal() {
                    st.optimal += 1;
                    st.reduced += sol.reduced_accuracy as usize;
                    st.equilibrium = st.equilibrium.max(equilibrium(ws, &sol, w));
                    st.violation = st.violation.max(violation(&sol, &s));
                } else {
                    eprintln!("{} config {i} w{wi}: {:?}", all[k].name, sol.status);
                }
                let info = o.clarabel_info().unwrap();
                st.res_primal = st.res_primal.max(info.res_primal);
                st.res_dual = st.res_dual.max(info.res_dual);
                st.gap_rel = st.gap_rel.max(info.gap_rel);
                sols.push(sol);
            }
            for k in 0..sols.len() {
                let d = |a: &ForceSolution, b: &ForceSolution| {
                    (
                        (&a.lambda - &b.lambda).amax(),
                        (a.friction_margin - b.friction_margin).abs(),
                    )
                };
                let (dl, dm) = d(&sols[k], &sols[0]);
                let (rl, rm) = d(&sols[k], &sols[1]);
                let st = &mut stats[k];
                st.d_lambda_default = st.d_lambda_default.max(dl);
                st.d_margin_default = st.d_margin_default.max(dm);
                st.d_lambda_ref = st.d_lambda_ref.max(rl);
                st.d_margin_ref = st.d_margin_ref.max(rm);
            }
        }
    }
    println!(
        "{:<14} {:>7} {:>4} {:>5} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
        "candidate", "opt", "red", "itav", "itmx", "dλ_def", "dm_def", "dλ_ref", "dm_ref", "‖Gλ+w‖", "viol", "res_p", "res_d", "gap_rel", "med_us"
    );
    for (k, st) in stats.iter_mut().enumerate() {
        st.retries = opts[k].iter().map(|o| o.refinement_retries()).sum();
    }
    for (c, st) in all.iter().zip(&mut stats) {
        st.times.sort_by(f64::total_cmp);
        let med = st.times[st.times.len() / 2] * 1e6;
        let itav = st.iters.iter().sum::<u32>() as f64 / st.iters.len() as f64;
        let itmx = st.iters.iter().max().unwrap();
        println!(
            "{:<14} {:>7} {:>4} {:>5.2} {:>5} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>7.1}",
            format!("{}{}", c.name, if st.retries > 0 { format!("[r{}]", st.retries) } else { String::new() }),
            format!("{}/{}", st.optimal, st.solves),
            st.reduced,
            itav,
            itmx,
            st.d_lambda_default,
            st.d_margin_default,
            st.d_lambda_ref,
            st.d_margin_ref,
            st.equilibrium,
            st.violation,
            st.res_primal,
            st.res_dual,
            st.gap_rel,
            med
        );
    }
}

fn measure(c: Candidate, n: usize, load: bool) {
    let w = if load { W_LOAD } else { W_ZERO };
    let mut traj = Trajectory::new();
    let (m, ws) = traj.set(0, n);
    let mut o = optimizer(m, &c);
    setup_solve(&mut o, m, ws, &w);
    let mut iters = 0u64;
    let mut by = std::collections::BTreeMap::<&str, usize>::new();
    for i in 1..n {
        let (m, ws) = traj.set(i, n);
        iters += measured_solve(&mut o, m, ws, black_box(&w)) as u64;
        let solver = o.solution().solver.map_or("none", |s| s.as_str());
        *by.entry(solver).or_default() += 1;
    }
    println!(
        "{}: {} measured solves, {:.2} iterations on average, answered by {by:?}",
        c.name,
        n - 1,
        iters as f64 / (n - 1) as f64
    );
}

/// Writes the cone program of each solve along the trajectory (the default
/// optimiser, no load) with the optimiser's objective value and solver, as one
/// JSON document: {"programs": [{rows, cols, a (column-major), b, q, nonneg,
/// soc, objective, solver}, ...]}.
fn export(n: usize, path: &str) {
    let mut traj = Trajectory::new();
    let (m, _) = traj.set(0, n);
    let mut o = optimizer(m, &parse("default"));
    let mut programs = Vec::with_capacity(n);
    for i in 0..n {
        let (m, ws) = traj.set(i, n);
        let sol = o.solve(m, ws, &W_ZERO).unwrap();
        assert!(sol.is_optimal(), "config {i}: {:?}", sol.status);
        let (objective, solver) = (
            sol.objective_value,
            sol.solver.map_or("none", |s| s.as_str()),
        );
        let p = o.conic_program().expect("the program of an optimal solve");
        programs.push(serde_json::json!({
            "rows": p.rows, "cols": p.cols, "a": p.a, "b": p.b, "q": p.q,
            "nonneg": p.nonneg, "soc": p.soc, "objective": objective, "solver": solver,
        }));
    }
    let doc = serde_json::json!({ "programs": programs });
    std::fs::write(path, serde_json::to_string(&doc).unwrap()).unwrap();
    println!("{n} programs written to {path}");
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut n = 300;
    let mut load = false;
    if let Some(p) = args.iter().position(|a| a == "-n") {
        n = args[p + 1].parse().unwrap();
        args.drain(p..p + 2);
    }
    if let Some(p) = args.iter().position(|a| a == "--load") {
        load = true;
        args.remove(p);
    }
    match args.first().map(String::as_str) {
        Some("compare") => compare(args[1..].iter().map(|s| parse(s)).collect(), n),
        Some("measure") => measure(parse(&args[1]), n, load),
        Some("export") => export(n, &args[1]),
        _ => eprintln!(
            "usage: force_tuning [-n N] compare CANDIDATE... | measure [--load] CANDIDATE | export FILE.json"
        ),
    }
}
