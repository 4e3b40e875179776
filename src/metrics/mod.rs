//! Safety and formation metrics, in the Account stage: clearance to obstacle surfaces,
//! separation between agents (every pair in swarms of up to 64, a uniform grid beyond), contacts, and the
//! deviation from the slot that avoidance causes.

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::{AgentId, Pose, Role, SwarmParams};
use crate::avoidance::AvoidanceState;
use crate::frames::Reference;
use crate::geometry::point_segment_distance;
use crate::obstacles::ObstacleIndex;
use crate::schedule::{SimPlugin, SimSystems};
use crate::script::Destination;

/// Clearance is measured exactly below this distance, and separation too in small swarms, m.
pub const METRIC_RADIUS_M: f32 = 50.0;
/// Swarms up to this size check every pair of agents for separation.
pub const SMALL_SWARM: usize = 64;
/// In larger swarms separation is measured exactly below this distance (the grid's cell), m.
pub const SEPARATION_CELL_M: f32 = 10.0;

/// Swarm-wide safety figures. Written by `measure_safety`.
#[derive(Resource, Debug, Clone)]
pub struct SafetyLedger {
    /// Closest approach of any agent centre to any obstacle surface, m (`None`: never within 50 m).
    pub min_clearance_m: Option<f32>,
    /// Closest approach of two agent centres, m (`None`: never within 50 m).
    pub min_separation_m: Option<f32>,
    /// Contacts begun: an agent touching an obstacle or another agent (body radius).
    pub collisions: u64,
    /// Agent pairs (ids) in contact last tick, sorted.
    agent_contacts: Vec<(u32, u32)>,
}

impl Default for SafetyLedger {
    fn default() -> Self {
        Self { min_clearance_m: None, min_separation_m: None, collisions: 0, agent_contacts: Vec::new() }
    }
}

/// Whether an agent touched an obstacle last tick. Written by `measure_safety`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct ObstacleContact(pub bool);

/// A contact began.
#[derive(Message, Debug, Clone, Copy)]
pub struct Collision {
    pub agent: AgentId,
    /// The other agent, or `None` for an obstacle.
    pub other: Option<AgentId>,
}

fn min_opt(a: Option<f32>, b: f32) -> Option<f32> {
    Some(a.map_or(b, |a| a.min(b)))
}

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
        if let Some(&(cell, s2, e2)) = runs.get(r + 1) {
            if cell == (x, y + 1) {
                neighbours[0] = Some((s2, e2));
            }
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

/// Clearance, separation and contacts of this tick's poses.
pub fn measure_safety(
    swarm: Res<SwarmParams>,
    index: Res<ObstacleIndex>,
    mut ledger: ResMut<SafetyLedger>,
    mut agents: Query<(&AgentId, &Pose, &mut ObstacleContact)>,
    mut collisions: MessageWriter<Collision>,
) {
    let touch = swarm.body_radius;
    let mut agents_xy: Vec<(u32, Vec2)> = Vec::new();
    for (id, pose, mut contact) in &mut agents {
        if let Some(c) = index.clearance(pose.position, METRIC_RADIUS_M) {
            ledger.min_clearance_m = min_opt(ledger.min_clearance_m, c);
            let now = c < touch;
            if now && !contact.0 {
                ledger.collisions += 1;
                collisions.write(Collision { agent: *id, other: None });
            }
            contact.0 = now;
        } else {
            contact.0 = false;
        }
        agents_xy.push((id.0, pose.position));
    }
    let mut contacts = Vec::new();
    let radius = if agents_xy.len() <= SMALL_SWARM { METRIC_RADIUS_M } else { SEPARATION_CELL_M };
    for_each_near_pair(&agents_xy, |a, b, d| {
        if d <= radius {
            ledger.min_separation_m = min_opt(ledger.min_separation_m, d);
        }
        if d < 2.0 * touch {
            contacts.push((a.min(b), a.max(b)));
        }
    });
    contacts.sort_unstable();
    for &(a, b) in &contacts {
        if ledger.agent_contacts.binary_search(&(a, b)).is_err() {
            ledger.collisions += 1;
            collisions.write(Collision { agent: AgentId(a), other: Some(AgentId(b)) });
        }
    }
    ledger.agent_contacts = contacts;
}

/// Deviation caused by avoidance, per agent. Written by `track_deviation`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct DeviationLedger {
    /// An avoidance episode is under way (begun by a bypass, ended back in the slot).
    pub active: bool,
    /// Any avoidance manoeuvre happened.
    pub deviated: bool,
    pub episodes: u32,
    /// Largest distance from the slot (followers) or from the straight course (leader and
    /// self-leaders) during an episode, m.
    pub max_deviation_m: f32,
    /// Where the current episode began, m.
    start: Vec2,
}

/// An avoidance episode ended with the agent back in its slot or on its course.
#[derive(Message, Debug, Clone, Copy)]
pub struct DeviationEnded {
    pub agent: AgentId,
    pub max_deviation_m: f32,
}

/// Opens an episode when Algorithm 7 overrides guidance and closes it when the path is clear
/// and the agent is within `rejoin_tolerance_m` of its slot (or course).
pub fn track_deviation(
    destination: Res<Destination>,
    tolerance: Res<RejoinTolerance>,
    mut agents: Query<(&AgentId, &Role, &Pose, &AvoidanceState, Option<&Reference>, &mut DeviationLedger)>,
    mut ended: MessageWriter<DeviationEnded>,
) {
    for (id, role, pose, avoidance, reference, mut dev) in &mut agents {
        let avoiding = avoidance.decision.is_avoiding();
        if avoiding && !dev.active {
            dev.active = true;
            dev.deviated = true;
            dev.episodes += 1;
            dev.start = pose.position;
        }
        if !dev.active {
            continue;
        }
        let off = match (role, reference) {
            (Role::Follower, Some(r)) => pose.position.distance(r.position),
            _ => point_segment_distance(pose.position, dev.start, destination.current),
        };
        dev.max_deviation_m = dev.max_deviation_m.max(off);
        if !avoiding && off <= tolerance.0 {
            dev.active = false;
            ended.write(DeviationEnded { agent: *id, max_deviation_m: dev.max_deviation_m });
        }
    }
}

/// Distance from the slot within which an agent has rejoined, m. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct RejoinTolerance(pub f32);

/// Safety and deviation metrics, in the Account stage.
pub struct MetricsPlugin;

impl SimPlugin for MetricsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<SafetyLedger>();
        bevy_ecs::message::MessageRegistry::register_message::<Collision>(world);
        bevy_ecs::message::MessageRegistry::register_message::<DeviationEnded>(world);
        stages.add(SimSystems::Account, (measure_safety, track_deviation).chain());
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
