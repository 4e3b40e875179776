//! `ecoswarm bench`: the static paper world with many followers, timed stage by stage.
//! Timing lives here, in the binary, never in the simulation.

use std::path::Path;
use std::time::{Duration, Instant};

use ecoswarm::prelude::*;
use ecoswarm::scenario::FormationSpec;
use ecoswarm::schedule::SimSystems;
use serde::Serialize;

/// What to run.
pub struct BenchArgs {
    pub followers: u32,
    pub formation: String,
    pub ticks: u64,
    pub policy: Policy,
    pub rays: Option<u32>,
}

/// The JSON line printed.
#[derive(Serialize)]
pub struct BenchReport {
    pub followers: u32,
    pub formation: String,
    pub policy: &'static str,
    pub ticks: u64,
    /// Threads the simulation ran on (it is single-threaded).
    pub threads: u32,
    pub wall_s: f64,
    pub follower_steps_per_s: f64,
    pub ns_per_follower_step: f64,
    pub peak_rss_bytes: u64,
    pub bytes_per_follower: f64,
    pub spawn_s: f64,
    /// ns per follower-step spent in each stage.
    pub stage_ns: std::collections::BTreeMap<String, f64>,
}

/// Parses `tree:4`, `line`, `v`, `grid`.
pub fn formation(name: &str, followers: u32) -> Result<FormationSpec, String> {
    let spacing_m = 5.0;
    match name.split_once(':') {
        Some(("tree", b)) => {
            b.parse().map(|branching| FormationSpec::Tree { branching, spacing_m }).map_err(|_| format!("bad branching in {name:?}"))
        }
        None if name == "line" => Ok(FormationSpec::Line { spacing_m }),
        None if name == "v" => Ok(FormationSpec::V { back_m: spacing_m, lateral_m: spacing_m }),
        None if name == "grid" => Ok(FormationSpec::Grid { spacing_m, columns: (f64::from(followers).sqrt().ceil() as u32).max(1) }),
        _ => Err(format!("unknown formation {name:?} (tree:B, line, v, grid)")),
    }
}

fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|kb| kb.parse::<u64>().ok()))
        .map_or(0, |kb| kb * 1024)
}

fn stage_name(s: SimSystems) -> &'static str {
    match s {
        SimSystems::Script => "script",
        SimSystems::Sense => "sense",
        SimSystems::Broadcast => "broadcast",
        SimSystems::Translate => "translate",
        SimSystems::CrossCheck => "cross_check",
        SimSystems::Adapt => "adapt",
        SimSystems::Avoid => "avoid",
        SimSystems::Move => "move",
        SimSystems::Account => "account",
        SimSystems::Record => "record",
    }
}

/// Builds the world, runs `ticks` ticks stage by stage and reports.
pub fn run(args: &BenchArgs, scenarios: &Path, assets: &Path) -> Result<BenchReport, String> {
    let mut loaded = load(&scenarios.join("static.ron"), assets).map_err(|e| e.to_string())?;
    let s = &mut loaded.scenario;
    s.name = format!("bench-{}-{}", args.formation, args.followers);
    s.swarm.agents = args.followers + 1;
    s.swarm.formation = formation(&args.formation, args.followers)?;
    // The formation starts 100 m from the plane's south-west corner, nobody ahead of the
    // leader; the paper's obstacles keep their places relative to the leader's path, moved
    // 100 m closer so that the leader sees obstacle 1 (then 60 m ahead) from the first tick and
    // every follower has detections to translate.
    let slots = ecoswarm::formation::slot_positions(&s.swarm.formation, args.followers as usize);
    let behind = slots.iter().map(|p| -p.x).fold(0.0f32, f32::max);
    let across = slots.iter().map(|p| p.y.abs()).fold(0.0f32, f32::max);
    let (x0, y0) = (s.swarm.start.x, s.swarm.start.y);
    s.swarm.start.x = 100.0 + behind;
    s.swarm.start.y = 100.0 + across;
    let shift = glam::Vec2::new(s.swarm.start.x - x0 - 100.0, s.swarm.start.y - y0);
    for w in &mut s.destination {
        w.x += shift.x;
        w.y += shift.y;
    }
    for o in &mut s.obstacles {
        o.at.x += shift.x;
        o.at.y += shift.y;
    }
    s.arena.width_m = s.destination.iter().map(|w| w.x).fold(s.swarm.start.x, f32::max) + 500.0;
    s.arena.height_m = 2.0 * (s.swarm.start.y) + 500.0;
    ecoswarm::scenario::validate(s).map_err(|p| format!("bench scenario: {}: {}", p.field, p.message))?;
    // Every link in range: the bench measures the simulator, not the radio's reach.
    s.radio.range_m = Some(1.0e7);
    s.output.record_every_ticks = 100;
    s.duration_s = (args.ticks as f64 / f64::from(s.ticks_per_second)).max(1.0) + 1.0;
    if let Some(rays) = args.rays {
        if rays == 0 {
            return Err("--rays must be at least 1".into());
        }
        s.sensor.resolution_deg = 360.0 / rays as f32;
        s.sensor.fov_half_deg = 180.0 - 360.0 / rays as f32 / 2.0;
    }
    let t0 = Instant::now();
    let mut sim = Simulation::new_split(&loaded, Some(args.policy), None);
    let spawn_s = t0.elapsed().as_secs_f64();
    let mut per_stage = vec![Duration::ZERO; SimSystems::ORDER.len()];
    let mut started = Instant::now();
    let t1 = Instant::now();
    for _ in 0..args.ticks {
        sim.step_stages(|stage, done| {
            if done {
                per_stage[SimSystems::ORDER.iter().position(|s| *s == stage).unwrap_or(0)] += started.elapsed();
            } else {
                started = Instant::now();
            }
        });
    }
    let wall_s = t1.elapsed().as_secs_f64();
    let steps = f64::from(args.followers.max(1)) * args.ticks as f64;
    let peak = peak_rss_bytes();
    Ok(BenchReport {
        followers: args.followers,
        formation: args.formation.clone(),
        policy: args.policy.name(),
        ticks: args.ticks,
        threads: 1,
        wall_s,
        follower_steps_per_s: steps / wall_s,
        ns_per_follower_step: wall_s * 1e9 / steps,
        peak_rss_bytes: peak,
        bytes_per_follower: peak as f64 / f64::from(args.followers.max(1)),
        spawn_s,
        stage_ns: SimSystems::ORDER.iter().zip(&per_stage).map(|(s, d)| (stage_name(*s).to_string(), d.as_secs_f64() * 1e9 / steps)).collect(),
    })
}
