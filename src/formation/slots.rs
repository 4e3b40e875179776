//! Where a formation's slots are: pure geometry of the scenario's `FormationSpec` (defined here,
//! re-exported by `scenario`), shared by spawn, guidance and validation. Depends on nothing else
//! in the crate.

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Formation shapes; offsets are in the leader's frame (x forward, y left), m.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
pub enum FormationSpec {
    /// A V behind the leader: rank r sits `r·back_m` behind and `r·lateral_m` to the side,
    /// even followers (2, 4, …) on the left, odd ones (3, 5, …) on the right.
    V {
        /// Distance back per rank, m.
        #[schemars(range(min = 0))]
        back_m: f32,
        /// Distance to the side per rank, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        lateral_m: f32,
    },
    /// A line abreast through the leader, followers alternating left and right.
    Line {
        /// Distance between neighbours, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        spacing_m: f32,
    },
    /// Rows of `columns` behind the leader, `spacing_m` apart, all following the leader.
    Grid {
        /// Distance between rows and between columns, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        spacing_m: f32,
        /// Followers per row.
        #[schemars(range(min = 1))]
        columns: u32,
    },
    /// A tree: agent 1 is the root, each agent leads up to `branching` followers (breadth-first
    /// order), and coordinates are relayed hop by hop, one tick per hop. Each agent sits at the
    /// front centre of its square region, its followers at the front centres of the sub-cells
    /// behind it (a quadtree for branching 4), so nobody flies ahead of the leader; the smallest
    /// cells are `spacing_m` wide. Slots are laid out along the root's heading.
    Tree {
        /// Followers of each agent.
        #[schemars(range(min = 2, max = 64))]
        branching: u32,
        /// Width of the smallest cells, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        spacing_m: f32,
    },
}

/// One follower's slot: whom it follows (0 = the leader, k = the k-th follower) and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slot {
    pub parent: usize,
    /// In the parent's frame, m.
    pub offset: Vec2,
}

/// Slots of `followers` followers, in agent-id order (2, 3, …).
pub fn slots(formation: &FormationSpec, followers: usize) -> Vec<Slot> {
    match formation {
        FormationSpec::Tree { branching, spacing_m } => tree_slots(*branching as usize, *spacing_m, followers),
        _ => (0..followers).map(|k| Slot { parent: 0, offset: flat_offset(formation, k) }).collect(),
    }
}

/// Offset of follower `k` (0-based) of a one-level formation, in the leader's frame.
fn flat_offset(formation: &FormationSpec, k: usize) -> Vec2 {
    let rank = (k / 2 + 1) as f32;
    let side = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    match *formation {
        FormationSpec::V { back_m, lateral_m } => Vec2::new(-rank * back_m, side * rank * lateral_m),
        FormationSpec::Line { spacing_m } => Vec2::new(0.0, side * rank * spacing_m),
        FormationSpec::Grid { spacing_m, columns } => {
            let cols = columns.max(1) as usize;
            let (row, col) = (k / cols + 1, k % cols);
            Vec2::new(-(row as f32) * spacing_m, (col as f32 - (cols as f32 - 1.0) / 2.0) * spacing_m)
        }
        FormationSpec::Tree { .. } => unreachable!("trees have their own layout"),
    }
}

/// The tree's sub-cell grid: the smallest even `g` with `g² ≥ branching` (even, so no child
/// cell centre falls on its parent's).
fn tree_grid(branching: usize) -> usize {
    let mut g = 2;
    while g * g < branching {
        g += 2;
    }
    g
}

/// Depth of the tree that holds `nodes` agents.
pub fn tree_depth(branching: usize, nodes: usize) -> usize {
    let (mut depth, mut capacity, mut level) = (0, 1usize, 1usize);
    while capacity < nodes {
        level = level.saturating_mul(branching);
        capacity = capacity.saturating_add(level);
        depth += 1;
    }
    depth
}

/// Breadth-first tree slots: node i (0 = the leader) follows node (i − 1) / b.
fn tree_slots(branching: usize, spacing: f32, followers: usize) -> Vec<Slot> {
    let b = branching.max(1);
    let g = tree_grid(b);
    let depth = tree_depth(b, followers + 1);
    // Absolute positions (root at the origin), then offsets to each parent.
    let mut pos = vec![Vec2::ZERO; followers + 1];
    let mut level = vec![0usize; followers + 1];
    let mut out = Vec::with_capacity(followers);
    // A child's cell at each level: its parent's region is g^(depth − level(parent)) leaf cells
    // wide (worked out once per level, not once per slot).
    let cells: Vec<f32> = (0..=depth).map(|l| spacing * (g as f32).powi((depth - l) as i32)).collect();
    let half = (g as f32 - 1.0) / 2.0;
    for i in 1..=followers {
        let parent = (i - 1) / b;
        let child = (i - 1) % b;
        level[i] = level[parent] + 1;
        let cell = cells[level[i]];
        let (column, row) = ((child % g) as f32, (child / g) as f32);
        pos[i] = pos[parent] + Vec2::new(-row * cell, (column - half) * cell);
        out.push(Slot { parent, offset: pos[i] - pos[parent] });
    }
    out
}

/// Slot positions of every follower relative to the leader when every agent shares the leader's
/// heading (as at the start), m.
pub fn slot_positions(formation: &FormationSpec, followers: usize) -> Vec<Vec2> {
    let slots = slots(formation, followers);
    let mut abs = vec![Vec2::ZERO; followers + 1];
    for (k, s) in slots.iter().enumerate() {
        abs[k + 1] = abs[s.parent] + s.offset;
    }
    abs.into_iter().skip(1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v_puts_agent_2_left_and_agent_3_right() {
        let s = slot_positions(&FormationSpec::V { back_m: 20.0, lateral_m: 15.0 }, 4);
        assert_eq!(s, vec![Vec2::new(-20.0, 15.0), Vec2::new(-20.0, -15.0), Vec2::new(-40.0, 30.0), Vec2::new(-40.0, -30.0)]);
    }

    #[test]
    fn line_alternates_sides() {
        let s = slot_positions(&FormationSpec::Line { spacing_m: 5.0 }, 3);
        assert_eq!(s, vec![Vec2::new(0.0, 5.0), Vec2::new(0.0, -5.0), Vec2::new(0.0, 10.0)]);
    }

    #[test]
    fn grid_fills_rows_behind_the_leader() {
        let s = slot_positions(&FormationSpec::Grid { spacing_m: 4.0, columns: 3 }, 4);
        assert_eq!(s, vec![Vec2::new(-4.0, -4.0), Vec2::new(-4.0, 0.0), Vec2::new(-4.0, 4.0), Vec2::new(-8.0, -4.0)]);
    }

    #[test]
    fn tree_parents_are_breadth_first() {
        let s = slots(&FormationSpec::Tree { branching: 4, spacing_m: 5.0 }, 20);
        let parents: Vec<usize> = s.iter().map(|s| s.parent).collect();
        assert_eq!(&parents[..8], &[0, 0, 0, 0, 1, 1, 1, 1]);
        assert_eq!(parents[19], 4);
        assert_eq!(tree_depth(4, 21), 2);
        assert_eq!(tree_depth(4, 1_000_001), 10);
    }

    #[test]
    fn tree_slots_are_unique_and_clear_of_each_other() {
        for (b, n) in [(4usize, 340usize), (2, 200), (9, 300)] {
            let p = slot_positions(&FormationSpec::Tree { branching: b as u32, spacing_m: 5.0 }, n);
            let all: Vec<Vec2> = std::iter::once(Vec2::ZERO).chain(p).collect();
            let mut min = f32::INFINITY;
            for i in 0..all.len() {
                for j in i + 1..all.len() {
                    min = min.min(all[i].distance(all[j]));
                }
            }
            assert!(min >= 2.5 - 1e-4, "b = {b}: slots {min} m apart");
        }
    }
}
