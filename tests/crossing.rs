//! Movers that cross, meet and overtake a V of three (issue 14): velocity obstacles keep every
//! agent clear under every policy, where the heading-only model was hit.

mod common;

use ecoswarm::prelude::*;
use ecoswarm::scenario::parse_scenario;

/// Where a mover comes from, relative to agent 2's lane (y = 270 m, eastbound at 1.5 m/s).
#[derive(Clone, Copy, Debug)]
enum Mover {
    /// From the north, crossing south.
    Left,
    /// From the south, crossing north.
    Right,
    /// Along the lane, westbound.
    HeadOn,
    /// Along the lane ahead, eastbound, slower than the swarm.
    Overtaken,
}

/// A V of three starting at (40, 250) heading east at 1.5 m/s; a disc of radius 3 m that would
/// meet agent 2 at (320, 270) 200 s in, moving at `speed` m/s.
fn mission(mover: Mover, speed: f32, moving: &str) -> LoadedScenario {
    let (lane, t, x) = (270.0f32, 200.0f32, 320.0f32);
    let (from, to) = match mover {
        Mover::Left => ((x, lane + speed * t), (x, lane - speed * (400.0 - t))),
        Mover::Right => ((x, lane - speed * t), (x, lane + speed * (400.0 - t))),
        Mover::HeadOn => ((x + speed * t, lane), (x - speed * (400.0 - t), lane)),
        Mover::Overtaken => ((x - speed * t, lane), (x + speed * (400.0 - t), lane)),
    };
    let text = format!(
        r#"Scenario(
    name: "crossing", seed: 7, ticks_per_second: 10, duration_s: 450.0,
    arena: (width_m: 1400.0, height_m: 1400.0), hardware: "paper", policy: Adaptive,
    swarm: (formation: V(back_m: 20.0, lateral_m: 20.0), agents: 3, start: (x: 40.0, y: 250.0, heading_deg: 0.0),
        cruise_speed_m_s: 1.5, max_speed_m_s: 2.25, max_turn_rate_deg_s: 20.0, safe_distance_m: 10.0, body_radius_m: 0.5),
    destination: [(t_s: 0.0, x: 640.0, y: 250.0)],
    avoidance: (moving: {moving}),
    obstacles: [(name: "mover", shape: Circle(radius_m: 3.0), at: (x: {}, y: {}),
        path: [(t_s: 0.0, x: {}, y: {}), (t_s: 400.0, x: {}, y: {})])],
)"#,
        from.0, from.1, from.0, from.1, to.0, to.1
    );
    let scenario = parse_scenario(std::path::Path::new("crossing.ron"), &text).expect("the crossing mission is valid");
    LoadedScenario { path: "crossing.ron".into(), scenario, hardware: common::load_static().hardware }
}

fn fly(mover: Mover, speed: f32, policy: Policy, moving: &str) -> (Summary, Vec<u8>) {
    let mut sim = common::run(&mission(mover, speed, moving), Some(policy));
    let events = sim.outputs().expect("outputs").events_jsonl;
    (sim.summary(), events)
}

fn assert_clean(mover: Mover, speed: f32) {
    for policy in [Policy::Adaptive, Policy::AlwaysOn, Policy::LeaderTriggered] {
        let (s, events) = fly(mover, speed, policy, "VelocityObstacles");
        let case = format!("{mover:?} at {speed} m/s under {}", policy.name());
        assert_eq!(s.collisions, 0, "{case}: {} collisions, clearance {:?}", s.collisions, s.min_clearance_m);
        assert!(s.min_clearance_m.is_some_and(|c| c > 1.0), "{case}: clearance {:?}", s.min_clearance_m);
        assert!(s.reached_destination, "{case}: {} m short", s.leader_distance_to_destination_m);
        if policy == Policy::Adaptive {
            // Every follower that turned its sensor on for the mover turned it off again.
            for agent in [2, 3] {
                let last = common::sensor_switches(&events).into_iter().rfind(|e| e.1 == agent);
                assert!(last.is_none_or(|e| !e.2), "{case}: agent {agent}'s sensor is still on at the end");
            }
        }
    }
}

#[test]
fn a_crosser_from_the_left_is_passed_at_two_speeds() {
    assert_clean(Mover::Left, 1.0);
    assert_clean(Mover::Left, 2.0);
}

#[test]
fn a_crosser_from_the_right_is_passed_at_two_speeds() {
    assert_clean(Mover::Right, 1.0);
    assert_clean(Mover::Right, 2.0);
}

#[test]
fn a_mover_head_on_and_one_overtaken_are_passed() {
    assert_clean(Mover::HeadOn, 1.0);
    assert_clean(Mover::Overtaken, 0.5);
}

/// The same missions under the heading-only model: a crosser faster than the swarm's cruise
/// and a mover head-on both hit an agent (the defect velocity obstacles mend).
#[test]
fn the_heading_only_model_is_hit_where_velocity_obstacles_are_not() {
    for (mover, speed) in [(Mover::Right, 2.0), (Mover::HeadOn, 1.0)] {
        let (s, _) = fly(mover, speed, Policy::AlwaysOn, "Headings");
        assert!(s.collisions > 0, "{mover:?} at {speed} m/s: the old model now passes too; clearance {:?}", s.min_clearance_m);
    }
}
