//! Semantic checks: every number finite and in range, and a physically possible start
//! (no agent inside an obstacle or another agent, destinations outside obstacles).

use glam::Vec2;
use parry2d::math::Pose;

use super::{FaultSpec, FieldProblem, HardwareProfile, Scenario, ShapeSpec};
use crate::formation::slot_positions;
use crate::geometry::{convex_hull, rotate};
use crate::obstacles::build_shape;

/// Most agents one scenario may hold.
pub const MAX_AGENTS: u32 = 4_000_000;

type Check = Result<(), FieldProblem>;

fn positive(field: &str, v: f64) -> Check {
    if !v.is_finite() {
        Err(FieldProblem::new(field, format!("must be a finite number (got {v})")))
    } else if v <= 0.0 {
        Err(FieldProblem::new(field, format!("must be positive (got {v})")))
    } else {
        Ok(())
    }
}

fn non_negative(field: &str, v: f64) -> Check {
    if !v.is_finite() || v < 0.0 { Err(FieldProblem::new(field, format!("must be a finite number ≥ 0 (got {v})"))) } else { Ok(()) }
}

fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() { Ok(()) } else { Err(FieldProblem::new(field, format!("must be a finite number (got {v})"))) }
}

fn inside_arena(field: &str, p: Vec2, s: &Scenario) -> Check {
    if p.x < 0.0 || p.y < 0.0 || p.x > s.arena.width_m || p.y > s.arena.height_m {
        Err(FieldProblem::new(field, format!("({}, {}) is outside the {} × {} m arena", p.x, p.y, s.arena.width_m, s.arena.height_m)))
    } else {
        Ok(())
    }
}

/// Checks a parsed scenario; the first problem found is returned.
pub fn validate(s: &Scenario) -> Check {
    if s.name.trim().is_empty() {
        return Err(FieldProblem::new("name", "must not be empty"));
    }
    if s.ticks_per_second == 0 || s.ticks_per_second > 1000 {
        return Err(FieldProblem::new("ticks_per_second", format!("must be 1 to 1000 (got {})", s.ticks_per_second)));
    }
    positive("duration_s", s.duration_s)?;
    let ticks = (s.duration_s * f64::from(s.ticks_per_second)).round();
    if ticks < 1.0 {
        return Err(FieldProblem::new("duration_s", "is shorter than one tick"));
    }
    // The energy ledgers count ticks in 32 bits.
    if ticks > f64::from(u32::MAX) {
        return Err(FieldProblem::new(
            "duration_s",
            format!("is {ticks} ticks at {} per second, more than the {} a mission may last", s.ticks_per_second, u32::MAX),
        ));
    }
    positive("arena.width_m", s.arena.width_m.into())?;
    positive("arena.height_m", s.arena.height_m.into())?;
    validate_swarm(s)?;
    validate_sensing(s)?;
    validate_obstacles(s)?;
    validate_destinations(s)?;
    validate_start(s)?;
    if s.output.record_every_ticks == 0 {
        return Err(FieldProblem::new("output.record_every_ticks", "must be at least 1"));
    }
    Ok(())
}

fn validate_swarm(s: &Scenario) -> Check {
    let w = &s.swarm;
    if w.agents == 0 || w.agents > MAX_AGENTS {
        return Err(FieldProblem::new("swarm.agents", format!("must be 1 to {MAX_AGENTS} (got {})", w.agents)));
    }
    validate_formation("swarm", &w.formation)?;
    validate_pose("swarm.start", &w.start)?;
    positive("swarm.cruise_speed_m_s", w.cruise_speed_m_s.into())?;
    if let Some(m) = w.max_speed_m_s {
        positive("swarm.max_speed_m_s", m.into())?;
        if m < w.cruise_speed_m_s {
            return Err(FieldProblem::new("swarm.max_speed_m_s", format!("must be at least cruise_speed_m_s ({m} < {})", w.cruise_speed_m_s)));
        }
    }
    positive("swarm.max_turn_rate_deg_s", w.max_turn_rate_deg_s.into())?;
    positive("swarm.safe_distance_m", w.safe_distance_m.into())?;
    positive("swarm.body_radius_m", w.body_radius_m.into())?;
    positive("swarm.min_separation_m", w.min_separation_m.into())?;
    positive("swarm.slot_gain_per_s", w.slot_gain_per_s.into())?;
    positive("swarm.arrival_radius_m", w.arrival_radius_m.into())?;
    for (k, more) in s.more_swarms.iter().enumerate() {
        let f = |name: &str| format!("more_swarms[{k}].{name}");
        if more.agents == 0 {
            return Err(FieldProblem::new(f("agents"), "must be at least 1"));
        }
        validate_formation(&format!("more_swarms[{k}]"), &more.formation)?;
        validate_pose(&f("start"), &more.start)?;
    }
    if s.agent_count() > u64::from(MAX_AGENTS) {
        let field = if s.more_swarms.is_empty() { "swarm.agents".to_string() } else { format!("more_swarms[{}].agents", s.more_swarms.len() - 1) };
        return Err(FieldProblem::new(field, format!("all swarms together must hold at most {MAX_AGENTS} agents (got {})", s.agent_count())));
    }
    Ok(())
}

fn validate_pose(field: &str, p: &super::PoseSpec) -> Check {
    finite(&format!("{field}.x"), p.x.into())?;
    finite(&format!("{field}.y"), p.y.into())?;
    finite(&format!("{field}.heading_deg"), p.heading_deg.into())
}

/// The formation of the swarm at `swarm` (a field path: `swarm`, `more_swarms[k]`).
fn validate_formation(swarm: &str, formation: &super::FormationSpec) -> Check {
    let f = |name: &str| format!("{swarm}.formation.{name}");
    match *formation {
        super::FormationSpec::V { back_m, lateral_m } => {
            non_negative(&f("back_m"), back_m.into())?;
            positive(&f("lateral_m"), lateral_m.into())
        }
        super::FormationSpec::Line { spacing_m } => positive(&f("spacing_m"), spacing_m.into()),
        super::FormationSpec::Grid { spacing_m, columns } => {
            positive(&f("spacing_m"), spacing_m.into())?;
            if columns == 0 {
                return Err(FieldProblem::new(f("columns"), "must be at least 1"));
            }
            Ok(())
        }
        super::FormationSpec::Tree { branching, spacing_m } => {
            positive(&f("spacing_m"), spacing_m.into())?;
            if !(2..=64).contains(&branching) {
                return Err(FieldProblem::new(f("branching"), format!("must be 2 to 64 (got {branching})")));
            }
            Ok(())
        }
    }
}

fn validate_sensing(s: &Scenario) -> Check {
    positive("sensor.resolution_deg", s.sensor.resolution_deg.into())?;
    if s.sensor.resolution_deg > 90.0 {
        return Err(FieldProblem::new("sensor.resolution_deg", "must be at most 90"));
    }
    non_negative("sensor.fov_half_deg", s.sensor.fov_half_deg.into())?;
    if s.sensor.fov_half_deg > 180.0 {
        return Err(FieldProblem::new("sensor.fov_half_deg", "must be at most 180"));
    }
    let watch = s.sensor.watch_half_deg;
    if !(0.0..=180.0).contains(&watch) {
        return Err(FieldProblem::new("sensor.watch_half_deg", format!("must be between 0 and 180 (got {watch})")));
    }
    if let Some(r) = s.sensor.range_m {
        positive("sensor.range_m", r.into())?;
    }
    if let Some(n) = s.sensor.noise_sigma_m {
        non_negative("sensor.noise_sigma_m", n.into())?;
    }
    positive("sensor.cluster_gap_m", s.sensor.cluster_gap_m.into())?;
    if let Some(r) = s.radio.range_m {
        positive("radio.range_m", r.into())?;
    }
    positive("avoidance.horizon_m", s.avoidance.horizon_m.into())?;
    positive("avoidance.memory_s", s.avoidance.memory_s.into())?;
    positive("avoidance.moving_memory_s", s.avoidance.moving_memory_s.into())?;
    positive("avoidance.rejoin_tolerance_m", s.avoidance.rejoin_tolerance_m.into())?;
    non_negative("avoidance.shadow_depth_m", s.avoidance.shadow_depth_m.into())?;
    positive("mode.timeout_s", s.mode.timeout_s.into())?;
    positive("mode.release_s", s.mode.release_s.into())?;
    non_negative("radio.hop_latency_s", s.radio.hop_latency_s.into())?;
    non_negative("radio.hop_jitter_s", s.radio.hop_jitter_s.into())?;
    non_negative("radio.beacon_period_s", s.radio.beacon_period_s.into())?;
    if s.radio.hop_jitter_s > 10.0 {
        return Err(FieldProblem::new("radio.hop_jitter_s", format!("must be at most 10 s (got {})", s.radio.hop_jitter_s)));
    }
    let fraction = s.radio.max_airtime_fraction;
    if !(fraction > 0.0 && fraction <= 1.0) {
        return Err(FieldProblem::new("radio.max_airtime_fraction", format!("must be above 0 and at most 1 (got {fraction})")));
    }
    if let Some(b) = &s.radio.burst {
        for (name, v) in [("good_to_bad", b.good_to_bad), ("bad_to_good", b.bad_to_good), ("loss_good", b.loss_good), ("loss_bad", b.loss_bad)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(FieldProblem::new(format!("radio.burst.{name}"), format!("must be between 0 and 1 (got {v})")));
            }
        }
    }
    if s.radio.hop_latency_s > 60.0 {
        return Err(FieldProblem::new("radio.hop_latency_s", format!("must be at most 60 s (got {})", s.radio.hop_latency_s)));
    }
    let p = s.radio.loss_probability;
    if !(0.0..=1.0).contains(&p) {
        return Err(FieldProblem::new("radio.loss_probability", format!("must be between 0 and 1 (got {p})")));
    }
    positive("cross_check.threshold_c_m", s.cross_check.threshold_c_m.into())?;
    positive("cross_check.threshold_a_deg", s.cross_check.threshold_a_deg.into())?;
    for (k, f) in s.faults.iter().enumerate() {
        let field = |name: &str| format!("faults[{k}].{name}");
        let agent = match *f {
            FaultSpec::RadioSilence { agent, .. }
            | FaultSpec::AgentLoss { agent, .. }
            | FaultSpec::GpsDrift { agent, .. }
            | FaultSpec::SensorFailure { agent, .. } => agent,
        };
        if agent == 0 || u64::from(agent) > s.agent_count() {
            let swarms = if s.more_swarms.is_empty() { "a swarm".to_string() } else { format!("{} swarms", s.more_swarms.len() + 1) };
            return Err(FieldProblem::new(field("agent"), format!("no agent {agent} in {swarms} of {} agents", s.agent_count())));
        }
        match *f {
            FaultSpec::RadioSilence { from_s, to_s, .. } | FaultSpec::SensorFailure { from_s, to_s, .. } => {
                non_negative(&field("from_s"), from_s)?;
                non_negative(&field("to_s"), to_s)?;
                if to_s < from_s {
                    return Err(FieldProblem::new(field("to_s"), "must not be before from_s"));
                }
            }
            FaultSpec::AgentLoss { at_s, .. } => non_negative(&field("at_s"), at_s)?,
            FaultSpec::GpsDrift { from_s, drift_x_m_s, drift_y_m_s, .. } => {
                non_negative(&field("from_s"), from_s)?;
                finite(&field("drift_x_m_s"), drift_x_m_s.into())?;
                finite(&field("drift_y_m_s"), drift_y_m_s.into())?;
            }
        }
    }
    Ok(())
}

fn validate_obstacles(s: &Scenario) -> Check {
    for (i, o) in s.obstacles.iter().enumerate() {
        let f = |name: &str| format!("obstacles[{i}].{name}");
        match &o.shape {
            ShapeSpec::Circle { radius_m } => positive(&f("shape.radius_m"), (*radius_m).into())?,
            ShapeSpec::Rectangle { width_m, height_m } => {
                positive(&f("shape.width_m"), (*width_m).into())?;
                positive(&f("shape.height_m"), (*height_m).into())?;
            }
            ShapeSpec::Polygon { points } => {
                for (k, p) in points.iter().enumerate() {
                    finite(&f(&format!("shape.points[{k}].x")), p.x.into())?;
                    finite(&f(&format!("shape.points[{k}].y")), p.y.into())?;
                }
                let pts: Vec<Vec2> = points.iter().map(|p| Vec2::new(p.x, p.y)).collect();
                if pts.len() < 3 || convex_hull(&pts).len() != pts.len() {
                    return Err(FieldProblem::new(f("shape.points"), "must be 3 or more vertices of a convex polygon"));
                }
            }
        }
        finite(&f("at.x"), o.at.x.into())?;
        finite(&f("at.y"), o.at.y.into())?;
        finite(&f("at.heading_deg"), o.at.heading_deg.into())?;
        if let Some(t) = o.appears_s {
            non_negative(&f("appears_s"), t)?;
        }
        for (k, w) in o.path.iter().enumerate() {
            non_negative(&f(&format!("path[{k}].t_s")), w.t_s)?;
            finite(&f(&format!("path[{k}].x")), w.x.into())?;
            finite(&f(&format!("path[{k}].y")), w.y.into())?;
            if k > 0 && w.t_s <= o.path[k - 1].t_s {
                return Err(FieldProblem::new(f(&format!("path[{k}].t_s")), "waypoint times must increase"));
            }
        }
    }
    Ok(())
}

fn validate_destinations(s: &Scenario) -> Check {
    if s.route.is_empty() {
        if s.route_loops {
            return Err(FieldProblem::new("loop", "needs a route to loop"));
        }
        validate_waypoints(s, "destination", &s.destination)?;
    } else {
        if !s.destination.is_empty() {
            return Err(FieldProblem::new("route", "give either a destination or a route, not both"));
        }
        if s.route_loops && s.route.len() < 2 {
            return Err(FieldProblem::new("route", "a route that loops needs at least two points"));
        }
        for (k, p) in s.route.iter().enumerate() {
            validate_place(s, &format!("route[{k}]"), Vec2::new(p.x, p.y))?;
        }
    }
    validate_leadership(s)?;
    for (k, more) in s.more_swarms.iter().enumerate() {
        if let Some(own) = &more.destination {
            validate_waypoints(s, &format!("more_swarms[{k}].destination"), own)?;
        }
    }
    Ok(())
}

/// A destination schedule at `field` (`destination`, `more_swarms[k].destination`).
fn validate_waypoints(s: &Scenario, field: &str, waypoints: &[super::Waypoint]) -> Check {
    if waypoints.is_empty() {
        return Err(FieldProblem::new(field, "needs at least one waypoint"));
    }
    for (k, w) in waypoints.iter().enumerate() {
        let f = |name: &str| format!("{field}[{k}].{name}");
        non_negative(&f("t_s"), w.t_s)?;
        finite(&f("x"), w.x.into())?;
        finite(&f("y"), w.y.into())?;
        if k == 0 && w.t_s != 0.0 {
            return Err(FieldProblem::new(f("t_s"), "the first destination must start at t_s: 0"));
        }
        if k > 0 && w.t_s <= waypoints[k - 1].t_s {
            return Err(FieldProblem::new(f("t_s"), "destination times must increase"));
        }
        validate_place(s, &format!("{field}[{k}]"), Vec2::new(w.x, w.y))?;
    }
    Ok(())
}

/// A point to fly to (`field`): finite, in the arena, and farther than the arrival radius from
/// every static obstacle.
fn validate_place(s: &Scenario, field: &str, p: Vec2) -> Check {
    finite(&format!("{field}.x"), p.x.into())?;
    finite(&format!("{field}.y"), p.y.into())?;
    inside_arena(field, p, s)?;
    for (i, o) in s.obstacles.iter().enumerate() {
        if o.path.is_empty() && obstacle_distance(o, p) <= s.swarm.arrival_radius_m {
            return Err(FieldProblem::new(field, format!("lies inside obstacle {}", i + 1)));
        }
    }
    Ok(())
}

/// The leadership rule's figure: a share strictly between 0 and 100 per cent, or a positive time.
fn validate_leadership(s: &Scenario) -> Check {
    use super::Leadership;
    let share = |pct: f64| {
        if pct.is_finite() && pct > 0.0 && pct < 100.0 {
            Ok(())
        } else {
            Err(FieldProblem::new("leadership", format!("the per cent must be between 0 and 100 (got {pct})")))
        }
    };
    match s.leadership {
        Leadership::Fixed => Ok(()),
        Leadership::RotateBelow(pct) | Leadership::RotateBelowRelative(pct) => share(pct),
        Leadership::RotateEvery(t) => positive("leadership", t),
    }
}

/// Distance from `p` to obstacle `o` at its start pose, m (0 inside).
fn obstacle_distance(o: &super::ObstacleSpec, p: Vec2) -> f32 {
    obstacle_at_start(o).map_or(f32::INFINITY, |(shape, pose)| shape.distance_to_point(&pose, p, true))
}

/// An obstacle's shape and its pose where it starts (the first waypoint of a path); `None`
/// for a shape that cannot be built.
fn obstacle_at_start(o: &super::ObstacleSpec) -> Option<(parry2d::shape::SharedShape, Pose)> {
    let start = o.path.first().map_or(Vec2::new(o.at.x, o.at.y), |w| Vec2::new(w.x, w.y));
    build_shape(&o.shape).map(|shape| (shape, Pose::new(start, o.at.heading_deg.to_radians())))
}

fn validate_start(s: &Scenario) -> Check {
    let r = s.swarm.body_radius_m;
    let several = !s.more_swarms.is_empty();
    // (agent id, start position) of every agent of every swarm, when there are several.
    let mut everyone: Vec<(u32, Vec2)> = Vec::new();
    for (k, swarm) in s.swarms().iter().enumerate() {
        let name = if k == 0 { "swarm".to_string() } else { format!("more_swarms[{}]", k - 1) };
        let positions = validate_swarm_start(s, swarm, &name)?;
        if several {
            everyone.extend(positions.into_iter().enumerate().map(|(k, p)| (swarm.first_id + k as u32, p)));
        }
        if swarm.agents > 1 {
            let spacing = match *swarm.formation {
                super::FormationSpec::V { back_m, lateral_m } => back_m.hypot(lateral_m),
                super::FormationSpec::Line { spacing_m } | super::FormationSpec::Grid { spacing_m, .. } => spacing_m,
                // The closest tree slots are half a leaf cell apart on each axis.
                super::FormationSpec::Tree { spacing_m, .. } => spacing_m / 2.0,
            };
            let field = format!("{name}.formation");
            if spacing < 2.0 * r {
                return Err(FieldProblem::new(field, format!("slots {spacing} m apart overlap agents of radius {r} m")));
            }
            if spacing < s.swarm.min_separation_m {
                return Err(FieldProblem::new(
                    field,
                    format!("slots {spacing} m apart are closer than swarm.min_separation_m ({} m)", s.swarm.min_separation_m),
                ));
            }
        }
    }
    // Swarms must start clear of each other (within a swarm the slot spacing sees to it).
    if several {
        let swarms = s.swarm_ranges();
        let swarm_of = |id: u32| swarms.of(id);
        let mut clash: Option<(u32, u32)> = None;
        crate::spatial::for_each_near_pair(&everyone, 2.0 * r, |a, b, delta| {
            if swarm_of(a) != swarm_of(b) && delta.length() <= 2.0 * r {
                let pair = (a.min(b), a.max(b));
                clash = Some(clash.map_or(pair, |c| c.min(pair)));
            }
        });
        if let Some((a, b)) = clash {
            let k = swarm_of(b) - 1;
            return Err(FieldProblem::new(format!("more_swarms[{k}].start"), format!("agent {b} starts on agent {a} of another swarm")));
        }
    }
    Ok(())
}

/// One swarm's start: inside the arena, clear of obstacles. Gives its agents' start positions.
fn validate_swarm_start(s: &Scenario, swarm: &super::SwarmLayout, name: &str) -> Result<Vec<Vec2>, FieldProblem> {
    let start = Vec2::new(swarm.start.x, swarm.start.y);
    let heading = swarm.start.heading_deg.to_radians();
    let positions: Vec<Vec2> =
        std::iter::once(start).chain(slot_positions(swarm.formation, swarm.followers()).into_iter().map(|o| start + rotate(o, heading))).collect();
    let r = s.swarm.body_radius_m;
    for (i, o) in s.obstacles.iter().enumerate() {
        // The shape and its pose are built once per obstacle, not once per agent.
        let Some((shape, pose)) = obstacle_at_start(o) else { continue };
        for (k, &p) in positions.iter().enumerate() {
            if shape.distance_to_point(&pose, p, true) <= r {
                return Err(FieldProblem::new(
                    format!("obstacles[{i}]"),
                    format!("overlaps agent {} at its start position ({}, {})", swarm.first_id + k as u32, p.x, p.y),
                ));
            }
        }
    }
    for (k, &p) in positions.iter().enumerate() {
        // The field's name is written only for an agent outside.
        if let Err(e) = inside_arena("", p, s) {
            let field = if k == 0 { format!("{name}.start") } else { format!("{name}.formation") };
            return Err(FieldProblem::new(field, format!("agent {}: {}", swarm.first_id + k as u32, e.message)));
        }
    }
    Ok(positions)
}

/// Checks a hardware profile's numbers.
pub fn validate_hardware(h: &HardwareProfile) -> Check {
    positive("lidar.power_w", h.lidar.power_w)?;
    positive("lidar.range_m", h.lidar.range_m.into())?;
    non_negative("lidar.range_noise_sigma_m", h.lidar.range_noise_sigma_m.into())?;
    for (name, c) in [("leader_compute", &h.leader_compute), ("follower_compute", &h.follower_compute)] {
        non_negative(&format!("{name}.active_w"), c.active_w)?;
        non_negative(&format!("{name}.idle_w"), c.idle_w)?;
    }
    non_negative("radio.tx_w", h.radio.tx_w)?;
    non_negative("radio.rx_w", h.radio.rx_w)?;
    positive("radio.data_rate_bps", h.radio.data_rate_bps)?;
    positive("radio.range_m", h.radio.range_m.into())?;
    if h.radio.frame_payload_bytes == 0 {
        return Err(FieldProblem::new("radio.frame_payload_bytes", "must be at least 1"));
    }
    positive("battery.capacity_mah", h.battery.capacity_mah)?;
    positive("battery.voltage_v", h.battery.voltage_v)?;
    if let Some(p) = &h.propulsion {
        for (name, value) in [
            ("mass_kg", p.mass_kg),
            ("tip_speed_m_s", p.tip_speed_m_s),
            ("induced_velocity_m_s", p.induced_velocity_m_s),
            ("air_density_kg_m3", p.air_density_kg_m3),
            ("rotor_disc_area_m2", p.rotor_disc_area_m2),
        ] {
            positive(&format!("propulsion.{name}"), value)?;
        }
        for (name, value) in [
            ("blade_profile_w", p.blade_profile_w),
            ("induced_w", p.induced_w),
            ("fuselage_drag_ratio", p.fuselage_drag_ratio),
            ("rotor_solidity", p.rotor_solidity),
        ] {
            non_negative(&format!("propulsion.{name}"), value)?;
        }
    }
    Ok(())
}

/// Every follower's slot within radio range of the agent it follows (the leader, or its parent
/// in a tree), given the hardware profile's range `profile_range_m` unless `radio.range_m` sets
/// one: a follower placed beyond it would never hear its leader and fly as a self-leader.
pub fn validate_links(s: &Scenario, profile_range_m: f32) -> Check {
    let range = s.radio.range_m.unwrap_or(profile_range_m);
    for (k, swarm) in s.swarms().iter().enumerate() {
        let name = if k == 0 { "swarm".to_string() } else { format!("more_swarms[{}]", k - 1) };
        let slots = crate::formation::slots(swarm.formation, swarm.followers());
        let too_far = slots.iter().enumerate().find(|(_, slot)| slot.offset.length() > range);
        if let Some((i, slot)) = too_far {
            let (agent, parent) = (swarm.first_id + i as u32 + 1, swarm.first_id + slot.parent as u32);
            return Err(FieldProblem::new(
                format!("{name}.formation"),
                format!(
                    "agent {agent}'s slot is {:.1} m from agent {parent}, which it follows: beyond the radio range of {range} m, so it would never hear it (make the formation smaller or set radio.range_m)",
                    slot.offset.length()
                ),
            ));
        }
    }
    Ok(())
}
