//! Trees: sub-leaders relay coordinates hop by hop.

mod common;

use bevy_ecs::prelude::*;
use ecoswarm::agent::{AgentId, Devices, Pose};
use ecoswarm::frames::{TranslatedDetections, edge_to_world};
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
        let pose = *world.get::<Pose>(entity).unwrap();
        let translated = world.get::<TranslatedDetections>(entity).unwrap();
        assert_eq!(translated.list.len(), leader_scan.list.len(), "agent {id} hears every detection");
        for (t, d) in translated.list.iter().zip(&leader_scan.list) {
            assert_eq!(t.track, d.track);
            for (theirs, ours) in [(t.right, d.right), (t.left, d.left), (t.nearest, d.nearest)] {
                let relayed = edge_to_world(pose.position, pose.heading, theirs);
                let direct = edge_to_world(leader_pose.position, leader_pose.heading, ours);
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
            let err: f32 = rec[8].parse().unwrap();
            assert!(err < 1.0, "agent {} {} m from its slot at {t} s", &rec[1], err);
        }
    }
}
