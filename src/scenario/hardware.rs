//! Hardware power profiles (`assets/hardware/<name>.ron`): what each device draws.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Power and range figures of the devices an agent carries.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HardwareProfile {
    /// The profile's name (as scenarios name it).
    pub name: String,
    /// The ranging sensor.
    pub lidar: LidarProfile,
    /// The computer of whoever leads (it processes the LiDAR and the cross-check).
    pub leader_compute: ComputeProfile,
    /// The computer of a follower.
    pub follower_compute: ComputeProfile,
    /// The radio every agent carries.
    pub radio: RadioProfile,
    /// The battery every agent carries.
    pub battery: BatteryProfile,
    /// Propulsion power by airspeed; absent: not counted (the paper counts sensing, compute and
    /// radio only).
    #[serde(default)]
    pub propulsion: Option<PropulsionProfile>,
}

/// A ranging sensor (paper: Velodyne Puck LITE).
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LidarProfile {
    /// Maker and model, for the record.
    pub model: String,
    /// Draw while on, W.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub power_w: f64,
    /// Supply voltage, V (for the record).
    pub voltage_v: f64,
    /// Largest range, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub range_m: f32,
    /// Range noise, 1 σ, m.
    #[schemars(range(min = 0))]
    pub range_noise_sigma_m: f32,
}

/// An on-board computer: `active_w` while it processes its own sensor data, `idle_w` otherwise.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComputeProfile {
    /// Maker and model, for the record.
    pub model: String,
    /// Draw while processing its own sensor data, W.
    #[schemars(range(min = 0))]
    pub active_w: f64,
    /// Draw otherwise, W.
    #[schemars(range(min = 0))]
    pub idle_w: f64,
}

/// A radio (paper: Digi XBee-Pro S1, 802.15.4).
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RadioProfile {
    /// Maker and model, for the record.
    pub model: String,
    /// Draw while transmitting, W.
    #[schemars(range(min = 0))]
    pub tx_w: f64,
    /// Draw while listening, W.
    #[schemars(range(min = 0))]
    pub rx_w: f64,
    /// Over-the-air data rate, bit/s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub data_rate_bps: f64,
    /// Largest range of a link, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub range_m: f32,
    /// Largest payload of one frame, bytes.
    #[schemars(range(min = 1))]
    pub frame_payload_bytes: u32,
    /// Header and trailer added to every frame, bytes.
    pub frame_overhead_bytes: u32,
}

/// The battery every agent carries.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatteryProfile {
    /// Capacity, mAh.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub capacity_mah: f64,
    /// Nominal voltage, V.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub voltage_v: f64,
}

impl BatteryProfile {
    /// Stored energy when full, mWh.
    pub fn capacity_mwh(&self) -> f64 {
        self.capacity_mah * self.voltage_v
    }
}

/// A multirotor's propulsion power as a function of airspeed (Zeng, Xu and Zhang 2019, eq. 12:
/// blade profile, induced and parasite terms); `energy::PropulsionModel` evaluates it.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PropulsionProfile {
    /// Where the figures come from, and the airframe assumed.
    pub source: String,
    /// All-up mass, kg (documentation: the induced terms below are worked out from it).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass_kg: f64,
    /// Blade profile power in hover P0, W.
    #[schemars(range(min = 0))]
    pub blade_profile_w: f64,
    /// Induced power in hover Pi, W.
    #[schemars(range(min = 0))]
    pub induced_w: f64,
    /// Rotor blade tip speed U_tip, m/s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub tip_speed_m_s: f64,
    /// Mean rotor induced velocity in hover v0, m/s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub induced_velocity_m_s: f64,
    /// Fuselage drag ratio d0.
    #[schemars(range(min = 0))]
    pub fuselage_drag_ratio: f64,
    /// Rotor solidity s.
    #[schemars(range(min = 0))]
    pub rotor_solidity: f64,
    /// Air density ρ, kg/m³.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub air_density_kg_m3: f64,
    /// Rotor disc area A, m².
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub rotor_disc_area_m2: f64,
}

impl PropulsionProfile {
    /// The model of these figures.
    pub fn model(&self) -> crate::energy::PropulsionModel {
        crate::energy::PropulsionModel {
            blade_profile_w: self.blade_profile_w,
            induced_w: self.induced_w,
            tip_speed_m_s: self.tip_speed_m_s,
            induced_velocity_m_s: self.induced_velocity_m_s,
            fuselage_drag_ratio: self.fuselage_drag_ratio,
            rotor_solidity: self.rotor_solidity,
            air_density_kg_m3: self.air_density_kg_m3,
            rotor_disc_area_m2: self.rotor_disc_area_m2,
        }
    }
}
