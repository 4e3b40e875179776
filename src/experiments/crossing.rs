//! The crossing suite (`scenarios/crossing/`): for a V of three, a V of five and a line of
//! three, one mover per follower that meets it in its own lane — crossing from the follower's
//! left or right, head-on, or along the lane (overtaken when slower than the swarm, then it stops
//! 40 m behind its follower; overtaking when faster) — at 0.5, 1.0, 1.5 and 2.0 m/s. Each follower meets its mover at its own point,
//! 120 m further on than the last, so the encounters do not overlap. `suite` writes the files;
//! `fly_suite` flies them under every policy.

use serde::Serialize;

use super::{POLICIES, Stop};
use crate::formation::{FormationSpec, slot_positions};
use crate::scenario::{LoadedScenario, Scenario};
use crate::sim::{RunEnd, Simulation};

/// How a mover meets its follower.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Approach {
    /// From the follower's left (north), crossing its lane southward.
    Left,
    /// From its right, crossing northward.
    Right,
    /// Along its lane toward it.
    HeadOn,
    /// Along its lane in its direction.
    Along,
}

impl Approach {
    pub const ALL: [Approach; 4] = [Approach::Left, Approach::Right, Approach::HeadOn, Approach::Along];

    pub fn name(self) -> &'static str {
        match self {
            Approach::Left => "left",
            Approach::Right => "right",
            Approach::HeadOn => "head-on",
            Approach::Along => "along",
        }
    }

    /// Unit direction of the mover's motion (the swarm flies +x).
    fn direction(self) -> glam::Vec2 {
        match self {
            Approach::Left => glam::Vec2::NEG_Y,
            Approach::Right => glam::Vec2::Y,
            Approach::HeadOn => glam::Vec2::NEG_X,
            Approach::Along => glam::Vec2::X,
        }
    }
}

/// Mover speeds, m/s.
pub const SPEEDS: [f32; 4] = [0.5, 1.0, 1.5, 2.0];

/// The suite's formations: (file name part, formation, agents).
pub fn formations() -> [(&'static str, FormationSpec, u32); 3] {
    [
        ("v3", FormationSpec::V { back_m: 20.0, lateral_m: 20.0 }, 3),
        ("v5", FormationSpec::V { back_m: 20.0, lateral_m: 20.0 }, 5),
        ("line3", FormationSpec::Line { spacing_m: 20.0 }, 3),
    ]
}

const CRUISE_M_S: f32 = 1.5;
const START: (f32, f32) = (100.0, 1000.0);
/// The first follower meets its mover this far from the start, the next 120 m further, m.
const FIRST_MEETING_M: f32 = 200.0;
const MEETING_GAP_M: f32 = 120.0;
/// A mover the swarm overtakes stops when its follower is this far ahead of it, m.
const OVERTAKEN_BY_M: f32 = 40.0;

/// One case's scenario file, or `None` for a mover along the lane at the swarm's own speed
/// (it would never meet its follower).
pub fn case(name: &str, formation: &FormationSpec, agents: u32, approach: Approach, speed: f32) -> Option<String> {
    if approach == Approach::Along && (speed - CRUISE_M_S).abs() < 1e-6 {
        return None;
    }
    let followers = agents as usize - 1;
    let slots = slot_positions(formation, followers);
    let last_meeting = START.0 + FIRST_MEETING_M + MEETING_GAP_M * (followers as f32 - 1.0);
    // The mission at cruise speed, and a quarter more for the manoeuvres.
    let duration_s = ((last_meeting + 200.0 - START.0) / CRUISE_M_S * 1.25 / 10.0).ceil() * 10.0;
    let mut movers = Vec::new();
    for (k, slot) in slots.iter().enumerate() {
        let lane = START.1 + slot.y;
        let meet = glam::Vec2::new(START.0 + FIRST_MEETING_M + MEETING_GAP_M * k as f32, lane);
        // The follower's slot passes the meeting point at t_meet (it keeps its slot at cruise).
        let t_meet = (meet.x - (START.0 + slot.x)) / CRUISE_M_S;
        let at = |t: f32| meet + approach.direction() * speed * (t - t_meet);
        let from = at(0.0);
        // A mover the swarm overtakes stops once its follower is `OVERTAKEN_BY_M` ahead of it;
        // flying on, it would reach the swarm again hovering at the destination, a second
        // encounter the case is not about.
        let stop_s = (approach == Approach::Along && speed < CRUISE_M_S).then(|| t_meet + OVERTAKEN_BY_M / (CRUISE_M_S - speed));
        let mut path = vec![(0.0, from)];
        match stop_s.filter(|&t| t < duration_s) {
            Some(t) => path.extend([(t, at(t)), (duration_s, at(t))]),
            None => path.push((duration_s, at(duration_s))),
        }
        let path: Vec<String> = path.iter().map(|(t, p)| format!("(t_s: {t:.1}, x: {:.1}, y: {:.1})", p.x, p.y)).collect();
        movers.push(format!(
            "        (name: \"mover-{}\", shape: Circle(radius_m: 3.0), at: (x: {:.1}, y: {:.1}),\n            path: [{}]),",
            k + 2,
            from.x,
            from.y,
            path.join(", ")
        ));
    }
    let formation_text = match formation {
        FormationSpec::V { back_m, lateral_m } => format!("V(back_m: {back_m:.1}, lateral_m: {lateral_m:.1})"),
        FormationSpec::Line { spacing_m } => format!("Line(spacing_m: {spacing_m:.1})"),
        FormationSpec::Grid { spacing_m, columns } => format!("Grid(spacing_m: {spacing_m:.1}, columns: {columns})"),
        FormationSpec::Tree { branching, spacing_m } => format!("Tree(branching: {branching}, spacing_m: {spacing_m:.1})"),
    };
    Some(format!(
        "// Crossing suite: {agents} agents in {formation_text}, eastbound at {CRUISE_M_S} m/s; a mover of radius 3 m for each\n\
         // follower meets it in its lane ({}, {speed} m/s), each at its own point 120 m past the last.\n\
         Scenario(\n    name: \"{name}\",\n    seed: 7,\n    ticks_per_second: 10,\n    duration_s: {duration_s:.1},\n    arena: (width_m: 3000.0, height_m: 2000.0),\n    hardware: \"paper\",\n    policy: Adaptive,\n    swarm: (\n        formation: {formation_text},\n        agents: {agents},\n        start: (x: {:.1}, y: {:.1}, heading_deg: 0.0),\n        cruise_speed_m_s: {CRUISE_M_S},\n        max_speed_m_s: 2.25,\n        max_turn_rate_deg_s: 20.0,\n        safe_distance_m: 10.0,\n        body_radius_m: 0.5,\n    ),\n    destination: [(t_s: 0.0, x: {:.1}, y: {:.1})],\n    obstacles: [\n{}\n    ],\n    output: (record_every_ticks: 10),\n)\n",
        approach.name(),
        START.0,
        START.1,
        last_meeting + 200.0,
        START.1,
        movers.join("\n")
    ))
}

/// Every case of the suite: (file name without `.ron`, scenario text), in formation, approach
/// and speed order.
pub fn suite() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (form_name, formation, agents) in formations() {
        for approach in Approach::ALL {
            for speed in SPEEDS {
                let name = format!("{form_name}-{}-{speed:.1}", approach.name());
                if let Some(text) = case(&name, &formation, agents, approach, speed) {
                    out.push((name, text));
                }
            }
        }
    }
    out
}

/// One case under one policy (a `crossing.csv` row).
#[derive(Debug, Clone, Serialize)]
pub struct CrossingRow {
    pub case: String,
    pub policy: &'static str,
    pub collisions: u64,
    /// Closest approach of any agent centre to a mover's surface, m.
    pub min_clearance_m: Option<f32>,
    /// Largest distance of a follower from its slot during avoidance, m.
    pub max_follower_deviation_m: f32,
    /// Followers whose sensor is still on at the end (adaptive: each should have turned it off).
    pub followers_sensing_at_end: u32,
    pub reached_destination: bool,
}

/// Flies every case under every policy; stops between runs on `stop` (the rows so far are kept).
pub fn fly_suite(cases: &[(String, LoadedScenario)], stop: Stop, mut progress: impl FnMut(usize)) -> Vec<CrossingRow> {
    let mut rows = Vec::new();
    for (k, (name, loaded)) in cases.iter().enumerate() {
        progress(k);
        for policy in POLICIES {
            let mut sim = Simulation::new(loaded, Some(policy), None);
            if stop.requested() || sim.run_until(|_| stop.requested()) == RunEnd::Interrupted {
                return rows;
            }
            let ended_on = followers_sensing(&mut sim);
            let s = sim.summary();
            let followers = s.agents.iter().filter(|a| a.role == "follower");
            rows.push(CrossingRow {
                case: name.clone(),
                policy: policy.name(),
                collisions: s.collisions,
                min_clearance_m: s.min_clearance_m,
                max_follower_deviation_m: followers.map(|a| a.max_deviation_m).fold(0.0, f32::max),
                followers_sensing_at_end: ended_on,
                reached_destination: s.reached_destination,
            });
        }
    }
    rows
}

/// Followers whose sensor is on at the end of `sim`.
fn followers_sensing(sim: &mut Simulation) -> u32 {
    let mut agents = sim.world.query::<(&crate::mode::Mode, &crate::agent::Devices)>();
    let sensors: Vec<bevy_ecs::entity::Entity> =
        agents.iter(&sim.world).filter(|(mode, _)| mode.role() == crate::agent::Role::Follower).map(|(_, d)| d.sensor).collect();
    sensors.iter().filter(|e| sim.world.get::<crate::sensing::SensorState>(**e).is_some_and(|s| s.on)).count() as u32
}

/// Parses one suite file (bundled or written by `suite`) against `hardware`.
pub fn load_case(name: &str, text: &str, hardware: &crate::scenario::HardwareProfile) -> Result<LoadedScenario, crate::scenario::ScenarioError> {
    let path = std::path::PathBuf::from(format!("scenarios/crossing/{name}.ron"));
    let scenario: Scenario = crate::scenario::parse_scenario(&path, text)?;
    Ok(LoadedScenario { path, scenario, hardware: hardware.clone() })
}
