//! Turns a validated scenario into a world: resources, agents with their sensor and radio
//! entities, obstacles, and the obstacle index.

use bevy_ecs::prelude::*;
use glam::Vec2;
use parry2d::math::Pose as ShapePose;

use crate::agent::{AgentId, Devices, MountedOn, Pose, Role, SwarmParams, Velocity};
use crate::avoidance::{AvoidSettings, AvoidanceState, Steering};
use crate::comms::{Airwaves, Channel, Inbox, Radio, RadioLedger, RadioParams, RelayedRecently};
use crate::cross_check::{CrossCheckParams, ReplyOutbox};
use crate::energy::{EnergyLedger, PowerParams, PowerProfile};
use crate::faults::{FaultPlan, Health, SensorFault};
use crate::formation::{Broadcaster, FormationSlot, slots};
use crate::frames::{LeaderEstimate, MapMemory, ObstacleMap, ObstacleMotion, Reference, TranslatedDetections};
use crate::geometry::rotate;
use crate::metrics::{DeviationLedger, ObstacleContact, RejoinTolerance};
use crate::mode::{AdaptState, Dynamic, LeaderLink, Mode, ModeParams};
use crate::obstacles::{Appears, ObstacleId, ObstacleIndex, ObstaclePath, ObstaclePose, ObstacleShape, build_shape};
use crate::policy::Policy;
use crate::scenario::LoadedScenario;
use crate::script::Destinations;
use crate::sensing::{Detections, RangingParams, RangingSensor, SensorState, Tracks, WatchTracks};
use crate::telemetry::{Recorder, RunInfo};
use crate::time::SimClock;

/// Ticks a scenario runs for.
pub fn total_ticks(loaded: &LoadedScenario) -> u64 {
    (loaded.scenario.duration_s * f64::from(loaded.scenario.ticks_per_second)).round() as u64
}

/// Inserts the run's resources and spawns every entity. `policy` and `seed` override the file.
pub fn populate(world: &mut World, loaded: &LoadedScenario, policy: Policy, seed: u64) {
    let s = &loaded.scenario;
    let hw = &loaded.hardware;
    let swarm = SwarmParams::from(s);
    let sensor = RangingParams::new(s, hw);
    let radio = RadioParams::new(s, hw);
    let swarms = s.swarms();
    let ranges = s.swarm_ranges();
    let destinations = Destinations::from(s);
    world.insert_resource(SimClock::new(s.ticks_per_second, total_ticks(loaded)));
    world.insert_resource(swarm);
    // Seen-free cells are kept only for the rule that reads them.
    world.insert_resource(if s.mode.sense_unseen_path {
        crate::sensing::Coverage::new(s.arena.width_m, s.arena.height_m, ranges.clone())
    } else {
        crate::sensing::Coverage::default()
    });
    world.insert_resource(crate::sensing::RunSeed(seed));
    world.insert_resource(CrossCheckParams::new(s, policy));
    let tps = s.ticks_per_second as f32;
    world.insert_resource(Channel::new(s, seed));
    world.insert_resource(crate::comms::Beacons::new(s));
    world.insert_resource(FaultPlan::from(s));
    world.insert_resource(crate::avoidance::SeparationPush { swarms: ranges.clone(), ..Default::default() });
    world.insert_resource(crate::metrics::LatencyLedger { swarms: ranges.clone(), ..Default::default() });
    world.insert_resource(destinations);
    world.insert_resource(Airwaves::new((s.radio.hop_latency_s * tps).round() as u32, (s.radio.hop_jitter_s * tps).round() as u32));
    world.insert_resource(AvoidSettings {
        horizon_m: s.avoidance.horizon_m,
        detection_range_m: sensor.range_m,
        moving: s.avoidance.moving,
        skip_clear_neighbours: true,
    });
    world.insert_resource(MapMemory::new(s, sensor.range_m));
    world.insert_resource(RejoinTolerance(s.avoidance.rejoin_tolerance_m));
    world.insert_resource(ModeParams::new(s, policy));
    world.insert_resource(RunInfo { scenario: s.name.clone(), seed, policy, arrival_radius_m: s.swarm.arrival_radius_m });
    world.insert_resource(Recorder { every_ticks: s.output.record_every_ticks, ..Default::default() });

    let battery_mwh = hw.battery.capacity_mwh();
    // Devices are spawned before their agent, with a placeholder `MountedOn` set afterwards in
    // place (no archetype move: spawning 10^6 followers is mostly this), in batches: each goes
    // into storage reserved once, no table grows by doubling and copying, and the order in each
    // table is slot order (swarm after swarm).
    let (sensor, radio) = (RangingSensor::new(sensor), Radio::new(radio));
    let spawn_devices = |world: &mut World, count: usize, on: bool| -> Vec<Devices> {
        let mount = MountedOn(Entity::PLACEHOLDER);
        // A sensor holds its memory from the first time it is on (`fit_sensor_memory`).
        let device = || (sensor.clone(), SensorState { on }, SensorFault::default(), mount);
        let sensors: Vec<Entity> = if on {
            world.spawn_batch((0..count).map(|_| (device(), Detections::default(), Tracks::default(), WatchTracks::default()))).collect()
        } else {
            world.spawn_batch((0..count).map(|_| device())).collect()
        };
        let radios: Vec<Entity> = world.spawn_batch((0..count).map(|_| (radio.clone(), Inbox::default(), RadioLedger::default(), mount))).collect();
        sensors.into_iter().zip(radios).map(|(sensor, radio)| Devices { sensor, radio }).collect()
    };
    let mount = |world: &mut World, devices: Devices, agent: Entity| {
        for entity in [devices.sensor, devices.radio] {
            if let Some(mut m) = world.get_mut::<MountedOn>(entity) {
                m.0 = agent;
            }
        }
    };
    // Every agent starts from one shared empty map (copy-on-write: see `ObstacleMap`).
    let (empty_map, empty_motion) = (ObstacleMap::default(), ObstacleMotion::default());
    let common = |id: u32, position: Vec2, heading: f32, power: PowerProfile| {
        (
            AgentId(id),
            Pose { position, heading },
            Velocity::default(),
            empty_map.clone(),
            Steering { heading, speed: 0.0 },
            AvoidanceState::default(),
            (EnergyLedger::default(), power, DeviationLedger::default(), ObstacleContact::default(), Health::default()),
        )
    };
    let leader_power = PowerParams {
        sensor_w: hw.lidar.power_w,
        compute_active_w: hw.leader_compute.active_w,
        compute_idle_w: hw.leader_compute.idle_w,
        radio_tx_w: hw.radio.tx_w,
        radio_rx_w: hw.radio.rx_w,
        battery_mwh,
    };
    let follower_power = PowerParams { compute_active_w: hw.follower_compute.active_w, compute_idle_w: hw.follower_compute.idle_w, ..leader_power };
    // One copy of each device's parameters, shared by every agent built the same.
    let (leader_power, follower_power) = (PowerProfile::new(leader_power), PowerProfile::new(follower_power));

    let always_on = policy == Policy::AlwaysOn;
    // Every swarm's devices in two batches (leaders', followers'), so each table is reserved once.
    let leader_devices = spawn_devices(world, swarms.len(), true);
    let all_follower_devices = spawn_devices(world, swarms.iter().map(|l| l.followers()).sum(), always_on);
    let mut follower_devices_left = &all_follower_devices[..];
    for (layout, &devices) in swarms.iter().zip(&leader_devices) {
        let start = Vec2::new(layout.start.x, layout.start.y);
        let heading = layout.start.heading_deg.to_radians();
        let followers = layout.followers();
        let slots = slots(layout.formation, followers);
        // Who others follow, by slot index (0 = the leader): they broadcast.
        let mut broadcasts = vec![false; followers + 1];
        for slot in &slots {
            broadcasts[slot.parent] = true;
        }
        let leader_bundle = (common(layout.first_id, start, heading, leader_power.clone()), Role::Leader, Mode::Leader, devices);
        let leader = if broadcasts[0] { world.spawn((leader_bundle, Broadcaster)).id() } else { world.spawn(leader_bundle).id() };
        mount(world, devices, leader);
        // Entity and start position of every agent by slot index; parents come before their
        // followers in slot order.
        let mut placed: Vec<(Entity, Vec2, u32)> = Vec::with_capacity(followers + 1);
        placed.push((leader, start, 0));
        let (follower_devices, rest) = follower_devices_left.split_at(followers);
        follower_devices_left = rest;
        for (k, slot) in slots.iter().enumerate() {
            let id = layout.first_id + k as u32 + 1;
            let (parent, parent_position, parent_depth) = placed[slot.parent];
            let depth = parent_depth + 1;
            let offset = slot.offset;
            let position = parent_position + rotate(offset, heading);
            let devices = follower_devices[k];
            let bundle = (
                common(id, position, heading, follower_power.clone()),
                Role::Follower,
                if always_on { Mode::HighConscious } else { Mode::LowConscious },
                devices,
                FormationSlot { leader: parent, offset, depth },
                (
                    LeaderEstimate { position: parent_position, heading, formation_heading: heading, velocity: Vec2::ZERO, heard_s: None },
                    Reference { position },
                    TranslatedDetections::default(),
                    empty_motion.clone(),
                    Dynamic::default(),
                    ReplyOutbox::default(),
                    AdaptState::default(),
                    LeaderLink { alive: true },
                ),
            );
            // A sub-leader is spawned with its relay components (no archetype move afterwards).
            let follower =
                if broadcasts[k + 1] { world.spawn((bundle, Broadcaster, RelayedRecently::default())).id() } else { world.spawn(bundle).id() };
            mount(world, devices, follower);
            placed.push((follower, position, depth));
        }
    }
    let mut shapes = Vec::new();
    let mut poses = Vec::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        let Some(shape) = build_shape(&o.shape) else {
            continue;
        };
        let at = o.path.first().map_or(Vec2::new(o.at.x, o.at.y), |w| Vec2::new(w.x, w.y));
        let angle = o.at.heading_deg.to_radians();
        let mut e = world.spawn((ObstacleId(i as u32 + 1), ObstacleShape(shape.clone()), ObstaclePose { position: at, angle }));
        if let Some(at_s) = o.appears_s {
            e.insert(Appears { at_s, present: false });
        }
        if !o.path.is_empty() {
            e.insert(ObstaclePath { waypoints: o.path.iter().map(|w| (w.t_s, Vec2::new(w.x, w.y))).collect() });
        }
        if o.appears_s.is_none_or(|t| t <= 0.0) {
            shapes.push(shape);
            poses.push(ShapePose::new(at, angle));
        }
    }
    world.insert_resource(ObstacleIndex::new(shapes, poses));
}
