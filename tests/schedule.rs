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
    assert!(schedule.systems_len() >= 15, "{} systems", schedule.systems_len());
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
