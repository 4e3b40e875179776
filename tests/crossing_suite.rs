//! The crossing suite's files (`scenarios/crossing/`) are what `experiments::suite` writes, and
//! each flies under every policy.

mod common;

use ecoswarm::experiments::{fly_suite, load_case, suite};
use ecoswarm::scenario::BUNDLED_SCENARIOS;

#[test]
fn the_crossing_files_are_the_suite_and_every_one_is_valid() {
    let bundled: Vec<(&str, &str)> = BUNDLED_SCENARIOS
        .iter()
        .filter_map(|(path, text)| path.strip_prefix("scenarios/crossing/").and_then(|p| p.strip_suffix(".ron")).map(|name| (name, *text)))
        .collect();
    let generated = suite();
    // Three formations × (left, right, head-on at four speeds, along at the three that differ
    // from the swarm's cruise).
    assert_eq!(generated.len(), 45);
    assert_eq!(bundled.len(), generated.len(), "run `ecoswarm crossing --write-scenarios scenarios/crossing` after changing the suite");
    let hardware = common::load_static().hardware;
    for (name, text) in &generated {
        let file = bundled.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("{name}.ron is not in scenarios/crossing"));
        assert_eq!(file.1, text, "{name}.ron differs from the suite");
        let loaded = load_case(name, text, &hardware).unwrap_or_else(|e| panic!("{e}"));
        let movers = loaded.scenario.obstacles.iter().filter(|o| !o.path.is_empty()).count();
        assert_eq!(movers, loaded.scenario.swarm.agents as usize - 1, "{name}: one mover per follower");
    }
}

#[test]
fn a_case_flies_under_every_policy_and_reports_each() {
    let hardware = common::load_static().hardware;
    let (name, text) = suite().into_iter().find(|(n, _)| n == "v3-left-1.0").expect("the case exists");
    let loaded = load_case(&name, &text, &hardware).unwrap();
    let rows = fly_suite(&[(name.clone(), loaded)], ecoswarm::experiments::Stop::never(), |_| {});
    assert_eq!(rows.iter().map(|r| r.policy).collect::<Vec<_>>(), ["always-on", "leader-triggered", "adaptive"]);
    for r in &rows {
        assert_eq!(r.collisions, 0, "{r:?}");
        assert!(r.reached_destination, "{r:?}");
        assert_eq!(r.followers_sensing_at_end, if r.policy == "always-on" { 2 } else { 0 }, "{r:?}");
    }
}

/// Head-on movers, which hit followers under every policy while a velocity obstacle could be
/// left by slowing down (its horizon's cap), and under leader-triggered while a follower forgot
/// a mover it had seen once its sensor went off: clean under every policy, at the slowest and
/// fastest speeds.
#[test]
fn head_on_movers_are_stepped_aside_from_under_every_policy() {
    let hardware = common::load_static().hardware;
    let cases: Vec<_> = suite().into_iter().filter(|(n, _)| n == "v3-head-on-0.5" || n == "line3-head-on-2.0").collect();
    assert_eq!(cases.len(), 2);
    let loaded: Vec<_> = cases.iter().map(|(name, text)| (name.clone(), load_case(name, text, &hardware).unwrap())).collect();
    for r in fly_suite(&loaded, ecoswarm::experiments::Stop::never(), |_| {}) {
        assert_eq!(r.collisions, 0, "{r:?}");
        assert!(r.min_clearance_m.is_some_and(|c| c > 0.5), "{r:?}");
        assert!(r.reached_destination, "{r:?}");
    }
}

/// A mover the swarm overtakes at 0.5 m/s stops once its follower is 40 m past it: no adaptive
/// follower that switched its sensor on for it is still sensing at the end (flying on, it
/// reached the swarm hovering at the destination as the mission ended). Under leader-triggered
/// this case still collides (a follower stuck behind the mover with its sensor off forgets it;
/// issue 14's note), so that policy is not asserted here.
#[test]
fn a_mover_overtaken_stops_and_leaves_no_follower_sensing() {
    let hardware = common::load_static().hardware;
    let (name, text) = suite().into_iter().find(|(n, _)| n == "line3-along-0.5").expect("the case exists");
    let loaded = load_case(&name, &text, &hardware).unwrap();
    let rows = fly_suite(&[(name, loaded)], ecoswarm::experiments::Stop::never(), |_| {});
    for r in rows.iter().filter(|r| r.policy != "leader-triggered") {
        assert_eq!(r.collisions, 0, "{r:?}");
        assert!(r.reached_destination, "{r:?}");
        assert_eq!(r.followers_sensing_at_end, if r.policy == "always-on" { 2 } else { 0 }, "{r:?}");
    }
}
