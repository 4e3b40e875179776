//! The tables spawning builds (`spawn::table_footprints`, what `ecoswarm bench` reports as
//! `tables`): each agent and device in exactly one table, the batch-spawned tables reserved to
//! their exact size, and the bytes per row those of the components listed.

use ecoswarm::agent::MountedOn;
use ecoswarm::faults::SensorFault;
use ecoswarm::prelude::*;
use ecoswarm::scenario::FormationSpec;
use ecoswarm::sensing::SensorState;
use ecoswarm::spawn::table_footprints;

fn world(formation: FormationSpec, followers: u32) -> Simulation {
    let mut loaded = ecoswarm::scenario::load_bundled("paper/static", &Assets::Bundled).expect("the bundled scenario loads");
    ecoswarm::experiments::crowd_paper_world(&mut loaded, "footprint", formation, followers, 10).expect("the crowded world is valid");
    Simulation::new(&loaded, Some(Policy::Adaptive), None)
}

#[test]
fn spawned_tables_hold_every_entity_once_reserved_to_their_exact_size() {
    for (formation, followers) in [(FormationSpec::Tree { branching: 4, spacing_m: 5.0 }, 300), (FormationSpec::Line { spacing_m: 5.0 }, 257)] {
        let sim = world(formation.clone(), followers);
        let tables = table_footprints(&sim.world);
        let holding = |name: &'static str| tables.iter().filter(move |t| t.components.iter().any(|c| c == name));
        let agents: u32 = holding("AgentId").map(|t| t.rows).sum();
        assert_eq!(agents, followers + 1, "{formation:?}");
        // A sensor and a radio per agent.
        let devices: u32 = holding("MountedOn").map(|t| t.rows).sum();
        assert_eq!(devices, 2 * (followers + 1), "{formation:?}");
        // Agents and devices are spawned in batches into storage reserved once: no table of
        // more than one of them has room to spare (a table grown by doubling would).
        for t in holding("AgentId").chain(holding("MountedOn")).filter(|t| t.rows > 1) {
            assert_eq!(t.capacity, t.rows as usize, "{:?} in {formation:?}", t.components);
        }
    }
}

#[test]
fn a_row_holds_the_bytes_of_the_components_listed() {
    let sim = world(FormationSpec::Tree { branching: 4, spacing_m: 5.0 }, 40);
    let tables = table_footprints(&sim.world);
    // The followers' sensors, off under the adaptive policy: the sensor and its mount alone.
    let sensors = tables.iter().find(|t| t.rows == 40 && t.components.iter().any(|c| c == "SensorState")).expect("a table of the followers' sensors");
    let mut names = sensors.components.clone();
    names.sort();
    // The sensor's fixed parameters are the run's (a resource), not a column.
    assert_eq!(names, ["MountedOn", "SensorFault", "SensorState"]);
    let size = std::mem::size_of::<SensorState>() + std::mem::size_of::<SensorFault>() + std::mem::size_of::<MountedOn>();
    assert_eq!(sensors.data_bytes_per_row, size);
}
