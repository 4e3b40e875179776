//! Tracking detections across scans: stable track ids, and motion found by differencing the
//! scan against the same track's scan one baseline earlier (world frame, so the sensing agent's
//! own motion cancels). A static surface seen again lies on its old polyline up to noise; a
//! moving one is displaced by its speed × baseline along its normal.

use glam::Vec2;

/// Points kept per track scan (subsampled evenly).
const MAX_TRACK_POINTS: usize = 48;

/// Tracker settings. Inserted by `spawn`.
#[derive(bevy_ecs::resource::Resource, Debug, Clone, Copy)]
pub struct TrackerParams {
    /// A detection continues a track whose last points are this close, m.
    pub gate_m: f32,
    /// Scans this far apart are differenced, s.
    pub baseline_s: f64,
    /// Median displacement over a baseline above which a track is moving, m.
    pub motion_threshold_m: f32,
    /// A track not seen for this long is dropped, s.
    pub lost_after_s: f64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        Self { gate_m: 3.0, baseline_s: 1.0, motion_threshold_m: 0.3, lost_after_s: 10.0 }
    }
}

/// One scan of a tracked obstacle, world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackScan {
    pub t_s: f64,
    /// Surface points, clockwise first.
    pub points: Vec<Vec2>,
    /// Midpoint of the right and left edges, m.
    pub centre: Vec2,
    /// Neither edge clipped.
    pub whole: bool,
}

impl TrackScan {
    /// A scan of no point, to be filled.
    fn empty() -> Self {
        Self { t_s: 0.0, points: Vec::new(), centre: Vec2::ZERO, whole: false }
    }
}

/// The room [`Tracks::update_in`] works in, kept by its caller from scan to scan so that an
/// update allocates nothing of its own: the scans as tracked, the candidate pairs (distance m,
/// track, scan), which track each scan went to, which tracks are taken, and the ids given.
#[derive(Debug, Default)]
pub struct TrackRoom {
    scans: Vec<TrackScan>,
    pairs: Vec<(f32, usize, usize)>,
    assigned: Vec<Option<usize>>,
    used: Vec<bool>,
    out: Vec<(u32, bool)>,
}

/// One tracked obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub id: u32,
    pub latest: TrackScan,
    baseline: TrackScan,
    /// Estimated over the last baseline, m/s, world frame.
    pub velocity: Vec2,
    pub moving: bool,
    /// A baseline comparison has been made (motion is known).
    pub motion_known: bool,
    /// Consecutive baselines that found no motion while `moving`.
    still_baselines: u32,
    /// It has been found moving at some time (it may only look still, moving along its surface).
    pub ever_moving: bool,
}

/// A track whose surface comes this close to where the agent was told a moving obstacle is
/// (beyond that obstacle's radius), m, is that obstacle: see [`Tracks::update`].
pub const TOLD_MOVING_MARGIN_M: f32 = 1.0;

/// A moving track is declared static only after this many still baselines in a row: motion
/// along a smooth visible surface can hide for a while (the aperture problem).
const STILL_BASELINES_TO_STOP: u32 = 3;

/// A sensor's tracks. Written by `scan_obstacles` (Sense).
#[derive(bevy_ecs::component::Component, Debug, Clone, Default)]
pub struct Tracks {
    next_id: u32,
    pub list: Vec<Track>,
}

impl Tracks {
    /// An empty tracker whose ids start after `first_id` (a second tracker on the same sensor
    /// keeps its ids apart).
    pub fn with_ids_after(first_id: u32) -> Self {
        Self { next_id: first_id, list: Vec::new() }
    }
}

/// Track ids of the motion watch start after this one.
pub const WATCH_TRACK_IDS: u32 = 1 << 24;

/// The tracker of a sensor's motion watch: the rays of the sweep outside the field-of-view
/// crop, tracked only to find moving obstacles. Written by `scan_obstacles`.
#[derive(bevy_ecs::component::Component, Debug, Clone)]
pub struct WatchTracks(pub Tracks);

impl Default for WatchTracks {
    fn default() -> Self {
        Self(Tracks::with_ids_after(WATCH_TRACK_IDS))
    }
}

fn subsample_into(points: &[Vec2], out: &mut Vec<Vec2>) {
    out.clear();
    if points.len() <= MAX_TRACK_POINTS {
        out.extend_from_slice(points);
        return;
    }
    let step = (points.len() - 1) as f32 / (MAX_TRACK_POINTS - 1) as f32;
    out.extend((0..MAX_TRACK_POINTS).map(|k| points[((k as f32 * step).round() as usize).min(points.len() - 1)]));
}

fn set_distance(a: &[Vec2], b: &[Vec2]) -> f32 {
    a.iter().flat_map(|p| b.iter().map(move |q| p.distance_squared(*q))).fold(f32::INFINITY, f32::min).sqrt()
}

/// Distance from `p` to the polyline through `line`, and the closest point on it — `None` when
/// that closest point is one of the polyline's two ends (the point may lie on new surface,
/// beyond what the older scan saw, and says nothing about motion).
fn polyline_projection(p: Vec2, line: &[Vec2]) -> Option<(f32, Vec2)> {
    if line.len() < 2 {
        return None;
    }
    let last = line.len() - 2;
    let mut best: Option<(f32, Vec2, bool)> = None;
    for (i, w) in line.windows(2).enumerate() {
        let ab = w[1] - w[0];
        let len2 = ab.length_squared();
        let t = if len2 > 0.0 { ((p - w[0]).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
        let q = w[0] + ab * t;
        let d = p.distance(q);
        let at_end = (i == 0 && t <= 0.0) || (i == last && t >= 1.0);
        if best.is_none_or(|(b, _, _)| d < b) {
            best = Some((d, q, at_end));
        }
    }
    best.filter(|(_, _, at_end)| !at_end).map(|(d, q, _)| (d, q))
}

/// Fewest points that must project inside the older scan for a motion verdict.
const MIN_MATCHED_POINTS: usize = 5;

/// Median displacement of `now` from `before` and the mean displacement vector (m), over the
/// points that project inside `before`; `None` if too few do.
fn displacement(now: &[Vec2], before: &[Vec2]) -> Option<(f32, Vec2)> {
    let matched: Vec<(f32, Vec2)> = now.iter().filter_map(|&p| polyline_projection(p, before).map(|(d, q)| (d, p - q))).collect();
    if matched.len() < MIN_MATCHED_POINTS {
        return None;
    }
    let mut d: Vec<f32> = matched.iter().map(|m| m.0).collect();
    d.sort_by(f32::total_cmp);
    let mean = matched.iter().fold(Vec2::ZERO, |a, m| a + m.1) / matched.len() as f32;
    Some((d[d.len() / 2], mean))
}

/// Whether a surface (`points`) is one of the moving obstacles the agent was told about.
fn is_told_moving(points: &[Vec2], told_moving: &[(Vec2, f32)]) -> bool {
    told_moving.iter().any(|&(centre, radius)| {
        let reach = radius + TOLD_MOVING_MARGIN_M;
        points.iter().any(|p| p.distance_squared(centre) <= reach * reach)
    })
}

impl Tracks {
    /// A scan with no cluster: the tracks not seen for `lost_after_s` are forgotten (what
    /// [`Self::update`] does with no cluster).
    pub fn age(&mut self, t_s: f64, params: &TrackerParams) {
        self.list.retain(|t| t_s - t.latest.t_s <= params.lost_after_s);
    }

    /// Associates this scan's clusters (world points, whether whole) with tracks and returns
    /// each cluster's (track id, moving).
    ///
    /// `told_moving` is where the agent was told moving obstacles are now (centre, radius; m,
    /// world frame): a track whose surface comes within a told obstacle's radius plus
    /// [`TOLD_MOVING_MARGIN_M`] is marked `ever_moving`. The agent then knows it moves even
    /// while its own scans cannot show it (a box sliding along the face it shows).
    pub fn update(&mut self, clusters: &[(Vec<Vec2>, bool)], t_s: f64, params: &TrackerParams, told_moving: &[(Vec2, f32)]) -> Vec<(u32, bool)> {
        let mut room = TrackRoom::default();
        self.update_in(clusters, t_s, params, told_moving, &mut room);
        room.out
    }

    /// [`Self::update`] in `room`, which its caller keeps from scan to scan (nothing in it
    /// outlives the update): the ids, in `room`.
    pub fn update_in<'r>(
        &mut self,
        clusters: &[(Vec<Vec2>, bool)],
        t_s: f64,
        params: &TrackerParams,
        told_moving: &[(Vec2, f32)],
        room: &'r mut TrackRoom,
    ) -> &'r [(u32, bool)] {
        let TrackRoom { scans, pairs, assigned, used, out } = room;
        out.clear();
        // No cluster (most scans): nothing to associate, the tracks only age.
        if clusters.is_empty() {
            self.age(t_s, params);
            return out;
        }
        while scans.len() < clusters.len() {
            scans.push(TrackScan::empty());
        }
        let scans = &mut scans[..clusters.len()];
        for (scan, (pts, whole)) in scans.iter_mut().zip(clusters) {
            subsample_into(pts, &mut scan.points);
            (scan.t_s, scan.centre, scan.whole) = (t_s, (pts[0] + pts[pts.len() - 1]) * 0.5, *whole);
        }
        pairs.clear();
        for (ti, track) in self.list.iter().enumerate() {
            for (ci, scan) in scans.iter().enumerate() {
                let d = set_distance(&scan.points, &track.latest.points);
                if d <= params.gate_m {
                    pairs.push((d, ti, ci));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        assigned.clear();
        assigned.resize(scans.len(), None);
        used.clear();
        used.resize(self.list.len(), false);
        for &(_, ti, ci) in pairs.iter() {
            if !used[ti] && assigned[ci].is_none() {
                used[ti] = true;
                assigned[ci] = Some(ti);
            }
        }
        for (ci, scan) in scans.iter_mut().enumerate() {
            match assigned[ci] {
                Some(ti) => {
                    let track = &mut self.list[ti];
                    let dt = t_s - track.baseline.t_s;
                    if dt >= params.baseline_s - 1e-9 {
                        if let Some((median, mean)) = displacement(&scan.points, &track.baseline.points) {
                            track.motion_known = true;
                            let both_whole = scan.whole && track.baseline.whole;
                            let shift = if both_whole { scan.centre - track.baseline.centre } else { mean };
                            // An obstacle known to move that slides along the surface it shows
                            // moves its edges only (the aperture problem): for it, the edges'
                            // shift is its motion. Not for others: a static curved surface's
                            // edges shift as the viewer moves.
                            let sliding = track.ever_moving && both_whole && shift.length() > params.motion_threshold_m;
                            if median > params.motion_threshold_m || sliding {
                                track.moving = true;
                                track.ever_moving = true;
                                track.still_baselines = 0;
                                track.velocity = shift / dt as f32;
                            } else if track.moving {
                                track.still_baselines += 1;
                                if track.still_baselines >= STILL_BASELINES_TO_STOP {
                                    track.moving = false;
                                    track.velocity = Vec2::ZERO;
                                } else if scan.whole && track.baseline.whole {
                                    track.velocity = shift / dt as f32;
                                }
                            }
                        }
                        track.baseline.clone_from(scan);
                    }
                    // The scan becomes the latest; the room takes the old latest's to refill.
                    std::mem::swap(&mut track.latest, scan);
                    if !track.ever_moving && is_told_moving(&track.latest.points, told_moving) {
                        track.ever_moving = true;
                    }
                    out.push((track.id, track.moving));
                }
                None => {
                    let scan = std::mem::replace(scan, TrackScan::empty());
                    self.next_id += 1;
                    let id = self.next_id;
                    let ever_moving = is_told_moving(&scan.points, told_moving);
                    self.list.push(Track {
                        id,
                        latest: scan.clone(),
                        baseline: scan,
                        velocity: Vec2::ZERO,
                        moving: false,
                        motion_known: false,
                        still_baselines: 0,
                        ever_moving,
                    });
                    out.push((id, false));
                }
            }
        }
        self.list.retain(|t| t_s - t.latest.t_s <= params.lost_after_s);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face(x: f32) -> Vec<Vec2> {
        (0..20).map(|k| Vec2::new(x, k as f32 * 0.5)).collect()
    }

    #[test]
    fn a_static_face_keeps_its_id_and_is_not_moving() {
        let p = TrackerParams::default();
        let mut tracks = Tracks::default();
        let mut ids = Vec::new();
        for tick in 0..30 {
            // The viewer slides along the face: a different part of it is seen each scan.
            let pts: Vec<Vec2> = face(50.0).into_iter().skip(tick % 4).collect();
            ids.push(tracks.update(&[(pts, true)], tick as f64 * 0.1, &p, &[])[0]);
        }
        assert!(ids.iter().all(|&(id, moving)| id == ids[0].0 && !moving), "{ids:?}");
        assert!(tracks.list[0].motion_known);
    }

    #[test]
    fn an_approaching_face_is_flagged_moving_with_its_velocity() {
        let p = TrackerParams::default();
        let mut tracks = Tracks::default();
        let mut last = (0, false);
        for tick in 0..25 {
            last = tracks.update(&[(face(50.0 - 1.2 * tick as f32 * 0.1), true)], tick as f64 * 0.1, &p, &[])[0];
        }
        assert!(last.1, "moving at 1.2 m/s");
        let v = tracks.list[0].velocity;
        assert!((v.x + 1.2).abs() < 0.05 && v.y.abs() < 0.05, "{v}");
    }

    /// A 6 m face at x = 50 with both corners in view, sliding along itself at 0.8 m/s.
    fn sliding_face(t_s: f32) -> Vec<Vec2> {
        (0..13).map(|k| Vec2::new(50.0, k as f32 * 0.5 + 0.8 * t_s)).collect()
    }

    #[test]
    fn a_box_sliding_along_its_face_moves_only_if_the_agent_was_told_it_does() {
        let p = TrackerParams::default();
        let fly = |told: bool| {
            let mut tracks = Tracks::default();
            let mut last = (0, false);
            for tick in 0..30 {
                let t = tick as f32 * 0.1;
                // Where the leader's report puts it: its centre, half its diagonal.
                let report = [(Vec2::new(53.0, 3.0 + 0.8 * t), 4.3)];
                last = tracks.update(&[(sliding_face(t), true)], f64::from(t), &p, if told { &report } else { &[] })[0];
            }
            (last, tracks.list[0].clone())
        };
        // Its face lies where it was: on its own scans it looks still (the aperture problem).
        let ((_, moving), track) = fly(false);
        assert!(!moving && !track.ever_moving);
        // Told it moves, its corners' shift is its motion.
        let ((_, moving), track) = fly(true);
        assert!(moving && track.ever_moving);
        assert!(track.velocity.x.abs() < 0.05 && (track.velocity.y - 0.8).abs() < 0.05, "{}", track.velocity);
        // A report of a mover elsewhere says nothing about this face.
        let mut tracks = Tracks::default();
        tracks.update(&[(sliding_face(0.0), true)], 0.0, &p, &[(Vec2::new(70.0, 3.0), 4.3)]);
        assert!(!tracks.list[0].ever_moving);
    }

    #[test]
    fn two_obstacles_get_two_ids_and_a_lost_one_is_dropped() {
        let p = TrackerParams::default();
        let mut tracks = Tracks::default();
        let out = tracks.update(&[(face(20.0), true), (face(40.0), true)], 0.0, &p, &[]);
        assert_ne!(out[0].0, out[1].0);
        tracks.update(&[(face(20.0), true)], p.lost_after_s + 1.0, &p, &[]);
        assert_eq!(tracks.list.len(), 1);
    }

    /// One room shared by two trackers, scan after scan (one face approaching, one still, a
    /// third appearing and both lost again), gives each the ids and tracks a fresh room gives.
    #[test]
    fn a_shared_room_tracks_as_a_fresh_one_does() {
        let p = TrackerParams::default();
        let (mut shared, mut fresh) = ([Tracks::default(), Tracks::with_ids_after(100)], [Tracks::default(), Tracks::with_ids_after(100)]);
        let mut room = TrackRoom::default();
        for tick in 0..40 {
            let t = tick as f64 * 0.1;
            let near: Vec<(Vec<Vec2>, bool)> = match tick {
                0..10 => vec![(face(50.0 - 1.5 * t as f32), true), (face(80.0), false)],
                10..20 => {
                    vec![(face(50.0 - 1.5 * t as f32), true), (face(80.0), false), ((0..70).map(|k| Vec2::new(k as f32 * 0.2, 5.0)).collect(), true)]
                }
                20..25 => Vec::new(),
                _ => vec![(face(60.0), true)],
            };
            for (k, clusters) in [near.clone(), near.iter().rev().cloned().collect()].iter().enumerate() {
                let ids = shared[k].update_in(clusters, t, &p, &[], &mut room).to_vec();
                assert_eq!(ids, fresh[k].update(clusters, t, &p, &[]), "tracker {k}, tick {tick}");
                assert_eq!(shared[k].list, fresh[k].list, "tracker {k}, tick {tick}");
            }
        }
        assert!(shared.iter().any(|t| t.list.iter().any(|track| track.moving)), "the approaching face is tracked as moving");
    }
}
