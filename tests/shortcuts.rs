//! Work skipped because its result cannot matter gives the same bytes as doing it: each
//! shortcut is switched off and the run compared with the default one.

mod common;

use ecoswarm::avoidance::AvoidSettings;
use ecoswarm::prelude::*;

/// The outputs of `rel` under `policy`, with the neighbours' half-planes skipped when they are
/// certainly slack (`skip`) or always built.
fn outputs(rel: &str, policy: Policy, skip: bool) -> RunOutputs {
    outputs_until(rel, policy, skip, None)
}

/// [`outputs`] of the first `until_s` seconds (the whole mission with `None`).
fn outputs_until(rel: &str, policy: Policy, skip: bool, until_s: Option<f64>) -> RunOutputs {
    let mut loaded = common::load_path(rel);
    if let Some(t) = until_s {
        loaded.scenario.duration_s = t;
    }
    let mut sim = Simulation::new(&loaded, Some(policy), None);
    sim.world.resource_mut::<AvoidSettings>().skip_clear_neighbours = skip;
    sim.run();
    sim.outputs().unwrap()
}

/// Every output file of the run with the shortcut (`fast`) is the one without it, byte for byte.
fn assert_same_outputs(what: &str, fast: &RunOutputs, full: &RunOutputs) {
    assert!(fast.summary_json == full.summary_json, "{what}: summary.json differs");
    assert!(fast.agents_csv == full.agents_csv, "{what}: agents.csv differs");
    assert!(fast.events_jsonl == full.events_jsonl, "{what}: events.jsonl differs");
}

/// Two swarms crossing (agents giving way to each other and to the other swarm), a crosser
/// cutting through a V of five, and a moving obstacle through the paper's three followers.
#[test]
fn skipping_slack_neighbour_planes_changes_no_byte() {
    for (rel, policy) in [
        ("scenarios/scale/two_swarms.ron", Policy::Adaptive),
        ("scenarios/crossing/v5-left-1.0.ron", Policy::AlwaysOn),
        ("scenarios/paper/dynamic_s3.ron", Policy::Adaptive),
    ] {
        let (fast, full) = (outputs(rel, policy, true), outputs(rel, policy, false));
        assert_same_outputs(rel, &fast, &full);
    }
}

/// A tree of 1,365 in three levels of sub-leaders, through the paper's obstacles: a crowd where
/// neighbours within the combined radius move apart, and most followers' neighbours are settled
/// by their summary alone (`AgentNeighbours::settle`), never listed. Its first 120 s hold the
/// crowding where a summary taken beyond what it proves once changed agent 444's course at 109 s.
#[test]
fn settling_neighbours_by_their_summary_changes_no_byte() {
    let rel = "scenarios/scale/deep_tree.ron";
    let (fast, full) = (outputs_until(rel, Policy::Adaptive, true, Some(120.0)), outputs_until(rel, Policy::Adaptive, false, Some(120.0)));
    assert!(fast.agents_csv == full.agents_csv, "{rel}: agents.csv differs");
    assert!(fast.events_jsonl == full.events_jsonl, "{rel}: events.jsonl differs");
}

/// Beacons every third tick: two ticks in three an agent's own beacon is older than the tick, so
/// its summary also sums up how far each neighbour is less what their velocities could close
/// (`Nearby::apart_m`), which it goes by there. A crosser through a V of five and two swarms
/// crossing, each way.
#[test]
fn settling_neighbours_with_beacons_every_third_tick_changes_no_byte() {
    for rel in ["scenarios/crossing/v5-left-1.0.ron", "scenarios/scale/two_swarms.ron"] {
        let run = |skip: bool| {
            let mut loaded = common::load_path(rel);
            loaded.scenario.radio.beacon_period_s = 3.0 / loaded.scenario.ticks_per_second as f32;
            let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
            sim.world.resource_mut::<AvoidSettings>().skip_clear_neighbours = skip;
            sim.run();
            sim.outputs().unwrap()
        };
        let (fast, full) = (run(true), run(false));
        assert!(fast.agents_csv == full.agents_csv, "{rel}: agents.csv differs");
        assert!(fast.events_jsonl == full.events_jsonl, "{rel}: events.jsonl differs");
    }
}

/// The outputs of `loaded` under the adaptive policy, with relay-link replies the round-off bound
/// passes left unchecked (`skip`) or all checked.
fn relay_outputs(loaded: &ecoswarm::scenario::LoadedScenario, skip: bool) -> RunOutputs {
    let mut sim = Simulation::new(loaded, Some(Policy::Adaptive), None);
    sim.world.resource_mut::<ecoswarm::cross_check::CrossCheckParams>().skip_certain_relay_replies = skip;
    sim.run();
    sim.outputs().unwrap()
}

/// A three-level tree through the paper's obstacles and a crosser: every relay link's replies,
/// as they are and with a GPS drift on a sub-leader and on a follower of another (the drift is
/// what the relay's check must still find: beacons are off, so their position check cannot),
/// checked in full and by the bound.
#[test]
fn passing_relay_replies_by_their_round_off_bound_changes_no_byte() {
    use ecoswarm::scenario::FaultSpec;
    let clean = common::load_path("scenarios/scale/tree_depth3.ron");
    let mut drifting = clean.clone();
    drifting.scenario.radio.beacon_period_s = 0.0;
    drifting.scenario.faults.push(FaultSpec::GpsDrift { agent: 8, from_s: 40.0, drift_x_m_s: 0.0, drift_y_m_s: 0.15 });
    drifting.scenario.faults.push(FaultSpec::GpsDrift { agent: 30, from_s: 90.0, drift_x_m_s: 0.1, drift_y_m_s: 0.0 });
    for (name, loaded) in [("clean", &clean), ("drifting", &drifting)] {
        let (fast, full) = (relay_outputs(loaded, true), relay_outputs(loaded, false));
        assert_same_outputs(name, &fast, &full);
    }
    // The drifts are found on their relay links: Set-Dynamic for a mismatch on both agents.
    let events = String::from_utf8(relay_outputs(&drifting, true).events_jsonl).unwrap();
    for agent in [8, 30] {
        let found = events.lines().any(|l| l.contains("\"mismatch\"") && l.contains(&format!("\"agent\":{agent},")));
        assert!(found, "agent {agent}'s drift is not found");
    }
}

/// A scan with no obstacle in range casts no ray (`skip_scans_with_nothing_in_reach`): with
/// every sensor on, a V of five crossed by a mover, a tree of a hundred through the paper's
/// obstacles, and the paper's three followers meeting moving obstacles under the adaptive
/// policy (sensors that come on in and out of reach).
#[test]
fn skipping_scans_with_nothing_in_reach_changes_no_byte() {
    for (rel, policy) in [
        ("scenarios/crossing/v5-left-1.0.ron", Policy::AlwaysOn),
        ("scenarios/scale/tree_100.ron", Policy::AlwaysOn),
        ("scenarios/paper/dynamic_s2.ron", Policy::Adaptive),
    ] {
        let run = |skip: bool| {
            let loaded = common::load_path(rel);
            let mut sim = Simulation::new(&loaded, Some(policy), None);
            sim.world.resource_mut::<ecoswarm::sensing::RangingParams>().skip_scans_with_nothing_in_reach = skip;
            // The shortcut is taken: some agent starts with nothing in range.
            let range_m = sim.world.resource::<ecoswarm::sensing::RangingParams>().range_m;
            let poses: Vec<glam::Vec2> = sim.world.query::<&ecoswarm::agent::Pose>().iter(&sim.world).map(|p| p.position).collect();
            let index = sim.world.resource::<ecoswarm::obstacles::ObstacleIndex>();
            let alone = poses.iter().filter(|&&p| index.in_reach(p, range_m) == ecoswarm::obstacles::InReach::Cones(Vec::new())).count();
            assert!(alone > 0, "{rel}: every agent starts with an obstacle in range");
            sim.run();
            sim.outputs().unwrap()
        };
        let (fast, full) = (run(true), run(false));
        assert_same_outputs(rel, &fast, &full);
    }
}
