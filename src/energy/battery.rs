//! Batteries that run out: which agents' batteries are empty and when, and the mission end
//! that waits for them (`until: BatteryEmpty(First | Half | All)`).

use bevy_ecs::prelude::*;

use crate::agent::AgentId;
pub use crate::scenario::{Until, UntilBatteryEmpty};

/// An agent's battery ran out this tick: it lands (`faults::apply_faults` marks it lost at the
/// start of the next tick) and, if it led, its followers elect a successor. Written by
/// `account_energy`.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatteryEmpty {
    pub agent: AgentId,
}

/// Every battery that ran out, in the order they did (ids ascending within a tick): (agent, s);
/// and the mission end that waits for them. Inserted by `spawn`; `emptied` written by
/// `account_energy`.
#[derive(Resource, Debug, Clone, Default)]
pub struct Batteries {
    pub emptied: Vec<(AgentId, f64)>,
    /// The scenario's `until`.
    pub until: Until,
    /// Agents in the world.
    pub agents: u64,
}

impl Batteries {
    /// Whether the scenario's `until` says the mission is over.
    pub fn over(&self) -> bool {
        self.mission_over(self.until, self.agents)
    }

    /// Whether `until` says the mission is over, with `agents` agents in the world.
    pub fn mission_over(&self, until: Until, agents: u64) -> bool {
        let empty = self.emptied.len() as u64;
        match until {
            Until::Duration => false,
            Until::BatteryEmpty(UntilBatteryEmpty::First) => empty >= 1,
            Until::BatteryEmpty(UntilBatteryEmpty::Half) => 2 * empty >= agents,
            Until::BatteryEmpty(UntilBatteryEmpty::All) => empty >= agents,
        }
    }

    /// When the first battery ran out, s.
    pub fn first_s(&self) -> Option<f64> {
        self.emptied.first().map(|e| e.1)
    }

    /// When agent `id`'s battery ran out, s.
    pub fn of(&self, id: AgentId) -> Option<f64> {
        self.emptied.iter().find(|e| e.0 == id).map(|e| e.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mission_ends_when_the_asked_share_of_batteries_is_empty() {
        let mut b = Batteries::default();
        let first = Until::BatteryEmpty(UntilBatteryEmpty::First);
        let half = Until::BatteryEmpty(UntilBatteryEmpty::Half);
        let all = Until::BatteryEmpty(UntilBatteryEmpty::All);
        assert!(!b.mission_over(first, 5) && !b.mission_over(Until::Duration, 5));
        b.emptied.push((AgentId(1), 10.0));
        assert!(b.mission_over(first, 5) && !b.mission_over(half, 5));
        b.emptied.extend([(AgentId(2), 11.0), (AgentId(3), 12.0)]);
        assert!(b.mission_over(half, 5) && !b.mission_over(all, 5) && !b.mission_over(Until::Duration, 5));
        b.emptied.extend([(AgentId(4), 13.0), (AgentId(5), 14.0)]);
        assert!(b.mission_over(all, 5));
        assert_eq!((b.first_s(), b.of(AgentId(3)), b.of(AgentId(9))), (Some(10.0), Some(12.0), None));
    }
}
