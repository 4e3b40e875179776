//! The scan itself: rays of a 360° sweep that fall in the ±FoV crop, each cast at the obstacles
//! in range whose bearing cones it falls in (at every obstacle in range when the sensor is too
//! close to one for cones), with Gaussian range noise; then clustering of consecutive hits into
//! detections.
//!
//! The paper discards the points outside the crop before any use (Section 4). Here the rest of
//! the sweep (up to `watch_half_rad`) is cast too, but only to watch for moving obstacles: the
//! sensor is on and sweeping anyway, so it costs no energy.

use glam::Vec2;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::{Detection, Edge, RangingParams};
use crate::geometry::{unit, wrap_angle};
use crate::obstacles::{InReach, ObstacleIndex};

/// One ray of a scan: its bearing from the heading (rad) and the noisy range if it hit (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanPoint {
    pub bearing_rad: f32,
    pub range_m: Option<f32>,
}

/// What one scan from `origin` can hit, found once for all its rays (the crop and the watch):
/// each obstacle in range with the bearing cone a ray must point into to hit it, or every
/// obstacle in range when `origin` is so close to one that any ray may hit it
/// ([`ObstacleIndex::in_reach`]).
pub struct InView<'a> {
    index: &'a ObstacleIndex,
    origin: Vec2,
    in_reach: InReach,
}

impl<'a> InView<'a> {
    pub fn new(index: &'a ObstacleIndex, origin: Vec2, range_m: f32) -> Self {
        Self::new_in(index, origin, range_m, InReach::Cones(Vec::new()))
    }

    /// [`Self::new`] in the room of an earlier view's list (`Self::into_room`).
    pub fn new_in(index: &'a ObstacleIndex, origin: Vec2, range_m: f32, room: InReach) -> Self {
        Self { index, origin, in_reach: index.in_reach_in(origin, range_m, room) }
    }

    /// The view's list, for the next view to reuse.
    pub fn into_room(self) -> InReach {
        self.in_reach
    }

    /// No obstacle is within range: every ray of the scan misses.
    pub fn holds_nothing(&self) -> bool {
        matches!(&self.in_reach, InReach::Cones(cones) if cones.is_empty())
    }
}

/// Casts the rays of one scan's field-of-view crop from the view's origin at `heading`, clockwise-most first.
pub fn scan(view: &InView, heading: f32, sensor: &RangingParams, rng: &mut impl Rng) -> Vec<ScanPoint> {
    let mut points = Vec::new();
    scan_into(view, heading, sensor, rng, &mut points);
    points
}

/// [`scan`] into `points` (cleared first), whose room is kept from scan to scan.
pub fn scan_into(view: &InView, heading: f32, sensor: &RangingParams, rng: &mut impl Rng, points: &mut Vec<ScanPoint>) {
    let half_rays = (sensor.fov_half_rad / sensor.resolution_rad + 1e-4).floor() as i32;
    cast_rays(view, heading, sensor, -half_rays..=half_rays, rng, points);
}

/// The arcs of the sweep outside the crop, up to `watch_half_rad` on each side, each clockwise-most
/// first: one arc through the back when the watch covers the whole sweep, else left and right.
/// Cast after the crop, from the same noise stream.
pub fn watch_scan(view: &InView, heading: f32, sensor: &RangingParams, rng: &mut impl Rng) -> Vec<Vec<ScanPoint>> {
    let mut arcs = [Vec::new(), Vec::new()];
    let n = watch_scan_into(view, heading, sensor, rng, &mut arcs);
    arcs.into_iter().take(n).collect()
}

/// [`watch_scan`] into `arcs` (their room kept from scan to scan): how many of them it filled,
/// in order (0, 1 or 2).
pub fn watch_scan_into(view: &InView, heading: f32, sensor: &RangingParams, rng: &mut impl Rng, arcs: &mut [Vec<ScanPoint>; 2]) -> usize {
    let res = sensor.resolution_rad;
    let crop = (sensor.fov_half_rad / res + 1e-4).floor() as i32;
    let half_turn = (std::f32::consts::PI / res).round() as i32;
    let watch = ((sensor.watch_half_rad / res + 1e-4).floor() as i32).min(half_turn);
    if watch <= crop {
        return 0;
    }
    let [right, left] = arcs;
    if watch >= half_turn {
        cast_rays(view, heading, sensor, crop + 1..=2 * half_turn - crop - 1, rng, right);
        return 1;
    }
    cast_rays(view, heading, sensor, -watch..=-crop - 1, rng, right);
    cast_rays(view, heading, sensor, crop + 1..=watch, rng, left);
    2
}

/// Casts rays `k·resolution` from the heading for each `k` in `rays`: each ray only at the
/// obstacles whose cone it points into (one ray widened on each side), or at every obstacle in
/// reach when the origin is too close to one for cones, the nearest hit kept, so a ray outside
/// every cone is not cast at all. The points are those of a brute-force cast at every obstacle
/// (each cast is parry's exact one at the shape); only hits draw noise, in ray order. Into
/// `points`, cleared first.
fn cast_rays(
    view: &InView,
    heading: f32,
    sensor: &RangingParams,
    rays: std::ops::RangeInclusive<i32>,
    rng: &mut impl Rng,
    points: &mut Vec<ScanPoint>,
) {
    let noise = Normal::new(0.0f32, sensor.noise_sigma_m.max(0.0)).ok();
    let (first, last) = (*rays.start(), *rays.end());
    let direction = |k: i32| unit(heading + k as f32 * sensor.resolution_rad);
    let (index, origin) = (view.index, view.origin);
    // Each ray's nearest hit first (its range before noise), then the noise in ray order.
    points.clear();
    points.extend(rays.clone().map(|k| ScanPoint { bearing_rad: k as f32 * sensor.resolution_rad, range_m: None }));
    let mut cast = |k: i32, obstacle: u32| {
        let hit = &mut points[(k - first) as usize].range_m;
        if let Some(toi) = index.cast_ray_at(obstacle, origin, direction(k), sensor.range_m)
            && hit.is_none_or(|best| toi < best)
        {
            *hit = Some(toi);
        }
    };
    match &view.in_reach {
        InReach::Around(obstacles) => {
            for k in rays {
                obstacles.iter().for_each(|&obstacle| cast(k, obstacle));
            }
        }
        InReach::Cones(cones) => {
            for &(centre, half, obstacle) in cones {
                rays_in_cone(centre, half, heading, sensor.resolution_rad, (first, last)).for_each(|k| cast(k, obstacle));
            }
        }
    }
    if let Some(d) = noise.filter(|_| sensor.noise_sigma_m > 0.0) {
        for range in points.iter_mut().filter_map(|p| p.range_m.as_mut()) {
            *range = (*range + d.sample(rng)).max(0.0);
        }
    } else {
        // `+ 0.0` as with a zero draw: the same bits.
        for range in points.iter_mut().filter_map(|p| p.range_m.as_mut()) {
            *range = (*range + 0.0).max(0.0);
        }
    }
}

/// The rays `first ..= last` (ray `k` at `heading + k·resolution`) that point into the bearing
/// cone (`centre`, `half`), one ray widened on each side, each once. Every turn of the sweep is
/// covered, so a ray's world bearing may be any multiple of 2π away from the cone's centre.
fn rays_in_cone(centre: f32, half: f32, heading: f32, resolution: f32, (first, last): (i32, i32)) -> impl Iterator<Item = i32> {
    let offset = wrap_angle(centre - heading);
    let mut next = first;
    (-1..=2)
        .map_while(move |turn| {
            let k_centre = (offset + turn as f32 * std::f32::consts::TAU) / resolution;
            let (low, high) = (k_centre - half / resolution, k_centre + half / resolution);
            // A turn wholly outside the rays gives no ray (and leaves `next` as it would): below
            // them, `ceil(high) + 1 < first`; above them, so is every later turn. Decided without
            // `floor` and `ceil` (software calls on baseline x86-64): `high + 2 < first` (exact in
            // f32, as `first` is) implies the first, `low - 2 > last` the second.
            if high + 2.0 < first as f32 {
                return Some(std::ops::RangeInclusive::new(1, 0));
            }
            if low - 2.0 > last as f32 {
                return None;
            }
            let from = (low.floor() as i32 - 1).max(first).max(next);
            let to = (high.ceil() as i32 + 1).min(last);
            next = next.max(to + 1);
            Some(from..=to)
        })
        .flatten()
}

/// An edge this close to the sensor's range may be where the surface leaves range, not its end, m.
pub const RANGE_CLIP_BAND_M: f32 = 1.0;

/// A detection and the scan rays it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    pub detection: Detection,
    /// Indices into the scan's points, clockwise-most first.
    pub rays: std::ops::Range<usize>,
}

/// Groups consecutive hits (no missed ray between them, points at most `gap_m` apart) into
/// detections with their clockwise (right), counter-clockwise (left) and nearest points. An edge
/// is clipped when the cluster reaches the end of the crop, a nearer hit borders it, or it lies
/// at the edge of the sensor's range.
pub fn cluster_points(points: &[ScanPoint], gap_m: f32, max_range_m: f32) -> Vec<Cluster> {
    let mut out = Vec::new();
    cluster_points_into(points, gap_m, max_range_m, &mut out);
    out
}

/// [`cluster_points`] into `out` (cleared first), whose room is kept from scan to scan.
pub fn cluster_points_into(points: &[ScanPoint], gap_m: f32, max_range_m: f32, out: &mut Vec<Cluster>) {
    out.clear();
    let mut start: Option<usize> = None;
    let xy = |i: usize| points[i].range_m.map(|r| unit(points[i].bearing_rad) * r);
    let close = |i: usize| {
        let range = points[i].range_m?;
        let edge = Edge { range_m: range, bearing_rad: points[i].bearing_rad };
        Some(edge)
    };
    let finish = |s: usize, e: usize, out: &mut Vec<Cluster>| {
        let right = close(s).unwrap_or(Edge { range_m: 0.0, bearing_rad: 0.0 });
        let left = close(e - 1).unwrap_or(right);
        let nearest = (s..e).filter_map(close).min_by(|a, b| a.range_m.total_cmp(&b.range_m)).unwrap_or(right);
        let nearer = |i: Option<usize>, r: f32| i.and_then(|i| points.get(i)).and_then(|p| p.range_m).is_some_and(|n| n < r);
        out.push(Cluster {
            detection: Detection {
                right,
                left,
                nearest,
                points: (e - s).min(u16::MAX as usize) as u16,
                right_clipped: s == 0 || nearer(s.checked_sub(1), right.range_m) || right.range_m > max_range_m - RANGE_CLIP_BAND_M,
                left_clipped: e == points.len() || nearer(Some(e), left.range_m) || left.range_m > max_range_m - RANGE_CLIP_BAND_M,
                track: 0,
                moving: false,
            },
            rays: s..e,
        });
    };
    for i in 0..points.len() {
        match (xy(i), start) {
            (None, Some(s)) => {
                finish(s, i, out);
                start = None;
            }
            (None, None) => {}
            (Some(p), Some(s)) => {
                if xy(i - 1).is_some_and(|q| q.distance(p) > gap_m) {
                    finish(s, i, out);
                    start = Some(i);
                }
            }
            (Some(_), None) => start = Some(i),
        }
    }
    if let Some(s) = start {
        finish(s, points.len(), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry2d::math::Pose;
    use parry2d::shape::SharedShape;
    use rand::SeedableRng;

    fn sensor() -> RangingParams {
        RangingParams {
            watch_half_rad: 30f32.to_radians(),
            range_m: 100.0,
            resolution_rad: 0.2f32.to_radians(),
            fov_half_rad: 30f32.to_radians(),
            noise_sigma_m: 0.0,
            cluster_gap_m: 2.0,
            power_w: 8.0,
            skip_scans_with_nothing_in_reach: true,
        }
    }

    #[test]
    fn two_boxes_give_two_detections_with_their_corner_edges() {
        // Boxes 4 m × 4 m centred at (50, 10) and (50, -10); the sensor at the origin looks along +x.
        let shapes = vec![SharedShape::cuboid(2.0, 2.0), SharedShape::cuboid(2.0, 2.0)];
        let poses = vec![Pose::new(Vec2::new(50.0, 10.0), 0.0), Pose::new(Vec2::new(50.0, -10.0), 0.0)];
        let index = ObstacleIndex::new(shapes, poses);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let points = scan(&InView::new(&index, Vec2::ZERO, sensor().range_m), 0.0, &sensor(), &mut rng);
        assert_eq!(points.len(), 301);
        let dets: Vec<Detection> = cluster_points(&points, 2.0, 100.0).into_iter().map(|c| c.detection).collect();
        assert_eq!(dets.len(), 2, "{dets:?}");
        let (low, high) = (dets[0], dets[1]);
        // Both boxes are whole in view and nothing hides them.
        assert!(!low.right_clipped && !low.left_clipped && !high.right_clipped && !high.left_clipped);
        // Seen from the origin, the lower box shows its west and top faces: its outline runs from
        // the bottom-left corner (48, -12) on the right to the top-right corner (52, -8) on the
        // left. The upper box mirrors it: (52, 8) on the right, (48, 12) on the left.
        let tol = 0.2f32.to_radians() + 1e-4;
        assert!((low.right.bearing_rad - (-12f32).atan2(48.0)).abs() <= tol, "{low:?}");
        assert!((low.left.bearing_rad - (-8f32).atan2(52.0)).abs() <= tol, "{low:?}");
        assert!((high.right.bearing_rad - 8f32.atan2(52.0)).abs() <= tol, "{high:?}");
        assert!((high.left.bearing_rad - 12f32.atan2(48.0)).abs() <= tol, "{high:?}");
        // The last ray to hit the top face grazes it, up to one ray step short of the corner.
        assert!((low.left.range_m - 52f32.hypot(8.0)).abs() < 0.5, "{low:?}");
        assert!((high.nearest.range_m - 48f32.hypot(8.0)).abs() < 0.05, "{high:?}");
        assert!(low.points > 5 && high.points > 5);
    }

    #[test]
    fn skipping_rays_outside_the_obstacles_cones_changes_no_point() {
        // A field of discs, boxes and thin walls; sensors inside, beside and far from them, at
        // every heading: each ray of the full sweep gives the range of a brute-force cast, to the
        // bit.
        use rand::RngExt;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut shapes = Vec::new();
        let mut poses = Vec::new();
        for k in 0..25 {
            shapes.push(match k % 3 {
                0 => SharedShape::ball(rng.random_range(0.5..8.0)),
                1 => SharedShape::cuboid(rng.random_range(0.5..6.0), rng.random_range(0.5..6.0)),
                _ => SharedShape::cuboid(rng.random_range(10.0..30.0), 0.2),
            });
            poses.push(Pose::new(Vec2::new(rng.random_range(0.0..200.0), rng.random_range(0.0..200.0)), rng.random_range(0.0..6.3)));
        }
        let index = ObstacleIndex::new(shapes, poses);
        let mut s = sensor();
        s.watch_half_rad = std::f32::consts::PI;
        let (mut hits, mut misses, mut around) = (0, 0, 0);
        for _ in 0..300 {
            let origin = Vec2::new(rng.random_range(-50.0..250.0), rng.random_range(-50.0..250.0));
            let heading: f32 = rng.random_range(-7.0..7.0);
            let view = InView::new(&index, origin, s.range_m);
            around += usize::from(matches!(view.in_reach, InReach::Around(_)));
            let mut points = scan(&view, heading, &s, &mut rng);
            points.extend(watch_scan(&view, heading, &s, &mut rng).into_iter().flatten());
            assert_eq!(points.len(), 1800);
            for p in points {
                let want = index.cast_ray_brute_force(origin, unit(heading + p.bearing_rad), s.range_m).map(|(t, _)| t);
                // Exactly: each ray is cast at each obstacle whose cone it is in, as the brute
                // force casts it at every obstacle (no noise here).
                assert_eq!(p.range_m, want, "at {origin} bearing {}", heading + p.bearing_rad);
                if p.range_m.is_some() { hits += 1 } else { misses += 1 }
            }
        }
        assert!(hits > 20_000 && misses > 20_000, "{hits} hits, {misses} misses: too few of one to test the cones");
        assert!(around > 10, "only {around} scans from inside a bounding circle");
    }

    #[test]
    fn obstacles_at_the_edge_of_range_give_the_brute_force_points() {
        // Discs and boxes whose nearest point lies just inside, at and just beyond the sensor's
        // range, in every direction (the square of reach's corners too): the rays give the
        // ranges of a brute-force cast, to the bit, and some hit right at the edge.
        use rand::RngExt;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let s = RangingParams { watch_half_rad: std::f32::consts::PI, ..sensor() };
        let mut edge_hits = 0;
        for _ in 0..40 {
            let origin = Vec2::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
            let (mut shapes, mut poses) = (Vec::new(), Vec::new());
            for k in 0..12 {
                let bearing: f32 = rng.random_range(-3.2..3.2);
                let beyond = [-2e-3f32, -1e-5, 0.0, 1e-5, 2e-3, 0.5][k % 6];
                let size: f32 = rng.random_range(0.3..4.0);
                let (shape, centre_m) = if k % 2 == 0 {
                    (SharedShape::ball(size), s.range_m + beyond + size)
                } else {
                    (SharedShape::cuboid(size, size), s.range_m + beyond + size * 1.5)
                };
                shapes.push(shape);
                poses.push(Pose::new(origin + unit(bearing) * centre_m, rng.random_range(0.0..6.3)));
            }
            let index = ObstacleIndex::new(shapes, poses);
            let heading: f32 = rng.random_range(-7.0..7.0);
            let view = InView::new(&index, origin, s.range_m);
            let mut points = scan(&view, heading, &s, &mut rng);
            points.extend(watch_scan(&view, heading, &s, &mut rng).into_iter().flatten());
            for p in points {
                let want = index.cast_ray_brute_force(origin, unit(heading + p.bearing_rad), s.range_m).map(|(t, _)| t);
                assert_eq!(p.range_m, want, "at {origin} bearing {}", heading + p.bearing_rad);
                edge_hits += usize::from(p.range_m.is_some_and(|r| r > s.range_m - 0.01));
            }
        }
        assert!(edge_hits > 10, "only {edge_hits} hits at the edge of range");
    }

    #[test]
    fn a_range_jump_splits_a_cluster() {
        let pts = [
            ScanPoint { bearing_rad: 0.0, range_m: Some(10.0) },
            ScanPoint { bearing_rad: 0.01, range_m: Some(10.0) },
            ScanPoint { bearing_rad: 0.02, range_m: Some(30.0) },
            ScanPoint { bearing_rad: 0.03, range_m: None },
            ScanPoint { bearing_rad: 0.04, range_m: Some(30.0) },
        ];
        let c = cluster_points(&pts, 2.0, 100.0);
        assert_eq!(c.len(), 3);
        assert_eq!(c[0].rays, 0..2);
        // The first cluster starts at the crop's first ray; the second is bordered by nearer hits
        // on its right, and the last ends at the crop's last ray.
        assert!(c[0].detection.right_clipped && !c[0].detection.left_clipped);
        assert!(c[1].detection.right_clipped);
        assert!(c[2].detection.left_clipped);
    }

    #[test]
    fn range_noise_has_the_configured_spread() {
        let index = ObstacleIndex::new(vec![SharedShape::cuboid(1.0, 50.0)], vec![Pose::new(Vec2::new(41.0, 0.0), 0.0)]);
        let mut s = sensor();
        s.noise_sigma_m = 0.03;
        s.fov_half_rad = 0.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let errs: Vec<f32> =
            (0..4000).map(|_| scan(&InView::new(&index, Vec2::ZERO, s.range_m), 0.0, &s, &mut rng)[0].range_m.unwrap() - 40.0).collect();
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f32>() / errs.len() as f32).sqrt();
        assert!(mean.abs() < 0.003, "mean {mean}");
        assert!((sd - 0.03).abs() < 0.002, "sd {sd}");
    }
}

#[cfg(test)]
mod cone_tests {
    use super::*;

    /// [`rays_in_cone`] before turns outside the rays were skipped: all four turns worked out.
    fn every_turn(centre: f32, half: f32, heading: f32, resolution: f32, (first, last): (i32, i32)) -> Vec<i32> {
        let offset = wrap_angle(centre - heading);
        let mut next = first;
        (-1..=2)
            .flat_map(move |turn| {
                let k_centre = (offset + turn as f32 * std::f32::consts::TAU) / resolution;
                let from = ((k_centre - half / resolution).floor() as i32 - 1).max(first).max(next);
                let to = ((k_centre + half / resolution).ceil() as i32 + 1).min(last);
                next = next.max(to + 1);
                from..=to
            })
            .collect()
    }

    proptest::proptest! {
        /// Skipping the turns outside the rays gives the rays of every turn, in order: sweeps
        /// from 3 to 720 rays, crops and watch arcs (which run past half a turn), any cone.
        #[test]
        fn skipped_turns_give_the_same_rays(
            rays in 3u32..720,
            centre in -7.0f32..7.0,
            half in 0.0f32..1.6,
            heading in -7.0f32..7.0,
            ends in (-400i32..400, 0i32..800),
        ) {
            let resolution = std::f32::consts::TAU / rays as f32;
            let (first, last) = (ends.0, ends.0 + ends.1);
            let got: Vec<i32> = rays_in_cone(centre, half, heading, resolution, (first, last)).collect();
            proptest::prop_assert_eq!(got, every_turn(centre, half, heading, resolution, (first, last)));
        }
    }
}
