//! Kinematics: a unicycle per agent with bounded turn rate, integrated at the fixed step.

use bevy_ecs::prelude::*;

use crate::agent::{AgentId, Pose, SwarmParams, Velocity};
use crate::avoidance::Steering;
use crate::geometry::{unit, wrap_angle};
use crate::schedule::{SimPlugin, SimSystems};
use crate::time::SimClock;

/// Turns each agent toward its commanded heading by at most `max_turn_rate·dt`, slows it while
/// the heading error exceeds 90° (a drone turns before it flies back), and integrates the pose.
pub(crate) fn integrate_poses(
    clock: Res<SimClock>,
    swarm: Res<SwarmParams>,
    mut fault: ResMut<PoseFault>,
    mut agents: Query<(&AgentId, &Steering, &mut Pose, &mut Velocity)>,
) {
    let dt = clock.dt_s as f32;
    let max_turn = swarm.max_turn_rate * dt;
    // Each agent writes only its own pose; of several non-finite poses the lowest id is named,
    // whatever the number of threads.
    let failed = crate::parallel::Reports::default();
    crate::parallel::for_each_chunk!(mut agents, |(ids, steerings, poses, velocities)| {
        let rows = ids.iter().zip(steerings).zip(poses.iter_mut()).zip(velocities.iter_mut());
        for (((id, steering), pose), velocity) in rows {
            let (heading, remaining) = next_heading(pose.heading, steering.heading, max_turn);
            let speed = steering.speed * remaining.cos().max(0.0);
            let v = unit(heading) * speed;
            pose.heading = heading;
            pose.position += v * dt;
            velocity.0 = v;
            if !(pose.position.is_finite() && pose.heading.is_finite()) {
                failed.push(*id);
            }
        }
    });
    if fault.first.is_none()
        && let Some(&id) = failed.sorted_by_key(|id: &AgentId| *id).first()
    {
        fault.first = Some((clock.tick, id));
    }
}

/// The heading after one step from `heading` towards `target` with at most `max_turn` rad of
/// turn, and what is left of the turn (rad). An agent flies `speed · cos(left)` along it (none
/// while more than a right angle off): `integrate_poses`, and Avoid when it checks the velocity
/// it will actually fly.
pub fn next_heading(heading: f32, target: f32, max_turn: f32) -> (f32, f32) {
    let error = wrap_angle(target - heading);
    let next = wrap_angle(heading + error.clamp(-max_turn, max_turn));
    (next, wrap_angle(target - next))
}

/// The first agent whose pose stopped being a finite number, and the tick. Written by
/// `integrate_poses`; a run stops on it.
#[derive(Resource, Debug, Clone, Copy, Default)]
pub struct PoseFault {
    pub first: Option<(u64, AgentId)>,
}

/// Pose integration, in the Move stage.
pub struct KinematicsPlugin;

impl SimPlugin for KinematicsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<PoseFault>();
        stages.add(SimSystems::Move, integrate_poses);
    }
}
