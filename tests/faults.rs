//! Faults: leader loss and election, GPS drift caught by the cross-check, a failed sensor.

mod common;

use ecoswarm::prelude::*;
use ecoswarm::scenario::FaultSpec;

#[test]
fn a_lost_leader_is_replaced_within_the_timeout_and_the_swarm_reaches_the_destination() {
    let mut loaded = common::load_static();
    loaded.scenario.faults.push(FaultSpec::AgentLoss { agent: 1, at_s: 100.0 });
    let timeout = f64::from(loaded.scenario.mode.timeout_s);
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let summary = sim.summary();
    let out = sim.outputs().unwrap();
    let elected: Vec<(f64, u32, String)> = common::mode_changes(&out.events_jsonl).into_iter().filter(|m| m.2 == "leader").collect();
    assert_eq!(elected.len(), 1, "one election: {elected:?}");
    let (t, agent, _) = &elected[0];
    assert!(*t > 100.0 && *t <= 100.0 + timeout + 1e-6, "elected at {t} s, loss at 100 s, timeout {timeout} s");
    // Agents 2 and 3 have spent the same energy (nobody sensed): the tie goes to the lowest id.
    assert_eq!(*agent, 2);
    assert_eq!(summary.final_leader, 2);
    assert!(summary.reached_destination, "{summary:?}");
    assert_eq!(summary.collisions, 0);
    // Agent 3 follows agent 2 again after the election: it heard it for the rest of the mission.
    let follower = &summary.agents[2];
    assert!(follower.messages_heard > 4400 - 40, "{follower:?}");
}

/// The first `dynamic_set` event with reason `mismatch` for `agent` in an events.jsonl text.
fn first_mismatch_of(events: &str, agent: u32) -> Option<serde_json::Value> {
    events
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["event"] == "dynamic_set" && v["reason"] == "mismatch" && v["agent"] == agent)
}

#[test]
fn gps_drift_is_caught_by_the_cross_check_and_turns_the_sensor_on() {
    // From 60 s (obstacle 1 is in the leader's view) agent 3's own position drifts north at
    // 0.2 m/s: 0.5 m (threshold_c) after 2.5 s; the edges it reports leave the obstacle's angular
    // extent (threshold_a, 1°) a little sooner.
    let mut loaded = common::load_static();
    loaded.scenario.faults.push(FaultSpec::GpsDrift { agent: 3, from_s: 60.0, drift_x_m_s: 0.0, drift_y_m_s: 0.2 });
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let out = sim.outputs().unwrap();
    let events = String::from_utf8_lossy(&out.events_jsonl).to_string();
    let first_mismatch = first_mismatch_of(&events, 3).expect("agent 3's drift is flagged")["t_s"].as_f64().unwrap();
    assert!((61.0..=62.6).contains(&first_mismatch), "flagged at {first_mismatch} s");
    let on = common::sensor_switches(&out.events_jsonl).into_iter().find(|s| s.1 == 3 && s.2).expect("agent 3 turns its sensor on");
    assert!(on.0 >= first_mismatch && on.0 <= first_mismatch + 0.2, "sensor on at {} s, flagged at {first_mismatch} s", on.0);
    // Agent 2 has no drift and is never flagged.
    assert!(!events.lines().any(|l| l.contains("\"mismatch\"") && l.contains("\"agent\":2,")));
}

#[test]
fn gps_drift_with_nothing_in_view_is_caught_by_the_beacon_check() {
    // From 5 s, long before the leader sees anything (no reply carries edges to compare), agent
    // 3's own position drifts north at 0.2 m/s: its beacons, which its leader ranges, are
    // 0.5 m (threshold_c) off after 2.5 s. It senses for itself from then on.
    let mut loaded = common::load_static();
    loaded.scenario.faults.push(FaultSpec::GpsDrift { agent: 3, from_s: 5.0, drift_x_m_s: 0.0, drift_y_m_s: 0.2 });
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let summary = sim.summary();
    let out = sim.outputs().unwrap();
    let events = String::from_utf8_lossy(&out.events_jsonl).to_string();
    let first = first_mismatch_of(&events, 3).expect("agent 3's drift is flagged");
    let t = first["t_s"].as_f64().unwrap();
    assert!((7.5..=7.7).contains(&t), "flagged at {t} s");
    let dc = first["delta_c_m"].as_f64().unwrap();
    assert!(dc > 0.5 && dc < 0.55, "Δc {dc} m is the position error just past the threshold");
    let on = common::sensor_switches(&out.events_jsonl).into_iter().find(|s| s.1 == 3 && s.2).expect("agent 3 turns its sensor on");
    assert!(on.0 >= t && on.0 <= t + 0.2, "sensor on at {} s, flagged at {t} s", on.0);
    assert!(!events.lines().any(|l| l.contains("\"mismatch\"") && l.contains("\"agent\":2,")));
    assert_eq!(summary.collisions, 0);
}

#[test]
fn a_failed_sensor_never_turns_on() {
    let mut loaded = common::load_paper("dynamic_s1.ron");
    let healthy = common::run(&loaded, Some(Policy::Adaptive)).summary();
    assert!(healthy.agents[2].sensor_on_s > 10.0, "agent 3 senses in S1: {:?}", healthy.agents[2]);
    loaded.scenario.faults.push(FaultSpec::SensorFailure { agent: 3, from_s: 0.0, to_s: 450.0 });
    let failed = common::run(&loaded, Some(Policy::Adaptive)).summary();
    assert_eq!(failed.agents[2].sensor_on_s, 0.0, "{:?}", failed.agents[2]);
    assert_eq!(failed.agents[2].energy_mwh.sensor, 0.0);
}

#[test]
fn a_leaders_sensor_comes_back_when_its_failure_ends() {
    let mut loaded = common::load_static();
    loaded.scenario.faults.push(FaultSpec::SensorFailure { agent: 1, from_s: 100.0, to_s: 150.0 });
    let summary = common::run(&loaded, Some(Policy::Adaptive)).summary();
    // 450 s less the 50 s of failure, to the tick.
    assert!((summary.agents[0].sensor_on_s - 400.0).abs() <= 0.1 + 1e-9, "{:?}", summary.agents[0]);
}

#[test]
fn burst_loss_in_s1_loses_messages_in_bursts_and_nobody_collides() {
    // Bad for 10 ticks on average (bad_to_good 0.1), entered every 100 ticks on average: about
    // 9% of the time bad, every message lost while bad.
    let mut loaded = common::load_paper("dynamic_s1.ron");
    loaded.scenario.radio.burst = Some(ecoswarm::scenario::BurstSpec { good_to_bad: 0.01, bad_to_good: 0.1, loss_good: 0.0, loss_bad: 1.0 });
    let summary = common::run(&loaded, Some(Policy::Adaptive)).summary();
    assert_eq!(summary.collisions, 0, "{summary:?}");
    for a in &summary.agents[1..] {
        let rate = a.messages_lost as f64 / (a.messages_lost + a.messages_heard) as f64;
        assert!((0.04..0.16).contains(&rate), "agent {}: loss rate {rate}", a.id);
    }
}

#[test]
fn thirty_percent_loss_with_jitter_in_s1_has_no_collisions() {
    let mut loaded = common::load_paper("dynamic_s1.ron");
    loaded.scenario.radio.loss_probability = 0.3;
    loaded.scenario.radio.hop_latency_s = 0.1;
    loaded.scenario.radio.hop_jitter_s = 0.3;
    let summary = common::run(&loaded, Some(Policy::Adaptive)).summary();
    assert_eq!(summary.collisions, 0, "{summary:?}");
    // The jitter shows in the age of what followers hear: 0.1 s to 0.4 s, 0.25 s on average.
    let heard = &summary.latency_by_depth[0];
    assert!((heard.max_s - 0.4).abs() < 1e-6 && heard.mean_s > 0.2 && heard.mean_s < 0.3, "{heard:?}");
}

#[test]
fn an_airtime_limit_drops_replies_that_do_not_fit_and_counts_them() {
    // 0.2 ms of each 100 ms tick: a broadcast with three detections (120 B, two frames: 4.45 ms
    // at 250 kbit/s) never fits, so the leader sends nothing and followers fly on their own.
    let mut loaded = common::load_static();
    loaded.scenario.radio.max_airtime_fraction = 0.002;
    // Neighbour beacons off: this is about the leader's broadcasts and the replies.
    loaded.scenario.radio.beacon_period_s = 0.0;
    loaded.scenario.duration_s = 30.0;
    let summary = common::run(&loaded, Some(Policy::Adaptive)).summary();
    let leader = &summary.agents[0];
    assert_eq!(leader.messages_sent, 0, "{leader:?}");
    assert_eq!(leader.messages_dropped, 300, "every tick's broadcast dropped: {leader:?}");
    // A budget that fits one broadcast a tick: nothing dropped.
    loaded.scenario.radio.max_airtime_fraction = 0.05;
    let summary = common::run(&loaded, Some(Policy::Adaptive)).summary();
    assert!(summary.agents.iter().all(|a| a.messages_dropped == 0), "{:?}", summary.agents);
}

#[test]
fn an_obstacle_that_appears_on_agent_3s_path_is_avoided() {
    // A 6 m box appears at 200 s, 80 m ahead of the leader and on agent 3's course, in the
    // leader's view; before that nobody has a reason to leave its slot there.
    let mut loaded = common::load_static();
    loaded.scenario.obstacles.push(ecoswarm::scenario::ObstacleSpec {
        name: Some("sudden".into()),
        shape: ecoswarm::scenario::ShapeSpec::Rectangle { width_m: 6.0, height_m: 6.0 },
        at: ecoswarm::scenario::PoseSpec { x: 420.0, y: 232.0, heading_deg: 0.0 },
        path: vec![],
        appears_s: Some(200.0),
    });
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let summary = sim.summary();
    assert_eq!(summary.collisions, 0, "{summary:?}");
    let out = sim.outputs().unwrap();
    let events = String::from_utf8_lossy(&out.events_jsonl).to_string();
    let avoided = events.lines().filter(|l| l.contains("avoidance_started")).map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap());
    let t = |v: &serde_json::Value| v["t_s"].as_f64().unwrap();
    assert!(avoided.clone().any(|v| v["agent"] == 3 && t(&v) > 200.0), "agent 3 avoids the new obstacle after it appears");
    // Without it, agent 3 makes no manoeuvre after 200 s.
    loaded.scenario.obstacles.pop();
    let quiet = common::run(&loaded, Some(Policy::Adaptive)).outputs().unwrap();
    let later = String::from_utf8_lossy(&quiet.events_jsonl)
        .lines()
        .filter(|l| l.contains("avoidance_started"))
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .any(|v| v["agent"] == 3 && t(&v) > 200.0);
    assert!(!later);
}

#[test]
fn the_stress_table_has_every_field_under_every_policy_and_is_reproducible() {
    let base = common::load_static();
    let report = ecoswarm::experiments::stress(&base, 3, 5, ecoswarm::experiments::Stop::never(), |_| {});
    assert_eq!(report.rows.len(), 9);
    for t in &report.totals {
        assert_eq!(t.runs, 3);
    }
    let always = report.totals.iter().find(|t| t.policy == "always-on").unwrap();
    let adaptive = report.totals.iter().find(|t| t.policy == "adaptive").unwrap();
    // Three sensors on for 450 s at 8 W.
    assert!((always.mean_sensor_mwh - 3000.0).abs() < 1e-6, "{always:?}");
    assert_eq!(always.danger_sensor_off_s, 0.0);
    assert!(adaptive.mean_sensor_mwh < 0.6 * always.mean_sensor_mwh, "{adaptive:?}");
    // The same seed draws the same fields and gives the same figures.
    let again = ecoswarm::experiments::stress(&base, 3, 5, ecoswarm::experiments::Stop::never(), |_| {});
    assert_eq!(serde_json::to_string(&report).unwrap(), serde_json::to_string(&again).unwrap());
    let (a, _) = ecoswarm::experiments::random_field(&base, 5, 1);
    let (b, _) = ecoswarm::experiments::random_field(&base, 6, 1);
    assert_ne!(format!("{:?}", a.scenario.obstacles), format!("{:?}", b.scenario.obstacles));
}

#[test]
fn a_follower_senses_where_no_leader_has_seen_and_avoids_the_box_hidden_there() {
    // Stress field 34 of seed 3 as the stress test drew it before its fields were made feasible
    // by construction (kept in tests/fields/): static boxes and discs only, 30% message loss, no
    // other faults. Trusting the translated map, a follower meets an obstacle with its sensor off;
    // sensing where the leader's sweeps never reached, none does. (Field 3 of seed 2 showed this
    // until the unseen back of an obstacle was cast from the sensor that saw it, not from each
    // follower.)
    let mut field = common::load_path("tests/fields/stress-3-34.ron");
    let s = &field.scenario;
    assert!(s.obstacles.iter().all(|o| o.path.is_empty()) && s.radio.burst.is_none() && s.faults.is_empty(), "{s:?}");
    let careful = common::run(&field, Some(Policy::Adaptive)).summary();
    assert_eq!(careful.collisions, 0, "{careful:?}");
    assert!(careful.agents[2].sensor_on_s > 0.0 && careful.energy_mwh.sensor < 1500.0, "{:?}", careful.energy_mwh);
    field.scenario.mode.sense_unseen_path = false;
    let trusting = common::run(&field, Some(Policy::Adaptive)).summary();
    assert!(trusting.collisions >= 1, "the paper's scheme meets the hidden box: {trusting:?}");
}
