//! The parallel loops: a system that works on each agent alone runs its loop on every thread of
//! the pool (`--threads`, [`pool::Pool`]), or as a plain loop when there is one. Results never
//! depend on which way or in how many pieces the loop ran (the systems that use it make sure of
//! that: tested by the 1-vs-2-thread byte test); the plain loop only saves the split's cost. A
//! loop walks contiguous runs of table rows as plain column slices ([`for_each_chunk!`],
//! [`rows`]): bevy's per-row parallel fold cost about 500 instructions per follower-step at 10^5
//! on two threads, and its task pool tens of µs per loop to wake (benches/README.md).

mod pool;
mod rows;

pub use rows::{IntoRows, Rows};

/// What the items of a parallel loop report (rarely: a message, a failure), pushed from any
/// thread and taken afterwards in an order that does not depend on the threads.
pub struct Reports<T>(std::sync::Mutex<Vec<T>>);

impl<T> Default for Reports<T> {
    fn default() -> Self {
        Self(std::sync::Mutex::new(Vec::new()))
    }
}

impl<T> Reports<T> {
    pub fn push(&self, report: T) {
        self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(report);
    }

    /// Everything reported, ordered by `key` (which tells any two reports apart).
    pub fn sorted_by_key<K: Ord>(self, key: impl FnMut(&T) -> K) -> Vec<T> {
        let mut all = self.0.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        all.sort_by_key(key);
        all
    }
}

/// What the batches of a parallel loop produce, in batch-sized lists: each batch gathers into
/// its own [`Batch`] (a loop's per-batch state) and hands the list over when it ends, so items
/// are pushed without a lock (a [`Reports`] takes one per item). The lists come back in an
/// order that depends on the threads: the items are taken sorted by a key that tells any two
/// apart.
pub struct Gathered<T>(std::sync::Mutex<Vec<Vec<T>>>);

impl<T> Default for Gathered<T> {
    fn default() -> Self {
        Self(std::sync::Mutex::new(Vec::new()))
    }
}

impl<T> Gathered<T> {
    /// A new batch's list.
    pub fn batch(&self) -> Batch<'_, T> {
        Batch { items: Vec::new(), into: self }
    }

    /// Everything gathered, ordered by `key` (which tells any two items apart).
    pub fn sorted_by_key<K: Ord>(self, key: impl FnMut(&T) -> K) -> Vec<T> {
        let mut all: Vec<T> = self.into_lists().into_iter().flatten().collect();
        all.sort_unstable_by_key(key);
        all
    }

    /// The batches' lists, in no set order.
    fn into_lists(self) -> Vec<Vec<T>> {
        self.0.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// One batch's list of a [`Gathered`]: handed over when the batch ends (dropped).
pub struct Batch<'a, T> {
    items: Vec<T>,
    into: &'a Gathered<T>,
}

impl<T> Batch<'_, T> {
    pub fn push(&mut self, item: T) {
        self.items.push(item);
    }
}

impl<T> Drop for Batch<'_, T> {
    fn drop(&mut self) {
        if !self.items.is_empty() {
            self.into.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(std::mem::take(&mut self.items));
        }
    }
}

/// The thread count set by [`init`] (0 before).
static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();

/// Loops over fewer items than this run as plain loops even with threads: below it, waking the
/// pool and cutting the loop cost more than half the work of the light stages saves. (On bevy's
/// task pool, which cost tens of µs per loop to wake, this was 4,096.) `ECOSWARM_PARALLEL_MIN_ITEMS`
/// overrides it (the 1-vs-2-thread byte test sets 1, so that its small scenarios are split).
pub const PARALLEL_MIN_ITEMS: usize = 512;

/// As [`PARALLEL_MIN_ITEMS`] for loops whose items each cost microseconds.
pub const HEAVY_MIN_ITEMS: usize = 64;

/// `ECOSWARM_PARALLEL_MIN_ITEMS`, read once: when set, it replaces both thresholds.
static MIN_ITEMS_OVERRIDE: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();

/// The pool of the parallel loops, made by [`init`].
static POOL: std::sync::OnceLock<pool::Pool> = std::sync::OnceLock::new();

/// Sets the number of threads the parallel loops use, once per process (later calls keep the
/// first count), and returns the count in force: the thread running the schedule and
/// `threads − 1` workers of the pool beside it.
pub fn init(threads: usize) -> usize {
    *THREADS.get_or_init(|| {
        let threads = threads.max(1);
        POOL.get_or_init(|| pool::Pool::new(threads));
        threads
    })
}

/// Whether a loop over `items` runs on more than one thread: with threads, from `min_items`
/// ([`PARALLEL_MIN_ITEMS`] or [`HEAVY_MIN_ITEMS`]) on, unless the override says otherwise.
pub fn is_parallel(items: usize, min_items: usize) -> bool {
    let min = MIN_ITEMS_OVERRIDE.get_or_init(|| std::env::var("ECOSWARM_PARALLEL_MIN_ITEMS").ok().and_then(|v| v.parse().ok())).unwrap_or(min_items);
    THREADS.get().is_some_and(|&t| t > 1) && items >= min
}

/// Pieces per loop and thread: enough for one thread to take over another's share when that
/// one is held up, few enough that a piece's cost (claiming it, its `init`) stays negligible.
const BATCHES_PER_THREAD: usize = 4;

/// Fewest rows in a piece. Small enough that the bundled scenarios of tens of agents are split
/// into several pieces on two threads (so the 1-vs-2-thread byte test splits them).
const MIN_BATCH: usize = 16;

/// The thread count in force (1 before [`init`]).
pub fn threads() -> usize {
    THREADS.get().copied().unwrap_or(1).max(1)
}

/// How many contiguous chunks a loop split by hand ([`map_each`]) is cut into: as many as a
/// parallel loop's batches (one without threads).
pub fn chunks() -> usize {
    match threads() {
        1 => 1,
        t => t * BATCHES_PER_THREAD,
    }
}

/// `f(item)` for each item (a range of a loop split by hand, with its own output buffer), on
/// every thread of the pool (in place with one item), the results in the order of `items`, so
/// they do not depend on the threads.
pub fn map_each<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync) -> Vec<T> {
    let Some(pool) = POOL.get().filter(|p| p.threads() > 1 && items.len() > 1) else {
        return items.into_iter().map(f).collect();
    };
    let slots: Vec<std::sync::Mutex<(Option<I>, Option<T>)>> = items.into_iter().map(|i| std::sync::Mutex::new((Some(i), None))).collect();
    let lock = |k: usize| slots[k].lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    pool.run(slots.len(), &|k| {
        let item = lock(k).0.take().expect("each item once");
        let out = f(item);
        lock(k).1 = Some(out);
    });
    slots.into_iter().map(|s| s.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner).1.expect("every item ran")).collect()
}

/// [`run_pieces`] with no state: `f(run)` for every run, parallel from `PARALLEL_MIN_ITEMS` rows.
pub fn run_pieces_each<R: Rows>(rows: usize, runs: impl Iterator<Item = R>, f: impl Fn(R) + Sync) {
    run_pieces(rows, PARALLEL_MIN_ITEMS, runs, || (), |_, run| f(run));
}

/// The loop of [`for_each_chunk!`]: `f(&mut state, run)` for every run of `runs` (`rows` rows
/// in all), with one `state = init()` per piece. From `min_items` rows on with threads, the
/// runs are cut into pieces of about `rows / chunks()` rows (at least `MIN_BATCH`) that the
/// pool's threads share; else one plain loop in order.
pub fn run_pieces<R: Rows, S>(
    rows: usize,
    min_items: usize,
    runs: impl Iterator<Item = R>,
    init: impl Fn() -> S + Sync,
    f: impl Fn(&mut S, R) + Sync,
) {
    let pool = POOL.get().filter(|p| p.threads() > 1 && is_parallel(rows, min_items));
    let Some(pool) = pool else {
        let mut state = init();
        runs.for_each(|run| f(&mut state, run));
        return;
    };
    let slots: Vec<std::sync::Mutex<Option<R>>> = pieces_of(rows, runs).into_iter().map(|p| std::sync::Mutex::new(Some(p))).collect();
    pool.run(slots.len(), &|k| {
        let piece = slots[k].lock().unwrap_or_else(std::sync::PoisonError::into_inner).take().expect("each piece once");
        f(&mut init(), piece);
    });
}

/// The pieces the pool's threads share of `runs` (`rows` rows in all): about `rows / chunks()`
/// rows each, at least `MIN_BATCH`. Both [`run_pieces`] and [`run_pieces_into`] cut this way.
fn pieces_of<R: Rows>(rows: usize, runs: impl Iterator<Item = R>) -> Vec<R> {
    rows::pieces(runs.collect(), rows.div_ceil(chunks()).max(MIN_BATCH))
}

/// [`run_pieces`] with each piece's state kept by the caller: `f(&mut states[k], run)` for every
/// run of piece `k`, the pieces cut as `run_pieces` cuts them (one piece for a plain loop), so
/// that the states (a piece's output list) come back in the loop's order whatever the threads.
/// `states` ends with one per piece: those it held are reused (their buffers kept from tick to
/// tick) after `reset`, which each piece runs on its own state before its first run (so a
/// last tick's list is emptied on every thread), new ones are `S::default()`.
pub fn run_pieces_into<R: Rows, S: Send + Default>(
    rows: usize,
    min_items: usize,
    runs: impl Iterator<Item = R>,
    states: &mut Vec<S>,
    reset: impl Fn(&mut S) + Sync,
    f: impl Fn(&mut S, R) + Sync,
) {
    let pool = POOL.get().filter(|p| p.threads() > 1 && is_parallel(rows, min_items));
    let Some(pool) = pool else {
        states.truncate(1);
        if states.is_empty() {
            states.push(S::default());
        }
        reset(&mut states[0]);
        runs.for_each(|run| f(&mut states[0], run));
        return;
    };
    let pieces = pieces_of(rows, runs);
    states.truncate(pieces.len());
    states.resize_with(pieces.len(), S::default);
    let slots: Vec<std::sync::Mutex<Option<(R, &mut S)>>> =
        pieces.into_iter().zip(states.iter_mut()).map(|p| std::sync::Mutex::new(Some(p))).collect();
    pool.run(slots.len(), &|k| {
        let (piece, state) = slots[k].lock().unwrap_or_else(std::sync::PoisonError::into_inner).take().expect("each piece once");
        // Worked on from this thread's stack and put back once: the states lie side by side,
        // and a piece that wrote into its own in place (a list's length at every push) would
        // share cache lines with the pieces beside it on the other threads.
        let mut own = std::mem::take(state);
        reset(&mut own);
        f(&mut own, piece);
        *state = own;
    });
}

/// `for_each_chunk!(query, f)`: `f(run)` for each contiguous run of a query's rows, the run's
/// columns as plain slices ([`IntoRows`]: `&[T]` for `&T`, `&mut [T]` for `&mut T`, whose run is
/// marked changed once), cut into pieces on every thread when there are threads and enough rows
/// ([`run_pieces`]). No per-row item is built and moved through bevy's per-row fold: the loop
/// over a run is the caller's own. The query must be dense (table components, archetype
/// filters), which every agent query is; a sparse one is a bug that the first run of the system
/// shows.
macro_rules! for_each_chunk {
    (@runs $query:expr, $iter:ident, $min_items:expr, $init:expr, $f:expr) => {{
        let rows = $query.iter().len();
        let runs = $query.$iter().expect("a dense query").map($crate::parallel::IntoRows::into_rows);
        $crate::parallel::run_pieces(rows, $min_items, runs, $init, $f)
    }};
    // `init = ..`: `f(&mut state, run)`, with one `state = init()` per piece.
    (mut $query:expr, init = $init:expr, $f:expr $(,)?) => {{
        $crate::parallel::for_each_chunk!(@runs $query, contiguous_iter_mut, $crate::parallel::PARALLEL_MIN_ITEMS, $init, $f)
    }};
    // `heavy`: rows that each cost microseconds (a LiDAR scan) go parallel from
    // `HEAVY_MIN_ITEMS` on.
    (mut $query:expr, heavy, init = $init:expr, $f:expr $(,)?) => {{
        $crate::parallel::for_each_chunk!(@runs $query, contiguous_iter_mut, $crate::parallel::HEAVY_MIN_ITEMS, $init, $f)
    }};
    ($query:expr, init = $init:expr, $f:expr $(,)?) => {{
        $crate::parallel::for_each_chunk!(@runs $query, contiguous_iter, $crate::parallel::PARALLEL_MIN_ITEMS, $init, $f)
    }};
    (mut $query:expr, $f:expr $(,)?) => {{
        let rows = $query.iter().len();
        let runs = $query.contiguous_iter_mut().expect("a dense query").map($crate::parallel::IntoRows::into_rows);
        $crate::parallel::run_pieces_each(rows, runs, $f)
    }};
    ($query:expr, $f:expr $(,)?) => {{
        let rows = $query.iter().len();
        let runs = $query.contiguous_iter().expect("a dense query").map($crate::parallel::IntoRows::into_rows);
        $crate::parallel::run_pieces_each(rows, runs, $f)
    }};
}

pub(crate) use for_each_chunk;

/// The contiguous runs of a query's rows for a plain loop, each run's columns as slices (see
/// [`for_each_chunk!`]).
pub fn runs<'a, 's, D, F>(query: &'a bevy_ecs::system::Query<'_, 's, D, F>) -> bevy_ecs::query::QueryContiguousIter<'a, 's, D::ReadOnly, F>
where
    D: bevy_ecs::query::QueryData,
    D::ReadOnly: bevy_ecs::query::ContiguousQueryData,
    F: bevy_ecs::query::ArchetypeFilter,
{
    query.contiguous_iter().expect("a dense query")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_batch_hands_over_its_list_when_it_ends_and_an_empty_one_hands_over_none() {
        let gathered = Gathered::default();
        {
            let (mut a, mut b, _empty) = (gathered.batch(), gathered.batch(), gathered.batch());
            a.push(1);
            b.push(2);
            a.push(3);
        }
        let mut lists = gathered.into_lists();
        lists.sort();
        assert_eq!(lists, vec![vec![1, 3], vec![2]]);
    }

    #[derive(bevy_ecs::component::Component)]
    struct Count(u32);

    #[derive(bevy_ecs::component::Component)]
    struct Marked;

    /// Adds 1 to every row's count through the chunk loop, and tells how many runs it saw.
    fn count_once(mut rows: bevy_ecs::system::Query<&mut Count>, runs: bevy_ecs::system::ResMut<Runs>) {
        let seen = std::sync::atomic::AtomicUsize::new(0);
        for_each_chunk!(mut rows, |counts| {
            seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            for c in counts.iter_mut() {
                c.0 += 1;
            }
        });
        runs.into_inner().0 = seen.into_inner();
    }

    #[derive(bevy_ecs::resource::Resource, Default)]
    struct Runs(usize);

    #[test]
    fn a_chunk_loop_visits_every_row_of_every_table_once_and_marks_it_changed() {
        // Two threads (unless another test of this process set the count first: then the plain
        // loop is what is checked).
        let threads = init(2);
        let mut world = bevy_ecs::world::World::new();
        world.init_resource::<Runs>();
        let plain: Vec<_> = world.spawn_batch((0..5000).map(|_| Count(0))).collect();
        let marked: Vec<_> = world.spawn_batch((0..3000).map(|_| (Count(0), Marked))).collect();
        let mut schedule = bevy_ecs::schedule::Schedule::default();
        schedule.add_systems(count_once);
        // The system runs a tick after the spawn.
        world.increment_change_tick();
        schedule.run(&mut world);
        use bevy_ecs::change_detection::DetectChanges;
        for &e in plain.iter().chain(&marked) {
            let count = world.entity(e).get_ref::<Count>().expect("a count");
            assert_eq!(count.0, 1);
            // Written by the system, after the spawn that added it.
            assert!(count.last_changed().get() > count.added().get(), "{:?} {:?}", count.last_changed(), count.added());
        }
        // Both tables, each of them cut into batches when the loop ran on two threads.
        let runs = world.resource::<Runs>().0;
        if threads > 1 && is_parallel(8000, PARALLEL_MIN_ITEMS) {
            assert!(runs > 2, "{runs} runs");
        } else {
            assert_eq!(runs, 2);
        }
    }

    #[test]
    fn what_the_batches_gathered_is_taken_in_key_order() {
        let gathered = Gathered::default();
        {
            let (mut a, mut b) = (gathered.batch(), gathered.batch());
            b.push(4);
            a.push(9);
            b.push(1);
        }
        assert_eq!(gathered.sorted_by_key(|&x| x), [1, 4, 9]);
    }

    /// A plain loop (no pool in unit tests) keeps one state: last time's states beyond it are
    /// dropped, it is reset once, and it sees every run in order.
    #[test]
    fn a_plain_loop_fills_one_state_reset_once_with_every_run_in_order() {
        let (a, b) = ([1u32, 2, 3], [4u32, 5]);
        let mut states: Vec<Vec<u32>> = vec![vec![9, 9], vec![8]];
        run_pieces_into(5, usize::MAX, [&a[..], &b[..]].into_iter(), &mut states, Vec::clear, |out, run: &[u32]| out.extend_from_slice(run));
        assert_eq!(states, [vec![1, 2, 3, 4, 5]]);
        let mut fresh: Vec<Vec<u32>> = Vec::new();
        run_pieces_into(0, usize::MAX, std::iter::empty::<&[u32]>(), &mut fresh, Vec::clear, |out, run: &[u32]| out.extend_from_slice(run));
        assert_eq!(fresh, [Vec::<u32>::new()]);
    }
}
