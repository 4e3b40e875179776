//! An agent's obstacle map: world-frame convex hulls of the edge points it has seen or been
//! told about (the paper's "previous translational readings"). It lets a follower keep avoiding
//! an obstacle after it has left the leader's ±30° field of view.
//!
//! Static obstacles accumulate: each observation extends the hull it touches. A moving obstacle
//! is one entry per track, replaced by each observation and carrying its velocity, so it never
//! smears along its path.

use glam::Vec2;

use crate::geometry::{convex_hull, hulls_within, point_within_hull};

/// Most vertices kept per mapped obstacle; a larger hull loses its least significant vertex.
pub const MAX_HULL_VERTICES: usize = 12;
/// Most obstacles kept per agent; a full map forgets the one seen longest ago.
pub const MAX_MAPPED_OBSTACLES: usize = 16;
/// Observations closer than this to a mapped obstacle extend it rather than add one, m.
pub const ASSOCIATION_M: f32 = 1.5;
/// Points this close to a mapped hull add nothing to it (range noise is 3 cm), m.
pub const INSIDE_TOLERANCE_M: f32 = 0.1;

/// Whose track an observation belongs to: the agent's own tracker or its leader's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackKey {
    Own(u32),
    Leader(u32),
}

/// One obstacle as an agent believes it to be.
#[derive(Debug, Clone, PartialEq)]
pub struct MappedObstacle {
    /// Convex hull of the observed surface points, counter-clockwise, world frame, m.
    pub hull: Vec<Vec2>,
    /// When it was last observed, s.
    pub last_seen_s: f64,
    /// The track of the latest observation.
    pub track: Option<TrackKey>,
    /// Velocity of a moving obstacle, m/s; `None` for a static one.
    pub velocity: Option<Vec2>,
    /// Corners (min, max) of the hull's axis-aligned bounding box, m.
    pub bounds: (Vec2, Vec2),
}

impl MappedObstacle {
    fn new(hull: Vec<Vec2>, last_seen_s: f64, track: Option<TrackKey>, velocity: Option<Vec2>) -> Self {
        let first = hull.first().copied().unwrap_or_default();
        let bounds = hull.iter().fold((first, first), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        Self { hull, last_seen_s, track, velocity, bounds }
    }

    /// Last seen before `static_before_s` (a static obstacle) or `moving_before_s` (a moving one).
    pub(crate) fn is_stale(&self, static_before_s: f64, moving_before_s: f64) -> bool {
        self.last_seen_s < if self.velocity.is_some() { moving_before_s } else { static_before_s }
    }

    /// Distance from `p` to the hull's bounding box: a lower bound of the distance to the hull, m.
    pub fn bounds_distance(&self, p: Vec2) -> f32 {
        crate::geometry::box_point_distance(self.bounds.0, self.bounds.1, p)
    }
}

/// Everything an agent believes about obstacles. Written in the Translate stage only.
///
/// Copy-on-write ([`super::Shared`]): agents that believed the same and heard the same share
/// one copy (a million followers of one leader hold a handful).
pub type ObstacleMap = super::Shared<MapState>;

/// The obstacles of one [`ObstacleMap`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapState {
    pub obstacles: Vec<MappedObstacle>,
}

impl MapState {
    /// Whether `p` lies within `margin_m` of a mapped static obstacle (its seen edges and the
    /// back assumed behind them): space the map accounts for, seen free or not.
    pub fn covers(&self, p: Vec2, margin_m: f32) -> bool {
        self.obstacles.iter().any(|o| o.velocity.is_none() && o.bounds_distance(p) <= margin_m && point_within_hull(p, &o.hull, margin_m))
    }

    /// Whether [`Self::forget_before`] these times would drop anything.
    pub fn has_stale(&self, static_before_s: f64, moving_before_s: f64) -> bool {
        self.obstacles.iter().any(|o| o.is_stale(static_before_s, moving_before_s))
    }

    /// Adds the world points of one static detection: merged with every static mapped obstacle
    /// within `ASSOCIATION_M`, or added as a new one.
    pub fn observe(&mut self, points: &[Vec2], t_s: f64, track: Option<TrackKey>) {
        // Fast path: the same track seen again within what is already mapped (the usual case,
        // a static surface scanned once more) only refreshes the entry.
        if let Some(o) = self.obstacles.iter_mut().find(|o| o.velocity.is_none() && track.is_some() && o.track == track)
            && points.iter().all(|&p| point_within_hull(p, &o.hull, INSIDE_TOLERANCE_M))
        {
            o.last_seen_s = t_s;
            return;
        }
        let fresh = convex_hull(points);
        if fresh.is_empty() {
            return;
        }
        // The static obstacles it touches leave the map (the others keep their order) and
        // their vertices join the new hull, which goes last.
        let mut merged_points = fresh.clone();
        self.obstacles.retain(|o| {
            let touches = o.velocity.is_none() && hulls_within(&o.hull, &fresh, ASSOCIATION_M);
            if touches {
                merged_points.extend_from_slice(&o.hull);
            }
            !touches
        });
        let mut hull = convex_hull(&merged_points);
        simplify(&mut hull);
        self.obstacles.push(MappedObstacle::new(hull, t_s, track, None));
        self.cap();
    }

    /// Replaces the entry of a moving track with this observation. A static entry last
    /// extended by the same track is dropped: that obstacle has started to move.
    pub fn observe_moving(&mut self, points: &[Vec2], t_s: f64, track: TrackKey, velocity: Vec2) {
        let mut hull = convex_hull(points);
        if hull.is_empty() {
            return;
        }
        simplify(&mut hull);
        self.obstacles.retain(|o| o.track != Some(track));
        self.obstacles.push(MappedObstacle::new(hull, t_s, Some(track), Some(velocity)));
        self.cap();
    }

    fn cap(&mut self) {
        while self.obstacles.len() > MAX_MAPPED_OBSTACLES {
            let oldest =
                (0..self.obstacles.len()).min_by(|&a, &b| self.obstacles[a].last_seen_s.total_cmp(&self.obstacles[b].last_seen_s)).unwrap_or(0);
            self.obstacles.remove(oldest);
        }
    }

    /// The moving obstacles of its own sensor's tracks last seen before `moving_before_s` (but
    /// not before `kept_before_s`) that, dead-reckoned from then, are still on course to come
    /// within `margin_m` of their bounding disc of `at` (indices, ascending). Told motion is too
    /// noisy to dead-reckon that long.
    pub fn closing_unseen(
        &self,
        at: Vec2,
        t_s: f64,
        (moving_before_s, kept_before_s): (f64, f64),
        margin_m: f32,
    ) -> impl Iterator<Item = usize> + '_ {
        self.obstacles.iter().enumerate().filter_map(move |(i, o)| {
            let v = o.velocity.filter(|_| matches!(o.track, Some(TrackKey::Own(_))))?;
            if o.last_seen_s >= moving_before_s || o.last_seen_s < kept_before_s || v.length_squared() < 1e-6 {
                return None;
            }
            let centre = 0.5 * (o.bounds.0 + o.bounds.1) + v * (t_s - o.last_seen_s) as f32;
            let reach = 0.5 * (o.bounds.1 - o.bounds.0).length() + margin_m;
            crate::geometry::heads_within(centre, v, at, reach).then_some(i)
        })
    }

    /// Forgets static obstacles last seen before `static_before_s` and moving ones last seen
    /// before `moving_before_s`.
    pub fn forget_before(&mut self, static_before_s: f64, moving_before_s: f64) {
        self.obstacles.retain(|o| !o.is_stale(static_before_s, moving_before_s));
    }

    /// As [`Self::forget_before`], but keeps the entries listed in `kept` (indices, ascending).
    pub fn forget_before_keeping(&mut self, static_before_s: f64, moving_before_s: f64, kept: &[usize]) {
        let mut i = 0;
        self.obstacles.retain(|o| {
            i += 1;
            kept.binary_search(&(i - 1)).is_ok() || !o.is_stale(static_before_s, moving_before_s)
        });
    }
}

/// Drops the vertex whose removal loses the least area until the hull fits.
fn simplify(hull: &mut Vec<Vec2>) {
    while hull.len() > MAX_HULL_VERTICES {
        let n = hull.len();
        let area = |i: usize| {
            let (a, b, c) = (hull[(i + n - 1) % n], hull[i], hull[(i + 1) % n]);
            ((b - a).perp_dot(c - a)).abs()
        };
        let drop = (0..n).min_by(|&i, &j| area(i).total_cmp(&area(j))).unwrap_or(0);
        hull.remove(drop);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearby_observations_grow_one_obstacle_far_ones_add_another() {
        let mut map = ObstacleMap::default();
        map.observe(&[Vec2::new(0.0, 0.0), Vec2::new(0.0, 2.0), Vec2::new(0.0, 4.0)], 1.0, None);
        map.observe(&[Vec2::new(0.5, 4.0), Vec2::new(2.0, 4.5), Vec2::new(4.0, 4.5)], 2.0, None);
        assert_eq!(map.obstacles.len(), 1);
        assert!(map.obstacles[0].hull.len() >= 3);
        map.observe(&[Vec2::new(40.0, 0.0), Vec2::new(41.0, 1.0)], 3.0, None);
        assert_eq!(map.obstacles.len(), 2);
        map.forget_before(2.5, 2.5);
        assert_eq!(map.obstacles.len(), 1);
        assert_eq!(map.obstacles[0].last_seen_s, 3.0);
    }

    #[test]
    fn a_moving_track_is_replaced_not_smeared() {
        let mut map = ObstacleMap::default();
        let key = TrackKey::Leader(7);
        map.observe(&[Vec2::new(50.0, 0.0), Vec2::new(50.0, 4.0)], 0.0, Some(key));
        for k in 1..20 {
            let x = 50.0 - k as f32;
            map.observe_moving(&[Vec2::new(x, 0.0), Vec2::new(x, 4.0), Vec2::new(x + 1.0, 2.0)], k as f64, key, Vec2::new(-1.0, 0.0));
        }
        assert_eq!(map.obstacles.len(), 1, "the static belief of track 7 is gone");
        let o = &map.obstacles[0];
        assert_eq!(o.velocity, Some(Vec2::new(-1.0, 0.0)));
        assert!(o.hull.iter().all(|v| v.x <= 32.0 && v.x >= 31.0), "{:?}", o.hull);
    }

    /// A disc of 2 m (bounding radius 2√2) seen at x = 50 moving west at 1 m/s, last seen at
    /// t = 0. At t = 20 it is dead-reckoned at x = 30: on course for an agent at the origin
    /// (within 2√2 + 5 m of its path), not for one 20 m off it, and no longer once past.
    #[test]
    fn an_unseen_mover_is_kept_only_while_on_course_to_run_into_the_agent() {
        let mut map = MapState::default();
        let disc = [Vec2::new(48.0, -2.0), Vec2::new(52.0, -2.0), Vec2::new(52.0, 2.0), Vec2::new(48.0, 2.0)];
        map.observe_moving(&disc, 0.0, TrackKey::Own(1), Vec2::new(-1.0, 0.0));
        map.observe_moving(&disc.map(|p| p + Vec2::new(0.0, 40.0)), 0.0, TrackKey::Leader(2), Vec2::new(-1.0, 0.0));
        map.observe(&[Vec2::new(0.0, -30.0), Vec2::new(2.0, -30.0), Vec2::new(2.0, -28.0)], 0.0, None);
        let kept = |at: Vec2, t: f64| map.closing_unseen(at, t, (t - 10.0, t - 60.0), 5.0).collect::<Vec<_>>();
        assert_eq!(kept(Vec2::ZERO, 20.0), vec![0], "own track on course; the told one is never kept");
        assert_eq!(kept(Vec2::new(0.0, 7.0), 20.0), vec![0], "7 m off: within 2√2 + 5");
        assert!(kept(Vec2::new(0.0, 20.0), 20.0).is_empty(), "20 m off its path");
        assert!(kept(Vec2::new(40.0, 0.0), 20.0).is_empty(), "already past the agent");
        assert!(kept(Vec2::ZERO, 5.0).is_empty(), "seen within the moving memory: not stale yet");
        assert!(kept(Vec2::ZERO, 70.0).is_empty(), "unseen longer than the kept memory");
        let mut forgot = map.clone();
        forgot.forget_before_keeping(10.0, 10.0, &[0]);
        assert_eq!(forgot.obstacles.len(), 1);
        assert_eq!(forgot.obstacles[0].track, Some(TrackKey::Own(1)));
    }
}
