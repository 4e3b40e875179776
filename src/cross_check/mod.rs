//! The leader's reverse cross-check (Algorithm 1, lines 8–13) and Set-Dynamic (Algorithm 3).
//!
//! Each tick a follower that translated detections sends them back (`d_ff`, a
//! [`TranslationReply`]); the reply reaches the leader one tick later. The leader rebuilds each
//! reported edge in the world from the follower's pose as it ranges it, and compares it with the
//! same track's edge in its own fresh scan: `Δ_c = |p_E(now) − p̂_E|`, `Δ_a` the difference of
//! their bearings from the leader. Above `threshold_c` or `threshold_a` it calls Set-Dynamic on
//! that follower. Only edges that are the obstacle's own (not clipped by the field of view or
//! hidden) are compared. A moving obstacle gives `Δ ≈ |v|·latency` (0.1 s here, so a few cm per
//! m/s: under the default 0.5 m threshold); a follower whose localisation drifted gives `Δ`
//! from its pose error. The leader also declares the environment dynamic when its tracker finds
//! an obstacle moving (`moving` in the broadcast), which Set-Dynamics every follower that hears it.
//! Set-Dynamic is a message; the follower's flag (`mode::Dynamic`) is the mode stage's.

mod bound;
mod systems;

pub use systems::{CrossCheckPlugin, relay_reply_deltas, reply_deltas};

use bevy_ecs::prelude::*;
use glam::Vec2;

use std::sync::Arc;

use crate::comms::ScanReport;
use crate::frames::{AgentFrame, TranslatedDetection};

/// The paper's `d_ff`: a follower's translated coordinates, sent back to its leader.
///
/// The follower-frame coordinates are a pure function of the report the follower heard and
/// the frame it believes it has, so the reply holds those two (the report shared with the
/// broadcast, not copied) and [`TranslationReply::items`] works the coordinates out where
/// they are read, with the same arithmetic the follower would have used.
#[derive(Debug, Clone)]
pub struct TranslationReply {
    /// The agent it went to (its leader when it was sent).
    pub leader: Entity,
    /// The follower's position and heading as it believes them, used for the translation.
    pub position: Vec2,
    pub heading: f32,
    /// Where the leader's ranging puts the follower when the reply is sent (its true
    /// position), m: the leader's independent check on the follower's own localisation.
    pub ranged_position: Vec2,
    /// The report translated, as the follower heard it.
    pub report: Option<Arc<ScanReport>>,
    pub bytes: u32,
}

impl TranslationReply {
    /// Header (12 B), pose (12 B), count (1 B), and per item a track id, two edges and flags (19 B).
    pub fn payload_bytes(items: usize) -> u32 {
        25 + 19 * items as u32
    }

    /// When the root leader took the scan the report is of, s.
    pub fn origin_s(&self) -> Option<f64> {
        self.report.as_ref().map(|r| r.origin_s)
    }

    /// The translated detections: each of the report's, in the follower's believed frame.
    pub fn items(&self) -> impl Iterator<Item = TranslatedDetection> + '_ {
        self.items_in(AgentFrame::new(self.position, self.heading))
    }

    /// [`Self::items`] given the believed frame, `AgentFrame::new(position, heading)`.
    pub fn items_in(&self, believed: AgentFrame) -> impl Iterator<Item = TranslatedDetection> + '_ {
        self.report.iter().flat_map(move |r| r.detections.iter().zip(&r.world).map(move |(d, w)| believed.translate(d, w)))
    }
}

impl Default for TranslationReply {
    fn default() -> Self {
        Self { leader: Entity::PLACEHOLDER, position: Vec2::ZERO, heading: 0.0, ranged_position: Vec2::ZERO, report: None, bytes: 0 }
    }
}

/// The replies that reached the agents they went to in one tick, on their way to be checked:
/// sent in that tick's CrossCheck stage, checked in the next one's. A reply is a message on the
/// air, not a follower's state: only the followers that translated detections send one, so the
/// check walks these, not every follower. Written by `send_translation_replies` (a sender that
/// takes over the lead withdraws its own: `withdraw`, from the election and the handover); read
/// by `cross_check_replies`.
#[derive(Resource, Debug, Clone, Default)]
pub struct RepliesInFlight {
    /// The tick they were sent in ([`crate::time::SimClock::stamp`]).
    pub sent_tick: Option<u32>,
    /// Each reply with the follower that sent it, in the order they were sent: in parts, one
    /// per piece of the sending loop (each piece fills its own, kept from tick to tick), part
    /// after part.
    parts: Vec<Vec<(Entity, TranslationReply)>>,
}

impl RepliesInFlight {
    /// The replies `replies`, in that order, sent in tick `sent_tick`.
    pub fn new(sent_tick: Option<u32>, replies: Vec<(Entity, TranslationReply)>) -> Self {
        Self { sent_tick, parts: vec![replies] }
    }

    /// Each reply with its sender, in the order they were sent.
    pub fn iter(&self) -> impl Iterator<Item = &(Entity, TranslationReply)> {
        self.parts.iter().flatten()
    }

    /// How many replies there are.
    pub fn len(&self) -> usize {
        self.parts.iter().map(Vec::len).sum()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.parts.iter().all(Vec::is_empty)
    }

    /// The replies in runs, in order: what a loop over them cuts into pieces.
    pub fn parts(&self) -> &[Vec<(Entity, TranslationReply)>] {
        &self.parts
    }

    /// The parts, for the sending loop (`send_translation_replies`) to empty and fill, one part
    /// per piece.
    pub(crate) fn parts_mut(&mut self) -> &mut Vec<Vec<(Entity, TranslationReply)>> {
        &mut self.parts
    }

    /// Withdraws the replies of `sender`, which takes over the lead (elected or handed it): a
    /// leader's reply is not checked.
    pub fn withdraw(&mut self, sender: Entity) {
        for part in &mut self.parts {
            part.retain(|(from, _)| *from != sender);
        }
    }
}

/// Cross-check tolerances and whether replies are sent at all (the adaptive policy only).
/// Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct CrossCheckParams {
    pub enabled: bool,
    /// `Threshold_c`, m.
    pub threshold_c_m: f32,
    /// `Threshold_a`, rad.
    pub threshold_a_rad: f32,
    /// Relay-link replies whose check certainly finds no mismatch are not checked
    /// (`bound::relay_reply_within_thresholds`); off only to compare (tests/shortcuts.rs).
    pub skip_certain_relay_replies: bool,
}

impl Default for CrossCheckParams {
    fn default() -> Self {
        Self { enabled: false, threshold_c_m: 0.5, threshold_a_rad: 1f32.to_radians(), skip_certain_relay_replies: true }
    }
}

/// Why a follower was Set-Dynamic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DynamicReason {
    /// The leader's tracker found a moving obstacle.
    Motion,
    /// The cross-check of the follower's reply exceeded a threshold.
    Mismatch { delta_c_m: f32, delta_a_rad: f32 },
}

/// Algorithm 3: the leader sets a follower's `Dynamic` flag (a request; the follower's
/// `mode::take_set_dynamic` sets it in Adapt).
#[derive(Message, Debug, Clone, Copy)]
pub struct SetDynamic {
    pub follower: Entity,
    pub reason: DynamicReason,
}

impl CrossCheckParams {
    /// The scenario's thresholds; the cross-check runs only where the policy asks for it
    /// (`SensingPolicy::cross_checks`: the adaptive policy of the built-ins).
    pub fn new(s: &crate::scenario::Scenario, enabled: bool) -> Self {
        CrossCheckParams {
            enabled,
            threshold_c_m: s.cross_check.threshold_c_m,
            threshold_a_rad: s.cross_check.threshold_a_deg.to_radians(),
            skip_certain_relay_replies: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_withdrawn_sender_leaves_the_others_replies_in_their_order() {
        let mut world = World::new();
        let [a, b, c] = [(); 3].map(|_| world.spawn_empty().id());
        let reply = |bytes| TranslationReply { bytes, ..Default::default() };
        let mut in_flight = RepliesInFlight::new(Some(7), vec![(a, reply(1)), (b, reply(2)), (c, reply(3))]);
        in_flight.withdraw(b);
        let left: Vec<(Entity, u32)> = in_flight.iter().map(|(e, r)| (*e, r.bytes)).collect();
        assert_eq!(left, [(a, 1), (c, 3)]);
        assert_eq!(in_flight.sent_tick, Some(7));
    }
}
