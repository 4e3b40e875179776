//! Neighbours without all pairs: a uniform grid over agent positions, shared by separation
//! keeping (Avoid) and the separation metrics (Account), and the pairs it found after Move.

use bevy_ecs::prelude::Resource;
use glam::Vec2;

/// Pairs of agents near each other in the poses Move produced at tick `for_tick`, each pair
/// once as `(id_a, id_b)`, in the grid's order, with the positions they were found at (by id:
/// a pair's offset is [`Self::offset`], to the bit what the walk measured). Two consumers cut
/// them at two reaches: the separation metric, contacts and separation keeping (a few m) and
/// agent–agent avoidance (its reach, up to 10 m). `within` lists the pairs of the longer
/// reach; those of the shorter are listed apart (`inner`) unless the shorter is the close
/// reach and more than half of avoidance's: then the close consumers read `within` (they test
/// each pair's distance anyway) rather than pairs held twice. (A close list far shorter than
/// avoidance's is not walked in full by its consumers, nor are avoidance's pairs picked out of
/// a longer close list.) The longer reach's pairs stay in `within` tick after tick, so its
/// buffer is reused. Written by `find_neighbour_pairs` (first in Account); read by
/// `measure_safety` (Account) and by the next tick's `push_apart` and `list_agent_neighbours`
/// (Avoid), so the grid is walked once per tick.
#[derive(Resource, Debug, Default)]
pub struct NeighbourPairs {
    /// Every pair within the longer of the two reaches and no other, in the walk's order.
    pub within: Pairs,
    /// Every pair within the shorter reach and no other, when listed apart (`close_reads_inner`
    /// or `avoid_reads_inner`).
    pub inner: Pairs,
    /// The close consumers' pairs are `inner`, else `within`.
    pub close_reads_inner: bool,
    /// Avoidance's pairs are `inner`, else `within`.
    pub avoid_reads_inner: bool,
    /// Every pair whose squared distance is at most this is in the close consumers' list, m².
    pub complete_m2: f32,
    /// Avoidance's reach, m²; −∞: not listed (beacons off, or a reach beyond the grid's cell).
    pub avoid_m2: f32,
    /// Each agent's position when the pairs were found, by id (m); unused ids hold zero.
    pub positions: Vec<Vec2>,
    /// One more than the largest agent id.
    pub ids: usize,
    /// Agents the pairs were found among.
    pub agents: usize,
    pub for_tick: Option<u64>,
}

/// Two agents' ids, `(id_a, id_b)`: a pair of [`NeighbourPairs`].
pub type IdPair = (u32, u32);

impl NeighbourPairs {
    /// The close consumers' pairs, if they are those of the poses of tick `tick` and hold every
    /// pair closer than `radius_m` (maybe farther ones too).
    pub fn complete_for(&self, tick: u64, radius_m: f32) -> Option<&Pairs> {
        (self.for_tick == Some(tick) && radius_m * radius_m <= self.complete_m2).then_some(self.close_pairs())
    }

    /// The pairs within agent–agent avoidance's reach and no other, if they are those of the
    /// poses of tick `tick` and that reach is `reach_m` (m).
    pub fn avoid_for(&self, tick: u64, reach_m: f32) -> Option<&Pairs> {
        (self.for_tick == Some(tick) && reach_m * reach_m == self.avoid_m2).then_some(self.avoid_pairs())
    }

    /// The close consumers' pairs: every pair within `complete_m2`, maybe farther ones too.
    pub fn close_pairs(&self) -> &Pairs {
        if self.close_reads_inner { &self.inner } else { &self.within }
    }

    /// Avoidance's pairs: every pair within `avoid_m2` and no other.
    pub fn avoid_pairs(&self) -> &Pairs {
        if self.avoid_reads_inner { &self.inner } else { &self.within }
    }

    /// Finds the pairs of `agents` (their ids below `ids`) within `close_m2` and `avoid_m2`
    /// (m²) over cells of `cell_m` ([`near_pairs`]) into the lists as the type's doc says, and
    /// keeps the agents' positions.
    pub fn find(&mut self, agents: &[(u32, Vec2)], ids: usize, cell_m: f32, (close_m2, avoid_m2): (f32, f32)) {
        let close_longer = avoid_m2 < close_m2;
        self.close_reads_inner = !close_longer && 4.0 * close_m2 <= avoid_m2;
        self.avoid_reads_inner = close_longer;
        if close_longer {
            near_pairs(agents, cell_m, (close_m2, avoid_m2), &mut self.within, &mut self.inner);
        } else {
            let close_m2 = if self.close_reads_inner { close_m2 } else { f32::NEG_INFINITY };
            near_pairs(agents, cell_m, (close_m2, avoid_m2), &mut self.inner, &mut self.within);
        }
        self.avoid_m2 = avoid_m2;
        self.ids = ids;
        self.positions.clear();
        self.positions.resize(ids, Vec2::ZERO);
        for &(id, p) in agents {
            self.positions[id as usize] = p;
        }
        self.agents = agents.len();
    }

    /// `p_a − p_b` for a pair `(a, b)`, from the positions the pairs were found at (m): the
    /// offset the walk measured, to the bit.
    #[inline]
    pub fn offset(&self, (a, b): IdPair) -> Vec2 {
        self.positions[a as usize] - self.positions[b as usize]
    }
}

/// A list of pairs kept as the consecutive parts that threads filled (one part on one thread);
/// each part's buffer is kept from tick to tick.
#[derive(Debug)]
pub struct Pairs<T = IdPair> {
    parts: Vec<Vec<T>>,
}

impl<T> Default for Pairs<T> {
    fn default() -> Self {
        Self { parts: Vec::new() }
    }
}

impl<T> Pairs<T> {
    /// The parts, in order: looping over each part's slice is the fastest way through.
    pub fn parts(&self) -> &[Vec<T>] {
        &self.parts
    }

    /// The pairs cut into a run per thread when they are enough to wake the pool, else one
    /// ([`pair_runs`], [`runs_for`]).
    pub fn runs(&self) -> Vec<Vec<&[T]>> {
        pair_runs(&self.parts, runs_for(&self.parts))
    }

    /// Gives back what each part holds beyond an eighth more than its pairs: a buffer grown by
    /// doubling would otherwise keep up to twice what a tick needs, tick after tick.
    fn trimmed(&mut self) {
        for part in &mut self.parts {
            let slack = part.len() / 8;
            if part.capacity() > part.len() + slack {
                part.shrink_to(part.len() + slack / 2);
            }
        }
    }

    /// `parts` empty parts, their buffers kept.
    fn cleared(&mut self, parts: usize) -> &mut [Vec<T>] {
        self.parts.resize_with(parts, Vec::new);
        self.parts.iter_mut().for_each(Vec::clear);
        &mut self.parts
    }
}

/// Swarms up to this size check every pair of agents.
pub const SMALL_SWARM: usize = 64;
/// In larger swarms the separation metrics find pairs exactly below this distance (their grid's cell), m.
pub const SEPARATION_CELL_M: f32 = 10.0;

/// Calls `f(id_a, id_b, p_a − p_b)` (m) for every pair of agents closer than `cell_m`
/// (every pair at all in swarms of up to `SMALL_SWARM`), each pair once, in an order fixed by
/// positions and the order of `agents`.
pub fn for_each_near_pair(agents: &[(u32, Vec2)], cell_m: f32, mut f: impl FnMut(u32, u32, Vec2)) {
    if agents.len() <= SMALL_SWARM {
        for i in 0..agents.len() {
            for j in i + 1..agents.len() {
                f(agents[i].0, agents[j].0, agents[i].1 - agents[j].1);
            }
        }
        return;
    }
    match DenseGrid::over(agents, cell_m) {
        Some(grid) => grid.walk(0..grid.w * grid.h, &mut f),
        None => sorted_cells(agents, cell_m, &mut f),
    }
}

/// Agents in cell order over a dense grid of `w × h` cells: cell (x, y) is number x·h + y, so
/// (x, y + 1) is the next number and (x + 1, y + dy) is h + dy further. The sorted agents are
/// kept as one list of (id, position): the counting sort puts each agent in place with one
/// write, where three columns took three scattered writes.
struct DenseGrid {
    /// Cell n's agents are `agents[start[n] .. start[n + 1]]`.
    start: Vec<u32>,
    agents: Vec<(u32, Vec2)>,
    w: usize,
    h: usize,
}

/// `x.floor() as i32`, to the bit (saturating, NaN to 0) without a call to `floorf`.
#[inline]
fn floor_to_i32(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x { t.saturating_sub(1) } else { t }
}

impl DenseGrid {
    /// The grid of `cell_m` cells over `agents`; `None` when they are spread too thinly for
    /// one (more than 8 cells per agent, plus 4,096).
    fn over(agents: &[(u32, Vec2)], cell_m: f32) -> Option<Self> {
        let cell_of = |p: Vec2| (floor_to_i32(p.x / cell_m), floor_to_i32(p.y / cell_m));
        let cells: Vec<(i32, i32)> = agents.iter().map(|&(_, p)| cell_of(p)).collect();
        let lo = cells.iter().fold((i32::MAX, i32::MAX), |a, c| (a.0.min(c.0), a.1.min(c.1)));
        let hi = cells.iter().fold((i32::MIN, i32::MIN), |a, c| (a.0.max(c.0), a.1.max(c.1)));
        let (w, h) = (i64::from(hi.0) - i64::from(lo.0) + 1, i64::from(hi.1) - i64::from(lo.1) + 1);
        (w * h <= 8 * agents.len() as i64 + 4096).then(|| Self::new(agents, &cells, lo, (w as usize, h as usize)))
    }

    /// A counting sort puts agents in cell order (input order within a cell) in linear time.
    fn new(agents: &[(u32, Vec2)], cells: &[(i32, i32)], lo: (i32, i32), (w, h): (usize, usize)) -> Self {
        let number = |c: (i32, i32)| (c.0 - lo.0) as usize * h + (c.1 - lo.1) as usize;
        let mut start = vec![0u32; w * h + 1];
        for &c in cells {
            start[number(c) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        // The agents themselves in cell order, so each cell's are contiguous in memory: each
        // cell's count is taken back as its agents go in, leaving `start` as it was.
        let mut sorted = vec![(0u32, Vec2::ZERO); agents.len()];
        for (&agent, &c) in agents.iter().zip(cells) {
            let n = number(c);
            sorted[start[n] as usize] = agent;
            start[n] += 1;
        }
        // Each `start[n]` now is where cell n ends: shift back by one cell.
        for n in (1..start.len()).rev() {
            start[n] = start[n - 1];
        }
        start[0] = 0;
        Self { start, agents: sorted, w, h }
    }

    /// Cell `n`'s agents (a range `here` of `agents`), where the run of it and the cell above
    /// it ends, and the run of the three cells to the right: the agent at `i` of `here` meets
    /// `i + 1 .. here_and_up_end` and all of `right`. Cell n and the cell above it, (x, y + 1) =
    /// n + 1, are one run; so are the three cells to the right, (x + 1, y − 1 ..= y + 1).
    fn runs(&self, n: usize) -> (std::ops::Range<usize>, usize, std::ops::Range<usize>) {
        let (start, w, h) = (&self.start, self.w, self.h);
        let (x, y) = (n / h, n % h);
        let here_and_up_end = start[if y + 1 < h { n + 2 } else { n + 1 }] as usize;
        let right = if x + 1 < w { start[(x + 1) * h + y.saturating_sub(1)] as usize..start[(x + 1) * h + (y + 2).min(h)] as usize } else { 0..0 };
        (start[n] as usize..start[n + 1] as usize, here_and_up_end, right)
    }

    /// `f(id_a, id_b, p_a − p_b)` for every pair whose first agent is in one of `cells`, in cell
    /// order: with `0..w·h`, every pair closer than a cell, each once.
    fn walk(&self, cells: std::ops::Range<usize>, f: &mut impl FnMut(u32, u32, Vec2)) {
        for n in cells {
            let (here, here_and_up_end, right) = self.runs(n);
            for i in here {
                let (id, p) = self.agents[i];
                for j in (i + 1..here_and_up_end).chain(right.clone()) {
                    let (other, q) = self.agents[j];
                    f(id, other, p - q);
                }
            }
        }
    }

    /// The pairs [`Self::walk`] gives over `cells`, in the same order, into `close` and `avoid`
    /// by their reaches (m², [`keep_pair`]).
    ///
    /// The lists are filled through handles on this thread's stack: their headers sit side by
    /// side in `Pairs::parts`, where a push through them would share cache lines with another
    /// thread's part.
    fn walk_within(&self, cells: std::ops::Range<usize>, reach: (f32, f32), close: &mut Vec<IdPair>, avoid: &mut Vec<IdPair>) {
        let (mut close_here, mut avoid_here) = (std::mem::take(close), std::mem::take(avoid));
        for n in cells {
            let (here, here_and_up_end, right) = self.runs(n);
            for i in here {
                let (id, p) = self.agents[i];
                self.within_of(id, p, i + 1..here_and_up_end, reach, &mut close_here, &mut avoid_here);
                self.within_of(id, p, right.clone(), reach, &mut close_here, &mut avoid_here);
            }
        }
        (*close, *avoid) = (close_here, avoid_here);
    }

    /// `(id, id_j, p − p_j)` for each candidate j of `run` by its distance from `p` into `close`
    /// and `avoid` ([`keep_pair`]), in order, with the arithmetic of `Vec2` (the same bits).
    /// (Writing every candidate and keeping those within reach, without a branch, was slower:
    /// benches/README.md.)
    #[inline(always)]
    fn within_of(&self, id: u32, p: Vec2, run: std::ops::Range<usize>, reach: (f32, f32), close: &mut Vec<IdPair>, avoid: &mut Vec<IdPair>) {
        for &(other, q) in &self.agents[run] {
            keep_pair(id, other, p - q, reach, close, avoid);
        }
    }

    /// The cells cut into `chunks` contiguous ranges holding about as many agents each.
    fn chunks(&self, chunks: usize) -> Vec<std::ops::Range<usize>> {
        let cells = self.w * self.h;
        let per = self.agents.len().div_ceil(chunks.max(1)).max(1) as u32;
        let mut ranges = Vec::with_capacity(chunks);
        let mut from = 0;
        for k in 1..chunks {
            // The first cell whose agents start at or after k shares.
            let to = self.start[..cells].partition_point(|&s| s < k as u32 * per).max(from);
            ranges.push(from..to);
            from = to;
        }
        ranges.push(from..cells);
        ranges
    }
}

/// The pairs `for_each_near_pair` gives, with `reach = (close_m2, avoid_m2)` (m²), as
/// `(id_a, id_b)`: those at most `sqrt(close_m2)` apart into `close`, and those at most
/// `sqrt(avoid_m2)` apart into `avoid`, each in the walk's order (a reach of −∞ fills no list).
/// Over a dense grid of many agents the cells are walked in contiguous chunks, on every thread of the pool when the agents are enough to wake
/// it, each into its own parts in cell order, so the pairs are the same on any number of
/// threads.
pub fn near_pairs(agents: &[(u32, Vec2)], cell_m: f32, reach: (f32, f32), close: &mut Pairs, avoid: &mut Pairs) {
    let grid = if agents.len() <= SMALL_SWARM { None } else { DenseGrid::over(agents, cell_m) };
    let Some(grid) = grid else {
        let (close_part, avoid_part) = (&mut close.cleared(1)[0], &mut avoid.cleared(1)[0]);
        let mut keep = |a, b, delta: Vec2| keep_pair(a, b, delta, reach, close_part, avoid_part);
        if agents.len() <= SMALL_SWARM {
            for_each_near_pair(agents, cell_m, keep)
        } else {
            sorted_cells(agents, cell_m, &mut keep)
        }
        close.trimmed();
        avoid.trimmed();
        return;
    };
    let parallel = crate::parallel::is_parallel(agents.len(), crate::parallel::PARALLEL_MIN_ITEMS);
    let ranges = grid.chunks(if parallel { crate::parallel::chunks() } else { 1 });
    let parts = close.cleared(ranges.len()).iter_mut().zip(avoid.cleared(ranges.len()).iter_mut());
    crate::parallel::map_each(ranges.into_iter().zip(parts).collect(), |(cells, (close_part, avoid_part))| {
        grid.walk_within(cells, reach, close_part, avoid_part)
    });
    close.trimmed();
    avoid.trimmed();
}

/// Puts one pair `delta = p_a − p_b` apart (m) into `close` and `avoid` by their reaches (m²): one
/// comparison for a pair beyond both (most candidates of a grid's cells).
#[inline(always)]
fn keep_pair(a: u32, b: u32, delta: Vec2, (close_m2, avoid_m2): (f32, f32), close: &mut Vec<IdPair>, avoid: &mut Vec<IdPair>) {
    let d2 = delta.length_squared();
    if d2 <= close_m2.max(avoid_m2) {
        if d2 <= avoid_m2 {
            avoid.push((a, b));
        }
        if d2 <= close_m2 {
            close.push((a, b));
        }
    }
}

/// The pairs of `parts`, part after part, cut into `runs` consecutive runs of about as many
/// pairs each (each run a list of slices of the parts).
pub fn pair_runs<T>(parts: &[Vec<T>], runs: usize) -> Vec<Vec<&[T]>> {
    let total: usize = parts.iter().map(Vec::len).sum();
    let per = total.div_ceil(runs.max(1)).max(1);
    let mut out: Vec<Vec<&[T]>> = (0..runs.max(1)).map(|_| Vec::new()).collect();
    let (mut run, mut room) = (0, per);
    for part in parts {
        let mut rest = &part[..];
        while !rest.is_empty() {
            if room == 0 && run + 1 < out.len() {
                (run, room) = (run + 1, per);
            }
            let take = if run + 1 < out.len() { rest.len().min(room) } else { rest.len() };
            out[run].push(&rest[..take]);
            rest = &rest[take..];
            room = room.saturating_sub(take);
        }
    }
    out
}

/// How many runs a walk over `parts` is cut into ([`pair_runs`]): one per thread when the
/// pairs are enough to wake the pool, else one.
pub fn runs_for<T>(parts: &[Vec<T>]) -> usize {
    let total: usize = parts.iter().map(Vec::len).sum();
    if crate::parallel::is_parallel(total, crate::parallel::PARALLEL_MIN_ITEMS) { crate::parallel::threads() } else { 1 }
}

/// The sweep over sorted cells, for agents spread too thinly for a dense grid.
fn sorted_cells(agents: &[(u32, Vec2)], cell_m: f32, f: &mut impl FnMut(u32, u32, Vec2)) {
    let cell_of = |p: Vec2| ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32);
    let mut cells: Vec<((i32, i32), u32, Vec2)> = agents.iter().map(|&(id, p)| (cell_of(p), id, p)).collect();
    cells.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    // Runs of equal cells, in (x, y) order. Each run meets itself and its four "forward"
    // neighbours — (x, y+1) and (x+1, y−1 ..= y+1) — found by a pointer that only moves
    // forward, so the sweep is linear after the sort.
    let mut runs: Vec<((i32, i32), usize, usize)> = Vec::new();
    for (k, c) in cells.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == c.0 => r.2 = k + 1,
            _ => runs.push((c.0, k, k + 1)),
        }
    }
    let mut ahead = 0;
    for (r, &((x, y), start, end)) in runs.iter().enumerate() {
        let mut neighbours: [Option<(usize, usize)>; 4] = [None; 4];
        if let Some(&(cell, s2, e2)) = runs.get(r + 1)
            && cell == (x, y + 1)
        {
            neighbours[0] = Some((s2, e2));
        }
        while ahead < runs.len() && runs[ahead].0 < (x + 1, y - 1) {
            ahead += 1;
        }
        for (slot, dy) in (-1..=1).enumerate() {
            if let Some(&(_, s2, e2)) = runs[ahead..].iter().take(3).find(|q| q.0 == (x + 1, y + dy)) {
                neighbours[slot + 1] = Some((s2, e2));
            }
        }
        for i in start..end {
            let (_, id, p) = cells[i];
            for &(_, other, q) in &cells[i + 1..end] {
                f(id, other, p - q);
            }
            for &(s2, e2) in neighbours.iter().flatten() {
                for &(_, other, q) in &cells[s2..e2] {
                    f(id, other, p - q);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn pairs_found(agents: &[(u32, Vec2)]) -> (Vec<(u32, u32)>, Vec<(u32, u32)>) {
        let mut fast = Vec::new();
        for_each_near_pair(agents, SEPARATION_CELL_M, |a, b, delta| {
            if delta.length_squared() < SEPARATION_CELL_M * SEPARATION_CELL_M {
                fast.push((a.min(b), a.max(b)));
            }
        });
        let mut slow = Vec::new();
        for i in 0..agents.len() {
            for j in i + 1..agents.len() {
                if agents[i].1.distance(agents[j].1) < SEPARATION_CELL_M {
                    slow.push((agents[i].0.min(agents[j].0), agents[i].0.max(agents[j].0)));
                }
            }
        }
        fast.sort_unstable();
        slow.sort_unstable();
        (fast, slow)
    }

    #[test]
    fn the_grid_finds_exactly_the_pairs_brute_force_finds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let agents: Vec<(u32, Vec2)> = (0..800).map(|i| (i, Vec2::new(rng.random_range(-60.0..60.0), rng.random_range(-40.0..40.0)))).collect();
        let (fast, slow) = pairs_found(&agents);
        assert!(slow.len() > 100, "the test needs close pairs");
        assert_eq!(fast, slow);
    }

    /// The dense grid walked in contiguous chunks (as `near_pairs` does on several threads) gives
    /// the same pairs in the same order as one walk over every cell, for any number of chunks.
    #[test]
    fn chunks_of_cells_join_into_the_whole_walk() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let agents: Vec<(u32, Vec2)> = (0..900).map(|i| (i, Vec2::new(rng.random_range(-80.0..80.0), rng.random_range(-30.0..50.0)))).collect();
        let grid = DenseGrid::over(&agents, 10.0).expect("a dense grid");
        let (w, h) = (grid.w, grid.h);
        let mut whole = Vec::new();
        grid.walk(0..w * h, &mut |a, b, d| whole.push((a, b, d)));
        let mut serial = Vec::new();
        for_each_near_pair(&agents, 10.0, |a, b, d| serial.push((a, b, d)));
        assert_eq!(whole, serial);
        assert!(whole.len() > 1000, "the test needs pairs: {}", whole.len());
        for chunks in [1, 2, 3, 8, 64, 5000] {
            let ranges = grid.chunks(chunks);
            assert_eq!(ranges.len(), chunks);
            assert!(ranges.windows(2).all(|r| r[0].end == r[1].start) && ranges[0].start == 0 && ranges[chunks - 1].end == w * h);
            let mut joined = Vec::new();
            for r in ranges {
                grid.walk(r, &mut |a, b, d| joined.push((a, b, d)));
            }
            assert_eq!(joined, whole, "{chunks} chunks");
        }
        // Each of a few chunks holds about its share of the agents.
        let shares: Vec<u32> = grid.chunks(4).iter().map(|r| grid.start[r.end] - grid.start[r.start]).collect();
        assert!(shares.iter().all(|&n| n > 150 && n < 300), "{shares:?}");
    }

    /// `near_pairs` gives the pairs of the whole walk within each reach, in its order (and the
    /// positions kept give the walk's deltas to the bit), in one part or in chunks, the close reach longer
    /// or shorter than avoidance's; and the floor it uses is `f32::floor`'s.
    #[test]
    fn pairs_within_reach_are_the_walks_pairs_within_reach() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let agents: Vec<(u32, Vec2)> = (0..900).map(|i| (i, Vec2::new(rng.random_range(-80.0..80.0), rng.random_range(-30.0..50.0)))).collect();
        let mut whole = Vec::new();
        for_each_near_pair(&agents, 10.0, |a, b, d| whole.push((a, b, d)));
        let within =
            |pairs: &[(u32, u32, Vec2)], m2: f32| -> Vec<(u32, u32, Vec2)> { pairs.iter().filter(|p| p.2.length_squared() <= m2).copied().collect() };
        let ids = |pairs: Vec<(u32, u32, Vec2)>| -> Vec<IdPair> { pairs.into_iter().map(|(a, b, _)| (a, b)).collect() };
        let thin: Vec<(u32, Vec2)> = (0..99).map(|i| (i, Vec2::new((i / 3) as f32 * 1.0e4 + (i % 3) as f32 * 2.0, 0.0))).collect();
        assert!(DenseGrid::over(&thin, 10.0).is_none(), "the test needs a thin spread");
        let grid = DenseGrid::over(&agents, 10.0).expect("a dense grid");
        for (close_m2, avoid_m2) in [(2.5f32 * 2.5, 6.5f32 * 6.5), (5.0 * 5.0, 6.5 * 6.5), (6.5 * 6.5, 2.5 * 2.5), (6.5 * 6.5, f32::NEG_INFINITY)] {
            let (close_want, avoid_want) = (ids(within(&whole, close_m2)), ids(within(&whole, avoid_m2)));
            assert!(close_want.len() > 20 && (avoid_m2 < 0.0 || avoid_want.len() > 20), "the test needs pairs");
            assert_ne!(close_want.len(), avoid_want.len());
            let mut held = NeighbourPairs::default();
            held.find(&agents, agents.len(), 10.0, (close_m2, avoid_m2));
            for &(a, b, delta) in &within(&whole, close_m2) {
                assert_eq!(held.offset((a, b)).to_array().map(f32::to_bits), delta.to_array().map(f32::to_bits));
            }
            // Whichever lists hold them: avoidance reads its pairs and no other, the close
            // consumers theirs among maybe farther ones (one list when the close reach is more
            // than half of avoidance's).
            assert_eq!(held.close_reads_inner, 4.0 * close_m2 <= avoid_m2);
            assert_eq!(held.avoid_pairs().parts().concat(), avoid_want);
            let close_held: Vec<IdPair> =
                held.close_pairs().parts().concat().into_iter().filter(|&p| held.offset(p).length_squared() <= close_m2).collect();
            assert_eq!(close_held, close_want);
            let (mut close, mut avoid) = (Pairs::default(), Pairs::default());
            near_pairs(&agents, 10.0, (close_m2, avoid_m2), &mut close, &mut avoid);
            assert_eq!(close.parts().concat(), close_want);
            assert_eq!(avoid.parts().concat(), avoid_want, "the avoidance pairs, in the walk's order");
            for chunks in [2, 3, 7] {
                let (mut joined_close, mut joined_avoid) = (Vec::new(), Vec::new());
                for r in grid.chunks(chunks) {
                    grid.walk_within(r, (close_m2, avoid_m2), &mut joined_close, &mut joined_avoid);
                }
                assert_eq!((&joined_close, &joined_avoid), (&close_want, &avoid_want), "{chunks} chunks");
            }
            // A few agents (all pairs) and a thin spread (sorted cells) the same way.
            for spread in [&thin[..40], &thin[..]] {
                let mut all = Vec::new();
                for_each_near_pair(spread, 10.0, |a, b, d| all.push((a, b, d)));
                near_pairs(spread, 10.0, (close_m2, avoid_m2), &mut close, &mut avoid);
                assert!(!within(&all, close_m2).is_empty(), "the test needs close pairs");
                assert_eq!(close.parts().concat(), ids(within(&all, close_m2)));
                assert_eq!(avoid.parts().concat(), ids(within(&all, avoid_m2)));
            }
        }
        for x in [0.0f32, -0.0, 0.5, -0.5, -1.0, 1.0, -1.5, 7.9999, -7.9999, 3.0e9, -3.0e9, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -1.0e-30] {
            assert_eq!(floor_to_i32(x), x.floor() as i32, "{x}");
        }
    }

    /// The runs hold every pair once, in order, about as many in each.
    #[test]
    fn pair_runs_cut_the_parts_in_order() {
        let parts: Vec<Vec<(u32, u32, Vec2)>> = [7usize, 0, 30, 1, 12]
            .iter()
            .scan(0u32, |n, &len| {
                let part = (0..len as u32).map(|k| (*n + k, 0, Vec2::ZERO)).collect();
                *n += len as u32;
                Some(part)
            })
            .collect();
        let all: Vec<u32> = parts.iter().flatten().map(|p| p.0).collect();
        for runs in [1, 2, 3, 8, 49, 60] {
            let cut = pair_runs(&parts, runs);
            assert_eq!(cut.len(), runs);
            let joined: Vec<u32> = cut.iter().flatten().flat_map(|s| s.iter()).map(|p| p.0).collect();
            assert_eq!(joined, all, "{runs} runs");
            let per = all.len().div_ceil(runs);
            assert!(cut.iter().all(|r| r.iter().map(|s| s.len()).sum::<usize>() <= per), "{runs} runs");
        }
    }

    #[test]
    fn agents_spread_too_thinly_for_a_dense_grid_are_swept_in_sorted_cells() {
        // Two crowds 1,000 km apart: the bounding box holds far more cells than 8 per agent.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let agents: Vec<(u32, Vec2)> = (0..400)
            .map(|i| (399 - i, Vec2::new(rng.random_range(-30.0..30.0) + if i % 2 == 0 { 1.0e6 } else { 0.0 }, rng.random_range(-30.0..30.0))))
            .collect();
        let (fast, slow) = pairs_found(&agents);
        assert!(slow.len() > 100, "the test needs close pairs");
        assert_eq!(fast, slow);
    }
}
