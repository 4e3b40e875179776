//! When a rotating leadership hands the role over (the scenario's `leadership`), as a pure
//! rule of the leader's and the best follower's battery left; the handshake that follows is
//! `handover.rs`.

use crate::scenario::Leadership;

/// What a rule keeps between handovers. `floor_pct`: `RotateBelow`'s current floor (it starts
/// at the rule's per cent and drops by `100 − pct` whenever no follower stands above it, so the
/// role goes round the swarm band after band); `since_s`: the last handover (or the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    pub floor_pct: f64,
    pub since_s: f64,
}

impl Rotation {
    pub fn new(rule: Leadership) -> Self {
        Self { floor_pct: if let Leadership::RotateBelow(pct) = rule { pct } else { 0.0 }, since_s: 0.0 }
    }
}

/// Whether the leader, with `leader_pct` of its battery left, hands over now to the follower
/// with the most left (`best_pct`) under `rule`, at `t_s`:
/// - `Fixed`: never;
/// - `RotateBelow(pct)`: the leader is below the floor and the follower above it;
/// - `RotateEvery(s)`: `s` since the last handover, to a follower with more left;
/// - `RotateBelowRelative(pct)`: the follower has more than `pct` points more left.
pub fn due(rule: Leadership, rotation: &mut Rotation, leader_pct: f64, best_pct: f64, t_s: f64) -> bool {
    match rule {
        Leadership::Fixed => false,
        Leadership::RotateBelow(pct) => {
            let step = 100.0 - pct;
            while best_pct <= rotation.floor_pct && rotation.floor_pct > 0.0 {
                rotation.floor_pct -= step;
            }
            leader_pct < rotation.floor_pct && best_pct > rotation.floor_pct
        }
        Leadership::RotateEvery(every_s) => t_s - rotation.since_s >= every_s - 1e-9 && best_pct > leader_pct,
        Leadership::RotateBelowRelative(pct) => best_pct - leader_pct > pct,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotate_below_hands_over_band_after_band() {
        let rule = Leadership::RotateBelow(80.0);
        let mut r = Rotation::new(rule);
        assert!(!due(rule, &mut r, 85.0, 99.0, 10.0), "above the floor");
        assert!(due(rule, &mut r, 79.9, 99.0, 20.0));
        // Everyone is below 80: the floor drops to 60, and the leader leads on until below it.
        assert!(!due(rule, &mut r, 79.0, 79.5, 30.0));
        assert!((r.floor_pct - 60.0).abs() < 1e-9);
        assert!(due(rule, &mut r, 59.9, 79.0, 40.0));
        assert!(!due(rule, &mut r, 10.0, 10.0, 50.0), "nobody has more to give");
    }

    #[test]
    fn rotate_every_waits_its_time_and_for_a_fuller_follower() {
        let rule = Leadership::RotateEvery(60.0);
        let mut r = Rotation::new(rule);
        assert!(!due(rule, &mut r, 90.0, 95.0, 59.0));
        assert!(due(rule, &mut r, 90.0, 95.0, 60.0));
        assert!(!due(rule, &mut r, 95.0, 90.0, 61.0), "the follower has less");
        r.since_s = 60.0;
        assert!(!due(rule, &mut r, 80.0, 95.0, 100.0));
    }

    #[test]
    fn rotate_below_relative_compares_with_the_best_follower() {
        let rule = Leadership::RotateBelowRelative(10.0);
        let mut r = Rotation::new(rule);
        assert!(!due(rule, &mut r, 85.0, 95.0, 1.0));
        assert!(due(rule, &mut r, 84.9, 95.0, 1.0));
        assert!(!due(Leadership::Fixed, &mut r, 1.0, 100.0, 1.0));
    }
}
