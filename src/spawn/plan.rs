//! Where each follower starts and whom it follows, worked out before any agent is spawned: pure
//! arithmetic on the scenario's swarms, so `populate` runs it on the pool beside the device
//! batches.

use glam::Vec2;

use crate::formation::slots;
use crate::geometry::rotate;
use crate::scenario::SwarmLayout;

/// Whom a follower follows while the world is being built: the leader of the swarm at that
/// index, or the follower planned at that index.
#[derive(Debug, Clone, Copy)]
pub(super) enum Parent {
    Leader(u32),
    Follower(u32),
}

/// One follower to spawn (its devices are the pair at the same index): id, start pose (m,
/// rad), where it sits in its leader's frame (m), its parent, its slot offset (m, parent frame)
/// and depth, whether others follow it. 48 bytes: at 10^6 followers the plans are fresh pages
/// of the spawn's, so what can be looked up (the parent's position, the devices) is not kept.
#[derive(Debug, Clone, Copy)]
pub(super) struct FollowerPlan {
    pub id: u32,
    pub position: Vec2,
    pub in_formation: Vec2,
    pub heading: f32,
    pub parent: Parent,
    pub offset: Vec2,
    pub depth: u32,
    pub relay: bool,
}

/// Every swarm's followers, planned.
pub(super) struct Planned {
    /// In slot order, swarm after swarm; parents come before their followers.
    pub followers: Vec<FollowerPlan>,
    /// Whether each swarm's leader is followed by anyone (then it broadcasts).
    pub leader_broadcasts: Vec<bool>,
    /// The deepest formation's depth behind its leader, m (`MapMemory`).
    pub depth_m: f32,
}

impl Planned {
    /// The start position of `plan`'s parent, m.
    pub fn parent_position(&self, swarms: &[SwarmLayout], plan: &FollowerPlan) -> Vec2 {
        match plan.parent {
            Parent::Leader(swarm) => start_of(&swarms[swarm as usize]),
            Parent::Follower(k) => self.followers[k as usize].position,
        }
    }
}

/// A swarm's start position, m.
pub(super) fn start_of(layout: &SwarmLayout) -> Vec2 {
    Vec2::new(layout.start.x, layout.start.y)
}

/// The plans of every swarm's followers, with the depth of each as `slot_positions` adds it up
/// (the same sums, so the depth is the bits `MapMemory::new` finds).
pub(super) fn plan_followers(swarms: &[SwarmLayout]) -> Planned {
    let count = swarms.iter().map(SwarmLayout::followers).sum();
    let mut planned = Planned { followers: Vec::with_capacity(count), leader_broadcasts: Vec::with_capacity(swarms.len()), depth_m: 0.0 };
    for (swarm, layout) in swarms.iter().enumerate() {
        let start = start_of(layout);
        let heading = layout.start.heading_deg.to_radians();
        let followers = layout.followers();
        let slots = slots(layout.formation, followers);
        // Who others follow, by slot index (0 = the leader): they broadcast.
        let mut broadcasts = vec![false; followers + 1];
        for slot in &slots {
            broadcasts[slot.parent] = true;
        }
        planned.leader_broadcasts.push(broadcasts[0]);
        let plans = &mut planned.followers;
        let first = plans.len();
        for (k, slot) in slots.iter().enumerate() {
            let (parent, parent_position, parent_in_formation, parent_depth) = match slot.parent {
                0 => (Parent::Leader(swarm as u32), start, Vec2::ZERO, 0),
                p => {
                    let plan = &plans[first + p - 1];
                    (Parent::Follower((first + p - 1) as u32), plan.position, plan.in_formation, plan.depth)
                }
            };
            let in_formation = parent_in_formation + slot.offset;
            planned.depth_m = planned.depth_m.max(-in_formation.x);
            plans.push(FollowerPlan {
                id: layout.first_id + k as u32 + 1,
                position: parent_position + rotate(slot.offset, heading),
                in_formation,
                heading,
                parent,
                offset: slot.offset,
                depth: parent_depth + 1,
                relay: broadcasts[k + 1],
            });
        }
    }
    planned
}
