//! Pictures and the replay page: valid PNG and SVG with the expected series, and the page played
//! in a real headless browser (Debian's chromium: ignored by default, `.ci/run` installs chromium
//! and runs it with `cargo test --release --test plots_replay -- --ignored`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn run_with(args: &[&str], out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .args(["run", common::scenario("scenarios/paper/dynamic_s2.ron").to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .args(args)
        .status()
        .unwrap();
    assert!(status.success());
}

/// Distinct colours in a PNG, and its size.
fn png_colours(path: &Path) -> (usize, (u32, u32)) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    (colours.len(), img.dimensions())
}

#[test]
fn run_plots_are_valid_png_and_svg_with_their_series() {
    let dir = tempfile::tempdir().unwrap();
    run_with(&["--plots"], dir.path());
    for (name, series) in [
        ("trajectories", vec!["agent 1", "agent 2", "agent 3", "sensor on", "x (m)"]),
        ("separation", vec!["agent 1", "agent 3", "time (s)", "distance (m)"]),
        ("energy", vec!["sensor", "compute", "radio", "energy (mWh)"]),
    ] {
        let (colours, size) = png_colours(&dir.path().join(format!("{name}.png")));
        assert!(colours > 8 && size.0 >= 800, "{name}.png: {colours} colours, {size:?}");
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{name}.svg is not an SVG document");
        for s in series {
            assert!(svg.contains(s), "{name}.svg has no {s:?}");
        }
    }
    // The energy plot labels each bar group under its own centre, with its agent's id.
    let svg = std::fs::read_to_string(dir.path().join("energy.svg")).unwrap();
    let attr = |tag: &str, name: &str| -> f64 { common::svg::attr(tag, name).unwrap_or_else(|| panic!("no {name} in {tag}")) };
    let mut groups: Vec<(f64, f64)> = Vec::new();
    for colour in ["#D62728", "#1F77B4", "#2CA02C"] {
        let mut bars: Vec<(f64, f64)> = svg
            .split("<rect ")
            .skip(1)
            .map(|t| &t[..t.find('>').unwrap()])
            .filter(|t| t.contains(&format!("fill=\"{colour}\"")) && !t.contains("stroke=\"#000000\""))
            .map(|t| (attr(t, "x"), attr(t, "x") + attr(t, "width")))
            .filter(|b| b.1 - b.0 > 20.0)
            .collect();
        bars.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(bars.len(), 3, "{colour} bars: {bars:?}");
        if groups.is_empty() {
            groups = bars;
        } else {
            groups.iter_mut().zip(bars).for_each(|(g, b)| *g = (g.0.min(b.0), g.1.max(b.1)));
        }
    }
    let labels: Vec<(String, f64)> = svg
        .split("<text ")
        .skip(1)
        .map(|t| (t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim().to_string(), attr(t, "x")))
        .filter(|(text, _)| ["1", "2", "3"].contains(&text.as_str()))
        .collect();
    assert_eq!(labels.iter().map(|l| l.0.as_str()).collect::<Vec<_>>(), ["1", "2", "3"], "{labels:?}");
    for ((_, x), (lo, hi)) in labels.iter().zip(&groups) {
        assert!((x - (lo + hi) / 2.0).abs() <= 3.0, "label at {x} for the group {lo}–{hi}");
    }
    // No legend covers data: every shape but its own swatches lies left of it.
    for name in ["trajectories", "separation", "energy"] {
        common::svg::assert_legend_clear(name, &std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap());
    }
    let svg = std::fs::read_to_string(dir.path().join("trajectories.svg")).unwrap();
    let (legend_x, ..) = common::svg::legend_box(&svg);
    let outside = |kind: &str| -> Vec<&str> {
        common::svg::tags(&svg, kind)
            .into_iter()
            .filter(|t| common::svg::attr(t, "cx").or(common::svg::attr(t, "x1")).is_some_and(|x| x < legend_x))
            .collect()
    };
    // Three agents' paths, the obstacles as polygons, a start ring per agent and the
    // destination's cross (two strokes 3 px wide).
    assert!(svg.matches("<polyline").count() >= 3 + 2, "paths and moving-obstacle traces");
    assert!(svg.contains("<polygon"), "obstacles");
    assert_eq!(outside("circle").len(), 3, "one start marker per agent");
    assert_eq!(outside("line").into_iter().filter(|t| t.contains("stroke-width=\"3\"")).count(), 2, "the destination's cross");
    // The separation plot draws agent k wider than agent k + 1, so a line lying on another
    // still shows round it.
    let svg = std::fs::read_to_string(dir.path().join("separation.svg")).unwrap();
    // (plotters may split one series into several polylines: one width per colour, in order.)
    let mut widths: Vec<(&str, f64)> = Vec::new();
    for t in common::svg::tags(&svg, "polyline") {
        let Some(colour) = ["#1F77B4", "#FF7F0E", "#2CA02C"].into_iter().find(|c| t.contains(&format!("stroke=\"{c}\""))) else { continue };
        let long = t.split("points=\"").nth(1).is_some_and(|p| p.split_whitespace().count() > 2);
        if long && !widths.iter().any(|w| w.0 == colour) {
            widths.push((colour, common::svg::attr(t, "stroke-width").unwrap()));
        }
    }
    let widths: Vec<f64> = widths.into_iter().map(|w| w.1).collect();
    assert_eq!(widths.len(), 3, "one line per agent: {widths:?}");
    assert!(widths.windows(2).all(|w| w[0] > w[1]), "widths {widths:?}");
}

#[test]
fn more_than_ten_agents_are_drawn_by_swarm_and_role() {
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .args(["run", common::scenario("scenarios/scale/two_swarms.ron").to_str().unwrap(), "--quiet", "--plots", "--out"])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    for name in ["trajectories", "separation"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        common::svg::assert_legend_clear(name, &svg);
        // 21 agents in a quadtree (1 + 4 sub-leaders + 16), 9 in a V.
        for group in ["swarm 1 leader", "swarm 1 sub-leaders (4)", "swarm 1 followers (16)", "swarm 2 leader", "swarm 2 followers (8)"] {
            assert!(svg.contains(group), "{name}.svg has no {group:?}");
        }
        assert!(!svg.contains("agent 11"), "{name}.svg lists agents one by one");
    }
    let svg = std::fs::read_to_string(dir.path().join("trajectories.svg")).unwrap();
    let (legend_x, ..) = common::svg::legend_box(&svg);
    let starts = common::svg::tags(&svg, "circle").into_iter().filter(|t| common::svg::attr(t, "cx").is_some_and(|x| x < legend_x)).count();
    assert_eq!(starts, 30, "a start marker per agent");
    assert_eq!(
        common::svg::tags(&svg, "line").into_iter().filter(|t| t.contains("stroke-width=\"3\"")).count(),
        2 * 2 + 2,
        "two destinations' crosses and the legend's"
    );
}

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].iter().map(PathBuf::from).find(|p| p.exists())
}

fn headless(page: &Path, args: &[&str], fragment: &str) -> (String, String) {
    let url = format!("file://{}{fragment}", page.display());
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(chromium().unwrap())
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=3000"])
        // No network here: without these chromium keeps trying to reach its services.
        .args(["--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .arg(&url)
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The replay's own state element after load: agents' canvas positions at the shown frame.
fn page_state(dom: &str) -> serde_json::Value {
    let start = dom.find("<pre id=\"state\">").expect("state element") + "<pre id=\"state\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    serde_json::from_str(&dom[start..end].replace("&quot;", "\"")).unwrap()
}

#[test]
#[ignore = "needs chromium"]
fn the_replay_page_plays_in_a_headless_browser() {
    assert!(chromium().is_some(), "the replay test needs Debian's chromium (apt-get install chromium); .ci/run installs it");
    let dir = tempfile::tempdir().unwrap();
    run_with(&["--replay"], dir.path());
    let page = dir.path().join("replay.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"), "the page needs no network");
    let (dom0, log0) = headless(&page, &["--dump-dom"], "#frame=0");
    let (dom1, log1) = headless(&page, &["--dump-dom"], "#frame=300");
    for (dom, log) in [(&dom0, &log0), (&dom1, &log1)] {
        assert!(dom.contains("<pre id=\"errors\"></pre>"), "the page caught errors: {dom}");
        assert!(!log.contains("Uncaught") && !log.lines().any(|l| l.contains("CONSOLE") && l.contains("rror")), "console errors: {log}");
    }
    let (s0, s1) = (page_state(&dom0), page_state(&dom1));
    assert_eq!(s0["frame"], 0);
    assert_eq!(s1["frame"], 300);
    let x = |s: &serde_json::Value, k: usize| s["agents"][k][1].as_f64().unwrap();
    for k in 0..3 {
        assert!(x(&s1, k) > x(&s0, k) + 100.0, "agent {} moved on the canvas: {} → {}", k + 1, x(&s0, k), x(&s1, k));
    }
    // The world fits the canvas: it fills it along one axis and is centred along both.
    let v = |s: &serde_json::Value, key: &str, k: usize| s[key][k].as_f64().unwrap();
    let (w, h) = (v(&s0, "canvas", 0), v(&s0, "canvas", 1));
    let [x0, y0, x1, y1] = [0, 1, 2, 3].map(|k| v(&s0, "world_px", k));
    assert!((x1 - x0) / w > 0.9 || (y1 - y0) / h > 0.9, "the world {x0},{y0}–{x1},{y1} does not fill the {w}×{h} canvas");
    assert!((x0 - (w - x1)).abs() <= 2.0 && (y0 - (h - y1)).abs() <= 2.0, "the world {x0},{y0}–{x1},{y1} is not centred in {w}×{h}");
    assert!(s0["scale_bar_m"].as_f64().unwrap() >= 10.0, "{s0}");
    // Pointing at agent 2 shows its id.
    let (ax, ay) = (s1["agents"][1][1].as_f64().unwrap(), s1["agents"][1][2].as_f64().unwrap());
    let (dom, _) = headless(&page, &["--dump-dom"], &format!("#frame=300&hover={},{}", ax.round(), ay.round()));
    assert_eq!(page_state(&dom)["hovered"], 2, "{}", page_state(&dom));
    // "#autoplay" plays it: the clock has advanced.
    let (dom, _) = headless(&page, &["--dump-dom"], "#autoplay");
    let played = page_state(&dom);
    assert!(played["t_s"].as_f64().unwrap() > 1.0 && played["playing"] == true, "{played}");
    let shot = dir.path().join("replay.png");
    headless(&page, &["--window-size=1040,900", &format!("--screenshot={}", shot.display())], "#frame=300");
    let (colours, size) = png_colours(&shot);
    assert_eq!(size, (1040, 900));
    assert!(colours > 20, "the screenshot is blank ({colours} colours)");
    // In the picture, what is drawn (obstacles, trails, agents, the destination) spans most of
    // the canvas's width: the world is not squeezed into a corner.
    let img = image::open(&shot).unwrap().to_rgb8();
    let drawn: Vec<u32> = img
        .enumerate_pixels()
        .filter(|(_, y, _)| *y > 120 && *y < 120 + h as u32)
        .filter(|(_, _, p)| {
            let [r, g, b] = p.0;
            let grey = r.abs_diff(g) < 12 && g.abs_diff(b) < 12;
            !grey || r < 200
        })
        .map(|(x, _, _)| x)
        .collect();
    let (min, max) = (drawn.iter().min().copied().unwrap_or(0), drawn.iter().max().copied().unwrap_or(0));
    assert!(f64::from(max - min) > 0.6 * w, "drawn pixels span x {min}–{max} of a {w} px canvas");
}
