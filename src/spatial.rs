//! Neighbours without all pairs: a uniform grid over agent positions, shared by separation
//! keeping (Avoid) and the separation metrics (Account).

use glam::Vec2;

/// Swarms up to this size check every pair of agents.
pub const SMALL_SWARM: usize = 64;
/// In larger swarms pairs are found exactly below this distance (the grid's cell), m.
pub const SEPARATION_CELL_M: f32 = 10.0;

/// Calls `f(id_a, id_b, distance)` for every pair of agents closer than `SEPARATION_CELL_M`
/// (every pair at all in swarms of up to `SMALL_SWARM`), each pair once, in an order fixed by
/// positions and ids.
pub fn for_each_near_pair(agents: &[(u32, Vec2)], mut f: impl FnMut(u32, u32, f32)) {
    if agents.len() <= SMALL_SWARM {
        for i in 0..agents.len() {
            for j in i + 1..agents.len() {
                f(agents[i].0, agents[j].0, agents[i].1.distance(agents[j].1));
            }
        }
        return;
    }
    let cell_of = |p: Vec2| ((p.x / SEPARATION_CELL_M).floor() as i32, (p.y / SEPARATION_CELL_M).floor() as i32);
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
                f(id, other, p.distance(q));
            }
            for &(s2, e2) in neighbours.iter().flatten() {
                for &(_, other, q) in &cells[s2..e2] {
                    f(id, other, p.distance(q));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_grid_finds_exactly_the_pairs_brute_force_finds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let agents: Vec<(u32, Vec2)> = (0..800).map(|i| (i, Vec2::new(rng.random_range(-60.0..60.0), rng.random_range(-40.0..40.0)))).collect();
        let mut fast = Vec::new();
        for_each_near_pair(&agents, |a, b, d| {
            if d < SEPARATION_CELL_M {
                fast.push((a.min(b), a.max(b)));
            }
        });
        let mut slow = Vec::new();
        for i in 0..agents.len() {
            for j in i + 1..agents.len() {
                if agents[i].1.distance(agents[j].1) < SEPARATION_CELL_M {
                    slow.push((agents[i].0, agents[j].0));
                }
            }
        }
        fast.sort_unstable();
        slow.sort_unstable();
        assert!(slow.len() > 100, "the test needs close pairs");
        assert_eq!(fast, slow);
    }
}
