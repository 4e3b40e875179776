//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub mod svg;

use ecoswarm::prelude::*;

pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The repository's own `assets/` folder (not the bundled copy: a test of the files on disk).
pub fn assets() -> Assets {
    Assets::Dir(repo().join("assets"))
}

pub fn scenario(rel: &str) -> PathBuf {
    repo().join(rel)
}

pub fn load_static() -> LoadedScenario {
    load(&scenario("scenarios/paper/static.ron"), &assets()).expect("static scenario loads")
}

/// The paper's static field with a battery so small that the leader (about 12.7 W) runs out
/// after about 100 s (its followers draw about 1.6 W until one of them leads).
pub fn small_battery() -> LoadedScenario {
    let mut loaded = load_static();
    loaded.hardware.battery.capacity_mah = 12.7 * 100.0 / 3.6 / loaded.hardware.battery.voltage_v;
    loaded
}

/// Runs a loaded scenario to the end and returns the simulation.
pub fn run(loaded: &LoadedScenario, policy: Option<Policy>) -> Simulation {
    let mut sim = Simulation::new(loaded, policy, None);
    sim.run();
    sim
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

pub fn load_paper(file: &str) -> LoadedScenario {
    load(&scenario(&format!("scenarios/paper/{file}")), &assets()).expect("paper scenario loads")
}

/// (t_s, agent, on) of every sensor switch in an events.jsonl.
pub fn sensor_switches(events_jsonl: &[u8]) -> Vec<(f64, u32, bool)> {
    String::from_utf8_lossy(events_jsonl)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] == "sensor_switched")
        .map(|v| (v["t_s"].as_f64().unwrap(), v["agent"].as_u64().unwrap() as u32, v["on"].as_bool().unwrap()))
        .collect()
}

/// (t_s, agent, to) of every mode change in an events.jsonl.
pub fn mode_changes(events_jsonl: &[u8]) -> Vec<(f64, u32, String)> {
    String::from_utf8_lossy(events_jsonl)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] == "mode_changed")
        .map(|v| (v["t_s"].as_f64().unwrap(), v["agent"].as_u64().unwrap() as u32, v["to"].as_str().unwrap().to_string()))
        .collect()
}

/// Loads a scenario by its path from the repository root.
pub fn load_path(rel: &str) -> LoadedScenario {
    load(&scenario(rel), &assets()).expect("scenario loads")
}
