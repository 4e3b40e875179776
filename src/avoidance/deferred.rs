//! Which agents the Avoid stage's first pass leaves to its second (`steer_agents`).

use bevy_ecs::prelude::Entity;

use crate::agent::AgentId;

/// The agents `steer_agents`' first pass leaves to the second: a flag per agent id, set from
/// any thread without a lock (a wave of hundreds of thousands, when a swarm meets an obstacle,
/// costs no queue and no sort), and, while they are too few for the loop over every agent to
/// split across threads, a list of them with their entities, each then steered by itself.
pub(super) struct Deferred {
    by_id: Vec<std::sync::atomic::AtomicBool>,
    /// Ids beyond `by_id` (none while it covers every agent: `SeparationPush` is that long).
    beyond: crate::parallel::Reports<u32>,
    few: crate::parallel::Reports<(AgentId, Entity)>,
    count: std::sync::atomic::AtomicUsize,
    /// Set once there are enough to split the loop over every agent: no more are listed (nor
    /// counted: no shared write).
    many: std::sync::atomic::AtomicBool,
}

impl Deferred {
    pub(super) fn new(ids: usize) -> Self {
        Self {
            by_id: std::iter::repeat_with(Default::default).take(ids).collect(),
            beyond: Default::default(),
            few: Default::default(),
            count: Default::default(),
            many: Default::default(),
        }
    }

    pub(super) fn add(&self, id: AgentId, entity: Entity) {
        use std::sync::atomic::Ordering::Relaxed;
        match self.by_id.get(id.0 as usize) {
            Some(flag) => flag.store(true, Relaxed),
            None => self.beyond.push(id.0),
        }
        // Listed until there are enough for the loop over every agent to split (never on one
        // thread: there each is steered by itself, however many).
        if !self.many.load(Relaxed) {
            if crate::parallel::is_parallel(self.count.fetch_add(1, Relaxed) + 1, crate::parallel::PARALLEL_MIN_ITEMS) {
                self.many.store(true, Relaxed);
            } else {
                self.few.push((id, entity));
            }
        }
    }

    /// Who was deferred, by id, and all of them in id order if they are few (`None`: none at all).
    pub(super) fn taken(self) -> Option<(Vec<bool>, Option<Vec<(AgentId, Entity)>>)> {
        let many = self.many.into_inner();
        if !many && self.count.into_inner() == 0 {
            return None;
        }
        let mark = |wanted: &mut Vec<bool>, i: usize| {
            if wanted.len() <= i {
                wanted.resize(i + 1, false);
            }
            wanted[i] = true;
        };
        if !many {
            // As long as the highest id among them, as `rows_for` walks it.
            let few = self.few.sorted_by_key(|d| d.0);
            let mut wanted = Vec::new();
            few.iter().for_each(|d| mark(&mut wanted, d.0.0 as usize));
            return Some((wanted, Some(few)));
        }
        let mut wanted: Vec<bool> = self.by_id.into_iter().map(std::sync::atomic::AtomicBool::into_inner).collect();
        self.beyond.sorted_by_key(|&id| id).into_iter().for_each(|id| mark(&mut wanted, id as usize));
        Some((wanted, None))
    }
}
