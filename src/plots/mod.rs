//! Pictures of runs, like the paper's: trajectories with obstacles and the stretches where a
//! sensor was on (Figures 5 and 6), each agent's distance to its nearest neighbour (Figure 7),
//! energy per agent and component (Figure 8), and for `reproduce` the Figure 8 bars beside the
//! paper's and Figure 9, and for `endurance` battery over time and mission life. Each is written as PNG and SVG with plotters, text in the bundled
//! DejaVu Sans (`assets/fonts/`, compiled in), so no system font is needed.

mod cast;
mod endurance;
mod legend;
mod reproduce;
mod run;

pub use endurance::plot_endurance;
pub use reproduce::{plot_figure8, plot_figure9};
pub use run::{RunPlotData, outline, outline_at_origin, plot_run};

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

/// The font every plot's text is set in.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the bundled font as plotters' `sans-serif` (once per process).
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

pub use cast::{INDIVIDUAL_MAX, series_colour};

/// A tick label without spurious decimals: `3`, not `3.0`; `2.5` and `0.25` stay as they are.
pub fn tick(x: f64) -> String {
    let scale = x.abs().max(1.0);
    if (x - x.round()).abs() < 1e-6 * scale {
        return format!("{:.0}", x.round());
    }
    let text = format!("{x:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A plot failed to draw or write.
#[derive(Debug, thiserror::Error)]
#[error("plot {file}: {message}")]
pub struct PlotError {
    pub file: PathBuf,
    pub message: String,
}

/// A picture that can be drawn on any plotters backend.
pub trait Figure {
    /// Pixels.
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Draws `figure` into `dir/name.png` and `dir/name.svg`; returns both paths. Each file is drawn
/// beside its final name and renamed into place.
pub fn write_png_and_svg(dir: &Path, name: &str, figure: &impl Figure) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let fail = |file: &Path, message: String| PlotError { file: file.to_path_buf(), message };
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    let tmp_png = dir.join(format!(".{name}.tmp.png"));
    {
        let root = BitMapBackend::new(&tmp_png, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(|m| fail(&png, m))?;
        root.present().map_err(|e| fail(&png, e.to_string()))?;
    }
    std::fs::rename(&tmp_png, &png).map_err(|e| fail(&png, e.to_string()))?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(|m| fail(&svg, m))?;
        root.present().map_err(|e| fail(&svg, e.to_string()))?;
    }
    crate::telemetry::write_files(dir, &[(&format!("{name}.svg"), text.as_bytes())]).map_err(|e| fail(&svg, e.to_string()))?;
    Ok(vec![png, svg])
}

/// Line width of series `k` of `n`, px: up to ten, the first widest, so a line lying on another
/// still shows round it; beyond ten, all 1 px.
pub fn nested_width(k: usize, n: usize) -> u32 {
    if n > INDIVIDUAL_MAX {
        return 1;
    }
    let step = if n <= 4 { 2 } else { 1 };
    2 + step * n.saturating_sub(1 + k) as u32
}

/// `area` with `caption` across its top, in the plots' caption font; the rest is returned.
fn titled<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, caption: &str) -> Result<DrawingArea<DB, Shift>, String> {
    area.titled(caption, ("sans-serif", 22)).map_err(err)
}

/// Plotters' error as text.
fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn tick_labels_carry_no_spurious_decimals() {
        assert_eq!(tick(3.0), "3");
        assert_eq!(tick(-20.0), "-20");
        assert_eq!(tick(1500.0000001), "1500");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(0.1 + 0.2), "0.3");
    }
}
