//! Criterion benches of whole ticks: the paper's static scenario, and 10,000 followers in a
//! line abreast. Run: `cargo bench --bench tick`. Figures per machine go in benches/README.md.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use ecoswarm::prelude::*;
use ecoswarm::scenario::FormationSpec;

fn static_scenario() -> LoadedScenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    load(&root.join("scenarios/paper/static.ron"), &root.join("assets")).expect("static scenario")
}

/// The static world with `followers` followers abreast, 5 m apart, every one in radio range.
fn line_scenario(followers: u32) -> LoadedScenario {
    let mut l = static_scenario();
    let s = &mut l.scenario;
    s.swarm.agents = followers + 1;
    s.swarm.formation = FormationSpec::Line { spacing_m: 5.0 };
    s.radio.range_m = Some(1.0e7);
    s.output.record_every_ticks = 1_000_000;
    l
}

/// The static world with `followers` followers in a tree of branching 4, all in radio range.
fn tree_scenario(followers: u32) -> LoadedScenario {
    let mut l = line_scenario(followers);
    l.scenario.swarm.formation = FormationSpec::Tree { branching: 4, spacing_m: 5.0 };
    l
}

/// Times `iters` ticks, starting a fresh run (untimed) whenever a mission ends.
fn time_ticks(loaded: &LoadedScenario, warmup_ticks: u64, iters: u64) -> Duration {
    let fresh = || {
        let mut sim = Simulation::new(loaded, None, None);
        for _ in 0..warmup_ticks {
            sim.step();
        }
        sim
    };
    let mut sim = fresh();
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        if sim.ticks_run() >= sim.total_ticks() {
            sim = fresh();
        }
        let t = Instant::now();
        sim.step();
        total += t.elapsed();
    }
    total
}

fn bench_ticks(c: &mut Criterion) {
    let mut group = c.benchmark_group("tick");
    let paper = static_scenario();
    // From 90 s on, obstacles are in the leader's view and agent 3 is avoiding offline.
    group.bench_function("paper_static_3_agents", |b| b.iter_custom(|iters| time_ticks(&paper, 900, iters)));
    let line = line_scenario(10_000);
    group.sample_size(20).measurement_time(Duration::from_secs(20));
    group.bench_function("line_10000_followers", |b| b.iter_custom(|iters| time_ticks(&line, 10, iters)));
    group.finish();
    // Trees of branching 4 in the static paper world (the `ecoswarm bench` layout), 10^3 to 10^5
    // followers; `ecoswarm bench --followers 1000000` times 10^6 stage by stage.
    let mut group = c.benchmark_group("tree4");
    group.sample_size(10).measurement_time(Duration::from_secs(15));
    for n in [1_000u32, 10_000, 100_000] {
        let tree = tree_scenario(n);
        group.bench_function(format!("{n}_followers"), |b| b.iter_custom(|iters| time_ticks(&tree, 5, iters)));
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench_ticks
}
criterion_main!(benches);
