//! Moving a whole mission in the plane, for experiments that need more room than the file gives.

use super::Scenario;

impl Scenario {
    /// Widens the arena by `dx_m` (m, ≥ 0) on its west side: every position in the world (swarm
    /// starts, destinations, routes, obstacles and their paths) moves east by `dx_m`, so the mission is
    /// the same relative to the swarm.
    pub fn widen_west(&mut self, dx_m: f32) {
        self.arena.width_m += dx_m;
        self.swarm.start.x += dx_m;
        for w in &mut self.destination {
            w.x += dx_m;
        }
        for p in &mut self.route {
            p.x += dx_m;
        }
        for more in &mut self.more_swarms {
            more.start.x += dx_m;
            for w in more.destination.iter_mut().flatten() {
                w.x += dx_m;
            }
        }
        for o in &mut self.obstacles {
            o.at.x += dx_m;
            for w in &mut o.path {
                w.x += dx_m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn widening_west_moves_everything_by_the_same_amount() {
        let mut s = crate::scenario::load_bundled("paper/dynamic_s3", &crate::scenario::Assets::Bundled).unwrap().scenario;
        let before = s.clone();
        s.widen_west(40.0);
        assert_eq!(s.arena.width_m, before.arena.width_m + 40.0);
        assert_eq!(s.swarm.start.x, before.swarm.start.x + 40.0);
        assert_eq!(s.destination[0].x, before.destination[0].x + 40.0);
        for (a, b) in s.obstacles.iter().zip(&before.obstacles) {
            assert_eq!((a.at.x, a.at.y), (b.at.x + 40.0, b.at.y));
            assert!(a.path.iter().zip(&b.path).all(|(p, q)| p.x == q.x + 40.0 && p.y == q.y && p.t_s == q.t_s));
        }
        assert!(before.obstacles.iter().any(|o| !o.path.is_empty()), "S3 has movers: the test would not cover paths");
    }
}
