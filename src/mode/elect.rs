//! The election that replaces a lost leader (beyond the paper): once the followers of a lost
//! agent have timed out (Algorithm 5), the one with the most battery left takes its place, ties to
//! the lowest id; its former siblings follow it, their slots moved so that the formation keeps
//! its shape around it. Runs in `AdaptSystems::Election`.

use bevy_ecs::prelude::*;

use super::{LeaderLink, Mode, ModeChanged};
use crate::agent::{AgentId, Devices};
use crate::comms::{RadioLedger, RelayedRecently};
use crate::energy::{EnergyLedger, PowerParams, agent_energy};
use crate::faults::Health;
use crate::formation::{Broadcaster, FormationSlot};
use crate::frames::LeaderEstimate;
use crate::time::SimClock;

type Agent<'a> =
    (Entity, &'a AgentId, &'a mut Health, Option<&'a mut FormationSlot>, Option<&'a LeaderLink>, &'a Devices, &'a EnergyLedger, &'a mut Mode);

/// For each lost agent that others follow: once every one of its followers that is not lost
/// itself has timed out (Algorithm 5), the one with the most battery left (mWh; ties to the
/// lowest id) takes its place. A successor to the root leader becomes `Mode::Leader` (the policy
/// then switches its sensor on, as every leader's) and flies to the destination; a successor to a sub-leader takes its slot under its
/// leader. The others follow the successor, their slot offsets moved by its old offset, so the
/// formation keeps its shape.
#[allow(clippy::too_many_arguments)]
pub(crate) fn elect_new_leaders(
    mut commands: Commands,
    clock: Res<SimClock>,
    power: Res<PowerParams>,
    mut agents: Query<Agent>,
    radios: Query<&RadioLedger>,
    mut mode_changes: MessageWriter<ModeChanged>,
    mut replies: ResMut<crate::cross_check::RepliesInFlight>,
) {
    let mut vacancies: Vec<(AgentId, Entity, Option<FormationSlot>)> =
        agents.iter().filter(|a| a.2.is_lost() && !a.2.succeeded).map(|a| (*a.1, a.0, a.3.copied())).collect();
    if vacancies.is_empty() {
        return;
    }
    vacancies.sort_by_key(|v| v.0);
    for (_, vacant, vacant_slot) in vacancies {
        // (id, entity, timed out, offset, battery left mWh) of each live follower of the lost agent.
        let mut followers: Vec<(AgentId, Entity, bool, glam::Vec2, f64)> = agents
            .iter()
            .filter(|a| !a.2.is_lost() && a.3.as_ref().is_some_and(|s| s.leader == vacant))
            .map(|(e, id, _, slot, link, devices, ledger, ..)| {
                let used = agent_energy(&clock, ledger, &power, radios.get(devices.radio).ok()).total;
                (*id, e, link.is_some_and(|l| !l.alive), slot.map_or(glam::Vec2::ZERO, |s| s.offset), power.battery_mwh - used)
            })
            .collect();
        if !followers.iter().all(|f| f.2) {
            continue;
        }
        if let Ok((_, _, mut health, ..)) = agents.get_mut(vacant) {
            health.succeeded = true;
        }
        followers.sort_by(|a, b| b.4.total_cmp(&a.4).then(a.0.cmp(&b.0)));
        let Some(&(successor_id, successor, _, moved_by, _)) = followers.first() else { continue };
        for &(_, sibling, ..) in &followers[1..] {
            if let Ok((_, _, _, Some(mut slot), ..)) = agents.get_mut(sibling) {
                slot.leader = successor;
                slot.offset -= moved_by;
            }
        }
        let Ok((_, _, _, slot, _, _, _, mut mode)) = agents.get_mut(successor) else { continue };
        match vacant_slot {
            None => {
                mode_changes.write(ModeChanged { agent: successor_id, from: *mode, to: Mode::Leader });
                *mode = Mode::Leader;
                // Its sensor is switched on by `apply_sensing_policy`, next in Adapt, as every
                // leader's is.
                commands.entity(successor).remove::<(FormationSlot, LeaderLink, LeaderEstimate)>().insert(Broadcaster);
                replies.withdraw(successor);
            }
            Some(inherited) => {
                if let Some(mut slot) = slot {
                    *slot = inherited;
                }
                commands.entity(successor).insert((Broadcaster, RelayedRecently::default()));
            }
        }
    }
}
