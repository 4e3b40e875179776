//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use ecoswarm::prelude::*;

pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(rel: &str) -> PathBuf {
    repo().join(rel)
}

pub fn load_static() -> LoadedScenario {
    load(&scenario("scenarios/paper/static.ron"), &repo().join("assets")).expect("static scenario loads")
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
