//! Algorithm 6, lines 3–5: from an obstacle's estimated motion, is it a threat, and how far is
//! the impact? Closest point of approach in 2D (DESIGN.md §4): `r = p_obs − p_F`,
//! `w = v_obs − v_F`, `t* = −(r·w)/|w|²`, `d* = |r + w t*|`. A threat if `t* > 0` and
//! `d* < safe_dist + obstacle radius`; the distance to impact is `D_imp = |v_F|·t*`
//! (or `|r|` when the follower is hovering).

use glam::Vec2;

/// A predicted close approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threat {
    /// Time to the closest approach, s.
    pub t_star_s: f32,
    /// Distance at the closest approach, m.
    pub d_star_m: f32,
    /// Distance the follower flies before it (`D_imp`), m.
    pub d_imp_m: f32,
}

/// The closest approach of an obstacle at `p_obs` moving at `v_obs` to a follower at `p_f`
/// moving at `v_f`, if it is a threat.
pub fn threat(p_f: Vec2, v_f: Vec2, p_obs: Vec2, v_obs: Vec2, obstacle_radius_m: f32, safe_distance_m: f32) -> Option<Threat> {
    let r = p_obs - p_f;
    let w = v_obs - v_f;
    let w2 = w.length_squared();
    if w2 < 1e-9 {
        return None;
    }
    let t_star = -r.dot(w) / w2;
    let d_star = (r + w * t_star).length();
    if t_star <= 0.0 || d_star >= safe_distance_m + obstacle_radius_m {
        return None;
    }
    let speed = v_f.length();
    let d_imp = if speed > 0.05 { speed * t_star } else { r.length() };
    Some(Threat { t_star_s: t_star, d_star_m: d_star, d_imp_m: d_imp })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_obstacle_is_a_threat_with_its_impact_distance() {
        // Follower east at 1.5 m/s; obstacle 50 m ahead, 3 m off the path, west at 1 m/s.
        let t = threat(Vec2::ZERO, Vec2::new(1.5, 0.0), Vec2::new(50.0, 3.0), Vec2::new(-1.0, 0.0), 4.0, 10.0).unwrap();
        assert!((t.t_star_s - 20.0).abs() < 1e-4);
        assert!((t.d_star_m - 3.0).abs() < 1e-4);
        assert!((t.d_imp_m - 30.0).abs() < 1e-3);
    }

    #[test]
    fn receding_or_distant_paths_are_not_threats() {
        // Moving away faster than the follower.
        assert_eq!(threat(Vec2::ZERO, Vec2::new(1.5, 0.0), Vec2::new(50.0, 0.0), Vec2::new(3.0, 0.0), 4.0, 10.0), None);
        // Passing 20 m abeam: beyond safe_dist + radius.
        assert_eq!(threat(Vec2::ZERO, Vec2::new(1.5, 0.0), Vec2::new(50.0, 20.0), Vec2::new(-1.0, 0.0), 4.0, 10.0), None);
        // Already past the closest approach.
        assert_eq!(threat(Vec2::ZERO, Vec2::new(1.5, 0.0), Vec2::new(-10.0, 2.0), Vec2::new(-1.0, 0.0), 4.0, 10.0), None);
    }
}
