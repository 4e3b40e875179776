//! The Record stage.

use bevy_ecs::prelude::*;
use serde::Serialize;

use crate::agent::{AgentId, Devices, Pose};
use crate::avoidance::{AvoidanceChanged, Decision, Side};
use crate::comms::RadioLedger;
use crate::cross_check::DynamicReason;
use crate::energy::{EnergyLedger, PowerParams, agent_energy};
use crate::frames::LeaderEstimate;
use crate::metrics::{Collision, DeviationEnded};
use crate::mode::DynamicDeclared;
use crate::mode::{Mode, ModeChanged, SensorSwitched};
use crate::schedule::{SimPlugin, SimSystems};
use crate::script::DestinationMoved;
use crate::sensing::SensorState;
use crate::time::SimClock;

/// One `agents.csv` row.
#[derive(Debug, Clone, Serialize)]
pub struct AgentRow {
    pub t_s: f64,
    pub agent: u32,
    pub x_m: f32,
    pub y_m: f32,
    pub heading_rad: f32,
    /// Written as its name (`Mode::name`); held as the enum, so a row is 48 bytes, not 64.
    #[serde(serialize_with = "mode_name")]
    pub mode: Mode,
    pub sensor_on: bool,
    /// Energy used so far, all components, mWh.
    pub energy_mwh: f64,
    /// Battery left, per cent of its capacity.
    pub battery_pct: f32,
    /// Distance from the formation slot (followers; empty for the leader), m.
    pub slot_error_m: Option<f32>,
}

impl AgentRow {
    /// The row with its energy and battery state of charge.
    fn with_energy(self, energy: &crate::energy::EnergyMwh, power: &crate::energy::PowerParams) -> Self {
        Self { energy_mwh: energy.total, battery_pct: crate::energy::battery_left_pct(energy, power) as f32, ..self }
    }
}

fn mode_name<S: serde::Serializer>(mode: &Mode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(mode.name())
}

/// What happened, one `events.jsonl` line each.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    ModeChanged {
        agent: u32,
        from: &'static str,
        to: &'static str,
    },
    SensorSwitched {
        agent: u32,
        on: bool,
    },
    /// Algorithm 7 took over; `offline` when the agent acted on translated coordinates only.
    AvoidanceStarted {
        agent: u32,
        decision: &'static str,
        side: Option<&'static str>,
        offline: bool,
    },
    AvoidanceCleared {
        agent: u32,
    },
    DeviationEnded {
        agent: u32,
        max_deviation_m: f32,
    },
    Collision {
        agent: u32,
        other_agent: Option<u32>,
    },
    /// The agent's battery ran out: it lands.
    BatteryEmpty {
        agent: u32,
    },
    /// `agent` took over leading its swarm from `from` (a handover, `leadership`).
    LeadershipHandedOver {
        agent: u32,
        from: u32,
    },
    /// A handover offered by `agent` (the leader) to `candidate` failed; `agent` leads on.
    HandoverFailed {
        agent: u32,
        candidate: u32,
    },
    DestinationMoved {
        /// Swarm number, from 1 (the scenario's `swarm`).
        swarm: u32,
        x_m: f32,
        y_m: f32,
    },
    /// Set-Dynamic reached a follower whose flag was off: `motion` (the leader saw a moving
    /// obstacle) or `mismatch` (its cross-check, with the deltas).
    DynamicSet {
        agent: u32,
        reason: &'static str,
        delta_c_m: Option<f32>,
        delta_a_deg: Option<f32>,
    },
}

impl EventKind {
    fn sort_key(&self) -> u32 {
        match self {
            EventKind::ModeChanged { agent, .. }
            | EventKind::SensorSwitched { agent, .. }
            | EventKind::AvoidanceStarted { agent, .. }
            | EventKind::AvoidanceCleared { agent }
            | EventKind::DeviationEnded { agent, .. }
            | EventKind::Collision { agent, .. }
            | EventKind::DynamicSet { agent, .. }
            | EventKind::BatteryEmpty { agent }
            | EventKind::LeadershipHandedOver { agent, .. }
            | EventKind::HandoverFailed { agent, .. } => *agent,
            EventKind::DestinationMoved { .. } => 0,
        }
    }
}

/// An event with its time.
#[derive(Debug, Clone, Serialize)]
pub struct EventRow {
    pub t_s: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// Everything recorded so far. Written by the Record stage only.
#[derive(Resource, Debug, Default)]
pub struct Recorder {
    /// Keep a row every this many ticks (and on the last tick).
    pub every_ticks: u32,
    pub rows: Vec<AgentRow>,
    pub events: Vec<EventRow>,
}

impl Recorder {
    /// Lets go of the rows once they are written out (`Simulation::run_streaming`): the buffer
    /// is kept for the next tick when every tick is recorded, and freed otherwise, so that a
    /// row per agent (48 B) is not held between recorded ticks.
    pub fn hand_off(&mut self) {
        if self.every_ticks > 1 {
            self.rows = Vec::new();
        } else {
            self.rows.clear();
        }
    }
}

/// Appends one row per agent, in agent-id order, on recorded ticks.
#[allow(clippy::type_complexity)]
pub(crate) fn record_rows(
    clock: Res<SimClock>,
    mut recorder: ResMut<Recorder>,
    power: Res<PowerParams>,
    agents: Query<(&AgentId, &Pose, &Mode, &Devices, &EnergyLedger, Option<&LeaderEstimate>)>,
    sensors: Query<&SensorState>,
    radios: Query<&RadioLedger>,
) {
    let every = u64::from(recorder.every_ticks.max(1));
    if !clock.tick.is_multiple_of(every) && !clock.is_last_tick() {
        return;
    }
    let t_s = clock.time_after(clock.tick);
    // Straight into the recorder, sorted in place: a million rows are not held twice.
    let recorder = &mut *recorder;
    let first = recorder.rows.len();
    recorder.rows.reserve_exact(agents.iter().len());
    recorder.rows.extend(agents.iter().map(|(id, pose, mode, devices, ledger, leader)| {
        AgentRow {
            t_s,
            agent: id.0,
            x_m: pose.position.x,
            y_m: pose.position.y,
            heading_rad: pose.heading,
            mode: *mode,
            sensor_on: sensors.get(devices.sensor).is_ok_and(|s| s.on),
            energy_mwh: 0.0,
            battery_pct: 0.0,
            slot_error_m: leader.map(|l| pose.position.distance(l.reference)),
        }
        .with_energy(&agent_energy(&clock, ledger, &power, radios.get(devices.radio).ok()), &power)
    }));
    // Agent ids are unique, so an unstable sort gives the one order.
    recorder.rows[first..].sort_unstable_by_key(|r| r.agent);
}

fn decision_name(d: Decision) -> (&'static str, Option<&'static str>) {
    let side = |s: Side| Some(if s == Side::Left { "left" } else { "right" });
    match d {
        Decision::Clear => ("clear", None),
        Decision::Bypass { side: s, merged: false } => ("bypass", side(s)),
        Decision::Bypass { side: s, merged: true } => ("bypass-merged", side(s)),
        Decision::Gap { side: s } => ("gap", side(s)),
        Decision::Boxed => ("boxed", None),
        Decision::Yield => ("yield", None),
    }
}

/// Turns this tick's messages into events, ordered by agent id.
#[allow(clippy::too_many_arguments)]
pub(crate) fn record_events(
    clock: Res<SimClock>,
    mut recorder: ResMut<Recorder>,
    mut modes: MessageReader<ModeChanged>,
    mut sensors: MessageReader<SensorSwitched>,
    mut avoidance: MessageReader<AvoidanceChanged>,
    mut deviations: MessageReader<DeviationEnded>,
    mut collisions: MessageReader<Collision>,
    mut destinations: MessageReader<DestinationMoved>,
    mut dynamics: MessageReader<DynamicDeclared>,
    mut batteries: MessageReader<crate::energy::BatteryEmpty>,
    mut handovers: MessageReader<crate::mode::Handover>,
) {
    let mut events: Vec<EventKind> = Vec::new();
    events.extend(destinations.read().map(|m| EventKind::DestinationMoved { swarm: m.swarm, x_m: m.to.x, y_m: m.to.y }));
    events.extend(modes.read().map(|m| EventKind::ModeChanged { agent: m.agent.0, from: m.from.name(), to: m.to.name() }));
    events.extend(sensors.read().map(|m| EventKind::SensorSwitched { agent: m.agent.0, on: m.on }));
    events.extend(avoidance.read().map(|m| {
        if m.decision.is_avoiding() {
            let (decision, side) = decision_name(m.decision);
            EventKind::AvoidanceStarted { agent: m.agent.0, decision, side, offline: !m.sensing }
        } else {
            EventKind::AvoidanceCleared { agent: m.agent.0 }
        }
    }));
    events.extend(deviations.read().map(|m| EventKind::DeviationEnded { agent: m.agent.0, max_deviation_m: m.max_deviation_m }));
    events.extend(collisions.read().map(|m| EventKind::Collision { agent: m.agent.0, other_agent: m.other.map(|o| o.0) }));
    events.extend(dynamics.read().map(|m| match m.reason {
        DynamicReason::Motion => EventKind::DynamicSet { agent: m.agent.0, reason: "motion", delta_c_m: None, delta_a_deg: None },
        DynamicReason::Mismatch { delta_c_m, delta_a_rad } => {
            EventKind::DynamicSet { agent: m.agent.0, reason: "mismatch", delta_c_m: Some(delta_c_m), delta_a_deg: Some(delta_a_rad.to_degrees()) }
        }
    }));
    events.extend(batteries.read().map(|m| EventKind::BatteryEmpty { agent: m.agent.0 }));
    events.extend(handovers.read().map(|m| match *m {
        crate::mode::Handover::Completed { from, to } => EventKind::LeadershipHandedOver { agent: to.0, from: from.0 },
        crate::mode::Handover::Failed { leader, candidate } => EventKind::HandoverFailed { agent: leader.0, candidate: candidate.0 },
    }));
    events.sort_by_key(EventKind::sort_key);
    recorder.events.extend(events.into_iter().map(|kind| EventRow { t_s: clock.t_s, kind }));
}

/// Telemetry, in the Record stage.
pub struct TelemetryPlugin;

impl SimPlugin for TelemetryPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<Recorder>();
        stages.add(SimSystems::Record, (record_rows, record_events).chain());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_is_48_bytes_and_writes_the_modes_name() {
        // A million followers recorded every second keep one row each per record.
        assert_eq!(std::mem::size_of::<AgentRow>(), 48);
        let row = AgentRow {
            t_s: 0.5,
            agent: 2,
            x_m: 1.0,
            y_m: 2.0,
            heading_rad: 0.0,
            mode: Mode::HighConscious,
            sensor_on: true,
            energy_mwh: 3.0,
            battery_pct: 99.5,
            slot_error_m: None,
        };
        let text = String::from_utf8(crate::telemetry::csv_bytes([&row]).unwrap()).unwrap();
        assert_eq!(text.lines().nth(1), Some("0.5,2,1.0,2.0,0.0,high,true,3.0,99.5,"), "{text}");
    }

    #[test]
    fn handing_off_frees_the_rows_unless_every_tick_is_recorded() {
        let filled = |every_ticks| {
            let mut recorder = Recorder { every_ticks, ..Default::default() };
            recorder.rows.reserve_exact(1000);
            recorder.hand_off();
            (recorder.rows.len(), recorder.rows.capacity())
        };
        // Recorded every tick: the buffer is refilled next tick, so it is kept.
        let (len, capacity) = filled(1);
        assert_eq!(len, 0);
        assert!(capacity >= 1000);
        // Recorded every 100 ticks: nothing is held for the 99 ticks between.
        assert_eq!(filled(100), (0, 0));
    }
}
