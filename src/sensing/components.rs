//! Components of a ranging-sensor entity.

use bevy_ecs::prelude::*;

/// Every ranging sensor's fixed parameters. Every sensor is built from the run's one hardware
/// profile, so they are a resource, not a copy (or a shared handle) on each of a million
/// sensor entities. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct RangingParams {
    /// Maximum range, m.
    pub range_m: f32,
    /// Angular step of the 360° sweep, rad.
    pub resolution_rad: f32,
    /// Half-width of the field-of-view crop about the heading, rad (paper: 30°).
    pub fov_half_rad: f32,
    /// Half-width of the sector watched for moving obstacles, rad (π: the whole sweep; equal to
    /// `fov_half_rad`: no watch, the paper).
    pub watch_half_rad: f32,
    /// Range noise, 1 σ, m.
    pub noise_sigma_m: f32,
    /// Consecutive hit points farther apart than this start a new detection, m.
    pub cluster_gap_m: f32,
    /// Draw while on, W.
    pub power_w: f64,
    /// A scan with no obstacle within range skips its rays, clusters and lists (they would all
    /// come out empty); `false` casts every ray anyway (the shortcut's test compares the two).
    pub skip_scans_with_nothing_in_reach: bool,
}

/// Whether the sensor is switched on. Written by `apply_sensing_policy` (Adapt) only; takes
/// effect at the next tick's Sense stage. Before Adapt, ask [`scanning`]: a fault applied in
/// Script may have failed a sensor that is still switched on.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorState {
    pub on: bool,
}

/// Whether a sensor works this tick: switched on, and not failed (`SensorFault`, written in
/// Script; the policy switches a failed sensor off in Adapt).
#[inline]
pub fn scanning(state: &SensorState, fault: &crate::faults::SensorFault) -> bool {
    state.on && !fault.failed
}

/// One edge of a detection in the sensing agent's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Range from the sensor, m (paper `D`).
    pub range_m: f32,
    /// Bearing from the heading, rad, counter-clockwise positive (paper `θ`).
    pub bearing_rad: f32,
}

impl Edge {
    /// Where the edge is in world coordinates, m, seen from `origin` at `heading` (paper Fig. 2:
    /// `p_E = p + D·(cos(ψ+θ), sin(ψ+θ))`).
    pub fn to_world(self, origin: glam::Vec2, heading: f32) -> glam::Vec2 {
        origin + crate::geometry::unit(heading + self.bearing_rad) * self.range_m
    }
}

/// One obstacle as the sensor sees it: a cluster of consecutive hit points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Most clockwise point (paper `D_R`, `θ_R`).
    pub right: Edge,
    /// Most counter-clockwise point (paper `D_L`, `θ_L`).
    pub left: Edge,
    /// Closest point (paper `D_obstacle`).
    pub nearest: Edge,
    /// Hit points in the cluster.
    pub points: u16,
    /// The right (clockwise) edge is not the obstacle's own edge: the cluster touches the
    /// field-of-view crop there, or something nearer hides it.
    pub right_clipped: bool,
    /// As `right_clipped`, for the left edge.
    pub left_clipped: bool,
    /// Track id from the sensing agent's tracker (stable across scans; 0 before tracking).
    pub track: u32,
    /// The tracker found this obstacle moving (scan differencing over its baseline).
    pub moving: bool,
}

/// Detections of the latest scan. Written by `scan_obstacles` (Sense, which tracks them); fresh when
/// `tick` equals the clock's tick, empty and stale while the sensor is off.
#[derive(Component, Debug, Clone, Default)]
pub struct Detections {
    /// The tick of the scan (`SimClock::stamp`).
    pub tick: Option<u32>,
    pub list: Vec<Detection>,
}

impl RangingParams {
    /// The scenario's `sensor` section over the hardware profile's LiDAR.
    pub fn new(s: &crate::scenario::Scenario, hw: &crate::scenario::HardwareProfile) -> Self {
        RangingParams {
            range_m: s.sensor.range_m.unwrap_or(hw.lidar.range_m),
            resolution_rad: s.sensor.resolution_deg.to_radians(),
            fov_half_rad: s.sensor.fov_half_deg.to_radians(),
            watch_half_rad: s.sensor.watch_half_deg.max(s.sensor.fov_half_deg).to_radians(),
            noise_sigma_m: s.sensor.noise_sigma_m.unwrap_or(hw.lidar.range_noise_sigma_m),
            cluster_gap_m: s.sensor.cluster_gap_m,
            power_w: hw.lidar.power_w,
            skip_scans_with_nothing_in_reach: true,
        }
    }
}
