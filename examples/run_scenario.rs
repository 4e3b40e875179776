//! Runs a bundled scenario and reads its summary: `cargo run --release --example run_scenario`.
use ecoswarm::prelude::*;

fn main() -> Result<(), ScenarioError> {
    let loaded = ecoswarm::scenario::load_bundled("paper/dynamic_s1", &Assets::Bundled)?;
    let mut sim = Simulation::new(&loaded, None, None);
    sim.run();
    let s = sim.summary();
    println!("{} under {}: {:.1} mWh of sensor energy, {} collisions", s.scenario, s.policy, s.energy_mwh.sensor, s.collisions);
    Ok(())
}
