//! Algorithm 3 on the follower's side: it takes the leader's Set-Dynamic (a `SetDynamic`
//! message from the CrossCheck stage) into its own `Dynamic` flag, in `AdaptSystems::Links`.

use bevy_ecs::prelude::*;

use super::AdaptState;
use crate::agent::AgentId;
use crate::cross_check::{DynamicReason, SetDynamic};
use crate::time::SimClock;

/// The paper's `Dynamic` flag of one follower. Set by `take_set_dynamic`, cleared by
/// `apply_sensing_policy` (Algorithm 6, line 12); both in Adapt.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct Dynamic {
    pub on: bool,
}

/// A follower's `Dynamic` flag turned on (for telemetry). Written by `take_set_dynamic`.
#[derive(Message, Debug, Clone, Copy)]
pub struct DynamicDeclared {
    pub agent: AgentId,
    pub reason: DynamicReason,
}

/// Sets `Dynamic` on every follower the leader Set-Dynamic this tick, and notes a mismatch's
/// time in its `AdaptState` (it then senses for itself for `release_s`).
pub(crate) fn take_set_dynamic(
    clock: Res<SimClock>,
    mut set: MessageReader<SetDynamic>,
    mut followers: Query<(&AgentId, &mut Dynamic, &mut AdaptState)>,
    mut declared: MessageWriter<DynamicDeclared>,
) {
    for m in set.read() {
        let Ok((id, mut dynamic, mut adapt)) = followers.get_mut(m.follower) else { continue };
        if matches!(m.reason, DynamicReason::Mismatch { .. }) {
            adapt.mismatch_tick = Some(clock.stamp());
        }
        if !dynamic.on {
            dynamic.on = true;
            declared.write(DynamicDeclared { agent: *id, reason: m.reason });
        }
    }
}
