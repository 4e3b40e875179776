//! Pictures of runs, like the paper's: trajectories with obstacles and the stretches where a
//! sensor was on (Figures 5 and 6), each agent's distance to its nearest neighbour (Figure 7),
//! energy per agent and component (Figure 8), and for `reproduce` the Figure 8 bars beside the
//! paper's and Figure 9, and for `endurance` battery over time and mission life. Each is written as PNG and SVG with plotters, text in the bundled
//! DejaVu Sans (`assets/fonts/`, compiled in), so no system font is needed.

mod endurance;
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

/// Agents drawn at most in a run's plots (the lowest ids).
pub const MAX_AGENTS_PLOTTED: usize = 40;

/// The colour of agent `k` (0 = the leader).
pub fn agent_colour(k: usize) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
        RGBColor(188, 189, 34),
    ];
    COLOURS[k % COLOURS.len()]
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

/// Plotters' error as text.
fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}
