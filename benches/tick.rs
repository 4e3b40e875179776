//! Criterion benches of whole ticks (the paper's static scenario, 10,000 followers in a line
//! abreast, trees of 10^3 to 10^6 followers) and of each stage of a tick at 10^3 to 10^6
//! followers. Run: `cargo bench --bench tick` (a filter such as `cargo bench --bench tick --
//! stage/translate` runs fewer). Figures per machine go in benches/README.md.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use ecoswarm::prelude::*;
use ecoswarm::scenario::FormationSpec;
use ecoswarm::schedule::SimSystems;

fn static_scenario() -> LoadedScenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    load(&root.join("scenarios/paper/static.ron"), &Assets::Dir(root.join("assets"))).expect("static scenario")
}

/// The static world with `followers` followers abreast, 5 m apart, every one in radio range.
fn line_scenario(followers: u32) -> LoadedScenario {
    let mut l = static_scenario();
    let s = &mut l.scenario;
    s.swarm.agents = followers + 1;
    s.swarm.formation = FormationSpec::Line { spacing_m: 5.0 };
    s.radio.range_m = Some(1.0e7);
    s.output.record_every_ticks = 1_000_000;
    // The paper's scheme, as in `ecoswarm bench`: with the coverage rule on, a formation far
    // wider than the leader's view mostly senses, and these benches would time sensing.
    s.mode.sense_unseen_path = false;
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
    for n in [1_000u32, 10_000, 100_000, 1_000_000] {
        let tree = tree_scenario(n);
        group.bench_function(format!("{n}_followers"), |b| b.iter_custom(|iters| time_ticks(&tree, 5, iters)));
    }
    group.finish();
}

/// Ticks of the crowded world a stage bench samples (the first 30 s: obstacle 1 in view) before
/// it starts a fresh run, untimed.
const STAGE_WINDOW_TICKS: u64 = 300;

/// Times one stage of `iters` ticks of a tree run (whole ticks run; only `stage` is counted).
fn time_stage(sim: &mut Simulation, crowd: &LoadedScenario, stage: SimSystems, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    let mut started = Instant::now();
    for _ in 0..iters {
        if sim.ticks_run() >= STAGE_WINDOW_TICKS {
            *sim = Simulation::new_split(crowd, None, None);
        }
        sim.step_stages(|s, done| {
            if s == stage {
                if done {
                    total += started.elapsed();
                } else {
                    started = Instant::now();
                }
            }
        });
    }
    total
}

fn bench_stages(c: &mut Criterion) {
    for n in [1_000u32, 10_000, 100_000, 1_000_000] {
        let mut group = c.benchmark_group(format!("stage_{n}"));
        group.sample_size(10).measurement_time(Duration::from_secs(if n >= 1_000_000 { 1 } else { 5 })).warm_up_time(Duration::from_millis(500));
        // The world of `ecoswarm bench --followers n`: obstacle 1 in the leader's view from the
        // first tick.
        let mut crowd = static_scenario();
        ecoswarm::experiments::crowd_paper_world(&mut crowd, "tree:4", FormationSpec::Tree { branching: 4, spacing_m: 5.0 }, n, STAGE_WINDOW_TICKS)
            .expect("bench world");
        let mut sim = Simulation::new_split(&crowd, None, None);
        for stage in SimSystems::ORDER {
            group.bench_function(format!("{stage:?}").to_lowercase(), |b| b.iter_custom(|iters| time_stage(&mut sim, &crowd, stage, iters)));
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench_ticks, bench_stages
}
criterion_main!(benches);
