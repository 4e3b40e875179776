//! The follower's mode decision: the fail-safes every policy keeps (Algorithm 5's self-leader,
//! a failed sensor, a follower taking over the lead) around the run's [`SensingPolicy`], as a
//! pure function of what the follower knows this tick, so it can be tested without a world.
//! `apply_sensing_policy` gathers the view and applies the decision.

use super::Mode;
use crate::policy::{Conscious, FollowerView, Memory, SensingPolicy};

/// What the policy does not decide.
#[derive(Debug, Clone, Copy)]
pub struct FailSafe {
    /// Its leader was heard within the timeout (`Lead_is_Alive`).
    pub link_alive: bool,
    /// Its sensor cannot be turned on now (`SensorFailure`, or the agent is lost).
    pub sensor_failed: bool,
    /// It was offered the lead and is taking over (`handover.rs`): its sensor is on.
    pub taking_over: bool,
}

/// What it decides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub mode: Mode,
    pub sensor_on: bool,
    /// Its memory after the decision (`Dynamic`, quiet timer).
    pub memory: Memory,
}

/// The decision for the follower `view` under `policy`, from its `memory`: a dead link makes
/// it its own leader (sensor on, the policy not asked), otherwise the policy chooses.
pub fn decide(policy: &dyn SensingPolicy, view: &FollowerView<'_>, mut memory: Memory, safe: FailSafe) -> Decision {
    let mode = if !safe.link_alive {
        Mode::SelfLeader
    } else {
        match policy.decide(view, &mut memory) {
            Conscious::High => Mode::HighConscious,
            Conscious::Low => Mode::LowConscious,
        }
    };
    Decision { mode, sensor_on: (mode != Mode::LowConscious || safe.taking_over) && !safe.sensor_failed, memory }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::frames::{ObstacleMap, ObstacleMotion};
    use crate::policy::Policy;

    pub(crate) fn never() -> bool {
        panic!("sensor_busy asked of a follower that is not sensing")
    }

    /// A following follower at t = 10 s with `release_s` = 1 s, busy as `busy` says.
    pub(crate) fn following<'a>(map: &'a ObstacleMap, motion: &'a ObstacleMotion, busy: &'a (dyn Fn() -> bool + Sync)) -> FollowerView<'a> {
        FollowerView {
            agent: 1,
            t_s: 10.0,
            mode: Mode::LowConscious,
            sensor_on: false,
            position: glam::Vec2::ZERO,
            heading: 0.0,
            velocity: glam::Vec2::new(3.0, 0.0),
            slot: glam::Vec2::ZERO,
            map,
            motion,
            translated_count: 0,
            any_reported_moving: false,
            threatened: false,
            mismatched: false,
            unseen_ahead: false,
            moving_in_range: false,
            sensor_range_m: 100.0,
            safe_distance_m: 5.0,
            release_s: 1.0,
            busy,
            battery: &|| 100.0,
            heard: &|| Some(10.0),
        }
    }

    const ALIVE: FailSafe = FailSafe { link_alive: true, sensor_failed: false, taking_over: false };
    const QUIET: Memory = Memory { dynamic: false, quiet_since_s: None };

    fn adaptive(view: &FollowerView<'_>, memory: Memory) -> Decision {
        decide(&Policy::Adaptive, view, memory, ALIVE)
    }

    #[test]
    fn a_quiet_follower_stays_low_conscious_with_its_sensor_off() {
        let (map, motion) = Default::default();
        assert_eq!(adaptive(&following(&map, &motion, &never), QUIET), Decision { mode: Mode::LowConscious, sensor_on: false, memory: QUIET });
    }

    #[test]
    fn a_threat_in_a_dynamic_environment_turns_the_sensor_on_and_a_failed_sensor_stays_off() {
        let (map, motion) = Default::default();
        let view = FollowerView { threatened: true, ..following(&map, &motion, &never) };
        let memory = Memory { dynamic: true, quiet_since_s: Some(3.0) };
        let on = Memory { dynamic: true, quiet_since_s: None };
        assert_eq!(adaptive(&view, memory), Decision { mode: Mode::HighConscious, sensor_on: true, memory: on });
        let failed = decide(&Policy::Adaptive, &view, memory, FailSafe { sensor_failed: true, ..ALIVE });
        assert_eq!(failed, Decision { mode: Mode::HighConscious, sensor_on: false, memory: on });
    }

    #[test]
    fn dynamic_is_cleared_while_following_only_when_nothing_moving_is_reported_or_in_range() {
        let (map, motion) = Default::default();
        let dynamic = Memory { dynamic: true, quiet_since_s: None };
        let view = following(&map, &motion, &never);
        assert!(!adaptive(&view, dynamic).memory.dynamic);
        assert!(adaptive(&FollowerView { any_reported_moving: true, ..following(&map, &motion, &never) }, dynamic).memory.dynamic);
        assert!(adaptive(&FollowerView { moving_in_range: true, ..following(&map, &motion, &never) }, dynamic).memory.dynamic);
    }

    #[test]
    fn a_high_conscious_follower_releases_after_release_s_of_quiet() {
        let (map, motion) = Default::default();
        let high =
            |busy: &'static (dyn Fn() -> bool + Sync)| FollowerView { mode: Mode::HighConscious, sensor_on: true, ..following(&map, &motion, busy) };
        fn quiet() -> bool {
            false
        }
        fn busy() -> bool {
            true
        }
        let since = |t| Memory { dynamic: true, quiet_since_s: t };
        // First quiet tick: the clock starts, still high.
        let d = adaptive(&high(&quiet), since(None));
        assert_eq!((d.mode, d.memory), (Mode::HighConscious, since(Some(10.0))));
        // Just under release_s later: still high.
        assert_eq!(adaptive(&high(&quiet), since(Some(9.1))).mode, Mode::HighConscious);
        // release_s later: low, sensor off, Dynamic cleared.
        let d = adaptive(&high(&quiet), since(Some(9.0)));
        assert_eq!(d, Decision { mode: Mode::LowConscious, sensor_on: false, memory: Memory { dynamic: false, quiet_since_s: Some(9.0) } });
        // Something still to watch resets the clock.
        let d = adaptive(&high(&busy), since(Some(5.0)));
        assert_eq!((d.mode, d.memory.quiet_since_s), (Mode::HighConscious, None));
    }

    #[test]
    fn a_dead_link_makes_a_self_leader_under_every_policy_and_baselines_ignore_threats() {
        let (map, motion) = Default::default();
        let view = following(&map, &motion, &never);
        for policy in Policy::ALL {
            let d = decide(&policy, &view, QUIET, FailSafe { link_alive: false, ..ALIVE });
            assert_eq!((d.mode, d.sensor_on), (Mode::SelfLeader, true), "{policy:?}");
        }
        assert_eq!(decide(&Policy::AlwaysOn, &view, QUIET, ALIVE).mode, Mode::HighConscious);
        assert_eq!(decide(&Policy::LeaderTriggered, &view, QUIET, ALIVE).mode, Mode::LowConscious);
        let detections = FollowerView { translated_count: 2, ..following(&map, &motion, &never) };
        assert_eq!(decide(&Policy::LeaderTriggered, &detections, QUIET, ALIVE).mode, Mode::HighConscious);
    }

    #[test]
    fn unseen_space_ahead_keeps_an_adaptive_follower_sensing() {
        let (map, motion) = Default::default();
        let d =
            adaptive(&FollowerView { unseen_ahead: true, ..following(&map, &motion, &never) }, Memory { dynamic: false, quiet_since_s: Some(1.0) });
        assert_eq!((d.mode, d.sensor_on, d.memory.quiet_since_s), (Mode::HighConscious, true, None));
    }

    #[test]
    fn a_follower_taking_over_senses_whatever_its_policy_says() {
        let (map, motion) = Default::default();
        let d = decide(&Policy::Adaptive, &following(&map, &motion, &never), QUIET, FailSafe { taking_over: true, ..ALIVE });
        assert_eq!((d.mode, d.sensor_on), (Mode::LowConscious, true));
    }
}
