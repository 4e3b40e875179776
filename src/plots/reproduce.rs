//! The pictures of `reproduce`: Figure 8 (sensor energy per case, ours beside the paper's) and
//! Figure 9 (sensor energy against the average high-conscious time).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::legend::{LegendEntry, Swatch, legend_column};
use super::{Figure, PlotError, err, series_colour, tick, titled, write_png_and_svg};
use crate::experiments::{CaseResult, Fig9Row};

/// Writes `fig8` (PNG and SVG) into `dir`.
pub fn plot_figure8(dir: &Path, cases: &[CaseResult]) -> Result<Vec<PathBuf>, PlotError> {
    write_png_and_svg(dir, "fig8", &Figure8(cases))
}

/// Writes `fig9` (PNG and SVG) into `dir`.
pub fn plot_figure9(dir: &Path, rows: &[Fig9Row]) -> Result<Vec<PathBuf>, PlotError> {
    write_png_and_svg(dir, "fig9", &Figure9(rows))
}

struct Figure8<'a>(&'a [CaseResult]);

impl Figure for Figure8<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let cases = self.0;
        root.fill(&WHITE).map_err(err)?;
        let top = cases.iter().map(|c| c.sensor_mwh.max(c.paper_mwh)).fold(1.0, f64::max) * 1.1;
        let sides = [("ecoswarm", RGBColor(31, 119, 180)), ("paper", RGBColor(160, 160, 160))];
        let legend: Vec<LegendEntry> = sides.iter().map(|(name, colour)| LegendEntry::new(*name, Swatch::Square((*colour).into()))).collect();
        let area = titled(root, "Figure 8: sensor energy of all nodes, ours and the paper's")?;
        let area = legend_column(&area, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..cases.len().max(1) as f64, 0.0..top)
            .map_err(err)?;
        chart.configure_mesh().disable_x_mesh().y_desc("sensor energy (mWh)").x_labels(0).y_label_formatter(&|v| tick(*v)).draw().map_err(err)?;
        // Each case named above its pair of bars, with our figure.
        chart
            .draw_series(cases.iter().enumerate().map(|(k, c)| {
                Text::new(
                    format!("{} ({:.0})", c.case, c.sensor_mwh),
                    (k as f64 + 0.1, c.sensor_mwh.max(c.paper_mwh) + top * 0.02),
                    ("sans-serif", 14),
                )
            }))
            .map_err(err)?;
        for (s, (_, colour)) in sides.into_iter().enumerate() {
            chart
                .draw_series(cases.iter().enumerate().map(|(k, c)| {
                    let x = k as f64 + 0.15 + 0.36 * s as f64;
                    let v = if s == 0 { c.sensor_mwh } else { c.paper_mwh };
                    Rectangle::new([(x, 0.0), (x + 0.34, v)], colour.filled())
                }))
                .map_err(err)?;
        }
        Ok(())
    }
}

struct Figure9<'a>(&'a [Fig9Row]);

impl Figure for Figure9<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let rows = self.0;
        root.fill(&WHITE).map_err(err)?;
        let t_max = rows.iter().map(|r| r.avg_high_s).fold(1.0, f64::max) * 1.05;
        let e_max = rows.iter().map(|r| r.sensor_mwh).fold(1.0, f64::max) * 1.05;
        let mut models: Vec<&str> = rows.iter().filter(|r| r.kind == "model").map(|r| r.label.as_str()).collect();
        models.dedup();
        let (paper, ours) = (RGBColor(0, 0, 0), RGBColor(214, 39, 40));
        let mut legend: Vec<LegendEntry> = models
            .iter()
            .enumerate()
            .map(|(k, label)| LegendEntry::new(format!("model {label}"), Swatch::Line(series_colour(k, models.len()).into(), 2)))
            .collect();
        legend.push(LegendEntry::new("paper S1–S3", Swatch::Triangle(paper)));
        legend.push(LegendEntry::new("ecoswarm runs", Swatch::Dot(ours)));
        let area = titled(root, "Figure 9: sensor energy against time high-conscious")?;
        let area = legend_column(&area, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 900.0..e_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("average time high-conscious (s)")
            .y_desc("sensor energy (mWh)")
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(err)?;
        for (k, label) in models.iter().enumerate() {
            let colour = series_colour(k, models.len());
            let line: Vec<(f64, f64)> =
                rows.iter().filter(|r| r.kind == "model" && r.label == *label).map(|r| (r.avg_high_s, r.sensor_mwh)).collect();
            chart.draw_series(LineSeries::new(line, colour.stroke_width(2))).map_err(err)?;
        }
        chart
            .draw_series(rows.iter().filter(|r| r.kind == "paper").map(|r| TriangleMarker::new((r.avg_high_s, r.sensor_mwh), 8, paper.filled())))
            .map_err(err)?;
        chart
            .draw_series(rows.iter().filter(|r| r.kind == "run").map(|r| Circle::new((r.avg_high_s, r.sensor_mwh), 4, ours.filled())))
            .map_err(err)?;
        Ok(())
    }
}
