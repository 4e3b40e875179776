//! `ecoswarm stress`: seeded random obstacle fields (static and moving) with random fault mixes,
//! each flown under every policy, to find where adaptive sensing is less safe than always-on.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{Stop, run_unless_stopped};
use crate::policy::Policy;
use crate::scenario::{BurstSpec, FaultSpec, LoadedScenario, ObstacleSpec, PoseSpec, ShapeSpec, Waypoint, validate};

/// What one field holds.
#[derive(Debug, Clone, Serialize)]
pub struct FieldInfo {
    pub run: u32,
    pub static_obstacles: usize,
    pub moving_obstacles: usize,
    pub loss_probability: f32,
    pub burst: bool,
    /// A follower's GPS drifts (m/s), if any.
    pub gps_drift_m_s: f32,
}

/// One field under one policy (a `stress.csv` row: the field's columns, then the run's).
#[derive(Debug, Clone, Serialize)]
pub struct StressRow {
    pub run: u32,
    pub static_obstacles: usize,
    pub moving_obstacles: usize,
    pub loss_probability: f32,
    pub burst: bool,
    pub gps_drift_m_s: f32,
    pub policy: &'static str,
    pub collisions: u64,
    pub near_misses: u64,
    pub danger_sensor_off_s: f64,
    pub sensor_mwh: f64,
    pub total_mwh: f64,
    pub reached_destination: bool,
}

/// Totals per policy.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyTotals {
    pub policy: &'static str,
    pub runs: usize,
    pub collisions: u64,
    pub runs_with_collisions: usize,
    pub near_misses: u64,
    pub danger_sensor_off_s: f64,
    pub mean_sensor_mwh: f64,
}

/// The whole table.
#[derive(Debug, Clone, Serialize)]
pub struct StressReport {
    pub seed: u64,
    /// False if it was stopped: only the fields flown under every policy are in the tables.
    pub complete: bool,
    pub fields_planned: u32,
    pub fields_done: u32,
    pub totals: Vec<PolicyTotals>,
    /// Fields where always-on had no collision and adaptive had some.
    pub adaptive_worse_on: Vec<u32>,
    pub rows: Vec<StressRow>,
    /// Each field's scenario, by run.
    #[serde(skip)]
    pub fields: Vec<crate::scenario::Scenario>,
}

pub const POLICIES: [Policy; 3] = [Policy::AlwaysOn, Policy::LeaderTriggered, Policy::Adaptive];

/// A random field and fault mix on `base` (the paper's static scenario): 3 to 6 static
/// obstacles in the corridor the swarm flies, 0 to 2 boxes crossing it at 0.5 to 2 m/s, and a
/// loss rate, a burst channel or a GPS drift. Redrawn until the scenario is valid and feasible
/// by construction (`leaves_room`), so that a collision always means a defect.
pub fn random_field(base: &LoadedScenario, seed: u64, run: u32) -> (LoadedScenario, FieldInfo) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (u64::from(run) << 32) ^ 0x5EED_F1E1D);
    loop {
        let mut l = base.clone();
        let s = &mut l.scenario;
        s.name = format!("stress-{seed}-{run}");
        s.seed = seed.wrapping_add(u64::from(run));
        s.obstacles.clear();
        let statics = rng.random_range(3..=6usize);
        for k in 0..statics {
            let shape = if rng.random_bool(0.5) {
                ShapeSpec::Circle { radius_m: rng.random_range(4.0..10.0) }
            } else {
                ShapeSpec::Rectangle { width_m: rng.random_range(6.0..30.0), height_m: rng.random_range(6.0..30.0) }
            };
            let at = PoseSpec { x: rng.random_range(120.0..560.0), y: rng.random_range(180.0..320.0), heading_deg: rng.random_range(0.0..90.0) };
            s.obstacles.push(ObstacleSpec { name: Some(format!("static-{k}")), shape, at, path: vec![], appears_s: None });
        }
        let movers = rng.random_range(0..=2usize);
        for k in 0..movers {
            let x = rng.random_range(150.0..550.0f32);
            let speed = rng.random_range(0.5..2.0f32);
            let start = rng.random_range(20.0..250.0f64);
            let (y0, y1) = if rng.random_bool(0.5) { (120.0, 380.0) } else { (380.0, 120.0) };
            let path = vec![
                Waypoint { t_s: 0.0, x, y: y0 },
                Waypoint { t_s: start, x, y: y0 },
                Waypoint { t_s: start + f64::from(260.0 / speed), x, y: y1 },
            ];
            let at = PoseSpec { x, y: y0, heading_deg: 0.0 };
            s.obstacles.push(ObstacleSpec {
                name: Some(format!("moving-{k}")),
                shape: ShapeSpec::Rectangle { width_m: 6.0, height_m: 6.0 },
                at,
                path,
                appears_s: None,
            });
        }
        s.radio.loss_probability = [0.0, 0.1, 0.3][rng.random_range(0..3usize)];
        let burst = rng.random_bool(0.25);
        s.radio.burst = burst.then_some(BurstSpec { good_to_bad: 0.02, bad_to_good: 0.2, loss_good: 0.0, loss_bad: 1.0 });
        let drift = if rng.random_bool(0.25) { rng.random_range(0.05..0.2f32) } else { 0.0 };
        s.faults.clear();
        if drift > 0.0 {
            let agent = rng.random_range(2..=s.swarm.agents.max(2));
            s.faults.push(FaultSpec::GpsDrift { agent, from_s: rng.random_range(50.0..200.0), drift_x_m_s: 0.0, drift_y_m_s: drift });
        }
        if validate(s).is_ok() && leaves_room(s) {
            let info = FieldInfo {
                run,
                static_obstacles: statics,
                moving_obstacles: movers,
                loss_probability: s.radio.loss_probability,
                burst,
                gps_drift_m_s: drift,
            };
            return (l, info);
        }
    }
}

/// The free width the swarm needs to pass between two obstacles, m: its formation's extent across
/// its heading plus `safe_distance` (half of it on each side).
pub fn passage_width_m(s: &crate::scenario::Scenario) -> f32 {
    let slots = crate::formation::slot_positions(&s.swarm.formation, s.swarm.agents.saturating_sub(1) as usize);
    let (lo, hi) = slots.iter().fold((0.0f32, 0.0f32), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    hi - lo + s.swarm.safe_distance_m
}

/// Whether every two static obstacles (as their circumscribed circles) leave the passage width
/// between them, and every mover's lane passes at least half of it from every static obstacle,
/// so that the whole formation can always pass between obstacles and wait for a mover clear of
/// the rest.
pub fn leaves_room(s: &crate::scenario::Scenario) -> bool {
    let need = passage_width_m(s);
    let circle = |o: &ObstacleSpec| {
        let r = match o.shape {
            ShapeSpec::Circle { radius_m } => radius_m,
            ShapeSpec::Rectangle { width_m, height_m } => 0.5 * width_m.hypot(height_m),
            ShapeSpec::Polygon { ref points } => points.iter().map(|p| p.x.hypot(p.y)).fold(0.0, f32::max),
        };
        (glam::Vec2::new(o.at.x, o.at.y), r)
    };
    let statics: Vec<(glam::Vec2, f32)> = s.obstacles.iter().filter(|o| o.path.is_empty()).map(circle).collect();
    let apart = statics.iter().enumerate().all(|(i, a)| statics[i + 1..].iter().all(|b| a.0.distance(b.0) - a.1 - b.1 >= need));
    let lanes_clear = s.obstacles.iter().filter(|o| !o.path.is_empty()).all(|m| {
        let half = circle(m).1;
        statics.iter().all(|(c, r)| (c.x - m.at.x).abs() - r - half >= 0.5 * need)
    });
    apart && lanes_clear
}

/// `runs` fields from `seed`, each under every policy. A `stop` ends it between ticks; a field
/// not flown under every policy is left out of every table.
pub fn stress(base: &LoadedScenario, runs: u32, seed: u64, stop: Stop, mut progress: impl FnMut(u32)) -> StressReport {
    let mut rows = Vec::new();
    let mut fields = Vec::new();
    'fields: for run in 0..runs {
        progress(run);
        let (field, info) = random_field(base, seed, run);
        let mut flown = Vec::with_capacity(POLICIES.len());
        for policy in POLICIES {
            let Some(s) = run_unless_stopped(&field, policy, stop) else { break 'fields };
            flown.push(StressRow {
                run: info.run,
                static_obstacles: info.static_obstacles,
                moving_obstacles: info.moving_obstacles,
                loss_probability: info.loss_probability,
                burst: info.burst,
                gps_drift_m_s: info.gps_drift_m_s,
                policy: policy.name(),
                collisions: s.collisions,
                near_misses: s.near_misses,
                danger_sensor_off_s: s.danger_sensor_off_s,
                sensor_mwh: s.energy_mwh.sensor,
                total_mwh: s.energy_mwh.total,
                reached_destination: s.reached_destination,
            });
        }
        rows.extend(flown);
        fields.push(field.scenario);
    }
    let done = fields.len() as u32;
    let totals = POLICIES
        .iter()
        .map(|p| {
            let mine: Vec<&StressRow> = rows.iter().filter(|r| r.policy == p.name()).collect();
            PolicyTotals {
                policy: p.name(),
                runs: mine.len(),
                collisions: mine.iter().map(|r| r.collisions).sum(),
                runs_with_collisions: mine.iter().filter(|r| r.collisions > 0).count(),
                near_misses: mine.iter().map(|r| r.near_misses).sum(),
                danger_sensor_off_s: mine.iter().map(|r| r.danger_sensor_off_s).sum(),
                mean_sensor_mwh: mine.iter().map(|r| r.sensor_mwh).sum::<f64>() / mine.len().max(1) as f64,
            }
        })
        .collect();
    let collided = |run: u32, policy: Policy| rows.iter().any(|r| r.run == run && r.policy == policy.name() && r.collisions > 0);
    let adaptive_worse_on = (0..done).filter(|&run| !collided(run, Policy::AlwaysOn) && collided(run, Policy::Adaptive)).collect();
    StressReport { seed, complete: done == runs, fields_planned: runs, fields_done: done, totals, adaptive_worse_on, rows, fields }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(obstacles: Vec<ObstacleSpec>) -> crate::scenario::Scenario {
        let text = include_str!("../../scenarios/paper/static.ron");
        let mut s = crate::scenario::parse_scenario(std::path::Path::new("static.ron"), text).unwrap();
        s.obstacles = obstacles;
        s
    }

    fn circle(x: f32, y: f32, r: f32, moving: bool) -> ObstacleSpec {
        let path = if moving { vec![Waypoint { t_s: 0.0, x, y }, Waypoint { t_s: 100.0, x, y: y + 100.0 }] } else { vec![] };
        ObstacleSpec { name: None, shape: ShapeSpec::Circle { radius_m: r }, at: PoseSpec { x, y, heading_deg: 0.0 }, path, appears_s: None }
    }

    /// The paper's V of three (20 m lateral) needs 40 m + safe_distance 10 m = 50 m between
    /// obstacles; a mover's lane half of that from every static obstacle.
    #[test]
    fn fields_leave_the_formation_room_to_pass() {
        let s = field(vec![]);
        assert_eq!(passage_width_m(&s), 50.0);
        assert!(leaves_room(&field(vec![circle(200.0, 200.0, 5.0, false), circle(200.0, 260.0, 5.0, false)])), "50 m of free gap");
        assert!(!leaves_room(&field(vec![circle(200.0, 200.0, 5.0, false), circle(200.0, 259.0, 5.0, false)])), "49 m");
        assert!(leaves_room(&field(vec![circle(200.0, 200.0, 5.0, false), circle(235.0, 100.0, 5.0, true)])), "lane 25 m off");
        assert!(!leaves_room(&field(vec![circle(200.0, 200.0, 5.0, false), circle(234.0, 100.0, 5.0, true)])), "lane 24 m off");
    }
}
