//! Turns a validated scenario into a world: resources, agents with their sensor and radio
//! entities, obstacles, and the obstacle index.

mod footprint;
mod plan;

pub use footprint::{TICK_BYTES_PER_COMPONENT, TableFootprint, table_footprints};

use bevy_ecs::prelude::*;
use glam::Vec2;
use parry2d::math::Pose as ShapePose;

use crate::agent::{AgentId, Devices, MountedOn, Pose, SwarmParams, Velocity};
use crate::avoidance::{AvoidSettings, AvoidanceState, Steering};
use crate::comms::{Airwaves, Channel, Inbox, RadioLedger, RadioParams, RelayedRecently};
use crate::cross_check::CrossCheckParams;
use crate::energy::{EnergyLedger, PowerParams};
use crate::faults::{FaultPlan, Health, SensorFault};
use crate::formation::{Broadcaster, FormationSlot};
use crate::frames::{LeaderEstimate, MapMemory, ObstacleMap, ObstacleMotion, TranslatedDetections};
use crate::metrics::{RejoinTolerance, SafetyRecord};
use crate::mode::{AdaptState, Dynamic, LeaderLink, Mode, ModeParams};
use crate::obstacles::{Appears, ObstacleId, ObstacleIndex, ObstaclePath, ObstaclePose, ObstacleShape, build_shape};
use crate::policy::SensingRule;
use crate::scenario::{LoadedScenario, SwarmLayout};
use crate::script::Destinations;
use crate::sensing::{Detections, RangingParams, SensorState, Tracks, WatchTracks};
use crate::telemetry::{Recorder, RunInfo};
use crate::time::SimClock;
use plan::{FollowerPlan, Parent, Planned, plan_followers, start_of};

/// Ticks a scenario runs for.
pub fn total_ticks(loaded: &LoadedScenario) -> u64 {
    (loaded.scenario.duration_s * f64::from(loaded.scenario.ticks_per_second)).round() as u64
}

/// Inserts the run's resources and spawns every entity, under the sensing policy `rule` and
/// `seed` (which override the file's).
pub fn populate(world: &mut World, loaded: &LoadedScenario, rule: SensingRule, seed: u64) {
    let s = &loaded.scenario;
    let hw = &loaded.hardware;
    let swarm = SwarmParams::from(s);
    let sensor = RangingParams::new(s, hw);
    let range_m = sensor.range_m;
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
    world.insert_resource(CrossCheckParams::new(s, rule.0.cross_checks()));
    let tps = s.ticks_per_second as f32;
    world.insert_resource(Channel::new(s, seed));
    world.insert_resource(crate::comms::Beacons::new(s));
    world.insert_resource(FaultPlan::from(s));
    world.insert_resource(crate::avoidance::SeparationPush { swarms: ranges.clone(), ..Default::default() });
    world.insert_resource(crate::metrics::LatencyLedger { swarms: ranges.clone(), ..Default::default() });
    world.insert_resource(destinations);
    world.insert_resource(crate::energy::Batteries { until: s.until, agents: s.agent_count(), emptied: Vec::new() });
    world.insert_resource(crate::mode::Handovers::new(s));
    world.insert_resource(Airwaves::new((s.radio.hop_latency_s * tps).round() as u32, (s.radio.hop_jitter_s * tps).round() as u32));
    world.insert_resource(AvoidSettings {
        horizon_m: s.avoidance.horizon_m,
        detection_range_m: sensor.range_m,
        moving: s.avoidance.moving,
        skip_clear_neighbours: true,
    });
    world.insert_resource(RejoinTolerance(s.avoidance.rejoin_tolerance_m));
    world.insert_resource(ModeParams::new(s));
    world.insert_resource(RunInfo { scenario: s.name.clone(), seed, policy: rule.name().to_string(), arrival_radius_m: s.swarm.arrival_radius_m });
    world.insert_resource(Recorder { every_ticks: s.output.record_every_ticks, ..Default::default() });

    let battery_mwh = hw.battery.capacity_mwh();
    // Devices are spawned before their agent, with a placeholder `MountedOn` set afterwards in
    // place (no archetype move: spawning 10^6 followers is mostly this), in batches: each goes
    // into storage reserved once, no table grows by doubling and copying, and the order in each
    // table is slot order (swarm after swarm).
    world.insert_resource(sensor);
    world.insert_resource(radio);
    let spawn_devices = |world: &mut World, count: usize, on: bool| -> Vec<Devices> {
        let mount = MountedOn(Entity::PLACEHOLDER);
        // A sensor holds its memory from the first time it is on (`fit_sensor_memory`).
        let device = || (SensorState { on }, SensorFault::default(), mount);
        // Each pair filled in place as its devices are spawned: no list of sensors and of radios
        // beside the pairs.
        let pair = |sensor| Devices { sensor, radio: Entity::PLACEHOLDER };
        let mut pairs: Vec<Devices> = if on {
            world.spawn_batch((0..count).map(|_| (device(), Detections::default(), Tracks::default(), WatchTracks::default()))).map(pair).collect()
        } else {
            world.spawn_batch((0..count).map(|_| device())).map(pair).collect()
        };
        for (devices, radio) in pairs.iter_mut().zip(world.spawn_batch((0..count).map(|_| (Inbox::default(), RadioLedger::default(), mount)))) {
            devices.radio = radio;
        }
        pairs
    };
    // Every agent starts from one shared empty map (copy-on-write: see `ObstacleMap`).
    let (empty_map, empty_motion) = (ObstacleMap::default(), ObstacleMotion::default());
    let common = |id: u32, position: Vec2, heading: f32| {
        (
            AgentId(id),
            Pose { position, heading },
            Velocity::default(),
            empty_map.clone(),
            Steering { heading, speed: 0.0, avoidance: AvoidanceState::default() },
            (EnergyLedger::default(), SafetyRecord::default(), Health::default()),
        )
    };
    // Compute power follows the role (`PowerParams`): every agent is built to the same profile.
    world.insert_resource(
        PowerParams {
            sensor_w: hw.lidar.power_w,
            leader_compute_w: hw.leader_compute.active_w,
            compute_active_w: hw.follower_compute.active_w,
            compute_idle_w: hw.follower_compute.idle_w,
            radio_tx_w: hw.radio.tx_w,
            radio_rx_w: hw.radio.rx_w,
            battery_mwh,
            propulsion: hw.propulsion.as_ref().map(crate::scenario::PropulsionProfile::model),
            peak_w: 0.0,
        }
        .with_peak(f64::from(swarm.max_speed)),
    );

    let always_on = rule.0.senses_from_start();
    world.insert_resource(rule);
    // Every swarm's devices in two batches (leaders', followers'), so each table is reserved
    // once; meanwhile, on another thread of the pool (after them on one), the followers are
    // planned, which takes nothing of the world. The world sees the same calls in the same order
    // on any number of threads.
    let follower_count = swarms.iter().map(SwarmLayout::followers).sum();
    let jobs = vec![SpawnJob::Devices(&mut *world), SpawnJob::Plans];
    let (mut devices, mut planned) = (None, None);
    for done in crate::parallel::map_each(jobs, |job| match job {
        SpawnJob::Devices(world) => SpawnDone::Devices(spawn_devices(world, swarms.len(), true), spawn_devices(world, follower_count, always_on)),
        SpawnJob::Plans => SpawnDone::Plans(plan_followers(&swarms)),
    }) {
        match done {
            SpawnDone::Devices(leaders, followers) => devices = Some((leaders, followers)),
            SpawnDone::Plans(p) => planned = Some(p),
        }
    }
    let ((leader_devices, all_follower_devices), planned) = (devices.expect("the devices spawned"), planned.expect("the followers planned"));
    let plans = &planned.followers;
    // Each swarm's leader with its devices, mounted below with the followers'.
    let mut leaders: Vec<(Devices, Entity)> = Vec::with_capacity(swarms.len());
    for ((layout, &devices), &broadcasts) in swarms.iter().zip(&leader_devices).zip(&planned.leader_broadcasts) {
        let leader_bundle = (common(layout.first_id, start_of(layout), layout.start.heading_deg.to_radians()), Mode::Leader, devices);
        let leader = if broadcasts { world.spawn((leader_bundle, Broadcaster)).id() } else { world.spawn(leader_bundle).id() };
        leaders.push((devices, leader));
    }
    world.insert_resource(MapMemory::for_depth(s, range_m, planned.depth_m));
    let follower_mode = if always_on { Mode::HighConscious } else { Mode::LowConscious };
    let bundle = |(p, &devices): (&FollowerPlan, &Devices)| {
        (
            common(p.id, p.position, p.heading),
            follower_mode,
            devices,
            // Whom it follows is set below, once every follower has its entity.
            FormationSlot { leader: Entity::PLACEHOLDER, offset: p.offset, depth: p.depth },
            (
                LeaderEstimate {
                    position: planned.parent_position(&swarms, p),
                    heading: p.heading,
                    formation_heading: p.heading,
                    velocity: Vec2::ZERO,
                    heard: None,
                    reference: p.position,
                },
                TranslatedDetections::default(),
                empty_motion.clone(),
                Dynamic::default(),
                AdaptState::default(),
                LeaderLink { alive: true },
            ),
        )
    };
    // Sub-leaders (with their relay components) and plain followers in one batch each, so each
    // table is reserved once at its exact size; each table's order is slot order. Each entity
    // goes straight to its follower's place in `entities` (by plan index).
    let relays = plans.iter().filter(|p| p.relay).count();
    let mut entities = vec![Entity::PLACEHOLDER; plans.len()];
    let with_devices = || plans.iter().zip(&all_follower_devices);
    let places = |relay: bool| plans.iter().enumerate().filter(move |(_, p)| p.relay == relay).map(|(k, _)| k);
    let relay_bundles = with_devices().filter(|(p, _)| p.relay).map(|follower| (bundle(follower), Broadcaster, RelayedRecently::default()));
    for (k, entity) in places(true).zip(world.spawn_batch(Counted::new(relay_bundles, relays))) {
        entities[k] = entity;
    }
    let plain_bundles = with_devices().filter(|(p, _)| !p.relay).map(bundle);
    for (k, entity) in places(false).zip(world.spawn_batch(Counted::new(plain_bundles, plans.len() - relays))) {
        entities[k] = entity;
    }
    // Each fix-up through one borrow of its query (`QueryState::get_mut` checks the world
    // again on every call).
    let mut formation_slots = world.query::<&mut FormationSlot>();
    let mut slots_of = formation_slots.query_mut(&mut *world);
    for (plan, &follower) in plans.iter().zip(&entities) {
        let leader = match plan.parent {
            Parent::Leader(swarm) => leaders[swarm as usize].1,
            Parent::Follower(k) => entities[k as usize],
        };
        if let Ok(mut slot) = slots_of.get_mut(follower) {
            slot.leader = leader;
        }
    }
    let mut mounts = world.query::<&mut MountedOn>();
    let mut mounted = mounts.query_mut(&mut *world);
    for (devices, agent) in leaders.iter().copied().chain(all_follower_devices.iter().copied().zip(entities.iter().copied())) {
        for device in [devices.sensor, devices.radio] {
            if let Ok(mut m) = mounted.get_mut(device) {
                m.0 = agent;
            }
        }
    }
    drop(planned);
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

/// The two things spawn does at once: the device batches (on the world) and the plans.
enum SpawnJob<'w> {
    Devices(&'w mut World),
    Plans,
}

/// What each [`SpawnJob`] gives: the leaders' and the followers' device pairs, or the plans.
enum SpawnDone {
    Devices(Vec<Devices>, Vec<Devices>),
    Plans(Planned),
}

/// An iterator that says exactly how many items it yields (`len`), so `spawn_batch` reserves
/// exactly that (a filter's upper bound is its source's length).
struct Counted<I> {
    inner: I,
    left: usize,
}

impl<I> Counted<I> {
    fn new(inner: I, len: usize) -> Self {
        Self { inner, left: len }
    }
}

impl<I: Iterator> Iterator for Counted<I> {
    type Item = I::Item;
    fn next(&mut self) -> Option<I::Item> {
        let item = self.inner.next()?;
        self.left = self.left.saturating_sub(1);
        Some(item)
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}
