//! How often the Ferrari–Canny ε leaves the floating-point nearest-facet search:
//! random grasps of the six built-in hands (`support/random_grasps.rs`: random
//! configurations within the joint limits, 3–5 fingertip or link contacts, hard and
//! soft fingers, μ 0.2–1, 4–12 cone edges), each through `wrench_space::epsilon`
//! and checked against the exact search run on its own. Counts, per hand, the
//! grasps the floating-point search left undecided (decided by the exact search
//! instead), those the exact search could not decide either, and wrong answers.
//!
//! ```sh
//! cargo run --release --example epsilon_census            # 10 000 grasps, seed 15
//! cargo run --release --example epsilon_census -- 500 7   # 500 grasps, seed 7
//! ```

#[path = "support/random_grasps.rs"]
mod random_grasps;

use graspkit::quality::epsilon::EpsilonPath;
use random_grasps::{check, Grasps};
use std::collections::BTreeMap;
use std::time::Instant;

#[derive(Default)]
struct Counts {
    grasps: usize,
    closure: usize,
    rank: usize,
    search: usize,
    exact: usize,
    undecided: usize,
    wrong: usize,
    seconds: f64,
    exact_seconds: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args
        .first()
        .map_or(10_000, |a| a.parse().expect("the number of grasps"));
    let seed: u64 = args.get(1).map_or(15, |a| a.parse().expect("the seed"));
    let mut grasps = Grasps::new(seed);
    let mut per_hand: BTreeMap<&str, Counts> = BTreeMap::new();
    let mut exact_cases = Vec::new();
    let mut max_deviation = 0.0f64;
    let mut wrenches = (usize::MAX, 0usize);
    let start = Instant::now();
    for i in 0..n {
        let g = grasps.next_grasp();
        wrenches = (
            wrenches.0.min(g.wrenches.ncols()),
            wrenches.1.max(g.wrenches.ncols()),
        );
        let c = check(&g.wrenches);
        let k = per_hand.entry(g.hand).or_default();
        k.grasps += 1;
        k.seconds += c.seconds;
        match &c.path {
            Ok(EpsilonPath::Rank) => k.rank += 1,
            Ok(EpsilonPath::Search) => k.search += 1,
            Ok(EpsilonPath::Exact) => {
                k.exact += 1;
                k.exact_seconds += c.seconds;
                exact_cases.push(i);
            }
            #[allow(unreachable_patterns)]
            Ok(_) | Err(_) => {
                k.exact += 1;
                k.undecided += 1;
                println!("grasp {i} ({}): undecided: {:?}", g.hand, c.path);
            }
        }
        if c.epsilon > 0.0 {
            k.closure += 1;
        }
        if let Some(why) = &c.wrong {
            k.wrong += 1;
            println!(
                "grasp {i} ({}, {} contacts, {} soft, μ {:.3}, {} edges): WRONG: {why}",
                g.hand, g.contacts, g.soft, g.settings.mu, g.settings.edges
            );
        }
        if c.path.is_ok() {
            max_deviation = max_deviation.max(c.deviation);
        }
    }
    let total = start.elapsed().as_secs_f64();

    println!(
        "ε census: {n} random grasps (seed {seed}), {}–{} primitive wrenches each",
        wrenches.0, wrenches.1
    );
    println!(
        "{:<15} {:>7} {:>8} {:>5} {:>7} {:>10} {:>10} {:>6} {:>10}",
        "hand", "grasps", "closure", "rank", "search", "undecided", "still", "wrong", "ε time s"
    );
    let mut all = Counts::default();
    for (hand, k) in &per_hand {
        println!(
            "{hand:<15} {:>7} {:>8} {:>5} {:>7} {:>10} {:>10} {:>6} {:>10.3}",
            k.grasps, k.closure, k.rank, k.search, k.exact, k.undecided, k.wrong, k.seconds
        );
        all.grasps += k.grasps;
        all.closure += k.closure;
        all.rank += k.rank;
        all.search += k.search;
        all.exact += k.exact;
        all.undecided += k.undecided;
        all.wrong += k.wrong;
        all.seconds += k.seconds;
        all.exact_seconds += k.exact_seconds;
    }
    println!(
        "{:<15} {:>7} {:>8} {:>5} {:>7} {:>10} {:>10} {:>6} {:>10.3}",
        "all",
        all.grasps,
        all.closure,
        all.rank,
        all.search,
        all.exact,
        all.undecided,
        all.wrong,
        all.seconds
    );
    println!(
        "rank: no search (the wrenches do not span R⁶); search: decided by the \
         floating-point search; undecided: left undecided by it, then decided by the \
         exact search unless counted in still"
    );
    println!(
        "exact search: {} grasps, {:.3} s in ε for them ({:.2} ms each); all grasps \
         {:.3} s in ε ({:.3} ms each); {total:.1} s with the checks",
        all.exact,
        all.exact_seconds,
        1e3 * all.exact_seconds / all.exact.max(1) as f64,
        all.seconds,
        1e3 * all.seconds / all.grasps.max(1) as f64,
    );
    println!(
        "largest |ε − exact ε| over the largest coordinate: {max_deviation:.2e}; \
         exact-search grasps (first 20): {:?}",
        &exact_cases[..exact_cases.len().min(20)]
    );
}
