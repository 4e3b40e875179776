//! Each agent's own radio, reached from a loop over the agents that runs on every thread.

use bevy_ecs::prelude::*;

use super::{Inbox, RadioLedger};
use crate::agent::MountedOn;

/// The radios' ledgers (written) and inboxes (read), each handed only to the agent it is mounted
/// on (its `MountedOn`): a loop over the agents, cut into pieces on the pool's threads, takes
/// each agent's radio by its `Devices::radio` and writes that ledger with no other thread
/// holding it, whatever the `Devices` of the other agents say. The radios stay entities; only the
/// way to them is shared.
#[derive(bevy_ecs::system::SystemParam)]
pub struct OwnRadios<'w, 's> {
    radios: Query<'w, 's, (&'static mut RadioLedger, &'static Inbox)>,
    /// Read-only: no `MountedOn` changes while the system runs.
    mounts: Query<'w, 's, &'static MountedOn>,
}

impl OwnRadios<'_, '_> {
    /// The ledger and inbox of `radio`, if it is mounted on `agent` (`None` otherwise, or when
    /// it is not a radio).
    ///
    /// # Safety
    ///
    /// Call it for `agent` only while nothing it handed out for `agent` before is still alive (a
    /// loop that visits each agent once does so). Then no two live results share a ledger: a
    /// radio is mounted on one agent only.
    pub unsafe fn of(&self, agent: Entity, radio: Entity) -> Option<(Mut<'_, RadioLedger>, &Inbox)> {
        if self.mounts.get(radio).ok()?.0 != agent {
            return None;
        }
        // SAFETY: the radio is `agent`'s alone (its `MountedOn`, which cannot change while the
        // system runs), nothing handed out for `agent` before is alive (the caller's promise), and
        // no other way to the ledgers is open (the queries are this type's own): this is the one
        // live reference to that ledger.
        unsafe { self.radios.get_unchecked(radio) }.ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy_ecs::system::RunSystemOnce;

    /// A radio goes to the agent it is mounted on and to no other, even one whose `Devices`
    /// (wrongly) name it too; an entity that is no radio goes to no one.
    #[test]
    fn a_radio_is_handed_only_to_the_agent_it_is_mounted_on() {
        let mut world = World::new();
        let [owner, other] = [(); 2].map(|_| world.spawn_empty().id());
        let radio = world.spawn((MountedOn(owner), Inbox::default(), RadioLedger::default())).id();
        let sensor = world.spawn(MountedOn(owner)).id();
        let (owners, others, sensors) = world
            .run_system_once(move |radios: OwnRadios| {
                // SAFETY: each result is dropped before the next call.
                let owners = unsafe { radios.of(owner, radio) }.map(|(mut ledger, _)| {
                    ledger.messages_sent += 1;
                    ledger.messages_sent
                });
                let others = unsafe { radios.of(other, radio) }.is_some();
                let sensors = unsafe { radios.of(owner, sensor) }.is_some();
                (owners, others, sensors)
            })
            .unwrap();
        assert_eq!(owners, Some(1), "the owner gets its radio's ledger");
        assert!(!others, "another agent does not get it");
        assert!(!sensors, "an entity that is no radio gives no ledger");
        assert_eq!(world.get::<RadioLedger>(radio).unwrap().messages_sent, 1);
    }
}
