//! `ecoswarm bench`: the static paper world with many followers, timed stage by stage.
//! Timing lives here, in the binary, never in the simulation.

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
    pub threads: u32,
    pub policy: Policy,
    pub rays: Option<u32>,
    /// Swarms the followers are split into (1: one leader).
    pub swarms: u32,
    /// The ARGoS preset ([`BenchArgs::argos`]): robots 1 m apart with a foot-bot's body.
    pub argos: bool,
    /// Moving obstacles by Algorithm 7's headings and neighbours by the fixed separation push,
    /// beacons off: the avoidance before velocity obstacles, to time what those cost.
    pub by_headings: bool,
}

/// The grid spacing of the ARGoS preset, m: one robot per m².
const ARGOS_SPACING_M: f32 = 1.0;
/// A foot-bot's body radius, m (17 cm across).
const ARGOS_BODY_RADIUS_M: f32 = 0.085;
/// Kept between two agents in the ARGoS preset, m (below the grid's spacing).
const ARGOS_MIN_SEPARATION_M: f32 = 0.5;
/// Cruise and top speed of the ARGoS preset, m/s: a foot-bot's pace (assumed, about 30 cm/s
/// at most), not a drone's.
const ARGOS_SPEEDS_M_S: (f32, f32) = (0.2, 0.3);

impl BenchArgs {
    /// The like-for-like preset for ARGoS: every agent senses (always-on) with 24 rays over
    /// 360° and sends a beacon every tick (the default period), on a 1 m grid.
    pub fn argos(followers: u32, ticks: u64, threads: u32, swarms: u32) -> Self {
        Self {
            followers,
            formation: "grid".into(),
            ticks,
            threads,
            policy: Policy::AlwaysOn,
            rays: Some(24),
            swarms,
            argos: true,
            by_headings: false,
        }
    }
}

/// The JSON line printed.
#[derive(Serialize)]
pub struct BenchReport {
    pub followers: u32,
    /// Swarms (leaders) the followers are split into.
    pub swarms: u32,
    pub formation: String,
    /// `argos` for the `--compare-argos` preset.
    pub preset: Option<&'static str>,
    pub policy: &'static str,
    /// `velocity-obstacles` (the scenario's) or `headings` (`--avoidance headings`).
    pub avoidance: &'static str,
    pub ticks: u64,
    /// Worker threads of the parallel loops.
    pub threads: u32,
    pub wall_s: f64,
    pub follower_steps_per_s: f64,
    pub ns_per_follower_step: f64,
    pub peak_rss_bytes: u64,
    pub bytes_per_follower: f64,
    pub spawn_s: f64,
    /// What spawning added to the resident set (VmRSS after the world is built, less before),
    /// per follower: the world itself, before any tick's working memory or telemetry.
    pub spawn_bytes_per_follower: f64,
    /// ns per follower-step spent in each stage.
    pub stage_ns: std::collections::BTreeMap<String, f64>,
    /// CPU time of all the process's threads in each stage, ns per follower-step: over
    /// `stage_ns` it is how many cores the stage kept busy (1 for a stage that runs on one
    /// thread; at most `threads`), counting a worker's spinning for the next loop (up to about
    /// 0.5 ms after each parallel loop). Absent where the process CPU clock cannot be read.
    pub stage_cpu_ns: Option<std::collections::BTreeMap<String, f64>>,
    /// What the entity tables hold just after spawning (data and change ticks over each
    /// table's capacity), per follower: the same on every machine.
    pub table_bytes_per_follower: f64,
    /// Each table, as spawned.
    pub tables: Vec<ecoswarm::spawn::TableFootprint>,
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

/// A `/proc/self/status` figure given in kB (`VmHWM`: peak resident set; `VmRSS`: now), bytes.
fn status_bytes(key: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with(key)).and_then(|l| l.split_whitespace().nth(1)).and_then(|kb| kb.parse::<u64>().ok()))
        .map_or(0, |kb| kb * 1024)
}

fn peak_rss_bytes() -> u64 {
    status_bytes("VmHWM:")
}

/// CPU time used so far by all the process's threads (`None` where there is no such clock).
fn process_cpu_time() -> Option<Duration> {
    #[cfg(unix)]
    {
        nix::time::clock_gettime(nix::time::ClockId::CLOCK_PROCESS_CPUTIME_ID).ok().map(Duration::from)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// Each stage's total time, ns per follower-step, by stage name.
fn per_follower_step(per_stage: &[Duration], steps: f64) -> std::collections::BTreeMap<String, f64> {
    SimSystems::ORDER.iter().zip(per_stage).map(|(s, d)| (stage_name(*s).to_string(), d.as_secs_f64() * 1e9 / steps)).collect()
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
pub fn run(args: &BenchArgs, assets: &Assets) -> Result<BenchReport, String> {
    let mut loaded = ecoswarm::scenario::load_bundled("paper/static", assets).map_err(|e| e.to_string())?;
    if args.argos {
        loaded.scenario.swarm.body_radius_m = ARGOS_BODY_RADIUS_M;
        loaded.scenario.swarm.min_separation_m = ARGOS_MIN_SEPARATION_M;
        (loaded.scenario.swarm.cruise_speed_m_s, loaded.scenario.swarm.max_speed_m_s) = (ARGOS_SPEEDS_M_S.0, Some(ARGOS_SPEEDS_M_S.1));
    }
    let formation = match formation(&args.formation, args.followers)? {
        FormationSpec::Grid { columns, .. } if args.argos => FormationSpec::Grid { spacing_m: ARGOS_SPACING_M, columns },
        f => f,
    };
    ecoswarm::experiments::crowd_paper_world(&mut loaded, &args.formation, formation, args.followers, args.ticks)?;
    ecoswarm::experiments::split_into_swarms(&mut loaded, args.swarms)?;
    let s = &mut loaded.scenario;
    if args.by_headings {
        s.avoidance.moving = ecoswarm::scenario::MovingAvoidance::Headings;
        s.radio.beacon_period_s = 0.0;
    }
    if let Some(rays) = args.rays {
        if rays == 0 {
            return Err("--rays must be at least 1".into());
        }
        s.sensor.resolution_deg = 360.0 / rays as f32;
        s.sensor.fov_half_deg = 180.0 - 360.0 / rays as f32 / 2.0;
    }
    let rss_before = status_bytes("VmRSS:");
    let t0 = Instant::now();
    let mut sim = Simulation::new_split(&loaded, Some(args.policy), None);
    let spawn_s = t0.elapsed().as_secs_f64();
    let spawn_bytes = status_bytes("VmRSS:").saturating_sub(rss_before);
    let tables = ecoswarm::spawn::table_footprints(&sim.world);
    let mut per_stage = vec![Duration::ZERO; SimSystems::ORDER.len()];
    // CPU time per stage: `None` once the clock fails (then the figure is left out).
    let mut cpu_per_stage = Some(vec![Duration::ZERO; SimSystems::ORDER.len()]);
    let mut started = Instant::now();
    let mut cpu_started = Duration::ZERO;
    let t1 = Instant::now();
    let bar = super::progress::bar(args.ticks, "bench", false);
    for k in 0..args.ticks {
        bar.set_position(k);
        sim.step_stages(|stage, done| {
            let at = SimSystems::ORDER.iter().position(|s| *s == stage).unwrap_or(0);
            if done {
                per_stage[at] += started.elapsed();
                if cpu_per_stage.is_some() {
                    match process_cpu_time() {
                        Some(now) => cpu_per_stage.iter_mut().for_each(|cpu| cpu[at] += now.saturating_sub(cpu_started)),
                        None => cpu_per_stage = None,
                    }
                }
            } else {
                if cpu_per_stage.is_some() {
                    match process_cpu_time() {
                        Some(now) => cpu_started = now,
                        None => cpu_per_stage = None,
                    }
                }
                started = Instant::now();
            }
        });
        // Handed off as `ecoswarm run` hands them to agents.csv (kept nowhere here), so the
        // memory measured is what a run holds.
        sim.world.resource_mut::<ecoswarm::telemetry::Recorder>().hand_off();
    }
    bar.finish_and_clear();
    let wall_s = t1.elapsed().as_secs_f64();
    let steps = f64::from(args.followers.max(1)) * args.ticks as f64;
    let peak = peak_rss_bytes();
    Ok(BenchReport {
        followers: args.followers,
        swarms: args.swarms,
        formation: args.formation.clone(),
        preset: args.argos.then_some("argos"),
        policy: args.policy.name(),
        avoidance: if args.by_headings { "headings" } else { "velocity-obstacles" },
        ticks: args.ticks,
        threads: args.threads,
        wall_s,
        follower_steps_per_s: steps / wall_s,
        ns_per_follower_step: wall_s * 1e9 / steps,
        peak_rss_bytes: peak,
        bytes_per_follower: peak as f64 / f64::from(args.followers.max(1)),
        spawn_s,
        spawn_bytes_per_follower: spawn_bytes as f64 / f64::from(args.followers.max(1)),
        stage_ns: per_follower_step(&per_stage, steps),
        stage_cpu_ns: cpu_per_stage.map(|cpu| per_follower_step(&cpu, steps)),
        table_bytes_per_follower: tables.iter().map(ecoswarm::spawn::TableFootprint::bytes).sum::<usize>() as f64 / f64::from(args.followers.max(1)),
        tables,
    })
}
