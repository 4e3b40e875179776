//! A follower's estimate of how the obstacles its leader reports are moving, from its own
//! previous translational readings (Algorithm 6, line 3; paper Eq. 1–3 generalised to 2D as the
//! difference of two translated positions one baseline apart).

use glam::Vec2;

/// Translated readings this far apart are differenced, s.
pub const MOTION_BASELINE_S: f64 = 1.0;
/// A track not reported for this long is dropped, s; until then it is dead-reckoned.
pub const MOTION_FORGET_S: f64 = 10.0;

/// One obstacle as the follower follows it, keyed by the leader's track id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionTrack {
    pub track: u32,
    /// Latest position (midpoint of the translated edges), world frame, m.
    pub position: Vec2,
    /// Half the distance between the translated edges, m.
    pub radius: f32,
    pub last_s: f64,
    baseline: (f64, Vec2),
    /// Estimated from two readings a baseline apart, m/s; `None` until then.
    pub velocity: Option<Vec2>,
    /// The leader flagged it moving in its latest report.
    pub moving: bool,
}

/// All obstacles a follower follows. Written by `translate_detections` (Translate).
///
/// Copy-on-write ([`super::Shared`]): followers that heard the same share one copy.
pub type ObstacleMotion = super::Shared<MotionState>;

/// The tracks of one [`ObstacleMotion`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotionState {
    pub tracks: Vec<MotionTrack>,
}

impl MotionTrack {
    /// Not reported for `MOTION_FORGET_S` at `t_s`.
    fn is_stale(&self, t_s: f64) -> bool {
        t_s - self.last_s > MOTION_FORGET_S
    }

    /// Where the obstacle is at `t_s`, dead-reckoned from its last report, m.
    pub fn predicted(&self, t_s: f64) -> Vec2 {
        self.position + self.velocity.unwrap_or_default() * (t_s - self.last_s) as f32
    }
}

impl MotionState {
    /// Records one translated reading of `track`.
    pub fn record(&mut self, track: u32, position: Vec2, radius: f32, moving: bool, t_s: f64) {
        match self.tracks.iter_mut().find(|m| m.track == track) {
            Some(m) => {
                let (t0, p0) = m.baseline;
                if t_s - t0 >= MOTION_BASELINE_S - 1e-9 {
                    m.velocity = Some((position - p0) / (t_s - t0) as f32);
                    m.baseline = (t_s, position);
                }
                m.position = position;
                m.radius = radius;
                m.last_s = t_s;
                m.moving = moving;
            }
            None => self.tracks.push(MotionTrack { track, position, radius, last_s: t_s, baseline: (t_s, position), velocity: None, moving }),
        }
    }

    /// Drops tracks not reported for `MOTION_FORGET_S`.
    pub fn forget_stale(&mut self, t_s: f64) {
        self.tracks.retain(|m| !m.is_stale(t_s));
    }

    /// Whether [`Self::forget_stale`] at `t_s` would drop anything.
    pub fn has_stale(&self, t_s: f64) -> bool {
        self.tracks.iter().any(|m| m.is_stale(t_s))
    }

    /// The estimated velocity of a moving track, if known.
    pub fn moving_velocity(&self, track: u32) -> Option<Vec2> {
        self.tracks.iter().find(|m| m.track == track && m.moving).and_then(|m| m.velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_comes_from_readings_a_baseline_apart() {
        let mut m = ObstacleMotion::default();
        for k in 0..=15 {
            let t = k as f64 * 0.1;
            m.record(3, Vec2::new(100.0 - 1.5 * t as f32, 20.0), 4.0, true, t);
        }
        let v = m.moving_velocity(3).unwrap();
        assert!((v.x + 1.5).abs() < 1e-3 && v.y.abs() < 1e-3, "{v}");
        m.forget_stale(20.0);
        assert!(m.tracks.is_empty());
    }
}
