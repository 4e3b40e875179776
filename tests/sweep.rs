//! Sweeps: one row per run, resumable, and shards that merge into the unsharded table.

mod common;

use std::path::Path;
use std::process::Command;

fn ecoswarm(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_ecoswarm")).args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn sweep(out: &Path, extra: &[&str]) -> String {
    let file = common::scenario("scenarios/sweeps/loss_policy.ron");
    let mut args = vec!["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    ecoswarm(&args)
}

#[test]
fn eight_runs_give_eight_rows_and_a_rerun_flies_only_the_missing_one() {
    let dir = tempfile::tempdir().unwrap();
    let said = sweep(dir.path(), &[]);
    assert!(said.contains("8 flown, 0 already done"), "{said}");
    let results = dir.path().join("results.csv");
    let full = std::fs::read_to_string(&results).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    assert_eq!(lines.len(), 1 + 8, "{full}");
    assert!(lines[1..].iter().enumerate().all(|(k, l)| l.starts_with(&format!("{k},"))), "rows in run order");
    // One column per swept parameter (a swept policy is the policy column), and what each run
    // was: the hash of the scenario it flew and the ecoswarm version.
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[..3], ["run", "radio.loss_probability", "seed"], "{}", lines[0]);
    assert_eq!(header[header.len() - 2..], ["scenario_hash", "ecoswarm_version"]);
    let cells = |k: usize| lines[k].split(',').collect::<Vec<_>>();
    let version = env!("CARGO_PKG_VERSION");
    assert!((1..=8).all(|k| cells(k)[header.len() - 1] == version), "{full}");
    // Runs 0 and 4 differ only in the policy: the same scenario flown; runs 0 and 1 in the seed.
    let hash = |k: usize| cells(k)[header.len() - 2].to_string();
    assert_eq!(hash(1), hash(5));
    assert_ne!(hash(1), hash(2));
    assert_eq!((cells(1)[1], cells(1)[2], cells(1)[3]), ("0", "1", "adaptive"));
    assert_eq!((cells(8)[1], cells(8)[2], cells(8)[3]), ("0.3", "2", "always-on"));
    // The two policies' sensor energy: always-on is every sensor for 450 s.
    assert!(lines.iter().filter(|l| l.contains(",always-on,")).all(|l| l.contains(",3000,") || l.contains(",3000.0,")), "{full}");
    // Drop run 5 and sweep again: only it is flown, and the table is as before.
    let without: String = lines.iter().filter(|l| !l.starts_with("5,")).map(|l| format!("{l}\n")).collect();
    std::fs::write(&results, without).unwrap();
    let said = sweep(dir.path(), &[]);
    assert!(said.contains("1 flown, 7 already done"), "{said}");
    assert_eq!(std::fs::read_to_string(&results).unwrap(), full);
    // A third time, nothing is flown.
    assert!(sweep(dir.path(), &[]).contains("0 flown, 8 already done"));
}

#[test]
fn two_shards_merged_equal_the_unsharded_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let (all, a, b, merged) = (dir.path().join("all"), dir.path().join("a"), dir.path().join("b"), dir.path().join("merged"));
    sweep(&all, &["--jobs", "1"]);
    assert!(sweep(&a, &["--shard", "0/2", "--jobs", "2"]).contains("4 runs in this shard of 8"));
    assert!(sweep(&b, &["--shard", "1/2"]).contains("4 runs in this shard of 8"));
    ecoswarm(&["merge", merged.to_str().unwrap(), a.to_str().unwrap(), b.to_str().unwrap()]);
    let unsharded = std::fs::read(all.join("results.csv")).unwrap();
    assert_eq!(std::fs::read(merged.join("results.csv")).unwrap(), unsharded);
}

#[test]
fn keep_runs_keeps_each_runs_own_outputs_and_they_agree_with_its_row() {
    let dir = tempfile::tempdir().unwrap();
    sweep(dir.path(), &["--keep-runs"]);
    let results = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    for (k, line) in results.lines().skip(1).enumerate() {
        let run = dir.path().join("runs").join(k.to_string());
        for file in ["summary.json", "agents.csv", "events.jsonl", "agents_summary.csv"] {
            assert!(run.join(file).is_file(), "{}", run.join(file).display());
        }
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(summary["policy"], cells[3]);
        assert_eq!(summary["seed"].to_string(), cells[2]);
        let sensor: f64 = cells[7].parse().unwrap();
        assert!((summary["energy_mwh"]["sensor"].as_f64().unwrap() - sensor).abs() < 1e-3, "{line}");
    }
}

#[test]
fn merge_refuses_shards_of_another_sweep_file_or_version() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    sweep(&a, &["--shard", "0/2"]);
    // The same sweep with one value changed is another sweep.
    let other = dir.path().join("other.ron");
    let text = std::fs::read_to_string(common::scenario("scenarios/sweeps/loss_policy.ron")).unwrap();
    std::fs::write(&other, text.replace("[0.0, 0.3]", "[0.0, 0.4]").replace("../paper/", &format!("{}/scenarios/paper/", common::repo().display())))
        .unwrap();
    ecoswarm(&["sweep", other.to_str().unwrap(), "--out", b.to_str().unwrap(), "--shard", "1/2"]);
    // A refused merge exits 2 with its reason and writes nothing.
    let refused = |second: &Path| {
        let out = Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
            .args(["merge", dir.path().join("m").to_str().unwrap(), a.to_str().unwrap(), second.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(!dir.path().join("m").join("results.csv").exists());
        err
    };
    let err = refused(&b);
    assert!(err.contains("is another sweep than"), "{err}");
    // A shard of the same sweep made by another ecoswarm version.
    let c = dir.path().join("c");
    sweep(&c, &["--shard", "1/2"]);
    let manifest = std::fs::read_to_string(c.join("sweep.json")).unwrap();
    let version = format!("\"ecoswarm_version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(manifest.contains(&version), "{manifest}");
    std::fs::write(c.join("sweep.json"), manifest.replace(&version, "\"ecoswarm_version\": \"0.0.1\"")).unwrap();
    let err = refused(&c);
    assert!(err.contains("of ecoswarm 0.0.1 is another sweep than"), "{err}");
}

#[test]
fn a_random_sample_is_seeded_and_a_bad_parameter_names_itself() {
    let spec = ecoswarm::sweep::load_sweep(&common::scenario("scenarios/sweeps/random_speed_depth.ron")).unwrap();
    let plan = ecoswarm::sweep::plan(&spec);
    assert_eq!(plan.len(), 12);
    assert_eq!(plan, ecoswarm::sweep::plan(&spec), "the same seed draws the same runs");
    let speeds: Vec<String> = plan.iter().map(|r| r.values[0].1.to_string()).collect();
    assert!(speeds.iter().collect::<std::collections::BTreeSet<_>>().len() > 6, "{speeds:?}");
    let base = common::load_static();
    let bad = ecoswarm::sweep::RunPlan { run: 0, values: vec![("radio.los_probability".into(), ecoswarm::sweep::SweepValue::Float(0.1))] };
    let e = ecoswarm::sweep::apply(&base, &bad).unwrap_err();
    assert!(e.contains("radio.los_probability"), "{e}");
}

#[test]
fn a_parameter_path_reaches_into_lists_as_errors_name_them() {
    let base = common::load_path("scenarios/scale/two_swarms.ron");
    let run = |path: &str, v: ecoswarm::sweep::SweepValue| {
        ecoswarm::sweep::apply(&base, &ecoswarm::sweep::RunPlan { run: 0, values: vec![(path.into(), v)] })
    };
    let (loaded, _) = run("more_swarms[0].agents", ecoswarm::sweep::SweepValue::Int(5)).unwrap();
    assert_eq!(loaded.scenario.more_swarms[0].agents, 5);
    let (loaded, _) = run("obstacles[1].at.x", ecoswarm::sweep::SweepValue::Float(500.0)).unwrap();
    assert_eq!(loaded.scenario.obstacles[1].at.x, 500.0);
    let e = run("more_swarms[3].agents", ecoswarm::sweep::SweepValue::Int(5)).unwrap_err();
    assert!(e.contains("more_swarms has 1 entries, not 4"), "{e}");
    let e = run("swarm[0].agents", ecoswarm::sweep::SweepValue::Int(5)).unwrap_err();
    assert!(e.contains("swarm is not a list"), "{e}");
    // Validated like a file.
    let e = run("more_swarms[0].agents", ecoswarm::sweep::SweepValue::Int(0)).map(|_| ()).unwrap_err();
    assert!(e.contains("more_swarms[0].agents: must be at least 1"), "{e}");
}
