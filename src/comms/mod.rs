//! The radio medium: leaders broadcast pose, velocity and detections (`d_tf`); the medium
//! delivers each broadcast to the followers of that leader within radio range.
//! Range-limited, with independent loss (Algorithm 4) or Gilbert–Elliott bursts, radio silences,
//! hop latency and jitter, and an airtime budget per radio (`Channel`, `Airwaves`); all default to
//! the paper's ideal link.

mod beacons;
mod own_radio;
mod systems;

pub(crate) use beacons::send_beacons;
pub use beacons::{BEACON_BYTES, Beacon, Beacons};
pub use own_radio::OwnRadios;
pub use systems::CommsPlugin;

use bevy_ecs::resource::Resource;

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::AgentId;
use crate::sensing::Detection;

/// Every radio's fixed parameters. Every radio is built from the run's one hardware profile, so
/// they are a resource, not a copy (or a shared handle) on each of a million radio entities.
/// Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct RadioParams {
    pub range_m: f32,
    pub tx_w: f64,
    /// Draw while listening, W.
    pub rx_w: f64,
    pub data_rate_bps: f64,
    pub frame_payload_bytes: u32,
    pub frame_overhead_bytes: u32,
}

impl RadioParams {
    /// Time on air of a `payload_bytes` message split into frames, s.
    pub fn airtime_s(&self, payload_bytes: u32) -> f64 {
        let frames = payload_bytes.div_ceil(self.frame_payload_bytes.max(1)).max(1);
        f64::from(payload_bytes + frames * self.frame_overhead_bytes) * 8.0 / self.data_rate_bps
    }
}

/// What a radio has sent and heard. Written in the Broadcast and CrossCheck stages; read by
/// energy accounting.
#[derive(Component, Debug, Clone, Default)]
pub struct RadioLedger {
    /// Total transmit time, s.
    pub tx_airtime_s: f64,
    /// Message counts are 32-bit: 4 × 10^9 messages is 13 years of one radio sending one a tick at
    /// 10 ticks/s (the summary widens them).
    pub messages_sent: u32,
    pub bytes_sent: u64,
    pub messages_heard: u32,
    /// Messages in range but lost to the channel.
    pub messages_lost: u32,
    /// Messages not sent: no airtime left in their tick (`radio.max_airtime_fraction`).
    pub messages_dropped: u32,
    /// (tick, airtime used in it s) of the latest tick it transmitted in.
    tick_airtime: (u64, f64),
}

impl RadioLedger {
    /// Sends `bytes` on `radio` in `tick` if its airtime fits in what is left of `budget_s` for
    /// that tick, and counts it; otherwise counts a drop. Returns whether it was sent.
    pub fn try_send(&mut self, radio: &RadioParams, bytes: u32, tick: u64, budget_s: f64) -> bool {
        let airtime = radio.airtime_s(bytes);
        let used = if self.tick_airtime.0 == tick { self.tick_airtime.1 } else { 0.0 };
        if used + airtime > budget_s + 1e-12 {
            self.messages_dropped += 1;
            return false;
        }
        self.tick_airtime = (tick, used + airtime);
        self.tx_airtime_s += airtime;
        self.messages_sent += 1;
        self.bytes_sent += u64::from(bytes);
        true
    }
}

/// A Gilbert–Elliott channel: per-tick transition and per-state loss probabilities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GilbertElliott {
    pub good_to_bad: f64,
    pub bad_to_good: f64,
    pub loss_good: f64,
    pub loss_bad: f64,
}

/// Channel parameters and scripted silences. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Default)]
pub struct Channel {
    /// The run's seed (loss draws).
    pub seed: u64,
    /// Probability that one message is lost (Algorithm 4), without `burst`.
    pub loss_probability: f64,
    /// Burst loss, replacing `loss_probability`.
    pub burst: Option<GilbertElliott>,
    /// Largest extra delay of a message, ticks.
    pub jitter_ticks: u32,
    /// Airtime a radio may use per tick, s.
    pub airtime_budget_s: f64,
    /// (agent id, from s, to s): that agent's radio sends nothing meanwhile.
    pub silences: Vec<(AgentId, f64, f64)>,
}

impl Channel {
    /// Whether `agent`'s radio is silenced at `t_s`.
    pub fn is_silent(&self, agent: AgentId, t_s: f64) -> bool {
        self.silences.iter().any(|&(a, from, to)| a == agent && t_s >= from && t_s < to)
    }

    /// Whether the message `receiver` could receive at `tick` for `purpose` is lost, its link
    /// in the bad burst state or not: one draw from that agent's stream for that tick (none at all
    /// on an ideal link).
    pub fn lost(&self, receiver: AgentId, tick: u64, purpose: crate::rng::Purpose, bad: bool) -> bool {
        use rand::RngExt;
        let p = match self.burst {
            Some(ge) if bad => ge.loss_bad,
            Some(ge) => ge.loss_good,
            None => self.loss_probability,
        };
        if p <= 0.0 {
            return false;
        }
        let u: f64 = crate::rng::stream_at(self.seed, receiver.0, purpose, tick).random();
        u < p
    }

    /// The burst state of `receiver`'s link at `tick`, from its state a tick earlier.
    pub fn next_burst_state(&self, receiver: AgentId, tick: u64, bad: bool) -> bool {
        use rand::RngExt;
        let Some(ge) = self.burst else { return false };
        let u: f64 = crate::rng::stream_at(self.seed, receiver.0, crate::rng::Purpose::BurstState, tick).random();
        if bad { u >= ge.bad_to_good } else { u < ge.good_to_bad }
    }

    /// The extra delay, ticks, of the message `receiver` hears from a broadcast sent at `sent_tick`.
    pub fn jitter(&self, receiver: AgentId, sent_tick: u64) -> u32 {
        use rand::RngExt;
        if self.jitter_ticks == 0 {
            return 0;
        }
        crate::rng::stream_at(self.seed, receiver.0, crate::rng::Purpose::Jitter, sent_tick).random_range(0..=self.jitter_ticks)
    }
}

/// The latest broadcast this radio heard. Written by `deliver_broadcasts` (Broadcast).
#[derive(Component, Debug, Clone, Default)]
pub struct Inbox {
    /// (age in ticks, index) in `Airwaves::sent_ago(age)` of the message heard this tick.
    pub this_tick: Option<(u32, u32)>,
    /// Its link is in the bad burst state (Gilbert–Elliott).
    pub burst_bad: bool,
    /// The tick the leader was last heard in (`SimClock::stamp`; `SimClock::time_of` gives its
    /// time).
    pub last_heard: Option<u32>,
}

/// The paper's `d_tf`: what a leader transfers each tick.
#[derive(Debug, Clone)]
pub struct LeaderBroadcast {
    pub from: AgentId,
    pub from_entity: Entity,
    /// Leader's position, m, and heading, rad, at the start of the tick.
    pub position: Vec2,
    pub heading: f32,
    /// The formation's heading: the root leader's, relayed unchanged down a tree, rad. Slots
    /// are laid out along it, so a sub-leader's own turns do not swing its followers.
    pub formation_heading: f32,
    /// Leader's ground velocity, m/s.
    pub velocity: Vec2,
    /// The scan it reports: the leader's own, or the one a relay heard, passed on unchanged.
    pub report: std::sync::Arc<ScanReport>,
    /// Payload size, bytes.
    pub bytes: u32,
}

impl LeaderBroadcast {
    /// Header (id, sequence, time: 12 B), pose (12 B), velocity (8 B), count (1 B), and per
    /// detection three edges of (range, bearing) as f32, a point count, a track id and flags (29 B).
    pub fn payload_bytes(detections: usize) -> u32 {
        33 + 29 * detections as u32
    }
}

/// One scan of a root leader as the broadcasts report it. Shared (`Arc`) by the leader's message
/// and every relay that passes it on unchanged, so a million receivers read one copy.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScanReport {
    /// The root leader's detections (edges in its frame at the scan; flags and track ids). A relay
    /// re-expresses the edges in its own frame on the air, which changes none of `world`.
    pub detections: Vec<Detection>,
    /// Each detection's (right, nearest, left) edge in the world, m: `p_E = p_L + D·(cos(ψ_L+θ),
    /// sin(ψ_L+θ))`, the first half of every receiver's translation, worked out once per scan.
    pub world: Vec<[Vec2; 3]>,
    /// Where the scanning sensor was, m: an obstacle's unseen back lies behind its edges from here.
    pub seen_from: Vec2,
    /// When the root leader took the scan, s: `t − origin_s` is a message's end-to-end latency.
    pub origin_s: f64,
}

impl ScanReport {
    /// Whether any reported obstacle was found moving.
    pub fn any_moving(&self) -> bool {
        self.detections.iter().any(|d| d.moving)
    }

    /// The same scan as relayed by an agent whose position estimate is off by `error`: it
    /// translated into its believed frame and re-broadcasts from where it truly is, so every
    /// world point moves by `−error`.
    pub fn relayed_with_error(&self, error: Vec2) -> Self {
        Self { world: self.world.iter().map(|w| w.map(|p| p - error)).collect(), ..self.clone() }
    }
}

/// On a sub-leader: the world points of the detections it relayed lately, by the time of the
/// root leader's scan behind them, so it can check its followers' replies against what they
/// heard. Written by `broadcast_leader_state`; read by `cross_check_replies`.
#[derive(Component, Debug, Clone, Default)]
pub struct RelayedRecently {
    /// What was relayed, oldest first.
    pub entries: std::collections::VecDeque<std::sync::Arc<ScanReport>>,
}

impl RelayedRecently {
    /// What was relayed from the scan taken at `origin_s`.
    pub fn from_scan_at(&self, origin_s: f64) -> Option<&ScanReport> {
        self.entries.iter().rev().find(|r| r.origin_s == origin_s).map(|r| &**r)
    }
}

/// Everything on the air. Broadcasts sent at tick k arrive at tick k + `latency_ticks` + a
/// receiver's jitter; each tick's list is in sender-id order. Written by
/// `broadcast_leader_state` only.
#[derive(Resource, Debug, Default)]
pub struct Airwaves {
    /// Per-hop latency, ticks (0: heard in the tick it is sent).
    pub latency_ticks: u32,
    /// Largest jitter, ticks.
    pub jitter_ticks: u32,
    /// The lists of the last `latency_ticks + jitter_ticks + 1` ticks, oldest first; the last is
    /// this tick's. Each comes with the index of every sender's broadcast in it, by agent id
    /// (`u32::MAX`: none), so a receiver finds its parent's in constant time.
    in_flight: std::collections::VecDeque<(Vec<LeaderBroadcast>, Vec<u32>)>,
}

impl Airwaves {
    pub fn new(latency_ticks: u32, jitter_ticks: u32) -> Self {
        Self { latency_ticks, jitter_ticks, in_flight: Default::default() }
    }

    /// Puts this tick's broadcasts (in sender-id order) on the air.
    pub fn send(&mut self, sent: Vec<LeaderBroadcast>) {
        debug_assert!(sent.windows(2).all(|w| w[0].from < w[1].from));
        // The oldest list's index is reused for this tick's (no allocation in steady state).
        let mut index = if self.in_flight.len() > (self.latency_ticks + self.jitter_ticks) as usize {
            self.in_flight.pop_front().map(|(_, index)| index).unwrap_or_default()
        } else {
            Vec::new()
        };
        index.clear();
        index.resize(sent.last().map_or(0, |b| b.from.0 as usize + 1), u32::MAX);
        for (i, b) in sent.iter().enumerate() {
            index[b.from.0 as usize] = i as u32;
        }
        self.in_flight.push_back((sent, index));
    }

    /// The broadcasts sent `age` ticks ago, in sender-id order (empty before the run began).
    pub fn sent_ago(&self, age: u32) -> &[LeaderBroadcast] {
        let n = self.in_flight.len();
        if (age as usize) < n { &self.in_flight[n - 1 - age as usize].0 } else { &[] }
    }

    /// Index in [`Self::sent_ago`]`(age)` of `sender`'s broadcast, if it sent one then.
    pub fn sent_by(&self, age: u32, sender: AgentId) -> Option<usize> {
        let n = self.in_flight.len();
        let (_, index) = self.in_flight.get((n as u32).checked_sub(age + 1)? as usize)?;
        index.get(sender.0 as usize).filter(|&&i| i != u32::MAX).map(|&i| i as usize)
    }

    /// The message `receiver` hears from `sender` at `tick`: the newest broadcast whose latency
    /// plus `receiver`'s jitter for it ends now, as (age, index).
    pub fn arriving(&self, channel: &Channel, receiver: AgentId, sender: AgentId, tick: u64) -> Option<(u32, u32)> {
        (0..=self.jitter_ticks).find_map(|extra| {
            let age = self.latency_ticks + extra;
            let sent_tick = tick.checked_sub(u64::from(age))?;
            if channel.jitter(receiver, sent_tick) != extra {
                return None;
            }
            self.sent_by(age, sender).map(|i| (age, i as u32))
        })
    }

    /// The broadcast an inbox holds this tick.
    pub fn heard(&self, inbox: &Inbox) -> Option<&LeaderBroadcast> {
        inbox.this_tick.map(|(age, i)| &self.sent_ago(age)[i as usize])
    }
}

impl RadioParams {
    /// The hardware profile's radio, with the scenario's range if it sets one.
    pub fn new(s: &crate::scenario::Scenario, hw: &crate::scenario::HardwareProfile) -> Self {
        RadioParams {
            range_m: s.radio.range_m.unwrap_or(hw.radio.range_m),
            tx_w: hw.radio.tx_w,
            rx_w: hw.radio.rx_w,
            data_rate_bps: hw.radio.data_rate_bps,
            frame_payload_bytes: hw.radio.frame_payload_bytes,
            frame_overhead_bytes: hw.radio.frame_overhead_bytes,
        }
    }
}

impl Channel {
    /// The scenario's `radio` channel (loss, bursts, jitter, airtime) and its radio silences,
    /// counting a lost agent as silent from its loss on.
    pub fn new(s: &crate::scenario::Scenario, seed: u64) -> Self {
        use crate::scenario::FaultSpec;
        let tps = s.ticks_per_second as f32;
        Channel {
            seed,
            loss_probability: f64::from(s.radio.loss_probability),
            burst: s.radio.burst.map(|b| GilbertElliott {
                good_to_bad: b.good_to_bad.into(),
                bad_to_good: b.bad_to_good.into(),
                loss_good: b.loss_good.into(),
                loss_bad: b.loss_bad.into(),
            }),
            jitter_ticks: (s.radio.hop_jitter_s * tps).round() as u32,
            airtime_budget_s: f64::from(s.radio.max_airtime_fraction) / f64::from(s.ticks_per_second),
            silences: s
                .faults
                .iter()
                .filter_map(|f| match *f {
                    FaultSpec::RadioSilence { agent, from_s, to_s } => Some((AgentId(agent), from_s, to_s)),
                    FaultSpec::AgentLoss { agent, at_s } => Some((AgentId(agent), at_s, f64::INFINITY)),
                    _ => None,
                })
                .collect(),
        }
    }
}
