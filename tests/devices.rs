//! Every agent carries devices of its own: no sensor or radio is shared by two agents, before or
//! after a run with elections, and each device is mounted on its agent.

mod common;

use std::collections::BTreeSet;

use bevy_ecs::prelude::{Entity, With};
use ecoswarm::agent::{AgentId, Devices, MountedOn};
use ecoswarm::prelude::*;

/// Checks that the agents' devices are all different entities, each mounted on its agent, and
/// returns how many agents there are.
fn assert_own_devices(sim: &mut Simulation) -> usize {
    let agents: Vec<(Entity, Devices)> =
        sim.world.query_filtered::<(Entity, &Devices), With<AgentId>>().iter(&sim.world).map(|(e, d)| (e, *d)).collect();
    let mut seen = BTreeSet::new();
    for &(agent, devices) in &agents {
        for device in [devices.sensor, devices.radio] {
            assert!(seen.insert(device), "device {device:?} of agent {agent:?} is another agent's, or its sensor is its radio");
            let mount = sim.world.get::<MountedOn>(device).expect("a device is mounted");
            assert_eq!(mount.0, agent, "device {device:?} is mounted on {:?}, not on its agent {agent:?}", mount.0);
        }
    }
    assert_eq!(seen.len(), 2 * agents.len());
    agents.len()
}

#[test]
fn every_agent_has_devices_of_its_own_before_and_after_a_run() {
    for rel in ["scenarios/scale/two_swarms.ron", "scenarios/scale/tree_100.ron"] {
        let loaded = common::load_path(rel);
        let mut sim = Simulation::new(&loaded, None, None);
        let agents = assert_own_devices(&mut sim);
        assert_eq!(agents, loaded.scenario.agent_count() as usize, "{rel}");
        sim.run();
        assert_own_devices(&mut sim);
    }
}

#[test]
fn devices_stay_their_agents_own_through_an_election() {
    // A battery that runs out lands the leader; its swarm elects a successor (as in
    // tests/mission_life.rs).
    let mut sim = common::run(&common::small_battery(), None);
    let out = sim.outputs().expect("outputs");
    let successors = common::mode_changes(&out.events_jsonl).into_iter().filter(|(_, agent, to)| *agent != 1 && to == "leader").count();
    assert!(successors > 0, "the run elects a successor");
    assert_own_devices(&mut sim);
}
