//! The scenario timeline: the clock, the destination schedule, obstacle motion (in `obstacles`).

use bevy_ecs::message::{MessageRegistry, message_update_system};
use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::{AgentId, SwarmRanges};
use crate::schedule::{ScriptSystems, SimPlugin};
use crate::time::{SimClock, advance_clock};

/// Where one swarm's leader is going. `current` (and the route's progress) is written by
/// `update_destination` (Script).
#[derive(Debug, Clone)]
pub struct Destination {
    pub current: Vec2,
    /// (t_s, position m) in time order; the first at t = 0 (empty when flying a route).
    pub schedule: Vec<(f64, Vec2)>,
    /// A route flown point after point instead of the schedule.
    pub route: Option<Route>,
}

/// A route: points flown in turn, the next once the leader is within its arrival radius of
/// one; a patrol loops.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub points: Vec<Vec2>,
    pub loops: bool,
    /// The point flown to now.
    pub next: usize,
    /// Times the last point was reached.
    pub laps: u32,
}

impl Route {
    /// The route after its leader is at `leader`, with `arrival_radius_m`: the next point once
    /// within reach of this one (the first again after the last, on a patrol).
    fn advanced(&self, leader: Vec2, arrival_radius_m: f32) -> Route {
        let mut r = self.clone();
        if leader.distance(r.points[r.next]) > arrival_radius_m {
            return r;
        }
        if r.next + 1 < r.points.len() {
            r.next += 1;
        } else if r.loops {
            (r.next, r.laps) = (0, r.laps + 1);
        } else if r.laps == 0 {
            r.laps = 1;
        }
        r
    }
}

impl Destination {
    /// The destination in force at `t_s` (the route's point flown to now, on a route).
    pub fn at(&self, t_s: f64) -> Vec2 {
        if let Some(r) = &self.route {
            return r.points[r.next];
        }
        self.schedule.iter().rev().find(|(t, _)| *t <= t_s + 1e-9).map_or(self.schedule[0].1, |(_, p)| *p)
    }

    /// The last destination of the mission (a route's last point).
    pub fn last(&self) -> Vec2 {
        match &self.route {
            Some(r) => r.points[r.points.len() - 1],
            None => self.schedule[self.schedule.len() - 1].1,
        }
    }
}

/// Every swarm's destination, in swarm order (the scenario's `swarm`, then `more_swarms`).
/// Inserted by `spawn`; `current` written by `update_destination`.
#[derive(Resource, Debug, Clone)]
pub struct Destinations {
    pub swarms: SwarmRanges,
    /// By swarm.
    pub by_swarm: Vec<Destination>,
}

impl Destinations {
    /// Where agent `id`'s swarm is going.
    pub fn of(&self, id: AgentId) -> &Destination {
        &self.by_swarm[self.swarms.of(id.0)]
    }
}

/// A swarm's destination moved (scripted at run time).
#[derive(Message, Debug, Clone, Copy)]
pub struct DestinationMoved {
    /// Swarm number, from 1 (the scenario's `swarm`).
    pub swarm: u32,
    pub to: Vec2,
}

/// Applies each swarm's destination timeline, or moves its route on once its leader (the
/// lowest-id leader not lost, as it was after last tick's Move) has reached the point it flies to.
pub(crate) fn update_destination(
    clock: Res<SimClock>,
    swarm: Res<crate::agent::SwarmParams>,
    mut destinations: ResMut<Destinations>,
    leaders: Query<(&AgentId, &crate::agent::Pose, &crate::mode::Mode, &crate::faults::Health)>,
    mut moved: MessageWriter<DestinationMoved>,
) {
    if destinations.by_swarm.iter().any(|d| d.route.is_some()) {
        let mut at: Vec<Option<(AgentId, Vec2)>> = vec![None; destinations.by_swarm.len()];
        for (id, pose, role, health) in &leaders {
            if *role == crate::mode::Mode::Leader && !health.is_lost() {
                let slot = &mut at[destinations.swarms.of(id.0)];
                if slot.is_none_or(|(best, _)| *id < best) {
                    *slot = Some((*id, pose.position));
                }
            }
        }
        for (destination, leader) in destinations.by_swarm.iter_mut().zip(at) {
            if let (Some(route), Some((_, p))) = (&destination.route, leader) {
                let next = route.advanced(p, swarm.arrival_radius);
                if next != *route {
                    destination.route = Some(next);
                }
            }
        }
    }
    for (k, destination) in destinations.by_swarm.iter_mut().enumerate() {
        let next = destination.at(clock.t_s);
        if next != destination.current {
            destination.current = next;
            moved.write(DestinationMoved { swarm: k as u32 + 1, to: next });
        }
    }
}

/// Clock, message buffers and destination, first in the Script stage.
pub struct ScriptPlugin;

impl SimPlugin for ScriptPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        MessageRegistry::register_message::<DestinationMoved>(world);
        stages.add_script(ScriptSystems::Clock, (advance_clock, message_update_system).chain());
        stages.add_script(ScriptSystems::Timeline, update_destination);
    }
}

impl From<&crate::scenario::Scenario> for Destinations {
    /// Every swarm's destination schedule, starting at its first waypoint; or the scenario's
    /// route, for a swarm without a schedule.
    fn from(s: &crate::scenario::Scenario) -> Self {
        let route = (!s.route.is_empty()).then(|| Route {
            points: s.route.iter().map(|p| Vec2::new(p.x, p.y)).collect(),
            loops: s.route_loops,
            next: 0,
            laps: 0,
        });
        Destinations {
            swarms: s.swarm_ranges(),
            by_swarm: s
                .swarms()
                .iter()
                .map(|l| match &route {
                    Some(route) if l.destination.is_empty() => {
                        Destination { current: route.points[0], schedule: Vec::new(), route: Some(route.clone()) }
                    }
                    _ => Destination {
                        current: l.destination.first().map_or(Vec2::ZERO, |w| Vec2::new(w.x, w.y)),
                        schedule: l.destination.iter().map(|w| (w.t_s, Vec2::new(w.x, w.y))).collect(),
                        route: None,
                    },
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(loops: bool) -> Route {
        let points = vec![Vec2::new(0.0, 0.0), Vec2::new(100.0, 0.0), Vec2::new(100.0, 100.0)];
        Route { points, loops, next: 0, laps: 0 }
    }

    #[test]
    fn a_route_moves_on_within_the_arrival_radius_and_a_patrol_loops() {
        let r = square(true);
        assert_eq!(r.advanced(Vec2::new(5.0, 0.0), 3.0), r, "not there yet");
        let r = r.advanced(Vec2::new(2.0, 1.0), 3.0);
        assert_eq!(r.next, 1);
        let r = r.advanced(Vec2::new(99.0, 0.5), 3.0).advanced(Vec2::new(100.0, 98.0), 3.0);
        assert_eq!((r.next, r.laps), (0, 1), "after the last point, the first again");
        let once = square(false);
        let end = once.advanced(Vec2::ZERO, 3.0).advanced(Vec2::new(100.0, 0.0), 3.0).advanced(Vec2::new(100.0, 100.0), 3.0);
        assert_eq!((end.next, end.laps), (2, 1), "a route that does not loop ends at its last point");
        assert_eq!(end.advanced(Vec2::new(100.0, 100.0), 3.0), end);
    }
}
