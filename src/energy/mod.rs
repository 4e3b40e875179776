//! Energy per agent and per component: sensor (power × on-time), compute (by role: the leader
//! role's board at its draw; a follower's active while it processes its own sensor data, idle
//! otherwise), radio (TX airtime × TX power, RX power the rest of the time), propulsion (optional:
//! `propulsion.rs`, the rotary-wing model of Zeng, Xu and Zhang 2019) and the battery they
//! drain. Sensing, compute and radio time is counted in whole ticks, so those ledgers add no
//! rounding; propulsion, which depends on the speed flown, is summed in joules. An agent whose
//! battery is empty lands (`BatteryEmpty`, applied by `faults::apply_faults`); a lost agent
//! draws nothing more.

mod battery;
mod propulsion;

pub use battery::{Batteries, BatteryEmpty, Until, UntilBatteryEmpty};
pub use propulsion::PropulsionModel;

use bevy_ecs::prelude::*;

use crate::agent::{AgentId, Devices, Velocity};
use crate::comms::RadioLedger;
use crate::faults::Health;
use crate::mode::Mode;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::SensorState;
use crate::time::SimClock;

/// Ticks spent in each power state, per agent, and propulsion energy. Written by
/// `account_energy` (Account). Tick counts are 32-bit (32 B a row with the propulsion sum):
/// validation keeps a mission within `u32::MAX` ticks.
#[derive(Component, Debug, Clone, Default)]
pub struct EnergyLedger {
    /// Ticks the agent has been up (a lost agent's ledger stops).
    pub ticks: u32,
    pub sensor_on_ticks: u32,
    /// Ticks its computer processed its own sensor data (every tick in the leader role).
    pub compute_active_ticks: u32,
    /// The part of `compute_active_ticks` in the leader role.
    pub leading_ticks: u32,
    pub high_conscious_ticks: u32,
    /// Propulsion energy so far, J (0 without a propulsion model).
    pub propulsion_j: f64,
}

/// Every agent's power draws. Compute follows the role: whoever leads draws `leader_compute_w`
/// (the leader role always processes its sensor data), a follower `compute_active_w` or
/// `compute_idle_w`. Every agent is built from the run's one hardware profile, so the draws are
/// a resource, not a copy (or a shared handle) in each of a million agent rows. Inserted by
/// `spawn` from the hardware profile.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct PowerParams {
    pub sensor_w: f64,
    /// The leader role's computer, W.
    pub leader_compute_w: f64,
    /// The follower role's computer while it processes its own sensor data, and otherwise, W.
    pub compute_active_w: f64,
    pub compute_idle_w: f64,
    pub radio_tx_w: f64,
    pub radio_rx_w: f64,
    /// Battery capacity, mWh.
    pub battery_mwh: f64,
    /// Propulsion power as a function of airspeed; `None`: not counted (the paper).
    pub propulsion: Option<PropulsionModel>,
    /// The most the agent can draw, W (`with_peak`): until that much could have emptied the
    /// battery, `account_energy` does not sum its energy.
    pub peak_w: f64,
}

impl PowerParams {
    /// These draws with `peak_w` set for an agent flying at most `max_speed_m_s`.
    pub fn with_peak(self, max_speed_m_s: f64) -> Self {
        let compute = self.leader_compute_w.max(self.compute_active_w).max(self.compute_idle_w);
        let propulsion = self.propulsion.map_or(0.0, |p| p.most_w(max_speed_m_s));
        Self { peak_w: self.sensor_w + compute + self.radio_tx_w.max(self.radio_rx_w) + propulsion, ..self }
    }
}

/// Energy used so far, mWh, by component.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EnergyMwh {
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub sensor: f64,
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub compute: f64,
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub radio: f64,
    /// 0 unless the hardware profile has a propulsion model.
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub propulsion: f64,
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub total: f64,
}

impl std::ops::Add for EnergyMwh {
    type Output = EnergyMwh;
    fn add(self, o: EnergyMwh) -> EnergyMwh {
        EnergyMwh {
            sensor: self.sensor + o.sensor,
            compute: self.compute + o.compute,
            radio: self.radio + o.radio,
            propulsion: self.propulsion + o.propulsion,
            total: self.total + o.total,
        }
    }
}

/// Joules (W·s) to mWh.
pub(crate) const J_PER_MWH: f64 = 3.6;

impl EnergyLedger {
    /// Energy so far, given the step `dt_s` and the radio's total TX airtime.
    pub fn energy(&self, power: &PowerParams, dt_s: f64, tx_airtime_s: f64) -> EnergyMwh {
        let t = f64::from(self.ticks) * dt_s;
        let sensor = power.sensor_w * f64::from(self.sensor_on_ticks) * dt_s / J_PER_MWH;
        let active = f64::from(self.compute_active_ticks) * dt_s;
        let leading = f64::from(self.leading_ticks) * dt_s;
        let compute =
            (power.leader_compute_w * leading + power.compute_active_w * (active - leading) + power.compute_idle_w * (t - active)) / J_PER_MWH;
        let tx = tx_airtime_s.min(t);
        let radio = (power.radio_tx_w * tx + power.radio_rx_w * (t - tx)) / J_PER_MWH;
        let propulsion = self.propulsion_j / J_PER_MWH;
        EnergyMwh { sensor, compute, radio, propulsion, total: sensor + compute + radio + propulsion }
    }
}

/// Counts this tick into the ledger of each agent that is up: sensor on, compute active (sensor
/// on, leading or high-conscious), leading, high-conscious, and the propulsion power of the
/// speed it flew; then tells of each battery that this tick emptied (`BatteryEmpty`, in id
/// order).
#[allow(clippy::type_complexity)]
pub(crate) fn account_energy(
    clock: Res<SimClock>,
    power: Res<PowerParams>,
    mut agents: Query<(&AgentId, &Mode, &Devices, &Health, &Velocity, &mut EnergyLedger)>,
    sensors: Query<&SensorState>,
    radios: Query<&RadioLedger>,
    mut batteries: ResMut<Batteries>,
    mut emptied: MessageWriter<BatteryEmpty>,
) {
    let (dt_s, power) = (clock.dt_s, &*power);
    let empty = crate::parallel::Reports::default();
    // Each agent writes only its own ledger (integer counts; its own propulsion sum): the same
    // on any number of threads.
    crate::parallel::for_each_chunk!(mut agents, |(ids, modes, devices, healths, velocities, ledgers)| {
        let rows = ids.iter().zip(modes).zip(devices).zip(healths).zip(velocities).zip(ledgers.iter_mut());
        for (((((id, mode), devices), health), velocity), ledger) in rows {
            if health.is_lost() {
                continue;
            }
            let sensor_on = sensors.get(devices.sensor).is_ok_and(|s| s.on);
            let leading = *mode == Mode::Leader;
            ledger.ticks += 1;
            ledger.sensor_on_ticks += u32::from(sensor_on);
            ledger.compute_active_ticks += u32::from(sensor_on || leading || mode.is_high_conscious());
            ledger.leading_ticks += u32::from(leading);
            ledger.high_conscious_ticks += u32::from(mode.is_high_conscious());
            if let Some(model) = power.propulsion {
                ledger.propulsion_j += model.power_w(f64::from(velocity.0.length())) * dt_s;
            }
            // Nothing drawn at the most it could have been yet fills the battery: no exact sum.
            if f64::from(ledger.ticks) * dt_s * power.peak_w / J_PER_MWH < power.battery_mwh {
                continue;
            }
            if agent_energy(&clock, ledger, power, radios.get(devices.radio).ok()).total >= power.battery_mwh {
                empty.push(BatteryEmpty { agent: *id });
            }
        }
    });
    let empty = empty.sorted_by_key(|e| e.agent);
    batteries.emptied.extend(empty.iter().map(|e| (e.agent, clock.t_s)));
    emptied.write_batch(empty);
}

/// An agent's energy so far from the world (used by telemetry and the summary).
pub fn agent_energy(clock: &SimClock, ledger: &EnergyLedger, power: &PowerParams, radio: Option<&RadioLedger>) -> EnergyMwh {
    ledger.energy(power, clock.dt_s, radio.map_or(0.0, |r| r.tx_airtime_s))
}

/// An agent's battery left, per cent of its capacity (0 when empty).
pub fn battery_left_pct(energy: &EnergyMwh, power: &PowerParams) -> f64 {
    (100.0 * (1.0 - energy.total / power.battery_mwh)).max(0.0)
}

/// Energy bookkeeping, in the Account stage.
pub struct EnergyPlugin;

impl SimPlugin for EnergyPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        bevy_ecs::message::MessageRegistry::register_message::<BatteryEmpty>(world);
        world.init_resource::<Batteries>();
        stages.add(SimSystems::Account, account_energy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comms::RadioParams;

    #[test]
    fn paper_sensor_energy_for_450_s_at_8_w_is_1000_mwh() {
        let p = PowerParams {
            sensor_w: 8.0,
            leader_compute_w: 4.5,
            compute_active_w: 2.4,
            compute_idle_w: 1.4,
            radio_tx_w: 0.71,
            radio_rx_w: 0.182,
            battery_mwh: 45_000.0,
            propulsion: None,
            peak_w: 0.0,
        }
        .with_peak(2.25);
        assert!((p.peak_w - (8.0 + 4.5 + 0.71)).abs() < 1e-12);
        let l = EnergyLedger { ticks: 4500, sensor_on_ticks: 4500, ..Default::default() };
        let e = l.energy(&p, 0.1, 0.0);
        assert!((e.sensor - 1000.0).abs() < 1e-9);
        assert!((e.compute - 1.4 * 450.0 / 3.6).abs() < 1e-9);
        assert!((e.radio - 0.182 * 450.0 / 3.6).abs() < 1e-9);
        // Compute follows the role: 100 s leading at 4.5 W, 50 s sensing as a follower at
        // 2.4 W, the other 300 s idle at 1.4 W.
        let l = EnergyLedger { ticks: 4500, compute_active_ticks: 1500, leading_ticks: 1000, ..Default::default() };
        let e = l.energy(&p, 0.1, 0.0);
        assert!((e.compute - (4.5 * 100.0 + 2.4 * 50.0 + 1.4 * 300.0) / 3.6).abs() < 1e-9, "{e:?}");
        assert!((e.total - (e.sensor + e.compute + e.radio + e.propulsion)).abs() < 1e-12);
    }

    #[test]
    fn a_ledger_row_is_32_bytes() {
        assert_eq!(std::mem::size_of::<EnergyLedger>(), 32);
    }

    #[test]
    fn xbee_airtime_counts_frame_overhead() {
        let r = RadioParams { range_m: 100.0, tx_w: 0.71, rx_w: 0.182, data_rate_bps: 250_000.0, frame_payload_bytes: 100, frame_overhead_bytes: 19 };
        // 150 B payload → 2 frames → 188 B on air → 6.016 ms.
        assert!((r.airtime_s(150) - 188.0 * 8.0 / 250_000.0).abs() < 1e-12);
    }
}
