//! The endurance experiment (issue 16): one patrol flown under each leadership rule and each
//! sensing policy until its batteries run out; mission life to the first empty battery (and,
//! asked for, to the loss of the whole swarm), handovers, energy by component, and the model
//! line rotation should follow.

use serde::Serialize;

use super::Stop;
use crate::policy::Policy;
use crate::scenario::{Leadership, LoadedScenario, Until, UntilBatteryEmpty};
use crate::sim::{RunEnd, Simulation};

/// One run's figures.
#[derive(Debug, Clone, Serialize)]
pub struct EnduranceRow {
    pub scenario: String,
    pub leadership: String,
    pub policy: &'static str,
    /// Whether the hardware profile counts propulsion.
    pub propulsion: bool,
    /// Mission life to the first empty battery, s.
    pub first_empty_s: Option<f64>,
    /// Mission life to the last agent's empty battery (null unless flown to the loss of the
    /// swarm, `until: all`), s.
    pub swarm_lost_s: Option<f64>,
    pub handovers: u64,
    pub handovers_failed: u64,
    /// How long the run flew, s (to its `until`).
    pub duration_s: f64,
    pub sensor_mwh: f64,
    pub compute_mwh: f64,
    pub radio_mwh: f64,
    pub propulsion_mwh: f64,
    pub total_mwh: f64,
    /// Sensor energy as a share of all energy drawn, %.
    pub sensor_share_pct: f64,
    pub collisions: u64,
    /// Each agent's battery left at the end, per cent, in id order.
    pub battery_left_pct: Vec<f64>,
}

/// What rotation should give against fixed leadership: with N agents sharing the leader's load,
/// life tends to total energy over total power, N·C / (P_leader + (N − 1)·P_follower), against
/// C / P_leader for a fixed leader. The powers are those of the fixed run (W).
#[derive(Debug, Clone, Serialize)]
pub struct RotationModel {
    pub policy: &'static str,
    pub leadership: String,
    pub agents: u32,
    pub leader_w: f64,
    pub follower_w: f64,
    pub fixed_life_s: f64,
    pub rotating_life_s: f64,
    pub measured_ratio: f64,
    pub model_ratio: f64,
    /// `measured / model − 1`, %.
    pub difference_pct: f64,
}

/// What adaptive sensing saves against always-on under one leadership rule, in mean power (the
/// runs last different times): of all power, and of sensor power. With propulsion counted, the
/// first is the figure a drone engineer asks for.
#[derive(Debug, Clone, Serialize)]
pub struct Saving {
    pub leadership: String,
    /// `1 − adaptive mean power / always-on mean power`, all components, %.
    pub total_saved_pct: f64,
    /// The same for the sensors alone, %.
    pub sensor_saved_pct: f64,
    /// Mission life to the first empty battery, adaptive against always-on: `adaptive /
    /// always-on − 1`, %.
    pub life_gained_pct: Option<f64>,
    /// The same to the loss of the swarm (flown `--to-the-end`), %.
    pub swarm_life_gained_pct: Option<f64>,
}

/// The experiment's rows and model lines, and whether every run asked for was flown.
#[derive(Debug, Clone, Serialize)]
pub struct EnduranceReport {
    pub complete: bool,
    /// Runs not flown (stopped), as `leadership/policy`.
    pub not_done: Vec<String>,
    pub rows: Vec<EnduranceRow>,
    pub models: Vec<RotationModel>,
    pub savings: Vec<Saving>,
    /// (leadership, time s, battery left % by agent) of the adaptive runs, one sample every
    /// recorded tick, for the battery picture.
    #[serde(skip)]
    pub battery_traces: Vec<(String, Vec<(f64, Vec<f32>)>)>,
}

/// A rule's name as the scenario writes it.
pub fn leadership_name(l: Leadership) -> String {
    match l {
        Leadership::Fixed => "Fixed".into(),
        Leadership::RotateBelow(p) => format!("RotateBelow({p})"),
        Leadership::RotateEvery(s) => format!("RotateEvery({s})"),
        Leadership::RotateBelowRelative(p) => format!("RotateBelowRelative({p})"),
    }
}

/// The leadership rules flown by default: the paper's, and each rotating rule once.
pub const DEFAULT_LEADERSHIPS: [Leadership; 4] =
    [Leadership::Fixed, Leadership::RotateBelow(90.0), Leadership::RotateEvery(600.0), Leadership::RotateBelowRelative(5.0)];

/// Flies `base` under every rule of `leaderships` and policy of `policies`, each until its first
/// battery is empty (`to_the_end`: until every battery is), on up to `jobs` threads. Runs are
/// independent and each is deterministic, so the rows do not depend on `jobs`.
pub fn endurance(
    base: &LoadedScenario,
    leaderships: &[Leadership],
    policies: &[Policy],
    to_the_end: bool,
    jobs: usize,
    stop: Stop,
) -> EnduranceReport {
    let plans: Vec<(Leadership, Policy)> = leaderships.iter().flat_map(|&l| policies.iter().map(move |&p| (l, p))).collect();
    // The longest first (rotating rules fly longer than a fixed leader), so that the last run
    // to end does not start late; the rows keep the plan's order.
    let mut order: Vec<usize> = (0..plans.len()).collect();
    order.sort_by_key(|&k| plans[k].0 == Leadership::Fixed);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<(usize, EnduranceRow, Vec<(f64, Vec<f32>)>)>> = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, plans.len().max(1)) {
            scope.spawn(|| {
                while let Some(&k) = order.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) {
                    let (leadership, policy) = plans[k];
                    if let Some((row, trace)) = fly(base, leadership, policy, to_the_end, stop) {
                        results.lock().expect("no run panics while holding the lock").push((k, row, trace));
                    }
                }
            });
        }
    });
    let mut results = results.into_inner().expect("the runs ended");
    results.sort_by_key(|r| r.0);
    let done: Vec<usize> = results.iter().map(|r| r.0).collect();
    let not_done =
        (0..plans.len()).filter(|k| !done.contains(k)).map(|k| format!("{}/{}", leadership_name(plans[k].0), plans[k].1.name())).collect::<Vec<_>>();
    let battery_traces = results.iter().filter(|r| r.1.policy == Policy::Adaptive.name()).map(|r| (r.1.leadership.clone(), r.2.clone())).collect();
    let rows: Vec<EnduranceRow> = results.into_iter().map(|r| r.1).collect();
    let models = models(&rows, base.scenario.agent_count() as u32, base.hardware.battery.capacity_mwh());
    let savings = savings(&rows);
    EnduranceReport { complete: not_done.is_empty(), not_done, rows, models, savings, battery_traces }
}

/// One run; `None` if stopped.
fn fly(base: &LoadedScenario, leadership: Leadership, policy: Policy, to_the_end: bool, stop: Stop) -> Option<(EnduranceRow, Vec<(f64, Vec<f32>)>)> {
    let mut loaded = base.clone();
    loaded.scenario.leadership = leadership;
    loaded.scenario.until = Until::BatteryEmpty(if to_the_end { UntilBatteryEmpty::All } else { UntilBatteryEmpty::First });
    let mut sim = Simulation::new(&loaded, Some(policy), None);
    let mut trace: Vec<(f64, Vec<f32>)> = Vec::new();
    let end = sim
        .run_streaming(
            |_| stop.requested(),
            |rows| {
                if let Some(first) = rows.first() {
                    trace.push((first.t_s, rows.iter().map(|r| r.battery_pct).collect()));
                }
                Ok(())
            },
        )
        .ok()?;
    if end == RunEnd::Interrupted {
        return None;
    }
    let s = sim.summary();
    let e = s.energy_mwh;
    let row = EnduranceRow {
        scenario: s.scenario.clone(),
        leadership: leadership_name(leadership),
        policy: policy.name(),
        propulsion: loaded.hardware.propulsion.is_some(),
        first_empty_s: s.mission.first_battery_empty_s,
        swarm_lost_s: (to_the_end && s.mission.ended_by == "battery_empty").then_some(s.duration_s),
        handovers: s.mission.handovers,
        handovers_failed: s.mission.handovers_failed,
        duration_s: s.duration_s,
        sensor_mwh: e.sensor,
        compute_mwh: e.compute,
        radio_mwh: e.radio,
        propulsion_mwh: e.propulsion,
        total_mwh: e.total,
        sensor_share_pct: if e.total > 0.0 { 100.0 * e.sensor / e.total } else { 0.0 },
        collisions: s.collisions,
        battery_left_pct: s.agents.iter().map(|a| a.battery_left_pct).collect(),
    };
    Some((row, trace))
}

/// The model line of each rotating run against the fixed run of its policy.
fn models(rows: &[EnduranceRow], agents: u32, capacity_mwh: f64) -> Vec<RotationModel> {
    let mut out = Vec::new();
    for fixed in rows.iter().filter(|r| r.leadership == "Fixed") {
        let Some(life) = fixed.first_empty_s else { continue };
        // The fixed leader drew its whole battery in `life`; the followers drew the rest.
        let leader_w = capacity_mwh * 3.6 / life;
        let follower_w = if agents > 1 { (fixed.total_mwh - capacity_mwh).max(0.0) * 3.6 / life / f64::from(agents - 1) } else { 0.0 };
        let model_ratio = f64::from(agents) * leader_w / (leader_w + f64::from(agents.saturating_sub(1)) * follower_w);
        for rotating in rows.iter().filter(|r| r.policy == fixed.policy && r.leadership != "Fixed") {
            let Some(rotating_life) = rotating.first_empty_s else { continue };
            let measured_ratio = rotating_life / life;
            out.push(RotationModel {
                policy: fixed.policy,
                leadership: rotating.leadership.clone(),
                agents,
                leader_w,
                follower_w,
                fixed_life_s: life,
                rotating_life_s: rotating_life,
                measured_ratio,
                model_ratio,
                difference_pct: 100.0 * (measured_ratio / model_ratio - 1.0),
            });
        }
    }
    out
}

/// Adaptive against always-on under each rule flown with both.
fn savings(rows: &[EnduranceRow]) -> Vec<Saving> {
    let gained = |a: Option<f64>, b: Option<f64>| a.zip(b).filter(|(_, b)| *b > 0.0).map(|(a, b)| 100.0 * (a / b - 1.0));
    rows.iter()
        .filter(|r| r.policy == Policy::AlwaysOn.name())
        .filter_map(|always| {
            let adaptive = rows.iter().find(|r| r.policy == Policy::Adaptive.name() && r.leadership == always.leadership)?;
            // Of mean power: energy over each run's own length.
            let share = |a: f64, b: f64| {
                let (a, b) = (a / adaptive.duration_s.max(1e-9), b / always.duration_s.max(1e-9));
                if b > 0.0 { 100.0 * (1.0 - a / b) } else { 0.0 }
            };
            Some(Saving {
                leadership: always.leadership.clone(),
                total_saved_pct: share(adaptive.total_mwh, always.total_mwh),
                sensor_saved_pct: share(adaptive.sensor_mwh, always.sensor_mwh),
                life_gained_pct: gained(adaptive.first_empty_s, always.first_empty_s),
                swarm_life_gained_pct: gained(adaptive.swarm_lost_s, always.swarm_lost_s),
            })
        })
        .collect()
}
