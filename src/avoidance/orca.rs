//! Velocity obstacles in the ORCA form (van den Berg, Guy, Lin and Manocha, "Reciprocal n-body
//! collision avoidance", 2011), as a pure function of velocities and discs.
//!
//! Each neighbour `B` of an agent `A` forbids the velocities with which `A` would come within
//! their combined radius of `B` inside the time horizon `τ`, assuming `B` keeps its velocity: the
//! velocity obstacle, a cone truncated by a disc of radius `r/τ` (velocities, m/s). ORCA replaces
//! it by one half-plane: `A`'s velocity is moved the smallest amount `u` out of the obstacle, and
//! `A` takes the share `responsibility` of that move (1 for an obstacle that does not avoid, ½
//! between two agents that both avoid). The agent then flies the velocity closest to its
//! preferred one in every half-plane and within its top speed: a small linear program in the
//! plane, solved incrementally. When no velocity satisfies every half-plane, the ones listed
//! first (`hard`) stay satisfied and the largest violation of the rest is made as small as
//! possible.
//!
//! Geometry (half-plane boundaries, leg tangents) follows the paper; the code is ours.

use glam::Vec2;

/// Below this a determinant counts as zero (parallel boundaries).
const EPS: f32 = 1e-5;

/// A set of admissible velocities: those on the left of the directed line through `point`
/// along `direction` (unit), m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    pub point: Vec2,
    pub direction: Vec2,
}

impl HalfPlane {
    /// How far `v` lies outside (positive) or inside (negative), m/s.
    pub fn violation(&self, v: Vec2) -> f32 {
        self.direction.perp_dot(self.point - v)
    }
}

/// A disc that moves at a constant velocity, as another agent or obstacle is seen: position m,
/// velocity m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mover {
    pub position: Vec2,
    pub velocity: Vec2,
}

/// The ORCA half-plane of an agent `me` (velocity `me.velocity`, the one it would fly) against
/// `other`, combined radius `radius_m` (both discs, plus any margin), horizon `tau_s`. While
/// already closer than `radius_m` the half-plane pushes apart within one step `dt_s`.
pub fn half_plane(me: Mover, other: Mover, radius_m: f32, tau_s: f32, dt_s: f32, responsibility: f32) -> HalfPlane {
    let p = other.position - me.position;
    let v = me.velocity - other.velocity;
    let (dist2, r2) = (p.length_squared(), radius_m * radius_m);
    let (direction, u) = if dist2 > r2 {
        // Relative velocity seen from the centre of the truncating disc.
        let w = v - p / tau_s;
        let w2 = w.length_squared();
        let along = w.dot(p);
        if along < 0.0 && along * along > r2 * w2 {
            // Nearest boundary is the truncating disc.
            let w_len = w2.sqrt();
            let unit_w = w / w_len;
            (Vec2::new(unit_w.y, -unit_w.x), (radius_m / tau_s - w_len) * unit_w)
        } else {
            // Nearest boundary is a leg of the cone: the tangent on the side `w` lies.
            let leg = (dist2 - r2).sqrt();
            let direction = if p.perp_dot(w) > 0.0 {
                Vec2::new(p.x * leg - p.y * radius_m, p.x * radius_m + p.y * leg) / dist2
            } else {
                -Vec2::new(p.x * leg + p.y * radius_m, -p.x * radius_m + p.y * leg) / dist2
            };
            (direction, v.dot(direction) * direction - v)
        }
    } else {
        // Overlapping: leave the disc of radius r/dt about p/dt within this step.
        let w = v - p / dt_s;
        let w_len = w.length().max(1e-6);
        let unit_w = w / w_len;
        (Vec2::new(unit_w.y, -unit_w.x), (radius_m / dt_s - w_len) * unit_w)
    };
    HalfPlane { point: me.velocity + responsibility * u, direction }
}

/// The velocity within `max_speed` closest to `preferred` in every half-plane (m/s). When none
/// satisfies all, the first `hard` stay satisfied (if they can be) and the worst violation of
/// the others is minimised.
pub fn solve(planes: &[HalfPlane], hard: usize, max_speed: f32, preferred: Vec2) -> Vec2 {
    let (failed, v) = nearest(planes, max_speed, preferred, false);
    if failed < planes.len() { least_violating(planes, hard.min(failed), failed, max_speed, v) } else { v }
}

/// Optimum on the boundary of plane `i` subject to planes `0..i` and the speed disc; `None` if
/// that boundary has no admissible point. `towards` is a direction to go as far as possible
/// along (when `maximise`) or a velocity to come closest to.
fn on_boundary(planes: &[HalfPlane], i: usize, max_speed: f32, towards: Vec2, maximise: bool) -> Option<Vec2> {
    let line = planes[i];
    let along = line.point.dot(line.direction);
    let disc = along * along + max_speed * max_speed - line.point.length_squared();
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let (mut lo, mut hi) = (-along - root, -along + root);
    for other in &planes[..i] {
        let denominator = line.direction.perp_dot(other.direction);
        let numerator = other.direction.perp_dot(line.point - other.point);
        if denominator.abs() <= EPS {
            if numerator < 0.0 {
                return None;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            hi = hi.min(t);
        } else {
            lo = lo.max(t);
        }
        if lo > hi {
            return None;
        }
    }
    let t = if maximise { if towards.dot(line.direction) > 0.0 { hi } else { lo } } else { line.direction.dot(towards - line.point).clamp(lo, hi) };
    Some(line.point + t * line.direction)
}

/// `v` cut to `max_speed` (m/s): where [`solve`] starts, and what it returns when `v` lies in
/// every half-plane.
pub fn within_speed(v: Vec2, max_speed: f32) -> Vec2 {
    if v.length_squared() > max_speed * max_speed { v.normalize_or_zero() * max_speed } else { v }
}

/// Whether every velocity within `slack` (m/s) of `me.velocity` lies in the ORCA half-plane of
/// [`half_plane`] against `other` (same radius, horizon and responsibility), by a bound that
/// needs no plane: the velocity obstacle lies where the relative velocity along the line of
/// centres is at least `(d − r) / τ`, so the relative velocity is at least that much short of it,
/// less its own component, and the half-plane lets `me` move `responsibility` times that
/// distance towards it. False (undecided) for agents closer than `radius_m`; a margin of 1 mm/s
/// covers round-off, so a true answer holds for the plane as computed.
pub fn clear_within(me: Mover, other: Mover, radius_m: f32, tau_s: f32, responsibility: f32, slack: f32) -> bool {
    ClearBound::new(me, radius_m, tau_s, slack).holds(other, responsibility)
}

/// [`clear_within`] for one agent against many neighbours: the bound for the two shares of the
/// move neighbours come with (half, all) worked out once, not once per neighbour.
#[derive(Debug, Clone, Copy)]
pub struct ClearBound {
    me: Mover,
    radius_m: f32,
    tau_s: f32,
    slack: f32,
    /// `r + (slack + margin) τ / ρ` for ρ = 1/2 and ρ = 1, m.
    half: f32,
    whole: f32,
}

impl ClearBound {
    pub fn new(me: Mover, radius_m: f32, tau_s: f32, slack: f32) -> Self {
        let k = |responsibility: f32| radius_m + (slack + CLEAR_MARGIN) * tau_s / responsibility;
        Self { me, radius_m, tau_s, slack, half: k(0.5), whole: k(1.0) }
    }

    /// Whether `other` is certainly clear with `responsibility` (the same answer as
    /// [`clear_within`]).
    #[inline]
    pub fn holds(&self, other: Mover, responsibility: f32) -> bool {
        let p = other.position - self.me.position;
        let dist2 = p.length_squared();
        if dist2 <= self.radius_m * self.radius_m {
            return false;
        }
        // ρ ((d − r)/τ − v·p/d) ≥ s, times τd: d² − τ v·p ≥ d (r + sτ/ρ), squared (no root, no
        // division per neighbour).
        let lhs = dist2 - self.tau_s * (self.me.velocity - other.velocity).dot(p);
        let k = match responsibility {
            0.5 => self.half,
            1.0 => self.whole,
            _ => self.radius_m + (self.slack + CLEAR_MARGIN) * self.tau_s / responsibility,
        };
        lhs > 0.0 && lhs * lhs >= dist2 * k * k
    }
}

impl ClearBound {
    /// Whether every neighbour is certainly clear, with either share of the move, when each is
    /// at least `least_m` m beyond what its relative velocity closes over the horizon
    /// (`d − τ·|v_me − v_other| ≥ least_m`): then `d² − τ (v_me − v_other)·p ≥ d · least_m`, and
    /// [`Self::holds`] asks for `d · k` (so also `d > r`). A margin of 0.1% and 1 mm lies far
    /// above the round-off of both.
    pub fn holds_beyond(&self, least_m: f32) -> bool {
        least_m >= self.half.max(self.whole) * (1.0 + 1e-3) + 1e-3
    }
}

/// Round-off margin of [`clear_within`], m/s.
const CLEAR_MARGIN: f32 = 1e-3;

/// Incremental solve: (index of the first plane that could not be met, or `planes.len()`; the
/// best velocity so far).
fn nearest(planes: &[HalfPlane], max_speed: f32, towards: Vec2, maximise: bool) -> (usize, Vec2) {
    let mut v = if maximise { towards * max_speed } else { within_speed(towards, max_speed) };
    for i in 0..planes.len() {
        if planes[i].violation(v) > 0.0 {
            match on_boundary(planes, i, max_speed, towards, maximise) {
                Some(next) => v = next,
                None => return (i, v),
            }
        }
    }
    (planes.len(), v)
}

/// Keeps the first `hard` planes and, from `from` on, minimises the largest violation of the
/// others, starting from `v` (m/s).
fn least_violating(planes: &[HalfPlane], hard: usize, from: usize, max_speed: f32, mut v: Vec2) -> Vec2 {
    let mut worst = 0.0f32;
    for i in from..planes.len() {
        let line = planes[i];
        if line.violation(v) <= worst {
            continue;
        }
        // Velocities that violate plane i no more than each earlier soft plane: the bisectors.
        let mut projected: Vec<HalfPlane> = planes[..hard].to_vec();
        for other in &planes[hard..i] {
            let det = line.direction.perp_dot(other.direction);
            let point = if det.abs() <= EPS {
                if line.direction.dot(other.direction) > 0.0 {
                    continue;
                }
                0.5 * (line.point + other.point)
            } else {
                line.point + (other.direction.perp_dot(line.point - other.point) / det) * line.direction
            };
            projected.push(HalfPlane { point, direction: (other.direction - line.direction).normalize_or_zero() });
        }
        let (failed, candidate) = nearest(&projected, max_speed, Vec2::new(-line.direction.y, line.direction.x), true);
        // Round-off can make the projected program look infeasible; keep the last velocity then.
        if failed >= projected.len() {
            v = candidate;
        }
        worst = line.violation(v);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec2, b: Vec2) -> bool {
        (a - b).length() < 1e-4
    }

    /// Closest distance of two discs' centres moving straight for `tau` s.
    fn closest_within(a: Mover, va: Vec2, b: Mover, tau: f32) -> f32 {
        let (p, v) = (b.position - a.position, b.velocity - va);
        let t = if v.length_squared() > 0.0 { (-p.dot(v) / v.length_squared()).clamp(0.0, tau) } else { 0.0 };
        (p + v * t).length()
    }

    /// Random pairs of agents: whenever `clear_within` answers yes, every velocity within the
    /// slack of the agent's own lies in the half-plane as computed (sampled on the slack's circle,
    /// where the half-plane's boundary is nearest); it answers yes often enough to matter, and
    /// no for agents closing on each other.
    #[test]
    fn a_neighbour_certified_clear_gives_a_half_plane_that_holds_every_nearby_velocity() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut certified = 0;
        for _ in 0..20_000 {
            let r = rng.random_range(0.5f32..4.0);
            let tau = rng.random_range(0.5f32..3.0);
            let rho = [0.5, 1.0, 0.7][rng.random_range(0..3usize)];
            let slack = rng.random_range(0.0f32..0.5);
            let at = |rng: &mut rand_chacha::ChaCha8Rng, span: f32| Vec2::new(rng.random_range(-span..span), rng.random_range(-span..span));
            let me = Mover { position: at(&mut rng, 10.0), velocity: at(&mut rng, 2.5) };
            let other = Mover { position: at(&mut rng, 10.0), velocity: at(&mut rng, 2.5) };
            if !clear_within(me, other, r, tau, rho, slack) {
                continue;
            }
            certified += 1;
            let plane = half_plane(me, other, r, tau, 0.1, rho);
            for k in 0..16 {
                let y = me.velocity + slack * Vec2::from_angle(k as f32 * std::f32::consts::TAU / 16.0);
                assert!(
                    plane.violation(y) <= 0.0,
                    "{me:?} {other:?} r {r} tau {tau} rho {rho} slack {slack}: {y} violates by {}",
                    plane.violation(y)
                );
            }
        }
        assert!(certified > 5_000, "{certified}");
        // Closing head-on at 2 m/s, 3 m apart with r = 2 m and τ = 2 s: not clear.
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::X };
        assert!(!clear_within(me, Mover { position: Vec2::new(3.0, 0.0), velocity: -Vec2::X }, 2.0, 2.0, 0.5, 0.0));
        // The same pair flying side by side is.
        assert!(clear_within(me, Mover { position: Vec2::new(0.0, 5.0), velocity: Vec2::X }, 2.0, 2.0, 0.5, 0.1));
    }

    #[test]
    fn with_nothing_near_the_preferred_velocity_is_flown_up_to_top_speed() {
        assert_eq!(solve(&[], 0, 2.0, Vec2::new(1.0, 0.5)), Vec2::new(1.0, 0.5));
        assert!(close(solve(&[], 0, 2.0, Vec2::new(3.0, 4.0)), Vec2::new(1.2, 1.6)));
    }

    /// Worked by hand: a still disc 5 m ahead, combined radius 1 m, horizon 5 s. The velocity
    /// (1, 0) points at its centre; the nearest safe one is on the cone's leg, 11.54° (asin 1/5)
    /// off the axis: (1, 0) projected on (√24, −1)/5 is (24, −√24)/25.
    #[test]
    fn a_still_obstacle_ahead_is_passed_on_the_tangent_nearest_the_wish() {
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::X };
        let wall = Mover { position: Vec2::new(5.0, 0.0), velocity: Vec2::ZERO };
        let plane = half_plane(me, wall, 1.0, 5.0, 0.1, 1.0);
        let v = solve(&[plane], 1, 2.0, Vec2::X);
        assert!(close(v, Vec2::new(24.0, -(24f32).sqrt()) / 25.0), "{v}");
        assert!(closest_within(me, v, wall, 5.0) >= 1.0 - 1e-3);
    }

    /// Two agents head-on, 10 m apart, 1 m/s each: each takes half the move, so their new
    /// velocities mirror each other and together just clear the combined radius within τ.
    #[test]
    fn two_agents_head_on_share_the_avoidance_equally() {
        let a = Mover { position: Vec2::ZERO, velocity: Vec2::new(1.0, 0.0) };
        let b = Mover { position: Vec2::new(10.0, 0.2), velocity: Vec2::new(-1.0, 0.0) };
        let va = solve(&[half_plane(a, b, 2.0, 10.0, 0.1, 0.5)], 0, 1.5, a.velocity);
        let vb = solve(&[half_plane(b, a, 2.0, 10.0, 0.1, 0.5)], 0, 1.5, b.velocity);
        assert!(close(va, -vb), "{va} vs {vb}");
        assert!(va.y < 0.0, "a turns away from b's side: {va}");
        assert!(closest_within(a, va, Mover { velocity: vb, ..b }, 10.0) >= 2.0 - 1e-3);
    }

    /// Worked by hand: a crosser 10 m ahead and 10 m to the left moving at 1 m/s across the
    /// agent's lane would meet it at (10, 0). Seen from the crosser the agent comes straight at
    /// it, (1, 1); the nearest safe relative velocity is on the leg (−0.8, −0.6) (combined radius
    /// 2 m, |p| = √200, leg 14), a move of (0.12, −0.16): the agent speeds up to pass ahead.
    #[test]
    fn a_crosser_is_outrun_or_let_pass_never_met() {
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::X };
        let crosser = Mover { position: Vec2::new(10.0, 10.0), velocity: Vec2::new(0.0, -1.0) };
        let plane = half_plane(me, crosser, 2.0, 15.0, 0.1, 1.0);
        assert!(close(plane.direction, Vec2::new(-0.8, -0.6)), "{plane:?}");
        let v = solve(&[plane], 1, 2.0, Vec2::X);
        assert!(close(v, Vec2::new(1.12, -0.16)), "{v}");
        assert!(closest_within(me, v, crosser, 15.0) >= 2.0 - 1e-3);
        // With a top speed too low to outrun it, the agent lets it pass: slower, behind it.
        let slow = solve(&[plane], 1, 1.05, Vec2::X);
        assert!(slow.length() <= 1.05 + 1e-4);
        assert!(closest_within(me, slow, crosser, 15.0) >= 2.0 - 1e-2, "{slow}");
    }

    #[test]
    fn an_agent_already_too_close_is_pushed_apart_within_a_step() {
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::ZERO };
        let other = Mover { position: Vec2::new(0.5, 0.0), velocity: Vec2::ZERO };
        let v = solve(&[half_plane(me, other, 1.0, 5.0, 0.1, 1.0)], 1, 10.0, Vec2::ZERO);
        // Leaving the overlap of 0.5 m within 0.1 s takes 5 m/s away from the other.
        assert!(close(v, Vec2::new(-5.0, 0.0)), "{v}");
    }

    /// Boxed in by two agents closing from either side faster than it can go: no velocity
    /// satisfies both, so the hard one holds and the other is violated as little as possible.
    #[test]
    fn when_boxed_the_hard_planes_hold_and_the_others_are_violated_least() {
        let me = Mover { position: Vec2::ZERO, velocity: Vec2::ZERO };
        let left = Mover { position: Vec2::new(0.0, 3.0), velocity: Vec2::new(0.0, -1.5) };
        let right = Mover { position: Vec2::new(0.0, -3.0), velocity: Vec2::new(0.0, 3.0) };
        let planes = [half_plane(me, left, 1.0, 2.0, 0.1, 1.0), half_plane(me, right, 1.0, 2.0, 0.1, 1.0)];
        let disc: Vec<Vec2> = (0..=40)
            .flat_map(|i| (0..=40).map(move |j| Vec2::new(i as f32 / 20.0 - 1.0, j as f32 / 20.0 - 1.0)))
            .filter(|w| w.length() <= 1.0)
            .collect();
        assert!(disc.iter().all(|w| planes[0].violation(*w) > 0.0 || planes[1].violation(*w) > 0.0), "the test needs a box");
        assert!(disc.iter().any(|w| planes[0].violation(*w) <= 0.0), "the test needs the hard plane feasible");
        let v = solve(&planes, 1, 1.0, Vec2::ZERO);
        assert!(v.length() <= 1.0 + 1e-4);
        assert!(planes[0].violation(v) <= 1e-4, "hard plane broken: {v}");
        // Among the velocities meeting the hard plane, none violates the other by less.
        let best = planes[1].violation(v);
        for w in disc.iter().filter(|w| planes[0].violation(**w) <= 0.0) {
            assert!(planes[1].violation(*w) >= best - 1e-3, "{w} beats {v}");
        }
    }
}
