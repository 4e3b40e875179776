//! The paper's static experiment (Fig. 5, Fig. 8) end to end.

mod common;

use ecoswarm::prelude::*;

#[test]
fn adaptive_static_reproduces_the_papers_1000_mwh_and_figure_5() {
    let loaded = common::load_static();
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let s = sim.summary();
    assert!(s.complete);
    assert_eq!(s.ticks, 4500);
    assert_eq!(s.collisions, 0);
    assert!(s.reached_destination, "leader ended {} m from the destination", s.leader_distance_to_destination_m);
    assert!((s.energy_mwh.sensor - 1000.0).abs() <= 0.5, "sensor energy {}", s.energy_mwh.sensor);
    // Followers never sense in a static world.
    for a in &s.agents[1..] {
        assert_eq!(a.sensor_on_s, 0.0, "agent {}", a.id);
        assert_eq!(a.high_conscious_s, 0.0, "agent {}", a.id);
    }
    // Agent 3 deviates offline (sensor off) around obstacle 1; agent 2 keeps its slot.
    let a2 = &s.agents[1];
    let a3 = &s.agents[2];
    assert!(a3.deviated && a3.max_deviation_m > 5.0, "agent 3: {a3:?}");
    assert!(!a2.deviated, "agent 2: {a2:?}");
    // Obstacle clearance: the swarm never comes closer than safe_dist / 2 minus a tick of motion.
    assert!(s.min_clearance_m.unwrap() > 4.5, "min clearance {:?}", s.min_clearance_m);
}

#[test]
fn agent_2_stays_within_a_metre_of_its_slot_past_the_obstacles_and_agent_3_avoids_offline() {
    let loaded = common::load_static();
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let out = sim.outputs().unwrap();
    let mut rdr = csv::Reader::from_reader(out.agents_csv.as_slice());
    let headers = rdr.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (t, agent, err, sensor) = (col("t_s"), col("agent"), col("slot_error_m"), col("sensor_on"));
    let mut worst_a2: f32 = 0.0;
    let mut worst_a3: f32 = 0.0;
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let time: f64 = rec[t].parse().unwrap();
        // Obstacles are passed before the destination moves at 230 s.
        if !(1.0..230.0).contains(&time) {
            continue;
        }
        match &rec[agent] {
            "2" => worst_a2 = worst_a2.max(rec[err].parse().unwrap()),
            "3" => {
                worst_a3 = worst_a3.max(rec[err].parse().unwrap());
                assert_eq!(&rec[sensor], "false", "agent 3 avoids with its sensor off");
            }
            _ => {}
        }
    }
    assert!(worst_a2 < 1.0, "agent 2 strayed {worst_a2} m from its slot");
    assert!(worst_a3 > 5.0, "agent 3 strayed only {worst_a3} m");
    // The event log shows the offline manoeuvre and the re-formation after the destination moves.
    let events = String::from_utf8(out.events_jsonl).unwrap();
    assert!(events.lines().any(|l| l.contains("\"avoidance_started\"") && l.contains("\"agent\":3") && l.contains("\"offline\":true")), "{events}");
    assert!(events.contains("\"destination_moved\""), "{events}");
    assert!(events.lines().any(|l| l.contains("\"deviation_ended\"") && l.contains("\"agent\":3")), "{events}");
}

#[test]
fn always_on_static_costs_the_papers_3000_mwh_without_collisions() {
    let loaded = common::load_static();
    let mut sim = common::run(&loaded, Some(Policy::AlwaysOn));
    let s = sim.summary();
    assert_eq!(s.policy, "always-on");
    assert_eq!(s.collisions, 0);
    assert!(s.reached_destination);
    assert!((s.energy_mwh.sensor - 3000.0).abs() <= 0.5, "sensor energy {}", s.energy_mwh.sensor);
    for a in &s.agents {
        assert_eq!(a.sensor_on_s, 450.0, "agent {}", a.id);
    }
    // Compute: Jetson 4.5 W for 450 s plus two Pis at 2.4 W for 450 s = 562.5 + 2 × 300 mWh.
    assert!((s.energy_mwh.compute - 1162.5).abs() < 1e-6, "compute {}", s.energy_mwh.compute);
}

#[test]
fn adaptive_followers_pay_idle_compute_and_listening_radio() {
    let loaded = common::load_static();
    let mut sim = common::run(&loaded, Some(Policy::Adaptive));
    let s = sim.summary();
    let f = &s.agents[1];
    // Raspberry Pi idle 1.4 W; XBee TX 0.71 W while sending its cross-check replies and a
    // neighbour beacon every tick (4,500), RX 0.182 W the rest of the 450 s.
    assert!((f.energy_mwh.compute - 175.0).abs() < 1e-6, "{f:?}");
    assert!(f.messages_sent > 4500 + 100 && f.messages_sent < 2 * 4500, "beacons, and replies only while the leader sees obstacles: {f:?}");
    let beacons_s = 4500.0 * (25.0 + 19.0) * 8.0 / 250_000.0;
    assert!(f.radio_tx_s > beacons_s, "{f:?}");
    let radio = (0.71 * f.radio_tx_s + 0.182 * (450.0 - f.radio_tx_s)) / 3.6;
    assert!((f.energy_mwh.radio - radio).abs() < 1e-9, "{f:?}");
    assert_eq!(f.messages_heard, 4500);
    // The leader transmits its broadcast and its beacon every tick; its radio costs more than
    // listening alone.
    let l = &s.agents[0];
    assert_eq!(l.messages_sent, 2 * 4500);
    assert!(l.energy_mwh.radio > 0.182 * 450.0 / 3.6);
    assert!(l.battery_left_pct < 100.0 && l.battery_left_pct > 90.0);
}

#[test]
fn leader_triggered_static_lands_near_the_papers_reference_1595_mwh() {
    let loaded = common::load_static();
    let mut sim = common::run(&loaded, Some(Policy::LeaderTriggered));
    let s = sim.summary();
    assert_eq!(s.collisions, 0);
    // Followers sense exactly while the leader's broadcast carries a detection.
    assert!(s.agents[1].sensor_on_s > 60.0 && s.agents[1].sensor_on_s < 300.0, "{:?}", s.agents[1]);
    let paper = 1595.0;
    assert!((s.energy_mwh.sensor - paper).abs() / paper < 0.10, "sensor energy {}", s.energy_mwh.sensor);
}
