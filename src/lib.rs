//! ecoswarm: a deterministic entity-component-system simulator of energy-aware leader–follower
//! drone swarms, after Yasin et al., "Energy-Efficient Navigation of an Autonomous Swarm with
//! Adaptive Consciousness", Remote Sensing 13(6):1059, 2021.
//!
//! The tick order lives in [`schedule`]; see ARCHITECTURE.md for the map of the code.
//!
//! A run, and its output files, from a scenario bundled with the crate:
//!
//! ```
//! use ecoswarm::prelude::*;
//!
//! let loaded = ecoswarm::scenario::load_bundled("paper/static", &Assets::Bundled)?;
//! let mut sim = Simulation::new(&loaded, Some(Policy::Adaptive), None);
//! sim.run();
//! let summary = sim.summary();
//! // In a static field only the leader senses (8 W for 450 s is 1000 mWh).
//! assert!((summary.energy_mwh.sensor - 1000.0).abs() < 0.5);
//! let dir = tempfile::tempdir().unwrap();
//! write_outputs(dir.path(), &sim.outputs()?)?;
//! assert!(dir.path().join("summary.json").exists());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A policy of one's own is a [`policy::SensingPolicy`], handed to [`sim::Simulation::builder`].

pub mod agent;
pub mod avoidance;
pub mod comms;
pub mod cross_check;
pub mod energy;
pub mod experiments;
pub mod faults;
pub mod formation;
pub mod frames;
pub mod geometry;
pub mod kinematics;
pub mod metrics;
pub mod mode;
pub mod obstacles;
pub mod parallel;
pub mod plots;
pub mod policy;
pub mod replay;
pub mod rng;
pub mod scenario;
pub mod schedule;
pub mod script;
pub mod sensing;
pub mod shared;
pub mod sim;
pub mod spatial;
pub mod spawn;
pub mod sweep;
pub mod telemetry;
pub mod time;

use schedule::SimPlugin;

/// Every stage's plugin, in the order of the tick (the order of systems is set by the
/// stage sets in [`schedule`]; this order only decides who registers resources first).
pub fn plugins() -> Vec<Box<dyn SimPlugin>> {
    vec![
        Box::new(script::ScriptPlugin),
        Box::new(faults::FaultsPlugin),
        Box::new(obstacles::ObstaclesPlugin),
        Box::new(sensing::SensingPlugin),
        Box::new(comms::CommsPlugin),
        Box::new(frames::FramesPlugin),
        Box::new(cross_check::CrossCheckPlugin),
        Box::new(mode::ModePlugin),
        Box::new(avoidance::AvoidancePlugin),
        Box::new(kinematics::KinematicsPlugin),
        Box::new(energy::EnergyPlugin),
        Box::new(metrics::MetricsPlugin),
        Box::new(telemetry::TelemetryPlugin),
    ]
}

/// What most users need.
pub mod prelude {
    pub use crate::policy::Policy;
    pub use crate::scenario::{Assets, LoadedScenario, ScenarioError, load};
    pub use crate::sim::Simulation;
    pub use crate::telemetry::{RunOutputs, Summary, write_outputs};
}
