//! Sensing policies from outside the crate: a user's own `SensingPolicy`, and choices set
//! between the halves of a tick (`ExternalSensing`, what the Python environment drives).

mod common;

use std::sync::Arc;

use ecoswarm::policy::{Conscious, ExternalSensing, FollowerView, Memory, Observations, SensingPolicy};
use ecoswarm::prelude::*;

/// A built-in policy under another name: every method delegates.
struct Renamed(Policy);

impl SensingPolicy for Renamed {
    fn name(&self) -> &str {
        "renamed"
    }
    fn decide(&self, view: &FollowerView<'_>, memory: &mut Memory) -> Conscious {
        SensingPolicy::decide(&self.0, view, memory)
    }
    fn senses_from_start(&self) -> bool {
        self.0.senses_from_start()
    }
    fn cross_checks(&self) -> bool {
        self.0.cross_checks()
    }
}

/// On while an obstacle on the follower's map is within `within_m`.
struct Near {
    within_m: f32,
}

impl SensingPolicy for Near {
    fn name(&self) -> &str {
        "near"
    }
    fn decide(&self, view: &FollowerView<'_>, _memory: &mut Memory) -> Conscious {
        if view.nearest_obstacle_m().is_some_and(|d| d < self.within_m) { Conscious::High } else { Conscious::Low }
    }
}

fn outputs(mut sim: Simulation) -> RunOutputs {
    sim.run();
    sim.outputs().unwrap()
}

/// `summary.json` with its `policy` field taken out.
fn without_policy(json: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(json).unwrap();
    v.as_object_mut().unwrap().remove("policy");
    v
}

#[test]
fn a_users_policy_that_delegates_to_a_built_in_gives_the_built_ins_run_under_its_own_name() {
    let loaded = common::load_paper("dynamic_s1.ron");
    for policy in Policy::ALL {
        let own = outputs(Simulation::builder(&loaded).policy(Renamed(policy)).build());
        let built_in = outputs(Simulation::new(&loaded, Some(policy), None));
        assert_eq!(own.agents_csv, built_in.agents_csv, "{policy:?}");
        assert_eq!(own.events_jsonl, built_in.events_jsonl, "{policy:?}");
        assert_eq!(without_policy(&own.summary_json), without_policy(&built_in.summary_json), "{policy:?}");
        let summary: serde_json::Value = serde_json::from_slice(&own.summary_json).unwrap();
        assert_eq!(summary["policy"], "renamed");
    }
}

#[test]
fn a_users_policy_decides_for_the_followers_and_never_for_the_leader() {
    let loaded = common::load_paper("static.ron");
    let never = outputs(Simulation::builder(&loaded).policy(Near { within_m: 0.0 }).build());
    let near = outputs(Simulation::builder(&loaded).policy(Near { within_m: 40.0 }).build());
    let sensor_s = |o: &RunOutputs| {
        let v: serde_json::Value = serde_json::from_slice(&o.summary_json).unwrap();
        v["agents"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| (a["role"].as_str().unwrap().to_string(), a["sensor_on_s"].as_f64().unwrap()))
            .collect::<Vec<_>>()
    };
    let (never, near) = (sensor_s(&never), sensor_s(&near));
    // The leader senses the whole mission under both; a follower that is never asked to sense
    // does not, and one that senses near obstacles does, for part of the mission.
    assert_eq!(never[0].0, "leader");
    assert!(never[0].1 > 400.0 && (never[0].1 - near[0].1).abs() < 1e-9, "{never:?} {near:?}");
    for (a, b) in never[1..].iter().zip(&near[1..]) {
        assert_eq!(a.1, 0.0, "{never:?}");
        assert!(b.1 > 1.0 && b.1 < never[0].1, "{near:?}");
    }
}

#[test]
fn choices_set_between_the_halves_of_each_tick_as_the_papers_rule_would_give_the_adaptive_run() {
    let loaded = common::load_paper("dynamic_s1.ron");
    let adaptive = outputs(Simulation::new(&loaded, Some(Policy::Adaptive), None));
    let external = Arc::new(ExternalSensing::new(loaded.scenario.agent_count() as usize));
    let mut sim = Simulation::builder(&loaded).shared_policy(external.clone()).stepped_in_halves().build();
    let (mut ticks, mut sensing_chosen) = (0, 0);
    while !sim.finished() {
        sim.begin_tick();
        let rows = sim.world.resource::<Observations>().rows.clone();
        assert_eq!(rows.len() as u64, loaded.scenario.agent_count() - 1);
        for o in &rows {
            external.set(o.agent, Some(o.adaptive));
            sensing_chosen += usize::from(o.adaptive);
        }
        sim.end_tick();
        ticks += 1;
    }
    assert_eq!(ticks, sim.total_ticks());
    assert!(sensing_chosen > 100, "the rule chose to sense on {sensing_chosen} follower-ticks");
    let out = sim.outputs().unwrap();
    assert_eq!(out.agents_csv, adaptive.agents_csv);
    assert_eq!(out.events_jsonl, adaptive.events_jsonl);
    assert_eq!(without_policy(&out.summary_json), without_policy(&adaptive.summary_json));
}

#[test]
fn a_follower_chosen_to_sense_every_tick_senses_the_whole_mission() {
    let loaded = common::load_paper("static.ron");
    let external = Arc::new(ExternalSensing::new(loaded.scenario.agent_count() as usize));
    let mut sim = Simulation::builder(&loaded).shared_policy(external.clone()).stepped_in_halves().build();
    external.set(2, Some(true));
    while !sim.finished() {
        sim.end_tick();
    }
    let summary = sim.summary();
    let on = |id: u32| summary.agents.iter().find(|a| a.id == id).unwrap().sensor_on_s;
    assert!((on(2) - on(1)).abs() <= 0.1 + 1e-9, "follower 2 {} s, leader {} s", on(2), on(1));
    assert!(on(3) < 0.5 * on(1), "follower 3 on {} s: the paper's rule, not chosen", on(3));
}

#[test]
fn a_run_stepped_in_halves_gives_the_bytes_of_whole_ticks() {
    let loaded = common::load_paper("dynamic_s3.ron");
    let whole = outputs(Simulation::new(&loaded, Some(Policy::Adaptive), None));
    let halves = outputs(Simulation::builder(&loaded).policy(Policy::Adaptive).stepped_in_halves().build());
    assert_eq!(halves, whole);
}
