//! The CrossCheck stage.

use bevy_ecs::prelude::*;

use super::{CrossCheckParams, DynamicReason, RepliesInFlight, SetDynamic, TranslationReply};
use crate::agent::{AgentId, Devices, Pose, Role};
use crate::comms::{Channel, RadioParams, RelayedRecently, ScanReport};
use crate::formation::FormationSlot;
use crate::frames::{AgentFrame, TranslatedDetections};
use crate::geometry::wrap_angle;
use crate::mode::Mode;
use crate::rng::Purpose;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::{Detections, Tracks};
use crate::time::SimClock;

/// Distance from `p` to the polyline through `line`, its end segments extended as lines, m.
/// Near an obstacle's edge the scan samples the surface at grazing incidence, one ray apart:
/// an edge point seen a tick earlier may lie just beyond this scan's last point, on the
/// continuation of its last segment.
fn extended_polyline_distance(p: glam::Vec2, line: &[glam::Vec2]) -> f32 {
    if line.len() < 2 {
        return line.first().map_or(f32::INFINITY, |q| p.distance(*q));
    }
    let last = line.len() - 2;
    line.windows(2)
        .enumerate()
        .map(|(i, w)| {
            let ab = w[1] - w[0];
            let len2 = ab.length_squared();
            let t = if len2 > 0.0 { (p - w[0]).dot(ab) / len2 } else { 0.0 };
            let lo = if i == 0 { f32::NEG_INFINITY } else { 0.0 };
            let hi = if i == last { f32::INFINITY } else { 1.0 };
            p.distance(w[0] + ab * t.clamp(lo, hi))
        })
        .fold(f32::INFINITY, f32::min)
}

/// The worst (Δ_c m, Δ_a rad) over the unclipped edges (and the nearest point) of a reply whose
/// track the leader sees now. Each edge is rebuilt in the world from the follower's ranged position and reported heading; `Δ_c` is its
/// distance from the track's surface in the leader's fresh scan (when it falls within the
/// detection's angular extent) and `Δ_a` how far its bearing from the leader falls outside it. Comparing with the surface,
/// not with this scan's edge point, keeps the ray-to-ray jitter of edges at grazing incidence
/// out of the check: a static edge seen a tick ago still lies on the surface.
pub fn reply_deltas(reply: &TranslationReply, leader: &Pose, scan: &Detections, tracks: &Tracks) -> Option<(f32, f32)> {
    let mut worst: Option<(f32, f32)> = None;
    let believed = AgentFrame::new(reply.position, reply.heading);
    let frame = believed.moved_to(reply.ranged_position);
    for item in reply.items_in(believed) {
        let Some(now) = scan.list.iter().find(|d| d.track == item.track) else { continue };
        // Only the crop's tracks (the paper's field of view) are checked: a mover seen by the
        // motion watch alone is already flagged moving in the report. Checking those as well
        // raised the sensor energy of S1–S3 by 20–31% (`ecoswarm reproduce`, 2026-12-18): every
        // watch-seen mover then sets Set-Dynamic on its own.
        let Some(track) = tracks.list.iter().find(|t| t.id == item.track) else { continue };
        // (edge, clipped, is the nearest point): the nearest point slides along the surface from
        // scan to scan, so only its distance from the surface is compared.
        let edges = [
            (item.right, item.right_clipped || now.right_clipped, false),
            (item.left, item.left_clipped || now.left_clipped, false),
            (item.nearest, false, true),
        ];
        for (theirs, clipped, nearest) in edges {
            if clipped {
                continue;
            }
            let rebuilt = frame.world(theirs);
            let bearing = wrap_angle((rebuilt - leader.position).to_angle() - leader.heading);
            let da = (now.right.bearing_rad - bearing).max(bearing - now.left.bearing_rad).max(0.0);
            // Outside the current extent the surface is not sampled: only the bearing compares.
            let dc = if da > 0.0 { 0.0 } else { extended_polyline_distance(rebuilt, &track.latest.points) };
            let da = if nearest { 0.0 } else { da };
            worst = Some(worst.map_or((dc, da), |(c, a)| (c.max(dc), a.max(da))));
        }
    }
    worst
}

/// The same check on a relay link. A sub-leader does not sense, so it cannot see the obstacle
/// move; it checks that its follower translated what it relayed: each edge rebuilt in the world
/// from the reply (from where the follower is ranged) is compared with the world point the relay
/// sent for the same scan, `Δ_c = |p_E(sent) − p̂_E|`, `Δ_a` their bearing difference from the
/// relay. Both describe the same scan, so `Δ ≈ 0` whatever the obstacle does and whatever the
/// latency; a follower whose own position or heading is wrong gives `Δ` from its error. Motion
/// reaches deeper links as the relayed `moving` flag (Set-Dynamic on every hearer).
pub fn relay_reply_deltas(reply: &TranslationReply, relay: &Pose, sent: &ScanReport) -> Option<(f32, f32)> {
    let report = reply.report.as_deref()?;
    let believed = AgentFrame::new(reply.position, reply.heading);
    let frame = believed.moved_to(reply.ranged_position);
    // Δ_c is the largest distance: the largest square, one root at the end. Maxima are kept
    // with plain comparisons from 0 (the same values `f32::max` gives, without its NaN
    // handling per point).
    let (mut compared, mut worst_c2) = (false, 0.0f32);
    // The angle between two directions `a`, `b` from the relay is atan2(|a × b|, a · b); while
    // a · b > 0 it grows with |a × b| / (a · b), so the largest is found without an arctangent
    // per edge and only the worst is turned into an angle.
    let (mut worst_ratio, mut worst_obtuse) = (0.0f32, 0.0f32);
    for (i, (d, heard)) in report.detections.iter().zip(&report.world).enumerate() {
        // The follower translated what this relay sent, in the same order, unless it missed
        // a message in between.
        let same_place = sent.detections.get(i).is_some_and(|s| s.track == d.track);
        let Some(k) = (if same_place { Some(i) } else { sent.detections.iter().position(|s| s.track == d.track) }) else { continue };
        let ours_all: &[glam::Vec2; 3] = &sent.world[k];
        compared = true;
        for j in 0..3 {
            let (p, ours) = (heard[j], ours_all[j]);
            // The follower's edge (its d_ff, `TranslationReply::items`), rebuilt in the world.
            let rebuilt = frame.world(believed.local(p));
            let c2 = rebuilt.distance_squared(ours);
            if c2 > worst_c2 {
                worst_c2 = c2;
            }
            let (a, b) = (rebuilt - relay.position, ours - relay.position);
            let (cross, dot) = (a.perp_dot(b).abs(), a.dot(b));
            if dot > 0.0 {
                let ratio = cross / dot;
                if ratio > worst_ratio {
                    worst_ratio = ratio;
                }
            } else {
                worst_obtuse = worst_obtuse.max(cross.atan2(dot));
            }
        }
    }
    compared.then(|| (worst_c2.sqrt(), worst_ratio.atan().max(worst_obtuse)))
}

/// Algorithm 1, lines 8–13, per link: each reply of last tick is checked by the agent it went
/// to — the leader against its fresh scan, a sub-leader against the world points it relayed for
/// the same scan (`RelayedRecently`).
#[allow(clippy::type_complexity)]
pub(crate) fn cross_check_replies(
    clock: Res<SimClock>,
    params: Res<CrossCheckParams>,
    replies: Res<RepliesInFlight>,
    senders: Query<&AgentId>,
    checkers: Query<(&Pose, &Mode, &Devices, Option<&RelayedRecently>)>,
    scans: Query<(&Detections, &Tracks)>,
    mut set: MessageWriter<SetDynamic>,
) {
    if replies.sent_tick.is_none_or(|k| u64::from(k) + 1 != clock.tick) {
        return;
    }
    // Each reply is checked on its own (a parallel loop over runs of them); the few mismatches
    // are written in follower-id order, whatever the threads.
    let mismatches = crate::parallel::Reports::default();
    // The runs are the parts the replies were sent in (one per piece of that loop).
    let runs: Vec<&[(Entity, TranslationReply)]> = replies.parts().iter().map(Vec::as_slice).collect();
    let check_run = |run: &[(Entity, TranslationReply)]| {
        let (mut checker, mut spans) = (crate::formation::SiblingRun::default(), crate::formation::SiblingRun::default());
        for (from_entity, reply) in run {
            check_reply(&clock, &params, (*from_entity, reply), (&mut checker, &mut spans), (&senders, &checkers, &scans), &mismatches);
        }
    };
    if crate::parallel::is_parallel(replies.len(), crate::parallel::PARALLEL_MIN_ITEMS) {
        crate::parallel::map_each(runs, check_run);
    } else {
        runs.into_iter().for_each(check_run);
    }
    set.write_batch(mismatches.sorted_by_key(|(from, _)| *from).into_iter().map(|(_, m)| m));
}

/// A checker's pose, role, devices and relay memory, looked up once per run of siblings.
type CheckerRun<'a> = crate::formation::SiblingRun<Entity, Option<(&'a Pose, &'a Mode, &'a Devices, Option<&'a RelayedRecently>)>>;

/// The relay memory's span of one report, by (relay, report address), once per run of siblings.
type SpanRun = crate::formation::SiblingRun<(Entity, usize), Option<super::bound::EdgeSpan>>;

/// Checks one reply of last tick from `from_entity` against what its checker saw or relayed,
/// and reports a mismatch.
#[allow(clippy::type_complexity)]
fn check_reply<'a>(
    clock: &SimClock,
    params: &CrossCheckParams,
    (from_entity, reply): (Entity, &TranslationReply),
    (checker, spans): (&mut CheckerRun<'a>, &mut SpanRun),
    (senders, checkers, scans): (&Query<&AgentId>, &'a Query<(&Pose, &Mode, &Devices, Option<&RelayedRecently>)>, &Query<(&Detections, &Tracks)>),
    mismatches: &crate::parallel::Reports<(AgentId, SetDynamic)>,
) {
    // The checker, looked up once per run of siblings.
    let Some((pose, role, devices, relayed)) = checker.get(reply.leader, || checkers.get(reply.leader).ok()) else { return };
    let deltas = match (role.role(), relayed) {
        (Role::Leader, _) => {
            let Some((scan, tracks)) = scans.get(devices.sensor).ok().filter(|(d, _)| d.tick == Some(clock.stamp())) else { return };
            reply_deltas(reply, pose, scan, tracks)
        }
        (Role::Follower, Some(r)) => {
            let Some(sent) = reply.origin_s().and_then(|t| r.from_scan_at(t)) else { return };
            // Siblings' replies go to one relay, mostly of one report: its span is taken once.
            let mut span = || spans.get((reply.leader, std::ptr::from_ref(sent).addr()), || super::bound::EdgeSpan::of(sent, pose.position));
            if params.skip_certain_relay_replies
                && let Some(span) = span()
                && super::bound::relay_reply_within_thresholds(reply, pose.position, sent, span, params)
            {
                return;
            }
            relay_reply_deltas(reply, pose, sent)
        }
        (Role::Follower, None) => return,
    };
    if let Some((dc, da)) = deltas
        && (dc > params.threshold_c_m || da > params.threshold_a_rad)
    {
        // Who sent it is looked up only for a mismatch (rare).
        let Ok(from) = senders.get(from_entity) else { return };
        let m = SetDynamic { follower: from_entity, reason: DynamicReason::Mismatch { delta_c_m: dc, delta_a_rad: da } };
        mismatches.push((*from, m));
    }
}

/// The position check on each beacon (beyond the paper's Algorithm 1, which needs an obstacle
/// in view): the follower's parent hears it and ranges the sender, as it does a reply. A
/// believed position farther than `threshold_c` from where it ranges the sender is a mismatch
/// with `Δ_c` that distance. It catches a follower whose own localisation drifted while
/// nothing is in view, when no reply carries edges to compare and it flies on remembered,
/// mistranslated ones.
#[allow(clippy::type_complexity)]
pub(crate) fn check_beaconed_positions(
    clock: Res<SimClock>,
    params: Res<CrossCheckParams>,
    beacons: Res<crate::comms::Beacons>,
    faults: Res<crate::faults::FaultPlan>,
    followers: Query<(Entity, &AgentId, &Pose, &crate::faults::Health, &FormationSlot)>,
    parents: Query<(&Pose, &crate::faults::Health)>,
    radio: Res<RadioParams>,
    mut set: MessageWriter<SetDynamic>,
) {
    // Only a GPS drift moves a belief off the truth: without one, no follower is walked.
    if !params.enabled || beacons.period_ticks == 0 || faults.gps_drifts.is_empty() {
        return;
    }
    let threshold2 = params.threshold_c_m * params.threshold_c_m;
    for (entity, id, pose, health, slot) in &followers {
        // A beacon's error is the sender's position error: most agents have none, and are
        // passed before any lookup.
        if health.position_error.length_squared() <= threshold2 {
            continue;
        }
        let Some(beacon) = beacons.of(id.0).filter(|b| b.sent_now(&clock)) else { continue };
        let Ok((parent, parent_health)) = parents.get(slot.leader) else { continue };
        if parent_health.is_lost() || pose.position.distance(parent.position) > radio.range_m {
            continue;
        }
        let delta_c_m = beacon.position.distance(pose.position);
        if delta_c_m > params.threshold_c_m {
            set.write(SetDynamic { follower: entity, reason: DynamicReason::Mismatch { delta_c_m, delta_a_rad: 0.0 } });
        }
    }
}

/// A broadcast that reports a moving obstacle declares the environment dynamic for every
/// follower that heard it.
pub(crate) fn flag_dynamic_environment(clock: Res<SimClock>, followers: Query<(Entity, &TranslatedDetections)>, mut set: MessageWriter<SetDynamic>) {
    // Found in parallel, told in entity order: `take_set_dynamic` handles each follower on
    // its own, and each follower is told at most once here.
    let flagged = crate::parallel::Gathered::default();
    crate::parallel::for_each_chunk!(followers, init = || flagged.batch(), |flagged, (entities, translations)| {
        for (&entity, translated) in entities.iter().zip(translations) {
            if translated.tick == Some(clock.stamp()) && translated.any_moving {
                flagged.push(entity);
            }
        }
    });
    set.write_batch(flagged.sorted_by_key(|&follower| follower).into_iter().map(|follower| SetDynamic { follower, reason: DynamicReason::Motion }));
}

/// Algorithm 4, line 5: each follower that translated detections this tick sends them back
/// (`Transfer_Coordinates → d_ff`), paying the airtime; the channel may lose the reply.
#[allow(clippy::type_complexity)]
pub(crate) fn send_translation_replies(
    clock: Res<SimClock>,
    params: Res<CrossCheckParams>,
    link: Res<Channel>,
    air: Res<crate::comms::Airwaves>,
    mut in_flight: ResMut<RepliesInFlight>,
    followers: Query<(Entity, &AgentId, &Pose, &crate::faults::Health, &FormationSlot, &Devices, &TranslatedDetections)>,
    leaders: Query<(&Pose, &Mode, &Devices)>,
    sensors: Query<(&crate::sensing::SensorState, &crate::faults::SensorFault)>,
    radio: Res<RadioParams>,
    radios: crate::comms::OwnRadios,
) {
    if !params.enabled {
        return;
    }
    let in_flight = &mut *in_flight;
    in_flight.sent_tick = Some(clock.stamp());
    // Each follower pays the airtime on its own radio, and every draw is keyed by follower and
    // tick: a loop over the followers on every thread, each piece's replies in its own part, the
    // parts in the followers' order (the same replies in the same order on any number of threads).
    let rows = followers.iter().len();
    let runs = crate::parallel::runs(&followers).map(crate::parallel::IntoRows::into_rows);
    // Last tick's replies are dropped by the pieces, each its own part (each reply lets go of
    // its report: a reference count).
    crate::parallel::run_pieces_into(rows, crate::parallel::PARALLEL_MIN_ITEMS, runs, in_flight.parts_mut(), Vec::clear, |replies, run| {
        let (entities, ids, poses, healths, slots, devices, translations) = run;
        // The parent's position — `None` when no reply goes to it — looked up once per run of
        // siblings.
        let mut parent = crate::formation::SiblingRun::default();
        for (row, translated) in translations.iter().enumerate() {
            let (entity, id, pose, health, slot) = (entities[row], &ids[row], &poses[row], &healths[row], &slots[row]);
            // A lost agent (an `AgentLoss` is a silence from its time on; a landed one, whose
            // battery ran out, is silent too) sends nothing.
            if translated.tick != Some(clock.stamp()) || translated.count == 0 || link.is_silent(*id, clock.t_s) || health.is_lost() {
                continue;
            }
            let checker = parent.get(slot.leader, || {
                leaders.get(slot.leader).ok().and_then(|(leader_pose, leader_role, leader_devices)| {
                    // The leader checks a reply against its scan, so none goes to it while its
                    // sensor is off; a sub-leader checks against what it relayed.
                    let listening =
                        leader_role.role() != Role::Leader || sensors.get(leader_devices.sensor).is_ok_and(|(s, f)| crate::sensing::scanning(s, f));
                    listening.then_some(leader_pose.position)
                })
            });
            let Some(leader_position) = checker else { continue };
            // SAFETY: each follower (a row of this loop) asks for its radio once, on its own row.
            let Some((mut ledger, inbox)) = (unsafe { radios.of(entity, devices[row].radio) }) else { continue };
            let bytes = TranslationReply::payload_bytes(translated.count as usize);
            if !ledger.try_send(&radio, bytes, clock.tick, link.airtime_budget_s) {
                continue;
            }
            let in_range = pose.position.distance(leader_position) <= radio.range_m;
            if !in_range || link.lost(*id, clock.tick, Purpose::ReplyLoss, inbox.burst_bad) {
                continue;
            }
            let reply = TranslationReply {
                leader: slot.leader,
                // What the follower believes, and where the leader's ranging puts it.
                position: pose.position + health.position_error,
                heading: pose.heading,
                ranged_position: pose.position,
                // The report it translated is still on the air this tick.
                report: air.heard(inbox).map(|b| b.report.clone()),
                bytes,
            };
            replies.push((entity, reply));
        }
    });
}

/// The cross-check and Set-Dynamic, in the CrossCheck stage.
pub struct CrossCheckPlugin;

impl SimPlugin for CrossCheckPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<CrossCheckParams>();
        world.init_resource::<RepliesInFlight>();
        bevy_ecs::message::MessageRegistry::register_message::<SetDynamic>(world);
        stages
            .add(SimSystems::CrossCheck, (cross_check_replies, check_beaconed_positions, flag_dynamic_environment, send_translation_replies).chain());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::translate_detection;
    use crate::sensing::{Detection, Edge, TrackerParams};
    use glam::Vec2;

    /// A leader at the origin heading +x sees a 10 m wall at x = 40 (y from -5 to 5), tracked.
    fn leader_view() -> (Pose, Detections, Tracks) {
        let leader = Pose { position: Vec2::ZERO, heading: 0.0 };
        let wall: Vec<Vec2> = (0..=50).map(|k| Vec2::new(40.0, -5.0 + 0.2 * k as f32)).collect();
        let mut tracks = Tracks::default();
        let (track, _) = tracks.update(&[(wall.clone(), true)], 0.0, &TrackerParams::default(), &[])[0];
        let edge = |p: Vec2| Edge { range_m: p.length(), bearing_rad: p.to_angle() };
        let d = Detection {
            right: edge(wall[0]),
            left: edge(wall[50]),
            nearest: edge(Vec2::new(40.0, 0.0)),
            points: 51,
            right_clipped: false,
            left_clipped: false,
            track,
            moving: false,
        };
        (leader, Detections { tick: Some(0), list: vec![d] }, tracks)
    }

    /// The leader's scan as a report: its world points seen from the origin.
    fn report_of(scan: &Detections) -> ScanReport {
        ScanReport {
            world: scan.list.iter().map(|d| [d.right, d.nearest, d.left].map(|e| e.to_world(Vec2::ZERO, 0.0))).collect(),
            detections: scan.list.clone(),
            ..Default::default()
        }
    }

    fn reply_from(follower: Pose, ranged: Vec2, scan: &Detections) -> TranslationReply {
        TranslationReply {
            leader: Entity::PLACEHOLDER,
            position: follower.position,
            heading: follower.heading,
            ranged_position: ranged,
            report: Some(std::sync::Arc::new(report_of(scan))),
            bytes: 0,
        }
    }

    #[test]
    fn a_reply_carries_the_followers_own_translation_of_each_detection() {
        let (_, scan, _) = leader_view();
        let follower = Pose { position: Vec2::new(-20.0, -20.0), heading: 0.1 };
        let items: Vec<_> = reply_from(follower, follower.position, &scan).items().collect();
        let direct: Vec<_> = scan.list.iter().map(|d| translate_detection(Vec2::ZERO, 0.0, d, follower.position, follower.heading)).collect();
        assert_eq!(items.len(), 1);
        for (a, b) in items.iter().zip(&direct) {
            assert_eq!((a.track, a.right_clipped, a.left_clipped), (b.track, b.right_clipped, b.left_clipped));
            for (p, q) in [(a.right, b.right), (a.nearest, b.nearest), (a.left, b.left)] {
                assert!(p.distance(q) < 1e-4, "{p} vs {q}");
            }
        }
        // The wall's right edge (40, -5) from (-20, -20) heading 0.1 rad.
        let r = AgentFrame::new(follower.position, 0.1).local(Vec2::new(40.0, -5.0));
        assert!(items[0].right.distance(r) < 1e-4 && (r.x - 61.20).abs() < 0.01, "{r}");
    }

    #[test]
    fn a_consistent_reply_passes_the_cross_check() {
        let (leader, scan, tracks) = leader_view();
        let follower = Pose { position: Vec2::new(-20.0, -20.0), heading: 0.1 };
        let (dc, da) = reply_deltas(&reply_from(follower, follower.position, &scan), &leader, &scan, &tracks).unwrap();
        assert!(dc < 0.05 && da < 1e-3, "Δc {dc}, Δa {da}");
    }

    #[test]
    fn a_follower_that_believes_itself_elsewhere_fails_it() {
        // The follower thinks it is 3 m east of where the leader ranges it (GPS loss, IMU drift):
        // its translation puts the wall's edges 3 m off the surface the leader sees.
        let (leader, scan, tracks) = leader_view();
        let truth = Vec2::new(-20.0, -20.0);
        let belief = Pose { position: truth + Vec2::new(3.0, 0.0), heading: 0.0 };
        let (dc, _) = reply_deltas(&reply_from(belief, truth, &scan), &leader, &scan, &tracks).unwrap();
        assert!(dc > 0.5, "Δc {dc} must exceed threshold_c");
        // Sideways drift moves the edges off the wall's angular extent instead.
        let belief = Pose { position: truth + Vec2::new(0.0, 3.0), heading: 0.0 };
        let (_, da) = reply_deltas(&reply_from(belief, truth, &scan), &leader, &scan, &tracks).unwrap();
        assert!(da > 1f32.to_radians(), "Δa {}° must exceed threshold_a", da.to_degrees());
    }

    #[test]
    fn a_relay_link_passes_a_true_translation_and_fails_a_drifted_one() {
        // The relay at (-10, 0) sent the wall's points; its follower at (-20, -20) translated them.
        let (_, scan, _) = leader_view();
        let relay = Pose { position: Vec2::new(-10.0, 0.0), heading: 0.0 };
        let sent = report_of(&scan);
        let truth = Vec2::new(-20.0, -20.0);
        let honest = reply_from(Pose { position: truth, heading: 0.2 }, truth, &scan);
        let (dc, da) = relay_reply_deltas(&honest, &relay, &sent).unwrap();
        assert!(dc < 1e-3 && da < 1e-4, "Δc {dc}, Δa {da}");
        let drifted = reply_from(Pose { position: truth + Vec2::new(2.0, 1.0), heading: 0.2 }, truth, &scan);
        let (dc, _) = relay_reply_deltas(&drifted, &relay, &sent).unwrap();
        assert!((dc - 5f32.sqrt()).abs() < 1e-3, "Δc {dc} is the follower's position error");
    }
}
