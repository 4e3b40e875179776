//! The pictures of one run: trajectories, neighbour distance, energy.

use std::path::{Path, PathBuf};

use glam::Vec2;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::cast::{Cast, StartRole, cast};
use super::legend::{LegendEntry, Swatch, legend_column};
use super::{Figure, PlotError, err, nested_width, tick, titled, write_png_and_svg};
use crate::geometry::rotate;
use crate::scenario::{LoadedScenario, ObstacleSpec, ShapeSpec};
use crate::telemetry::{AgentRow, Summary};

/// What a run's pictures are drawn from.
pub struct RunPlotData<'a> {
    pub scenario: &'a LoadedScenario,
    /// agents.csv rows, in time then agent order.
    pub rows: &'a [AgentRow],
    pub summary: &'a Summary,
}

/// Writes `trajectories`, `separation` and `energy` (PNG and SVG) into `dir`.
pub fn plot_run(dir: &Path, data: &RunPlotData) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = write_png_and_svg(dir, "trajectories", &Trajectories(data))?;
    files.extend(write_png_and_svg(dir, "separation", &Separation(data))?);
    files.extend(write_png_and_svg(dir, "energy", &Energy(data))?);
    Ok(files)
}

/// An obstacle's outline with its origin at `at`, world frame, m.
pub fn outline(o: &ObstacleSpec, at: Vec2) -> Vec<(f32, f32)> {
    let angle = o.at.heading_deg.to_radians();
    let local: Vec<Vec2> = match &o.shape {
        ShapeSpec::Circle { radius_m } => (0..48).map(|k| Vec2::from_angle(k as f32 * std::f32::consts::TAU / 48.0) * *radius_m).collect(),
        ShapeSpec::Rectangle { width_m, height_m } => {
            let (w, h) = (width_m / 2.0, height_m / 2.0);
            vec![Vec2::new(-w, -h), Vec2::new(w, -h), Vec2::new(w, h), Vec2::new(-w, h)]
        }
        ShapeSpec::Polygon { points } => points.iter().map(|p| Vec2::new(p.x, p.y)).collect(),
    };
    local.iter().map(|p| at + rotate(*p, angle)).map(|p| (p.x, p.y)).collect()
}

/// An obstacle's outline about its own origin (rotated by its heading), m.
pub fn outline_at_origin(o: &ObstacleSpec) -> Vec<(f32, f32)> {
    outline(o, Vec2::ZERO)
}

/// Agents drawn in the trajectory and separation plots, at most.
const DRAWN_MAX: usize = 120;
/// Agents given a bar group in the energy plot, at most.
const BARS_MAX: usize = 40;

/// Each drawn actor's rows, in the cast's order: one pass over the rows.
fn tracks<'r>(cast: &Cast, rows: &'r [AgentRow]) -> Vec<Vec<&'r AgentRow>> {
    let mut tracks = vec![Vec::new(); cast.actors.len()];
    for r in rows {
        if let Ok(k) = cast.actors.binary_search_by_key(&r.agent, |a| a.id) {
            tracks[k].push(r);
        }
    }
    tracks
}

/// The colour of sensor-on stretches.
fn sensor_band() -> RGBAColor {
    RGBColor(255, 160, 0).mix(0.45)
}

/// Figures 5 and 6: paths, obstacles (moving ones with their traces), sensor-on stretches,
/// where each agent started and where its swarm was sent.
struct Trajectories<'a>(&'a RunPlotData<'a>);

impl Figure for Trajectories<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        let s = &d.scenario.scenario;
        let cast = cast(s, DRAWN_MAX);
        let tracks = tracks(&cast, d.rows);
        let destinations: Vec<Vec2> = destinations(s);
        let mut xs: Vec<f32> = tracks.iter().flatten().map(|r| r.x_m).collect();
        let mut ys: Vec<f32> = tracks.iter().flatten().map(|r| r.y_m).collect();
        for o in &s.obstacles {
            for w in o.path.iter().map(|w| Vec2::new(w.x, w.y)).chain(std::iter::once(Vec2::new(o.at.x, o.at.y))) {
                xs.push(w.x);
                ys.push(w.y);
            }
        }
        xs.extend(destinations.iter().map(|p| p.x));
        ys.extend(destinations.iter().map(|p| p.y));
        let path_width = |role: StartRole| if cast.individual || role != StartRole::Follower { 2 } else { 1 };
        let mut legend = cast.legend(path_width);
        legend.push(LegendEntry::new("sensor on", Swatch::Line(sensor_band(), 7)));
        legend.push(LegendEntry::new("start", Swatch::Ring(RGBColor(60, 60, 60))));
        if !destinations.is_empty() {
            legend.push(LegendEntry::new("destination", Swatch::Cross(BLACK)));
        }
        if s.obstacles.iter().any(|o| o.path.is_empty()) {
            legend.push(LegendEntry::new("obstacle", Swatch::Square(RGBColor(150, 150, 150).into())));
        }
        if s.obstacles.iter().any(|o| !o.path.is_empty()) {
            legend.push(LegendEntry::new("mover, first and last", Swatch::Square(RGBColor(190, 190, 190).mix(0.7))));
        }
        let area = titled(root, &format!("{}: trajectories ({}){}", s.name, d.summary.policy, cast.drawn_note()))?;
        let area = legend_column(&area, &legend)?;
        let (x_label_px, y_label_px, margin_px) = (40, 60, 12);
        let (w, h) = area.dim_in_pixel();
        let aspect = f64::from(w.saturating_sub(y_label_px + 2 * margin_px).max(1)) / f64::from(h.saturating_sub(x_label_px + 2 * margin_px).max(1));
        let (x0, x1, y0, y1) = equal_scales(&xs, &ys, 20.0, aspect as f32);
        let mut chart = ChartBuilder::on(&area)
            .margin(margin_px)
            .x_label_area_size(x_label_px)
            .y_label_area_size(y_label_px)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .x_label_formatter(&|v| tick(f64::from(*v)))
            .y_label_formatter(&|v| tick(f64::from(*v)))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for o in &s.obstacles {
            if o.path.is_empty() {
                chart
                    .draw_series(std::iter::once(Polygon::new(outline(o, Vec2::new(o.at.x, o.at.y)), RGBColor(150, 150, 150).filled())))
                    .map_err(err)?;
            } else {
                let trace: Vec<(f32, f32)> = o.path.iter().map(|w| (w.x, w.y)).collect();
                chart.draw_series(std::iter::once(PathElement::new(trace, RGBColor(120, 120, 120).stroke_width(1)))).map_err(err)?;
                for w in [o.path.first(), o.path.last()].into_iter().flatten() {
                    let shape = outline(o, Vec2::new(w.x, w.y));
                    chart.draw_series(std::iter::once(Polygon::new(shape, RGBColor(190, 190, 190).mix(0.7).filled()))).map_err(err)?;
                }
            }
        }
        // Followers first, leaders last, so the few are not buried under the many.
        let order = cast.in_drawing_order(|role| match role {
            StartRole::Follower => 0,
            StartRole::SubLeader => 1,
            StartRole::Leader => 2,
        });
        for &k in &order {
            let rows = &tracks[k];
            // Sensor-on stretches: a wide translucent band under the path.
            let mut stretch: Vec<(f32, f32)> = Vec::new();
            let mut bands: Vec<Vec<(f32, f32)>> = Vec::new();
            for r in rows {
                if r.sensor_on {
                    stretch.push((r.x_m, r.y_m));
                } else if !stretch.is_empty() {
                    bands.push(std::mem::take(&mut stretch));
                }
            }
            bands.push(stretch);
            chart.draw_series(bands.into_iter().filter(|b| b.len() > 1).map(|b| PathElement::new(b, sensor_band().stroke_width(7)))).map_err(err)?;
        }
        for &k in &order {
            let (actor, rows) = (&cast.actors[k], &tracks[k]);
            let width = path_width(actor.role);
            let path: Vec<(f32, f32)> = rows.iter().map(|r| (r.x_m, r.y_m)).collect();
            chart.draw_series(std::iter::once(PathElement::new(path, actor.colour.stroke_width(width)))).map_err(err)?;
            if let Some(first) = rows.first() {
                chart.draw_series(std::iter::once(Circle::new((first.x_m, first.y_m), 4, actor.colour.stroke_width(2)))).map_err(err)?;
            }
        }
        chart.draw_series(destinations.iter().map(|p| Cross::new((p.x, p.y), 7, BLACK.stroke_width(3)))).map_err(err)?;
        Ok(())
    }
}

/// Line width of a group in the separation plot, px: the lower layers wider.
fn group_width(role: StartRole) -> u32 {
    match role {
        StartRole::SubLeader => 5,
        StartRole::Leader => 3,
        StartRole::Follower => 1,
    }
}

/// Drawing layer of a group in the separation plot (lower first).
fn group_layer(role: StartRole) -> u8 {
    match role {
        StartRole::SubLeader => 0,
        StartRole::Leader => 1,
        StartRole::Follower => 2,
    }
}

/// Every swarm's destination points: its timed waypoints, or its route.
fn destinations(s: &crate::scenario::Scenario) -> Vec<Vec2> {
    let mut points: Vec<Vec2> = s.swarms().iter().flat_map(|w| w.destination.iter().map(|p| Vec2::new(p.x, p.y))).collect();
    points.extend(s.route.iter().map(|p| Vec2::new(p.x, p.y)));
    points.dedup();
    points
}

/// The range of `xs` × `ys` padded by `pad` m and widened along one axis so a metre is as long
/// on both for a plot `aspect` (width / height) wide.
fn equal_scales(xs: &[f32], ys: &[f32], pad: f32, aspect: f32) -> (f32, f32, f32, f32) {
    let (x0, x1) = xs.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let (y0, y1) = ys.iter().fold((f32::MAX, f32::MIN), |(a, b), &y| (a.min(y), b.max(y)));
    let (x0, x1, y0, y1) = if x0 > x1 { (-1.0, 1.0, -1.0, 1.0) } else { (x0, x1, y0, y1) };
    let (mut x0, mut x1, mut y0, mut y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    if (x1 - x0) / (y1 - y0) < aspect {
        let grow = ((y1 - y0) * aspect - (x1 - x0)) / 2.0;
        (x0, x1) = (x0 - grow, x1 + grow);
    } else {
        let grow = ((x1 - x0) / aspect - (y1 - y0)) / 2.0;
        (y0, y1) = (y0 - grow, y1 + grow);
    }
    (x0, x1, y0, y1)
}

/// Figure 7: each agent's distance to its nearest neighbour over time, with the contact
/// distance (two body radii) dashed.
struct Separation<'a>(&'a RunPlotData<'a>);

impl Figure for Separation<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        let s = &d.scenario.scenario;
        let cast = cast(s, DRAWN_MAX);
        // Rows come a tick at a time, in agent order.
        let mut by_time: Vec<(f64, &[AgentRow])> = Vec::new();
        let mut begin = 0;
        for (k, r) in d.rows.iter().enumerate() {
            if r.t_s != d.rows[begin].t_s {
                by_time.push((d.rows[begin].t_s, &d.rows[begin..k]));
                begin = k;
            }
        }
        if begin < d.rows.len() {
            by_time.push((d.rows[begin].t_s, &d.rows[begin..]));
        }
        let mut series: Vec<Vec<(f64, f32)>> = vec![Vec::new(); cast.actors.len()];
        for (t, list) in &by_time {
            for me in list.iter() {
                let Ok(k) = cast.actors.binary_search_by_key(&me.agent, |a| a.id) else { continue };
                let p = Vec2::new(me.x_m, me.y_m);
                let nearest = list.iter().filter(|r| r.agent != me.agent).map(|r| p.distance(Vec2::new(r.x_m, r.y_m))).fold(f32::INFINITY, f32::min);
                if nearest.is_finite() {
                    series[k].push((*t, nearest));
                }
            }
        }
        let contact_m = 2.0 * s.swarm.body_radius_m;
        let t_max = by_time.last().map_or(1.0, |(t, _)| *t).max(1.0);
        let d_max = series.iter().flatten().map(|p| p.1).fold(contact_m, f32::max).max(1.0) * 1.08;
        // One agent each: the first drawn widest, so a line that lies on another still shows
        // as a border round it. By group: thin lines, followers under the rest.
        let width = |k: usize| nested_width(k, cast.actors.len());
        let mut legend = if cast.individual {
            cast.actors
                .iter()
                .enumerate()
                .map(|(k, a)| LegendEntry::new(format!("agent {}", a.id), Swatch::Line(a.colour.into(), width(k).min(6))))
                .collect()
        } else {
            cast.legend(group_width)
        };
        legend.push(LegendEntry::new(format!("contact ({} m)", tick(f64::from(contact_m))), Swatch::Dashed(BLACK)));
        let area = titled(root, &format!("{}: distance to the nearest agent{}", s.name, cast.drawn_note()))?;
        let area = legend_column(&area, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 0.0f32..d_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("distance (m)")
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(f64::from(*v)))
            .draw()
            .map_err(err)?;
        // By group: sub-leaders widest, then leaders, then followers thin and translucent on
        // top, so the few stay visible where the many lie on them.
        for k in cast.in_drawing_order(group_layer) {
            let actor = &cast.actors[k];
            let (colour, width) = match (cast.individual, actor.role) {
                (true, _) => (actor.colour.into(), width(k)),
                (false, StartRole::Follower) => (actor.colour.mix(0.6), group_width(actor.role)),
                (false, role) => (actor.colour.into(), group_width(role)),
            };
            chart.draw_series(LineSeries::new(series[k].iter().copied(), colour.stroke_width(width))).map_err(err)?;
        }
        chart.draw_series(DashedLineSeries::new([(0.0, contact_m), (t_max, contact_m)], 8, 6, BLACK.stroke_width(1))).map_err(err)?;
        Ok(())
    }
}

/// Where a group's three bars (0.15 + 3 × 0.23 wide) are centred in its unit of the x axis.
const GROUP_CENTRE: f64 = 0.15 + 1.5 * 0.23 - 0.005;

/// Figure 8 for one run: energy per agent, by component.
struct Energy<'a>(&'a RunPlotData<'a>);

impl Figure for Energy<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        let cast = cast(&d.scenario.scenario, BARS_MAX);
        let agents: Vec<_> = d.summary.agents.iter().filter(|a| cast.actor(a.id).is_some()).collect();
        let top = agents.iter().map(|a| a.energy_mwh.sensor.max(a.energy_mwh.compute).max(a.energy_mwh.radio)).fold(1.0, f64::max) * 1.05;
        let n = agents.len().max(1) as f64;
        let components: [(&str, RGBColor, fn(&crate::energy::EnergyMwh) -> f64); 3] = [
            ("sensor", RGBColor(214, 39, 40), |e| e.sensor),
            ("compute", RGBColor(31, 119, 180), |e| e.compute),
            ("radio", RGBColor(44, 160, 44), |e| e.radio),
        ];
        let legend: Vec<LegendEntry> = components.iter().map(|(name, colour, _)| LegendEntry::new(*name, Swatch::Square((*colour).into()))).collect();
        let area = titled(root, &format!("{}: energy per agent ({}){}", d.scenario.scenario.name, d.summary.policy, cast.drawn_note()))?;
        let area = legend_column(&area, &legend)?;
        let mut chart =
            ChartBuilder::on(&area).margin(12).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(0.0..n, 0.0..top).map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("agent")
            .y_desc("energy (mWh)")
            // Each group's id is drawn under its own centre below (the axis's own labels fall
            // on round numbers, between groups).
            .x_labels(0)
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(err)?;
        // Labels as wide as the widest id (under 8 px a digit) plus a gap; beyond what fits,
        // every k-th group is labelled.
        let group_px = f64::from(chart.plotting_area().dim_in_pixel().0) / n;
        let label_px = agents.iter().map(|a| a.id.to_string().len()).max().unwrap_or(1) as f64 * 8.0 + 8.0;
        let every = ((label_px / group_px).ceil() as usize).max(1);
        let label = TextStyle::from(("sans-serif", 14).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        for (k, a) in agents.iter().enumerate().filter(|(k, _)| k % every == 0) {
            let (x, y) = chart.backend_coord(&(k as f64 + GROUP_CENTRE, 0.0));
            root.draw(&Text::new(a.id.to_string(), (x, y + 6), label.clone())).map_err(err)?;
        }
        for (c, (_, colour, value)) in components.iter().enumerate() {
            let colour = *colour;
            chart
                .draw_series(agents.iter().enumerate().map(|(k, a)| {
                    let x = k as f64 + 0.15 + 0.23 * c as f64;
                    Rectangle::new([(x, 0.0), (x + 0.22, value(&a.energy_mwh))], colour.filled())
                }))
                .map_err(err)?;
        }
        Ok(())
    }
}
