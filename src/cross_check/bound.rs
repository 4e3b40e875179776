//! When a relay link's cross-check certainly finds no mismatch, without doing it.
//!
//! A follower whose believed position is where it is ranged, and whose reply holds the very
//! report its relay sent, rebuilds each edge as `world(local(p))` in one frame: the identity but
//! for f32 round-off, so `Δ_c` and `Δ_a` are round-off alone. This bounds that round-off from the
//! points' magnitudes and says whether it stays within both thresholds; where it does,
//! `relay_reply_deltas` would report no mismatch, and is not run (most replies of a large tree
//! in a static field). `tests/shortcuts.rs` runs both ways.

use glam::Vec2;

use super::{CrossCheckParams, TranslationReply};
use crate::comms::ScanReport;

/// `|world(local(p)) − p| ≤ ROUND_TRIP · (|p| + |origin|)`: the round trip (a difference, two
/// rotations by a rounded sine and cosine, a sum) errs by at most about 14 units in the last
/// place of those magnitudes (2⁻²⁴ each); this is 64 of them (2⁻¹⁸).
const ROUND_TRIP: f32 = 1.0 / 262_144.0;

/// What the two differences from the relay add to the rebuilt point's error, per m of `|p|` and
/// `|relay|` (2⁻²⁰: eight times the two roundings).
const FROM_RELAY: f32 = 1.0 / 1_048_576.0;

/// The largest angle threshold the bound is worked out for, rad (a larger one is taken as this).
const ANGLE_CAP_RAD: f32 = 1.0;

/// How far a relayed report's edges reach: the largest `|p|` (m) and the least `|p − relay|²`
/// (m², as the full check's `b` is worked out) over every edge. The same for every follower of
/// one relay that heard one report, so worked out once per run of siblings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeSpan {
    far_m: f32,
    nearest_to_relay_m2: f32,
}

impl EdgeSpan {
    /// `None` when an edge is not finite (then the full check runs).
    pub fn of(sent: &ScanReport, relay: Vec2) -> Option<Self> {
        let (mut far2, mut near2) = (0.0f32, f32::INFINITY);
        for p in sent.world.iter().flatten() {
            let (out2, b2) = (p.length_squared(), (*p - relay).length_squared());
            if !(out2 < f32::INFINITY && b2 < f32::INFINITY) {
                return None;
            }
            far2 = if out2 > far2 { out2 } else { far2 };
            near2 = if b2 < near2 { b2 } else { near2 };
        }
        Some(Self { far_m: far2.sqrt(), nearest_to_relay_m2: near2 })
    }
}

/// Whether `relay_reply_deltas(reply, relay, sent)` would certainly find `Δ_c ≤ threshold_c`
/// and `Δ_a ≤ threshold_a` (or compare nothing): the reply holds `sent` itself, the follower
/// believes it is where it is ranged, and the round-off bound stays within both thresholds
/// (`span` is `EdgeSpan::of(sent, relay)`). `false` means only that the full check must run.
///
/// With `e` the bound on `|rebuilt − p|` and `e_a` that on the difference of the two directions
/// from the relay (`a`, `b`): `Δ_c ≤ e`, and where `|b| ≥ 4 e_a / θ` (θ the angle threshold,
/// at most `ANGLE_CAP_RAD`) the angle between them is at most `|a × b| / (a · b)`, under a third
/// of θ with the products' own round-off (and `a · b > 0`: no obtuse angle).
pub fn relay_reply_within_thresholds(reply: &TranslationReply, relay: Vec2, sent: &ScanReport, span: EdgeSpan, params: &CrossCheckParams) -> bool {
    let Some(heard) = reply.report.as_deref() else { return false };
    let angle = params.threshold_a_rad.min(ANGLE_CAP_RAD);
    if !std::ptr::eq(heard, sent) || reply.position != reply.ranged_position || angle.is_nan() || angle < 1e-4 {
        return false;
    }
    let e = ROUND_TRIP * (span.far_m + reply.position.length());
    let e_a = e + FROM_RELAY * (span.far_m + relay.length());
    let least_b = 4.0 * e_a / angle;
    2.0 * e <= params.threshold_c_m && span.nearest_to_relay_m2 >= least_b * least_b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cross_check::relay_reply_deltas;
    use crate::sensing::{Detection, Edge};
    use rand::{RngExt, SeedableRng};
    use std::sync::Arc;

    fn params() -> CrossCheckParams {
        CrossCheckParams { enabled: true, ..CrossCheckParams::default() }
    }

    /// The bound as the check uses it, with the report's span from the relay.
    fn within(reply: &TranslationReply, relay: Vec2, sent: &ScanReport, params: &CrossCheckParams) -> bool {
        EdgeSpan::of(sent, relay).is_some_and(|span| relay_reply_within_thresholds(reply, relay, sent, span, params))
    }

    /// A report of `n` detections whose edges lie around `centre`, `spread` m across.
    fn report(rng: &mut rand_chacha::ChaCha8Rng, n: usize, centre: Vec2, spread: f32) -> Arc<ScanReport> {
        let mut point = || centre + Vec2::new(rng.random_range(-spread..spread), rng.random_range(-spread..spread));
        let world: Vec<[Vec2; 3]> = (0..n).map(|_| [point(), point(), point()]).collect();
        let edge = Edge { range_m: 1.0, bearing_rad: 0.0 };
        let detections = (0..n as u32)
            .map(|track| Detection {
                right: edge,
                left: edge,
                nearest: edge,
                points: 3,
                right_clipped: false,
                left_clipped: false,
                track,
                moving: false,
            })
            .collect();
        Arc::new(ScanReport { detections, world, seen_from: centre, origin_s: 0.0 })
    }

    fn reply(report: &Arc<ScanReport>, position: Vec2, heading: f32) -> TranslationReply {
        TranslationReply { position, heading, ranged_position: position, report: Some(report.clone()), ..TranslationReply::default() }
    }

    /// Wherever the bound says so, the full check finds both deltas within the thresholds; and
    /// it says so for nearly every reply within a few kilometres of the origin, for none at
    /// 10^6 m (where the round-off itself nears the distance threshold).
    #[test]
    fn what_the_bound_passes_the_full_check_passes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let p = params();
        for (scale, least, most) in [(10.0f32, 450, 500), (1e3, 450, 500), (3e3, 400, 500), (1e6, 0, 0)] {
            let mut passed = 0;
            for _ in 0..500 {
                let centre = Vec2::new(rng.random_range(-scale..scale), rng.random_range(-scale..scale));
                let n = 1 + rng.random_range(0..8);
                let sent = report(&mut rng, n, centre, 40.0);
                let relay = centre + Vec2::new(rng.random_range(-60.0..60.0), rng.random_range(-60.0..60.0));
                let follower = relay + Vec2::new(rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0));
                let r = reply(&sent, follower, rng.random_range(-3.2..3.2));
                if within(&r, relay, &sent, &p) {
                    passed += 1;
                    let (dc, da) = relay_reply_deltas(&r, &crate::agent::Pose { position: relay, heading: 0.0 }, &sent).expect("compared");
                    assert!(dc <= p.threshold_c_m && da <= p.threshold_a_rad, "passed at {centre}, but Δ = ({dc}, {da})");
                }
            }
            assert!((least..=most).contains(&passed), "{passed} of 500 passed at {scale} m");
        }
    }

    /// The round trip's error, measured over many points, headings and scales, stays within a
    /// quarter of `ROUND_TRIP` (16 units in the last place, where the working-out gives 14).
    #[test]
    fn the_round_trip_errs_within_a_quarter_of_its_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut worst = 0.0f32;
        for scale in [1.0f32, 1e2, 1e4, 1e6] {
            for _ in 0..20_000 {
                let mut point = || Vec2::new(rng.random_range(-scale..scale), rng.random_range(-scale..scale));
                let (p, o) = (point(), point());
                let frame = crate::frames::AgentFrame::new(o, rng.random_range(-7.0..7.0));
                worst = worst.max(frame.world(frame.local(p)).distance(p) / (p.length() + o.length()));
            }
        }
        assert!(worst > 0.0 && worst <= ROUND_TRIP / 4.0, "worst {} units in the last place", worst * 16_777_216.0);
    }

    /// Each condition, one at a time, sends the reply to the full check.
    #[test]
    fn anything_the_bound_cannot_cover_goes_to_the_full_check() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sent = report(&mut rng, 4, Vec2::new(300.0, 200.0), 20.0);
        let (relay, p) = (Vec2::new(250.0, 180.0), params());
        let ok = reply(&sent, Vec2::new(240.0, 170.0), 0.4);
        assert!(within(&ok, relay, &sent, &p));
        // Believed off where it is ranged (a GPS drift): the check is what finds it.
        let drifted = TranslationReply { position: ok.position + Vec2::new(0.0, 1e-3), ..ok.clone() };
        assert!(!within(&drifted, relay, &sent, &p));
        // A report equal to the one sent but not the one sent (the relay's is another scan's).
        let copy = Arc::new((*sent).clone());
        assert!(!within(&reply(&copy, ok.position, 0.4), relay, &sent, &p));
        // No report; an edge on the relay (its bearing is round-off); a non-finite edge.
        assert!(!within(&TranslationReply { report: None, ..ok.clone() }, relay, &sent, &p));
        let mut at_relay = (*sent).clone();
        at_relay.world[2][1] = relay + Vec2::new(1e-3, 0.0);
        let at_relay = Arc::new(at_relay);
        assert!(!within(&reply(&at_relay, ok.position, 0.4), relay, &at_relay, &p));
        let mut broken = (*sent).clone();
        broken.world[0][0] = Vec2::new(f32::NAN, 0.0);
        let broken = Arc::new(broken);
        assert!(!within(&reply(&broken, ok.position, 0.4), relay, &broken, &p));
        // Thresholds too tight for the round-off.
        assert!(!within(&ok, relay, &sent, &CrossCheckParams { threshold_c_m: 1e-6, ..p }));
        assert!(!within(&ok, relay, &sent, &CrossCheckParams { threshold_a_rad: 1e-7, ..p }));
    }
}
