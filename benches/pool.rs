//! What it costs to start a parallel loop: `ecoswarm::parallel::map_each` over 8 empty items on
//! ecoswarm's pool (two threads), against a scope of 8 empty tasks on bevy's task pool (the
//! engine of the loops before the twelfth session), back to back and after the calling thread
//! has worked alone for 100 µs (as between a tick's loops, when a pool's workers may have gone to
//! sleep). Only the loop is timed, not the gap. Run: `cargo bench --bench pool`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

/// The calling thread's own work between two loops.
fn work_alone(gap: Duration) {
    let start = Instant::now();
    while start.elapsed() < gap {
        std::hint::spin_loop();
    }
}

fn time_loops(iters: u64, gap: Duration, run_loop: impl Fn()) -> Duration {
    let mut timed = Duration::ZERO;
    for _ in 0..iters {
        work_alone(gap);
        let start = Instant::now();
        run_loop();
        timed += start.elapsed();
    }
    timed
}

fn bench_loop_start(c: &mut Criterion) {
    ecoswarm::parallel::init(2);
    let bevy = bevy_tasks::TaskPoolBuilder::new().num_threads(2).build();
    let items: Vec<u64> = (0..8).collect();
    let mut group = c.benchmark_group("loop_start");
    for gap_us in [0u64, 100] {
        let gap = Duration::from_micros(gap_us);
        group.bench_function(format!("ecoswarm_pool/gap_{gap_us}us"), |b| {
            b.iter_custom(|iters| {
                time_loops(iters, gap, || {
                    black_box(ecoswarm::parallel::map_each(items.clone(), |x| x + 1));
                })
            })
        });
        group.bench_function(format!("bevy_task_pool/gap_{gap_us}us"), |b| {
            b.iter_custom(|iters| {
                time_loops(iters, gap, || {
                    let out: Vec<u64> = bevy.scope(|scope| {
                        for &x in &items {
                            scope.spawn(async move { x + 1 });
                        }
                    });
                    black_box(out);
                })
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots().measurement_time(Duration::from_secs(3));
    targets = bench_loop_start
}
criterion_main!(benches);
