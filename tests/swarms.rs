//! Several independent swarms in one world: ids, links, destinations, summaries, isolation,
//! start checks, elections, and the bench world split into swarms.

mod common;

use std::path::Path;

use bevy_ecs::prelude::{Entity, World};
use ecoswarm::agent::{AgentId, Role};
use ecoswarm::formation::FormationSlot;
use ecoswarm::mode::Mode;
use ecoswarm::prelude::*;
use ecoswarm::scenario::{FormationSpec, MoreSwarmSpec, PoseSpec, Waypoint, parse_scenario};

fn two_swarms() -> LoadedScenario {
    common::load_path("scenarios/scale/two_swarms.ron")
}

/// Agent id of every entity, for following links.
fn ids(world: &mut World) -> std::collections::BTreeMap<Entity, u32> {
    world.query::<(Entity, &AgentId)>().iter(world).map(|(e, id)| (e, id.0)).collect()
}

#[test]
fn each_swarm_has_its_own_leader_and_links_stay_inside_it() {
    let loaded = two_swarms();
    let swarms = loaded.scenario.swarms();
    assert_eq!(swarms.iter().map(|l| (l.first_id, l.agents)).collect::<Vec<_>>(), vec![(1, 21), (22, 9)]);
    let mut sim = Simulation::new(&loaded, None, None);
    let by_entity = ids(&mut sim.world);
    let mut leaders: Vec<u32> =
        sim.world.query::<(&AgentId, &Mode)>().iter(&sim.world).filter(|(_, m)| m.role() == Role::Leader).map(|(id, _)| id.0).collect();
    leaders.sort();
    assert_eq!(leaders, vec![1, 22]);
    let links: Vec<(u32, u32)> =
        sim.world.query::<(&AgentId, &FormationSlot)>().iter(&sim.world).map(|(id, s)| (id.0, by_entity[&s.leader])).collect();
    assert_eq!(links.len(), 28, "every follower follows someone");
    for (follower, leader) in links {
        assert_eq!(follower >= 22, leader >= 22, "agent {follower} follows agent {leader} of another swarm");
        assert!(leader < follower);
    }
}

#[test]
fn both_swarms_reach_their_own_destinations_and_the_summary_splits_them() {
    let loaded = two_swarms();
    let mut sim = common::run(&loaded, None);
    let summary = sim.summary();
    assert_eq!(summary.swarms.len(), 2);
    let (a, b) = (&summary.swarms[0], &summary.swarms[1]);
    assert_eq!((a.swarm, a.first_agent, a.agents, a.final_leader), (1, 1, 21, Some(1)));
    assert_eq!((b.swarm, b.first_agent, b.agents, b.final_leader), (2, 22, 9, Some(22)));
    // Swarm 2 flies north to (300, 480), swarm 1 east to (640, 250): each is judged on its own.
    assert!(a.reached_destination && b.reached_destination, "{a:?} {b:?}");
    assert!(summary.reached_destination);
    let rows = &sim.world.resource::<ecoswarm::telemetry::Recorder>().rows;
    let last_t = rows.last().unwrap().t_s;
    let end = |id: u32| rows.iter().rev().find(|r| r.agent == id && r.t_s == last_t).map(|r| glam::Vec2::new(r.x_m, r.y_m)).unwrap();
    assert!(end(22).distance(glam::Vec2::new(300.0, 480.0)) <= 3.0, "{}", end(22));
    assert!(end(1).distance(glam::Vec2::new(640.0, 250.0)) <= 3.0, "{}", end(1));
    // The swarms' sums are the totals.
    let total = summary.energy_mwh.total;
    assert!((a.energy_mwh.total + b.energy_mwh.total - total).abs() < 1e-6 * total);
    let agents_energy: f64 = summary.agents.iter().filter(|x| x.id >= 22).map(|x| x.energy_mwh.total).sum();
    assert!((agents_energy - b.energy_mwh.total).abs() < 1e-9 * total);
    // Agents of the two swarms give way to each other through their beacons (agent–agent ORCA):
    // the contact there was between follower 11 of the tree and follower 26 of the V is gone.
    assert_eq!(summary.collisions, 0);
    assert_eq!((a.collisions, a.collisions_with_other_swarms, b.collisions, b.collisions_with_other_swarms), (0, 0, 0, 0));
    // Latency per swarm: the quadtree's two levels (0.1 s per hop plus a relay tick), the V's one.
    let means = |l: &[ecoswarm::telemetry::DepthLatency]| l.iter().map(|d| (d.mean_s * 10.0).round() / 10.0).collect::<Vec<_>>();
    assert_eq!(means(&a.latency_by_depth), vec![0.1, 0.3]);
    assert_eq!(means(&b.latency_by_depth), vec![0.1]);
    assert_eq!(means(&summary.latency_by_depth), vec![0.1, 0.3]);
    // Each swarm's leader senses all the way: low-conscious followers keep most sensors off.
    assert!(a.sensor_on_s < 3.0 * 420.0 && b.sensor_on_s < 3.0 * 420.0, "{a:?} {b:?}");
}

/// The static scenario with a second V far away in the arena's top strip, flying west.
fn static_with_a_distant_swarm() -> (LoadedScenario, LoadedScenario) {
    let alone = common::load_static();
    let mut both = alone.clone();
    both.scenario.more_swarms.push(MoreSwarmSpec {
        formation: FormationSpec::V { back_m: 10.0, lateral_m: 10.0 },
        agents: 3,
        start: PoseSpec { x: 640.0, y: 470.0, heading_deg: 180.0 },
        destination: Some(vec![Waypoint { t_s: 0.0, x: 60.0, y: 470.0 }]),
    });
    ecoswarm::scenario::validate(&both.scenario).unwrap();
    (alone, both)
}

#[test]
fn a_swarm_that_never_comes_near_changes_nothing_in_the_first() {
    let (alone, both) = static_with_a_distant_swarm();
    let mut a = common::run(&alone, None);
    let mut b = common::run(&both, None);
    let rows = |sim: &Simulation| -> Vec<String> {
        sim.world.resource::<ecoswarm::telemetry::Recorder>().rows.iter().filter(|r| r.agent <= 3).map(|r| format!("{r:?}")).collect()
    };
    assert_eq!(rows(&a), rows(&b), "swarm 1's rows differ when a distant swarm shares the world");
    let (sa, sb) = (a.summary(), b.summary());
    assert_eq!(format!("{:?}", sa.swarms[0].energy_mwh), format!("{:?}", sb.swarms[0].energy_mwh));
    assert_eq!(sb.swarms[1].agents, 3);
    assert_eq!(sb.swarms[1].final_leader, Some(4));
    // The destination events name their swarm.
    let events = String::from_utf8(b.outputs().unwrap().events_jsonl).unwrap();
    assert!(events.contains(r#""event":"destination_moved","swarm":1"#), "{events}");
}

fn two_swarms_src() -> String {
    std::fs::read_to_string(common::scenario("scenarios/scale/two_swarms.ron")).unwrap()
}

#[test]
fn swarms_starting_on_each_other_are_rejected_with_the_field_and_line() {
    let src = two_swarms_src().replace("start: (x: 300.0, y: 50.0, heading_deg: 90.0)", "start: (x: 80.0, y: 250.0, heading_deg: 90.0)");
    let e = parse_scenario(Path::new("bad.ron"), &src).expect_err("overlapping swarms must be rejected");
    assert_eq!(e.field(), Some("more_swarms[0].start"), "{e}");
    assert!(e.to_string().contains("agent 22 starts on agent 1 of another swarm"), "{e}");
    let line = src.lines().position(|l| l.contains("start: (x: 80.0, y: 250.0, heading_deg: 90.0)")).unwrap() + 1;
    assert_eq!(e.line(), Some(line), "{e}");
}

#[test]
fn a_further_swarm_is_checked_like_the_first() {
    let src = two_swarms_src().replace("agents: 9,", "agents: 0,");
    let e = parse_scenario(Path::new("bad.ron"), &src).unwrap_err();
    assert_eq!(e.field(), Some("more_swarms[0].agents"), "{e}");
    let src = two_swarms_src().replace("(t_s: 0.0, x: 300.0, y: 480.0)", "(t_s: 0.0, x: 300.0, y: 520.0)");
    let e = parse_scenario(Path::new("bad.ron"), &src).unwrap_err();
    assert_eq!(e.field(), Some("more_swarms[0].destination[0]"), "{e}");
    assert!(e.to_string().contains("outside"), "{e}");
    let src = two_swarms_src().replace("V(back_m: 10.0, lateral_m: 10.0)", "V(back_m: 1.0, lateral_m: 1.0)");
    let e = parse_scenario(Path::new("bad.ron"), &src).unwrap_err();
    assert_eq!(e.field(), Some("more_swarms[0].formation"), "{e}");
    // Faults may name any agent of any swarm, and no other.
    let faulted = |agent: u32| {
        two_swarms_src().replace(
            "    radio: (hop_latency_s: 0.1),",
            &format!("    radio: (hop_latency_s: 0.1),\n    faults: [AgentLoss(agent: {agent}, at_s: 100.0)],"),
        )
    };
    assert!(parse_scenario(Path::new("ok.ron"), &faulted(30)).is_ok());
    let e = parse_scenario(Path::new("bad.ron"), &faulted(31)).unwrap_err();
    assert_eq!(e.field(), Some("faults[0].agent"), "{e}");
    assert!(e.to_string().contains("no agent 31 in 2 swarms of 30 agents"), "{e}");
}

#[test]
fn a_lost_leader_is_replaced_from_its_own_swarm() {
    let mut loaded = two_swarms();
    loaded.scenario.faults.push(ecoswarm::scenario::FaultSpec::AgentLoss { agent: 22, at_s: 60.0 });
    let mut sim = common::run(&loaded, None);
    let summary = sim.summary();
    let successor = summary.swarms[1].final_leader.expect("swarm 2 elects a leader");
    assert!((23..=30).contains(&successor), "{successor}");
    assert_eq!(summary.swarms[0].final_leader, Some(1));
    assert!(summary.swarms[1].reached_destination, "{:?}", summary.swarms[1]);
}

#[test]
fn the_bench_world_splits_into_side_by_side_swarms_that_each_see_their_obstacles() {
    let mut loaded = three_tree_swarms();
    let layout: Vec<(u32, u32)> = loaded.scenario.swarms().iter().map(|l| (l.first_id, l.agents)).collect();
    assert_eq!(layout, vec![(1, 102), (103, 101), (204, 101)], "301 followers: the first swarm keeps the remainder");
    assert_eq!(loaded.scenario.obstacles.len(), 9, "each swarm flies past its own copy of the paper's three");
    let mut sim = Simulation::new(&loaded, None, None);
    for _ in 0..3 {
        sim.step();
    }
    let leaders: Vec<(u32, ecoswarm::agent::Devices)> = sim
        .world
        .query::<(&AgentId, &Mode, &ecoswarm::agent::Devices)>()
        .iter(&sim.world)
        .filter(|(_, m, _)| m.role() == Role::Leader)
        .map(|(id, _, d)| (id.0, *d))
        .collect();
    assert_eq!(leaders.len(), 3);
    for (id, devices) in leaders {
        let seen = sim.world.get::<ecoswarm::sensing::Detections>(devices.sensor).map_or(0, |d| d.list.len());
        assert!(seen > 0, "leader {id} sees its obstacle 1 from the first ticks");
    }
    assert!(ecoswarm::experiments::split_into_swarms(&mut common::load_static(), 3).is_err(), "two followers cannot make three swarms");
    assert!(ecoswarm::experiments::split_into_swarms(&mut loaded, 0).is_err(), "zero swarms is refused");
}

/// The bench's crowded world of 301 followers in 4-ary trees of 5 m cells, split into three
/// swarms side by side.
fn three_tree_swarms() -> ecoswarm::scenario::LoadedScenario {
    let mut loaded = common::load_static();
    let formation = FormationSpec::Tree { branching: 4, spacing_m: 5.0 };
    ecoswarm::experiments::crowd_paper_world(&mut loaded, "tree:4", formation, 301, 5).unwrap();
    ecoswarm::experiments::split_into_swarms(&mut loaded, 3).unwrap();
    loaded
}

#[test]
fn the_spawned_map_memory_keeps_obstacles_until_the_deepest_swarm_has_passed() {
    let loaded = three_tree_swarms();
    let sim = Simulation::new(&loaded, None, None);
    let range_m = sim.world.resource::<ecoswarm::sensing::RangingParams>().range_m;
    // Spawn adds up the slots as it places the followers; `MapMemory::new` lays them out again.
    let spawned = *sim.world.resource::<ecoswarm::frames::MapMemory>();
    let from_file = ecoswarm::frames::MapMemory::new(&loaded.scenario, range_m);
    assert_eq!(spawned.memory_s.to_bits(), from_file.memory_s.to_bits());
    assert_eq!(spawned.closing_memory_s.to_bits(), from_file.closing_memory_s.to_bits());
    // The formations' depth sets it here, not the file's least: a depth of 0 would give less.
    let shallow = ecoswarm::frames::MapMemory::for_depth(&loaded.scenario, range_m, 0.0);
    assert!(spawned.memory_s > shallow.memory_s, "{} s against {} s", spawned.memory_s, shallow.memory_s);
}
