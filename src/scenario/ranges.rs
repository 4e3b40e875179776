//! Which ids each swarm holds: derived from the scenario's swarms, shared by the stages
//! (re-exported by `agent`).

/// Which swarm an agent belongs to. Swarm k (0: the scenario's `swarm`, k: `more_swarms[k − 1]`)
/// holds the ids from its first up to the next swarm's first, its leader first, so no agent
/// carries its swarm. The default is one swarm holding every id.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SwarmRanges {
    /// First agent id of each swarm after the first, increasing.
    later_first_ids: Vec<u32>,
}

impl SwarmRanges {
    /// From every swarm's first id, in swarm order (the first swarm's is 1).
    pub fn new(first_ids: &[u32]) -> Self {
        Self { later_first_ids: first_ids.iter().skip(1).copied().collect() }
    }

    /// The swarm holding agent `id`.
    pub fn of(&self, id: u32) -> usize {
        self.later_first_ids.partition_point(|first| *first <= id)
    }

    /// First agent id (its leader at start) of swarm `k`.
    pub fn first_id(&self, k: usize) -> u32 {
        if k == 0 { 1 } else { self.later_first_ids[k - 1] }
    }

    pub fn count(&self) -> usize {
        self.later_first_ids.len() + 1
    }

    pub fn is_single(&self) -> bool {
        self.later_first_ids.is_empty()
    }
}
