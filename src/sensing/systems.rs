//! The Sense stage.

use bevy_ecs::prelude::*;

use super::{Detections, RangingSensor, SensorRng, SensorState, cluster_points, scan};
use crate::agent::{MountedOn, Pose};
use crate::obstacles::ObstacleIndex;
use crate::schedule::{SimPlugin, SimSystems};
use crate::time::SimClock;

/// Every sensor that is on scans from its agent's pose; sensors that are off keep an empty,
/// stale `Detections`. Reads `Pose` (end of last tick) and the obstacle index.
pub fn scan_obstacles(
    clock: Res<SimClock>,
    index: Res<ObstacleIndex>,
    poses: Query<&Pose>,
    mut sensors: Query<(
        &RangingSensor,
        &SensorState,
        &MountedOn,
        &mut SensorRng,
        &mut Detections,
    )>,
) {
    for (sensor, state, mount, mut rng, mut detections) in &mut sensors {
        if !state.on {
            if !detections.list.is_empty() {
                detections.list.clear();
            }
            continue;
        }
        let Ok(pose) = poses.get(mount.0) else {
            continue;
        };
        let points = scan(&index, pose.position, pose.heading, sensor, &mut rng.0);
        detections.list = cluster_points(&points, sensor.cluster_gap_m);
        detections.tick = Some(clock.tick);
    }
}

/// The LiDAR, in the Sense stage.
pub struct SensingPlugin;

impl SimPlugin for SensingPlugin {
    fn build(&self, _world: &mut World, schedule: &mut bevy_ecs::schedule::Schedule) {
        schedule.add_systems(scan_obstacles.in_set(SimSystems::Sense));
    }
}
