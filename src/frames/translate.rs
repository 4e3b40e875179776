//! The translation formulas (DESIGN.md §4). A leader at `p_L`, heading `ψ_L`, sees an edge at
//! range `D`, bearing `θ`: `p_E = p_L + D·(cos(ψ_L+θ), sin(ψ_L+θ))`. A follower at `p_F`,
//! heading `ψ_F`, gets `r = R(−ψ_F)(p_E − p_F)`, `D_F = |r|`, `φ_F = atan2(r_y, r_x)`.

use glam::Vec2;

use crate::sensing::{Detection, Edge};

/// An agent's frame, its rotation worked out once for every point it takes in.
#[derive(Debug, Clone, Copy)]
pub struct AgentFrame {
    origin: Vec2,
    sin: f32,
    cos: f32,
}

impl AgentFrame {
    pub fn new(origin: Vec2, heading: f32) -> Self {
        let (sin, cos) = heading.sin_cos();
        Self { origin, sin, cos }
    }

    /// The same heading from another origin (its rotation reused, not worked out again).
    pub fn moved_to(&self, origin: Vec2) -> Self {
        Self { origin, ..*self }
    }

    /// `r = R(−ψ)(p − origin)`: a world point in this frame (x ahead, y to the left), m.
    pub fn local(&self, p: Vec2) -> Vec2 {
        let d = p - self.origin;
        Vec2::new(self.cos * d.x + self.sin * d.y, -self.sin * d.x + self.cos * d.y)
    }

    /// `p = origin + R(ψ) r`: a point of this frame in the world, m.
    pub fn world(&self, r: Vec2) -> Vec2 {
        self.origin + Vec2::new(self.cos * r.x - self.sin * r.y, self.sin * r.x + self.cos * r.y)
    }

    /// `r = R(−ψ)(p − origin)`, `D = |r|`, `φ = atan2(r_y, r_x)` (DESIGN.md §4).
    pub fn edge(&self, p: Vec2) -> Edge {
        polar(self.local(p))
    }

    /// The follower-frame detection (`d_ff`) of a detection whose (right, nearest, left) edges
    /// are at `world`.
    pub fn translate(&self, d: &Detection, world: &[Vec2; 3]) -> TranslatedDetection {
        TranslatedDetection {
            right: self.local(world[0]),
            nearest: self.local(world[1]),
            left: self.local(world[2]),
            track: d.track,
            moving: d.moving,
            right_clipped: d.right_clipped,
            left_clipped: d.left_clipped,
        }
    }
}

/// A point of an agent's frame as range `D = |r|` and bearing `φ = atan2(r_y, r_x)`.
pub fn polar(r: Vec2) -> Edge {
    Edge { range_m: r.length(), bearing_rad: r.y.atan2(r.x) }
}

/// A world point as an edge (range, bearing) from `origin` at `heading`.
pub fn world_to_edge(origin: Vec2, heading: f32, point: Vec2) -> Edge {
    AgentFrame::new(origin, heading).edge(point)
}

/// The leader's edge as the follower computes it (paper `D_1L`, `φ_F1L`, …).
pub fn translate_edge(leader: Vec2, leader_heading: f32, edge: Edge, follower: Vec2, follower_heading: f32) -> Edge {
    world_to_edge(follower, follower_heading, edge.to_world(leader, leader_heading))
}

/// A detection in a follower's frame: the paper's `d_ff` for one obstacle. Each edge is the
/// vector `r` (x ahead, y to the left, m); its range `D_F = |r|` and bearing `φ_F` are
/// [`polar`]`(r)`, worked out only where they are read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TranslatedDetection {
    pub right: Vec2,
    pub left: Vec2,
    pub nearest: Vec2,
    /// The leader's track id of the obstacle.
    pub track: u32,
    /// The leader found it moving.
    pub moving: bool,
    /// The leader's edge flags (an edge that is not the obstacle's own).
    pub right_clipped: bool,
    pub left_clipped: bool,
}

/// Translates all three edges of a leader-frame detection into the follower's frame.
pub fn translate_detection(leader: Vec2, leader_heading: f32, d: &Detection, follower: Vec2, follower_heading: f32) -> TranslatedDetection {
    let world = [d.right, d.nearest, d.left].map(|e| e.to_world(leader, leader_heading));
    AgentFrame::new(follower, follower_heading).translate(d, &world)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_triangle() {
        // Leader at the origin heading north (+y) sees an edge 10 m dead ahead: (0, 10).
        // A follower at (10, 0) heading west (π): the edge is 10√2 away, 45° to its right.
        let leader_heading = std::f32::consts::FRAC_PI_2;
        let edge = Edge { range_m: 10.0, bearing_rad: 0.0 };
        let f = translate_edge(Vec2::ZERO, leader_heading, edge, Vec2::new(10.0, 0.0), std::f32::consts::PI);
        assert!((f.range_m - 200f32.sqrt()).abs() < 1e-4, "{f:?}");
        assert!((f.bearing_rad - (-std::f32::consts::FRAC_PI_4)).abs() < 1e-5, "{f:?}");
    }

    #[test]
    fn three_four_five_triangle_from_a_v_slot() {
        // Leader at (0, 0) heading +x sees an edge at 5 m, bearing atan2(4, 3): the point (3, 4).
        // A follower 3 m behind on the left at (-3, 4), same heading, sees it 6 m dead ahead.
        let edge = Edge { range_m: 5.0, bearing_rad: 4f32.atan2(3.0) };
        let f = translate_edge(Vec2::ZERO, 0.0, edge, Vec2::new(-3.0, 4.0), 0.0);
        assert!((f.range_m - 6.0).abs() < 1e-5 && f.bearing_rad.abs() < 1e-5, "{f:?}");
        // And back: the follower's edge names the same world point.
        assert!(f.to_world(Vec2::new(-3.0, 4.0), 0.0).distance(Vec2::new(3.0, 4.0)) < 1e-5);
    }
}
