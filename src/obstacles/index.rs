//! The obstacle index: every obstacle's AABB with a parry2d `Bvh` over them, rebuilt when
//! obstacles move.

use bevy_ecs::prelude::*;
use glam::Vec2;
use parry2d::bounding_volume::{Aabb, BoundingVolume};
use parry2d::math::Pose;
use parry2d::partitioning::{Bvh, BvhBuildStrategy};
use parry2d::query::Ray;
use parry2d::shape::SharedShape;

/// Every obstacle's shape, pose and AABB, in `ObstacleId` order, with a `Bvh` over the AABBs.
/// Written by `rebuild_obstacle_index` (Script); read by sensing and accounting.
#[derive(Resource, Default)]
pub struct ObstacleIndex {
    pub shapes: Vec<SharedShape>,
    pub poses: Vec<Pose>,
    /// Each obstacle's AABB at its pose (the `Bvh`'s leaves).
    pub aabbs: Vec<Aabb>,
    pub bvh: Bvh,
}

/// Up to this many obstacles, the ones whose AABB meets a query are found by testing every AABB
/// (a few comparisons each) rather than through the `Bvh`: with the paper's three, `in_reach`
/// went from 216 to 139 instructions a call and `clearance` from 113 to 96 (callgrind at 10^4
/// always-on, benches/README.md).
pub const FEW_OBSTACLES: usize = 16;

/// What a scan from one place can hit ([`ObstacleIndex::in_reach`]).
#[derive(Debug, Clone, PartialEq)]
pub enum InReach {
    /// Each obstacle in reach with its bearing cone, (centre bearing rad, half-width rad,
    /// obstacle index).
    Cones(Vec<(f32, f32, u32)>),
    /// The origin is inside an obstacle's bounding circle: every obstacle in reach, by index.
    Around(Vec<u32>),
}

/// Relative (and absolute, m) room by which an AABB must lie beyond a scan's range to get no
/// cone: far more than the round-off of the distance to it or of a ray's time of impact.
const BEYOND_RANGE_MARGIN: f32 = 1e-3;

impl ObstacleIndex {
    /// Builds the index from shapes and poses (leaf `i` is obstacle `i`).
    pub fn new(shapes: Vec<SharedShape>, poses: Vec<Pose>) -> Self {
        let aabbs: Vec<Aabb> = shapes.iter().zip(&poses).map(|(s, p)| s.compute_aabb(p)).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &aabbs);
        Self { shapes, poses, aabbs, bvh }
    }

    /// The obstacles whose AABB meets `query` (touching counts, as in the `Bvh`), each AABB
    /// tested in turn, in index order: how `in_reach` and `clearance` find them among up to
    /// [`FEW_OBSTACLES`] (beyond, the `Bvh` does, in its order). Both take a minimum over them,
    /// which the order does not change.
    fn few_meeting<'a>(&'a self, query: &'a Aabb) -> impl Iterator<Item = u32> + 'a {
        self.aabbs.iter().enumerate().filter(|(_, a)| a.intersects(query)).map(|(i, _)| i as u32)
    }

    /// What a ray from `origin` can hit within `range_m`, for a scan to cast each ray only at
    /// those: every obstacle whose AABB lies within range (in no set order), each with the world
    /// bearings (rad) a ray must point near to hit it, (centre bearing, half-width, obstacle
    /// index): the cone around its AABB's bounding circle widened by 1 mrad. A ray outside an
    /// obstacle's cone misses it. When `origin` is inside one of those circles (any ray may hit
    /// it), the obstacles in reach without cones ([`InReach::Around`]).
    pub fn in_reach(&self, origin: Vec2, range_m: f32) -> InReach {
        self.in_reach_in(origin, range_m, InReach::Cones(Vec::new()))
    }

    /// [`Self::in_reach`] in the room of an earlier answer, `room` (its list is reused).
    pub fn in_reach_in(&self, origin: Vec2, range_m: f32, room: InReach) -> InReach {
        let cones = match room {
            InReach::Cones(mut cones) => {
                cones.clear();
                cones
            }
            InReach::Around(_) => Vec::new(),
        };
        if self.shapes.is_empty() {
            return InReach::Cones(cones);
        }
        let reach = Aabb::new(origin - Vec2::splat(range_m), origin + Vec2::splat(range_m));
        if self.aabbs.len() <= FEW_OBSTACLES {
            self.cones_of(|| self.few_meeting(&reach), origin, range_m, cones)
        } else {
            self.cones_of(|| self.bvh.intersect_aabb(&reach), origin, range_m, cones)
        }
    }

    /// [`Self::in_reach_in`] over the obstacles whose AABB meets the square of reach, which
    /// `leaves()` lists, into `cones`. An AABB in the square's corners, farther than `range_m`
    /// (with `BEYOND_RANGE_MARGIN` to spare for round-off), holds no point a ray reaches within
    /// range: it gets no cone.
    fn cones_of<I: Iterator<Item = u32>>(&self, leaves: impl Fn() -> I, origin: Vec2, range_m: f32, mut cones: Vec<(f32, f32, u32)>) -> InReach {
        let beyond_m = range_m * (1.0 + BEYOND_RANGE_MARGIN) + BEYOND_RANGE_MARGIN;
        for leaf in leaves() {
            let aabb = &self.aabbs[leaf as usize];
            let to_centre = aabb.center() - origin;
            let (distance, radius) = (to_centre.length(), aabb.half_extents().length() * (1.0 + 1e-5) + 1e-4);
            if distance <= radius {
                // Rare: listed again rather than listed on every scan.
                return InReach::Around(leaves().collect());
            }
            if crate::geometry::box_point_distance(aabb.mins, aabb.maxs, origin) > beyond_m {
                continue;
            }
            cones.push((to_centre.y.atan2(to_centre.x), (radius / distance).asin() + 1e-3, leaf));
        }
        InReach::Cones(cones)
    }

    /// Where a ray from `origin` along unit `dir` first hits obstacle `i` within `max_range_m`, m
    /// (parry's exact cast at the shape; no bounding-box test before it, whose slab test can
    /// miss a ray that grazes a shape).
    pub fn cast_ray_at(&self, i: u32, origin: Vec2, dir: Vec2, max_range_m: f32) -> Option<f32> {
        let i = i as usize;
        self.shapes[i].cast_ray(&self.poses[i], &Ray::new(origin, dir), max_range_m, true)
    }

    /// The first hit of a ray at every obstacle, (range m, obstacle index): the reference a
    /// scan's rays are tested against.
    pub fn cast_ray_brute_force(&self, origin: Vec2, dir: Vec2, max_range_m: f32) -> Option<(f32, u32)> {
        let ray = Ray::new(origin, dir);
        let mut best: Option<(f32, u32)> = None;
        for (i, (s, p)) in self.shapes.iter().zip(&self.poses).enumerate() {
            if let Some(t) = s.cast_ray(p, &ray, max_range_m, true)
                && best.is_none_or(|(b, _)| t < b)
            {
                best = Some((t, i as u32));
            }
        }
        best
    }

    /// Distance from `point` to the nearest obstacle surface (0 inside), searching at most
    /// `max_distance_m`; `None` if nothing is that close.
    pub fn clearance(&self, point: Vec2, max_distance_m: f32) -> Option<f32> {
        if self.shapes.is_empty() {
            return None;
        }
        let probe = Aabb::new(point - Vec2::splat(max_distance_m), point + Vec2::splat(max_distance_m));
        let nearest = |leaves: &mut dyn Iterator<Item = u32>| {
            leaves
                .map(|leaf| {
                    let i = leaf as usize;
                    self.shapes[i].distance_to_point(&self.poses[i], point, true)
                })
                .filter(|d| *d <= max_distance_m)
                .min_by(f32::total_cmp)
        };
        if self.aabbs.len() <= FEW_OBSTACLES { nearest(&mut self.few_meeting(&probe)) } else { nearest(&mut self.bvh.intersect_aabb(&probe)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::{ShapeSpec, build_shape};
    use rand::{RngExt, SeedableRng};

    /// With few obstacles, testing every AABB finds the very obstacles the `Bvh` finds, for
    /// queries around, touching and missing them.
    #[test]
    fn few_obstacles_meet_a_query_as_the_bvh_finds_them() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let shapes: Vec<SharedShape> = (0..FEW_OBSTACLES).map(|k| SharedShape::cuboid(1.0 + k as f32 * 0.3, 2.0)).collect();
        let poses: Vec<Pose> = (0..FEW_OBSTACLES).map(|k| Pose::new(Vec2::new(k as f32 * 7.0, (k % 4) as f32 * 9.0), k as f32 * 0.4)).collect();
        let index = ObstacleIndex::new(shapes, poses);
        let mut met = 0;
        for q in 0..400 {
            let centre = Vec2::new(rng.random_range(-20.0..130.0), rng.random_range(-20.0..50.0));
            let half = Vec2::splat(rng.random_range(0.0..15.0));
            // Every tenth query just touches obstacle q % n's box from its right.
            let query = if q % 10 == 0 {
                let aabb = index.aabbs[q % FEW_OBSTACLES];
                Aabb::new(Vec2::new(aabb.maxs.x, aabb.mins.y), Vec2::new(aabb.maxs.x + 3.0, aabb.maxs.y))
            } else {
                Aabb::new(centre - half, centre + half)
            };
            let mut few: Vec<u32> = index.few_meeting(&query).collect();
            let mut bvh: Vec<u32> = index.bvh.intersect_aabb(&query).collect();
            few.sort_unstable();
            bvh.sort_unstable();
            assert_eq!(few, bvh, "query {query:?}");
            met += few.len();
        }
        assert!(met > 100, "the queries meet obstacles: {met}");
    }

    /// Every obstacle a ray hits within range is among those `in_reach` lists, and where they
    /// have cones, the ray points into its cone: what lets a scan cast each ray only there.
    #[test]
    fn every_obstacle_a_ray_hits_is_in_reach_and_in_its_cone() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
        let mut shapes = Vec::new();
        let mut poses = Vec::new();
        for k in 0..60 {
            let shape = match k % 3 {
                0 => SharedShape::ball(rng.random_range(1.0..8.0)),
                1 => SharedShape::cuboid(rng.random_range(1.0..10.0), rng.random_range(1.0..10.0)),
                _ => build_shape(&ShapeSpec::Polygon {
                    points: vec![
                        crate::obstacles::Point { x: -4.0, y: -3.0 },
                        crate::obstacles::Point { x: 5.0, y: -2.0 },
                        crate::obstacles::Point { x: 1.0, y: 6.0 },
                    ],
                })
                .unwrap(),
            };
            shapes.push(shape);
            poses
                .push(Pose::new(Vec2::new(rng.random_range(0.0..300.0), rng.random_range(0.0..300.0)), rng.random_range(0.0..std::f32::consts::TAU)));
        }
        let index = ObstacleIndex::new(shapes, poses);
        let (mut hits, mut around) = (0, 0);
        for _ in 0..5000 {
            let origin = Vec2::new(rng.random_range(-20.0..320.0), rng.random_range(-20.0..320.0));
            let a: f32 = rng.random_range(0.0..std::f32::consts::TAU);
            let ray = Ray::new(origin, Vec2::new(a.cos(), a.sin()));
            let reach = index.in_reach(origin, 100.0);
            for (i, (shape, pose)) in index.shapes.iter().zip(&index.poses).enumerate() {
                if shape.cast_ray(pose, &ray, 100.0, true).is_none() {
                    continue;
                }
                hits += 1;
                match &reach {
                    InReach::Around(obstacles) => {
                        around += 1;
                        assert!(obstacles.contains(&(i as u32)), "obstacle {i} hit from {origin} but not in reach");
                    }
                    InReach::Cones(cones) => {
                        let &(centre, half, _) = cones.iter().find(|c| c.2 == i as u32).expect("an obstacle hit has a cone");
                        let off = crate::geometry::wrap_angle(a - centre).abs();
                        assert!(off <= half, "obstacle {i} hit from {origin} at {off} rad off its cone's centre, half-width {half}");
                    }
                }
            }
        }
        assert!(hits > 500 && around > 20, "{hits} hits, {around} from inside a bounding circle: too few to test both");
    }

    #[test]
    fn clearance_is_distance_to_the_nearest_surface() {
        let index = ObstacleIndex::new(
            vec![SharedShape::ball(5.0), SharedShape::cuboid(2.0, 2.0)],
            vec![Pose::new(Vec2::ZERO, 0.0), Pose::new(Vec2::new(30.0, 0.0), 0.0)],
        );
        assert!((index.clearance(Vec2::new(10.0, 0.0), 50.0).unwrap() - 5.0).abs() < 1e-5);
        assert!((index.clearance(Vec2::new(25.0, 0.0), 50.0).unwrap() - 3.0).abs() < 1e-5);
        assert_eq!(index.clearance(Vec2::new(200.0, 0.0), 50.0), None);
    }
}
