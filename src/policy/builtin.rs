//! What the paper's three sensing policies do (Figure 8).

use super::{Conscious, FollowerView, Memory, Policy, SensingPolicy};
use crate::mode::Mode;

impl SensingPolicy for Policy {
    fn name(&self) -> &str {
        Policy::name(*self)
    }

    fn decide(&self, view: &FollowerView<'_>, memory: &mut Memory) -> Conscious {
        match self {
            Policy::AlwaysOn => Conscious::High,
            Policy::LeaderTriggered if view.translated_count == 0 => Conscious::Low,
            Policy::LeaderTriggered => Conscious::High,
            Policy::Adaptive => adaptive(view, memory),
        }
    }

    fn senses_from_start(&self) -> bool {
        *self == Policy::AlwaysOn
    }

    fn cross_checks(&self) -> bool {
        *self == Policy::Adaptive
    }
}

/// The paper's rule (Algorithms 2 and 6): a low-conscious follower whose `Dynamic` flag is set
/// turns its sensor on for a threat (or its translation found wrong); a high-conscious one
/// turns it off after `release_s` with nothing to watch, and clears `Dynamic`. Beyond the
/// paper, a path ahead through space no leader has seen free keeps the sensor on.
pub fn adaptive(view: &FollowerView<'_>, memory: &mut Memory) -> Conscious {
    match view.mode {
        Mode::HighConscious if view.sensor_on => {
            if view.threatened || view.mismatched || view.unseen_ahead || view.sensor_busy() {
                memory.quiet_since_s = None;
                Conscious::High
            } else {
                let since = *memory.quiet_since_s.get_or_insert(view.t_s);
                if view.t_s - since >= view.release_s - 1e-9 {
                    memory.dynamic = false;
                    Conscious::Low
                } else {
                    Conscious::High
                }
            }
        }
        _ if view.unseen_ahead => {
            memory.quiet_since_s = None;
            Conscious::High
        }
        _ if memory.dynamic => {
            if view.threatened || view.mismatched {
                memory.quiet_since_s = None;
                Conscious::High
            } else {
                // Algorithm 6, line 12, while following: nothing the leader reports is moving,
                // and nothing moving is in range.
                if !view.any_reported_moving && !view.moving_in_range {
                    memory.dynamic = false;
                }
                Conscious::Low
            }
        }
        _ => Conscious::Low,
    }
}
