//! Dynamic environments: the paper's Figure 8 targets, and the adaptive mode's behaviour on
//! obstacles that recede, cross, or meet a silent leader or a lossy link.

mod common;

use ecoswarm::experiments::{paper_cases, run_case};
use ecoswarm::prelude::*;
use ecoswarm::scenario::{FaultSpec, Waypoint};

#[test]
fn figure_8_cases_meet_their_targets_with_the_right_agents_high_conscious() {
    let dir = common::repo().join("scenarios/paper");
    let assets = common::assets();
    for case in paper_cases() {
        let r = run_case(&case, Some(&dir), &assets, ecoswarm::experiments::Stop::never()).unwrap().expect("not stopped");
        assert_eq!(r.collisions, 0, "{}: collisions", r.case);
        assert!(r.reached_destination, "{}: destination", r.case);
        let tolerance = match r.case {
            "always-on" | "adaptive-static" => 0.5,
            _ => 0.10 * r.paper_mwh,
        };
        assert!((r.sensor_mwh - r.paper_mwh).abs() <= tolerance, "{}: {} mWh vs paper {}", r.case, r.sensor_mwh, r.paper_mwh);
        let on: Vec<u32> = r.sensor_on_s.iter().filter(|(id, t)| id.as_str() != "1" && **t > 0.0).map(|(id, _)| id.parse().unwrap()).collect();
        let expected: &[u32] = match r.case {
            "adaptive-static" => &[],
            "dynamic-s1" => &[3],
            "dynamic-s2" => &[2, 3],
            "dynamic-s3" => &[2, 3, 4, 5],
            _ => &on,
        };
        assert_eq!(on, expected, "{}: followers with the sensor on", r.case);
    }
}

/// S1 with obstacle 1 on a new path.
fn s1_with_obstacle_path(path: Vec<Waypoint>) -> LoadedScenario {
    let mut l = common::load_paper("dynamic_s1.ron");
    l.scenario.obstacles[0].at.x = path[0].x;
    l.scenario.obstacles[0].at.y = path[0].y;
    l.scenario.obstacles[0].path = path;
    l
}

fn wp(t_s: f64, x: f32, y: f32) -> Waypoint {
    Waypoint { t_s, x, y }
}

#[test]
fn an_obstacle_moving_away_turns_no_follower_on() {
    // Obstacle 1 starts 60 m ahead of the leader and flies east, away from the swarm, at 2 m/s.
    let l = s1_with_obstacle_path(vec![wp(0.0, 100.0, 222.0), wp(300.0, 700.0, 222.0)]);
    let mut sim = common::run(&l, Some(Policy::Adaptive));
    let s = sim.summary();
    // It is seen, and seen to move...
    let events = String::from_utf8(sim.outputs().unwrap().events_jsonl).unwrap();
    assert!(events.contains("\"reason\":\"motion\""), "the leader must see it move: {events}");
    // ...but it is no threat to anyone.
    for a in &s.agents[1..] {
        assert_eq!(a.sensor_on_s, 0.0, "agent {}: {a:?}", a.id);
    }
    assert_eq!(s.collisions, 0);
}

#[test]
fn an_obstacle_crossing_agent_3s_path_turns_it_on_before_the_closest_approach_and_off_once_past() {
    // Obstacle 1 flies south at 0.8 m/s across x = 300, through the leader's field of view, and
    // reaches agent 3's line (y = 230) at about 187 s, when agent 3 (x = 20 + 1.5 t) gets there.
    let l = s1_with_obstacle_path(vec![wp(0.0, 300.0, 380.0), wp(400.0, 300.0, 60.0)]);
    let mut sim = common::run(&l, Some(Policy::Adaptive));
    let s = sim.summary();
    assert_eq!(s.collisions, 0);
    let out = sim.outputs().unwrap();
    let switches: Vec<(f64, bool)> = common::sensor_switches(&out.events_jsonl).into_iter().filter(|e| e.1 == 3).map(|e| (e.0, e.2)).collect();
    assert!(!switches.is_empty(), "agent 3 must turn its sensor on");
    // The true closest approach of agent 3 to the obstacle's centre, from the recorded track.
    let mut rdr = csv::Reader::from_reader(out.agents_csv.as_slice());
    let mut cpa = (f64::INFINITY, 0.0);
    let mut nearest_surface = f64::INFINITY;
    for rec in rdr.records() {
        let rec = rec.unwrap();
        if &rec[1] != "3" {
            continue;
        }
        let t: f64 = rec[0].parse().unwrap();
        let (x, y): (f64, f64) = (rec[2].parse().unwrap(), rec[3].parse().unwrap());
        let surface = ((x - 300.0).powi(2) + (y - (380.0 - 0.8 * t)).powi(2)).sqrt() - 6.0;
        nearest_surface = nearest_surface.min(surface);
        // Whenever the obstacle is within safe_dist, agent 3 is sensing it.
        if surface < 10.0 {
            assert_eq!(&rec[6], "true", "agent 3 blind {surface:.1} m from the obstacle at {t} s");
        }
        let (ox, oy) = (300.0, 380.0 - 0.8 * t);
        let d = ((x - ox).powi(2) + (y - oy).powi(2)).sqrt();
        if d < cpa.0 {
            cpa = (d, t);
        }
    }
    let (on_at, _) = switches[0];
    let off_at = switches.iter().rev().find(|e| !e.1).map(|e| e.0).expect("and off again");
    assert!(switches[0].1, "first switch is on");
    // Velocity obstacles keep it about safe_dist away; it must still come close enough to matter.
    assert!(nearest_surface < 20.0, "the obstacle must come within twice safe_dist of agent 3: {nearest_surface:.1} m");
    assert!(on_at + 30.0 < cpa.1 && off_at > on_at, "on {on_at} s, closest approach {} m at {} s, off {off_at} s", cpa.0, cpa.1);
    // Once past, it follows again with the sensor off.
    assert!(off_at < cpa.1 + 30.0, "off {off_at} s, long after the closest approach at {} s", cpa.1);
}

#[test]
fn a_silent_leader_makes_followers_their_own_leaders_within_the_timeout_and_they_rejoin() {
    let mut l = common::load_static();
    l.scenario.faults.push(FaultSpec::RadioSilence { agent: 1, from_s: 100.0, to_s: 130.0 });
    let timeout = f64::from(l.scenario.mode.timeout_s);
    let mut sim = common::run(&l, Some(Policy::Adaptive));
    let s = sim.summary();
    let out = sim.outputs().unwrap();
    let changes = common::mode_changes(&out.events_jsonl);
    for agent in [2, 3] {
        let mine: Vec<&(f64, u32, String)> = changes.iter().filter(|c| c.1 == agent).collect();
        let became = mine.iter().find(|c| c.2 == "self-leader").unwrap_or_else(|| panic!("agent {agent}: {changes:?}"));
        // Last message at 99.9 s: the link is dead once 2 s have passed without one.
        assert!(became.0 > 100.0 + timeout - 0.2 && became.0 <= 100.0 + timeout + 0.1 + 1e-9, "agent {agent} self-leader at {}", became.0);
        let rejoined = mine.iter().find(|c| c.0 > became.0 && c.2 == "low").unwrap_or_else(|| panic!("agent {agent} rejoins: {changes:?}"));
        assert!(rejoined.0 >= 130.0 && rejoined.0 <= 130.1 + 1e-9, "agent {agent} rejoined at {}", rejoined.0);
    }
    // Self-leaders sense: each follower's sensor was on for the silent stretch.
    for a in &s.agents[1..] {
        assert!(a.sensor_on_s > 25.0 && a.sensor_on_s < 31.0, "{a:?}");
    }
    assert_eq!(s.collisions, 0);
}

#[test]
fn s1_with_30_percent_message_loss_has_no_collisions() {
    let mut l = common::load_paper("dynamic_s1.ron");
    l.scenario.radio.loss_probability = 0.3;
    let mut sim = common::run(&l, Some(Policy::Adaptive));
    let s = sim.summary();
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.reached_destination);
    let lost: u64 = s.agents.iter().map(|a| a.messages_lost).sum();
    let heard: u64 = s.agents.iter().map(|a| a.messages_heard).sum();
    let rate = lost as f64 / (lost + heard) as f64;
    assert!((rate - 0.3).abs() < 0.02, "loss rate {rate}");
    assert!(s.agents[2].sensor_on_s > 0.0, "agent 3 still senses the moving obstacle");
}

#[test]
fn a_sensor_holds_its_memory_from_the_first_time_it_is_on_and_only_then() {
    // S3: followers 2–5 switch on at different times, the leader senses throughout.
    let loaded = common::load_paper("dynamic_s3.ron");
    let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
    let mut ever_on = std::collections::BTreeSet::new();
    let mut with_memory_before_on = Vec::new();
    while sim.ticks_run() < sim.total_ticks() {
        sim.step();
        let world = &mut sim.world;
        let mut q = world.query::<(&ecoswarm::agent::AgentId, &ecoswarm::agent::Devices)>();
        let agents: Vec<_> = q.iter(world).map(|(id, d)| (id.0, d.sensor)).collect();
        for (id, sensor) in agents {
            let on = world.get::<ecoswarm::sensing::SensorState>(sensor).unwrap().on;
            let has_memory = world.get::<ecoswarm::sensing::Detections>(sensor).is_some();
            // Switched on this tick in Adapt: the memory is there for the next Sense.
            if on {
                ever_on.insert(id);
                assert!(has_memory, "agent {id}: on without its memory at tick {}", sim.ticks_run());
            } else if has_memory && !ever_on.contains(&id) {
                with_memory_before_on.push(id);
            }
        }
    }
    assert_eq!(ever_on.into_iter().collect::<Vec<_>>(), vec![1, 2, 3, 4, 5]);
    assert!(with_memory_before_on.is_empty(), "{with_memory_before_on:?}");
}

/// A mover that a sensing agent's motion watch (the sweep outside its ±30° crop) picks up is
/// mapped with the velocity its watch tracker measured: obstacle 1 of S1 goes west at 1.1 m/s
/// ((420 − 2) m in 380 s), and every follower senses (always-on), so the box passes their
/// sides. (Its track was once looked up in the crop's tracker only, and the mover was mapped
/// standing still.)
#[test]
fn a_mover_seen_by_the_motion_watch_is_mapped_with_its_tracked_velocity() {
    use ecoswarm::frames::{ObstacleMap, TrackKey};
    let loaded = common::load_paper("dynamic_s1.ron");
    let mut sim = Simulation::new(&loaded, Some(Policy::AlwaysOn), None);
    let mut speeds = Vec::new();
    for _ in 0..1500 {
        sim.step();
        let mut maps = sim.world.query::<&ObstacleMap>();
        for map in maps.iter(&sim.world) {
            for o in &map.obstacles {
                if let (Some(TrackKey::Own(id)), Some(v)) = (o.track, o.velocity)
                    && id > ecoswarm::sensing::WATCH_TRACK_IDS
                {
                    speeds.push((v.x, v.length()));
                }
            }
        }
    }
    assert!(speeds.len() > 100, "the watch mapped the mover {} times", speeds.len());
    let westward = speeds.iter().filter(|&&(vx, speed)| vx < 0.0 && (speed - 1.1).abs() < 0.4).count();
    assert!(westward * 10 >= speeds.len() * 9, "{westward} of {} watch-mapped velocities go west at 1.1 ± 0.4 m/s", speeds.len());
}
