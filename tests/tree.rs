//! Trees: sub-leaders relay coordinates hop by hop.

mod common;

use bevy_ecs::prelude::*;
use ecoswarm::agent::{AgentId, Devices, Pose};
use ecoswarm::cross_check::{RepliesInFlight, TranslationReply};
use ecoswarm::frames::{AgentFrame, TranslatedDetections};
use ecoswarm::prelude::*;
use ecoswarm::scenario::{FormationSpec, Waypoint};
use ecoswarm::sensing::Detections;

/// The static paper world with a hovering leader (its destination is where it starts), no range
/// noise, and `followers` followers in a binary tree: every scan is the same, so any latency
/// leaves the relayed coordinates unchanged.
fn hovering_tree(followers: u32) -> LoadedScenario {
    let mut l = common::load_static();
    let s = &mut l.scenario;
    s.swarm.agents = followers + 1;
    s.swarm.formation = FormationSpec::Tree { branching: 2, spacing_m: 6.0 };
    s.swarm.start.x = 110.0;
    s.destination = vec![Waypoint { t_s: 0.0, x: 110.0, y: 250.0 }];
    s.sensor.noise_sigma_m = Some(0.0);
    s.duration_s = 2.0;
    l
}

#[test]
fn relayed_coordinates_at_depth_3_equal_the_leaders_own() {
    let loaded = hovering_tree(14);
    let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
    sim.run();
    let world = &mut sim.world;
    let mut agents = world.query::<(&AgentId, &Pose, &Devices)>();
    let by_id: Vec<(u32, Pose, Devices)> = agents.iter(world).map(|(id, p, d)| (id.0, *p, *d)).collect();
    let (_, leader_pose, leader_devices) = by_id.iter().find(|a| a.0 == 1).unwrap();
    let leader_scan = world.get::<Detections>(leader_devices.sensor).unwrap().clone();
    assert!(!leader_scan.list.is_empty(), "the leader must see the obstacles");
    // Agents 8..15 are the third level of a binary tree (root 1; 2–3; 4–7; 8–15).
    for id in 8..=15u32 {
        let entity = {
            let mut q = world.query::<(Entity, &AgentId)>();
            q.iter(world).find(|(_, a)| a.0 == id).unwrap().0
        };
        // What it translated in the last tick, as its reply carries it (d_ff).
        let reply = reply_of(world, entity);
        let items: Vec<_> = reply.items().collect();
        assert_eq!(items.len(), leader_scan.list.len(), "agent {id} hears every detection");
        for (t, d) in items.iter().zip(&leader_scan.list) {
            assert_eq!(t.track, d.track);
            for (theirs, ours) in [(t.right, d.right), (t.left, d.left), (t.nearest, d.nearest)] {
                let relayed = AgentFrame::new(reply.position, reply.heading).world(theirs);
                let direct = ours.to_world(leader_pose.position, leader_pose.heading);
                assert!(relayed.distance(direct) < 1e-3, "agent {id}: relayed {relayed} vs direct {direct}");
            }
        }
    }
}

#[test]
fn every_tree_follower_hears_its_parent_and_reaches_the_slot_of_a_moving_swarm() {
    let mut loaded = common::load_static();
    loaded.scenario.swarm.agents = 31;
    loaded.scenario.swarm.formation = FormationSpec::Tree { branching: 2, spacing_m: 6.0 };
    loaded.scenario.obstacles.clear();
    loaded.scenario.duration_s = 60.0;
    let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
    sim.run();
    let s = sim.summary();
    assert_eq!(s.collisions, 0);
    for a in &s.agents[1..] {
        // Ticks 0.. heard: the first hop in the first tick, depth d after d ticks.
        assert!(a.messages_heard >= 600 - 5, "{a:?}");
        assert_eq!(a.sensor_on_s, 0.0, "{a:?}");
    }
    let out = sim.outputs().unwrap();
    let mut rdr = csv::Reader::from_reader(out.agents_csv.as_slice());
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let t: f64 = rec[0].parse().unwrap();
        if t > 20.0 && &rec[1] != "1" {
            let err: f32 = rec[9].parse().unwrap();
            assert!(err < 1.0, "agent {} {} m from its slot at {t} s", &rec[1], err);
        }
    }
}

/// (agent, Δ_c m) of every cross-check mismatch in an events.jsonl.
fn mismatches(events_jsonl: &[u8]) -> Vec<(u32, f64)> {
    String::from_utf8_lossy(events_jsonl)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] == "dynamic_set" && v["reason"] == "mismatch")
        .map(|v| (v["agent"].as_u64().unwrap() as u32, v["delta_c_m"].as_f64().unwrap()))
        .collect()
}

#[test]
fn with_hop_latency_relayed_coordinates_of_a_static_world_still_equal_the_leaders_own() {
    let mut loaded = hovering_tree(6);
    loaded.scenario.radio.hop_latency_s = 0.3;
    loaded.scenario.duration_s = 3.0;
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let world = &mut sim.world;
    let mut agents = world.query::<(Entity, &AgentId, &Pose, &Devices)>();
    let all: Vec<(Entity, u32, Pose, Devices)> = agents.iter(world).map(|(e, id, p, d)| (e, id.0, *p, *d)).collect();
    let (_, _, leader_pose, leader_devices) = all.iter().find(|a| a.1 == 1).unwrap();
    let scan = world.get::<Detections>(leader_devices.sensor).unwrap().clone();
    let now = world.resource::<ecoswarm::time::SimClock>().t_s;
    // Agents 4..7 are depth 2: two hops of 3 ticks plus one relay tick behind the leader.
    for (entity, id, _, _) in all.iter().filter(|a| (4..=7).contains(&a.1)) {
        let translated = world.get::<TranslatedDetections>(*entity).unwrap();
        assert_eq!(translated.count as usize, scan.list.len(), "agent {id}");
        assert!((now - translated.origin_s - 0.7).abs() < 1e-6, "agent {id}: data from {} s", translated.origin_s);
        let reply = reply_of(world, *entity);
        assert_eq!(reply.origin_s(), Some(translated.origin_s), "agent {id}: the reply carries this tick's translation");
        for (t, d) in reply.items().zip(&scan.list) {
            let relayed = AgentFrame::new(reply.position, reply.heading).world(t.left);
            let direct = d.left.to_world(leader_pose.position, leader_pose.heading);
            assert!(relayed.distance(direct) < 1e-3, "agent {id}: relayed {relayed} vs direct {direct}");
        }
    }
}

/// The reply `follower` sent in the last tick, delivered to the agent it follows.
fn reply_of(world: &World, follower: Entity) -> &TranslationReply {
    world.resource::<RepliesInFlight>().iter().find(|(from, _)| *from == follower).map(|(_, r)| r).expect("a delivered reply")
}

/// (agent, reason) of every Set-Dynamic in an events.jsonl.
fn dynamic_sets(events_jsonl: &[u8]) -> Vec<(u32, String)> {
    String::from_utf8_lossy(events_jsonl)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] == "dynamic_set")
        .map(|v| (v["agent"].as_u64().unwrap() as u32, v["reason"].as_str().unwrap().to_string()))
        .collect()
}

#[test]
fn with_hop_latency_the_cross_check_flags_every_link_that_sees_a_moving_obstacle() {
    // A hovering binary tree of 6 (depths 1 and 2); a box comes straight at it at 2 m/s while in
    // the leader's view, and stops. A reply describes the box as it was one hop (0.5 s) and a
    // tick earlier: about 1.2 m behind where the leader now sees it. The sub-leaders' links
    // (agents 4–7) are checked against what the sub-leader relayed, and the motion reaches them
    // as the relayed `moving` flag.
    let mut loaded = hovering_tree(6);
    let s = &mut loaded.scenario;
    s.radio.hop_latency_s = 0.5;
    s.duration_s = 12.0;
    s.obstacles.clear();
    let path = vec![Waypoint { t_s: 0.0, x: 170.0, y: 250.0 }, Waypoint { t_s: 5.0, x: 160.0, y: 250.0 }];
    s.obstacles.push(ecoswarm::scenario::ObstacleSpec {
        name: Some("mover".into()),
        shape: ecoswarm::scenario::ShapeSpec::Rectangle { width_m: 4.0, height_m: 10.0 },
        at: ecoswarm::scenario::PoseSpec { x: 170.0, y: 250.0, heading_deg: 0.0 },
        path,
        appears_s: None,
    });
    let static_run = {
        let mut l = loaded.clone();
        l.scenario.obstacles[0].path.clear();
        common::run(&l, Some(Policy::Adaptive)).outputs().unwrap()
    };
    assert!(dynamic_sets(&static_run.events_jsonl).is_empty(), "a static box: {:?}", dynamic_sets(&static_run.events_jsonl));
    let moving = common::run(&loaded, Some(Policy::Adaptive)).outputs().unwrap();
    let flagged = mismatches(&moving.events_jsonl);
    for id in 2..=3u32 {
        let worst = flagged.iter().filter(|m| m.0 == id).map(|m| m.1).fold(0.0, f64::max);
        assert!(worst > 0.5 && worst < 3.0, "agent {id}: worst Δc {worst} m in {flagged:?}");
    }
    let sets = dynamic_sets(&moving.events_jsonl);
    for id in 4..=7u32 {
        assert!(sets.iter().any(|(a, _)| *a == id), "agent {id} is never Set-Dynamic: {sets:?}");
        assert!(!flagged.iter().any(|m| m.0 == id), "agent {id} translated what it heard: no mismatch");
    }
}

#[test]
fn the_depth_sweep_reports_latency_growing_by_hop_and_energy_saved() {
    let mut base = common::load_path("scenarios/scale/tree_depth3.ron");
    base.scenario.duration_s = 60.0;
    let report = ecoswarm::experiments::depth_sweep(&base, 4, 2, ecoswarm::experiments::Stop::never(), |_| {});
    assert!(report.complete && report.not_done.is_empty());
    let rows = report.rows;
    assert_eq!(rows.iter().map(|r| (r.depth, r.followers)).collect::<Vec<_>>(), vec![(1, 4), (2, 20)]);
    // 0.1 s per hop plus one relay tick (0.1 s) per sub-leader.
    assert!((rows[0].deepest_latency_max_s - 0.1).abs() < 1e-6 && (rows[1].deepest_latency_max_s - 0.3).abs() < 1e-6, "{rows:?}");
    for r in &rows {
        // Always-on: every sensor on for the whole 60 s at the profile's power.
        let expected = f64::from(r.followers + 1) * base.hardware.lidar.power_w * 60.0 / 3.6;
        assert!((r.always_on_sensor_mwh - expected).abs() < 1e-6, "{r:?}");
        assert!(r.sensor_energy_saved_pct > 50.0, "{r:?}");
    }
}

/// Followers of one leader that believed the same and heard the same share one obstacle map:
/// in the crowded bench world, a quadtree of 340 followers over an ideal channel holds a handful
/// of map copies, each with the obstacles in it, not one per follower.
#[test]
fn followers_that_heard_the_same_share_one_map() {
    let mut loaded = common::load_static();
    let formation = FormationSpec::Tree { branching: 4, spacing_m: 5.0 };
    ecoswarm::experiments::crowd_paper_world(&mut loaded, "tree:4", formation, 340, 60).unwrap();
    let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
    for _ in 0..60 {
        sim.step();
    }
    let world = &mut sim.world;
    let mut q = world.query::<(&AgentId, &ecoswarm::frames::ObstacleMap, &Devices)>();
    let followers: Vec<(u32, ecoswarm::frames::ObstacleMap, Devices)> =
        q.iter(world).filter(|(id, ..)| id.0 > 1).map(|(id, m, d)| (id.0, m.clone(), *d)).collect();
    let blind: Vec<&ecoswarm::frames::ObstacleMap> =
        followers.iter().filter(|(_, _, d)| !world.get::<ecoswarm::sensing::SensorState>(d.sensor).unwrap().on).map(|(_, m, _)| m).collect();
    assert!(blind.len() > 300, "most followers fly with their sensor off: {}", blind.len());
    let mut copies: Vec<&ecoswarm::frames::ObstacleMap> = Vec::new();
    for m in &blind {
        if !copies.iter().any(|c| c.shares(m)) {
            copies.push(m);
        }
    }
    assert!(copies.len() <= 12, "{} map copies for {} followers", copies.len(), blind.len());
    assert!(copies.iter().all(|c| !c.obstacles.is_empty()), "every copy holds the reported obstacles");
}
