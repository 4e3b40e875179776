//! The paper's three sensing policies by name (Figure 8): plain data, so that `scenario/`
//! can name one and stay a leaf. What each does is `builtin.rs`.

use serde::{Deserialize, Serialize};

/// Who keeps a ranging sensor on. The leader's sensor is on under every policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, schemars::JsonSchema)]
pub enum Policy {
    /// Every sensor on for the whole mission.
    AlwaysOn,
    /// The paper's reference [17]: followers' sensors on while the leader detects an obstacle.
    LeaderTriggered,
    /// The paper's proposal: followers decide for themselves (Algorithms 2, 5, 6).
    #[default]
    Adaptive,
}

impl Policy {
    /// Every built-in policy, in the order of the paper's Figure 8.
    pub const ALL: [Policy; 3] = [Policy::AlwaysOn, Policy::LeaderTriggered, Policy::Adaptive];

    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Policy::AlwaysOn => "always-on",
            Policy::LeaderTriggered => "leader-triggered",
            Policy::Adaptive => "adaptive",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }
}
