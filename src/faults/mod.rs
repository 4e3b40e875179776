//! Faults a scenario injects (`faults: [...]`), applied at the start of each tick (Script stage).
//! The swarm's answer to losing its leader, the election, is `mode::elect`.
//!
//! - `AgentLoss`: the agent stops where it is, its radio goes silent and its sensor off.
//! - `GpsDrift`: a follower's own position estimate drifts from the truth at a constant rate;
//!   it translates, replies and keeps its slot with the wrong position (the leader ranges the
//!   true one, which is how the cross-check finds it).
//! - `SensorFailure`: the sensor cannot be turned on for a while.
//! - An empty battery (`energy::BatteryEmpty`, told by Account the tick before): the agent
//!   lands, as a lost agent stops.
//!
//! Faults never switch a sensor themselves: `apply_faults` marks it failed (`SensorFault`), every
//! reader before Adapt asks [`crate::sensing::scanning`], and `apply_sensing_policy` switches it
//! off in Adapt.
//! - `RadioSilence` lives in [`crate::comms::Channel`].

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::{AgentId, Devices};
use crate::schedule::{ScriptSystems, SimPlugin};
use crate::time::SimClock;

/// The scenario's agent faults, by kind. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Default)]
pub struct FaultPlan {
    /// (agent, at s).
    pub agent_losses: Vec<(AgentId, f64)>,
    /// (agent, from s, drift m/s).
    pub gps_drifts: Vec<(AgentId, f64, Vec2)>,
    /// (agent, from s, to s).
    pub sensor_failures: Vec<(AgentId, f64, f64)>,
}

/// An agent's health and its own position error. Written by `apply_faults` (Script) and
/// `elect_new_leaders` (Adapt).
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct Health {
    /// Lost (stopped, silent, blind) since this tick ([`crate::time::SimClock::stamp`]: the
    /// first tick at or after the loss).
    pub lost_since_tick: Option<u32>,
    /// A lost leader whose followers have elected a successor.
    pub succeeded: bool,
    /// Its position estimate minus its true position, m.
    pub position_error: Vec2,
}

impl Health {
    pub fn is_lost(&self) -> bool {
        self.lost_since_tick.is_some()
    }
}

/// On a sensor: it cannot work now (a `SensorFailure`, or its agent is lost). Written by
/// `apply_faults`; a request to `apply_sensing_policy`, which switches the sensor off.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct SensorFault {
    pub failed: bool,
}

/// Applies the fault plan at this tick's time.
pub(crate) fn apply_faults(
    clock: Res<SimClock>,
    plan: Res<FaultPlan>,
    mut agents: Query<(&AgentId, &Devices, &mut Health)>,
    mut sensors: Query<&mut SensorFault>,
    mut emptied: MessageReader<crate::energy::BatteryEmpty>,
) {
    // Batteries that ran out in last tick's Account, in id order.
    let empty: Vec<AgentId> = emptied.read().map(|e| e.agent).collect();
    if plan.agent_losses.is_empty() && plan.gps_drifts.is_empty() && plan.sensor_failures.is_empty() && empty.is_empty() {
        return;
    }
    let t = clock.t_s;
    for (id, devices, mut health) in &mut agents {
        let lost = plan.agent_losses.iter().any(|&(a, at)| a == *id && t >= at - 1e-9) || empty.binary_search(id).is_ok();
        if health.lost_since_tick.is_none() && lost {
            health.lost_since_tick = Some(clock.stamp());
        }
        if let Some(&(_, from, rate)) = plan.gps_drifts.iter().find(|(a, from, _)| a == id && t >= *from - 1e-9) {
            health.position_error = rate * (t - from) as f32;
        }
        let failed = health.is_lost() || plan.sensor_failures.iter().any(|&(a, from, to)| a == *id && t >= from - 1e-9 && t < to);
        if let Ok(mut fault) = sensors.get_mut(devices.sensor)
            && fault.failed != failed
        {
            fault.failed = failed;
        }
    }
}

/// Faults, in Script.
pub struct FaultsPlugin;

impl SimPlugin for FaultsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<FaultPlan>();
        stages.add_script(ScriptSystems::Faults, apply_faults);
    }
}

impl From<&crate::scenario::Scenario> for FaultPlan {
    /// The scenario's agent faults by kind (radio silences belong to `comms::Channel`).
    fn from(s: &crate::scenario::Scenario) -> Self {
        use crate::scenario::FaultSpec;
        let mut plan = FaultPlan::default();
        for f in &s.faults {
            match *f {
                FaultSpec::AgentLoss { agent, at_s } => plan.agent_losses.push((AgentId(agent), at_s)),
                FaultSpec::GpsDrift { agent, from_s, drift_x_m_s, drift_y_m_s } => {
                    plan.gps_drifts.push((AgentId(agent), from_s, Vec2::new(drift_x_m_s, drift_y_m_s)))
                }
                FaultSpec::SensorFailure { agent, from_s, to_s } => plan.sensor_failures.push((AgentId(agent), from_s, to_s)),
                FaultSpec::RadioSilence { .. } => {}
            }
        }
        plan
    }
}
