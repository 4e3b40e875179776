//! Script-stage systems that move obstacles and keep the index current.

use bevy_ecs::prelude::*;
use parry2d::math::Pose;

use super::{Appears, ObstacleId, ObstacleIndex, ObstaclePath, ObstaclePose, ObstacleShape};
use crate::schedule::{ScriptSystems, SimPlugin};
use crate::time::SimClock;

/// Moves every obstacle with a path to its position at the current time.
pub(crate) fn move_obstacles(clock: Res<SimClock>, mut moving: Query<(&ObstaclePath, &mut ObstaclePose)>) {
    for (path, mut pose) in &mut moving {
        pose.position = path.position_at(clock.t_s);
    }
}

/// Makes an obstacle whose time has come present.
pub(crate) fn reveal_obstacles(clock: Res<SimClock>, mut hidden: Query<&mut Appears>) {
    for mut appears in &mut hidden {
        if !appears.present && clock.t_s >= appears.at_s - 1e-9 {
            appears.present = true;
        }
    }
}

/// Rebuilds the `Bvh` of the present obstacles when any obstacle moved or appeared this tick
/// (never for a static world).
pub(crate) fn rebuild_obstacle_index(
    mut index: ResMut<ObstacleIndex>,
    obstacles: Query<(&ObstacleId, &ObstacleShape, &ObstaclePose, Option<&Appears>)>,
    moved: Query<(), Or<(Changed<ObstaclePose>, Changed<Appears>)>>,
) {
    if moved.is_empty() && !index.shapes.is_empty() {
        return;
    }
    let mut all: Vec<_> = obstacles.iter().filter(|o| o.3.is_none_or(|a| a.present)).map(|(id, s, p, _)| (id, s, p)).collect();
    all.sort_by_key(|(id, _, _)| **id);
    let shapes = all.iter().map(|(_, s, _)| s.0.clone()).collect();
    let poses = all.iter().map(|(_, _, p)| Pose::new(p.position, p.angle)).collect();
    *index = ObstacleIndex::new(shapes, poses);
}

/// Obstacle motion and the obstacle index, in the Script stage.
pub struct ObstaclesPlugin;

impl SimPlugin for ObstaclesPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<ObstacleIndex>();
        stages.add_script(ScriptSystems::Obstacles, (reveal_obstacles, move_obstacles, rebuild_obstacle_index).chain());
    }
}
