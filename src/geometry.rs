//! Small planar geometry shared by the stages: angles, segment distances, convex hulls.
//!
//! Everything is `f32` in metres and radians because parry2d 0.31 (and so the obstacle
//! shapes) is `f32`; energy and time ledgers are integer ticks or `f64` elsewhere.

use glam::Vec2;

/// Wraps an angle to (−π, π], radians.
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    // `a % τ` is `a` itself (fmod is exact) when |a| < τ, which is nearly always: skip it.
    let mut w = if a.abs() < two_pi { a } else { a % two_pi };
    if w > std::f32::consts::PI {
        w -= two_pi;
    } else if w <= -std::f32::consts::PI {
        w += two_pi;
    }
    w
}

/// Unit vector at `angle` radians from +x, counter-clockwise.
pub fn unit(angle: f32) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

/// Rotates `v` by `angle` radians counter-clockwise.
pub fn rotate(v: Vec2, angle: f32) -> Vec2 {
    Rotation::new(angle).apply(v)
}

/// A counter-clockwise rotation by one angle, its sine and cosine worked out once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    sin: f32,
    cos: f32,
}

impl Rotation {
    /// A rotation by `angle`, rad.
    pub fn new(angle: f32) -> Self {
        let (sin, cos) = angle.sin_cos();
        Self { sin, cos }
    }

    /// `v` rotated, exactly as [`rotate`] gives it.
    pub fn apply(&self, v: Vec2) -> Vec2 {
        Vec2::new(self.cos * v.x - self.sin * v.y, self.sin * v.x + self.cos * v.y)
    }
}

/// Whether a point leaving `from` at `velocity` (m/s) is still heading for `at` and passes
/// within `radius_m` of it (the ray, not the line: once past, no).
pub fn heads_within(from: Vec2, velocity: Vec2, at: Vec2, radius_m: f32) -> bool {
    let r = at - from;
    let v2 = velocity.length_squared();
    v2 > 1e-9 && r.dot(velocity) > 0.0 && r.perp_dot(velocity).abs() < radius_m * v2.sqrt()
}

/// Distance from point `p` to segment `[a, b]`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * t)
}

fn cross(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

/// True if the closed segments `[a, b]` and `[c, d]` intersect.
pub fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let d1 = cross(d - c, a - c);
    let d2 = cross(d - c, b - c);
    let d3 = cross(b - a, c - a);
    let d4 = cross(b - a, d - a);
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// Distance between segments `[a, b]` and `[c, d]` (0 when they cross).
pub fn segment_segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f32 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d).min(point_segment_distance(b, c, d)).min(point_segment_distance(c, a, b)).min(point_segment_distance(d, a, b))
}

/// Points a hull is worked out from on the stack (more go through the heap): mapped hulls
/// (12 vertices) merged with one detection's 5 points fit.
const STACK_HULL_POINTS: usize = 32;

/// Convex hull (counter-clockwise, no repeated first point) by Andrew's monotone chain.
/// Deterministic for a given input order; degenerate input gives 1 or 2 points.
pub fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    if points.len() <= STACK_HULL_POINTS {
        let mut sorted = [(0u64, Vec2::ZERO); STACK_HULL_POINTS];
        let mut hull = [Vec2::ZERO; 2 * STACK_HULL_POINTS];
        hull_in(points, &mut sorted[..points.len()], &mut hull).to_vec()
    } else {
        let mut sorted = vec![(0u64, Vec2::ZERO); points.len()];
        let mut hull = vec![Vec2::ZERO; 2 * points.len()];
        hull_in(points, &mut sorted, &mut hull).to_vec()
    }
}

/// [`convex_hull`] in the caller's room: `sorted` holds one entry per point, `hull` two. The
/// points are sorted by x then y in `f32::total_cmp`'s order (points equal in it are the same
/// bits, so an unstable sort gives the same list), points within 1e-4 m of the one before
/// dropped, and the two halves of the chain laid into `hull`.
fn hull_in<'h>(points: &[Vec2], sorted: &mut [(u64, Vec2)], hull: &'h mut [Vec2]) -> &'h [Vec2] {
    for (entry, &p) in sorted.iter_mut().zip(points) {
        *entry = ((u64::from(total_order_key(p.x)) << 32) | u64::from(total_order_key(p.y)), p);
    }
    sorted.sort_unstable_by_key(|&(key, _)| key);
    let mut kept = 0;
    for i in 0..sorted.len() {
        if kept == 0 || sorted[i].1.distance_squared(sorted[kept - 1].1) >= 1e-8 {
            sorted[kept] = sorted[i];
            kept += 1;
        }
    }
    let pts = &sorted[..kept];
    if kept < 3 {
        for (slot, &(_, p)) in hull.iter_mut().zip(pts) {
            *slot = p;
        }
        return &hull[..kept];
    }
    let mut len = 0;
    for pass in 0..2 {
        // Each point turning left of the last two kept; the half's last point starts the other.
        let start = len;
        for k in 0..kept {
            let p = pts[if pass == 0 { k } else { kept - 1 - k }].1;
            while len >= start + 2 && cross(hull[len - 1] - hull[len - 2], p - hull[len - 2]) <= 0.0 {
                len -= 1;
            }
            hull[len] = p;
            len += 1;
        }
        len -= 1;
    }
    if len < 3 {
        // All points collinear: keep the two extremes.
        hull[0] = pts[0].1;
        hull[1] = pts[kept - 1].1;
        return &hull[..2];
    }
    &hull[..len]
}

/// `v`'s place in [`f32::total_cmp`]'s order, as an unsigned integer (the same transform of the
/// bits, offset so that the integers compare as the floats do).
fn total_order_key(v: f32) -> u32 {
    let bits = v.to_bits() as i32;
    let ordered = bits ^ ((((bits >> 31) as u32) >> 1) as i32);
    (ordered as u32) ^ 0x8000_0000
}

/// True if `p` lies inside the counter-clockwise convex polygon `poly` (3+ vertices).
pub fn convex_contains(poly: &[Vec2], p: Vec2) -> bool {
    if poly.len() < 3 {
        return false;
    }
    (0..poly.len()).all(|i| cross(poly[(i + 1) % poly.len()] - poly[i], p - poly[i]) >= 0.0)
}

/// Edges of a hull as point pairs; a 1-point hull is a zero-length edge, a 2-point hull one edge.
pub fn hull_edges(poly: &[Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
    let n = poly.len();
    let count = match n {
        0 => 0,
        1 | 2 => 1,
        _ => n,
    };
    (0..count).map(move |i| (poly[i], poly[(i + 1) % n]))
}

/// The point of a convex hull's boundary nearest `p` (`None` for an empty hull).
pub fn nearest_on_hull(p: Vec2, poly: &[Vec2]) -> Option<Vec2> {
    hull_edges(poly)
        .map(|(a, b)| {
            let ab = b - a;
            let t = if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
            a + ab * t
        })
        .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
}

/// Distance from point `p` to a convex hull (0 inside).
pub fn point_hull_distance(p: Vec2, poly: &[Vec2]) -> f32 {
    if convex_contains(poly, p) {
        return 0.0;
    }
    hull_edges(poly).map(|(a, b)| point_segment_distance(p, a, b)).fold(f32::INFINITY, f32::min)
}

/// Whether `p` is within `limit` (m, at least 0) of a convex hull: `point_hull_distance(p, poly)
/// <= limit`, decided at the first edge that is close enough (the minimum is within the limit
/// exactly when one of the distances it is taken over is).
pub fn point_within_hull(p: Vec2, poly: &[Vec2], limit: f32) -> bool {
    convex_contains(poly, p) || hull_edges(poly).any(|(a, b)| point_segment_distance(p, a, b) <= limit)
}

/// Distance from segment `[a, b]` to a convex hull (0 if it touches or enters it).
pub fn segment_hull_distance(a: Vec2, b: Vec2, poly: &[Vec2]) -> f32 {
    if convex_contains(poly, a) || convex_contains(poly, b) {
        return 0.0;
    }
    hull_edges(poly).map(|(c, d)| segment_segment_distance(a, b, c, d)).fold(f32::INFINITY, f32::min)
}

/// Distance from `p` to the axis-aligned box with corners `lo` and `hi` (0 inside it), m.
pub fn box_point_distance(lo: Vec2, hi: Vec2, p: Vec2) -> f32 {
    (lo - p).max(p - hi).max(Vec2::ZERO).length()
}

/// Distance between the axis-aligned bounding boxes of two point sets: a lower bound of the
/// distance between their hulls, m.
pub fn bounds_distance(p: &[Vec2], q: &[Vec2]) -> f32 {
    let bounds = |s: &[Vec2]| s.iter().fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let ((plo, phi), (qlo, qhi)) = (bounds(p), bounds(q));
    let gap = (qlo - phi).max(plo - qhi).max(Vec2::ZERO);
    gap.length()
}

/// Whether two convex hulls are within `limit` (m, at least 0) of each other: bounding boxes
/// first, then `hull_hull_distance(p, q) <= limit`, decided at the first pair of edges that is
/// close enough.
pub fn hulls_within(p: &[Vec2], q: &[Vec2], limit: f32) -> bool {
    if bounds_distance(p, q) > limit {
        return false;
    }
    if p.iter().any(|&v| convex_contains(q, v)) || q.iter().any(|&v| convex_contains(p, v)) {
        return true;
    }
    hull_edges(p).any(|(a, b)| hull_edges(q).any(|(c, d)| segment_segment_distance(a, b, c, d) <= limit))
}

/// Distance between two convex hulls (0 if they overlap).
pub fn hull_hull_distance(p: &[Vec2], q: &[Vec2]) -> f32 {
    if p.iter().any(|&v| convex_contains(q, v)) || q.iter().any(|&v| convex_contains(p, v)) {
        return 0.0;
    }
    let mut best = f32::INFINITY;
    for (a, b) in hull_edges(p) {
        for (c, d) in hull_edges(q) {
            best = best.min(segment_segment_distance(a, b, c, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_order_keys_compare_as_total_cmp() {
        let values =
            [f32::NEG_INFINITY, -3.5, -1.0, -f32::MIN_POSITIVE, -0.0, 0.0, f32::MIN_POSITIVE, 1e-30, 2.0, 7.25, f32::INFINITY, f32::NAN, -f32::NAN];
        for a in values {
            for b in values {
                assert_eq!(total_order_key(a).cmp(&total_order_key(b)), a.total_cmp(&b), "{a} against {b}");
            }
        }
    }

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-7);
        assert!((wrap_angle(7.0) - (7.0 - std::f32::consts::TAU)).abs() < 1e-5);
    }

    #[test]
    fn wrap_angle_gives_the_same_bits_as_the_plain_remainder() {
        let reference = |a: f32| {
            let mut w = a % std::f32::consts::TAU;
            if w > std::f32::consts::PI {
                w -= std::f32::consts::TAU;
            } else if w <= -std::f32::consts::PI {
                w += std::f32::consts::TAU;
            }
            w
        };
        let tau = std::f32::consts::TAU;
        let edges = [0.0, -0.0, std::f32::consts::PI, -std::f32::consts::PI, tau, -tau, tau.next_down(), (-tau).next_up(), 1e-30, 1e6, -40.0];
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        let random = (0..100_000).map(|_| rand::RngExt::random_range(&mut rng, -30.0f32..30.0));
        for a in edges.into_iter().chain(random) {
            assert_eq!(wrap_angle(a).to_bits(), reference(a).to_bits(), "{a}");
        }
    }

    #[test]
    fn hull_of_square_with_inner_point_is_the_square() {
        let pts = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(2.0, 2.0), Vec2::new(0.0, 2.0)];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        assert!(convex_contains(&h, Vec2::new(1.0, 1.0)));
        assert!(!convex_contains(&h, Vec2::new(3.0, 1.0)));
        assert!((point_hull_distance(Vec2::new(5.0, 1.0), &h) - 3.0).abs() < 1e-6);
    }

    #[test]
    fn collinear_hull_keeps_extremes() {
        let h = convex_hull(&[Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(2.0, 2.0)]);
        assert_eq!(h, vec![Vec2::new(0.0, 0.0), Vec2::new(2.0, 2.0)]);
        assert!((point_hull_distance(Vec2::new(2.0, 0.0), &h) - 2f32.sqrt()).abs() < 1e-6);
    }

    proptest::proptest! {
        /// The hull is the one Andrew's chain gives over a heap copy sorted by `total_cmp`
        /// (the code before the stack buffer and the integer keys), to the bit: clouds with
        /// repeated and nearly repeated points, on a coarse grid so collinear runs occur.
        #[test]
        fn hull_is_the_reference_chain_to_the_bit(
            cloud in proptest::collection::vec((-20i32..20, -20i32..20, 0u8..4), 0..40),
        ) {
            let points: Vec<Vec2> = cloud.iter().map(|&(x, y, jitter)| Vec2::new(x as f32 * 0.25 + f32::from(jitter) * 3e-5, y as f32 * 0.25)).collect();
            let reference = |points: &[Vec2]| -> Vec<Vec2> {
                let mut pts = points.to_vec();
                pts.sort_by(|p, q| p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)));
                pts.dedup_by(|p, q| p.distance_squared(*q) < 1e-8);
                if pts.len() < 3 {
                    return pts;
                }
                let mut hull: Vec<Vec2> = Vec::new();
                for pass in 0..2 {
                    let start = hull.len();
                    let sweep: Vec<Vec2> = if pass == 0 { pts.clone() } else { pts.iter().rev().copied().collect() };
                    for p in sweep {
                        while hull.len() >= start + 2 && cross(hull[hull.len() - 1] - hull[hull.len() - 2], p - hull[hull.len() - 2]) <= 0.0 {
                            hull.pop();
                        }
                        hull.push(p);
                    }
                    hull.pop();
                }
                if hull.len() < 3 { vec![pts[0], pts[pts.len() - 1]] } else { hull }
            };
            let bits = |h: &[Vec2]| h.iter().map(|v| (v.x.to_bits(), v.y.to_bits())).collect::<Vec<_>>();
            proptest::prop_assert_eq!(bits(&convex_hull(&points)), bits(&reference(&points)));
        }

        /// The early-exit tests decide as the distances they stand for, to the bit: hulls of
        /// 1 to 9 points, limits around each distance itself.
        #[test]
        fn within_tests_decide_as_the_distances(
            a in proptest::collection::vec((-10.0f32..10.0, -10.0f32..10.0), 1..9),
            b in proptest::collection::vec((-10.0f32..10.0, -10.0f32..10.0), 1..9),
            p in (-15.0f32..15.0, -15.0f32..15.0),
            slack in -0.5f32..0.5,
        ) {
            let hull = |v: &[(f32, f32)]| convex_hull(&v.iter().map(|&(x, y)| Vec2::new(x, y)).collect::<Vec<_>>());
            let (ha, hb, p) = (hull(&a), hull(&b), Vec2::new(p.0, p.1));
            let to_point = point_hull_distance(p, &ha);
            for limit in [to_point, (to_point + slack).max(0.0), 0.0, 0.1] {
                proptest::prop_assert_eq!(point_within_hull(p, &ha, limit), to_point <= limit, "point {} limit {}", p, limit);
            }
            let between = hull_hull_distance(&ha, &hb);
            for limit in [between, (between + slack).max(0.0), 0.0, 1.0] {
                let expected = bounds_distance(&ha, &hb) <= limit && between <= limit;
                proptest::prop_assert_eq!(hulls_within(&ha, &hb, limit), expected, "limit {}", limit);
            }
        }
    }

    #[test]
    fn bounding_boxes_bound_the_hull_distance() {
        let a = convex_hull(&[Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(0.0, 2.0)]);
        let b = convex_hull(&[Vec2::new(5.0, 5.0), Vec2::new(7.0, 5.0), Vec2::new(5.0, 7.0)]);
        let exact = hull_hull_distance(&a, &b);
        assert!(bounds_distance(&a, &b) <= exact + 1e-6);
        assert!((bounds_distance(&a, &b) - 3f32.hypot(3.0)).abs() < 1e-5);
        assert!(hulls_within(&a, &b, exact + 0.01) && !hulls_within(&a, &b, exact - 0.01));
    }

    #[test]
    fn segment_distances() {
        let d = segment_segment_distance(Vec2::ZERO, Vec2::new(10.0, 0.0), Vec2::new(5.0, 3.0), Vec2::new(5.0, 8.0));
        assert!((d - 3.0).abs() < 1e-6);
        assert_eq!(segment_segment_distance(Vec2::ZERO, Vec2::new(10.0, 0.0), Vec2::new(5.0, -1.0), Vec2::new(5.0, 1.0)), 0.0);
    }
}
