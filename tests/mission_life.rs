//! Mission life (issue 16): batteries that run out, routes that loop, leadership that rotates by
//! a radio handshake, propulsion energy.

mod common;

use bevy_ecs::entity::Entity;
use ecoswarm::agent::{AgentId, Devices, Role};
use ecoswarm::cross_check::RepliesInFlight;
use ecoswarm::faults::Health;
use ecoswarm::mode::Mode;
use ecoswarm::prelude::*;
use ecoswarm::scenario::{Leadership, Until, UntilBatteryEmpty};
use ecoswarm::sensing::SensorState;

use common::small_battery;

fn events(out: &RunOutputs, kind: &str) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.events_jsonl)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["event"] == kind)
        .collect()
}

#[test]
fn an_empty_battery_lands_the_leader_and_its_swarm_elects_a_successor() {
    let loaded = small_battery();
    let mut sim = common::run(&loaded, None);
    let out = sim.outputs().unwrap();
    let summary = sim.summary();
    let empty = events(&out, "battery_empty");
    // The leader runs out first; each successor, drawing the leader role's power on what it has
    // left, runs out in turn.
    assert_eq!(empty.len(), 3, "{empty:?}");
    assert_eq!(empty[0]["agent"], 1);
    let t_empty = empty[0]["t_s"].as_f64().unwrap();
    assert!((90.0..115.0).contains(&t_empty), "{t_empty}");
    let leader = &summary.agents[0];
    assert_eq!(leader.battery_empty_s, Some(t_empty));
    assert!(leader.battery_left_pct == 0.0);
    // It drew the battery and no more than one tick beyond it, and nothing after it landed.
    let capacity = loaded.hardware.battery.capacity_mwh();
    assert!(leader.energy_mwh.total >= capacity && leader.energy_mwh.total < capacity + 13.3 * 0.1 / 3.6, "{:?}", leader.energy_mwh);
    for a in &summary.agents {
        let e = a.energy_mwh;
        assert!((e.sensor + e.compute + e.radio + e.propulsion - e.total).abs() < 1e-9, "{e:?}");
    }

    let took_over = common::mode_changes(&out.events_jsonl).into_iter().find(|(_, agent, to)| *agent != 1 && to == "leader");
    let (t_over, took_over_by, _) = took_over.expect("a successor was elected");
    assert!(t_over > t_empty && t_over < t_empty + 5.0, "elected {t_over} s after the battery ran out at {t_empty} s");
    assert_eq!(summary.mission.batteries_empty, 3);
    let successor_empty = empty.iter().find(|e| e["agent"].as_u64() == Some(u64::from(took_over_by))).expect("the successor ran out too");
    assert!(successor_empty["t_s"].as_f64().unwrap() > t_over);
    assert_eq!(summary.mission.ended_by, "duration");
    assert!(summary.complete);
    // The state of charge is in agents.csv: the leader's falls to 0 and stays there.
    let csv = String::from_utf8_lossy(&out.agents_csv);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "battery_pct").expect("a battery_pct column");
    let leader_last: f64 = csv.lines().rfind(|l| l.split(',').nth(1) == Some("1")).unwrap().split(',').nth(col).unwrap().parse().unwrap();
    assert_eq!(leader_last, 0.0);
}

#[test]
fn until_the_first_empty_battery_ends_the_mission_there() {
    let mut loaded = small_battery();
    loaded.scenario.until = Until::BatteryEmpty(UntilBatteryEmpty::First);
    let mut sim = common::run(&loaded, None);
    let summary = sim.summary();
    assert!(summary.complete && summary.mission.ended_by == "battery_empty", "{:?}", summary.mission);
    let first = summary.mission.first_battery_empty_s.unwrap();
    assert!((summary.duration_s - first).abs() < 0.15, "ended at {} s, the battery ran out at {first} s", summary.duration_s);
}

/// A patrol round three points; the leader comes back to the first and goes round again.
#[test]
fn a_patrol_loops() {
    let mut loaded = common::load_static();
    loaded.scenario.obstacles.clear();
    loaded.scenario.destination.clear();
    let p = |x: f32, y: f32| ecoswarm::scenario::Point { x, y };
    loaded.scenario.route = vec![p(140.0, 250.0), p(140.0, 330.0), p(40.0, 250.0)];
    loaded.scenario.route_loops = true;
    loaded.scenario.duration_s = 700.0;
    let mut sim = common::run(&loaded, None);
    let out = sim.outputs().unwrap();
    let moved: Vec<(f64, f64)> = events(&out, "destination_moved").iter().map(|e| (e["x_m"].as_f64().unwrap(), e["y_m"].as_f64().unwrap())).collect();
    assert!(moved.len() >= 4, "{moved:?}");
    assert_eq!(moved[0], (140.0, 330.0));
    assert_eq!(moved[1], (40.0, 250.0));
    assert_eq!(moved[2], (140.0, 250.0), "after the last point, the first again");
    assert_eq!(moved[3], (140.0, 330.0));
    assert_eq!(sim.summary().collisions, 0);
}

/// The endurance patrol shortened, with a rotating leadership and `loss` on every message.
fn rotating(loss: f32, every_s: f64) -> LoadedScenario {
    let mut loaded = common::load_path("scenarios/endurance/patrol_v3.ron");
    loaded.scenario.until = Until::Duration;
    loaded.scenario.duration_s = 1200.0;
    loaded.scenario.leadership = Leadership::RotateEvery(every_s);
    loaded.scenario.radio.loss_probability = loss;
    loaded
}

/// Steps `loaded` to its end, asserting after every tick that each swarm has a leader that is
/// up and sensing, and that no reply on its way to be checked is a leader's (one that took the
/// lead withdraws its own).
fn run_checking_a_sensing_leader(loaded: &LoadedScenario) -> Simulation {
    let mut sim = Simulation::new(loaded, None, None);
    let total = sim.total_ticks();
    let mut ticks_with_replies = 0;
    for tick in 0..total {
        sim.step();
        let world = &mut sim.world;
        let senders: Vec<Entity> = world.resource::<RepliesInFlight>().iter().map(|(from, _)| *from).collect();
        ticks_with_replies += usize::from(!senders.is_empty());
        for from in senders {
            assert_eq!(world.get::<Mode>(from).map(|m| m.role()), Some(Role::Follower), "tick {tick}: a reply in flight from a leader");
        }
        let mut q = world.query::<(&AgentId, &Mode, &Health, &Devices)>();
        let leaders: Vec<(AgentId, ecoswarm::agent::Devices)> =
            q.iter(world).filter(|(_, mode, health, _)| mode.role() == Role::Leader && !health.is_lost()).map(|(id, _, _, d)| (*id, *d)).collect();
        let sensing = leaders.iter().any(|(_, d)| world.get::<SensorState>(d.sensor).is_some_and(|s| s.on));
        assert!(sensing, "tick {tick}: no sensing leader among {leaders:?}");
    }
    assert!(ticks_with_replies > 0, "no reply was ever in flight");
    sim
}

#[test]
fn a_handover_under_30_per_cent_loss_completes_or_falls_back_and_never_leaves_the_swarm_without_a_sensing_leader() {
    let loaded = rotating(0.3, 60.0);
    let mut sim = run_checking_a_sensing_leader(&loaded);
    let out = sim.outputs().unwrap();
    let summary = sim.summary();
    let handed = events(&out, "leadership_handed_over");
    assert!(summary.mission.handovers >= 3, "{:?}", summary.mission);
    assert_eq!(handed.len() as u64, summary.mission.handovers);
    assert_eq!(events(&out, "handover_failed").len() as u64, summary.mission.handovers_failed);
    // The role goes round: the first handover is to a follower, and the one who led first
    // leads again later or follows.
    assert_ne!(handed[0]["agent"], 1);
    assert_eq!(handed[0]["from"], 1);
    assert_eq!(summary.collisions, 0);
    // Every handover moved the sensing to the new leader: the old leader's sensor went off
    // after the new one's went on.
    let switches = common::sensor_switches(&out.events_jsonl);
    for h in &handed {
        let (t, to, from) = (h["t_s"].as_f64().unwrap(), h["agent"].as_u64().unwrap() as u32, h["from"].as_u64().unwrap() as u32);
        let on = switches.iter().rfind(|s| s.1 == to && s.2 && s.0 <= t);
        let off = switches.iter().find(|s| s.1 == from && !s.2 && s.0 >= t);
        assert!(on.is_some() && off.is_some(), "handover at {t} s from {from} to {to}: on {on:?}, off {off:?}");
    }
}

#[test]
fn a_handover_on_a_link_that_loses_most_messages_fails_and_the_leader_leads_on() {
    // Followers hear their leader often enough to follow (and be offered the lead), but a
    // handshake of three messages, each tried five times, rarely gets through.
    let loaded = rotating(0.85, 30.0);
    let mut sim = run_checking_a_sensing_leader(&loaded);
    let summary = sim.summary();
    assert!(summary.mission.handovers_failed >= 1, "{:?}", summary.mission);
}

#[test]
fn rotation_is_the_same_bytes_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::scenario("scenarios/endurance/patrol_v3.ron"))
        .unwrap()
        .replace("duration_s: 86400.0", "duration_s: 300.0")
        .replace("until: BatteryEmpty(First)", "until: Duration")
        .replace("leadership: Fixed", "leadership: RotateEvery(40.0)")
        .replace("hardware: \"paper\",", "hardware: \"paper\",\n    radio: (loss_probability: 0.2),");
    let path = dir.path().join("rotating.ron");
    std::fs::write(&path, text).unwrap();
    let run = |threads: &str| {
        let out = dir.path().join(threads);
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
            .env("ECOSWARM_PARALLEL_MIN_ITEMS", "1")
            .args(["run", path.to_str().unwrap(), "--quiet", "--threads", threads, "--out", out.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(status.success());
        ["summary.json", "agents.csv", "events.jsonl"].iter().flat_map(|f| std::fs::read(out.join(f)).unwrap()).collect::<Vec<u8>>()
    };
    let (one, two) = (run("1"), run("2"));
    assert!(String::from_utf8_lossy(&one).contains("leadership_handed_over"), "the run hands over");
    assert!(one == two, "outputs differ between 1 and 2 threads");
}

#[test]
fn propulsion_counts_the_power_of_the_speed_flown() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(common::scenario("scenarios/paper/static.ron")).unwrap().replace("hardware: \"paper\"", "hardware: \"multirotor\"");
    let path = dir.path().join("static_multirotor.ron");
    std::fs::write(&path, text).unwrap();
    let loaded = load(&path, &common::assets()).unwrap();
    let mut sim = common::run(&loaded, None);
    let summary = sim.summary();
    let model = loaded.hardware.propulsion.as_ref().expect("the multirotor profile has propulsion").model();
    let leader = &summary.agents[0];
    // The leader flies at its cruise speed nearly all the mission: about P(1.5 m/s) × 450 s.
    let cruise = model.power_w(1.5) * 450.0 / 3.6;
    assert!((leader.energy_mwh.propulsion - cruise).abs() < 0.03 * cruise, "{} vs {cruise}", leader.energy_mwh.propulsion);
    assert!(leader.energy_mwh.propulsion > 10.0 * leader.energy_mwh.sensor);
    assert!((summary.energy_mwh.total - summary.agents.iter().map(|a| a.energy_mwh.total).sum::<f64>()).abs() < 1e-6);
}

/// The endurance experiment on the patrol with a battery that lasts a fixed leader about 2000 s:
/// rotation lengthens mission life about as the model line says (N agents sharing the leader's
/// load), on any number of jobs.
#[test]
fn rotation_lengthens_mission_life_as_the_model_line_says() {
    let mut loaded = common::load_path("scenarios/endurance/patrol_v3.ron");
    loaded.hardware.battery.capacity_mah = 12.7 * 2000.0 / 3.6 / loaded.hardware.battery.voltage_v;
    let rules = [Leadership::Fixed, Leadership::RotateBelowRelative(5.0)];
    let report = ecoswarm::experiments::endurance(&loaded, &rules, &[Policy::Adaptive], false, 2, ecoswarm::experiments::Stop::never());
    assert!(report.complete && report.rows.len() == 2, "{:?}", report.not_done);
    let (fixed, rotating) = (&report.rows[0], &report.rows[1]);
    assert_eq!((fixed.leadership.as_str(), rotating.leadership.as_str()), ("Fixed", "RotateBelowRelative(5)"));
    let fixed_life = fixed.first_empty_s.unwrap();
    assert!((1950.0..2050.0).contains(&fixed_life), "{fixed_life}");
    assert!(rotating.handovers >= 3 && rotating.collisions == 0, "{rotating:?}");
    let model = &report.models[0];
    assert!(model.measured_ratio > 1.8, "{model:?}");
    assert!(model.difference_pct.abs() < 10.0, "{model:?}");
    let again = ecoswarm::experiments::endurance(&loaded, &rules, &[Policy::Adaptive], false, 1, ecoswarm::experiments::Stop::never());
    assert_eq!(serde_json::to_string(&again).unwrap(), serde_json::to_string(&report).unwrap(), "rows do not depend on jobs");
}
