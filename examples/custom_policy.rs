//! A sensing policy of one's own, compared with the paper's adaptive rule on S1–S3:
//! `cargo run --release --example custom_policy [-- RANGE_M]`.
//!
//! The policy turns a follower's sensor on while any obstacle on its map (the leader's
//! detections translated into its frame) is closer than `RANGE_M` (default 25 m). It needs no
//! change to ecoswarm: it implements `SensingPolicy` and is handed to `Simulation::builder`.

use ecoswarm::policy::{Conscious, FollowerView, Memory, SensingPolicy};
use ecoswarm::prelude::*;

/// Sensor on while a mapped obstacle is within `within_m`.
struct NearestWithin {
    within_m: f32,
}

impl SensingPolicy for NearestWithin {
    fn name(&self) -> &str {
        "nearest-within"
    }

    fn decide(&self, view: &FollowerView<'_>, _memory: &mut Memory) -> Conscious {
        match view.nearest_obstacle_m() {
            Some(d) if d < self.within_m => Conscious::High,
            _ => Conscious::Low,
        }
    }

    // The leader's cross-check costs radio energy and only serves the paper's threat test.
    fn cross_checks(&self) -> bool {
        false
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let within_m: f32 = std::env::args().nth(1).map(|a| a.parse()).transpose()?.unwrap_or(25.0);
    println!("{:<12} {:<16} {:>11} {:>10} {:>11} {:>16}", "case", "policy", "sensor mWh", "collisions", "near misses", "danger, off (s)");
    for case in ["dynamic_s1", "dynamic_s2", "dynamic_s3"] {
        let loaded = ecoswarm::scenario::load_bundled(&format!("paper/{case}"), &Assets::Bundled)?;
        let runs =
            [Simulation::builder(&loaded).policy(Policy::Adaptive).build(), Simulation::builder(&loaded).policy(NearestWithin { within_m }).build()];
        for mut sim in runs {
            sim.run();
            let s = sim.summary();
            println!(
                "{:<12} {:<16} {:>11.1} {:>10} {:>11} {:>16.1}",
                case, s.policy, s.energy_mwh.sensor, s.collisions, s.near_misses, s.danger_sensor_off_s
            );
        }
    }
    Ok(())
}
