//! The pictures of `reproduce`: Figure 8 (sensor energy per case, ours beside the paper's) and
//! Figure 9 (sensor energy against the average high-conscious time).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, PlotError, agent_colour, err, write_png_and_svg};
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
        let top = cases.iter().map(|c| c.sensor_mwh.max(c.paper_mwh)).fold(1.0, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption("Figure 8: sensor energy of all nodes, ours and the paper's", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..cases.len().max(1) as f64, 0.0..top)
            .map_err(err)?;
        chart.configure_mesh().disable_x_mesh().y_desc("sensor energy (mWh)").x_labels(0).draw().map_err(err)?;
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
        for (s, (name, colour)) in [("ecoswarm", RGBColor(31, 119, 180)), ("paper", RGBColor(160, 160, 160))].into_iter().enumerate() {
            chart
                .draw_series(cases.iter().enumerate().map(|(k, c)| {
                    let x = k as f64 + 0.15 + 0.36 * s as f64;
                    let v = if s == 0 { c.sensor_mwh } else { c.paper_mwh };
                    Rectangle::new([(x, 0.0), (x + 0.34, v)], colour.filled())
                }))
                .map_err(err)?
                .label(name)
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

struct Figure9<'a>(&'a [Fig9Row]);

impl Figure for Figure9<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let rows = self.0;
        root.fill(&WHITE).map_err(err)?;
        let t_max = rows.iter().map(|r| r.avg_high_s).fold(1.0, f64::max) * 1.05;
        let e_max = rows.iter().map(|r| r.sensor_mwh).fold(1.0, f64::max) * 1.05;
        let mut chart = ChartBuilder::on(root)
            .caption("Figure 9: sensor energy against time high-conscious", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 900.0..e_max)
            .map_err(err)?;
        chart.configure_mesh().x_desc("average time high-conscious (s)").y_desc("sensor energy (mWh)").draw().map_err(err)?;
        let mut models: Vec<&str> = rows.iter().filter(|r| r.kind == "model").map(|r| r.label.as_str()).collect();
        models.dedup();
        for (k, label) in models.iter().enumerate() {
            let colour = agent_colour(k);
            let line: Vec<(f64, f64)> =
                rows.iter().filter(|r| r.kind == "model" && r.label == *label).map(|r| (r.avg_high_s, r.sensor_mwh)).collect();
            chart
                .draw_series(LineSeries::new(line, colour.stroke_width(1)))
                .map_err(err)?
                .label(format!("model {label}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(1)));
        }
        let paper = RGBColor(0, 0, 0);
        chart
            .draw_series(rows.iter().filter(|r| r.kind == "paper").map(|r| TriangleMarker::new((r.avg_high_s, r.sensor_mwh), 8, paper.filled())))
            .map_err(err)?
            .label("paper S1–S3")
            .legend(move |(x, y)| TriangleMarker::new((x + 8, y), 6, paper.filled()));
        let ours = RGBColor(214, 39, 40);
        chart
            .draw_series(rows.iter().filter(|r| r.kind == "run").map(|r| Circle::new((r.avg_high_s, r.sensor_mwh), 4, ours.filled())))
            .map_err(err)?
            .label("ecoswarm runs")
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, ours.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}
