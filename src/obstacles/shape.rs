//! Obstacle shapes: the scenario's `ShapeSpec` (defined here, re-exported by `scenario`) and the
//! parry2d shape it makes. Depends on nothing else in the crate.

use glam::Vec2;
use parry2d::shape::SharedShape;
use serde::{Deserialize, Serialize};

/// Obstacle geometry, in the obstacle's own frame, m.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
pub enum ShapeSpec {
    /// A disc about the obstacle's origin.
    Circle {
        /// Radius, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        radius_m: f32,
    },
    /// A rectangle centred on the obstacle's origin, turned by its heading.
    Rectangle {
        /// Extent along the obstacle's own x, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        width_m: f32,
        /// Extent along the obstacle's own y, m.
        #[schemars(extend("exclusiveMinimum" = 0))]
        height_m: f32,
    },
    /// Convex polygon; vertices relative to the obstacle's pose.
    Polygon {
        /// Three or more vertices of a convex polygon, in order.
        points: Vec<Point>,
    },
}

/// A point in the plane, m.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Along x, m.
    pub x: f32,
    /// Along y, m.
    pub y: f32,
}

/// The parry2d shape of a scenario shape (polygon vertices must be convex; checked by validation).
pub fn build_shape(spec: &ShapeSpec) -> Option<SharedShape> {
    match spec {
        ShapeSpec::Circle { radius_m } => Some(SharedShape::ball(*radius_m)),
        ShapeSpec::Rectangle { width_m, height_m } => Some(SharedShape::cuboid(width_m / 2.0, height_m / 2.0)),
        ShapeSpec::Polygon { points } => SharedShape::convex_polyline(points.iter().map(|p| Vec2::new(p.x, p.y)).collect()),
    }
}
