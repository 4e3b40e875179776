//! Hardware power profiles (`assets/hardware/<name>.ron`): what each device draws.

use serde::{Deserialize, Serialize};

/// Power and range figures of the devices an agent carries.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareProfile {
    pub name: String,
    pub lidar: LidarProfile,
    pub leader_compute: ComputeProfile,
    pub follower_compute: ComputeProfile,
    pub radio: RadioProfile,
    pub battery: BatteryProfile,
}

/// A ranging sensor (paper: Velodyne Puck LITE).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LidarProfile {
    pub model: String,
    /// Draw while on, W.
    pub power_w: f64,
    pub voltage_v: f64,
    pub range_m: f32,
    /// Range noise, 1 σ, m.
    pub range_noise_sigma_m: f32,
}

/// An on-board computer: `active_w` while it processes its own sensor data, `idle_w` otherwise.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ComputeProfile {
    pub model: String,
    pub active_w: f64,
    pub idle_w: f64,
}

/// A radio (paper: Digi XBee-Pro S1, 802.15.4).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RadioProfile {
    pub model: String,
    pub tx_w: f64,
    /// Draw while listening, W.
    pub rx_w: f64,
    pub data_rate_bps: f64,
    pub range_m: f32,
    /// Largest payload of one frame, bytes.
    pub frame_payload_bytes: u32,
    /// Header and trailer added to every frame, bytes.
    pub frame_overhead_bytes: u32,
}

/// The battery every agent carries.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryProfile {
    pub capacity_mah: f64,
    pub voltage_v: f64,
}

impl BatteryProfile {
    /// Stored energy when full, mWh.
    pub fn capacity_mwh(&self) -> f64 {
        self.capacity_mah * self.voltage_v
    }
}
