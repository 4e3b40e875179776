//! The crowded paper world of `ecoswarm bench` and the criterion benches: the static paper
//! scenario with very many followers, obstacle 1 in the leader's view from the first tick, under
//! the paper's scheme (`mode.sense_unseen_path` off).

use crate::scenario::{FormationSpec, LoadedScenario};

/// Turns the paper's static scenario into `followers` followers in `formation` (named `label`),
/// for a run of `ticks` ticks.
pub fn crowd_paper_world(loaded: &mut LoadedScenario, label: &str, formation: FormationSpec, followers: u32, ticks: u64) -> Result<(), String> {
    let s = &mut loaded.scenario;
    s.name = format!("bench-{label}-{followers}");
    s.swarm.agents = followers + 1;
    s.swarm.formation = formation;
    // The formation starts 100 m from the plane's south-west corner, nobody ahead of the
    // leader; the paper's obstacles keep their places relative to the leader's path, moved
    // 100 m closer so that the leader sees obstacle 1 (then 60 m ahead) from the first tick and
    // every follower has detections to translate.
    let slots = crate::formation::slot_positions(&s.swarm.formation, followers as usize);
    let behind = slots.iter().map(|p| -p.x).fold(0.0f32, f32::max);
    let across = slots.iter().map(|p| p.y.abs()).fold(0.0f32, f32::max);
    let (x0, y0) = (s.swarm.start.x, s.swarm.start.y);
    s.swarm.start.x = 100.0 + behind;
    s.swarm.start.y = 100.0 + across;
    let shift = glam::Vec2::new(s.swarm.start.x - x0 - 100.0, s.swarm.start.y - y0);
    for w in &mut s.destination {
        w.x += shift.x;
        w.y += shift.y;
    }
    for o in &mut s.obstacles {
        o.at.x += shift.x;
        o.at.y += shift.y;
    }
    s.arena.width_m = s.destination.iter().map(|w| w.x).fold(s.swarm.start.x, f32::max) + 500.0;
    s.arena.height_m = 2.0 * (s.swarm.start.y) + 500.0;
    crate::scenario::validate(s).map_err(|p| format!("bench scenario: {}: {}", p.field, p.message))?;
    // Every link in range: the bench measures the simulator, not the radio's reach.
    s.radio.range_m = Some(1.0e7);
    s.output.record_every_ticks = 100;
    // The paper's scheme: followers trust the translated map. With the coverage rule on, a
    // crowd far wider than the leader's view would mostly sense, and the bench would time
    // sensing, not the low-conscious path.
    s.mode.sense_unseen_path = false;
    s.duration_s = (ticks as f64 / f64::from(s.ticks_per_second)).max(1.0) + 1.0;
    Ok(())
}

/// Splits the crowded world's followers into `swarms` swarms side by side (north of the first),
/// each with its own leader, a copy of the paper's obstacles and its own destination, all on
/// the same mission: the first swarm keeps the remainder of an uneven split.
pub fn split_into_swarms(loaded: &mut LoadedScenario, swarms: u32) -> Result<(), String> {
    match swarms {
        0 => return Err("the followers need at least one swarm (got 0)".into()),
        1 => return Ok(()),
        _ => {}
    }
    let s = &mut loaded.scenario;
    let followers = s.swarm.agents - 1;
    if followers < swarms {
        return Err(format!("{followers} followers cannot make {swarms} swarms of at least one"));
    }
    let each = followers / swarms;
    s.swarm.agents = followers - each * (swarms - 1) + 1;
    // One swarm's width plus room for a bypass between neighbours, m.
    let slots = crate::formation::slot_positions(&s.swarm.formation, s.swarm.agents as usize - 1);
    let across = slots.iter().map(|p| p.y.abs()).fold(0.0f32, f32::max);
    let pitch = 2.0 * across + 4.0 * s.swarm.safe_distance_m + 60.0;
    let obstacles = s.obstacles.clone();
    for k in 1..swarms {
        let dy = k as f32 * pitch;
        s.more_swarms.push(crate::scenario::MoreSwarmSpec {
            formation: s.swarm.formation.clone(),
            agents: each + 1,
            start: crate::scenario::PoseSpec { y: s.swarm.start.y + dy, ..s.swarm.start },
            destination: Some(s.destination.iter().map(|w| crate::scenario::Waypoint { y: w.y + dy, ..*w }).collect()),
        });
        s.obstacles.extend(obstacles.iter().map(|o| {
            let mut o = o.clone();
            o.at.y += dy;
            o.path.iter_mut().for_each(|w| w.y += dy);
            o
        }));
    }
    s.name = format!("{}-{swarms}-swarms", s.name);
    s.arena.height_m += (swarms - 1) as f32 * pitch;
    crate::scenario::validate(s).map_err(|p| format!("bench scenario: {}: {}", p.field, p.message))
}
