//! Static obstacles as hard velocity constraints: Algorithm 7 chooses the way around a static
//! obstacle (the preferred velocity); these half-planes only keep the velocity actually flown,
//! after giving way to movers and neighbours, from carrying the agent into one. For each static
//! obstacle of the agent's map whose hull comes within reach, the velocity towards its nearest
//! point `n` (unit) is limited so the gap stays above `wall_radius_m` over the agent horizon τ:
//! `v · n ≤ (d − wall_radius) / τ` (pushing out when already closer).

use glam::Vec2;

use super::neighbours::agent_horizon_s;
use super::orca::HalfPlane;
use crate::agent::SwarmParams;
use crate::frames::MapState;

/// The gap an agent's centre keeps from a static obstacle's hull, m: its body radius plus a
/// quarter of `safe_distance` (half of Algorithm 7's own margin, so the two never fight over a
/// path Algorithm 7 found clear).
pub fn wall_radius_m(swarm: &SwarmParams) -> f32 {
    swarm.body_radius + 0.25 * swarm.safe_distance
}

/// How near a static obstacle's bounding box must come for it to give a wall, m: the gap kept
/// plus what top speed covers over the agent horizon.
pub fn wall_reach_m(swarm: &SwarmParams) -> f32 {
    wall_radius_m(swarm) + swarm.max_speed * agent_horizon_s(swarm)
}

/// Appends to `out` the half-plane of every static obstacle of `map` near enough to `position`
/// to limit a velocity within top speed.
pub fn wall_planes(position: Vec2, map: &MapState, swarm: &SwarmParams, out: &mut Vec<HalfPlane>) {
    let tau = agent_horizon_s(swarm);
    let radius = wall_radius_m(swarm);
    let reach = wall_reach_m(swarm);
    for o in map.obstacles.iter().filter(|o| o.velocity.is_none() && o.bounds_distance(position) <= reach) {
        let Some(q) = crate::geometry::nearest_on_hull(position, &o.hull) else { continue };
        let d = q.distance(position);
        if d > reach || d < 1e-4 || crate::geometry::convex_contains(&o.hull, position) {
            continue;
        }
        let n = (q - position) / d;
        out.push(HalfPlane { point: n * ((d - radius) / tau), direction: n.perp() });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SwarmParams {
        super::super::test_swarm(2.0)
    }

    /// A wall 5 m east of the agent (x = 5, y from −10 to 10): with a gap of 3 m kept over 2 s,
    /// at most (5 − 3) / 2 = 1 m/s eastwards; any speed north or west.
    #[test]
    fn a_wall_limits_only_the_speed_towards_it() {
        let swarm = params();
        assert_eq!(wall_radius_m(&swarm), 3.0);
        let mut map = MapState::default();
        map.observe(&[Vec2::new(5.0, -10.0), Vec2::new(6.0, -10.0), Vec2::new(6.0, 10.0), Vec2::new(5.0, 10.0)], 0.0, None);
        let mut planes = Vec::new();
        wall_planes(Vec2::ZERO, &map, &swarm, &mut planes);
        assert_eq!(planes.len(), 1);
        let p = planes[0];
        assert!(p.violation(Vec2::new(1.0, 0.0)).abs() < 1e-6);
        assert!(p.violation(Vec2::new(1.5, 0.0)) > 0.0);
        assert!(p.violation(Vec2::new(0.9, 2.0)) < 0.0 && p.violation(Vec2::new(-2.0, 0.0)) < 0.0);
        let v = super::super::orca::solve(&planes, 1, swarm.max_speed, Vec2::new(2.0, 0.0));
        assert!((v - Vec2::new(1.0, 0.0)).length() < 1e-5, "{v}");
        // Closer than the gap: it must move away.
        let mut closer = Vec::new();
        wall_planes(Vec2::new(3.0, 0.0), &map, &swarm, &mut closer);
        assert!(closer[0].violation(Vec2::ZERO) > 0.0);
        // Beyond reach (3 + 2 · 2 = 7 m) nothing.
        let mut far = Vec::new();
        wall_planes(Vec2::new(-3.0, 0.0), &map, &swarm, &mut far);
        assert!(far.is_empty());
    }
}
