//! A policy chosen from outside the simulator, tick by tick (the Python environment): the tick
//! is run in two halves ([`Simulation::begin_tick`](crate::sim::Simulation::begin_tick),
//! [`end_tick`](crate::sim::Simulation::end_tick)); between them every follower's
//! [`Observation`] is read and its choice set.

use std::sync::atomic::{AtomicU8, Ordering};

use bevy_ecs::prelude::*;

use super::{Conscious, FollowerView, Memory, SensingPolicy, builtin::adaptive};
use crate::mode::Mode;

/// The external policy's name in outputs.
pub const EXTERNAL_POLICY_NAME: &str = "external";
/// Obstacles of a follower's map in its observation, nearest first.
pub const OBSERVED_OBSTACLES: usize = 4;
/// Values per observed obstacle: present (0/1), nearest hull point minus own position (x, y,
/// m), velocity (x, y, m/s; 0 if static or unknown).
const PER_OBSTACLE: usize = 5;
/// Values before the obstacles (see [`Observation::features`]).
const HEAD: usize = 15;
/// Length of [`Observation::features`].
pub const OBSERVATION_LEN: usize = HEAD + OBSERVED_OBSTACLES * PER_OBSTACLE;

const UNSET: u8 = 2;

/// Choices set from outside, by agent id; a follower with none set this tick follows the
/// paper's rule. Under every choice the follower's memory (`Dynamic`, the quiet timer) is kept
/// by the paper's rule, so that choosing what the rule would choose gives the adaptive run.
pub struct ExternalSensing {
    choices: Vec<AtomicU8>,
}

impl ExternalSensing {
    /// For a run of `agents` agents (ids `1..=agents`).
    pub fn new(agents: usize) -> Self {
        Self { choices: (0..=agents).map(|_| AtomicU8::new(UNSET)).collect() }
    }

    /// Sets `agent`'s choice for the next decision (`None`: the paper's rule).
    pub fn set(&self, agent: u32, sense: Option<bool>) {
        if let Some(c) = self.choices.get(agent as usize) {
            c.store(sense.map_or(UNSET, u8::from), Ordering::Relaxed);
        }
    }

    fn choice(&self, agent: u32) -> Option<bool> {
        match self.choices.get(agent as usize).map(|c| c.load(Ordering::Relaxed)) {
            Some(0) => Some(false),
            Some(1) => Some(true),
            _ => None,
        }
    }
}

impl SensingPolicy for ExternalSensing {
    fn name(&self) -> &str {
        EXTERNAL_POLICY_NAME
    }

    fn decide(&self, view: &FollowerView<'_>, memory: &mut Memory) -> Conscious {
        let rule = adaptive(view, memory);
        match self.choice(view.agent) {
            Some(true) => Conscious::High,
            Some(false) => Conscious::Low,
            None => rule,
        }
    }
}

/// One follower's observation before its decision.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub agent: u32,
    /// In order: sensor on, high-conscious, `Dynamic`, threatened, mismatched, unseen path
    /// ahead, moving obstacle in range, leader reports a mover (each 0/1); detections in the
    /// leader's latest broadcast; since the leader was last heard (s; the mission time if never);
    /// battery left (0–1); velocity (x, y, m/s); slot minus position (x, y, m); then for the
    /// [`OBSERVED_OBSTACLES`] nearest mapped obstacles, nearest first: present (0/1), nearest hull
    /// point minus position (x, y, m), velocity (x, y, m/s), zeros when absent.
    pub features: [f32; OBSERVATION_LEN],
    /// What the paper's rule would choose now (sensor on).
    pub adaptive: bool,
    /// Its leader link is alive: the choice counts (a self-leader senses whatever is chosen).
    pub link_alive: bool,
}

impl Observation {
    /// The observation of `view` with `memory`, before the decision.
    pub fn of(view: &FollowerView<'_>, memory: Memory, link_alive: bool) -> Self {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let mut f = [0.0f32; OBSERVATION_LEN];
        let head: [f32; HEAD] = [
            flag(view.sensor_on),
            flag(view.mode == Mode::HighConscious),
            flag(memory.dynamic),
            flag(view.threatened),
            flag(view.mismatched),
            flag(view.unseen_ahead),
            flag(view.moving_in_range),
            flag(view.any_reported_moving),
            view.translated_count as f32,
            view.heard_age_s().unwrap_or(view.t_s) as f32,
            (view.battery_pct() / 100.0) as f32,
            view.velocity.x,
            view.velocity.y,
            view.slot.x - view.position.x,
            view.slot.y - view.position.y,
        ];
        f[..HEAD].copy_from_slice(&head);
        let mut nearest: Vec<(f32, glam::Vec2, glam::Vec2)> = view
            .map
            .obstacles
            .iter()
            .filter_map(|o| {
                let p = crate::geometry::nearest_on_hull(view.position, &o.hull)?;
                let d = crate::geometry::point_hull_distance(view.position, &o.hull);
                Some((d, p - view.position, o.velocity.unwrap_or_default()))
            })
            .collect();
        nearest.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (k, (_, d, v)) in nearest.iter().take(OBSERVED_OBSTACLES).enumerate() {
            f[HEAD + k * PER_OBSTACLE..HEAD + (k + 1) * PER_OBSTACLE].copy_from_slice(&[1.0, d.x, d.y, v.x, v.y]);
        }
        let mut m = memory;
        let adaptive = link_alive && adaptive(view, &mut m) == Conscious::High;
        Self { agent: view.agent, features: f, adaptive, link_alive }
    }
}

/// Every follower's observation this tick, in agent-id order. Present only in a run stepped in
/// halves; written by `observe_followers` (Adapt), before the decisions.
#[derive(Resource, Debug, Clone, Default)]
pub struct Observations {
    pub rows: Vec<Observation>,
}

/// What one follower did and met in the tick just run, for an environment's reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub agent: u32,
    /// Its sensor was on this tick, and the energy it drew, mWh.
    pub sensor_on: bool,
    pub sensor_mwh: f64,
    /// Touching an obstacle, or another agent (body radius), this tick.
    pub obstacle_contact: bool,
    pub agent_contact: bool,
    /// Within `safe_distance/2` of an obstacle surface without touching it, this tick.
    pub near_miss: bool,
    /// Within `safe_distance` of an obstacle surface with its sensor off, this tick.
    pub danger_sensor_off: bool,
    /// Lost (battery empty, or a scripted loss): it flies no more.
    pub lost: bool,
}

/// Every follower's outcome of the tick just run, in agent-id order (ground truth, from the
/// Account stage's safety pass and the obstacles' true shapes).
pub fn outcomes(world: &mut World) -> Vec<Outcome> {
    use crate::agent::{AgentId, Devices, Pose, SwarmParams};
    use crate::energy::PowerParams;
    use crate::faults::Health;
    use crate::metrics::{SafetyLedger, SafetyRecord};
    use crate::mode::LeaderLink;
    use crate::obstacles::ObstacleIndex;
    use crate::sensing::SensorState;

    let dt_s = world.resource::<crate::time::SimClock>().dt_s;
    let safe_m = world.resource::<SwarmParams>().safe_distance;
    let sensor_w = world.resource::<PowerParams>().sensor_w;
    let mut in_contact: Vec<u32> = world.resource::<SafetyLedger>().agent_contacts().iter().flat_map(|&(a, b)| [a, b]).collect();
    in_contact.sort_unstable();
    let mut followers = world.query_filtered::<(&AgentId, &Pose, &Devices, &SafetyRecord, &Health), With<LeaderLink>>();
    let index = world.resource::<ObstacleIndex>();
    let mut out: Vec<Outcome> = followers
        .iter(world)
        .map(|(id, pose, devices, record, health)| {
            let sensor_on = world.get::<SensorState>(devices.sensor).is_some_and(|s| s.on);
            let close = index.clearance(pose.position, safe_m).is_some_and(|c| c < safe_m);
            Outcome {
                agent: id.0,
                sensor_on,
                sensor_mwh: if sensor_on { sensor_w * dt_s / crate::energy::J_PER_MWH } else { 0.0 },
                obstacle_contact: record.contact.0,
                agent_contact: in_contact.binary_search(&id.0).is_ok(),
                near_miss: record.contact.1,
                danger_sensor_off: close && !sensor_on,
                lost: health.is_lost(),
            }
        })
        .collect();
    out.sort_by_key(|o| o.agent);
    out
}
