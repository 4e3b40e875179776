//! Legends that never cover data: a column of their own on the right of the picture, as wide as
//! the longest label needs, so the chart is drawn in what is left.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::err;

/// How an entry is drawn beside its label.
#[derive(Debug, Clone, Copy)]
pub enum Swatch {
    /// A line segment, `width` px.
    Line(RGBAColor, u32),
    /// A dashed line segment.
    Dashed(RGBColor),
    /// A filled square (bars, obstacles).
    Square(RGBAColor),
    /// A filled circle.
    Dot(RGBColor),
    /// A hollow circle (start positions).
    Ring(RGBColor),
    /// A cross (destinations).
    Cross(RGBColor),
    /// A filled triangle.
    Triangle(RGBColor),
}

/// One legend line.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    pub label: String,
    pub swatch: Swatch,
}

impl LegendEntry {
    pub fn new(label: impl Into<String>, swatch: Swatch) -> Self {
        Self { label: label.into(), swatch }
    }
}

/// Height of one legend line, px.
const ROW_PX: i32 = 20;
/// Label size, px.
const FONT_PX: u32 = 14;
/// Top of the legend box below the area's top, px (level with the chart's top edge).
const TOP_PX: i32 = 12;

/// Width the column needs for `entries`, px: swatch, gap, the longest label (DejaVu Sans at
/// 14 px averages under 8 px a character), margins.
fn column_width(entries: &[LegendEntry]) -> u32 {
    let longest = entries.iter().map(|e| e.label.chars().count()).max().unwrap_or(0) as u32;
    (16 + 26 + 8 + longest * 8 + 12).clamp(110, 320)
}

/// Splits a legend column off the right of `area`, draws `entries` in a bordered box at its
/// top, and returns the rest for the chart. No entries: the whole area, untouched. Entries
/// beyond the column's height are summed up in a last "… and N more" line.
pub fn legend_column<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, entries: &[LegendEntry]) -> Result<DrawingArea<DB, Shift>, String> {
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let (w, h) = area.dim_in_pixel();
    let width = column_width(entries).min(w / 3);
    let (chart, column) = area.split_horizontally(w - width);
    let fits = ((h as i32 - 2 * TOP_PX - 12) / ROW_PX).max(1) as usize;
    let (shown, more) = if entries.len() > fits { (&entries[..fits - 1], entries.len() - (fits - 1)) } else { (entries, 0) };
    let rows = shown.len() + usize::from(more > 0);
    let (x0, y0) = (4, TOP_PX);
    let box_bottom = y0 + rows as i32 * ROW_PX + 8;
    column.draw(&Rectangle::new([(x0, y0), (width as i32 - 6, box_bottom)], ShapeStyle::from(&WHITE).filled())).map_err(err)?;
    column.draw(&Rectangle::new([(x0, y0), (width as i32 - 6, box_bottom)], BLACK.stroke_width(1))).map_err(err)?;
    let text = TextStyle::from(("sans-serif", FONT_PX).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, entry) in shown.iter().enumerate() {
        let y = y0 + 4 + ROW_PX / 2 + k as i32 * ROW_PX;
        draw_swatch(&column, entry.swatch, (x0 + 8, y))?;
        column.draw(&Text::new(entry.label.clone(), (x0 + 40, y), text.clone())).map_err(err)?;
    }
    if more > 0 {
        let y = y0 + 4 + ROW_PX / 2 + shown.len() as i32 * ROW_PX;
        column.draw(&Text::new(format!("… and {more} more"), (x0 + 40, y), text)).map_err(err)?;
    }
    Ok(chart)
}

/// Draws `swatch` 26 px wide starting at `(x, y)` (its vertical centre).
fn draw_swatch<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, swatch: Swatch, (x, y): (i32, i32)) -> Result<(), String> {
    let segment = vec![(x, y), (x + 26, y)];
    match swatch {
        Swatch::Line(colour, width) => area.draw(&PathElement::new(segment, colour.stroke_width(width))),
        Swatch::Dashed(colour) => {
            for k in 0..3 {
                area.draw(&PathElement::new(vec![(x + k * 10, y), (x + k * 10 + 6, y)], colour.stroke_width(2))).map_err(err)?;
            }
            Ok(())
        }
        Swatch::Square(colour) => area.draw(&Rectangle::new([(x + 6, y - 7), (x + 20, y + 7)], colour.filled())),
        Swatch::Dot(colour) => area.draw(&Circle::new((x + 13, y), 4, colour.filled())),
        Swatch::Ring(colour) => area.draw(&Circle::new((x + 13, y), 5, colour.stroke_width(2))),
        Swatch::Cross(colour) => area.draw(&Cross::new((x + 13, y), 6, colour.stroke_width(3))),
        Swatch::Triangle(colour) => area.draw(&TriangleMarker::new((x + 13, y), 6, colour.filled())),
    }
    .map_err(err)
}
