//! Bad scenarios: clear errors naming file, line, column and field; exit code 2; no output.

mod common;

use std::path::Path;
use std::process::Command;

use ecoswarm::scenario::{ScenarioError, load, parse_scenario};

fn static_src() -> String {
    std::fs::read_to_string(common::scenario("scenarios/paper/static.ron")).unwrap()
}

/// The static scenario with `from` replaced by `to` (which must occur once).
fn mutated(from: &str, to: &str) -> String {
    let src = static_src();
    assert_eq!(src.matches(from).count(), 1, "{from:?} must occur once");
    src.replace(from, to)
}

fn line_of(src: &str, needle: &str) -> usize {
    src.lines().position(|l| l.contains(needle)).unwrap() + 1
}

fn invalid(src: &str) -> ScenarioError {
    parse_scenario(Path::new("bad.ron"), src).expect_err("must be rejected")
}

#[test]
fn syntax_error_names_file_line_and_column() {
    let src = mutated("seed: 2021,", "seed: 2021,,");
    let e = invalid(&src);
    assert!(matches!(e, ScenarioError::Syntax { .. }), "{e}");
    assert_eq!(e.line(), Some(line_of(&src, "seed: 2021,,")), "{e}");
    assert!(e.to_string().starts_with("bad.ron:"), "{e}");
}

#[test]
fn unknown_field_is_a_syntax_error_on_its_line() {
    let src = mutated("safe_distance_m: 10.0,", "safe_distance_m: 10.0,\n        sfae_margin_m: 1.0,");
    let e = invalid(&src);
    assert_eq!(e.line(), Some(line_of(&src, "sfae_margin_m")), "{e}");
    assert!(e.to_string().contains("sfae_margin_m"), "{e}");
}

#[test]
fn negative_speed_names_the_field_and_its_line() {
    let src = mutated("cruise_speed_m_s: 1.5,", "cruise_speed_m_s: -1.5,");
    let e = invalid(&src);
    assert_eq!(e.field(), Some("swarm.cruise_speed_m_s"), "{e}");
    assert_eq!(e.line(), Some(line_of(&src, "cruise_speed_m_s")), "{e}");
    assert!(e.to_string().contains("must be positive"), "{e}");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let e = invalid(&mutated("Circle(radius_m: 8.0)", "Circle(radius_m: NaN)"));
    assert_eq!(e.field(), Some("obstacles[0].shape.radius_m"), "{e}");
    let src = mutated("(t_s: 230.0, x: 620.0, y: 330.0)", "(t_s: 230.0, x: inf, y: 330.0)");
    let e = invalid(&src);
    assert_eq!(e.field(), Some("destination[1].x"), "{e}");
    assert_eq!(e.line(), Some(line_of(&src, "x: inf")), "{e}");
}

#[test]
fn zero_duration_is_rejected() {
    let e = invalid(&mutated("duration_s: 450.0,", "duration_s: 0.0,"));
    assert_eq!(e.field(), Some("duration_s"), "{e}");
}

#[test]
fn a_mission_longer_than_the_ledgers_count_is_rejected() {
    // 5·10^8 s at 10 ticks a second: beyond the 2^32 − 1 ticks the energy ledgers count.
    let e = invalid(&mutated("duration_s: 450.0,", "duration_s: 500000000.0,"));
    assert_eq!(e.field(), Some("duration_s"), "{e}");
    assert!(e.to_string().contains("4294967295"), "{e}");
}

#[test]
fn obstacle_on_an_agent_at_start_is_rejected() {
    // Agent 3 starts at (20, 230).
    let src = mutated("at: (x: 200.0, y: 226.0)", "at: (x: 22.0, y: 231.0)");
    let e = invalid(&src);
    assert_eq!(e.field(), Some("obstacles[0]"), "{e}");
    assert!(e.to_string().contains("agent 3"), "{e}");
    assert_eq!(e.line(), Some(line_of(&src, "obstacle-1")), "{e}");
}

#[test]
fn destination_inside_an_obstacle_is_rejected() {
    let e = invalid(&mutated("(t_s: 0.0, x: 640.0, y: 250.0)", "(t_s: 0.0, x: 200.0, y: 226.0)"));
    assert_eq!(e.field(), Some("destination[0]"), "{e}");
}

#[test]
fn unknown_hardware_profile_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.ron");
    std::fs::write(&path, mutated("hardware: \"paper\",", "hardware: \"paperr\",")).unwrap();
    let e = load(&path, &common::assets()).expect_err("unknown profile");
    assert_eq!(e.field(), Some("hardware"), "{e}");
    assert!(e.to_string().contains("paperr") && e.to_string().contains("known: multirotor, paper"), "{e}");
}

#[test]
fn cli_validate_exits_0_on_good_and_2_on_bad_input() {
    let bin = env!("CARGO_BIN_EXE_ecoswarm");
    let ok = Command::new(bin).args(["validate"]).arg(common::scenario("scenarios/paper/static.ron")).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, mutated("agents: 3,", "agents: 0,")).unwrap();
    let out = Command::new(bin).arg("validate").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.ron:") && err.contains("swarm.agents"), "{err}");
}

#[test]
fn cli_run_on_bad_input_exits_2_and_writes_nothing() {
    let bin = env!("CARGO_BIN_EXE_ecoswarm");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, mutated("duration_s: 450.0,", "duration_s: -1.0,")).unwrap();
    let out_dir = dir.path().join("out");
    let out = Command::new(bin).arg("run").arg(&bad).arg("--out").arg(&out_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!out_dir.exists(), "no output for bad input");
    let missing = Command::new(bin).args(["run", "no/such/file.ron"]).output().unwrap();
    assert_eq!(missing.status.code(), Some(2));
    let bad_flag = Command::new(bin).args(["run", "x.ron", "--policy", "sometimes"]).output().unwrap();
    assert_eq!(bad_flag.status.code(), Some(2));
}

#[test]
fn cli_depth_refuses_a_scenario_of_several_swarms_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let scenario = common::scenario("scenarios/scale/two_swarms.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_ecoswarm")).arg("depth").arg(&scenario).arg("--out").arg(&out_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("two_swarms.ron") && err.contains("more_swarms") && err.contains("has 2"), "{err}");
    assert!(!out_dir.exists(), "no output");
}

#[test]
fn cli_run_writes_the_three_outputs() {
    let bin = env!("CARGO_BIN_EXE_ecoswarm");
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(bin)
        .arg("run")
        .arg(common::scenario("scenarios/paper/static.ron"))
        .args(["--policy", "always-on", "--seed", "5", "--record-every", "50", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["policy"], "always-on");
    assert_eq!(summary["seed"], 5);
    for key in [
        "scenario",
        "ticks",
        "dt_s",
        "duration_s",
        "collisions",
        "min_clearance_m",
        "min_separation_m",
        "reached_destination",
        "energy_mwh",
        "agents",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["agents"][2]["id"], 3);
    let csv = std::fs::read_to_string(dir.path().join("agents.csv")).unwrap();
    assert!(csv.starts_with("t_s,agent,x_m,y_m,heading_rad,mode,sensor_on,energy_mwh"), "{}", &csv[..80]);
    // Ticks 0, 50, …, 4450 and the last tick (4499): 91 rows per agent, 3 agents, and a header.
    assert_eq!(csv.lines().count(), 1 + 91 * 3);
    assert!(dir.path().join("events.jsonl").is_file());
}

#[test]
fn cli_reproduce_writes_the_figure_8_table_and_figure_9() {
    let bin = env!("CARGO_BIN_EXE_ecoswarm");
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(bin).args(["reproduce", "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reproduce.json")).unwrap()).unwrap();
    let cases = json["cases"].as_array().unwrap();
    let names: Vec<&str> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(names, ["always-on", "leader-triggered", "adaptive-static", "dynamic-s1", "dynamic-s2", "dynamic-s3"]);
    for c in cases {
        for key in ["paper_mwh", "sensor_mwh", "total_mwh", "collisions", "sensor_on_s"] {
            assert!(c.get(key).is_some(), "{key} missing in {c}");
        }
        assert!(c["total_mwh"].as_f64().unwrap() > c["sensor_mwh"].as_f64().unwrap(), "totals include compute and radio");
    }
    assert_eq!(cases[5]["sensor_on_s"].as_object().unwrap().len(), 5);
    let csv = std::fs::read_to_string(dir.path().join("reproduce.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    let fig9 = std::fs::read_to_string(dir.path().join("fig9.csv")).unwrap();
    assert!(fig9.starts_with("kind,agents_high,avg_high_s,sensor_mwh,label"));
    // Model lines (21 points each) for A = 1, 2, 3, 5 and every other A that occurs (the paper's
    // S3 has A = 4), the paper's 3 points, and 15 runs.
    let a_of = |l: &&str| l.split(',').nth(1).unwrap().parse::<u32>().unwrap();
    let mut lines_a: Vec<u32> = fig9.lines().skip(1).filter(|l| l.starts_with("model,")).map(|l| a_of(&l)).collect();
    lines_a.dedup();
    let occurring: std::collections::BTreeSet<u32> =
        fig9.lines().skip(1).filter(|l| !l.starts_with("model,")).map(|l| a_of(&l)).filter(|&a| a > 0).collect();
    assert!(occurring.iter().all(|a| lines_a.contains(a)) && lines_a.contains(&4), "lines {lines_a:?}, occurring {occurring:?}");
    assert_eq!(fig9.lines().count(), 1 + lines_a.len() * 21 + 3 + 15);
    // Every run lies on its model line: sensor energy = 1000 + A · 8 W · t̄ / 3.6.
    for line in fig9.lines().filter(|l| l.starts_with("run,")) {
        let f: Vec<&str> = line.split(',').collect();
        let (a, t, e): (f64, f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap());
        assert!((e - (1000.0 + a * 8.0 * t / 3.6)).abs() < 1e-6, "{line}");
    }
    // Figures 8 and 9 as PNG and SVG, with their series.
    for (name, series) in [
        ("fig8", vec!["ecoswarm", "paper", "adaptive-static", "dynamic-s3"]),
        ("fig9", vec!["model A=1", "model A=4", "model A=5", "paper S1", "ecoswarm runs"]),
    ] {
        let png = std::fs::read(dir.path().join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}.png");
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        for s in series {
            assert!(svg.contains(s), "{name}.svg has no {s:?}");
        }
        common::svg::assert_legend_clear(name, &svg);
    }
    // Figure 9 draws a line (more than two points) in its own colour for every A in fig9.csv.
    let svg = std::fs::read_to_string(dir.path().join("fig9.svg")).unwrap();
    let mut colours: Vec<&str> = common::svg::tags(&svg, "polyline")
        .into_iter()
        .filter(|t| t.split("points=\"").nth(1).is_some_and(|p| p.split_whitespace().count() > 2))
        .filter(|t| !t.contains("stroke=\"#000000\""))
        .filter_map(|t| t.split("stroke=\"").nth(1).map(|c| &c[..7]))
        .collect();
    colours.sort_unstable();
    colours.dedup();
    assert_eq!(colours.len(), lines_a.len(), "model lines {colours:?} for A in {lines_a:?}");
}

#[test]
fn agents_spawned_on_each_other_are_rejected() {
    let e = invalid(&mutated("formation: V(back_m: 20.0, lateral_m: 20.0)", "formation: V(back_m: 0.3, lateral_m: 0.3)"));
    assert_eq!(e.field(), Some("swarm.formation"), "{e}");
}

#[test]
fn more_agents_than_the_formation_can_place_in_the_arena_are_rejected() {
    let e = invalid(&mutated("agents: 3,", "agents: 200,"));
    assert_eq!(e.field(), Some("swarm.formation"), "{e}");
    assert!(e.to_string().contains("outside"), "{e}");
    let e = invalid(&mutated("agents: 3,", "agents: 4000001,"));
    assert_eq!(e.field(), Some("swarm.agents"), "{e}");
}

#[test]
fn a_fault_naming_a_missing_agent_or_a_bad_rate_names_the_field() {
    let e = invalid(&mutated("    policy: Adaptive,", "    policy: Adaptive,\n    faults: [AgentLoss(agent: 9, at_s: 10.0)],"));
    assert_eq!(e.field(), Some("faults[0].agent"), "{e}");
    let e = invalid(&mutated("    policy: Adaptive,", "    policy: Adaptive,\n    radio: (burst: Some((good_to_bad: 1.5, bad_to_good: 0.1))),"));
    assert_eq!(e.field(), Some("radio.burst.good_to_bad"), "{e}");
}

#[test]
fn a_value_of_the_wrong_kind_names_its_field_and_line_and_says_what_was_expected() {
    let dir = tempfile::tempdir().unwrap();
    let src = mutated("agents: 3,", "agents: 3,");
    let line_of = |needle: &str| src.lines().position(|l| l.contains(needle)).unwrap() + 1;
    for (from, to, field, needle, message) in [
        ("agents: 3,", "agents: \"three\",", "swarm.agents", "agents:", "expected a whole number, found `\"three\"`"),
        ("seed: 2021,", "seed: -5,", "seed", "seed:", "`-5` is out of range"),
        ("ticks_per_second: 10,", "ticks_per_second: 10.5,", "ticks_per_second", "ticks_per_second:", "expected a whole number, found a fraction"),
    ] {
        assert!(src.contains(from), "the static scenario has {from:?}");
        let path = dir.path().join("s.ron");
        std::fs::write(&path, src.replace(from, to)).unwrap();
        let e = load(&path, &common::assets()).expect_err(to);
        assert_eq!(e.field(), Some(field), "{to}: {e}");
        assert_eq!(e.line(), Some(line_of(needle)), "{to}: {e}");
        assert!(e.to_string().contains(message), "{to}: {e}");
    }
}

#[test]
fn validate_recognises_a_sweep_file_and_a_bad_sweep_parameter_points_into_the_sweep_file() {
    let bin = env!("CARGO_BIN_EXE_ecoswarm");
    let sweep = common::scenario("scenarios/sweeps/loss_policy.ron");
    let out = Command::new(bin).arg("validate").arg(&sweep).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("8 runs"));
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(common::scenario("scenarios/paper/dynamic_s1.ron"), dir.path().join("dynamic_s1.ron")).unwrap();
    let text = std::fs::read_to_string(&sweep).unwrap().replace("../paper/dynamic_s1.ron", "dynamic_s1.ron").replace("[0.0, 0.3]", "[0.0, 1.5]");
    let bad = dir.path().join("bad_sweep.ron");
    std::fs::write(&bad, &text).unwrap();
    let line = text.lines().position(|l| l.contains("1.5")).unwrap() + 1;
    let out = Command::new(bin).arg("validate").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("bad_sweep.ron:{line}:")) && err.contains("parameters[1]") && err.contains("radio.loss_probability"), "{err}");
    // A sweep file given to run says what it is.
    let out = Command::new(bin).arg("run").arg(&sweep).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("this is a sweep file"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A follower placed beyond radio range of the agent it follows is refused at load, naming the
/// agent and the distance; the same formation with a longer radio loads.
#[test]
fn a_slot_beyond_radio_range_is_refused_naming_the_agent() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::scenario("scenarios/paper/static.ron")).unwrap();
    // A V of nine at 20 m: agents 8 and 9 are 4 rows back, √(80² + 80²) = 113.1 m from the leader.
    let wide = text.replacen("agents: 3,", "agents: 9,", 1).replacen("start: (x: 40.0,", "start: (x: 100.0,", 1);
    assert_ne!(wide, text, "the static scenario names its agents as expected");
    let file = dir.path().join("wide.ron");
    std::fs::write(&file, &wide).unwrap();
    let err = ecoswarm::scenario::load(&file, &common::assets()).unwrap_err().to_string();
    assert!(err.contains("swarm.formation") && err.contains("agent 8's slot is 113.1 m from agent 1"), "{err}");
    assert!(err.contains("beyond the radio range of 100 m"), "{err}");
    let longer = wide.replacen("Scenario(", "Scenario(\n    radio: (range_m: 120.0),", 1);
    std::fs::write(&file, longer).unwrap();
    ecoswarm::scenario::load(&file, &common::assets()).expect("a 120 m radio reaches every slot");
}

#[test]
fn the_scenario_reference_in_docs_is_the_one_the_schema_gives() {
    let on_disk = std::fs::read_to_string(common::repo().join("docs/scenario.md")).unwrap();
    let generated = ecoswarm::sweep::reference_markdown();
    assert!(
        on_disk == generated,
        "docs/scenario.md is not what the schema gives: run `cargo run --release -- schema > docs/scenario.md`\n\
         first difference at line {}",
        on_disk
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or(on_disk.lines().count().min(generated.lines().count()) + 1, |k| k + 1)
    );
    // `ecoswarm schema` prints it; `--json` the JSON Schema with every section.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm")).arg("schema").output().unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), generated);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm")).args(["schema", "--json"]).output().unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["title"], "Scenario");
    for section in ["SwarmSpec", "RadioSpec", "FormationSpec", "ShapeSpec", "FaultSpec", "Leadership"] {
        assert!(json["$defs"].get(section).is_some(), "no {section} in the JSON Schema");
        assert!(generated.contains(&format!("\n## {section}\n")), "no {section} section in the reference");
    }
    for section in ["HardwareProfile", "PropulsionProfile", "Sweep", "Parameter", "SampleMode"] {
        assert!(generated.contains(&format!("\n## {section}\n")), "no {section} section in the reference");
    }
    // A field's row: type, unit, default and range.
    assert!(generated.contains("| `cruise_speed_m_s` | number | m/s | required | > 0 |"), "cruise speed row");
    assert!(generated.contains("| `ticks_per_second` | integer | — | `10` | 1 to 1000 |"), "ticks row");
}
