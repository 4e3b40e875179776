//! Reciprocal agent–agent avoidance: each agent's neighbours within avoidance reach, listed
//! once per tick, and the ORCA half-planes they give (`orca.rs`). A neighbour is known from its
//! latest beacon (`comms::Beacons`), dead-reckoned to now: its believed position and velocity,
//! never its true pose, and no sensor is needed.
//!
//! Responsibility: two agents that both avoid take half of the move each; a swarm's leader
//! holds its course through its own followers (they take all of it) but shares with agents of
//! other swarms; an agent turning on the spot (its beacon says so) cannot move this step, so
//! its neighbours take all of it.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::orca::{HalfPlane, Mover, half_plane};
use crate::agent::{AgentId, Pose, SwarmParams, SwarmRanges};
use crate::comms::Beacons;
use crate::spatial::{IdPair, NeighbourPairs, SEPARATION_CELL_M, for_each_near_pair};

/// The longest agent–agent horizon, s.
pub const AGENT_HORIZON_S: f32 = 2.0;

/// The agent–agent horizon τ, s: `AGENT_HORIZON_S`, shortened so that the reach
/// `min_separation + 2 · max_speed · τ` stays within the neighbour grid's cell (so large swarms
/// find every neighbour that matters in the pairs Account already lists), but at least 0.5 s.
pub fn agent_horizon_s(swarm: &SwarmParams) -> f32 {
    ((SEPARATION_CELL_M - swarm.min_separation) / (2.0 * swarm.max_speed)).clamp(0.5, AGENT_HORIZON_S)
}

/// Beyond this distance, m, no pair of velocities within top speed brings two agents within
/// `min_separation` inside the horizon: such a neighbour gives no constraint.
pub fn agent_reach_m(swarm: &SwarmParams) -> f32 {
    swarm.min_separation + 2.0 * swarm.max_speed * agent_horizon_s(swarm)
}

/// Each agent's neighbours within `agent_reach_m`, by true position (who is near enough to
/// matter; what an agent uses of them is their beacon), summed up for every agent in one walk
/// over the pairs (`Nearby`), and listed one by one only for the agents that the summary cannot
/// settle (`rows_for`). Written by `list_agent_neighbours` (Avoid) and, between its two
/// passes, by `steer_agents`; read by `steer_agents`.
#[derive(Resource, Debug, Default)]
pub struct AgentNeighbours {
    /// What the beacons say of each agent's neighbours, by agent id (`Nearby::NONE` past the end).
    nearby: Vec<Nearby>,
    /// The same over other swarms' agents only, what a leader gives way to (empty with one swarm).
    foreign: Vec<Nearby>,
    /// The rows of the agents `rows_for` was asked about.
    rows: Rows,
    /// The pairs of the first tick (found here; later ticks use Account's `NeighbourPairs`).
    first_pairs: Vec<IdPair>,
    /// Whether this tick's pairs are `first_pairs`.
    own_pairs: bool,
    /// What each agent's latest beacon says of it now, by agent id: dead-reckoned once per tick.
    pub heard: Vec<Heard>,
    /// The summaries (`nearby`, `foreign`) of each thread's run of pairs but the first, merged
    /// into those (`summarise_in_shares`); kept from tick to tick.
    partial: Vec<(Vec<Nearby>, Vec<Nearby>)>,
    /// Whether the summaries hold `Nearby::apart_m`: only when an agent's own beacon can be
    /// older than this tick by design (beacons less often than every tick). Otherwise it is
    /// where the agent believes it is, but for a beacon lost to a fault, and `settle` leaves
    /// such an agent to the full check.
    apart_summed: bool,
}

/// How the pairs are summed up: the agent–agent horizon τ (s), and whether `Nearby::apart_m`
/// is.
#[derive(Debug, Clone, Copy)]
struct Terms {
    tau_s: f32,
    apart: bool,
}

/// An agent as its latest beacon tells it at this tick: position dead-reckoned to now m (the
/// same arithmetic as `Beacon::position_at`), velocity m/s, and whether it leads or is turning
/// on the spot. `known` is false when it was never heard or is lost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Heard {
    pub position: Vec2,
    pub velocity: Vec2,
    pub known: bool,
    pub leads: bool,
    pub turning: bool,
}

impl Heard {
    /// Every agent's latest beacon, at the start of `clock`'s tick, by agent id.
    pub fn table(beacons: &Beacons, clock: &crate::time::SimClock, out: &mut Vec<Heard>) {
        out.clear();
        out.extend(beacons.by_id.iter().map(|b| match b {
            Some(b) => Heard { position: b.position_at(clock), velocity: b.velocity, known: true, leads: b.leads, turning: b.turning },
            None => Heard::default(),
        }));
    }
}

/// What the beacons say of the neighbours an agent gives way to (`each_neighbour`), from the
/// pairs within avoidance reach by true position: enough to certify that none of their planes
/// can bind (`AgentNeighbours::settle`) without listing them. Of two beacons (dead-reckoned to
/// now) `d` m apart, `p` from the agent to its neighbour and `Δv` the agent's velocity less
/// the neighbour's (m/s). 12 bytes: whether any pair lists the agent is in `nearest_m2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearby {
    /// Least `d − τ Δv·p / d` (the same for both agents of a pair), m; ∞: none known.
    pub closing_m: f32,
    /// Least `d − τ |Δv|`, m; ∞: none known, or not summed up (`AgentNeighbours::apart_summed`).
    pub apart_m: f32,
    /// Least `d²`, m², computed as the full check computes it (at most `LISTED_M2`);
    /// `LISTED_M2`: listed, none known; ∞: not listed.
    pub nearest_m2: f32,
}

/// The least `d²` of a summary whose agent some pair lists but none of whose neighbours is
/// known (never heard, or lost), m²: beyond any reach.
const LISTED_M2: f32 = f32::MAX;

/// The lesser, a NaN never taken: the same whatever the order.
#[inline(always)]
fn least(m: f32, x: f32) -> f32 {
    if x < m { x } else { m }
}

impl Nearby {
    pub const NONE: Nearby = Nearby { closing_m: f32::INFINITY, apart_m: f32::INFINITY, nearest_m2: f32::INFINITY };

    /// Whether any pair lists the agent at all, known or not (its row is not empty).
    pub fn listed(&self) -> bool {
        self.nearest_m2 <= LISTED_M2
    }

    /// Listed by a pair whose other agent is not known.
    #[inline]
    fn list(&mut self) {
        self.nearest_m2 = least(self.nearest_m2, LISTED_M2);
    }

    /// This summary and `other`'s as one: the least of each.
    #[inline]
    fn merge(&mut self, other: &Nearby) {
        self.closing_m = least(self.closing_m, other.closing_m);
        self.apart_m = least(self.apart_m, other.apart_m);
        self.nearest_m2 = least(self.nearest_m2, other.nearest_m2);
    }

    /// One more neighbour, as above (listed whatever its distance: one beyond `LISTED_M2`, or
    /// NaN, counts as `LISTED_M2`), its `apart_m` only with `APART`.
    #[inline]
    fn add<const APART: bool>(&mut self, closing_m: f32, apart_m: f32, distance_m2: f32) {
        self.closing_m = least(self.closing_m, closing_m);
        if APART {
            self.apart_m = least(self.apart_m, apart_m);
        }
        self.nearest_m2 = least(self.nearest_m2, distance_m2.min(LISTED_M2));
    }
}

/// What the summary settles for one agent about its neighbours' planes (`AgentNeighbours::settle`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Settled {
    /// It gives way to none of them: no plane.
    NoPlane,
    /// At least one gives a plane, and each is certainly slack ([`all_clear`] would say so).
    AllClear,
    /// Not settled: list them ([`AgentNeighbours::rows_for`]) and check each.
    Unsure,
}

impl AgentNeighbours {
    /// Agent `id`'s summary (every summary is `NONE` for an id it does not hold).
    pub fn nearby(&self, id: u32) -> Nearby {
        self.nearby.get(id as usize).copied().unwrap_or(Nearby::NONE)
    }

    /// What [`all_clear`] with `a` and `slack` would say, if the summary settles it, without the
    /// agent's row. The summary measures from the agent's own beacon:
    /// - Where the agent believes it is is where its beacon says (the common case), the full
    ///   check's distances are the summary's, to the bit, and only the velocity it flew differs
    ///   from its beacon's, by `f` m/s: each neighbour's `d − τ Δv·p / d` is at least
    ///   `closing − τ f`.
    /// - Otherwise its believed position is `e` m off: each neighbour is at least `d − e` away
    ///   with `|Δv|` at most `f` more, so `d − τ |Δv|` is at least `apart − e − τ f`.
    ///
    /// Either way `d² − τ Δv·p = d (d − τ Δv·p / d)`, at least `d` times that bound, which is
    /// what [`all_clear`] checks against (`ClearBound::holds_beyond`); and every neighbour must be
    /// farther than the combined radius (the second bound implies it, the first does not).
    pub fn settle(&self, a: Avoider, swarm: &SwarmParams, slack: f32) -> Settled {
        let Some(own) = self.heard.get(a.id as usize).filter(|h| h.known) else { return Settled::Unsure };
        let summary = match a.leads {
            false => self.nearby(a.id),
            true if a.swarms.is_single() => return Settled::NoPlane,
            true => self.foreign.get(a.id as usize).copied().unwrap_or(Nearby::NONE),
        };
        let tau = agent_horizon_s(swarm);
        let reach = agent_reach_m(swarm);
        let f = own.velocity.distance(a.me.velocity);
        let r = swarm.min_separation;
        let (counted, least) = if own.position == a.me.position {
            // A neighbour moving away may have a `closing` above its distance: inside the
            // combined radius, the full check is never clear.
            if summary.nearest_m2 <= r * r {
                return Settled::Unsure;
            }
            (summary.nearest_m2 <= reach * reach, summary.closing_m - tau * f)
        } else {
            if !self.apart_summed {
                return Settled::Unsure;
            }
            // Some neighbour certainly within reach, or none, by a margin far above round-off.
            let (nearest, e) = (summary.nearest_m2.sqrt(), own.position.distance(a.me.position));
            if nearest - e >= reach * (1.0 + 1e-4) + 1e-4 {
                (false, 0.0)
            } else if nearest + e <= reach * (1.0 - 1e-4) - 1e-4 {
                (true, summary.apart_m - e - tau * f)
            } else {
                return Settled::Unsure;
            }
        };
        // None within reach: [`all_clear`] counts none, and [`agent_planes`] gives none.
        if !counted {
            return Settled::NoPlane;
        }
        let bound = super::orca::ClearBound::new(a.me, r, tau, slack);
        if bound.holds_beyond(least) { Settled::AllClear } else { Settled::Unsure }
    }

    /// The neighbours of agent `id`, if `rows_for` listed it (`None` otherwise).
    pub fn row(&self, id: u32) -> Option<&[u32]> {
        let i = id as usize;
        let rows = &self.rows;
        rows.asked.get(i).copied().unwrap_or(false).then(|| &rows.ids[rows.start[i] as usize..rows.start[i + 1] as usize])
    }

    /// Lists the neighbours of each agent `wanted` holds true for (by agent id), from this tick's
    /// pairs (`near` after the first tick): in each row, in the pairs' order, as a full listing
    /// would.
    pub fn rows_for(&mut self, wanted: &[bool], near: &NeighbourPairs) {
        let parts = if self.own_pairs { std::slice::from_ref(&self.first_pairs) } else { near.avoid_pairs().parts() };
        self.rows.fill_in_shares(wanted, parts, crate::spatial::runs_for(parts));
    }

    /// Frees the first tick's pairs once its agents are steered (`steer_agents`, after its second
    /// pass): later ticks use Account's `NeighbourPairs`, and the two lists would otherwise be
    /// held together (8 B per pair).
    pub fn release_own_pairs(&mut self) {
        if self.own_pairs {
            self.first_pairs = Vec::new();
            self.own_pairs = false;
        }
    }

    /// Sums up the pairs `(a, b)` within avoidance reach among ids below `ids` (in parts), each
    /// agent's beacon against its neighbour's, `apart_m` too when `stale_own_beacons` (beacons
    /// less often than every tick). With threads, each thread sums up its own run of the pairs,
    /// and the runs' summaries are merged (minima: the same on any number of threads).
    fn summarise(&mut self, ids: usize, parts: &[Vec<IdPair>], tau_s: f32, swarms: &SwarmRanges, stale_own_beacons: bool) {
        let terms = Terms { tau_s, apart: stale_own_beacons };
        self.summarise_in_shares(ids, parts, terms, swarms, crate::spatial::runs_for(parts));
    }

    /// [`Self::summarise`] with the pairs cut into `shares` runs (one loop each, on the pool's
    /// threads): the first run is summed up into `nearby` and `foreign` themselves, each other
    /// one into summaries of its own (`partial`, kept from tick to tick), merged afterwards.
    /// The merge gives the one loop's summary to the bit: `Nearby::add` keeps the least of
    /// values that are never −0 (NaN never taken; being listed is the least `d²` at most
    /// `LISTED_M2`).
    fn summarise_in_shares(&mut self, ids: usize, parts: &[Vec<IdPair>], terms: Terms, swarms: &SwarmRanges, shares: usize) {
        let shares = shares.max(1);
        self.apart_summed = terms.apart;
        let several = !swarms.is_single();
        let fresh = |v: &mut Vec<Nearby>, len: usize| {
            v.clear();
            v.resize(len, Nearby::NONE);
        };
        fresh(&mut self.nearby, ids);
        fresh(&mut self.foreign, if several { ids } else { 0 });
        if shares == 1 && !several {
            for part in parts {
                sum_pairs_of_one_swarm(part, &self.heard, terms, swarms, &mut self.nearby);
            }
            return;
        }
        self.partial.resize_with(shares - 1, Default::default);
        for (near, foreign) in &mut self.partial {
            fresh(near, ids);
            fresh(foreign, if several { ids } else { 0 });
        }
        let heard = &self.heard;
        let sums = std::iter::once((&mut self.nearby, &mut self.foreign)).chain(self.partial.iter_mut().map(|(n, f)| (n, f)));
        crate::parallel::map_each(crate::spatial::pair_runs(parts, shares).into_iter().zip(sums).collect(), |(run, (near, foreign))| {
            for pairs in run {
                if several {
                    sum_pairs(pairs, heard, terms, swarms, 0, near, foreign);
                } else {
                    sum_pairs_of_one_swarm(pairs, heard, terms, swarms, near);
                }
            }
        });
        for (near, foreign) in &self.partial {
            merge_into(&mut self.nearby, near);
            merge_into(&mut self.foreign, foreign);
        }
    }
}

/// `into[i]` merged with `from[i]` for every id, as if `from`'s pairs had been added to
/// `into`'s, on every thread of the pool for many ids.
fn merge_into(into: &mut [Nearby], from: &[Nearby]) {
    let chunk = into.len().div_ceil(crate::parallel::chunks()).max(crate::parallel::PARALLEL_MIN_ITEMS);
    let merge = |(into, from): (&mut [Nearby], &[Nearby])| {
        for (n, m) in into.iter_mut().zip(from) {
            n.merge(m);
        }
    };
    crate::parallel::map_each(into.chunks_mut(chunk).zip(from.chunks(chunk)).collect(), merge);
}

/// One share of [`AgentNeighbours::summarise`], the summaries of agents `first ..` (`near`, and
/// `foreign` with several swarms): each pair (all within reach) lists both agents, and where both
/// beacons are known, each is the other's neighbour (and `foreign` when of other swarms). Only
/// the share's own agents are written.
fn sum_pairs(pairs: &[IdPair], heard: &[Heard], terms: Terms, swarms: &SwarmRanges, first: usize, near: &mut [Nearby], foreign: &mut [Nearby]) {
    let several = !swarms.is_single();
    let held = near.len();
    for &(a, b) in pairs {
        // Ids below `first` wrap round to far beyond the share: one comparison per end.
        let (i, j) = ((a as usize).wrapping_sub(first), (b as usize).wrapping_sub(first));
        let (mine_a, mine_b) = (i < held, j < held);
        if !(mine_a || mine_b) {
            continue;
        }
        // Listed whether heard or not (an agent never heard, or lost, may lie past `heard`).
        let known = heard.get(a as usize).zip(heard.get(b as usize)).filter(|(ha, hb)| ha.known && hb.known);
        let Some((ha, hb)) = known else {
            if mine_a {
                near[i].list();
            }
            if mine_b {
                near[j].list();
            }
            continue;
        };
        // (`apart` even when not asked for: the general way, for several swarms.)
        let (closing, apart, distance2) = pair_terms::<true>(ha, hb, terms.tau_s);
        let foreign_pair = several && swarms.of(a) != swarms.of(b);
        for (k, mine) in [(i, mine_a), (j, mine_b)] {
            if mine {
                near[k].add::<true>(closing, apart, distance2);
                if foreign_pair {
                    foreign[k].add::<true>(closing, apart, distance2);
                }
            }
        }
    }
}

/// [`sum_pairs`] over every id in one share with one swarm (the common case): no pair is
/// foreign and both ends of a pair are the share's, so each pair is summed up with the fewest
/// checks. A pair with an id past `near` (none, as the summary's ids are the pairs') goes
/// the general way.
fn sum_pairs_of_one_swarm(pairs: &[IdPair], heard: &[Heard], terms: Terms, swarms: &SwarmRanges, near: &mut [Nearby]) {
    // Every agent of the summary heard of or not (as when each has a beacon slot): one bound
    // check per end serves both tables.
    if heard.len() < near.len() {
        sum_pairs(pairs, heard, terms, swarms, 0, near, &mut []);
    } else if terms.apart {
        sum_heard_pairs_of_one_swarm::<true>(pairs, &heard[..near.len()], terms, swarms, near);
    } else {
        sum_heard_pairs_of_one_swarm::<false>(pairs, &heard[..near.len()], terms, swarms, near);
    }
}

/// [`sum_pairs_of_one_swarm`] with a beacon slot for every agent of the summary, `apart_m`
/// summed up only with `APART` (one loop each way, no choice per pair).
fn sum_heard_pairs_of_one_swarm<const APART: bool>(pairs: &[IdPair], heard: &[Heard], terms: Terms, swarms: &SwarmRanges, near: &mut [Nearby]) {
    let held = near.len();
    for pair @ &(a, b) in pairs {
        let (i, j) = (a as usize, b as usize);
        if i >= held || j >= held {
            sum_pairs(std::slice::from_ref(pair), heard, terms, swarms, 0, near, &mut []);
            continue;
        }
        let (ha, hb) = (&heard[i], &heard[j]);
        if !(ha.known && hb.known) {
            near[i].list();
            near[j].list();
            continue;
        }
        let (closing, apart, distance2) = pair_terms::<APART>(ha, hb, terms.tau_s);
        near[i].add::<APART>(closing, apart, distance2);
        near[j].add::<APART>(closing, apart, distance2);
    }
}

/// Of two known beacons `a` and `b` (dead-reckoned to now): `d − τ Δv·p / d` (−∞ when they
/// coincide), `d − τ |Δv|` (m) and `d²` (m²), with `p` from `a` to `b`, as `each_neighbour`
/// measures it, and `Δv` a's velocity less b's (m/s): the same for both agents of the pair.
/// (`d − τ |Δv|` only with `APART`, else ∞).
#[inline]
fn pair_terms<const APART: bool>(ha: &Heard, hb: &Heard, tau_s: f32) -> (f32, f32, f32) {
    let p = hb.position - ha.position;
    let distance2 = p.length_squared();
    let distance = distance2.sqrt();
    let dv = ha.velocity - hb.velocity;
    let closing = if distance > 0.0 { distance - tau_s * dv.dot(p) / distance } else { f32::NEG_INFINITY };
    let apart = if APART { distance - tau_s * dv.length() } else { f32::INFINITY };
    (closing, apart, distance2)
}

/// Compressed rows of neighbours by agent id, filled only for the agents asked about.
#[derive(Debug, Default)]
struct Rows {
    /// Agent `id`'s neighbours are `ids[start[id] .. start[id + 1]]` (empty unless asked).
    start: Vec<u32>,
    ids: Vec<u32>,
    /// By agent id: whether its row was asked for.
    asked: Vec<bool>,
}

impl Rows {
    /// Rebuilds the rows of the agents `wanted` holds true for, from the pairs `(a, b)` within
    /// avoidance reach (in parts, walked part after part), each row in the pairs'
    /// order whatever the threads (`shares`). Up to an eighth of the agents wanted (or a few
    /// thousand) are filled from runs of the pairs ([`Self::fill_from_runs`]: one walk, and a
    /// list of their placements about as long as their rows); more, by ranges of ids
    /// ([`Self::fill_by_id_ranges`]: two walks per thread, and no list as long as every pair).
    fn fill_in_shares(&mut self, wanted: &[bool], parts: &[Vec<IdPair>], shares: usize) {
        let asked = wanted.iter().filter(|&&w| w).count();
        if asked < crate::parallel::PARALLEL_MIN_ITEMS || asked <= wanted.len() / 8 {
            self.fill_from_runs(wanted, parts, shares);
        } else {
            self.fill_by_id_ranges(wanted, parts, shares);
        }
    }

    /// [`Self::fill_in_shares`] with each of `shares` threads filling the rows of its own range
    /// of ids (walking every pair, writing only its rows).
    fn fill_by_id_ranges(&mut self, wanted: &[bool], parts: &[Vec<IdPair>], shares: usize) {
        let ids = wanted.len();
        let shares = shares.clamp(1, ids.max(1));
        let bounds: Vec<usize> = (0..=shares).map(|k| k * ids / shares).collect();
        self.asked.clear();
        self.asked.extend_from_slice(wanted);
        // Walked twice, to count and then to place: `start[id + 1]` counts row `id`.
        self.start.clear();
        self.start.resize(ids + 1, 0);
        let mut counts: Vec<(usize, &mut [u32], &[bool])> = Vec::with_capacity(shares);
        let mut rest = &mut self.start[1..];
        for k in 0..shares {
            let (mine, after) = rest.split_at_mut(bounds[k + 1] - bounds[k]);
            counts.push((bounds[k], mine, &wanted[bounds[k]..bounds[k + 1]]));
            rest = after;
        }
        crate::parallel::map_each(counts, |(first, rows, wanted)| {
            // Ids below `first` wrap round to far beyond the rows: one comparison per end.
            let mut count = |id: u32| {
                let i = (id as usize).wrapping_sub(first);
                if wanted.get(i).copied().unwrap_or(false) {
                    rows[i] += 1;
                }
            };
            for_each_pair(parts, |a, b| {
                count(a);
                count(b);
            });
        });
        for k in 1..self.start.len() {
            self.start[k] += self.start[k - 1];
        }
        self.ids.clear();
        self.ids.resize(self.start[ids] as usize, 0);
        // `start[id]` is row `id`'s cursor while placing, so it ends at the row's end (the next
        // row's start); moved up by one row afterwards.
        let ends: Vec<usize> = bounds.iter().map(|&id| self.start[id] as usize).collect();
        let mut places: Vec<(usize, &mut [u32], usize, &mut [u32], &[bool])> = Vec::with_capacity(shares);
        let (mut cursors, mut slots) = (&mut self.start[..ids], &mut self.ids[..]);
        for k in 0..shares {
            let (mine, after) = cursors.split_at_mut(bounds[k + 1] - bounds[k]);
            let (my_slots, later) = slots.split_at_mut(ends[k + 1] - ends[k]);
            places.push((bounds[k], mine, ends[k], my_slots, &wanted[bounds[k]..bounds[k + 1]]));
            (cursors, slots) = (after, later);
        }
        crate::parallel::map_each(places, |(first, cursors, base, slots, wanted)| {
            let mut place = |me: u32, other: u32| {
                let i = (me as usize).wrapping_sub(first);
                if wanted.get(i).copied().unwrap_or(false) {
                    slots[cursors[i] as usize - base] = other;
                    cursors[i] += 1;
                }
            };
            for_each_pair(parts, |a, b| {
                place(a, b);
                place(b, a);
            });
        });
        self.start.copy_within(..ids, 1);
        self.start[0] = 0;
    }

    /// [`Self::fill_in_shares`] for a few agents wanted: each thread walks its own run of the
    /// pairs once and lists what it would place (the agent, its neighbour); the runs' lists,
    /// one after another, are every placement in the pairs' order, and fill the rows.
    fn fill_from_runs(&mut self, wanted: &[bool], parts: &[Vec<IdPair>], runs: usize) {
        let ids = wanted.len();
        let is_wanted = |id: u32| wanted.get(id as usize).copied().unwrap_or(false);
        let placed = crate::parallel::map_each(crate::spatial::pair_runs(parts, runs), |run| {
            let mut placed = Vec::new();
            for pairs in run {
                for &(a, b) in pairs {
                    if is_wanted(a) {
                        placed.push((a, b));
                    }
                    if is_wanted(b) {
                        placed.push((b, a));
                    }
                }
            }
            placed
        });
        self.asked.clear();
        self.asked.extend_from_slice(wanted);
        self.start.clear();
        self.start.resize(ids + 1, 0);
        for &(me, _) in placed.iter().flatten() {
            self.start[me as usize + 1] += 1;
        }
        for k in 1..self.start.len() {
            self.start[k] += self.start[k - 1];
        }
        self.ids.clear();
        self.ids.resize(self.start[ids] as usize, 0);
        // `start[id]` is row `id`'s cursor while placing, then moved up by one row, as above.
        for &(me, other) in placed.iter().flatten() {
            let cursor = &mut self.start[me as usize];
            self.ids[*cursor as usize] = other;
            *cursor += 1;
        }
        self.start.copy_within(..ids, 1);
        self.start[0] = 0;
    }
}

/// `f(a, b)` for each pair `(a, b)` of `parts`, in order: plain loops over each part's slice.
fn for_each_pair(parts: &[Vec<IdPair>], mut f: impl FnMut(u32, u32)) {
    for part in parts {
        for &(a, b) in part {
            f(a, b);
        }
    }
}

/// Sums up each agent's neighbours within avoidance reach (`AgentNeighbours::summarise`) from
/// last tick's `NeighbourPairs` (the poses this tick starts from); on the first tick, or when
/// the pairs do not reach that far, through the uniform grid. Nothing when beacons are off:
/// then nobody knows a neighbour.
pub(crate) fn list_agent_neighbours(
    clock: Res<crate::time::SimClock>,
    swarm: Res<SwarmParams>,
    beacons: Res<Beacons>,
    near: Res<NeighbourPairs>,
    push: Res<super::SeparationPush>,
    agents: Query<(&AgentId, &Pose)>,
    mut neighbours: ResMut<AgentNeighbours>,
) {
    if beacons.period_ticks == 0 {
        return;
    }
    let neighbours = &mut *neighbours;
    Heard::table(&beacons, &clock, &mut neighbours.heard);
    let (reach, tau) = (agent_reach_m(&swarm), agent_horizon_s(&swarm));
    let reach2 = reach * reach;
    // With a beacon every tick an agent's own is of this tick (sent from where it believes it
    // is) but for one lost to a fault.
    let stale = beacons.period_ticks > 1;
    if let Some(pairs) = clock.tick.checked_sub(1).and_then(|last| near.avoid_for(last, reach)) {
        neighbours.own_pairs = false;
        neighbours.summarise(near.ids, pairs.parts(), tau, &push.swarms, stale);
        return;
    }
    let positions: Vec<(u32, Vec2)> = agents.iter().map(|(id, p)| (id.0, p.position)).collect();
    let mut within = Vec::new();
    for_each_near_pair(&positions, SEPARATION_CELL_M.max(reach), |a, b, delta| {
        if delta.length_squared() <= reach2 {
            within.push((a, b));
        }
    });
    neighbours.summarise(positions.iter().map(|p| p.0 as usize).max().unwrap_or(0) + 1, std::slice::from_ref(&within), tau, &push.swarms, stale);
    neighbours.first_pairs = within;
    neighbours.own_pairs = true;
}

/// Who an agent is, for the half-planes of its neighbours.
#[derive(Debug, Clone, Copy)]
pub struct Avoider<'a> {
    pub id: u32,
    /// Believed position m, and the velocity it flew last tick m/s.
    pub me: Mover,
    /// Whether it is its swarm's leader (it then ignores its own swarm).
    pub leads: bool,
    pub swarms: &'a SwarmRanges,
}

/// Each neighbour in `list` whose beacon is known (`heard`, by id) and that `a` gives way to, as
/// it is now (dead-reckoned from its beacon), with `a`'s share of the move: what
/// [`agent_planes`] and [`all_clear`] both walk.
fn each_neighbour(a: Avoider, list: &[u32], heard: &[Heard], swarm: &SwarmParams, mut f: impl FnMut(Mover, f32) -> bool) -> bool {
    let reach = agent_reach_m(swarm);
    let reach2 = reach * reach;
    // With one swarm every neighbour is of the agent's own.
    let single = a.swarms.is_single();
    let mine = a.swarms.of(a.id);
    for &other in list {
        let Some(b) = heard.get(other as usize).filter(|h| h.known) else { continue };
        let same_swarm = single || a.swarms.of(other) == mine;
        let responsibility = match (a.leads, same_swarm, b.leads) {
            (true, true, _) => continue,
            (false, true, true) => 1.0,
            // A neighbour turning on the spot does not fly this step: all of the move is `a`'s.
            _ if b.turning => 1.0,
            _ => 0.5,
        };
        let position = b.position;
        if position.distance_squared(a.me.position) > reach2 {
            continue;
        }
        if !f(Mover { position, velocity: b.velocity }, responsibility) {
            return false;
        }
    }
    true
}

/// Appends to `out` the ORCA half-plane of every neighbour in `list` whose beacon is known
/// (`heard`, by id), combined radius `min_separation`, horizon `agent_horizon_s`.
pub fn agent_planes(a: Avoider, list: &[u32], heard: &[Heard], dt_s: f32, swarm: &SwarmParams, out: &mut Vec<HalfPlane>) {
    let tau = agent_horizon_s(swarm);
    each_neighbour(a, list, heard, swarm, |other, responsibility| {
        out.push(half_plane(a.me, other, swarm.min_separation, tau, dt_s, responsibility));
        true
    });
}

/// How many half-planes [`agent_planes`] would give, if every velocity within `slack` (m/s) of
/// `a.me.velocity` lies in all of them (`orca::clear_within`); `None` if that is not certain.
/// Velocities that are clear so give the same solution with these planes as without them, so
/// the common case (a formation in cruise, nobody on a collision course) needs no plane.
pub fn all_clear(a: Avoider, list: &[u32], heard: &[Heard], swarm: &SwarmParams, slack: f32) -> Option<usize> {
    let bound = super::orca::ClearBound::new(a.me, swarm.min_separation, agent_horizon_s(swarm), slack);
    let mut count = 0;
    each_neighbour(a, list, heard, swarm, |other, responsibility| {
        count += 1;
        bound.holds(other, responsibility)
    })
    .then_some(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comms::Beacon;

    fn params() -> SwarmParams {
        super::super::test_swarm(2.0)
    }

    /// 900 agents on a 5 m grid (every other row jittered by up to 1 m, so some pairs sit exactly
    /// at a 10 m reach), flying about one velocity (every 13th at random), a few of them not
    /// heard, in two swarms; their pairs within 10 m, cut into two parts.
    fn scattered(seed: u64) -> (AgentNeighbours, Vec<Vec<(u32, u32, Vec2)>>, Vec<(u32, Vec2, Vec2)>, SwarmRanges) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let agents: Vec<(u32, Vec2, Vec2)> = (0..900u32)
            .map(|i| {
                let (x, y) = ((i % 30) as f32 * 5.0, (i / 30) as f32 * 5.0);
                let jitter = if (i / 30) % 2 == 1 { Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) } else { Vec2::ZERO };
                let spread = if i % 13 == 0 { 2.0 } else { 0.3 };
                let velocity = Vec2::new(1.0, 0.5) + Vec2::new(rng.random_range(-spread..spread), rng.random_range(-spread..spread));
                (2 * (899 - i) + 1, Vec2::new(x, y) + jitter, velocity)
            })
            .collect();
        let mut beacons = Beacons { by_id: vec![None; 2 * 900 + 3], period_ticks: 1 };
        for &(id, position, velocity) in &agents {
            if id % 17 != 0 {
                beacons.by_id[id as usize] = Some(Beacon { position, velocity, sent_tick: 0, leads: id % 97 == 0, turning: id % 89 == 0 });
            }
        }
        let mut n = AgentNeighbours::default();
        Heard::table(&beacons, &crate::time::SimClock::new(10, 1), &mut n.heard);
        let at: Vec<(u32, Vec2)> = agents.iter().map(|a| (a.0, a.1)).collect();
        let mut pairs = (Vec::new(), Vec::new());
        crate::spatial::for_each_near_pair(&at, 10.0, |a, b, d| if a % 3 == 0 { pairs.0.push((a, b, d)) } else { pairs.1.push((a, b, d)) });
        (n, vec![pairs.0, pairs.1], agents, SwarmRanges::new(&[1, 901]))
    }

    /// The pairs of `parts` at most `sqrt(reach_m2)` apart, by ids, part by part: what Account
    /// lists for avoidance with that reach.
    fn within(parts: &[Vec<(u32, u32, Vec2)>], reach_m2: f32) -> Vec<Vec<IdPair>> {
        parts.iter().map(|part| part.iter().filter(|p| p.2.length_squared() <= reach_m2).map(|&(a, b, _)| (a, b)).collect()).collect()
    }

    /// Summaries made by several threads, each of its own range of ids, are the summary one
    /// loop makes.
    #[test]
    fn summaries_in_shares_are_the_summary_of_one_loop() {
        let (mut one, parts, _, swarms) = scattered(12);
        let parts = within(&parts, 7.0 * 7.0);
        let ids = one.heard.len();
        let terms = Terms { tau_s: 2.0, apart: true };
        one.summarise_in_shares(ids, &parts, terms, &swarms, 1);
        let listed = one.nearby.iter().filter(|n| n.listed()).count();
        let foreign = one.foreign.iter().filter(|n| n.nearest_m2 < LISTED_M2).count();
        assert!(listed > 600 && foreign > 20, "the test needs neighbours: {listed}, {foreign}");
        for shares in [2, 3, 7] {
            let mut split = AgentNeighbours { heard: one.heard.clone(), ..Default::default() };
            split.summarise_in_shares(ids, &parts, terms, &swarms, shares);
            assert_eq!((&split.nearby, &split.foreign), (&one.nearby, &one.foreign), "{shares} shares");
        }
    }

    /// With one swarm, one share takes the short way (`sum_pairs_of_one_swarm`); its summary is
    /// the general walk's, over shares.
    #[test]
    fn one_swarm_in_one_share_is_summed_up_as_in_shares() {
        let (mut one, parts, _, _) = scattered(12);
        let parts = within(&parts, 7.0 * 7.0);
        let swarms = SwarmRanges::new(&[1]);
        let ids = one.heard.len();
        let terms = Terms { tau_s: 2.0, apart: true };
        one.summarise_in_shares(ids, &parts, terms, &swarms, 1);
        let listed = one.nearby.iter().filter(|n| n.listed()).count();
        let known = one.nearby.iter().filter(|n| n.nearest_m2 < LISTED_M2).count();
        assert!(listed > 600 && known > 500 && listed > known, "the test needs neighbours, some unheard: {listed}, {known}");
        assert!(one.foreign.is_empty());
        for shares in [2, 3] {
            let mut split = AgentNeighbours { heard: one.heard.clone(), ..Default::default() };
            split.summarise_in_shares(ids, &parts, terms, &swarms, shares);
            assert_eq!(split.nearby, one.nearby, "{shares} shares");
        }
    }

    /// Whatever the summary settles, the full check on the agent's row says the same: `AllClear`
    /// only where [`all_clear`] counts a neighbour and finds each slack, `NoPlane` only where
    /// [`agent_planes`] gives none. Agents believe themselves where their beacon says, or up to
    /// 0.3 m off it, and flew their beacon's velocity or up to 0.3 m/s off it; the summary must
    /// settle most of them. Without `apart_m` (beacons every tick) it settles the same agents
    /// that are where their beacon says, and leaves the others to the full check.
    #[test]
    fn what_the_summary_settles_the_full_check_confirms() {
        for apart in [true, false] {
            summary_settles_what_the_full_check_confirms(apart);
        }
    }

    fn summary_settles_what_the_full_check_confirms(apart: bool) {
        use rand::{RngExt, SeedableRng};
        let swarm = params();
        let reach = agent_reach_m(&swarm);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut n, parts, agents, swarms) = scattered(5);
        let parts = within(&parts, reach * reach);
        let ids = n.heard.len();
        let mut with_apart = AgentNeighbours { heard: n.heard.clone(), ..Default::default() };
        with_apart.summarise_in_shares(ids, &parts, Terms { tau_s: agent_horizon_s(&swarm), apart: true }, &swarms, 2);
        n.summarise_in_shares(ids, &parts, Terms { tau_s: agent_horizon_s(&swarm), apart }, &swarms, 2);
        n.first_pairs = parts.concat();
        n.own_pairs = true;
        n.rows_for(&vec![true; ids], &NeighbourPairs::default());
        let mut settled = [0usize; 3];
        for &(id, position, velocity) in &agents {
            for off in [0.0, 0.3] {
                let shift = |r: &mut rand_chacha::ChaCha8Rng| Vec2::new(r.random_range(-off..=off), r.random_range(-off..=off));
                let me = Mover { position: position + shift(&mut rng), velocity: velocity + shift(&mut rng) };
                let a = Avoider { id, me, leads: id % 97 == 0, swarms: &swarms };
                let row = n.row(id).unwrap_or(&[]);
                assert_eq!(n.nearby(id).listed(), !row.is_empty(), "agent {id}");
                let slack = rng.random_range(0.0..0.5);
                let settle = n.settle(a, &swarm, slack);
                let own = n.heard[id as usize];
                if !apart && own.known && own.position != me.position {
                    assert_eq!(settle, Settled::Unsure, "agent {id} off its beacon");
                } else if !apart {
                    assert_eq!(settle, with_apart.settle(a, &swarm, slack), "agent {id} at its beacon");
                }
                match settle {
                    Settled::AllClear => assert!(all_clear(a, row, &n.heard, &swarm, slack).is_some_and(|c| c > 0), "agent {id} off {off}"),
                    Settled::NoPlane => {
                        let mut planes = Vec::new();
                        agent_planes(a, row, &n.heard, 0.1, &swarm, &mut planes);
                        assert!(planes.is_empty(), "agent {id} off {off}: {planes:?}");
                    }
                    Settled::Unsure => {}
                }
                settled[settle as usize] += 1;
            }
        }
        let (no_plane, all_clear) = if apart { (10, 800) } else { (5, 400) };
        assert!(settled[0] >= no_plane && settled[1] >= all_clear, "{settled:?}");
    }

    /// Two agents 1 and 2, heard at the origin and `d` m east, both flying 1 m/s east (agent 2
    /// `vb` m/s in `check_moving`); agent 1
    /// believes itself `e` m east of its beacon and flew `f` m/s faster than it says. Each case
    /// sits just on the unsafe side of one of the summary's allowances, where the full check
    /// answers otherwise than the summary taken at face value: the summary must not settle it.
    #[test]
    fn a_summary_within_its_allowances_of_the_bound_is_not_trusted() {
        let swarm = params();
        let (tau, reach, slack) = (agent_horizon_s(&swarm), agent_reach_m(&swarm), 0.1);
        let swarms = SwarmRanges::default();
        let check_moving = |d: f32, e: f32, f: f32, vb: f32| {
            // Within reach by their true positions, whatever their beacons say.
            let mut n = AgentNeighbours { first_pairs: vec![(1, 2)], own_pairs: true, ..Default::default() };
            n.heard = vec![Heard::default(); 3];
            for (id, x, v) in [(1, 0.0, 1.0), (2, d, vb)] {
                n.heard[id] = Heard { position: Vec2::new(x, 0.0), velocity: Vec2::new(v, 0.0), known: true, leads: false, turning: false };
            }
            n.summarise_in_shares(3, &[n.first_pairs.clone()], Terms { tau_s: tau, apart: true }, &swarms, 1);
            n.rows_for(&[false, true, false], &NeighbourPairs::default());
            let a = Avoider { id: 1, me: Mover { position: Vec2::new(e, 0.0), velocity: Vec2::new(1.0 + f, 0.0) }, leads: false, swarms: &swarms };
            let mut planes = Vec::new();
            agent_planes(a, n.row(1).unwrap(), &n.heard, 0.1, &swarm, &mut planes);
            (n.settle(a, &swarm, slack), all_clear(a, n.row(1).unwrap(), &n.heard, &swarm, slack), planes.len())
        };
        let check = |d: f32, e: f32, f: f32| check_moving(d, e, f, 1.0);
        let k = swarm.min_separation + (slack + 1e-3) * tau / 0.5;
        // Far enough from each allowance, the summary settles: clear, and beyond reach.
        assert_eq!(check(k + 1.0, 0.0, 0.0), (Settled::AllClear, Some(1), 1));
        assert_eq!(check(reach + 0.5, 0.1, 0.0), (Settled::NoPlane, Some(0), 0));
        // Flying `f` faster towards it closes `τ f` more than the beacons say.
        assert_eq!(check(k + 0.5 * tau * 0.5, 0.0, 0.5), (Settled::Unsure, None, 1));
        // Believing itself `e` nearer to it.
        assert_eq!(check(k + 0.25, 0.5, 0.0), (Settled::Unsure, None, 1));
        // Inside the combined radius but moving apart fast: `closing` is above the bound, the
        // full check is never clear there.
        let r = swarm.min_separation;
        assert_eq!(check_moving(r - 0.1, 0.0, 0.0, 3.0), (Settled::Unsure, None, 1));
        // Within `e` of the reach either way: the full check counts it, or not.
        assert_eq!(check(reach + 0.25, 0.5, 0.0), (Settled::Unsure, Some(1), 1));
        assert_eq!(check(reach - 0.25, -0.5, 0.0), (Settled::Unsure, Some(0), 0));
    }

    /// Rows filled by several threads, each its own range of ids or its own run of the pairs,
    /// are the rows one loop fills.
    #[test]
    fn rows_filled_in_shares_are_the_rows_of_one_loop() {
        let (_, parts, agents, _) = scattered(12);
        let ids = 2 * 900 + 3;
        let wanted: Vec<bool> = (0..ids).map(|id| id % 3 != 1).collect();
        let mut one = Rows::default();
        let parts = within(&parts, 7.0 * 7.0);
        one.fill_by_id_ranges(&wanted, &parts, 1);
        assert!(one.ids.len() > 2000 && agents.len() == 900, "the test needs neighbours: {}", one.ids.len());
        for shares in [1, 2, 3, 7] {
            let (mut by_ids, mut by_runs) = (Rows::default(), Rows::default());
            by_ids.fill_by_id_ranges(&wanted, &parts, shares);
            by_runs.fill_from_runs(&wanted, &parts, shares);
            assert_eq!((&by_ids.start, &by_ids.ids, &by_ids.asked), (&one.start, &one.ids, &one.asked), "{shares} shares by ids");
            assert_eq!((&by_runs.start, &by_runs.ids, &by_runs.asked), (&one.start, &one.ids, &one.asked), "{shares} runs");
        }
    }

    #[test]
    fn rows_list_each_pair_both_ways_in_pair_order() {
        let mut n = AgentNeighbours { first_pairs: vec![(1, 2), (3, 1), (2, 4), (3, 4)], own_pairs: true, ..Default::default() };
        n.rows_for(&[false, true, true, false, true], &NeighbourPairs::default());
        assert_eq!(n.row(1), Some(&[2, 3][..]));
        assert_eq!(n.row(2), Some(&[1, 4][..]));
        assert_eq!(n.row(4), Some(&[2, 3][..]));
        assert_eq!(n.row(3), None, "not asked for");
        assert_eq!((n.row(0), n.row(9)), (None, None));
    }

    #[test]
    fn the_horizon_keeps_the_reach_inside_the_grid_cell() {
        let swarm = params();
        // (10 − 2) / (2 · 2) = 2 s: exactly the longest horizon, reach 2 + 2·2·2 = 10 m.
        assert_eq!(agent_horizon_s(&swarm), 2.0);
        assert_eq!(agent_reach_m(&swarm), 10.0);
        let fast = SwarmParams { max_speed: 4.0, ..swarm };
        assert_eq!(agent_horizon_s(&fast), 1.0);
        assert_eq!(agent_reach_m(&fast), 10.0);
    }

    /// Two followers flying head-on at 2 m/s, 6 m apart: each moves half the way out of the
    /// other's velocity obstacle, so the pair is symmetric; a leader ignores its own follower,
    /// and a follower takes all of the move against its leader.
    #[test]
    fn head_on_followers_share_and_a_leader_is_given_way_to() {
        let swarm = params();
        let swarms = SwarmRanges::default();
        let mut beacons = Beacons { by_id: vec![None; 3], period_ticks: 1 };
        beacons.by_id[1] = Some(Beacon { position: Vec2::new(0.0, 0.0), velocity: Vec2::new(2.0, 0.0), sent_tick: 0, leads: false, turning: false });
        beacons.by_id[2] = Some(Beacon { position: Vec2::new(6.0, 0.0), velocity: Vec2::new(-2.0, 0.0), sent_tick: 0, leads: false, turning: false });
        let start = [Vec2::ZERO, Vec2::ZERO, Vec2::new(6.0, 0.0)];
        let flying = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(-2.0, 0.0)];
        let me = |id: u32| Avoider { id, me: Mover { position: start[id as usize], velocity: flying[id as usize] }, leads: false, swarms: &swarms };
        let (mut one, mut two) = (Vec::new(), Vec::new());
        agent_planes(me(1), &[2], &heard(&beacons), 0.1, &swarm, &mut one);
        agent_planes(me(2), &[1], &heard(&beacons), 0.1, &swarm, &mut two);
        assert_eq!((one.len(), two.len()), (1, 1));
        // Mirror images through the origin of velocity space (the pair is point-symmetric).
        assert!((one[0].point + two[0].point).length() < 1e-5, "{one:?} {two:?}");
        assert!((one[0].direction + two[0].direction).length() < 1e-5);
        // Flying on head-on violates each plane; the solution keeps them 2 m apart over 2 s.
        assert!(one[0].violation(Vec2::new(2.0, 0.0)) > 0.0);
        let v1 = super::super::orca::solve(&one, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        let v2 = super::super::orca::solve(&two, 0, swarm.max_speed, Vec2::new(-2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, v1, Vec2::new(6.0, 0.0), v2, 2.0);
        assert!(closest >= 2.0 - 1e-3, "they pass {closest} m apart with {v1} and {v2}");
        // A leader (agent 1) ignores its follower; the follower does all of the move.
        beacons.by_id[1].as_mut().unwrap().leads = true;
        let mut leader = Vec::new();
        agent_planes(Avoider { leads: true, ..me(1) }, &[2], &heard(&beacons), 0.1, &swarm, &mut leader);
        assert!(leader.is_empty());
        let mut follower = Vec::new();
        agent_planes(me(2), &[1], &heard(&beacons), 0.1, &swarm, &mut follower);
        let v2 = super::super::orca::solve(&follower, 0, swarm.max_speed, Vec2::new(-2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(6.0, 0.0), v2, 2.0);
        assert!(closest >= 2.0 - 1e-3, "the follower alone keeps 2 m: {closest} with {v2}");
    }

    /// A neighbour turning on the spot does not fly this step: the agent closing on it takes all
    /// of the move (the plane of responsibility 1), and keeps the combined radius by itself.
    #[test]
    fn a_neighbour_turning_on_the_spot_is_given_all_of_the_move() {
        let swarm = params();
        let swarms = SwarmRanges::default();
        let mut beacons = Beacons { by_id: vec![None; 3], period_ticks: 1 };
        beacons.by_id[1] = Some(Beacon { position: Vec2::ZERO, velocity: Vec2::new(2.0, 0.0), sent_tick: 0, leads: false, turning: false });
        beacons.by_id[2] = Some(Beacon { position: Vec2::new(5.0, 0.0), velocity: Vec2::ZERO, sent_tick: 0, leads: false, turning: true });
        let me = Avoider { id: 1, me: Mover { position: Vec2::ZERO, velocity: Vec2::new(2.0, 0.0) }, leads: false, swarms: &swarms };
        let mut planes = Vec::new();
        agent_planes(me, &[2], &heard(&beacons), 0.1, &swarm, &mut planes);
        let tau = agent_horizon_s(&swarm);
        let still = Mover { position: Vec2::new(5.0, 0.0), velocity: Vec2::ZERO };
        let whole = half_plane(me.me, still, swarm.min_separation, tau, 0.1, 1.0);
        assert_eq!(planes.len(), 1);
        assert!((planes[0].point - whole.point).length() < 1e-6 && (planes[0].direction - whole.direction).length() < 1e-6, "{planes:?} {whole:?}");
        let v = super::super::orca::solve(&planes, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        let closest = closest_approach(Vec2::ZERO, v, Vec2::new(5.0, 0.0), Vec2::ZERO, tau);
        assert!(closest >= swarm.min_separation - 1e-3, "alone it keeps {closest} m with {v}");
        // Not turning, it would be left half of the move.
        beacons.by_id[2].as_mut().unwrap().turning = false;
        let mut shared = Vec::new();
        agent_planes(me, &[2], &heard(&beacons), 0.1, &swarm, &mut shared);
        let half = super::super::orca::solve(&shared, 0, swarm.max_speed, Vec2::new(2.0, 0.0));
        assert!(closest_approach(Vec2::ZERO, half, Vec2::new(5.0, 0.0), Vec2::ZERO, tau) < swarm.min_separation - 0.1, "{half}");
    }

    /// The beacons as heard at t = 0.
    fn heard(beacons: &Beacons) -> Vec<Heard> {
        let mut out = Vec::new();
        Heard::table(beacons, &crate::time::SimClock::new(10, 1), &mut out);
        out
    }

    /// The closest two constant-velocity discs come within `tau_s`, m.
    fn closest_approach(pa: Vec2, va: Vec2, pb: Vec2, vb: Vec2, tau_s: f32) -> f32 {
        let (p, v) = (pb - pa, vb - va);
        let t = if v.length_squared() > 0.0 { (-p.dot(v) / v.length_squared()).clamp(0.0, tau_s) } else { 0.0 };
        (p + v * t).length()
    }

    #[test]
    fn a_neighbour_is_where_its_beacon_says_it_has_flown_to() {
        // Sent at 3 s (tick 6 at 2 ticks per second), heard at 3.5 s.
        let b = Beacon { position: Vec2::new(1.0, 2.0), velocity: Vec2::new(2.0, -1.0), sent_tick: 6, leads: false, turning: false };
        let mut clock = crate::time::SimClock::new(2, 100);
        (clock.tick, clock.t_s) = (7, 3.5);
        assert_eq!(b.position_at(&clock), Vec2::new(2.0, 1.5));
        // Heard in the tick it was sent in: the same bits as the time of its tick gives.
        let now = Beacon { position: Vec2::new(-0.0, 1e-30), sent_tick: 7, ..b };
        let by_time = now.position + now.velocity * (clock.t_s - clock.time_of(7)) as f32;
        assert_eq!(now.position_at(&clock).to_array().map(f32::to_bits), by_time.to_array().map(f32::to_bits));
        assert!(!b.sent_now(&clock));
        assert_eq!(std::mem::size_of::<Option<Beacon>>(), 24);
    }
}
