//! Wide formations in a static field (issue 14): with every obstacle in view of the leader, only
//! the leader senses, whatever the formation's width — the paper's claim for a V of three,
//! held for a V of nine and a line abreast of seven.

mod common;

use ecoswarm::prelude::*;
use ecoswarm::scenario::parse_scenario;

/// A field of six circles (3–6 m) across a 120 m wide lane, flown east at 1.5 m/s for 480 s.
fn field(formation: &str, agents: u32) -> LoadedScenario {
    let circles = [(260, 226, 5), (330, 282, 6), (420, 236, 4), (500, 268, 5), (600, 246, 6), (380, 300, 3)];
    let obstacles: Vec<String> = circles.iter().map(|(x, y, r)| format!("(shape: Circle(radius_m: {r}.0), at: (x: {x}.0, y: {y}.0))")).collect();
    let text = format!(
        r#"Scenario(
    name: "wide", seed: 2021, ticks_per_second: 10, duration_s: 480.0,
    arena: (width_m: 800.0, height_m: 500.0), hardware: "paper", policy: Adaptive,
    swarm: (formation: {formation}, agents: {agents}, start: (x: 100.0, y: 250.0, heading_deg: 0.0),
        cruise_speed_m_s: 1.5, max_speed_m_s: 2.25, max_turn_rate_deg_s: 20.0, safe_distance_m: 10.0, body_radius_m: 0.5),
    destination: [(t_s: 0.0, x: 740.0, y: 250.0)],
    obstacles: [{}],
)"#,
        obstacles.join(", ")
    );
    let scenario = parse_scenario(std::path::Path::new("wide.ron"), &text).expect("the field is valid");
    LoadedScenario { path: "wide.ron".into(), scenario, hardware: common::load_static().hardware }
}

fn assert_only_the_leader_senses(formation: &str, agents: u32) {
    let s = common::run(&field(formation, agents), Some(Policy::Adaptive)).summary();
    // The leader's LiDAR alone: 8 W for 480 s.
    let leader_only_mwh = 8.0 * 480.0 / 3.6;
    assert!(
        (s.energy_mwh.sensor - leader_only_mwh).abs() <= 0.5,
        "{formation} of {agents}: sensor energy {} mWh, the leader's alone {leader_only_mwh:.3}; sensor-on s {:?}",
        s.energy_mwh.sensor,
        s.agents.iter().map(|a| a.sensor_on_s).collect::<Vec<_>>()
    );
    assert_eq!(s.collisions, 0, "{formation} of {agents}");
    assert!(s.reached_destination, "{formation} of {agents}");
}

#[test]
fn in_a_static_field_a_v_of_nine_flies_on_the_leaders_sensor_alone() {
    assert_only_the_leader_senses("V(back_m: 12.0, lateral_m: 12.0)", 9);
}

#[test]
fn in_a_static_field_a_line_of_seven_flies_on_the_leaders_sensor_alone() {
    assert_only_the_leader_senses("Line(spacing_m: 12.0)", 7);
}
