//! Energy per agent and per component: sensor (power × on-time), compute (active while the
//! agent processes its own sensor data, idle otherwise), radio (TX airtime × TX power, RX power
//! the rest of the time), and the battery they drain. Propulsion is not modelled (nor is it in
//! the paper). Time is counted in whole ticks, so the ledgers add no rounding.

use bevy_ecs::prelude::*;

use crate::agent::Devices;
use crate::comms::RadioLedger;
use crate::mode::Mode;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::SensorState;
use crate::time::SimClock;

/// Ticks spent in each power state, per agent. Written by `account_energy` (Account).
#[derive(Component, Debug, Clone, Default)]
pub struct EnergyLedger {
    pub ticks: u64,
    pub sensor_on_ticks: u64,
    pub compute_active_ticks: u64,
    pub high_conscious_ticks: u64,
}

/// An agent's power draws, shared by every agent built the same (copy-on-write). Written by
/// `spawn` from the hardware profile.
pub type PowerProfile = crate::shared::Shared<PowerParams>;

/// An agent's power draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerParams {
    pub sensor_w: f64,
    pub compute_active_w: f64,
    pub compute_idle_w: f64,
    pub radio_tx_w: f64,
    pub radio_rx_w: f64,
    /// Battery capacity, mWh.
    pub battery_mwh: f64,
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
    #[serde(serialize_with = "crate::telemetry::round::mwh")]
    pub total: f64,
}

impl std::ops::Add for EnergyMwh {
    type Output = EnergyMwh;
    fn add(self, o: EnergyMwh) -> EnergyMwh {
        EnergyMwh { sensor: self.sensor + o.sensor, compute: self.compute + o.compute, radio: self.radio + o.radio, total: self.total + o.total }
    }
}

/// Joules (W·s) to mWh.
const J_PER_MWH: f64 = 3.6;

impl EnergyLedger {
    /// Energy so far, given the step `dt_s` and the radio's total TX airtime.
    pub fn energy(&self, power: &PowerParams, dt_s: f64, tx_airtime_s: f64) -> EnergyMwh {
        let t = self.ticks as f64 * dt_s;
        let sensor = power.sensor_w * self.sensor_on_ticks as f64 * dt_s / J_PER_MWH;
        let active = self.compute_active_ticks as f64 * dt_s;
        let compute = (power.compute_active_w * active + power.compute_idle_w * (t - active)) / J_PER_MWH;
        let tx = tx_airtime_s.min(t);
        let radio = (power.radio_tx_w * tx + power.radio_rx_w * (t - tx)) / J_PER_MWH;
        EnergyMwh { sensor, compute, radio, total: sensor + compute + radio }
    }
}

/// Counts this tick into each agent's ledger: sensor on, compute active (sensor on or not
/// following), high-conscious.
pub(crate) fn account_energy(mut agents: Query<(&Mode, &Devices, &mut EnergyLedger)>, sensors: Query<&SensorState>) {
    // Each agent writes only its own ledger (integer counts): the same on any number of threads.
    crate::parallel::for_each!(mut agents, |(mode, devices, mut ledger)| {
        let sensor_on = sensors.get(devices.sensor).is_ok_and(|s| s.on);
        ledger.ticks += 1;
        ledger.sensor_on_ticks += u64::from(sensor_on);
        ledger.compute_active_ticks += u64::from(sensor_on || *mode == Mode::Leader || mode.is_high_conscious());
        ledger.high_conscious_ticks += u64::from(mode.is_high_conscious());
    });
}

/// An agent's energy so far from the world (used by telemetry and the summary).
pub fn agent_energy(clock: &SimClock, ledger: &EnergyLedger, power: &PowerParams, radio: Option<&RadioLedger>) -> EnergyMwh {
    ledger.energy(power, clock.dt_s, radio.map_or(0.0, |r| r.tx_airtime_s))
}

/// Energy bookkeeping, in the Account stage.
pub struct EnergyPlugin;

impl SimPlugin for EnergyPlugin {
    fn build(&self, _world: &mut World, stages: &mut crate::schedule::Stages) {
        stages.add(SimSystems::Account, account_energy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comms::RadioParams;

    #[test]
    fn paper_sensor_energy_for_450_s_at_8_w_is_1000_mwh() {
        let p = PowerParams { sensor_w: 8.0, compute_active_w: 2.4, compute_idle_w: 1.4, radio_tx_w: 0.71, radio_rx_w: 0.182, battery_mwh: 45_000.0 };
        let l = EnergyLedger { ticks: 4500, sensor_on_ticks: 4500, compute_active_ticks: 0, high_conscious_ticks: 0 };
        let e = l.energy(&p, 0.1, 0.0);
        assert!((e.sensor - 1000.0).abs() < 1e-9);
        assert!((e.compute - 1.4 * 450.0 / 3.6).abs() < 1e-9);
        assert!((e.radio - 0.182 * 450.0 / 3.6).abs() < 1e-9);
    }

    #[test]
    fn xbee_airtime_counts_frame_overhead() {
        let r = RadioParams { range_m: 100.0, tx_w: 0.71, rx_w: 0.182, data_rate_bps: 250_000.0, frame_payload_bytes: 100, frame_overhead_bytes: 19 };
        // 150 B payload → 2 frames → 188 B on air → 6.016 ms.
        assert!((r.airtime_s(150) - 188.0 * 8.0 / 250_000.0).abs() < 1e-12);
    }
}
