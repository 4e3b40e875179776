//! The simulator keeps working: Ctrl-C leaves a complete partial run, a NaN pose stops the run
//! with the tick and the agent.

mod common;

use ecoswarm::agent::{AgentId, Pose};
use ecoswarm::prelude::*;
use ecoswarm::sim::RunEnd;

#[test]
fn sigint_leaves_a_complete_partial_run_marked_incomplete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .args(["run", common::scenario("scenarios/scale/deep_tree.ron").to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["complete"], false);
    assert_eq!(summary["stopped"], "interrupted");
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!(ticks > 0 && ticks < 3000, "{ticks}");
    // Every file is whole: the CSV parses to the end, every event line is JSON.
    let mut rows = 0;
    for rec in csv::Reader::from_path(out.join("agents.csv")).unwrap().records() {
        rec.unwrap();
        rows += 1;
    }
    assert!(rows > 0);
    for line in std::fs::read_to_string(out.join("events.jsonl")).unwrap().lines() {
        serde_json::from_str::<serde_json::Value>(line).unwrap();
    }
    assert!(!std::fs::read_dir(&out).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp")));
}

#[test]
fn a_nan_pose_stops_the_run_naming_the_tick_and_the_agent() {
    let loaded = common::load_static();
    let mut sim = Simulation::new(&loaded, None, None);
    for _ in 0..100 {
        sim.step();
    }
    let world = &mut sim.world;
    let mut q = world.query::<(&AgentId, &mut Pose)>();
    for (id, mut pose) in q.iter_mut(world) {
        if id.0 == 2 {
            pose.position.x = f32::NAN;
        }
    }
    let end = sim.run();
    assert_eq!(end, RunEnd::NumericalFailure { tick: 100, agent: 2 });
    assert_eq!(sim.ticks_run(), 101);
    let summary = sim.summary();
    assert!(!summary.complete);
    assert_eq!(summary.stopped.as_deref(), Some("numerical failure: agent 2's pose is not finite after tick 100"));
    // The outputs of the run up to the failure still serialise.
    assert!(sim.outputs().is_ok());
}
