//! The pictures of `endurance`: each agent's battery over the mission, fixed leadership beside
//! a rotating one (adaptive sensing), and mission life per leadership rule and sensing policy.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::legend::{LegendEntry, Swatch, legend_column};
use super::{Figure, PlotError, err, nested_width, series_colour, tick, write_png_and_svg};
use crate::experiments::EnduranceReport;

/// Writes `battery` and `mission_life` (PNG and SVG) into `dir`; nothing for a report without
/// rows.
pub fn plot_endurance(dir: &Path, report: &EnduranceReport) -> Result<Vec<PathBuf>, PlotError> {
    if report.rows.is_empty() {
        return Ok(Vec::new());
    }
    let mut files = write_png_and_svg(dir, "mission_life", &MissionLife(report))?;
    if !report.battery_traces.is_empty() {
        files.extend(write_png_and_svg(dir, "battery", &Battery(report))?);
    }
    Ok(files)
}

struct Battery<'a>(&'a EnduranceReport);

impl Figure for Battery<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        // Fixed first, then the first rotating rule flown.
        let fixed = self.0.battery_traces.iter().find(|t| t.0 == "Fixed");
        let rotating = self.0.battery_traces.iter().find(|t| t.0 != "Fixed");
        let panels: Vec<_> = [fixed, rotating].into_iter().flatten().collect();
        let t_max = panels.iter().flat_map(|p| p.1.last().map(|s| s.0)).fold(1.0, f64::max) / 3600.0;
        let agents = panels.iter().flat_map(|p| p.1.first().map(|s| s.1.len())).max().unwrap_or(0);
        // One legend for both panels: the same agents fly in each.
        let legend: Vec<LegendEntry> = legend_lines(agents);
        let area = legend_column(root, &legend)?;
        let areas = area.split_evenly((1, panels.len().max(1)));
        for (area, (name, trace)) in areas.iter().zip(&panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("battery left, {name} leadership (adaptive)"), ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..t_max, 0.0..100.0)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("time (h)")
                .y_desc("battery left (%)")
                .x_label_formatter(&|x| tick(*x))
                .y_label_formatter(&|y| tick(*y))
                .draw()
                .map_err(err)?;
            let drawn = trace.first().map_or(0, |s| s.1.len());
            for k in 0..drawn {
                let colour = series_colour(k, agents);
                chart
                    .draw_series(LineSeries::new(
                        trace.iter().map(|(t, pct)| (t / 3600.0, f64::from(pct[k]))),
                        colour.stroke_width(nested_width(k, agents)),
                    ))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

struct MissionLife<'a>(&'a EnduranceReport);

impl Figure for MissionLife<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let rows = &self.0.rows;
        root.fill(&WHITE).map_err(err)?;
        let mut rules: Vec<&str> = Vec::new();
        let mut policies: Vec<&str> = Vec::new();
        for r in rows {
            if !rules.contains(&r.leadership.as_str()) {
                rules.push(&r.leadership);
            }
            if !policies.contains(&r.policy) {
                policies.push(r.policy);
            }
        }
        let life_h = |r: &crate::experiments::EnduranceRow| r.first_empty_s.unwrap_or(0.0) / 3600.0;
        // Room above the bars for each group's name.
        let top = rows.iter().map(life_h).fold(0.1, f64::max) * 1.15;
        let legend: Vec<LegendEntry> = policies
            .iter()
            .enumerate()
            .map(|(p, policy)| LegendEntry::new(*policy, Swatch::Square(series_colour(p, policies.len()).into())))
            .collect();
        let area = super::titled(root, "mission life to the first empty battery")?;
        let area = legend_column(&area, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..rules.len() as f64, 0.0..top)
            .map_err(err)?;
        chart.configure_mesh().disable_x_mesh().y_desc("mission life (h)").x_labels(0).y_label_formatter(&|y| tick(*y)).draw().map_err(err)?;
        // Each rule named under its own group of bars.
        chart
            .draw_series(rules.iter().enumerate().map(|(k, rule)| Text::new(rule.to_string(), (k as f64 + 0.08, top * 0.97), ("sans-serif", 15))))
            .map_err(err)?;
        let width = 0.8 / policies.len().max(1) as f64;
        for (p, policy) in policies.iter().enumerate() {
            let colour = series_colour(p, policies.len());
            let bars = rows.iter().filter(|r| r.policy == *policy).filter_map(|r| {
                let k = rules.iter().position(|rule| *rule == r.leadership)?;
                let x = k as f64 + 0.1 + width * p as f64;
                Some(Rectangle::new([(x, 0.0), (x + width * 0.9, life_h(r))], colour.filled()))
            });
            chart.draw_series(bars).map_err(err)?;
        }
        Ok(())
    }
}

/// The battery plot's legend: each agent up to ten; beyond, the ramp's two ends.
fn legend_lines(agents: usize) -> Vec<LegendEntry> {
    let line = |k: usize| LegendEntry::new(format!("agent {}", k + 1), Swatch::Line(series_colour(k, agents).into(), nested_width(k, agents).min(6)));
    if agents <= super::INDIVIDUAL_MAX {
        (0..agents).map(line).collect()
    } else {
        vec![line(0), LegendEntry::new("… in id order …", Swatch::Line(series_colour(agents / 2, agents).into(), 2)), line(agents - 1)]
    }
}
