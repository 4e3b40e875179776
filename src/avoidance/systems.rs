//! The Avoid stage: guidance, then Algorithm 7 on static obstacles, then velocity obstacles
//! (ORCA, `orca.rs`) on moving ones.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{AvoidParams, Decision, ObstacleView, Side, plan_heading};
use crate::agent::{AgentId, Pose, SwarmParams, Velocity};
use crate::faults::Health;
use crate::formation::{homing_velocity, keeping_velocity};
use crate::frames::{LeaderEstimate, ObstacleMap};
use crate::mode::Mode;
use crate::schedule::{SimPlugin, SimSystems};
use crate::script::Destinations;

/// The command for this tick: heading (rad, world) and speed (m/s), with the avoidance state
/// it came from (one component: Avoid writes both, every tick). Written by `steer_agents`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct Steering {
    pub heading: f32,
    pub speed: f32,
    pub avoidance: AvoidanceState,
}

/// Algorithm 7's latest decision and bypass side, in [`Steering`].
#[derive(Debug, Clone, Copy)]
pub struct AvoidanceState {
    pub decision: Decision,
    /// The side committed to; kept until the path has been clear for `SIDE_MEMORY_TICKS`.
    pub side: Option<Side>,
    /// Consecutive ticks with a clear path.
    pub clear_ticks: u32,
}

/// Ticks of clear path after which a bypass side is forgotten (with dt = 0.1 s: 10 s).
pub const SIDE_MEMORY_TICKS: u32 = 100;

impl Default for AvoidanceState {
    fn default() -> Self {
        Self { decision: Decision::Clear, side: None, clear_ticks: 0 }
    }
}

/// An agent started or stopped overriding its guidance to avoid obstacles.
#[derive(Message, Debug, Clone, Copy)]
pub struct AvoidanceChanged {
    pub agent: AgentId,
    pub decision: Decision,
    /// Whether it acted on its own sensor (active) or on translated coordinates (offline).
    pub sensing: bool,
}

/// The separation push per agent, m/s, indexed by agent id (0 unused), for the poses Move
/// produced last tick. Written by `push_apart` (Avoid); read by `steer_agents`.
#[derive(Resource, Debug, Default)]
pub struct SeparationPush {
    pub by_id: Vec<Vec2>,
    /// The part of `by_id` that agents of other swarms cause, m/s (empty with one swarm): a
    /// leader keeps clear of other swarms only, its own followers make way for it.
    pub foreign_by_id: Vec<Vec2>,
    /// Set by `spawn`.
    pub swarms: crate::agent::SwarmRanges,
}

impl SeparationPush {
    /// Zero push for agents with ids below `ids`.
    pub fn reset(&mut self, ids: usize) {
        self.by_id.clear();
        self.by_id.resize(ids, Vec2::ZERO);
        if !self.swarms.is_single() {
            self.foreign_by_id.clear();
            self.foreign_by_id.resize(ids, Vec2::ZERO);
        }
    }

    /// The push agent `id` flies: all of it for a follower, other swarms' part for a leader.
    pub fn on(&self, id: AgentId, follower: bool) -> Vec2 {
        let by = if follower { &self.by_id } else { &self.foreign_by_id };
        by.get(id.0 as usize).copied().unwrap_or(Vec2::ZERO)
    }

    /// The push between agents `a` and `b`, `delta = p_a − p_b` apart: each moves away from the
    /// other at `max_speed · (1 − d / min_separation)` while closer than `min_separation`.
    #[inline]
    pub fn add(&mut self, a: u32, b: u32, delta: Vec2, swarm: &SwarmParams) {
        let (d2, r) = (delta.length_squared(), swarm.min_separation);
        if d2 < r * r && d2 > 1e-12 {
            let d = d2.sqrt();
            let away = delta / d * swarm.max_speed * (1.0 - d / r);
            self.by_id[a as usize] += away;
            self.by_id[b as usize] -= away;
            if !self.swarms.is_single() {
                self.add_foreign(a, b, away);
            }
        }
    }

    /// The other-swarms part of a push (several swarms only).
    #[cold]
    fn add_foreign(&mut self, a: u32, b: u32, away: Vec2) {
        if self.swarms.of(a) != self.swarms.of(b) {
            self.foreign_by_id[a as usize] += away;
            self.foreign_by_id[b as usize] -= away;
        }
    }
}

/// Separation keeping: every pair of agents closer than `min_separation` pushes apart, each by
/// `max_speed · (1 − d / min_separation)` along the line between them. Agents know their
/// neighbours' positions from the radio: every message carries its sender's position. The
/// pairs are last tick's `NeighbourPairs` (found after Move, so of the poses this tick starts
/// from); on the first tick, or with a separation wider than they reach, they are found here
/// through the uniform grid (never all pairs).
pub(crate) fn push_apart(
    clock: Res<crate::time::SimClock>,
    swarm: Res<SwarmParams>,
    near: Res<crate::spatial::NeighbourPairs>,
    agents: Query<(&AgentId, &Pose)>,
    mut push: ResMut<SeparationPush>,
) {
    let r2 = swarm.min_separation * swarm.min_separation;
    if let Some(pairs) = clock.tick.checked_sub(1).and_then(|last| near.complete_for(last, swarm.min_separation)) {
        push.reset(near.ids);
        // The few pairs that push are picked out on every thread, each from its own run of the
        // pairs, and added in the pairs' order (the sums are those of one loop).
        let runs = pairs.runs();
        let pushing = crate::parallel::map_each(runs, |run| {
            run.iter()
                .flat_map(|part| part.iter())
                .map(|&(a, b)| (a, b, near.offset((a, b))))
                .filter(|(_, _, delta)| delta.length_squared() < r2)
                .collect::<Vec<_>>()
        });
        for &(a, b, delta) in pushing.iter().flatten() {
            push.add(a, b, delta, &swarm);
        }
        return;
    }
    let positions: Vec<(u32, Vec2)> = agents.iter().map(|(id, p)| (id.0, p.position)).collect();
    push.reset(positions.iter().map(|p| p.0 as usize).max().unwrap_or(0) + 1);
    crate::spatial::for_each_near_pair(&positions, crate::spatial::SEPARATION_CELL_M.max(swarm.min_separation), |a, b, delta| {
        push.add(a, b, delta, &swarm);
    });
}

/// A velocity that differs from the preferred one by more than this gave way to a moving
/// obstacle (`Decision::Yield`), m/s.
const YIELD_TOLERANCE_M_S: f32 = 0.05;

/// Appends to `out` the velocity obstacles of the moving obstacles of `map` (dead-reckoned from
/// their last observation to now) within detection range: each a non-reciprocal disc about its
/// hull's bounding box (radius half its diagonal) grown by `safe_distance / 2`, over
/// `horizon_m / max_speed` (left by the cone's side, never by slowing, for one met head-on that
/// would run into the agent where it is), as ORCA half-planes for an agent at `position` that
/// flew `current`; each mover, as a disc (centre, velocity, radius m), goes to `seen` in the same
/// order.
pub fn moving_obstacle_planes(
    clock: &crate::time::SimClock,
    position: Vec2,
    current: Vec2,
    map: &ObstacleMap,
    swarm: &SwarmParams,
    settings: &AvoidSettings,
    out: &mut Vec<super::orca::HalfPlane>,
    seen: &mut Vec<(super::orca::Mover, f32)>,
) {
    let reach_s = settings.horizon_m / swarm.max_speed;
    let me = super::orca::Mover { position, velocity: current };
    out.extend(map.obstacles.iter().filter_map(|o| {
        let velocity = o.velocity?;
        let moved = velocity * (clock.t_s - o.last_seen_s) as f32;
        let (lo, hi) = (o.bounds.0 + moved, o.bounds.1 + moved);
        let (centre, radius) = (0.5 * (lo + hi), 0.5 * (hi - lo).length());
        if centre.distance(position) - radius > settings.detection_range_m {
            return None;
        }
        let other = super::orca::Mover { position: centre, velocity };
        let radius = radius + 0.5 * swarm.safe_distance;
        seen.push((other, radius));
        // Inside the disc (which only bounds the obstacle) the agent is asked to leave it no
        // faster than its top speed allows, so the half-plane stays within reach and the
        // neighbours' planes still count; just inside, that is within the step.
        let depth = radius - centre.distance(position);
        let leave_s = (depth / swarm.max_speed).clamp(clock.dt_s as f32, 1.0);
        let plane = super::orca::half_plane(me, other, radius, reach_s, leave_s, 1.0);
        // A mover that would run into the agent where it is, coming against the agent's own
        // motion (head-on), cannot be waited out: putting the contact off beyond the horizon
        // only lowers the closing speed allowed until the agent would have to back away faster
        // than it can turn round. Once on course to meet such a mover within the horizon, the
        // agent leaves by the cone's nearer side (the half-plane with no horizon): it steps
        // aside. One from behind or the side it can outrun, as the horizon's cap asks.
        if plane.violation(current) > 0.0 && velocity.dot(current) < 0.0 && runs_into(other, position, radius) {
            return Some(super::orca::half_plane(me, other, radius, f32::INFINITY, leave_s, 1.0));
        }
        Some(plane)
    }));
}

/// A mover whose half-plane the solution `v` lies on, as the agent at `position` sees it.
struct BindingMover {
    /// Its speed m/s, and the unit vector of its motion.
    speed: f32,
    along: Vec2,
    /// How far ahead of the agent it is along its motion (negative: it comes up behind), m.
    ahead_m: f32,
    /// From the agent to the mover's line, square to its motion, m.
    across: Vec2,
    /// Whether the agent is in the lane its disc sweeps.
    in_lane: bool,
    /// The part of `v` along its motion, m/s.
    alongside: f32,
}

/// Each mover (`movers`, with its disc radius m) whose half-plane (`planes`, in the same order)
/// `v` lies on, at least `MIN_CROSSER_SPEED_M_S` fast.
fn binding_movers<'a>(
    position: Vec2,
    v: Vec2,
    planes: &'a [super::orca::HalfPlane],
    movers: &'a [(super::orca::Mover, f32)],
) -> impl Iterator<Item = BindingMover> + 'a {
    planes.iter().zip(movers).filter_map(move |(plane, &(mover, radius))| {
        let speed = mover.velocity.length();
        if speed < MIN_CROSSER_SPEED_M_S || plane.violation(v) < -SLACK_ROUND_OFF_M_S {
            return None;
        }
        let along = mover.velocity / speed;
        let r = mover.position - position;
        let across = r - r.dot(along) * along;
        Some(BindingMover {
            speed,
            along,
            ahead_m: r.dot(along),
            across,
            in_lane: across.length_squared() <= radius * radius,
            alongside: v.dot(along),
        })
    })
}

/// The preferred velocity that passes behind the crossers the agent would otherwise fly
/// alongside: `v` (the solution for `preferred`) lies on a mover's half-plane, goes the way the
/// mover goes but slower (so the mover neither falls behind nor is outrun), the agent is outside
/// the lane the mover's disc sweeps, and `preferred` heads across that lane. (An agent inside
/// the lane is in the mover's way: `leaving_lane`.) Flying along would keep the agent beside the
/// mover, off its slot, for as long as the mover keeps going its way. Without the part of
/// `preferred` along each such mover's motion, the agent holds back and crosses behind it.
/// `None`: no such mover.
fn passing_behind(position: Vec2, preferred: Vec2, v: Vec2, planes: &[super::orca::HalfPlane], movers: &[(super::orca::Mover, f32)]) -> Option<Vec2> {
    let mut adjusted = preferred;
    for m in binding_movers(position, v, planes, movers) {
        let following = adjusted.dot(m.along);
        if m.alongside > 0.0 && m.alongside < m.speed && !m.in_lane && adjusted.dot(m.across) > 0.0 && following > 0.0 {
            adjusted -= following * m.along;
        }
    }
    (adjusted != preferred).then_some(adjusted)
}

/// The preferred velocity that leaves the lane of a mover coming up from behind, which the
/// agent would otherwise fly ahead of, slower than it: `v` lies on the mover's half-plane, the
/// agent is inside the lane the mover's disc sweeps, the mover is behind it, and `v` goes the
/// mover's way slower than the mover. Re-solved each step, ORCA's nearest velocity lets the
/// mover close in a little every step until it is caught. The preferred velocity becomes the
/// way out of the lane at top speed, to the side of the mover's line the agent is on (the
/// preferred velocity's side when on the line): what the half-plane admits nearest to it
/// outruns the mover while it leaves the lane. `None`: no such mover.
fn leaving_lane(
    position: Vec2,
    preferred: Vec2,
    v: Vec2,
    max_speed: f32,
    planes: &[super::orca::HalfPlane],
    movers: &[(super::orca::Mover, f32)],
) -> Option<Vec2> {
    binding_movers(position, v, planes, movers).find(|m| m.ahead_m < 0.0 && m.alongside > 0.0 && m.alongside < m.speed && m.in_lane).map(|m| {
        let lateral = m.along.perp();
        let away = match -m.across.dot(lateral) {
            d if d.abs() > 1e-3 => d.signum(),
            _ if preferred.dot(lateral) < 0.0 => -1.0,
            _ => 1.0,
        };
        lateral * (away * max_speed)
    })
}

/// Movers slower than this are neither crossed behind nor left (`binding_movers`), m/s.
const MIN_CROSSER_SPEED_M_S: f32 = 0.05;

/// Whether `mover`, keeping its velocity, comes within `radius_m` of a still point `at`.
fn runs_into(mover: super::orca::Mover, at: Vec2, radius_m: f32) -> bool {
    crate::geometry::heads_within(mover.position, mover.velocity, at, radius_m)
}

/// One step of an agent turning from its heading towards `target` (rad) by at most a step's
/// turn (`kinematics::next_heading`): the unit vector along the heading it turns to, and the
/// cosine of the turn left, which its speed is flown at.
#[derive(Debug, Clone, Copy)]
struct Turn {
    along: Vec2,
    cos: f32,
}

impl Turn {
    fn towards(heading: f32, target: f32, max_turn: f32) -> Self {
        let (next, left) = crate::kinematics::next_heading(heading, target, max_turn);
        Self { along: crate::geometry::unit(next), cos: left.cos() }
    }

    /// What an agent commanded velocity `v` flies this step, before `flyable_speed` (m/s);
    /// `None` when it is more than a right angle off and does not fly.
    fn flown(&self, v: Vec2) -> Option<Vec2> {
        (self.cos > 1e-3).then(|| self.along * (v.length() * self.cos))
    }
}

/// The heading of velocity `v` (rad), or `otherwise` for a velocity too small to have one.
fn heading_of(v: Vec2, otherwise: f32) -> f32 {
    if v.length() > 1e-3 { v.to_angle() } else { otherwise }
}

/// The speed to command for velocity `v` (turning as `turn`) so that what the agent actually flies
/// this step — along the heading it can turn to, at `speed · cos(turn left)` — stays in every
/// half-plane `v` itself is in: while it turns, an agent slows rather than swing its velocity
/// through a neighbour's or an obstacle's.
fn flyable_speed(turn: Turn, v: Vec2, planes: &[super::orca::HalfPlane]) -> f32 {
    if turn.cos <= 1e-3 {
        return 0.0;
    }
    let mut flown = v.length() * turn.cos;
    for p in planes.iter().filter(|p| p.violation(v) <= 1e-4) {
        // violation(s · along) = base − s · k: it grows with s when k < 0.
        let (base, k) = (p.direction.perp_dot(p.point), p.direction.perp_dot(turn.along));
        if k < 0.0 {
            flown = flown.min((base / k).max(0.0));
        }
    }
    flown / turn.cos
}

/// Round-off of a certification's slack, m/s.
const SLACK_ROUND_OFF_M_S: f32 = 1e-4;

/// One batch's reusable buffers in `steer_agents`: all of an agent's half-planes, its walls
/// before they are put in place, and the movers behind its first planes.
type Scratch = (Vec<super::orca::HalfPlane>, Vec<super::orca::HalfPlane>, Vec<(super::orca::Mover, f32)>);

/// Avoidance reach and range. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct AvoidSettings {
    /// Paths must be clear this far ahead, m.
    pub horizon_m: f32,
    /// Obstacles beyond this are ignored, m (the sensor's range).
    pub detection_range_m: f32,
    /// How moving obstacles are avoided (the scenario's `avoidance.moving`).
    pub moving: crate::scenario::MovingAvoidance,
    /// Skip the neighbours' half-planes when each is certainly slack (`neighbours::all_clear`);
    /// on by default. The same bytes either way (tests/shortcuts.rs runs both).
    pub skip_clear_neighbours: bool,
}

/// What `steer` reads of one agent.
type AgentView<'a> = (&'a AgentId, &'a Pose, &'a Velocity, &'a Health, &'a Mode, &'a ObstacleMap, Option<&'a LeaderEstimate>);

/// The columns of a run of `steer_agents`' rows that `steer` reads.
type RunView<'a> = (&'a [AgentId], &'a [Pose], &'a [Velocity], &'a [Health], &'a [Mode], &'a [ObstacleMap], Option<&'a [LeaderEstimate]>);

/// Row `row` of a run, as `steer` reads it.
fn row_of<'a>((ids, poses, flown, healths, modes, maps, follows): RunView<'a>, row: usize) -> AgentView<'a> {
    (&ids[row], &poses[row], &flown[row], &healths[row], &modes[row], &maps[row], follows.map(|f| &f[row]))
}

/// An agent whose neighbours' planes count, or might, and whose row of neighbours was not
/// listed: it is steered again once it is (`steer_agents`' second pass).
struct NeedsRow;

/// What `steer` reads besides the agent: the stage's resources.
struct Surroundings<'a> {
    clock: &'a crate::time::SimClock,
    push: &'a SeparationPush,
    destinations: &'a Destinations,
    swarm: &'a SwarmParams,
    settings: &'a AvoidSettings,
}

/// What `steer` decides for one agent: its command with its new avoidance state, and the change
/// of avoidance to report, if any.
type Steered = (Steering, Option<AvoidanceChanged>);

/// Desired velocity of each agent (slot keeping for following agents, homing for the leader
/// and self-leaders); then Algorithm 7 on the static obstacles of its map, which gives the
/// preferred velocity; then the velocity obstacles of the moving ones it believes in
/// (`moving_obstacle_planes`, kept if at all possible) and of its neighbours (their beacons,
/// `neighbours::agent_planes`), which give the velocity it flies.
///
/// Two passes: the first steers every agent that the neighbours' summary settles
/// (`AgentNeighbours::settle`: in cruise, nearly all); the rest are listed their rows of
/// neighbours and steered in the second, the same way.
#[allow(clippy::type_complexity)]
pub(crate) fn steer_agents(
    clock: Res<crate::time::SimClock>,
    push: Res<SeparationPush>,
    destinations: Res<Destinations>,
    swarm: Res<SwarmParams>,
    settings: Res<AvoidSettings>,
    near: Res<crate::spatial::NeighbourPairs>,
    mut neighbours: ResMut<super::neighbours::AgentNeighbours>,
    mut agents: SteeredAgents,
    mut changes: MessageWriter<AvoidanceChanged>,
) {
    // Each agent writes only its own components; the (rare) changes are written afterwards in
    // agent-id order, so the result is the same on any number of threads.
    let changed = crate::parallel::Reports::default();
    let deferred = super::deferred::Deferred::new(push.by_id.len());
    let world = Surroundings { clock: &clock, push: &push, destinations: &destinations, swarm: &swarm, settings: &settings };
    let write = |(steering, change): Steered, to: &mut Steering| {
        *to = steering;
        if let Some(change) = change {
            changed.push(change);
        }
    };
    crate::parallel::for_each_chunk!(mut agents, init = Scratch::default, |scratch: &mut Scratch, chunk| {
        let (entities, ids, poses, flown, healths, modes, maps, follows, steerings) = chunk;
        let run = (ids, poses, flown, healths, modes, maps, follows);
        for (row, steering) in steerings.iter_mut().enumerate() {
            match world.steer(&neighbours, false, scratch, row_of(run, row), &steering.avoidance) {
                Ok(steered) => write(steered, steering),
                Err(NeedsRow) => deferred.add(ids[row], entities[row]),
            }
        }
    });
    if let Some((wanted, few)) = deferred.taken() {
        neighbours.rows_for(&wanted, &near);
        // Many (a swarm setting off, or meeting an obstacle): every agent's loop again, on every
        // thread, the others passed over; a few: each by itself.
        if let Some(deferred) = few {
            for (entity, steered) in world.steer_few(&neighbours, &agents, &deferred) {
                if let Ok((.., mut steering)) = agents.get_mut(entity) {
                    write(steered, &mut steering);
                }
            }
        } else {
            crate::parallel::for_each_chunk!(mut agents, init = Scratch::default, |scratch: &mut Scratch, chunk| {
                let (_, ids, poses, flown, healths, modes, maps, follows, steerings) = chunk;
                let run = (ids, poses, flown, healths, modes, maps, follows);
                for (row, steering) in steerings.iter_mut().enumerate() {
                    if wanted.get(ids[row].0 as usize).copied().unwrap_or(false)
                        && let Ok(steered) = world.steer(&neighbours, true, scratch, row_of(run, row), &steering.avoidance)
                    {
                        write(steered, steering);
                    }
                }
            });
        }
    }
    neighbours.release_own_pairs();
    changes.write_batch(changed.sorted_by_key(|c| c.agent));
}

/// The agents `steer_agents` steers, with what `steer` reads of them and their command.
type SteeredAgents<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static AgentId,
        &'static Pose,
        &'static Velocity,
        &'static Health,
        &'static Mode,
        &'static ObstacleMap,
        Option<&'static LeaderEstimate>,
        &'static mut Steering,
    ),
>;

impl Surroundings<'_> {
    /// The few agents `steer_agents`' first pass left to the second, steered with their rows on
    /// every thread from a read-only look at each (no agent's steering reads another's, and the
    /// first pass wrote none of theirs): their commands, in the order of `deferred` (by id).
    /// Kept out of line: its loop runs on few ticks.
    #[inline(never)]
    fn steer_few(
        &self,
        neighbours: &super::neighbours::AgentNeighbours,
        agents: &SteeredAgents,
        deferred: &[(AgentId, Entity)],
    ) -> Vec<(Entity, Steered)> {
        let per_piece = deferred.len().div_ceil(crate::parallel::chunks()).max(1);
        let pieces = crate::parallel::map_each(deferred.chunks(per_piece).collect(), |piece: &[(AgentId, Entity)]| {
            let mut scratch = Scratch::default();
            let steer = |&(_, entity): &(AgentId, Entity)| {
                let (_, id, pose, flown, health, mode, map, follow, steering) = agents.get(entity).ok()?;
                let steered = self.steer(neighbours, true, &mut scratch, (id, pose, flown, health, mode, map, follow), &steering.avoidance).ok()?;
                Some((entity, steered))
            };
            piece.iter().filter_map(steer).collect::<Vec<_>>()
        });
        pieces.into_iter().flatten().collect()
    }

    /// One agent's command (`steer_agents`), with its neighbours' summary, and their rows when
    /// `rows` (the second pass); `NeedsRow` when their planes are needed and its row is not listed.
    fn steer(
        &self,
        neighbours: &super::neighbours::AgentNeighbours,
        rows: bool,
        (planes, walls, movers_seen): &mut Scratch,
        agent: AgentView,
        state: &AvoidanceState,
    ) -> Result<Steered, NeedsRow> {
        let (id, pose, flown, health, mode, map, follow) = agent;
        let Surroundings { clock, push, destinations, swarm, settings } = *self;
        if health.is_lost() {
            return Ok((Steering { heading: pose.heading, speed: 0.0, avoidance: *state }, None));
        }
        // An agent steers by where it believes it is (wrong under GPS drift).
        let believed = pose.position + health.position_error;
        let destination = destinations.of(*id);
        let to_destination = (destination.current - believed).length();
        let (velocity, reach) = match (mode, follow) {
            (Mode::LowConscious | Mode::HighConscious, Some(leader)) => {
                (keeping_velocity(believed, leader.reference, leader.velocity, swarm.slot_gain, swarm.max_speed), settings.horizon_m)
            }
            _ => (homing_velocity(believed, destination.current, swarm.cruise_speed, swarm.arrival_radius), settings.horizon_m.min(to_destination)),
        };
        // Followers also keep clear of their neighbours; a leader holds its course through its
        // own swarm (its followers make way) but keeps clear of other swarms' agents.
        let p = push.on(*id, follow.is_some());
        let velocity = if p != Vec2::ZERO { (velocity + p).clamp_length_max(swarm.max_speed) } else { velocity };
        let speed = velocity.length();
        let desired = if speed > 1e-3 { velocity.y.atan2(velocity.x) } else { pose.heading };
        // A static obstacle whose bounding box is farther than the reach plus safe_dist / 2
        // cannot come within safe_dist / 2 of any path of that reach: Algorithm 7 would find
        // the desired heading clear, so it is not run (most of a large swarm, most ticks).
        let by_velocity = settings.moving == crate::scenario::MovingAvoidance::VelocityObstacles;
        let out_of_reach = |o: &crate::frames::MappedObstacle| match o.velocity {
            Some(_) => by_velocity,
            None => o.bounds_distance(believed) > reach + 0.5 * swarm.safe_distance,
        };
        let all_out_of_reach = map.obstacles.iter().all(out_of_reach);
        // Every static obstacle's box is then farther than `reach + safe_dist / 2`; where that is
        // beyond the walls' reach too, no wall can come of them (`wall_planes` gives none).
        let no_wall = all_out_of_reach && super::walls::wall_reach_m(swarm) <= reach + 0.5 * swarm.safe_distance;
        let plan = if speed > 1e-3 && !all_out_of_reach {
            // Under `Headings` a moving obstacle is dead-reckoned from its last observation to
            // now; static ones are used where they are.
            let moved: Vec<Vec<glam::Vec2>> = if by_velocity {
                Vec::new()
            } else {
                map.obstacles
                    .iter()
                    .filter_map(|o| o.velocity.map(|v| o.hull.iter().map(|p| *p + v * (clock.t_s - o.last_seen_s) as f32).collect()))
                    .collect()
            };
            let mut moved_iter = moved.iter();
            let views: Vec<ObstacleView> = map
                .obstacles
                .iter()
                .filter_map(|o| match o.velocity {
                    Some(_) if by_velocity => None,
                    Some(v) => Some(ObstacleView { hull: moved_iter.next().map_or(&o.hull[..], |h| &h[..]), velocity: v }),
                    None => Some(ObstacleView::fixed(&o.hull)),
                })
                .collect();
            let params = AvoidParams { safe_distance_m: swarm.safe_distance, reach_m: reach, detection_range_m: settings.detection_range_m };
            plan_heading(believed, desired, speed.max(0.5 * swarm.cruise_speed), &views, &params, state.side)
        } else {
            super::Plan { heading: desired, decision: Decision::Clear }
        };
        // While bypassing, fly the part of the desired velocity that lies along the new heading,
        // but at least half the cruise speed so the manoeuvre makes progress.
        let speed = if plan.decision.is_avoiding() {
            velocity.dot(crate::geometry::unit(plan.heading)).clamp(0.5 * swarm.cruise_speed, swarm.max_speed)
        } else {
            speed
        };
        let preferred = crate::geometry::unit(plan.heading) * speed;
        planes.clear();
        movers_seen.clear();
        if by_velocity {
            moving_obstacle_planes(clock, believed, flown.0, map, swarm, settings, planes, movers_seen);
        }
        let movers = planes.len();
        let me = super::neighbours::Avoider {
            id: id.0,
            me: super::orca::Mover { position: believed, velocity: flown.0 },
            leads: *mode == Mode::Leader,
            swarms: &push.swarms,
        };
        // The agent's neighbours (empty when no pair lists it); unlisted before the second pass.
        let listed = neighbours.nearby(id.0).listed();
        let row = || match (listed, rows) {
            (false, _) => Ok(&[][..]),
            (true, true) => Ok(neighbours.row(id.0).unwrap_or(&[])),
            (true, false) => Err(NeedsRow),
        };
        // In cruise no neighbour's plane can bind: when each is certainly clear of both the
        // velocity the agent would fly with no neighbour and what it flies of it this step
        // while turning, the planes are not built (`settle`, else `all_clear` on its row): the
        // solution is the same.
        let max_turn = swarm.max_turn_rate * clock.dt_s as f32;
        // The first try goes the plan's way (the preferred velocity within top speed): its
        // heading is the plan's, taken as it is rather than back through `atan2`.
        let first_try = super::orca::within_speed(preferred, swarm.max_speed);
        let first_turn = (by_velocity && settings.skip_clear_neighbours && listed).then(|| Turn::towards(pose.heading, plan.heading, max_turn));
        let (mut clear, mut no_plane) = (false, false);
        if let Some(turn) = first_turn {
            let off = |v: Vec2| v.distance(flown.0);
            let slack = turn.flown(first_try).map_or(off(first_try), |f| off(first_try).max(off(f))) + SLACK_ROUND_OFF_M_S;
            match neighbours.settle(me, swarm, slack) {
                super::neighbours::Settled::NoPlane => no_plane = true,
                super::neighbours::Settled::AllClear => clear = true,
                super::neighbours::Settled::Unsure => {
                    clear = super::neighbours::all_clear(me, row()?, &neighbours.heard, swarm, slack).is_some_and(|n| n > 0);
                }
            }
        }
        let neighbour_planes = |planes: &mut Vec<_>| {
            super::neighbours::agent_planes(me, row()?, &neighbours.heard, clock.dt_s as f32, swarm, planes);
            Ok(())
        };
        if by_velocity && !clear && !no_plane {
            neighbour_planes(planes)?;
        }
        // Walls only keep what movers and neighbours ask for from carrying the agent into a
        // static obstacle; with neither, Algorithm 7 alone has the static obstacles. They rank
        // after the movers and before the neighbours.
        let constrained = !planes.is_empty() || clear;
        let mut hard = movers;
        if by_velocity && constrained && !no_wall {
            walls.clear();
            super::walls::wall_planes(believed, map, swarm, walls);
            hard += walls.len();
            // Most agents have no wall near: nothing to put in.
            if !walls.is_empty() {
                planes.splice(movers..movers, walls.drain(..));
            }
        }
        // A mover or a wall that moves the velocity off the first try makes the neighbours'
        // planes count after all: they go last, as above.
        if clear && planes.iter().any(|p| p.violation(first_try) > 0.0) {
            neighbour_planes(planes)?;
        }
        let (plan, speed) = if !constrained {
            (plan, speed)
        } else {
            // With no plane at all (neighbours all slack, no wall near) the program's solution is
            // the first try: the preferred velocity within top speed.
            let v = if planes.is_empty() { first_try } else { super::orca::solve(planes, hard, swarm.max_speed, preferred) };
            let aside = || leaving_lane(believed, preferred, v, swarm.max_speed, &planes[..movers], movers_seen);
            let v = match (movers > 0).then(|| passing_behind(believed, preferred, v, &planes[..movers], movers_seen).or_else(aside)).flatten() {
                Some(behind) => super::orca::solve(planes, hard, swarm.max_speed, behind),
                None => v,
            };
            let heading = if v == first_try { plan.heading } else { heading_of(v, plan.heading) };
            // Giving way to a neighbour is not an avoidance event; to a moving obstacle it is.
            let gave_way = movers > 0 && plan.decision == Decision::Clear && (v - preferred).length() > YIELD_TOLERANCE_M_S;
            // A turn away from a mover keeps its speed (it is outrun or passed behind); walls and
            // neighbours are what a turn must not swing through.
            let turn = match first_turn {
                Some(turn) if v == first_try => turn,
                _ => Turn::towards(pose.heading, heading, max_turn),
            };
            let speed = flyable_speed(turn, v, &planes[movers..]);
            (super::Plan { heading, decision: if gave_way { Decision::Yield } else { plan.decision } }, speed)
        };
        let change = (plan.decision.is_avoiding() != state.decision.is_avoiding()).then(|| AvoidanceChanged {
            agent: *id,
            decision: plan.decision,
            sensing: mode.is_high_conscious() || *mode == Mode::Leader,
        });
        let clear_ticks = if plan.decision.is_avoiding() { 0 } else { state.clear_ticks.saturating_add(1) };
        let side = match plan.decision {
            Decision::Bypass { side, .. } | Decision::Gap { side } => Some(side),
            Decision::Clear if clear_ticks >= SIDE_MEMORY_TICKS => None,
            Decision::Clear | Decision::Boxed | Decision::Yield => state.side,
        };
        Ok((Steering { heading: plan.heading, speed, avoidance: AvoidanceState { decision: plan.decision, side, clear_ticks } }, change))
    }
}

/// Guidance and collision avoidance, in the Avoid stage.
pub struct AvoidancePlugin;

impl SimPlugin for AvoidancePlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        bevy_ecs::message::MessageRegistry::register_message::<AvoidanceChanged>(world);
        world.init_resource::<SeparationPush>();
        world.init_resource::<super::neighbours::AgentNeighbours>();
        stages.add(SimSystems::Avoid, (push_apart, super::neighbours::list_agent_neighbours, steer_agents).chain());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy_ecs::system::RunSystemOnce;

    fn params() -> SwarmParams {
        super::super::test_swarm(3.0)
    }

    /// A box crossing the agent's way north at 0.9 m/s, 12.6 m east-north-east; the agent prefers
    /// north-east (its slot).
    /// ORCA's nearest admissible velocity runs north beside the box, slower than it: the agent
    /// would stay beside it. Without the northward part it holds back and crosses behind.
    #[test]
    fn a_crosser_is_passed_behind_not_flown_alongside() {
        use super::super::orca::{Mover, half_plane, solve};
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::new(0.07, 0.66) };
        let box_ = Mover { position: Vec2::new(12.4, 2.3), velocity: Vec2::new(0.0, 0.9) };
        let planes = [half_plane(me, box_, 9.24, 30.0 / 2.25, 0.1, 1.0)];
        let preferred = Vec2::new(1.2, 1.2);
        let v = solve(&planes, 1, 2.25, preferred);
        assert!(v.y > 0.5 && v.y < 0.9, "ORCA alone flies north alongside, slower than the box: {v}");
        let behind = passing_behind(me.position, preferred, v, &planes, &[(box_, 9.24)]).expect("a crosser flown alongside");
        assert!((behind - Vec2::new(1.2, 0.0)).length() < 1e-6, "{behind}");
        let held = solve(&planes, 1, 2.25, behind);
        assert!(held.y < 0.1 && held.x > 0.0 && planes[0].violation(held) <= 1e-4, "crosses behind, within the half-plane: {held}");
        // Fast enough along to outrun it, or going against it: nothing to change.
        let outrun = Vec2::new(0.5, 2.0);
        assert_eq!(passing_behind(me.position, Vec2::new(1.0, 2.0), outrun, &planes, &[(box_, 9.24)]), None);
        assert_eq!(passing_behind(me.position, Vec2::new(1.5, -0.5), Vec2::new(0.2, -0.5), &planes, &[(box_, 9.24)]), None);
        // A mover in the agent's own lane, overtaking it: not a crosser.
        let overtaker = Mover { position: Vec2::new(-20.0, 0.0), velocity: Vec2::new(2.0, 0.0) };
        let planes = [half_plane(me, overtaker, 6.0, 30.0 / 2.25, 0.1, 1.0)];
        let v = solve(&planes, 1, 2.25, Vec2::new(1.5, 0.0));
        assert_eq!(passing_behind(me.position, Vec2::new(1.5, 0.0), v, &planes, &[(overtaker, 6.0)]), None);
        // A box coming up from behind, 5.5 m to the side (inside its 9.24 m lane), that the
        // agent flees ahead of while heading across: it must not hold back in the box's way.
        let chaser = Mover { position: Vec2::new(5.5, -8.6), velocity: Vec2::new(0.0, 2.0) };
        let planes = [half_plane(me, chaser, 9.24, 30.0 / 2.25, 0.1, 1.0)];
        let preferred = Vec2::new(1.0, 0.2);
        let v = solve(&planes, 1, 2.25, preferred);
        assert_eq!(passing_behind(me.position, preferred, v, &planes, &[(chaser, 9.24)]), None, "{v}");
    }

    /// A box coming up from behind at 2 m/s, 15 m back and 3 m east (the agent is inside its
    /// 9.24 m lane); the agent (top speed 2.25) prefers north-east. ORCA's nearest velocity
    /// runs ahead of the box, slower than it, and towards its line; leaving the lane, the agent
    /// flies at top speed, outrunning the box and drifting out of its lane.
    #[test]
    fn an_agent_in_the_lane_of_a_mover_from_behind_steps_out_of_it() {
        use super::super::orca::{Mover, half_plane, solve};
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::new(0.5, 1.0) };
        let chaser = Mover { position: Vec2::new(3.0, -15.0), velocity: Vec2::new(0.0, 2.0) };
        let planes = [half_plane(me, chaser, 9.24, 30.0 / 2.25, 0.1, 1.0)];
        let preferred = Vec2::new(1.0, 1.0);
        let v = solve(&planes, 1, 2.25, preferred);
        assert!(v.y > 0.0 && v.y < 2.0 && planes[0].violation(v) > -1e-4, "ORCA alone flies ahead of it, slower: {v}");
        let movers = [(chaser, 9.24)];
        assert_eq!(passing_behind(me.position, preferred, v, &planes, &movers), None, "inside the lane: not a crossing");
        let aside = leaving_lane(me.position, preferred, v, 2.25, &planes, &movers).expect("caught in the lane");
        assert!((aside - Vec2::new(-2.25, 0.0)).length() < 1e-5, "west, away from the box's line: {aside}");
        // The horizon's cap admits only velocities that outrun it: the nearest to the way out
        // is at top speed, faster than the box, and drifts out of its lane.
        let stepped = solve(&planes, 1, 2.25, aside);
        assert!(stepped.y > 2.0 && stepped.x < 0.0 && (stepped.length() - 2.25).abs() < 1e-3, "{stepped}");
        assert!(planes[0].violation(stepped) <= 1e-4 && v.x > 0.0, "ORCA alone drifted into the lane: {v}");
        // Going against it (the head-on cone's case), clear of its half-plane (outrunning it
        // with room to spare), or outside its lane: nothing.
        assert_eq!(leaving_lane(me.position, preferred, Vec2::new(0.3, -1.0), 2.25, &planes, &movers), None);
        let clear = Vec2::new(0.0, 2.2);
        assert!(planes[0].violation(clear) < -1e-3, "{}", planes[0].violation(clear));
        assert_eq!(leaving_lane(me.position, preferred, clear, 2.25, &planes, &movers), None);
        let beside = [(Mover { position: Vec2::new(12.0, -15.0), ..chaser }, 9.24)];
        let planes = [half_plane(me, beside[0].0, 9.24, 30.0 / 2.25, 0.1, 1.0)];
        let v = solve(&planes, 1, 2.25, preferred);
        assert_eq!(leaving_lane(me.position, preferred, v, 2.25, &planes, &beside), None);
    }

    /// A mover 39 m ahead meets the agent head-on (1.5 m/s against 1 m/s, combined radius 6 m):
    /// the contact comes in 13.2 s, just inside a 13.3 s horizon. With that horizon the nearest
    /// way out is to slow down a little, then a little more each step, until it would have to
    /// back away; against the whole cone it steps aside and keeps its speed.
    #[test]
    fn a_mover_met_head_on_is_stepped_aside_from_not_waited_for() {
        use super::super::orca::{Mover, half_plane, solve};
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::new(1.5, 0.0) };
        let mover = Mover { position: Vec2::new(39.0, 0.1), velocity: Vec2::new(-1.0, 0.0) };
        assert!(runs_into(mover, Vec2::ZERO, 6.0), "head-on");
        assert!(runs_into(Mover { position: Vec2::new(-30.0, 2.0), velocity: Vec2::new(2.5, 0.0) }, Vec2::ZERO, 6.0), "overtaking");
        let crosser = Mover { position: Vec2::new(30.0, 20.0), velocity: Vec2::new(0.0, -1.0) };
        assert!(!runs_into(crosser, Vec2::ZERO, 6.0), "a crosser ahead passes a still agent by");
        assert!(!runs_into(Mover { velocity: -mover.velocity, ..mover }, Vec2::ZERO, 6.0), "receding");
        let waited = solve(&[half_plane(me, mover, 6.0, 30.0 / 2.25, 0.1, 1.0)], 1, 2.25, me.velocity);
        assert!(waited.y.abs() < 1e-3 && waited.x < 1.5, "with the horizon it only slows: {waited}");
        let stepped = solve(&[half_plane(me, mover, 6.0, f32::INFINITY, 0.1, 1.0)], 1, 2.25, me.velocity);
        assert!(stepped.y.abs() > 0.2 && stepped.x > 1.3, "it steps aside at speed: {stepped}");
        // Flown straight, that velocity never brings the two within the combined radius.
        let (p, w) = (mover.position, mover.velocity - stepped);
        let closest = (p + w * (-p.dot(w) / w.length_squared()).max(0.0)).length();
        assert!(closest >= 6.0 - 1e-3, "{closest}");
    }

    #[test]
    fn a_leader_keeps_clear_of_another_swarm_but_not_of_its_own_followers() {
        let swarm = params();
        let mut push = SeparationPush { swarms: crate::agent::SwarmRanges::new(&[1, 3]), ..Default::default() };
        push.reset(5);
        // Agents 1 (leader) and 2 are swarm 1; 3 (leader) and 4 are swarm 2.
        push.add(1, 2, Vec2::new(1.0, 0.0), &swarm);
        push.add(1, 4, Vec2::new(0.0, 1.5), &swarm);
        push.add(3, 4, Vec2::new(-1.0, 0.0), &swarm);
        let leader_1 = push.on(AgentId(1), false);
        assert_eq!(leader_1.x, 0.0, "its own follower does not push the leader");
        assert!((leader_1.y - 1.0).abs() < 1e-6, "agent 4 of the other swarm pushes it away at 2 · (1 − 1.5/3): {leader_1}");
        assert_eq!(push.on(AgentId(3), false), Vec2::ZERO);
        let follower_4 = push.on(AgentId(4), true);
        assert!((follower_4 - Vec2::new(2.0 * (1.0 - 1.0 / 3.0), -1.0)).length() < 1e-6, "{follower_4}");
        // With one swarm nothing is kept apart for leaders.
        let mut one = SeparationPush::default();
        one.reset(5);
        one.add(1, 4, Vec2::new(0.0, 1.5), &swarm);
        assert_eq!(one.on(AgentId(1), false), Vec2::ZERO);
        assert!(one.foreign_by_id.is_empty());
    }

    #[test]
    fn agents_closer_than_min_separation_are_pushed_apart_equally() {
        let mut world = World::new();
        world.insert_resource(params());
        world.init_resource::<SeparationPush>();
        world.init_resource::<crate::spatial::NeighbourPairs>();
        world.insert_resource(crate::time::SimClock::new(10, 1));
        for (id, x) in [(1u32, 0.0f32), (2, 1.0), (3, 20.0)] {
            world.spawn((AgentId(id), Pose { position: Vec2::new(x, 0.0), heading: 0.0 }));
        }
        world.run_system_once(push_apart).unwrap();
        let push = &world.resource::<SeparationPush>().by_id;
        // 1 m apart with 3 m wanted: each pushed at 2 m/s · (1 − 1/3) away from the other.
        assert!((push[1] - Vec2::new(-4.0 / 3.0, 0.0)).length() < 1e-5, "{push:?}");
        assert!((push[2] - Vec2::new(4.0 / 3.0, 0.0)).length() < 1e-5, "{push:?}");
        assert_eq!(push[3], Vec2::ZERO);
    }
}
