//! The front door, tried as a new user would through the binary: an installed copy works outside
//! the source tree, merge refuses an incomplete sweep, Ctrl-C stops long commands cleanly (exit
//! 130, what finished kept, a sweep resumable to the same table), a rerun leaves no stale file,
//! and big runs print aggregates.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_ecoswarm")
}

fn ecoswarm_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin()).current_dir(dir).env_remove("ECOSWARM_ASSETS").args(args).output().unwrap()
}

fn ok(out: Output) -> String {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn sweep_file() -> PathBuf {
    common::scenario("scenarios/sweeps/loss_policy.ron")
}

fn sweep_into(out: &Path, extra: &[&str]) -> Output {
    let mut args =
        vec!["sweep".to_string(), sweep_file().display().to_string(), "--out".into(), out.display().to_string(), "--jobs".into(), "1".into()];
    args.extend(extra.iter().map(|s| s.to_string()));
    Command::new(bin()).args(&args).output().unwrap()
}

/// Waits until `ready()` or `limit`, then sends SIGINT to the child and returns its exit.
fn interrupt_when(child: std::process::Child, limit: Duration, ready: impl Fn() -> bool) -> Output {
    let start = Instant::now();
    while !ready() && start.elapsed() < limit {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    child.wait_with_output().unwrap()
}

fn result_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("results.csv")).map_or(0, |t| t.lines().count().saturating_sub(1))
}

#[test]
fn an_installed_binary_works_outside_the_source_tree() {
    let home = tempfile::tempdir().unwrap();
    let installed = home.path().join("ecoswarm");
    std::fs::copy(bin(), &installed).unwrap();
    let run = |args: &[&str]| Command::new(&installed).current_dir(home.path()).env_remove("ECOSWARM_ASSETS").args(args).output().unwrap();
    // A bundled scenario by name, and by its path in the repository (not on disk here).
    let said = ok(run(&["run", "paper/static", "--quiet"]));
    assert!(said.is_empty());
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(home.path().join("runs/paper-static-adaptive/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["energy_mwh"]["sensor"], 1000.0);
    ok(run(&["validate", "scenarios/paper/dynamic_s3.ron"]));
    let said = ok(run(&["stress", "--runs", "1", "--seed", "4"]));
    assert!(said.contains("1 random fields from seed 4"), "{said}");
    assert!(home.path().join("runs/stress/fields/field-0.ron").is_file());
    let said = ok(run(&["reproduce", "--quiet"]));
    assert!(said.is_empty());
    let reproduced: serde_json::Value = serde_json::from_slice(&std::fs::read(home.path().join("runs/reproduce/reproduce.json")).unwrap()).unwrap();
    assert_eq!(reproduced["complete"], true);
    assert_eq!(reproduced["cases"].as_array().unwrap().len(), 6);
    assert!(home.path().join("runs/reproduce/fig9.png").is_file());
    // An unknown profile lists the known ones and says where it looked.
    let text = std::fs::read_to_string(common::scenario("scenarios/paper/static.ron")).unwrap().replace("hardware: \"paper\"", "hardware: \"nope\"");
    std::fs::write(home.path().join("nope.ron"), text).unwrap();
    let out = run(&["validate", "nope.ron"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("known: multirotor, paper") && err.contains("looked in the profiles built into ecoswarm"), "{err}");
    let out = run(&["--assets", home.path().to_str().unwrap(), "validate", "paper/static"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("known: none") && err.contains(&home.path().join("hardware").display().to_string()), "{err}");
}

#[test]
fn merge_refuses_a_missing_folder_a_missing_or_repeated_shard_and_allow_partial_marks_it() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, out) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("merged"));
    ok(sweep_into(&a, &["--shard", "0/2", "--quiet"]));
    let refused = |args: &[&Path], needle: &str| {
        let mut argv = vec!["merge".to_string(), out.display().to_string()];
        argv.extend(args.iter().map(|p| p.display().to_string()));
        let o = Command::new(bin()).args(&argv).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{argv:?}");
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(err.contains(needle), "{argv:?}: {err}");
        assert!(!out.exists(), "{argv:?} wrote {}", out.display());
    };
    refused(&[&a, &dir.path().join("nosuchdir")], "nosuchdir: no such folder");
    refused(&[&a], "4 of 8 runs are missing (1, 3, 5, 7); shards missing: 1/2");
    refused(&[&a, &a], "given twice");
    std::fs::create_dir_all(&b).unwrap();
    refused(&[&a, &b], "not a sweep folder");
    // A partial merge, written only when asked for, says so.
    let said = ok(Command::new(bin()).args(["merge", out.to_str().unwrap(), a.to_str().unwrap(), "--allow-partial"]).output().unwrap());
    assert!(said.contains("merged 4 of 8 runs") && said.contains("PARTIAL"), "{said}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("merge.json")).unwrap()).unwrap();
    assert_eq!(report["partial"], true);
    assert_eq!(report["missing_runs"], serde_json::json!([1, 3, 5, 7]));
    assert_eq!(report["missing_shards"], serde_json::json!([1]));
    assert_eq!(result_rows(&out), 4);
}

#[test]
fn sigint_stops_a_sweep_with_130_and_the_sweep_resumes_to_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let (stopped, whole) = (dir.path().join("stopped"), dir.path().join("whole"));
    let child = Command::new(bin())
        .args(["sweep", sweep_file().to_str().unwrap(), "--out", stopped.to_str().unwrap(), "--jobs", "1", "--shard", "0/2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let out = interrupt_when(child, Duration::from_secs(120), || result_rows(&stopped) >= 1);
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not done") && err.contains("resume"), "{err}");
    let kept = result_rows(&stopped);
    assert!((1..4).contains(&kept), "{kept} of 4 runs kept");
    let said = ok(sweep_into(&stopped, &["--shard", "0/2"]));
    assert!(said.contains(&format!("{} flown, {kept} already done", 4 - kept)), "{said}");
    ok(sweep_into(&whole, &["--shard", "0/2", "--quiet"]));
    assert_eq!(std::fs::read(stopped.join("results.csv")).unwrap(), std::fs::read(whole.join("results.csv")).unwrap());
    // A resume into a folder of another shard is refused.
    let o = sweep_into(&stopped, &["--shard", "1/2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not this sweep's"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn sigint_stops_reproduce_and_stress_between_ticks_keeping_what_finished() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("repro");
    let child = Command::new(bin())
        .current_dir(dir.path())
        .args(["reproduce", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Stopped during the first case: nothing finished, still well formed.
    let o = interrupt_when(child, Duration::from_millis(300), || false);
    assert_eq!(o.status.code(), Some(130));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("reproduce.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], false);
    assert!(json["not_done"].as_array().unwrap().iter().any(|c| c == "figure9"), "{json}");
    let stress = dir.path().join("stress");
    let child =
        Command::new(bin()).args(["stress", "--runs", "50", "--out", stress.to_str().unwrap()]).stdout(std::process::Stdio::piped()).spawn().unwrap();
    let o = interrupt_when(child, Duration::from_millis(2500), || false);
    assert_eq!(o.status.code(), Some(130));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(stress.join("stress.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], false);
    let done = json["fields_done"].as_u64().unwrap();
    assert!(done < 50);
    assert_eq!(json["rows"].as_array().unwrap().len() as u64, 3 * done, "only fields flown under every policy");
    assert_eq!(std::fs::read_dir(stress.join("fields")).map_or(0, |d| d.count()) as u64, done);
}

#[test]
fn a_rerun_into_an_old_folder_leaves_no_stale_file_and_a_foreign_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let scenario = common::scenario("scenarios/paper/static.ron");
    let run = |extra: &[&str]| ecoswarm_in(dir.path(), &[&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()], extra].concat());
    let said = ok(run(&["--replay", "--plots"]));
    assert!(said.contains("replay.html") && said.contains("energy.svg"), "the wrote line lists every file: {said}");
    let said = ok(run(&[]));
    assert!(said.contains("removed an earlier run's replay.html"), "{said}");
    let mut left: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["agents.csv", "agents_summary.csv", "events.jsonl", "summary.json"]);
    // A folder holding someone else's file is refused before anything is written.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let o = ecoswarm_in(dir.path(), &["run", scenario.to_str().unwrap(), "--out", foreign.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("notes.txt"));
    assert_eq!(std::fs::read_dir(&foreign).unwrap().count(), 1);
    ok(ecoswarm_in(dir.path(), &["run", scenario.to_str().unwrap(), "--out", foreign.to_str().unwrap(), "--force", "--quiet"]));
    assert!(foreign.join("notes.txt").is_file() && foreign.join("summary.json").is_file());
    // The default folder names the policy.
    ok(ecoswarm_in(dir.path(), &["run", scenario.to_str().unwrap(), "--quiet", "--policy", "always-on"]));
    assert!(dir.path().join("runs/paper-static-always-on/summary.json").is_file());
}

#[test]
fn a_big_run_prints_aggregates_and_keeps_per_agent_figures_in_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    // The deep tree, cut to 20 s: 1,365 agents.
    let text = std::fs::read_to_string(common::scenario("scenarios/scale/deep_tree.ron")).unwrap().replace("duration_s: 420.0", "duration_s: 20.0");
    let file = dir.path().join("deep.ron");
    std::fs::write(&file, text).unwrap();
    let said = ok(ecoswarm_in(dir.path(), &["run", file.to_str().unwrap(), "--out", "deep"]));
    assert!(said.lines().count() < 20, "{} lines", said.lines().count());
    assert!(said.contains("1365 agents: one line per swarm and role"), "{said}");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("deep/summary.json")).unwrap()).unwrap();
    assert!(summary.get("agents").is_none());
    assert_eq!(summary["agents_file"], "agents_summary.csv");
    let mut reader = csv::Reader::from_path(dir.path().join("deep/agents_summary.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 1365);
    assert_eq!(&rows[0][0], "1");
    assert_eq!(&rows[0][2], "leader");
    // The small static run keeps its agents in summary.json.
    let static_out = dir.path().join("static");
    ok(ecoswarm_in(
        dir.path(),
        &["run", common::scenario("scenarios/paper/static.ron").to_str().unwrap(), "--out", static_out.to_str().unwrap(), "--quiet"],
    ));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(static_out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["agents"].as_array().unwrap().len(), 3);
    assert!(summary.get("agents_file").is_none());
}

#[test]
fn every_scenario_and_profile_on_disk_is_bundled_as_it_is() {
    let mut on_disk = Vec::new();
    let mut stack = vec![common::scenario("scenarios")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "ron") {
                on_disk.push(p.strip_prefix(common::repo()).unwrap().to_path_buf());
            }
        }
    }
    on_disk.sort();
    let bundled: Vec<PathBuf> = ecoswarm::scenario::BUNDLED_SCENARIOS.iter().map(|(p, _)| PathBuf::from(p)).collect();
    let mut sorted = bundled.clone();
    sorted.sort();
    assert_eq!(sorted, on_disk, "scenario/bundled.rs lists every scenario file");
    for (path, text) in ecoswarm::scenario::BUNDLED_SCENARIOS {
        assert_eq!(std::fs::read_to_string(common::repo().join(path)).unwrap(), *text);
    }
    let profiles: Vec<String> = std::fs::read_dir(common::repo().join("assets/hardware"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().trim_end_matches(".ron").to_string())
        .collect();
    assert_eq!(ecoswarm::scenario::Assets::Bundled.known_profiles(), {
        let mut p = profiles;
        p.sort();
        p
    });
}

/// The ARGoS preset: every agent senses (always-on) on a 1 m grid, the report names it, and
/// the options it sets itself are refused beside it.
#[test]
fn the_argos_bench_preset_runs_every_sensor_on_a_one_metre_grid() {
    let dir = tempfile::tempdir().unwrap();
    let line = ok(ecoswarm_in(dir.path(), &["bench", "--compare-argos", "--followers", "48", "--ticks", "3"]));
    let report: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(report["preset"], "argos");
    assert_eq!(report["policy"], "always-on");
    assert_eq!(report["formation"], "grid");
    assert!(report["stage_ns"]["sense"].as_f64().unwrap() > 0.0);
    let plain: serde_json::Value = serde_json::from_str(ok(ecoswarm_in(dir.path(), &["bench", "--followers", "48", "--ticks", "3"])).trim()).unwrap();
    assert!(plain["preset"].is_null());
    assert_eq!(plain["avoidance"], "velocity-obstacles");
    // CPU time per stage, beside each stage's wall time: the same stages, and some CPU spent.
    let (wall, cpu) = (plain["stage_ns"].as_object().unwrap(), plain["stage_cpu_ns"].as_object().unwrap());
    assert_eq!(wall.keys().collect::<Vec<_>>(), cpu.keys().collect::<Vec<_>>());
    assert!(cpu.values().all(|v| v.as_f64().unwrap() >= 0.0));
    assert!(cpu["avoid"].as_f64().unwrap() > 0.0);
    let headings: serde_json::Value =
        serde_json::from_str(ok(ecoswarm_in(dir.path(), &["bench", "--followers", "48", "--ticks", "3", "--avoidance", "headings"])).trim()).unwrap();
    assert_eq!(headings["avoidance"], "headings");
    let unknown = ecoswarm_in(dir.path(), &["bench", "--avoidance", "potential-fields"]);
    assert_eq!(unknown.status.code(), Some(2), "{}", String::from_utf8_lossy(&unknown.stderr));
    let both = ecoswarm_in(dir.path(), &["bench", "--compare-argos", "--policy", "adaptive"]);
    assert_eq!(both.status.code(), Some(2), "{}", String::from_utf8_lossy(&both.stderr));
    assert!(String::from_utf8_lossy(&both.stderr).contains("--policy"));
}
