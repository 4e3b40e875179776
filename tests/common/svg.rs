//! Reading plotters' SVG output in tests: element attributes, the legend box, and what is drawn
//! outside it.

/// Attribute `name` of a tag's text (`x="12"` → 12).
pub fn attr(tag: &str, name: &str) -> Option<f64> {
    let tag = format!(" {tag}");
    let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[at..at + tag[at..].find('"')?].parse().ok()
}

/// Every `<kind ...>` tag's text (between the name and `>`).
pub fn tags<'a>(svg: &'a str, kind: &str) -> Vec<&'a str> {
    svg.split(&format!("<{kind} ")).skip(1).map(|t| &t[..t.find('>').unwrap_or(t.len())]).collect()
}

/// A `points="x,y x,y"` list.
fn points(tag: &str) -> Vec<(f64, f64)> {
    let Some(at) = tag.find("points=\"") else { return Vec::new() };
    let list = &tag[at + 8..];
    list[..list.find('"').unwrap_or(list.len())]
        .split_whitespace()
        .filter_map(|p| p.split_once(','))
        .filter_map(|(x, y)| Some((x.parse().ok()?, y.parse().ok()?)))
        .collect()
}

/// The legend: the one bordered rectangle without a fill, as (x0, y0, x1, y1) px.
pub fn legend_box(svg: &str) -> (f64, f64, f64, f64) {
    let boxes: Vec<_> = tags(svg, "rect").into_iter().filter(|t| t.contains("fill=\"none\"") && t.contains("stroke=\"#000000\"")).collect();
    assert_eq!(boxes.len(), 1, "one legend box: {boxes:?}");
    let t = boxes[0];
    let (x, y) = (attr(t, "x").unwrap(), attr(t, "y").unwrap());
    (x, y, x + attr(t, "width").unwrap(), y + attr(t, "height").unwrap())
}

/// Extents (x0, y0, x1, y1) of every drawn shape (lines, polylines, polygons, circles,
/// rectangles; not text), but the page's background.
pub fn shapes(svg: &str) -> Vec<(f64, f64, f64, f64)> {
    let (w, h) = {
        let head = tags(svg, "svg")[0];
        (attr(head, "width").unwrap(), attr(head, "height").unwrap())
    };
    let mut all = Vec::new();
    let bound =
        |ps: &[(f64, f64)]| ps.iter().fold((f64::MAX, f64::MAX, f64::MIN, f64::MIN), |b, p| (b.0.min(p.0), b.1.min(p.1), b.2.max(p.0), b.3.max(p.1)));
    for kind in ["polyline", "polygon"] {
        all.extend(tags(svg, kind).into_iter().map(points).filter(|p| !p.is_empty()).map(|p| bound(&p)));
    }
    for t in tags(svg, "line") {
        let (x1, y1, x2, y2) = (attr(t, "x1").unwrap(), attr(t, "y1").unwrap(), attr(t, "x2").unwrap(), attr(t, "y2").unwrap());
        all.push((x1.min(x2), y1.min(y2), x1.max(x2), y1.max(y2)));
    }
    for t in tags(svg, "circle") {
        let (x, y, r) = (attr(t, "cx").unwrap(), attr(t, "cy").unwrap(), attr(t, "r").unwrap());
        all.push((x - r, y - r, x + r, y + r));
    }
    for t in tags(svg, "rect") {
        let (x, y) = (attr(t, "x").unwrap(), attr(t, "y").unwrap());
        let (rw, rh) = (attr(t, "width").unwrap(), attr(t, "height").unwrap());
        if !(x == 0.0 && y == 0.0 && rw >= w && rh >= h) {
            all.push((x, y, x + rw, y + rh));
        }
    }
    all
}

/// Asserts the legend box covers nothing: every shape is either inside it (its swatches) or
/// wholly left of it.
pub fn assert_legend_clear(name: &str, svg: &str) {
    let (x0, y0, x1, y1) = legend_box(svg);
    let inside = |s: &(f64, f64, f64, f64)| s.0 >= x0 && s.1 >= y0 && s.2 <= x1 && s.3 <= y1;
    let shapes = shapes(svg);
    let data: Vec<_> = shapes.iter().filter(|s| !inside(s)).collect();
    assert!(data.len() > 3, "{name}: no shapes drawn");
    let rightmost = data.iter().map(|s| s.2).fold(f64::MIN, f64::max);
    assert!(rightmost < x0, "{name}: a shape reaches x {rightmost}, under the legend at x {x0}–{x1}");
}
