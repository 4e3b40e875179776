//! The end-of-run summary (`summary.json`).

use bevy_ecs::prelude::*;
use serde::Serialize;

use crate::agent::{AgentId, Devices, Pose, Role};
use crate::comms::RadioLedger;
use crate::energy::{EnergyLedger, EnergyMwh, PowerParams, agent_energy};
use crate::faults::Health;
use crate::metrics::{LatencyLedger, SafetyLedger, SafetyRecord};
use crate::mode::Mode;
use crate::script::Destinations;
use crate::time::SimClock;

/// Which run this is. Inserted by `spawn`.
#[derive(Resource, Debug, Clone)]
pub struct RunInfo {
    pub scenario: String,
    pub seed: u64,
    /// The sensing policy's name.
    pub policy: String,
    pub arrival_radius_m: f32,
}

/// One agent's figures.
#[derive(Debug, Clone, Serialize)]
pub struct AgentSummary {
    pub id: u32,
    pub role: &'static str,
    #[serde(serialize_with = "super::round::seconds")]
    pub sensor_on_s: f64,
    #[serde(serialize_with = "super::round::seconds")]
    pub high_conscious_s: f64,
    /// Made at least one avoidance manoeuvre.
    pub deviated: bool,
    /// Largest distance from its slot (or course, for the leader) during avoidance, m.
    #[serde(serialize_with = "super::round::metres")]
    pub max_deviation_m: f32,
    pub avoidance_episodes: u32,
    pub energy_mwh: EnergyMwh,
    #[serde(serialize_with = "super::round::pct")]
    pub battery_left_pct: f64,
    /// When its battery ran out (it landed), s; null: it did not.
    #[serde(serialize_with = "super::round::seconds_or_null")]
    pub battery_empty_s: Option<f64>,
    pub messages_sent: u64,
    pub messages_heard: u64,
    /// Messages in range lost to the channel.
    pub messages_lost: u64,
    /// Messages not sent for want of airtime (`radio.max_airtime_fraction`).
    pub messages_dropped: u64,
    /// Time the radio spent transmitting, s.
    #[serde(serialize_with = "super::round::seconds")]
    pub radio_tx_s: f64,
}

/// End-to-end latency of the coordinates heard at one depth of the formation.
#[derive(Debug, Clone, Serialize)]
pub struct DepthLatency {
    /// Hops from the root leader.
    pub depth: u32,
    /// Age of the root leader's scan when translated, averaged over every fresh translation, s.
    #[serde(serialize_with = "super::round::seconds")]
    pub mean_s: f64,
    #[serde(serialize_with = "super::round::seconds")]
    pub max_s: f64,
}

/// The run's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub policy: String,
    /// False if the run stopped before its last tick.
    pub complete: bool,
    /// Why it stopped early ("interrupted", or the numerical failure), null when complete.
    pub stopped: Option<String>,
    pub ticks: u64,
    #[serde(serialize_with = "super::round::seconds")]
    pub dt_s: f64,
    #[serde(serialize_with = "super::round::seconds")]
    pub duration_s: f64,
    pub collisions: u64,
    /// The part of `collisions` between two agents (the rest are agents touching obstacles).
    pub agent_collisions: u64,
    /// Near misses begun: within safe_distance/2 of an obstacle surface, not touching.
    pub near_misses: u64,
    /// Follower-seconds within safe_distance of an obstacle surface with the sensor off, s.
    #[serde(serialize_with = "super::round::seconds")]
    pub danger_sensor_off_s: f64,
    /// Closest approach of any agent centre to an obstacle surface, m (null: never within 50 m).
    #[serde(serialize_with = "super::round::metres_or_null")]
    pub min_clearance_m: Option<f32>,
    /// Closest approach between two agent centres, m (null: never within 50 m).
    #[serde(serialize_with = "super::round::metres_or_null")]
    pub min_separation_m: Option<f32>,
    /// The first swarm's leader at the end (agent 1, or the one elected after it was lost).
    pub final_leader: u32,
    /// Every swarm's leader ended within its arrival radius of its final destination.
    pub reached_destination: bool,
    /// The first swarm's leader's distance from its final destination, m.
    #[serde(serialize_with = "super::round::metres")]
    pub leader_distance_to_destination_m: f32,
    /// All agents together.
    pub energy_mwh: EnergyMwh,
    /// Batteries and leadership over the mission.
    pub mission: MissionLife,
    /// By depth, from 1 (the root leader's own followers).
    pub latency_by_depth: Vec<DepthLatency>,
    /// Each swarm, in swarm order (one unless the scenario has `more_swarms`).
    pub swarms: Vec<SwarmSummary>,
    /// Set when there are more agents than `AGENTS_LISTED_MAX`: the per-agent figures are then
    /// only in this file (`agents_summary.csv`), so `summary.json` stays small.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agents_file: Option<&'static str>,
    /// Every agent's figures, in id order (left out of `summary.json` beyond
    /// `AGENTS_LISTED_MAX` agents; always in `agents_summary.csv`).
    #[serde(skip_serializing_if = "too_many_to_list")]
    pub agents: Vec<AgentSummary>,
}

/// Mission life: what ended the mission, batteries that ran out, leadership handovers.
#[derive(Debug, Clone, Serialize)]
pub struct MissionLife {
    /// `duration` (its `duration_s`, or stopped before it: see `complete`), or `battery_empty`
    /// (its `until`).
    pub ended_by: &'static str,
    /// When the first battery ran out, s (null: none did).
    #[serde(serialize_with = "super::round::seconds_or_null")]
    pub first_battery_empty_s: Option<f64>,
    pub batteries_empty: u64,
    /// Leadership handovers completed, and offered but failed (the leader led on).
    pub handovers: u64,
    pub handovers_failed: u64,
}

/// Most agents `summary.json` lists one by one (about 0.6 MB of JSON); beyond, they are in
/// `agents_summary.csv` only.
pub const AGENTS_LISTED_MAX: usize = 1000;

fn too_many_to_list(agents: &[AgentSummary]) -> bool {
    agents.len() > AGENTS_LISTED_MAX
}

/// One `agents_summary.csv` row: an `AgentSummary` with its energy spread into columns.
#[derive(Debug, Clone, Serialize)]
pub struct AgentSummaryRow {
    pub id: u32,
    pub swarm: u32,
    pub role: &'static str,
    #[serde(serialize_with = "super::round::seconds")]
    pub sensor_on_s: f64,
    #[serde(serialize_with = "super::round::seconds")]
    pub high_conscious_s: f64,
    pub deviated: bool,
    #[serde(serialize_with = "super::round::metres")]
    pub max_deviation_m: f32,
    pub avoidance_episodes: u32,
    #[serde(serialize_with = "super::round::mwh")]
    pub sensor_mwh: f64,
    #[serde(serialize_with = "super::round::mwh")]
    pub compute_mwh: f64,
    #[serde(serialize_with = "super::round::mwh")]
    pub radio_mwh: f64,
    #[serde(serialize_with = "super::round::mwh")]
    pub propulsion_mwh: f64,
    #[serde(serialize_with = "super::round::mwh")]
    pub total_mwh: f64,
    #[serde(serialize_with = "super::round::pct")]
    pub battery_left_pct: f64,
    /// When its battery ran out (it landed), s; null: it did not.
    #[serde(serialize_with = "super::round::seconds_or_null")]
    pub battery_empty_s: Option<f64>,
    pub messages_sent: u64,
    pub messages_heard: u64,
    pub messages_lost: u64,
    pub messages_dropped: u64,
    #[serde(serialize_with = "super::round::seconds")]
    pub radio_tx_s: f64,
}

impl Summary {
    /// The swarm (from 1) agent `id` belongs to.
    pub fn swarm_of(&self, id: u32) -> u32 {
        self.swarms.iter().rev().find(|w| id >= w.first_agent).map_or(1, |w| w.swarm)
    }

    /// `agents_summary.csv`'s rows, in id order.
    pub fn agent_rows(&self) -> impl Iterator<Item = AgentSummaryRow> + '_ {
        self.agents.iter().map(|a| AgentSummaryRow {
            id: a.id,
            swarm: self.swarm_of(a.id),
            role: a.role,
            sensor_on_s: a.sensor_on_s,
            high_conscious_s: a.high_conscious_s,
            deviated: a.deviated,
            max_deviation_m: a.max_deviation_m,
            avoidance_episodes: a.avoidance_episodes,
            sensor_mwh: a.energy_mwh.sensor,
            compute_mwh: a.energy_mwh.compute,
            radio_mwh: a.energy_mwh.radio,
            propulsion_mwh: a.energy_mwh.propulsion,
            total_mwh: a.energy_mwh.total,
            battery_left_pct: a.battery_left_pct,
            battery_empty_s: a.battery_empty_s,
            messages_sent: a.messages_sent,
            messages_heard: a.messages_heard,
            messages_lost: a.messages_lost,
            messages_dropped: a.messages_dropped,
            radio_tx_s: a.radio_tx_s,
        })
    }
}

/// One swarm's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SwarmSummary {
    /// From 1 (the scenario's `swarm`, then `more_swarms` in order).
    pub swarm: u32,
    /// Its agents are ids `first_agent .. first_agent + agents`; the first is its leader at start.
    pub first_agent: u32,
    pub agents: u32,
    /// Its leader at the end: the lowest-id leader not lost (null: none left).
    pub final_leader: Option<u32>,
    /// That leader ended within its arrival radius of the swarm's final destination.
    pub reached_destination: bool,
    /// That leader's distance from the swarm's final destination, m (null: no leader left).
    #[serde(serialize_with = "super::round::metres_or_null")]
    pub leader_distance_to_destination_m: Option<f32>,
    /// Its agents together.
    pub energy_mwh: EnergyMwh,
    /// Seconds its sensors were on, all its agents together, s.
    #[serde(serialize_with = "super::round::seconds")]
    pub sensor_on_s: f64,
    /// Contacts begun by its agents, with obstacles or agents (one with another swarm counts
    /// in both).
    pub collisions: u64,
    /// Of those, with agents of other swarms.
    pub collisions_with_other_swarms: u64,
    /// Its followers' end-to-end latency by depth.
    pub latency_by_depth: Vec<DepthLatency>,
}

/// (sum s, count, max s) by depth as the summary gives them.
fn depth_latencies(by_depth: &[(f64, u64, f64)]) -> Vec<DepthLatency> {
    by_depth
        .iter()
        .enumerate()
        .map(|(k, &(sum, n, max))| DepthLatency { depth: k as u32 + 1, mean_s: if n > 0 { sum / n as f64 } else { 0.0 }, max_s: max })
        .collect()
}

/// Builds the summary from the world after `ticks_run` ticks.
pub fn summarize(world: &mut World, ticks_run: u64) -> Summary {
    let clock = *world.resource::<SimClock>();
    let info = world.resource::<RunInfo>().clone();
    let safety = world.resource::<SafetyLedger>().clone();
    let latency = world.resource::<LatencyLedger>().clone();
    let destinations = world.resource::<Destinations>().clone();
    let batteries = world.resource::<crate::energy::Batteries>().clone();
    let handovers = world.resource::<crate::mode::Handovers>().counts();
    let mut swarms: Vec<SwarmSummary> = (0..destinations.by_swarm.len())
        .map(|k| SwarmSummary {
            swarm: k as u32 + 1,
            first_agent: destinations.swarms.first_id(k),
            agents: 0,
            final_leader: None,
            reached_destination: false,
            leader_distance_to_destination_m: None,
            energy_mwh: EnergyMwh::default(),
            sensor_on_s: 0.0,
            collisions: 0,
            collisions_with_other_swarms: 0,
            latency_by_depth: latency.by_swarm.get(k).map_or_else(Vec::new, |d| depth_latencies(d)),
        })
        .collect();
    for e in &world.resource::<super::Recorder>().events {
        if let super::EventKind::Collision { agent, other_agent } = e.kind {
            let (a, b) = (destinations.swarms.of(agent), other_agent.map(|o| destinations.swarms.of(o)));
            swarms[a].collisions += 1;
            if let Some(b) = b.filter(|&b| b != a) {
                swarms[b].collisions += 1;
                swarms[a].collisions_with_other_swarms += 1;
                swarms[b].collisions_with_other_swarms += 1;
            }
        }
    }
    let mut agents: Vec<AgentSummary> = Vec::new();
    let mut q = world.query::<(&AgentId, &Mode, &Pose, &Devices, &EnergyLedger, &SafetyRecord, &Health)>();
    let rows: Vec<_> = q
        .iter(world)
        .map(|(id, role, pose, devices, ledger, record, health)| {
            (*id, role.role(), *pose, *devices, ledger.clone(), record.deviation, health.is_lost())
        })
        .collect();
    let power = *world.resource::<PowerParams>();
    for (id, role, pose, devices, ledger, dev, lost) in rows {
        let radio = world.get::<RadioLedger>(devices.radio).cloned();
        let energy = agent_energy(&clock, &ledger, &power, radio.as_ref());
        let sensor_on_s = f64::from(ledger.sensor_on_ticks) / f64::from(clock.ticks_per_second);
        let k = destinations.swarms.of(id.0);
        let swarm = &mut swarms[k];
        // A swarm's leader at the end: the lowest-id leader not lost (its first agent unless elected).
        if role == Role::Leader && !lost && swarm.final_leader.is_none_or(|l| id.0 < l) {
            swarm.final_leader = Some(id.0);
            swarm.leader_distance_to_destination_m = Some(pose.position.distance(destinations.by_swarm[k].last()));
        }
        agents.push(AgentSummary {
            id: id.0,
            role: role.name(),
            sensor_on_s,
            high_conscious_s: f64::from(ledger.high_conscious_ticks) / f64::from(clock.ticks_per_second),
            deviated: dev.deviated,
            max_deviation_m: dev.max_deviation_m,
            avoidance_episodes: dev.episodes,
            energy_mwh: energy,
            battery_left_pct: crate::energy::battery_left_pct(&energy, &power),
            battery_empty_s: batteries.of(id),
            messages_sent: radio.as_ref().map_or(0, |r| u64::from(r.messages_sent)),
            messages_heard: radio.as_ref().map_or(0, |r| u64::from(r.messages_heard)),
            messages_lost: radio.as_ref().map_or(0, |r| u64::from(r.messages_lost)),
            messages_dropped: radio.as_ref().map_or(0, |r| u64::from(r.messages_dropped)),
            radio_tx_s: radio.as_ref().map_or(0.0, |r| r.tx_airtime_s),
        });
    }
    agents.sort_by_key(|a| a.id);
    let energy = agents.iter().fold(EnergyMwh::default(), |acc, a| acc + a.energy_mwh);
    // Sums in id order, as the total.
    for a in &agents {
        let swarm = &mut swarms[destinations.swarms.of(a.id)];
        swarm.agents += 1;
        swarm.energy_mwh = swarm.energy_mwh + a.energy_mwh;
        swarm.sensor_on_s += a.sensor_on_s;
    }
    for swarm in &mut swarms {
        swarm.reached_destination = swarm.leader_distance_to_destination_m.is_some_and(|d| d <= info.arrival_radius_m);
    }
    let first = &swarms[0];
    Summary {
        scenario: info.scenario,
        seed: info.seed,
        policy: info.policy.clone(),
        complete: ticks_run == clock.total_ticks || batteries.over(),
        stopped: None,
        ticks: ticks_run,
        dt_s: clock.dt_s,
        duration_s: ticks_run as f64 / f64::from(clock.ticks_per_second),
        collisions: safety.collisions,
        agent_collisions: safety.agent_collisions,
        near_misses: safety.near_misses,
        danger_sensor_off_s: safety.danger_sensor_off_s,
        min_clearance_m: safety.min_clearance_m,
        min_separation_m: safety.min_separation_m,
        final_leader: first.final_leader.unwrap_or(u32::MAX),
        reached_destination: swarms.iter().all(|w| w.reached_destination),
        leader_distance_to_destination_m: first.leader_distance_to_destination_m.unwrap_or(f32::INFINITY),
        energy_mwh: energy,
        mission: MissionLife {
            ended_by: if batteries.over() { "battery_empty" } else { "duration" },
            first_battery_empty_s: batteries.first_s(),
            batteries_empty: batteries.emptied.len() as u64,
            handovers: handovers.0,
            handovers_failed: handovers.1,
        },
        latency_by_depth: depth_latencies(&latency.merged()),
        swarms,
        agents_file: (agents.len() > AGENTS_LISTED_MAX).then_some("agents_summary.csv"),
        agents,
    }
}
