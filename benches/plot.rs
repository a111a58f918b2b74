//! Figure rendering for the tripod scenario: building the figure (analysis,
//! optimiser, scene) and drawing it to SVG and to PNG, for one view with the
//! default items and for four views with every item.

use criterion::{criterion_group, criterion_main, Criterion};
use graspkit::formats::scenario::Scenario;
use graspkit::plot::figure::scenario_figure;
use graspkit::plot::{PlotOptions, Show, View};
use std::hint::black_box;

fn bench_plot(c: &mut Criterion) {
    let mut s: Scenario =
        Scenario::from_json(include_str!("../config/scenarios/tripod.json")).unwrap();
    s.base_dir = None;
    let cases = [
        ("iso_default", PlotOptions::default()),
        (
            "all_views_all_items",
            PlotOptions {
                views: View::ALL.to_vec(),
                show: Show::ALL.to_vec(),
                ..Default::default()
            },
        ),
    ];
    let mut group = c.benchmark_group("plot_tripod");
    group.sample_size(20);
    for (name, opts) in &cases {
        group.bench_function(format!("{name}/build"), |b| {
            b.iter(|| black_box(scenario_figure(&s, opts).unwrap()))
        });
        let fig = scenario_figure(&s, opts).unwrap();
        group.bench_function(format!("{name}/svg"), |b| {
            b.iter(|| black_box(fig.to_svg().unwrap()))
        });
        group.bench_function(format!("{name}/png"), |b| {
            b.iter(|| black_box(fig.to_png().unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_plot);
criterion_main!(benches);
