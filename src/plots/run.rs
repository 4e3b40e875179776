//! The pictures of one run: trajectories, neighbour distance, energy.

use std::path::{Path, PathBuf};

use glam::Vec2;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{Figure, MAX_AGENTS_PLOTTED, PlotError, agent_colour, err, write_png_and_svg};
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

/// Rows of the plotted agents, by agent (ids ascending, at most `MAX_AGENTS_PLOTTED`).
fn tracks(rows: &[AgentRow]) -> Vec<(u32, Vec<&AgentRow>)> {
    let mut ids: Vec<u32> = rows.iter().map(|r| r.agent).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.truncate(MAX_AGENTS_PLOTTED);
    ids.iter().map(|&id| (id, rows.iter().filter(|r| r.agent == id).collect())).collect()
}

/// Figures 5 and 6: paths, obstacles (moving ones with their traces), sensor-on stretches.
struct Trajectories<'a>(&'a RunPlotData<'a>);

impl Figure for Trajectories<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        let s = &d.scenario.scenario;
        let mut xs: Vec<f32> = d.rows.iter().map(|r| r.x_m).collect();
        let mut ys: Vec<f32> = d.rows.iter().map(|r| r.y_m).collect();
        for o in &s.obstacles {
            for w in o.path.iter().map(|w| Vec2::new(w.x, w.y)).chain(std::iter::once(Vec2::new(o.at.x, o.at.y))) {
                xs.push(w.x);
                ys.push(w.y);
            }
        }
        let (x0, x1) = xs.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let (y0, y1) = ys.iter().fold((f32::MAX, f32::MIN), |(a, b), &y| (a.min(y), b.max(y)));
        let pad = 20.0;
        // Equal scales on both axes (about 1020 × 700 px of plotting area): widen the narrower range.
        let (mut x0, mut x1, mut y0, mut y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let aspect = 1020.0 / 700.0;
        if (x1 - x0) / (y1 - y0) < aspect {
            let grow = ((y1 - y0) * aspect - (x1 - x0)) / 2.0;
            (x0, x1) = (x0 - grow, x1 + grow);
        } else {
            let grow = ((x1 - x0) / aspect - (y1 - y0)) / 2.0;
            (y0, y1) = (y0 - grow, y1 + grow);
        }
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{}: trajectories ({}), sensor on highlighted", s.name, d.summary.policy), ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").light_line_style(WHITE.mix(0.0)).draw().map_err(err)?;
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
        for (k, (id, rows)) in tracks(d.rows).iter().enumerate() {
            let colour = agent_colour(k);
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
            chart
                .draw_series(bands.into_iter().filter(|b| b.len() > 1).map(|b| PathElement::new(b, RGBColor(255, 160, 0).mix(0.45).stroke_width(7))))
                .map_err(err)?;
            let path: Vec<(f32, f32)> = rows.iter().map(|r| (r.x_m, r.y_m)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(path, colour.stroke_width(2))))
                .map_err(err)?
                .label(format!("agent {id}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0, y0), (x0, y0)], RGBColor(255, 160, 0).mix(0.45).stroke_width(7))))
            .map_err(err)?
            .label("sensor on")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(255, 160, 0).mix(0.45).stroke_width(7)));
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(err)?;
        Ok(())
    }
}

/// Figure 7: each agent's distance to its nearest neighbour over time.
struct Separation<'a>(&'a RunPlotData<'a>);

impl Figure for Separation<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        // Rows come a tick at a time, in agent order.
        let mut by_time: Vec<(f64, Vec<&AgentRow>)> = Vec::new();
        for r in d.rows {
            match by_time.last_mut() {
                Some((t, list)) if *t == r.t_s => list.push(r),
                _ => by_time.push((r.t_s, vec![r])),
            }
        }
        let plotted: Vec<u32> = tracks(d.rows).iter().map(|(id, _)| *id).collect();
        let mut series: Vec<Vec<(f64, f32)>> = vec![Vec::new(); plotted.len()];
        for (t, list) in &by_time {
            for (k, id) in plotted.iter().enumerate() {
                let Some(me) = list.iter().find(|r| r.agent == *id) else { continue };
                let p = Vec2::new(me.x_m, me.y_m);
                let nearest = list.iter().filter(|r| r.agent != *id).map(|r| p.distance(Vec2::new(r.x_m, r.y_m))).fold(f32::INFINITY, f32::min);
                if nearest.is_finite() {
                    series[k].push((*t, nearest));
                }
            }
        }
        let t_max = by_time.last().map_or(1.0, |(t, _)| *t).max(1.0);
        let d_max = series.iter().flatten().map(|p| p.1).fold(1.0f32, f32::max) * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{}: distance to the nearest agent", d.scenario.scenario.name), ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_max, 0.0f32..d_max)
            .map_err(err)?;
        chart.configure_mesh().x_desc("time (s)").y_desc("distance (m)").draw().map_err(err)?;
        for (k, (id, points)) in plotted.iter().zip(series).enumerate() {
            let colour = agent_colour(k);
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(err)?
                .label(format!("agent {id}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(err)?;
        Ok(())
    }
}

/// Most agent ids under the energy plot's groups (beyond, every k-th group is labelled).
const GROUP_LABELS_MAX: usize = 30;
/// Where a group's three bars (0.15 + 3 × 0.23 wide) are centred in its unit of the x axis.
const GROUP_CENTRE: f64 = 0.15 + 1.5 * 0.23 - 0.005;

/// Figure 8 for one run: energy per agent, by component.
struct Energy<'a>(&'a RunPlotData<'a>);

impl Figure for Energy<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(err)?;
        let agents: Vec<_> = d.summary.agents.iter().take(MAX_AGENTS_PLOTTED).collect();
        // Headroom above the tallest bar holds the legend (upper right), so it covers no bar.
        let top = agents.iter().map(|a| a.energy_mwh.sensor.max(a.energy_mwh.compute).max(a.energy_mwh.radio)).fold(1.0, f64::max) * 1.3;
        let n = agents.len().max(1) as f64;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{}: energy per agent ({})", d.scenario.scenario.name, d.summary.policy), ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("agent")
            .y_desc("energy (mWh)")
            // Each group's id is drawn under its own centre below (the axis's own labels fall
            // on round numbers, between groups).
            .x_labels(0)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(err)?;
        let every = agents.len().div_ceil(GROUP_LABELS_MAX).max(1);
        let label = TextStyle::from(("sans-serif", 14).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        for (k, a) in agents.iter().enumerate().filter(|(k, _)| k % every == 0) {
            let (x, y) = chart.backend_coord(&(k as f64 + GROUP_CENTRE, 0.0));
            root.draw(&Text::new(a.id.to_string(), (x, y + 6), label.clone())).map_err(err)?;
        }
        let components: [(&str, RGBColor, fn(&crate::energy::EnergyMwh) -> f64); 3] = [
            ("sensor", RGBColor(214, 39, 40), |e| e.sensor),
            ("compute", RGBColor(31, 119, 180), |e| e.compute),
            ("radio", RGBColor(44, 160, 44), |e| e.radio),
        ];
        for (c, (name, colour, value)) in components.iter().enumerate() {
            let colour = *colour;
            chart
                .draw_series(agents.iter().enumerate().map(|(k, a)| {
                    let x = k as f64 + 0.15 + 0.23 * c as f64;
                    Rectangle::new([(x, 0.0), (x + 0.22, value(&a.energy_mwh))], colour.filled())
                }))
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}
