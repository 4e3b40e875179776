//! Obstacles: parry2d shapes at poses, static or moving along timed paths, and the `Bvh`
//! over them that sensing and clearance queries go through.

mod index;
mod shape;
mod systems;

pub use index::{InReach, ObstacleIndex};
pub use shape::{Point, ShapeSpec, build_shape};
pub use systems::ObstaclesPlugin;

use bevy_ecs::prelude::*;
use glam::Vec2;
use parry2d::shape::SharedShape;

/// An obstacle absent until `at_s` (it appears suddenly). Written by `reveal_obstacles`.
#[derive(Component, Debug, Clone, Copy)]
pub struct Appears {
    pub at_s: f64,
    pub present: bool,
}

/// Stable obstacle number (1-based, file order). Written by `spawn`.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct ObstacleId(pub u32);

/// An obstacle's geometry in its own frame. Written by `spawn`, never changed.
#[derive(Component, Clone)]
pub struct ObstacleShape(pub SharedShape);

/// Where an obstacle is: origin (m) and orientation (rad). Written by `move_obstacles` (Script).
#[derive(Component, Debug, Clone, Copy)]
pub struct ObstaclePose {
    pub position: Vec2,
    pub angle: f32,
}

/// A timed piecewise-linear path of the obstacle's origin; before the first and after the
/// last waypoint the obstacle rests there. Written by `spawn`.
#[derive(Component, Debug, Clone)]
pub struct ObstaclePath {
    /// (t_s, position m), strictly increasing in time.
    pub waypoints: Vec<(f64, Vec2)>,
}

impl ObstaclePath {
    /// Position at time `t_s`, m.
    pub fn position_at(&self, t_s: f64) -> Vec2 {
        let w = &self.waypoints;
        if t_s <= w[0].0 {
            return w[0].1;
        }
        for pair in w.windows(2) {
            let ((t0, p0), (t1, p1)) = (pair[0], pair[1]);
            if t_s <= t1 {
                let f = ((t_s - t0) / (t1 - t0)) as f32;
                return p0 + (p1 - p0) * f;
            }
        }
        w[w.len() - 1].1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timed_path_interpolates_and_rests_at_its_ends() {
        let path = ObstaclePath { waypoints: vec![(10.0, Vec2::new(0.0, 0.0)), (20.0, Vec2::new(10.0, 0.0)), (40.0, Vec2::new(10.0, 20.0))] };
        assert_eq!(path.position_at(0.0), Vec2::new(0.0, 0.0));
        assert_eq!(path.position_at(15.0), Vec2::new(5.0, 0.0));
        assert_eq!(path.position_at(30.0), Vec2::new(10.0, 10.0));
        assert_eq!(path.position_at(99.0), Vec2::new(10.0, 20.0));
    }
}
