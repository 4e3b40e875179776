//! Adaptive consciousness (Algorithms 2 and 5): each follower's mode and sensor state under
//! the run's policy, and the leader-timeout fail-safe.

pub mod decide;
mod elect;
mod handover;
mod leadership;
mod set_dynamic;
mod systems;
pub mod threat;

pub use handover::{Handover, Handovers};
pub use leadership::{Rotation, due as handover_due};
pub use set_dynamic::{Dynamic, DynamicDeclared};
pub use systems::{AdaptState, ModeParams, ModePlugin};

use bevy_ecs::prelude::*;

use crate::agent::AgentId;

/// What an agent is doing with its senses. Written by `apply_sensing_policy` (Adapt).
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The swarm's leader: sensor always on.
    Leader,
    /// Following on translated coordinates, sensor off (`Follow_Mode`).
    LowConscious,
    /// Sensing and avoiding on its own detections, still keeping its slot.
    HighConscious,
    /// Leader not heard for `timeout_s`: sensor on, navigating to the destination itself (Alg. 5).
    SelfLeader,
}

impl Mode {
    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Leader => "leader",
            Mode::LowConscious => "low",
            Mode::HighConscious => "high",
            Mode::SelfLeader => "self-leader",
        }
    }

    /// Leader or follower: an agent leads exactly while its mode is `Leader` (spawn, the
    /// election and the handover change the two together).
    pub fn role(self) -> crate::agent::Role {
        if self == Mode::Leader { crate::agent::Role::Leader } else { crate::agent::Role::Follower }
    }

    /// High-conscious in the paper's sense: deciding on its own sensor data.
    pub fn is_high_conscious(self) -> bool {
        matches!(self, Mode::HighConscious | Mode::SelfLeader)
    }
}

/// The paper's `Lead_is_Alive`: whether the follower's leader was heard within the timeout.
/// Written by `update_leader_links` (Adapt).
#[derive(Component, Debug, Clone, Copy)]
pub struct LeaderLink {
    pub alive: bool,
}

/// A follower changed mode.
#[derive(Message, Debug, Clone, Copy)]
pub struct ModeChanged {
    pub agent: AgentId,
    pub from: Mode,
    pub to: Mode,
}

/// A sensor was switched on or off.
#[derive(Message, Debug, Clone, Copy)]
pub struct SensorSwitched {
    pub agent: AgentId,
    pub on: bool,
}
