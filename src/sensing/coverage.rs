//! What the leaders' sweeps have seen free (beyond the paper): a grid of cells over the arena,
//! marked along each ray of a leader's scan up to its hit (or its range). A low-conscious
//! follower whose path ahead crosses a cell no leader has seen free — hidden behind a nearer
//! obstacle, or never in range — cannot trust the translated map there and senses for itself.
//!
//! The cells reach the followers with the leaders' broadcasts; their bytes are not counted in
//! the message size. Each swarm has its own grid: a follower knows what its own swarm's leaders
//! have seen, not another swarm's.

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::SwarmRanges;
use crate::geometry::unit;

/// Cell size, m.
pub const COVERAGE_CELL_M: f32 = 2.0;
/// One ray in this many is marked (1° at the default 0.2°: rays at most 1.75 m apart at 100 m).
pub const COVERAGE_RAY_STRIDE: usize = 5;

/// Cells seen free by a swarm's leaders, per swarm. Written by `scan_obstacles` (Sense); read
/// by the Adapt stage. Every method takes the agent id whose swarm's grid it is about.
#[derive(Resource, Debug, Clone, Default)]
pub struct Coverage {
    cols: usize,
    /// The grid's far edges, m: `cols` and `rows` cells from the origin.
    far: Vec2,
    swarms: SwarmRanges,
    /// Bits of one swarm's grid, in 64-bit words.
    words: usize,
    /// The swarms' grids one after the other.
    seen: Vec<u64>,
}

impl Coverage {
    /// Unseen grids, one per swarm, over a `width` × `height` m arena with its corner at the origin.
    pub fn new(width_m: f32, height_m: f32, swarms: SwarmRanges) -> Self {
        let cols = (width_m / COVERAGE_CELL_M).ceil().max(1.0) as usize;
        let rows = (height_m / COVERAGE_CELL_M).ceil().max(1.0) as usize;
        let words = (cols * rows).div_ceil(64);
        let far = Vec2::new(cols as f32 * COVERAGE_CELL_M, rows as f32 * COVERAGE_CELL_M);
        Self { cols, far, seen: vec![0; words * swarms.count()], swarms, words }
    }

    /// First bit of the grid of agent `id`'s swarm.
    fn grid_start(&self, id: u32) -> usize {
        self.swarms.of(id) * self.words * 64
    }

    fn seen_bit(&self, start: usize, p: Vec2) -> bool {
        self.cell(p).is_some_and(|i| {
            let b = start + i;
            self.seen[b / 64] & (1 << (b % 64)) != 0
        })
    }

    fn cell(&self, p: Vec2) -> Option<usize> {
        // Inside the grid, tested in metres (for p ≥ 0, ⌊p / cell⌋ < cols exactly when
        // p < cols · cell: the cell is a power of two), so the casts are of values in range
        // (a cast to usize of any f32 cost half of a patrol's instructions).
        if !(p.x >= 0.0 && p.y >= 0.0 && p.x < self.far.x && p.y < self.far.y) {
            return None;
        }
        let (c, r) = ((p.x / COVERAGE_CELL_M) as u32 as usize, (p.y / COVERAGE_CELL_M) as u32 as usize);
        Some(r * self.cols + c)
    }

    /// Marks the cells along a ray of agent `id`'s sensor from `origin` at world angle `angle`,
    /// free for `free_m`.
    pub fn mark_ray(&mut self, id: u32, origin: Vec2, angle: f32, free_m: f32) {
        let (dir, start) = (unit(angle), self.grid_start(id));
        let mut d = 0.0;
        while d < free_m - 0.5 * COVERAGE_CELL_M {
            if let Some(i) = self.cell(origin + dir * d).map(|i| start + i) {
                self.seen[i / 64] |= 1 << (i % 64);
            }
            d += COVERAGE_CELL_M;
        }
    }

    /// Whether cells are kept at all (an empty grid, `Coverage::default()`, marks nothing: the
    /// coverage rule is off).
    pub fn is_kept(&self) -> bool {
        !self.seen.is_empty()
    }

    /// Whether agent `id`'s swarm has seen the cell holding `p` free (outside the arena: no).
    pub fn is_seen(&self, id: u32, p: Vec2) -> bool {
        self.seen_bit(self.grid_start(id), p)
    }

    /// Whether agent `id`'s swarm has seen free every cell along `length_m` ahead of `from`
    /// along `heading`, and `half_width_m` to either side (sampled one cell apart), where
    /// `known` (space a mapped obstacle accounts for) stands in for seen. The path ends at the
    /// first point of its centre line that is known: what lies behind a mapped obstacle is not
    /// where the agent will fly (it bypasses the obstacle).
    pub fn path_seen(&self, id: u32, from: Vec2, heading: f32, length_m: f32, half_width_m: f32, known: impl Fn(Vec2) -> bool) -> bool {
        let (ahead, side, start) = (unit(heading), unit(heading + std::f32::consts::FRAC_PI_2), self.grid_start(id));
        let steps = (length_m / COVERAGE_CELL_M).ceil() as usize;
        for k in 1..=steps {
            let p = from + ahead * (k as f32 * COVERAGE_CELL_M);
            if !self.seen_bit(start, p) {
                return known(p);
            }
            if ![-half_width_m, half_width_m].iter().all(|&w| self.seen_bit(start, p + side * w) || known(p + side * w)) {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_marks_up_to_its_hit_and_a_path_through_unmarked_cells_is_unseen() {
        let mut c = Coverage::new(100.0, 100.0, SwarmRanges::default());
        c.mark_ray(1, Vec2::new(10.0, 50.0), 0.0, 40.0);
        assert!(c.is_seen(7, Vec2::new(11.0, 50.5)) && c.is_seen(7, Vec2::new(47.0, 50.5)));
        assert!(!c.is_seen(7, Vec2::new(51.0, 50.5)), "behind the hit");
        assert!(c.path_seen(7, Vec2::new(10.0, 50.5), 0.0, 30.0, 0.0, |_| false));
        assert!(!c.path_seen(7, Vec2::new(10.0, 50.5), 0.0, 50.0, 0.0, |_| false));
        assert!(!c.path_seen(7, Vec2::new(10.0, 50.5), 0.0, 10.0, 4.0, |_| false), "the sides were never swept");
        // The hit at 40 m is a mapped obstacle reaching 10 m behind it: the path ends there.
        let mapped = |p: Vec2| p.x >= 49.0 && p.x <= 60.0 && (p.y - 50.0).abs() < 6.0;
        assert!(c.path_seen(7, Vec2::new(10.0, 50.5), 0.0, 70.0, 0.0, mapped), "behind a mapped obstacle is not the path");
        assert!(!c.path_seen(7, Vec2::new(10.0, 50.5), 0.0, 70.0, 0.0, |p| p.x >= 55.0), "a gap of unseen cells before the mapped part");
    }

    #[test]
    fn a_swarm_sees_only_what_its_own_leaders_swept() {
        // Swarm 0 is agents 1–4, swarm 1 agents 5 and up.
        let mut c = Coverage::new(100.0, 100.0, SwarmRanges::new(&[1, 5]));
        c.mark_ray(5, Vec2::new(10.0, 50.0), 0.0, 40.0);
        assert!(c.path_seen(9, Vec2::new(10.0, 50.5), 0.0, 30.0, 0.0, |_| false));
        assert!(!c.is_seen(4, Vec2::new(11.0, 50.5)) && !c.path_seen(2, Vec2::new(10.0, 50.5), 0.0, 30.0, 0.0, |_| false));
        c.mark_ray(1, Vec2::new(10.0, 60.0), 0.0, 40.0);
        assert!(c.is_seen(3, Vec2::new(11.0, 60.5)) && !c.is_seen(6, Vec2::new(11.0, 60.5)));
    }
}
