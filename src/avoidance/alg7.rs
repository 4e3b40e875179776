//! Algorithm 7 as a pure function of an agent's position, its desired heading and the convex
//! hulls it believes in.
//!
//! Model (the paper defers path planning to its ref. [9]): `safe_dist` is the free width an
//! agent can pass through, so its centre keeps `safe_dist / 2` from every surface. A heading is
//! *blocked* if the straight path along it, out to `reach_m`, comes closer than that to a hull
//! (or, when already closer, gets closer still). With more than one obstacle in detection
//! range, neighbours whose gap is at most `safe_dist` are treated as a single obstacle (their
//! joint hull, lines 7–9); wider gaps stay open and a path through them is allowed (lines 5–6).
//! A blocked agent turns to the edge of the blocking obstacle's inflated angular extent that
//! is nearest its desired heading: the minimum-deviation bypass (lines 11–13).

use glam::Vec2;

use crate::geometry::{
    convex_hull, hull_hull_distance, hulls_within, point_hull_distance, point_within_hull, segment_hull_distance, unit, wrap_angle,
};

/// Extra turn past an obstacle's inflated edge, rad.
const EDGE_MARGIN_RAD: f32 = 0.02;

/// Inputs of Algorithm 7 besides the obstacles.
#[derive(Debug, Clone, Copy)]
pub struct AvoidParams {
    /// Paper's `safe_dist`, m.
    pub safe_distance_m: f32,
    /// How far along a heading a path must be clear, m.
    pub reach_m: f32,
    /// Obstacles farther than this are ignored (paper: detection range), m.
    pub detection_range_m: f32,
}

/// Which way an agent turned to bypass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

/// What Algorithm 7 decided this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// The desired path is clear.
    Clear,
    /// Turned around one obstacle (line 12), or several treated as one (line 8) when `merged`.
    Bypass { side: Side, merged: bool },
    /// Turned into a gap wider than `safe_dist` between two obstacles (line 6).
    Gap { side: Side },
    /// Every candidate heading is blocked; the least blocked one was taken.
    Boxed,
    /// Beyond Algorithm 7: the path was clear of static obstacles, and the velocity was changed
    /// (heading, speed or both) to give way to a moving one (`orca.rs`).
    Yield,
}

impl Decision {
    pub fn is_avoiding(self) -> bool {
        self != Decision::Clear
    }
}

/// Lines 5–9: pass through a gap wider than `safe_dist`, else treat the pair as one obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapDecision {
    PassThrough,
    TreatAsOne,
}

/// Algorithm 7, line 5.
pub fn gap_decision(gap_m: f32, safe_distance_m: f32) -> GapDecision {
    if gap_m > safe_distance_m { GapDecision::PassThrough } else { GapDecision::TreatAsOne }
}

/// The heading to take and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// rad, world frame.
    pub heading: f32,
    pub decision: Decision,
}

/// One obstacle as Algorithm 7 sees it: a convex hull (world frame, m) and its velocity (m/s;
/// zero for a static one).
#[derive(Debug, Clone, Copy)]
pub struct ObstacleView<'a> {
    pub hull: &'a [Vec2],
    pub velocity: Vec2,
}

impl<'a> ObstacleView<'a> {
    pub fn fixed(hull: &'a [Vec2]) -> Self {
        Self { hull, velocity: Vec2::ZERO }
    }

    fn is_moving(&self) -> bool {
        self.velocity.length_squared() > 1e-6
    }
}

struct Group {
    hull: Vec<Vec2>,
    velocity: Vec2,
    members: usize,
}

/// Obstacles within detection range, with static neighbours closer than `safe_dist` joined.
/// Moving obstacles stay single: a gap to a moving obstacle is not a fixed gap.
fn group_obstacles(p: Vec2, obstacles: &[ObstacleView], params: &AvoidParams) -> Vec<Group> {
    let near: Vec<ObstacleView> = obstacles.iter().copied().filter(|o| point_within_hull(p, o.hull, params.detection_range_m)).collect();
    // Union-find over the (few) obstacles in range; parents are the lowest index, so the
    // result does not depend on anything but the input order.
    let mut parent: Vec<usize> = (0..near.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            i = parent[i];
        }
        i
    }
    for i in 0..near.len() {
        for j in i + 1..near.len() {
            if near[i].is_moving() || near[j].is_moving() {
                continue;
            }
            // Bounding boxes farther apart than safe_dist cannot hide a narrower gap.
            if hulls_within(near[i].hull, near[j].hull, params.safe_distance_m)
                && gap_decision(hull_hull_distance(near[i].hull, near[j].hull), params.safe_distance_m) == GapDecision::TreatAsOne
            {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: Vec<(usize, Group)> = Vec::new();
    for (i, o) in near.iter().enumerate() {
        let r = root(&mut parent, i);
        match groups.iter_mut().find(|g| g.0 == r) {
            Some((_, g)) => {
                g.hull.extend_from_slice(o.hull);
                g.members += 1;
            }
            None => groups.push((r, Group { hull: o.hull.to_vec(), velocity: o.velocity, members: 1 })),
        }
    }
    groups
        .into_iter()
        .map(|(_, mut g)| {
            if g.members > 1 {
                g.hull = convex_hull(&g.hull);
            }
            g
        })
        .collect()
}

/// Closest approach of the path along `heading` at `speed` to a group, if it blocks that path.
/// The path is taken relative to the group's motion over `horizon_s`: for a static group it is
/// the straight segment of length `speed · horizon_s`; for a moving one it is where the agent
/// goes as seen from the obstacle, so a heading that would meet it on its way is blocked.
fn blocks(p: Vec2, heading: f32, speed: f32, horizon_s: f32, hull: &[Vec2], velocity: Vec2, params: &AvoidParams) -> Option<f32> {
    let half = params.safe_distance_m / 2.0;
    let relative = unit(heading) * speed - velocity;
    let end = p + relative * horizon_s;
    // A path whose box lies farther than `half` from the hull's cannot come within `half` of the
    // hull: not blocked, as the distances below would find (with room for their round-off, a
    // few ulps of the coordinates, beyond their own 1 mm).
    let round_off_m = 1e-3 + 1e-6 * p.abs().max(end.abs()).max_element();
    if crate::geometry::bounds_distance(&[p, end], hull) > half + round_off_m {
        return None;
    }
    let now = point_hull_distance(p, hull);
    let along = segment_hull_distance(p, end, hull);
    (along < half.min(now) - 1e-3).then_some(along)
}

/// The inflated angular extent of `hull` seen from `p`, relative to `reference` (rad).
fn angular_extent(p: Vec2, reference: f32, hull: &[Vec2], half: f32) -> (f32, f32) {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for &v in hull {
        let d = v - p;
        let dist = d.length();
        let bearing = wrap_angle(d.y.atan2(d.x) - reference);
        let spread = if dist <= half { std::f32::consts::FRAC_PI_2 } else { (half / dist).asin() };
        lo = lo.min(bearing - spread);
        hi = hi.max(bearing + spread);
    }
    (lo, hi)
}

/// Heading offsets tried against moving obstacles, rad (every 3° round the compass).
fn sampled_offsets() -> impl Iterator<Item = f32> {
    (-59..=59).map(|k| (k as f32 * 3.0).to_radians())
}

/// Algorithm 7 for one agent at `p` wanting `desired` (rad) at `speed` (m/s), given the
/// obstacles it believes in and the side it is committed to (kept by the caller through a
/// manoeuvre). Static obstacles are bypassed at their inflated edges; when a moving obstacle is
/// in range, headings round the compass are tried as well, against its relative motion.
pub fn plan_heading(p: Vec2, desired: f32, speed: f32, obstacles: &[ObstacleView], params: &AvoidParams, last_side: Option<Side>) -> Plan {
    let speed = speed.max(0.1);
    let horizon_s = params.reach_m / speed;
    // Fast path: a heading no single obstacle blocks is clear (a gap narrower than `safe_dist`
    // cannot be flown through without coming within safe_dist / 2 of one side).
    let single_blocks = |o: &ObstacleView| {
        point_within_hull(p, o.hull, params.detection_range_m) && blocks(p, desired, speed, horizon_s, o.hull, o.velocity, params).is_some()
    };
    if !obstacles.iter().any(single_blocks) {
        return Plan { heading: desired, decision: Decision::Clear };
    }
    let groups = group_obstacles(p, obstacles, params);
    let blocked_by = |heading: f32| groups.iter().position(|g| blocks(p, heading, speed, horizon_s, &g.hull, g.velocity, params).is_some());
    let Some(blocker) = blocked_by(desired) else {
        return Plan { heading: desired, decision: Decision::Clear };
    };
    let half = params.safe_distance_m / 2.0;
    let extents: Vec<(f32, f32)> = groups.iter().map(|g| angular_extent(p, desired, &g.hull, half)).collect();
    let mut candidates: Vec<f32> = extents.iter().flat_map(|&(lo, hi)| [lo - EDGE_MARGIN_RAD, hi + EDGE_MARGIN_RAD]).collect();
    let any_moving = groups.iter().any(|g| g.velocity.length_squared() > 1e-6);
    if any_moving {
        candidates.extend(sampled_offsets());
    }
    candidates.retain(|c| c.abs() < std::f32::consts::PI);
    candidates.sort_by(|a, b| a.abs().total_cmp(&b.abs()).then(a.total_cmp(b)));
    let free: Vec<f32> = candidates.iter().copied().filter(|&c| blocked_by(desired + c).is_none()).collect();
    let side_of = |c: f32| if c >= 0.0 { Side::Left } else { Side::Right };
    let chosen = match (free.first(), last_side) {
        (None, _) => None,
        // Once committed to a side, stay on it while it is free: slot keeping pulls the desired
        // heading back across the obstacle, which would otherwise flip the choice every tick.
        // A moving obstacle changes which side is safe, so it overrides the commitment.
        (Some(&best), Some(side)) if !any_moving => Some(free.iter().copied().find(|&c| side_of(c) == side).unwrap_or(best)),
        (Some(&best), _) => Some(best),
    };
    let Some(offset) = chosen else {
        // Boxed in: take the candidate whose path stays farthest from what blocks it.
        let clearance = |c: f32| {
            groups.iter().filter_map(|g| blocks(p, desired + c, speed, horizon_s, &g.hull, g.velocity, params)).fold(f32::INFINITY, f32::min)
        };
        let best = candidates.iter().copied().max_by(|&a, &b| clearance(a).total_cmp(&clearance(b))).unwrap_or(0.0);
        return Plan { heading: wrap_angle(desired + best), decision: Decision::Boxed };
    };
    let side = side_of(offset);
    // A gap: obstacles in range on both sides of the chosen heading.
    let left_of = extents.iter().any(|&(lo, _)| lo > offset);
    let right_of = extents.iter().any(|&(_, hi)| hi < offset);
    let decision =
        if left_of && right_of && groups.len() > 1 { Decision::Gap { side } } else { Decision::Bypass { side, merged: groups[blocker].members > 1 } };
    Plan { heading: wrap_angle(desired + offset), decision }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(cx: f32, cy: f32, half: f32) -> Vec<Vec2> {
        vec![Vec2::new(cx - half, cy - half), Vec2::new(cx + half, cy - half), Vec2::new(cx + half, cy + half), Vec2::new(cx - half, cy + half)]
    }

    fn params() -> AvoidParams {
        AvoidParams { safe_distance_m: 10.0, reach_m: 60.0, detection_range_m: 100.0 }
    }

    #[test]
    fn gap_decision_at_safe_distance() {
        assert_eq!(gap_decision(10.01, 10.0), GapDecision::PassThrough);
        assert_eq!(gap_decision(10.0, 10.0), GapDecision::TreatAsOne);
        assert_eq!(gap_decision(9.99, 10.0), GapDecision::TreatAsOne);
    }

    /// Two 10 m squares side by side across the path at x = 40, the gap centred on the path.
    fn pair(gap: f32) -> [Vec<Vec2>; 2] {
        let c = gap / 2.0 + 5.0;
        [square(40.0, c, 5.0), square(40.0, -c, 5.0)]
    }

    #[test]
    fn a_gap_just_wider_than_safe_dist_is_flown_through() {
        let [a, b] = pair(10.2);
        let plan = plan_heading(Vec2::ZERO, 0.0, 1.0, &[ObstacleView::fixed(&a), ObstacleView::fixed(&b)], &params(), None);
        assert_eq!(plan.decision, Decision::Clear);
        assert_eq!(plan.heading, 0.0);
    }

    #[test]
    fn a_gap_just_narrower_than_safe_dist_makes_one_obstacle() {
        let [a, b] = pair(9.8);
        let plan = plan_heading(Vec2::ZERO, 0.0, 1.0, &[ObstacleView::fixed(&a), ObstacleView::fixed(&b)], &params(), None);
        assert!(matches!(plan.decision, Decision::Bypass { merged: true, .. }), "{plan:?}");
        // The bypass clears the far corner of the pair (y = ±14.9 at x = 35) by safe_dist / 2.
        assert!(plan.heading.abs() > (19.9f32).atan2(35.0) - 0.05, "{plan:?}");
    }

    #[test]
    fn one_obstacle_is_bypassed_on_the_nearer_side() {
        // Centre 2 m to the right of the path: the left edge is the smaller turn.
        let o = square(40.0, -2.0, 5.0);
        let plan = plan_heading(Vec2::ZERO, 0.0, 1.0, &[ObstacleView::fixed(&o)], &params(), None);
        assert_eq!(plan.decision, Decision::Bypass { side: Side::Left, merged: false });
        assert!(plan.heading > 0.0 && plan.heading < 0.5, "{plan:?}");
        // The new path clears the obstacle by at least safe_dist / 2.
        let along = segment_hull_distance(Vec2::ZERO, unit(plan.heading) * 60.0, &o);
        assert!(along >= 5.0 - 1e-3, "{along}");
    }

    #[test]
    fn a_crossing_obstacle_on_a_collision_course_is_avoided_in_its_relative_motion() {
        // The agent flies east at 1.5 m/s; a 4 m box 30 m ahead and 20 m to its left moves south
        // at 1 m/s and would arrive on the agent's line just as the agent does (t = 20 s).
        let o = square(30.0, 20.0, 2.0);
        let v = Vec2::new(0.0, -1.0);
        let plan = plan_heading(Vec2::ZERO, 0.0, 1.5, &[ObstacleView { hull: &o, velocity: v }], &params(), None);
        assert!(plan.decision.is_avoiding(), "{plan:?}");
        // The new heading's path, seen from the moving box, clears it by safe_dist / 2.
        let horizon = params().reach_m / 1.5;
        let relative = unit(plan.heading) * 1.5 - v;
        let clearance = segment_hull_distance(Vec2::ZERO, relative * horizon, &o);
        assert!(clearance >= 5.0 - 1e-3, "{plan:?} clears by {clearance}");
        // A static box in the same place is no obstacle at all.
        assert_eq!(plan_heading(Vec2::ZERO, 0.0, 1.5, &[ObstacleView::fixed(&o)], &params(), None).decision, Decision::Clear);
    }

    #[test]
    fn an_obstacle_beside_the_path_changes_nothing() {
        let o = square(40.0, 12.0, 5.0);
        assert_eq!(plan_heading(Vec2::ZERO, 0.0, 1.0, &[ObstacleView::fixed(&o)], &params(), None).decision, Decision::Clear);
    }

    proptest::proptest! {
        /// The box test before the distances decides as the distances alone do, to the bit:
        /// hulls of 1 to 9 points near and far from paths of any heading, speed and horizon,
        /// static and moving, and safe distances around the gap between them.
        #[test]
        fn a_path_clear_of_the_box_is_decided_as_the_distances_decide(
            cloud in proptest::collection::vec((-30.0f32..30.0, -30.0f32..30.0), 1..9),
            from in (-40.0f32..40.0, -40.0f32..40.0),
            heading in -7.0f32..7.0,
            speed in 0.1f32..5.0,
            horizon_s in 0.5f32..30.0,
            velocity in (-2.0f32..2.0, -2.0f32..2.0),
            safe in 0.0f32..20.0,
        ) {
            let hull = crate::geometry::convex_hull(&cloud.iter().map(|&(x, y)| Vec2::new(x, y)).collect::<Vec<_>>());
            let (p, velocity) = (Vec2::new(from.0, from.1), Vec2::new(velocity.0, velocity.1));
            // As `blocks` was before the box test.
            let by_distances = |params: &AvoidParams| {
                let half = params.safe_distance_m / 2.0;
                let now = point_hull_distance(p, &hull);
                let relative = unit(heading) * speed - velocity;
                let along = segment_hull_distance(p, p + relative * horizon_s, &hull);
                (along < half.min(now) - 1e-3).then_some(along)
            };
            let gap = segment_hull_distance(p, p + (unit(heading) * speed - velocity) * horizon_s, &hull);
            for safe_distance_m in [safe, 2.0 * gap, 2.0 * gap + 2e-3, 2.0 * gap + 0.05] {
                let params = AvoidParams { safe_distance_m, reach_m: 60.0, detection_range_m: 100.0 };
                let got = blocks(p, heading, speed, horizon_s, &hull, velocity, &params);
                proptest::prop_assert_eq!(got.map(f32::to_bits), by_distances(&params).map(f32::to_bits), "safe distance {}", safe_distance_m);
            }
        }
    }
}
