//! `replay.html`: one self-contained page (no network) that plays a run on a canvas fitted to
//! the world — agents with headings, mode colours and fading trails, their ids on hover, sensor
//! cones while on, obstacles (moving ones with their paths), broadcast links, the destination
//! (and route), a scale bar, a timeline slider, play/pause and speed (`#autoplay` plays on
//! load, `#frame=N` opens at frame N), the energy counters. The run's recorded rows are embedded
//! as JSON in the page (`page.html`).

use glam::Vec2;
use serde::Serialize;

use crate::formation::slots;
use crate::plots::outline_at_origin;
use crate::scenario::LoadedScenario;
use crate::telemetry::{Recorder, Summary};

/// Agents a replay shows at most (the lowest ids).
pub const MAX_AGENTS_REPLAYED: usize = 500;

const PAGE: &str = include_str!("page.html");
const MODES: [&str; 4] = ["leader", "low", "high", "self-leader"];

#[derive(Serialize)]
struct ReplayAgent {
    id: u32,
    /// Index in `agents` of the agent it follows.
    parent_index: Option<usize>,
}

#[derive(Serialize)]
struct ReplayObstacle {
    /// Outline about the obstacle's origin, m.
    outline: Vec<[f32; 2]>,
    at: [f32; 2],
    /// (t s, x m, y m).
    path: Vec<[f64; 3]>,
    appears_s: Option<f64>,
}

#[derive(Serialize)]
struct ReplayData<'a> {
    name: &'a str,
    policy: &'a str,
    /// x0, y0, x1, y1, m.
    bounds: [f32; 4],
    sensor_range_m: f32,
    fov_half_rad: f32,
    modes: [&'static str; 4],
    agents: Vec<ReplayAgent>,
    times: Vec<f64>,
    /// Per time, per agent: x m, y m, heading rad, mode index, sensor on (0/1), energy mWh.
    frames: Vec<Vec<Option<[f64; 6]>>>,
    obstacles: Vec<ReplayObstacle>,
    /// Each swarm's timed destination: (t s from which it holds, x m, y m).
    destinations: Vec<Vec<[f64; 3]>>,
    /// The route's points, m (empty: none).
    route: Vec<[f32; 2]>,
}

/// The page for a finished run.
pub fn replay_html(loaded: &LoadedScenario, recorder: &Recorder, summary: &Summary) -> String {
    let s = &loaded.scenario;
    let shown = usize::try_from(s.agent_count()).unwrap_or(usize::MAX).min(MAX_AGENTS_REPLAYED);
    // Agent k (0-based: id k + 1) and the index of the agent it follows, swarm by swarm.
    let mut agents: Vec<ReplayAgent> = Vec::with_capacity(shown);
    let destinations: Vec<Vec<[f64; 3]>> =
        s.swarms().iter().map(|swarm| swarm.destination.iter().map(|w| [w.t_s, f64::from(w.x), f64::from(w.y)]).collect()).collect();
    let route: Vec<[f32; 2]> = s.route.iter().map(|p| [p.x, p.y]).collect();
    for swarm in s.swarms() {
        let first = swarm.first_id as usize - 1;
        if first >= shown {
            break;
        }
        let formation = slots(swarm.formation, swarm.followers().min(shown - first - 1));
        agents.push(ReplayAgent { id: swarm.first_id, parent_index: None });
        agents.extend(
            formation.iter().enumerate().map(|(k, slot)| ReplayAgent { id: swarm.first_id + k as u32 + 1, parent_index: Some(first + slot.parent) }),
        );
    }
    let mut times: Vec<f64> = Vec::new();
    let mut frames: Vec<Vec<Option<[f64; 6]>>> = Vec::new();
    let mut lo = Vec2::splat(f32::MAX);
    let mut hi = Vec2::splat(f32::MIN);
    for r in &recorder.rows {
        if times.last() != Some(&r.t_s) {
            times.push(r.t_s);
            frames.push(vec![None; shown]);
        }
        let k = r.agent as usize - 1;
        if k < shown {
            let mode = MODES.iter().position(|m| *m == r.mode.name()).unwrap_or(0) as f64;
            if let Some(f) = frames.last_mut() {
                f[k] = Some([f64::from(r.x_m), f64::from(r.y_m), f64::from(r.heading_rad), mode, f64::from(u8::from(r.sensor_on)), r.energy_mwh])
            }
            lo = lo.min(Vec2::new(r.x_m, r.y_m));
            hi = hi.max(Vec2::new(r.x_m, r.y_m));
        }
    }
    let obstacles: Vec<ReplayObstacle> = s
        .obstacles
        .iter()
        .map(|o| {
            for p in o.path.iter().map(|w| Vec2::new(w.x, w.y)).chain(std::iter::once(Vec2::new(o.at.x, o.at.y))) {
                lo = lo.min(p);
                hi = hi.max(p);
            }
            ReplayObstacle {
                outline: outline_at_origin(o).into_iter().map(|(x, y)| [x, y]).collect(),
                at: [o.at.x, o.at.y],
                path: o.path.iter().map(|w| [w.t_s, f64::from(w.x), f64::from(w.y)]).collect(),
                appears_s: o.appears_s,
            }
        })
        .collect();
    for p in destinations.iter().flatten().map(|w| Vec2::new(w[1] as f32, w[2] as f32)).chain(route.iter().map(|p| Vec2::new(p[0], p[1]))) {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if lo.x > hi.x {
        (lo, hi) = (Vec2::ZERO, Vec2::new(s.arena.width_m, s.arena.height_m));
    }
    let margin = 30.0;
    let data = ReplayData {
        name: &s.name,
        policy: &summary.policy,
        bounds: [lo.x - margin, lo.y - margin, hi.x + margin, hi.y + margin],
        sensor_range_m: s.sensor.range_m.unwrap_or(loaded.hardware.lidar.range_m),
        fov_half_rad: s.sensor.fov_half_deg.to_radians(),
        modes: MODES,
        agents,
        times,
        frames,
        obstacles,
        destinations,
        route,
    };
    // Inside a <script> element no "</" may appear.
    let json = serde_json::to_string(&data).unwrap_or_else(|_| "{}".into()).replace("</", "<\\/");
    PAGE.replace("/*RUN_DATA*/", &json)
}
