//! Same scenario and seed give the same bytes; a golden hash pins them.

mod common;

use ecoswarm::prelude::*;

/// sha256 of summary.json and agents.csv of the static scenario, adaptive, seed 2021.
/// Update (with a note saying why) only when a change is meant to alter the simulation.
/// Last re-pinned when summary.json began printing its figures to what they mean (times to the
/// µs, energies to the µWh, lengths to the mm, per cents to a thousandth: `telemetry::round`):
/// every value of summary.json was checked equal to the run before within that rounding, and
/// agents.csv and events.jsonl byte for byte. Re-pinned in issue 14 for neighbour beacons (radio
/// energy), agent–agent avoidance and static obstacles as velocity limits when giving way.
/// Re-pinned in issue 16 for what was added, not changed: agents.csv's `battery_pct` column and
/// summary.json's `propulsion` energies, `battery_empty_s` and `mission` (every other value,
/// every other column and events.jsonl checked equal to the run before, here and on S2 and S3).
const GOLDEN_SUMMARY: &str = "83c3a88d9495487b1486c849a483f1c2f7f1d05684b20abbc6e2cfb2ff79d72f";
const GOLDEN_AGENTS: &str = "6eb4ef2af9c3130107253571ffed7440c37b94aaf4bc3183cb31b40bec2863e4";

fn outputs() -> RunOutputs {
    let loaded = common::load_static();
    common::run(&loaded, Some(Policy::Adaptive)).outputs().unwrap()
}

#[test]
fn two_runs_are_byte_identical_and_match_the_golden_hash() {
    let a = outputs();
    let b = outputs();
    assert_eq!(a, b);
    assert_eq!(common::sha256_hex(&a.summary_json), GOLDEN_SUMMARY, "summary.json changed");
    assert_eq!(common::sha256_hex(&a.agents_csv), GOLDEN_AGENTS, "agents.csv changed");
}

#[test]
fn another_seed_changes_the_noise_but_not_the_energy() {
    let loaded = common::load_static();
    let mut a = Simulation::new(&loaded, Some(Policy::Adaptive), Some(1));
    let mut b = Simulation::new(&loaded, Some(Policy::Adaptive), Some(2));
    a.run();
    b.run();
    let (oa, ob) = (a.outputs().unwrap(), b.outputs().unwrap());
    assert_ne!(oa.agents_csv, ob.agents_csv, "range noise should move agent 3's offline bypass");
    assert_eq!(a.summary().energy_mwh.sensor, b.summary().energy_mwh.sensor);
}

/// sha256 of summary.json, agents.csv and events.jsonl of dynamic S2 (adaptive, seed 2021).
/// Re-pinned when moving obstacles came to be avoided by velocity obstacles (issue 14), and again
/// with agent–agent avoidance, neighbour beacons, static obstacles as velocity limits and the
/// summary's `agent_collisions`; and again when a follower's tracker came to use what it was told
/// moves (a box sliding along its visible face) and crossers came to be passed behind; and again
/// when an agent in the lane of a mover from behind came to leave it; and again when a mover seen
/// by the motion watch came to be mapped with its tracked velocity (it was mapped as still); and
/// in issue 16 for the added battery column and summary fields alone (as `GOLDEN_SUMMARY`); and in
/// issue 14 when an agent's velocity that goes the plan's way came to keep the plan's heading as it
/// is, not through `atan2` of the velocity (23 rows' headings differ, by at most 4e-8 rad).
const GOLDEN_S2: &str = "a4049ca0b6b5361d6c3273096c6db5aa28b568ac947053457b289b74f85656b6";
/// The same under `avoidance.moving: Headings` with beacons off: the earlier model, whose bytes
/// differed from those pinned before velocity obstacles only by the summary's `agent_collisions`,
/// until the tracker came to use what the follower was told moves (re-pinned then: the sensing
/// changed, not the avoidance), and when a mover seen by the motion watch came to be mapped with
/// its tracked velocity; and in issue 16 for the added battery column and summary fields alone.
const GOLDEN_S2_HEADINGS: &str = "7cdd0f078d8ad149650e179ce6d88872d643c8968f0b72494eb8675f1f7d0238";

#[test]
fn dynamic_s2_under_the_heading_only_model_is_pinned_by_its_own_golden_hash() {
    let mut loaded = common::load_paper("dynamic_s2.ron");
    loaded.scenario.avoidance.moving = ecoswarm::scenario::MovingAvoidance::Headings;
    // Beacons came with agent–agent avoidance; without them the earlier model is whole.
    loaded.scenario.radio.beacon_period_s = 0.0;
    let out = common::run(&loaded, Some(Policy::Adaptive)).outputs().unwrap();
    let all = [out.summary_json, out.agents_csv, out.events_jsonl].concat();
    assert_eq!(common::sha256_hex(&all), GOLDEN_S2_HEADINGS);
}

#[test]
fn dynamic_s2_is_pinned_by_a_golden_hash() {
    let loaded = common::load_paper("dynamic_s2.ron");
    let out = common::run(&loaded, Some(Policy::Adaptive)).outputs().unwrap();
    let all = [out.summary_json, out.agents_csv, out.events_jsonl].concat();
    assert_eq!(common::sha256_hex(&all), GOLDEN_S2, "dynamic S2 outputs changed");
}

#[test]
fn stage_by_stage_schedules_give_the_same_bytes() {
    let loaded = common::load_paper("dynamic_s1.ron");
    let mut split = Simulation::new_split(&loaded, None, None);
    split.run();
    let a = split.outputs().unwrap();
    let b = common::run(&loaded, None).outputs().unwrap();
    assert_eq!(a, b);
}

/// The CLI's outputs of one run with `--threads threads`, every loop split however small (a
/// plain loop is the default below 4,096 items).
fn cli_run_with_threads(scenario: &std::path::Path, threads: u32, out: &std::path::Path) -> Vec<u8> {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .env("ECOSWARM_PARALLEL_MIN_ITEMS", "1")
        .args(["run", scenario.to_str().unwrap(), "--quiet", "--threads", &threads.to_string(), "--out", out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(status.success());
    ["summary.json", "agents.csv", "events.jsonl"].iter().flat_map(|f| std::fs::read(out.join(f)).unwrap()).collect()
}

#[test]
fn one_and_two_threads_give_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for scenario in ["scenarios/scale/tree_depth3.ron", "scenarios/paper/dynamic_s2.ron", "scenarios/scale/two_swarms.ron"] {
        let path = common::scenario(scenario);
        let one = cli_run_with_threads(&path, 1, &dir.path().join("one"));
        let two = cli_run_with_threads(&path, 2, &dir.path().join("two"));
        assert!(!one.is_empty());
        assert!(one == two, "{scenario}: outputs differ between 1 and 2 threads");
    }
}

#[test]
fn the_cli_streams_agents_csv_to_the_same_bytes_and_leaves_no_hidden_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("static");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .args(["run", common::scenario("scenarios/paper/static.ron").to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(status.success());
    let streamed = std::fs::read(out.join("agents.csv")).unwrap();
    assert_eq!(common::sha256_hex(&streamed), GOLDEN_AGENTS, "the streamed agents.csv differs from the in-memory one");
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), outputs().summary_json);
    let mut names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["agents.csv", "agents_summary.csv", "events.jsonl", "summary.json"]);
}
