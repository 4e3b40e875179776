//! The Sense stage.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{
    Coverage, Detection, Detections, InView, RangingParams, SensorState, TrackerParams, Tracks, WatchTracks, cluster_points, scan, watch_scan,
};
use crate::agent::AgentId;
use crate::agent::{MountedOn, Pose, Role};
use crate::geometry::unit;
use crate::obstacles::ObstacleIndex;
use crate::rng::{LazyStream, Purpose};
use crate::schedule::{AdaptSystems, SimPlugin, SimSystems};
use crate::time::SimClock;

/// A sensor holds its memory (`Detections`, `Tracks`, `WatchTracks`) from the first time it is
/// switched on: the low-conscious million never carry it. Spawn gives it to sensors that start
/// on; this gives it, at the end of Adapt, to those switched on since (the next Sense is the
/// first that scans). It is kept when the sensor goes off again (`scan_obstacles` clears it as
/// it always has), so a sensor's track ids run on exactly as if it had always held it.
pub(crate) fn fit_sensor_memory(mut commands: Commands, sensors: Query<(Entity, &SensorState), (Changed<SensorState>, Without<Detections>)>) {
    for (entity, state) in &sensors {
        if state.on {
            commands.entity(entity).insert((Detections::default(), Tracks::default(), WatchTracks::default()));
        }
    }
}

/// Every sensor that is on scans from its agent's pose, clusters the points into detections
/// and tracks them; a sensor that is off keeps an empty, stale `Detections` and forgets its
/// tracks. Reads `Pose` (end of last tick) and the obstacle index.
pub(crate) fn scan_obstacles(
    clock: Res<SimClock>,
    index: Res<ObstacleIndex>,
    tracker: Res<TrackerParams>,
    seed: Res<RunSeed>,
    poses: Query<(&Pose, &AgentId, &Role, Option<&crate::frames::ObstacleMotion>)>,
    mut coverage: ResMut<Coverage>,
    sensor: Res<RangingParams>,
    mut sensors: Query<(&SensorState, &crate::faults::SensorFault, &MountedOn, &mut Detections, &mut Tracks, &mut WatchTracks)>,
) {
    // Each sensor writes only its own components and draws from its own stream; the leaders'
    // coverage marks are set afterwards (bits set in any order give the same grid), so the
    // result is the same on any number of threads.
    let sensor = &*sensor;
    let keeps_coverage = coverage.is_kept();
    let marks = crate::parallel::Reports::default();
    crate::parallel::for_each!(mut sensors, heavy = true, |(state, fault, mount, mut detections, mut tracks, mut watch)| {
        if !super::scanning(state, fault) {
            if !detections.list.is_empty() || !tracks.list.is_empty() || !watch.0.list.is_empty() {
                detections.list.clear();
                *tracks = Tracks::default();
                *watch = WatchTracks::default();
            }
            return;
        }
        let Ok((pose, id, role, motion)) = poses.get(mount.0) else { return };
        let view = InView::new(&index, pose.position, sensor.range_m);
        let is_leader = *role == Role::Leader && keeps_coverage;
        // With nothing in range every ray misses: no point to cluster, no noise drawn, and the
        // tracks only age (what the full scan below does then), so the rays are not cast. A
        // leader keeping coverage marks its rays.
        if view.holds_nothing() && !is_leader && sensor.skip_scans_with_nothing_in_reach {
            tracks.update(&[], clock.t_s, &tracker, &[]);
            if !watch.0.list.is_empty() {
                watch.0.update(&[], clock.t_s, &tracker, &[]);
            }
            detections.list.clear();
            detections.tick = Some(clock.stamp());
            return;
        }
        // Where the obstacles the agent was told are moving are now (dead-reckoned from last
        // tick's reports): its own tracks of them are known to move.
        let told_moving: Vec<(Vec2, f32)> =
            motion.map(|m| m.tracks.iter().filter(|t| t.moving).map(|t| (t.predicted(clock.t_s), t.radius)).collect()).unwrap_or_default();
        // Made only if some ray hits (only hits draw noise).
        let mut rng = LazyStream::new(seed.0, id.0, Purpose::RangeNoise, clock.tick);
        let points = scan(&view, pose.heading, sensor, &mut rng);
        let mark = |arc: &[super::ScanPoint]| {
            if is_leader {
                for p in arc.iter().step_by(super::coverage::COVERAGE_RAY_STRIDE) {
                    marks.push((id.0, pose.position, pose.heading + p.bearing_rad, p.range_m.unwrap_or(sensor.range_m)));
                }
            }
        };
        mark(&points);
        let clusters = cluster_points(&points, sensor.cluster_gap_m, sensor.range_m);
        let world: Vec<(Vec<Vec2>, bool)> = clusters
            .iter()
            .map(|c| {
                let pts =
                    points[c.rays.clone()].iter().filter_map(|p| p.range_m.map(|r| pose.position + unit(pose.heading + p.bearing_rad) * r)).collect();
                (pts, !c.detection.right_clipped && !c.detection.left_clipped)
            })
            .collect();
        let ids = tracks.update(&world, clock.t_s, &tracker, &told_moving);
        // Refilled in place: the list keeps its room from tick to tick.
        detections.list.clear();
        detections.list.extend(clusters.into_iter().zip(ids).map(|(c, (track, moving))| Detection { track, moving, ..c.detection }));
        // The motion watch: the rest of the sweep, tracked apart; only what moves is reported.
        let mut watched: Vec<(Detection, Vec<Vec2>)> = Vec::new();
        for arc in watch_scan(&view, pose.heading, sensor, &mut rng) {
            mark(&arc);
            for c in cluster_points(&arc, sensor.cluster_gap_m, sensor.range_m) {
                let pts: Vec<Vec2> =
                    arc[c.rays.clone()].iter().filter_map(|p| p.range_m.map(|r| pose.position + unit(pose.heading + p.bearing_rad) * r)).collect();
                watched.push((c.detection, pts));
            }
        }
        if !watched.is_empty() || !watch.0.list.is_empty() {
            let world: Vec<(Vec<Vec2>, bool)> = watched.iter().map(|(d, pts)| (pts.clone(), !d.right_clipped && !d.left_clipped)).collect();
            let ids = watch.0.update(&world, clock.t_s, &tracker, &told_moving);
            detections.list.extend(watched.into_iter().zip(ids).filter(|(_, (_, moving))| *moving).map(|((d, _), (track, _))| Detection {
                track,
                moving: true,
                ..d
            }));
        }
        detections.tick = Some(clock.stamp());
    });
    for (id, origin, angle, free_m) in marks.sorted_by_key(|m| m.0) {
        coverage.mark_ray(id, origin, angle, free_m);
    }
}

/// The run's seed. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy, Default)]
pub struct RunSeed(pub u64);

/// The LiDAR and its tracker, in the Sense stage.
pub struct SensingPlugin;

impl SimPlugin for SensingPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<TrackerParams>();
        world.init_resource::<RunSeed>();
        world.init_resource::<Coverage>();
        stages.add(SimSystems::Sense, scan_obstacles);
        // Last in Adapt, after every system that switches sensors on.
        stages.add_adapt(AdaptSystems::Memory, fit_sensor_memory);
    }
}
