//! Reciprocal agent–agent avoidance: each agent's neighbours within avoidance reach, listed
//! once per tick, and the ORCA half-planes they give (`orca.rs`). A neighbour is known from its
//! latest beacon (`comms::Beacons`), dead-reckoned to now: its believed position and velocity,
//! never its true pose, and no sensor is needed.
//!
//! Responsibility: two agents that both avoid take half of the move each; a swarm's leader
//! holds its course through its own followers (they take all of it) but shares with agents of
//! other swarms; an agent turning on the spot (its beacon says so) cannot move this step, so
//! its neighbours take all of it.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::orca::{HalfPlane, Mover, half_plane};
use crate::agent::{AgentId, Pose, SwarmParams, SwarmRanges};
use crate::comms::Beacons;
use crate::spatial::{NeighbourPairs, SEPARATION_CELL_M, for_each_near_pair};

/// The longest agent–agent horizon, s.
pub const AGENT_HORIZON_S: f32 = 2.0;

/// The agent–agent horizon τ, s: `AGENT_HORIZON_S`, shortened so that the reach
/// `min_separation + 2 · max_speed · τ` stays within the neighbour grid's cell (so large swarms
/// find every neighbour that matters in the pairs Account already lists), but at least 0.5 s.
pub fn agent_horizon_s(swarm: &SwarmParams) -> f32 {
    ((SEPARATION_CELL_M - swarm.min_separation) / (2.0 * swarm.max_speed)).clamp(0.5, AGENT_HORIZON_S)
}

/// Beyond this distance, m, no pair of velocities within top speed brings two agents within
/// `min_separation` inside the horizon: such a neighbour gives no constraint.
pub fn agent_reach_m(swarm: &SwarmParams) -> f32 {
    swarm.min_separation + 2.0 * swarm.max_speed * agent_horizon_s(swarm)
}

/// Each agent's neighbours within `agent_reach_m`, by true position (who is near enough to
/// matter; what an agent uses of them is their beacon), in compressed rows by agent id.
/// Written by `list_agent_neighbours` (Avoid); read by `steer_agents`.
#[derive(Resource, Debug, Default)]
pub struct AgentNeighbours {
    /// Agent `id`'s neighbours are `ids[start[id] .. start[id + 1]]`.
    start: Vec<u32>,
    ids: Vec<u32>,
    /// What each agent's latest beacon says of it now, by agent id: dead-reckoned once per tick
    /// for every agent that asks (about 15 neighbours each in a crowded formation).
    pub heard: Vec<Heard>,
}

/// An agent as its latest beacon tells it at this tick: position dead-reckoned to now m (the
/// same arithmetic as `Beacon::position_at`), velocity m/s, and whether it leads or is turning
/// on the spot. `known` is false when it was never heard or is lost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Heard {
    pub position: Vec2,
    pub velocity: Vec2,
    pub known: bool,
    pub leads: bool,
    pub turning: bool,
}

impl Heard {
    /// Every agent's latest beacon, at `t_s`, by agent id.
    pub fn table(beacons: &Beacons, t_s: f64, out: &mut Vec<Heard>) {
        out.clear();
        out.extend(beacons.by_id.iter().map(|b| match b {
            Some(b) => Heard { position: b.position_at(t_s), velocity: b.velocity, known: true, leads: b.leads, turning: b.turning },
            None => Heard::default(),
        }));
    }
}

impl AgentNeighbours {
    /// The neighbours of agent `id` (none for an id it does not hold).
    pub fn of(&self, id: u32) -> &[u32] {
        let i = id as usize;
        if i + 1 >= self.start.len() {
            return &[];
        }
        &self.ids[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Rebuilds the rows from the pairs `(a, b, p_a − p_b)` among ids below `ids` (in parts,
    /// walked part after part) that are at most `sqrt(reach_m2)` apart. With threads, each
    /// thread fills the rows of its own range of ids (walking every pair, writing only its
    /// rows), so each row is filled in the pairs' order whatever the threads.
    fn fill(&mut self, ids: usize, parts: &[Vec<(u32, u32, Vec2)>], reach_m2: f32) {
        let shares = if crate::parallel::is_parallel(ids, crate::parallel::PARALLEL_MIN_ITEMS) { crate::parallel::threads() } else { 1 };
        self.fill_in_shares(ids, parts, reach_m2, shares);
    }

    /// [`Self::fill`] with the ids cut into `shares` ranges (one loop each, on the pool's threads).
    fn fill_in_shares(&mut self, ids: usize, parts: &[Vec<(u32, u32, Vec2)>], reach_m2: f32, shares: usize) {
        let shares = shares.clamp(1, ids.max(1));
        let bounds: Vec<usize> = (0..=shares).map(|k| k * ids / shares).collect();
        // Walked twice, to count and then to place: `start[id + 1]` counts row `id`.
        self.start.clear();
        self.start.resize(ids + 1, 0);
        let mut counts: Vec<(usize, &mut [u32])> = Vec::with_capacity(shares);
        let mut rest = &mut self.start[1..];
        for k in 0..shares {
            let (mine, after) = rest.split_at_mut(bounds[k + 1] - bounds[k]);
            counts.push((bounds[k], mine));
            rest = after;
        }
        crate::parallel::map_each(counts, |(first, rows)| {
            // Ids below `first` wrap round to far beyond the rows: one comparison per end.
            let mut count = |id: u32| {
                if let Some(n) = rows.get_mut((id as usize).wrapping_sub(first)) {
                    *n += 1;
                }
            };
            for_each_within(parts, reach_m2, |a, b| {
                count(a);
                count(b);
            });
        });
        for k in 1..self.start.len() {
            self.start[k] += self.start[k - 1];
        }
        self.ids.clear();
        self.ids.resize(self.start[ids] as usize, 0);
        // `start[id]` is row `id`'s cursor while placing, so it ends at the row's end (the next
        // row's start); moved up by one row afterwards. Within a row, neighbours come in the
        // pairs' order: fixed by positions and ids alone.
        let ends: Vec<usize> = bounds.iter().map(|&id| self.start[id] as usize).collect();
        let mut places: Vec<(usize, &mut [u32], usize, &mut [u32])> = Vec::with_capacity(shares);
        let (mut cursors, mut slots) = (&mut self.start[..ids], &mut self.ids[..]);
        for k in 0..shares {
            let (mine, after) = cursors.split_at_mut(bounds[k + 1] - bounds[k]);
            let (my_slots, later) = slots.split_at_mut(ends[k + 1] - ends[k]);
            places.push((bounds[k], mine, ends[k], my_slots));
            (cursors, slots) = (after, later);
        }
        crate::parallel::map_each(places, |(first, cursors, base, slots)| {
            let mut place = |me: u32, other: u32| {
                if let Some(cursor) = cursors.get_mut((me as usize).wrapping_sub(first)) {
                    slots[*cursor as usize - base] = other;
                    *cursor += 1;
                }
            };
            for_each_within(parts, reach_m2, |a, b| {
                place(a, b);
                place(b, a);
            });
        });
        self.start.copy_within(..ids, 1);
        self.start[0] = 0;
    }
}

/// `f(a, b)` for each pair `(a, b, p_a − p_b)` of `parts` at most `sqrt(reach_m2)` apart, in
/// order: plain loops over each part's slice.
fn for_each_within(parts: &[Vec<(u32, u32, Vec2)>], reach_m2: f32, mut f: impl FnMut(u32, u32)) {
    for part in parts {
        for &(a, b, delta) in part {
            if delta.length_squared() <= reach_m2 {
                f(a, b);
            }
        }
    }
}

/// Lists each agent's neighbours within avoidance reach from last tick's `NeighbourPairs` (the
/// poses this tick starts from); on the first tick, or when the pairs do not reach that far,
/// through the uniform grid. Nothing when beacons are off: then nobody knows a neighbour.
pub(crate) fn list_agent_neighbours(
    clock: Res<crate::time::SimClock>,
    swarm: Res<SwarmParams>,
    beacons: Res<Beacons>,
    near: Res<NeighbourPairs>,
    agents: Query<(&AgentId, &Pose)>,
    mut neighbours: ResMut<AgentNeighbours>,
) {
    if beacons.period_ticks == 0 {
        return;
    }
    Heard::table(&beacons, clock.t_s, &mut neighbours.heard);
    let reach = agent_reach_m(&swarm);
    let reach2 = reach * reach;
    if let Some(pairs) = clock.tick.checked_sub(1).and_then(|last| near.complete_for(last, reach)) {
        neighbours.fill(near.ids, pairs.parts(), reach2);
        return;
    }
    let positions: Vec<(u32, Vec2)> = agents.iter().map(|(id, p)| (id.0, p.position)).collect();
    let mut within = Vec::new();
    for_each_near_pair(&positions, SEPARATION_CELL_M.max(reach), |a, b, delta| {
        if delta.length_squared() <= reach2 {
            within.push((a, b, delta));
        }
    });
    neighbours.fill(positions.iter().map(|p| p.0 as usize).max().unwrap_or(0) + 1, &[within], reach2);
}

/// Who an agent is, for the half-planes of its neighbours.
#[derive(Debug, Clone, Copy)]
pub struct Avoider<'a> {
    pub id: u32,
    /// Believed position m, and the velocity it flew last tick m/s.
    pub me: Mover,
    /// Whether it is its swarm's leader (it then ignores its own swarm).
    pub leads: bool,
    pub swarms: &'a SwarmRanges,
}

/// Each neighbour in `list` whose beacon is known (`heard`, by id) and that `a` gives way to, as
/// it is now (dead-reckoned from its beacon), with `a`'s share of the move: what
/// [`agent_planes`] and [`all_clear`] both walk.
fn each_neighbour(a: Avoider, list: &[u32], heard: &[Heard], swarm: &SwarmParams, mut f: impl FnMut(Mover, f32) -> bool) -> bool {
    let reach = agent_reach_m(swarm);
    let reach2 = reach * reach;
    // With one swarm every neighbour is of the agent's own.
    let single = a.swarms.is_single();
    let mine = a.swarms.of(a.id);
    for &other in list {
        let Some(b) = heard.get(other as usize).filter(|h| h.known) else { continue };
        let same_swarm = single || a.swarms.of(other) == mine;
        let responsibility = match (a.leads, same_swarm, b.leads) {
            (true, true, _) => continue,
            (false, true, true) => 1.0,
            // A neighbour turning on the spot does not fly this step: all of the move is `a`'s.
            _ if b.turning => 1.0,
            _ => 0.5,
        };
        let position = b.position;
        if position.distance_squared(a.me.position) > reach2 {
            continue;
        }
        if !f(Mover { position, velocity: b.velocity }, responsibility) {
            return false;
        }
    }
    true
}

/// Appends to `out` the ORCA half-plane of every neighbour in `list` whose beacon is known
/// (`heard`, by id), combined radius `min_separation`, horizon `agent_horizon_s`.
pub fn agent_planes(a: Avoider, list: &[u32], heard: &[Heard], dt_s: f32, swarm: &SwarmParams, out: &mut Vec<HalfPlane>) {
    let tau = agent_horizon_s(swarm);
    each_neighbour(a, list, heard, swarm, |other, responsibility| {
        out.push(half_plane(a.me, other, swarm.min_separation, tau, dt_s, responsibility));
        true
    });
}

/// How many half-planes [`agent_planes`] would give, if every velocity within `slack` (m/s) of
/// `a.me.velocity` lies in all of them (`orca::clear_within`); `None` if that is not certain.
/// Velocities that are clear so give the same solution with these planes as without them, so
/// the common case (a formation in cruise, nobody on a collision course) needs no plane.
pub fn all_clear(a: Avoider, list: &[u32], heard: &[Heard], swarm: &SwarmParams, slack: f32) -> Option<usize> {
    let bound = super::orca::ClearBound::new(a.me, swarm.min_separation, agent_horizon_s(swarm), slack);
    let mut count = 0;
    each_neighbour(a, list, heard, swarm, |other, responsibility| {
        count += 1;
        bound.holds(other, responsibility)
    })
    .then_some(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comms::Beacon;

    fn params() -> SwarmParams {
        super::super::test_swarm(2.0)
    }

    /// Rows filled by several threads, each its own range of ids, are the rows one loop fills.
    #[test]
    fn rows_filled_in_shares_are_the_rows_of_one_loop() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let agents: Vec<(u32, Vec2)> =
            (0..900).map(|i| (2 * (899 - i) + 1, Vec2::new(rng.random_range(-80.0..80.0), rng.random_range(-40.0..40.0)))).collect();
        let mut pairs = (Vec::new(), Vec::new());
        crate::spatial::for_each_near_pair(&agents, 10.0, |a, b, d| if a % 3 == 0 { pairs.0.push((a, b, d)) } else { pairs.1.push((a, b, d)) });
        let parts = [pairs.0, pairs.1];
        let ids = 2 * 900 + 3;
        let mut one = AgentNeighbours::default();
        one.fill_in_shares(ids, &parts, 7.0 * 7.0, 1);
        let listed: usize = (0..ids as u32).map(|id| one.of(id).len()).sum();
        assert!(listed > 2000, "the test needs neighbours: {listed}");
        for shares in [2, 3, 7] {
            let mut split = AgentNeighbours::default();
            split.fill_in_shares(ids, &parts, 7.0 * 7.0, shares);
            assert_eq!((&split.start, &split.ids), (&one.start, &one.ids), "{shares} shares");
        }
    }

    #[test]
    fn rows_list_each_pair_both_ways_in_pair_order() {
        let mut n = AgentNeighbours::default();
        n.fill(5, &[[(1, 2), (3, 1), (2, 4)].map(|(a, b)| (a, b, Vec2::ZERO)).to_vec()], 1.0);
        assert_eq!(n.of(1), &[2, 3]);
        assert_eq!(n.of(2), &[1, 4]);
        assert_eq!(n.of(3), &[1]);
        assert_eq!(n.of(4), &[2]);
        assert!(n.of(0).is_empty() && n.of(9).is_empty());
    }

    #[test]
    fn the_horizon_keeps_the_reach_inside_the_grid_cell() {
        let swarm = params();
        // (10 − 2) / (2 · 2) = 2 s: exactly the longest horizon, reach 2 + 2·2·2 = 10 m.
        assert_eq!(agent_horizon_s(&swarm), 2.0);
        assert_eq!(agent_reach_m(&swarm), 10.0);
        let fast = SwarmParams { max_speed: 4.0, ..swarm };
        assert_eq!(agent_horizon_s(&fast), 1.0);
        assert_eq!(agent_reach_m(&fast), 10.0);
    }

    /// Two followers flying head-on at 2 m/s, 6 m apart: each moves half the way out of the
    /// other's velocity obstacle, so the pair is symmetric; a leader ignores its own follower,
    /// and a follower takes all of the move against its leader.
    #[test]
    fn head_on_followers_share_and_a_leader_is_given_way_to() {
        let swarm = params();
        let swarms = SwarmRanges::default();
        let mut beacons = Beacons { by_id: vec![None; 3], period_ticks: 1 };
        beacons.by_id[1] = Some(Beacon { position: Vec2::new(0.0, 0.0), velocity: Vec2::new(2.0, 0.0), sent_s: 0.0, leads: false, turning: false });
        beacons.by_id[2] = Some(Beacon { position: Vec2::new(6.0, 0.0), velocity: Vec2::new(-2.0, 0.0), sent_s: 0.0, leads: false, turning: false });
        let start = [Vec2::ZERO, Vec2::ZERO, Vec2::new(6.0, 0.0)];
        let flying = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(-2.0, 0.0)];
        let me = |id: u32| Avoider { id, me: Mover { position: start[id as usize], velocity: flying[id as usize] }, leads: false, swarms: &swarms };
        let (mut one, mut two) = (Vec::new(), Vec::new());
        agent_planes(me(1), &[2], &heard(&beacons), 0.1, &swarm, &mut one);
        agent_planes(me(2), &[1], &heard(&beacons), 0.1, &swarm, &mut two);
        assert_eq!((one.len(), two.len()), (1, 1));
        // Mirror images through the origin of velocity space (the pair is point-symmetric).
        assert!((one[0].point + two[0].point).length() < 1e-5, "{one:?} {two:?}");
        assert!((one[0].direction + two[0].direction).length() < 1e-5);
        // Flying on head-on violates each plane; the solution keeps them 2 m apart over 2 s.
        assert!(one[0].violation(Vec2::new(2.0, 0.0)) > 0.0);
        let v1 = super::super::orca::solve(&one, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        let v2 = super::super::orca::solve(&two, 0, swarm.max_speed, Vec2::new(-2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, v1, Vec2::new(6.0, 0.0), v2, 2.0);
        assert!(closest >= 2.0 - 1e-3, "they pass {closest} m apart with {v1} and {v2}");
        // A leader (agent 1) ignores its follower; the follower does all of the move.
        beacons.by_id[1].as_mut().unwrap().leads = true;
        let mut leader = Vec::new();
        agent_planes(Avoider { leads: true, ..me(1) }, &[2], &heard(&beacons), 0.1, &swarm, &mut leader);
        assert!(leader.is_empty());
        let mut follower = Vec::new();
        agent_planes(me(2), &[1], &heard(&beacons), 0.1, &swarm, &mut follower);
        let v2 = super::super::orca::solve(&follower, 0, swarm.max_speed, Vec2::new(-2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(6.0, 0.0), v2, 2.0);
        assert!(closest >= 2.0 - 1e-3, "the follower alone keeps 2 m: {closest} with {v2}");
    }

    /// A neighbour turning on the spot does not fly this step: the agent closing on it takes all
    /// of the move (the plane of responsibility 1), and keeps the combined radius by itself.
    #[test]
    fn a_neighbour_turning_on_the_spot_is_given_all_of_the_move() {
        let swarm = params();
        let swarms = SwarmRanges::default();
        let mut beacons = Beacons { by_id: vec![None; 3], period_ticks: 1 };
        beacons.by_id[1] = Some(Beacon { position: Vec2::ZERO, velocity: Vec2::new(2.0, 0.0), sent_s: 0.0, leads: false, turning: false });
        beacons.by_id[2] = Some(Beacon { position: Vec2::new(5.0, 0.0), velocity: Vec2::ZERO, sent_s: 0.0, leads: false, turning: true });
        let me = Avoider { id: 1, me: Mover { position: Vec2::ZERO, velocity: Vec2::new(2.0, 0.0) }, leads: false, swarms: &swarms };
        let mut planes = Vec::new();
        agent_planes(me, &[2], &heard(&beacons), 0.1, &swarm, &mut planes);
        let tau = agent_horizon_s(&swarm);
        let still = Mover { position: Vec2::new(5.0, 0.0), velocity: Vec2::ZERO };
        let whole = half_plane(me.me, still, swarm.min_separation, tau, 0.1, 1.0);
        assert_eq!(planes.len(), 1);
        assert!((planes[0].point - whole.point).length() < 1e-6 && (planes[0].direction - whole.direction).length() < 1e-6, "{planes:?} {whole:?}");
        let v = super::super::orca::solve(&planes, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, v, Vec2::new(5.0, 0.0), Vec2::ZERO, tau);
        assert!(closest >= swarm.min_separation - 1e-3, "alone it keeps {closest} m with {v}");
        // Not turning, it would be left half of the move.
        beacons.by_id[2].as_mut().unwrap().turning = false;
        let mut shared = Vec::new();
        agent_planes(me, &[2], &heard(&beacons), 0.1, &swarm, &mut shared);
        let half = super::super::orca::solve(&shared, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        assert!(closest_approach(Vec2::ZERO, half, Vec2::new(5.0, 0.0), Vec2::ZERO, tau) < swarm.min_separation - 0.1, "{half}");
    }

    /// The beacons as heard at t = 0.
    fn heard(beacons: &Beacons) -> Vec<Heard> {
        let mut out = Vec::new();
        Heard::table(beacons, 0.0, &mut out);
        out
    }

    /// The closest two constant-velocity discs come within `tau_s`, m.
    fn closest_approach(pa: Vec2, va: Vec2, pb: Vec2, vb: Vec2, tau_s: f32) -> f32 {
        let (p, v) = (pb - pa, vb - va);
        let t = if v.length_squared() > 0.0 { (-p.dot(v) / v.length_squared()).clamp(0.0, tau_s) } else { 0.0 };
        (p + v * t).length()
    }

    #[test]
    fn a_neighbour_is_where_its_beacon_says_it_has_flown_to() {
        let b = Beacon { position: Vec2::new(1.0, 2.0), velocity: Vec2::new(2.0, -1.0), sent_s: 3.0, leads: false, turning: false };
        assert_eq!(b.position_at(3.5), Vec2::new(2.0, 1.5));
    }
}
