//! The tick schedule builds with ambiguity detection as an error: no two systems touch the
//! same data without a declared order.

use bevy_ecs::prelude::*;
use ecoswarm::schedule::SimSystems;
use ecoswarm::sim::build_schedule;

#[test]
fn tick_schedule_builds_without_ambiguities() {
    let mut world = World::new();
    let mut schedule = build_schedule(&mut world);
    if let Err(e) = schedule.initialize(&mut world) {
        panic!("{}", e.to_string(schedule.graph(), &world));
    }
    assert_eq!(SimSystems::ORDER.len(), 10);
}

/// Every system of the tick, by stage, in the order each stage declares (the stage docs in
/// `schedule.rs` list the same names).
const STAGES: [&[&str]; 10] = [
    &["advance_clock", "message_update_system", "update_destination", "apply_faults", "reveal_obstacles", "move_obstacles", "rebuild_obstacle_index"],
    &["scan_obstacles"],
    &["broadcast_leader_state", "deliver_broadcasts", "send_beacons"],
    &["translate_detections", "map_own_detections", "forget_stale_obstacles"],
    &["cross_check_replies", "check_beaconed_positions", "flag_dynamic_environment", "send_translation_replies"],
    &[
        "take_set_dynamic",
        "update_leader_links",
        "elect_new_leaders",
        "hand_over_leadership",
        "observe_followers",
        "apply_sensing_policy",
        "fit_sensor_memory",
    ],
    &["push_apart", "list_agent_neighbours", "steer_agents"],
    &["integrate_poses"],
    &["account_energy", "find_neighbour_pairs", "measure_safety", "track_deviation", "measure_latency"],
    &["record_rows", "record_events"],
];

/// The systems of an initialized schedule, in the order they run, by their short names.
fn system_names(schedule: &Schedule) -> Vec<String> {
    schedule
        .systems()
        .unwrap()
        .map(|(_, s)| {
            let name = s.name().to_string();
            let name = name.split('<').next().unwrap_or(&name).to_string();
            name.rsplit("::").next().unwrap_or(&name).to_string()
        })
        // bevy's own sync points, where commands are applied.
        .filter(|n| n != "apply_deferred")
        .collect()
}

#[test]
fn a_tick_stepped_in_halves_runs_the_same_systems_in_the_same_order_split_before_the_decisions() {
    let mut world = World::new();
    let mut whole = build_schedule(&mut world);
    whole.initialize(&mut world).unwrap();
    let mut halves = ecoswarm::sim::build_stages(&mut world, ecoswarm::schedule::Stages::halves());
    let mut names = Vec::new();
    for schedule in halves.schedules_mut() {
        schedule.initialize(&mut world).unwrap();
        names.push(system_names(schedule));
    }
    assert_eq!(names.len(), 2);
    // Account's energy ledger and its metrics chain are independent: their order is not declared.
    let declared = |v: Vec<String>| v.into_iter().filter(|n| n != "account_energy").collect::<Vec<_>>();
    assert_eq!(declared(names.concat()), declared(system_names(&whole)));
    assert!(names[1].iter().any(|n| n == "account_energy"));
    assert_eq!(names[0].last().map(String::as_str), Some("observe_followers"));
    assert_eq!(names[1].first().map(String::as_str), Some("apply_sensing_policy"));
}

#[test]
fn the_tick_runs_every_system_once_stage_after_stage_in_the_declared_order() {
    let mut world = World::new();
    let mut schedule = build_schedule(&mut world);
    schedule.initialize(&mut world).unwrap();
    let ran = system_names(&schedule);
    let expected: Vec<&str> = STAGES.iter().flat_map(|s| s.iter().copied()).collect();
    let mut sorted_ran: Vec<&str> = ran.iter().map(String::as_str).collect();
    let mut sorted_expected = expected.clone();
    sorted_ran.sort_unstable();
    sorted_expected.sort_unstable();
    assert_eq!(sorted_ran, sorted_expected, "the tick's systems: {ran:?}");
    // Stage by stage; inside a stage, the declared order (Account's energy ledger and its
    // metrics chain are independent, so only the chain's order is checked there).
    let stage_of = |name: &str| STAGES.iter().position(|s| s.contains(&name)).unwrap();
    assert!(ran.windows(2).all(|w| stage_of(&w[0]) <= stage_of(&w[1])), "stages out of order: {ran:?}");
    for (k, stage) in STAGES.iter().enumerate() {
        let mine: Vec<&str> = ran.iter().map(String::as_str).filter(|n| stage.contains(n) && !(k == 8 && *n == "account_energy")).collect();
        let declared: Vec<&str> = stage.iter().copied().filter(|n| !(k == 8 && *n == "account_energy")).collect();
        assert_eq!(mine, declared, "stage {:?}", SimSystems::ORDER[k]);
    }
}

#[derive(Resource, Default)]
struct Counter(u32);

fn bump_a(mut c: ResMut<Counter>) {
    c.0 += 1;
}
fn bump_b(mut c: ResMut<Counter>) {
    c.0 *= 2;
}

#[test]
fn an_unordered_conflict_in_one_stage_fails_the_build() {
    let mut world = World::new();
    world.init_resource::<Counter>();
    let mut schedule = build_schedule(&mut world);
    schedule.add_systems((bump_a, bump_b).in_set(SimSystems::Move));
    assert!(schedule.initialize(&mut world).is_err(), "ambiguity detection must reject unordered writers");
}
