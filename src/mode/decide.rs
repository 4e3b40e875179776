//! The follower's mode decision (Algorithms 2, 5 and 6) as a pure function of what it knows this
//! tick, so the state machine can be tested without a world. `apply_sensing_policy` gathers the
//! inputs and applies the decision.

use super::Mode;
use crate::policy::Policy;

/// What a follower knows when it decides.
#[derive(Debug, Clone, Copy)]
pub struct Situation {
    pub policy: Policy,
    pub mode: Mode,
    pub sensor_on: bool,
    /// Its leader was heard within the timeout (`Lead_is_Alive`).
    pub link_alive: bool,
    /// Its sensor cannot be turned on now (`SensorFailure`, or the agent is lost).
    pub sensor_failed: bool,
    /// Detections in the leader's latest broadcast (leader-triggered policy).
    pub translated_count: u32,
    /// The leader's latest broadcast reports a moving obstacle.
    pub any_reported_moving: bool,
    /// `Dynamic` is set for it.
    pub dynamic: bool,
    /// A reported moving obstacle threatens it within sensor range (Algorithm 6, lines 3–5).
    pub threatened: bool,
    /// The cross-check found its translation wrong, recently.
    pub mismatched: bool,
    /// Its path ahead crosses space no leader has seen free.
    pub unseen_ahead: bool,
    /// It was offered the lead and is taking over (`handover.rs`): its sensor is on.
    pub taking_over: bool,
    /// A moving obstacle it follows is within sensor range.
    pub moving_in_range: bool,
    /// Quiet since (high-conscious with nothing moving in view), s.
    pub quiet_since_s: Option<f64>,
    pub t_s: f64,
    pub release_s: f64,
}

/// What it decides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub mode: Mode,
    pub sensor_on: bool,
    /// `Dynamic` stays set (false: cleared).
    pub dynamic: bool,
    pub quiet_since_s: Option<f64>,
}

/// The decision for `s`; `sensor_busy` (its own sensor or the leader's reports still show
/// something moving to watch) is asked only of a high-conscious follower whose sensor is on.
pub fn decide(s: &Situation, sensor_busy: impl FnOnce() -> bool) -> Decision {
    let mut dynamic = s.dynamic;
    let mut quiet_since_s = s.quiet_since_s;
    let mode = if !s.link_alive {
        Mode::SelfLeader
    } else {
        match s.policy {
            Policy::AlwaysOn => Mode::HighConscious,
            Policy::LeaderTriggered => {
                if s.translated_count == 0 {
                    Mode::LowConscious
                } else {
                    Mode::HighConscious
                }
            }
            Policy::Adaptive => match s.mode {
                Mode::HighConscious if s.sensor_on => {
                    if s.threatened || s.mismatched || s.unseen_ahead || sensor_busy() {
                        quiet_since_s = None;
                        Mode::HighConscious
                    } else {
                        let since = *quiet_since_s.get_or_insert(s.t_s);
                        if s.t_s - since >= s.release_s - 1e-9 {
                            dynamic = false;
                            Mode::LowConscious
                        } else {
                            Mode::HighConscious
                        }
                    }
                }
                _ if s.unseen_ahead => {
                    quiet_since_s = None;
                    Mode::HighConscious
                }
                _ if s.dynamic => {
                    if s.threatened || s.mismatched {
                        quiet_since_s = None;
                        Mode::HighConscious
                    } else {
                        // Algorithm 6, line 12, while following: nothing the leader reports is
                        // moving, and nothing moving is in range.
                        if !s.any_reported_moving && !s.moving_in_range {
                            dynamic = false;
                        }
                        Mode::LowConscious
                    }
                }
                _ => Mode::LowConscious,
            },
        }
    };
    Decision { mode, sensor_on: (mode != Mode::LowConscious || s.taking_over) && !s.sensor_failed, dynamic, quiet_since_s }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn following() -> Situation {
        Situation {
            policy: Policy::Adaptive,
            mode: Mode::LowConscious,
            sensor_on: false,
            link_alive: true,
            sensor_failed: false,
            translated_count: 0,
            any_reported_moving: false,
            dynamic: false,
            threatened: false,
            mismatched: false,
            unseen_ahead: false,
            taking_over: false,
            moving_in_range: false,
            quiet_since_s: None,
            t_s: 10.0,
            release_s: 1.0,
        }
    }

    fn never() -> bool {
        panic!("sensor_busy asked of a follower that is not sensing")
    }

    #[test]
    fn a_quiet_follower_stays_low_conscious_with_its_sensor_off() {
        assert_eq!(decide(&following(), never), Decision { mode: Mode::LowConscious, sensor_on: false, dynamic: false, quiet_since_s: None });
    }

    #[test]
    fn a_threat_in_a_dynamic_environment_turns_the_sensor_on_and_a_failed_sensor_stays_off() {
        let s = Situation { dynamic: true, threatened: true, quiet_since_s: Some(3.0), ..following() };
        assert_eq!(decide(&s, never), Decision { mode: Mode::HighConscious, sensor_on: true, dynamic: true, quiet_since_s: None });
        let failed = Situation { sensor_failed: true, ..s };
        assert_eq!(decide(&failed, never), Decision { mode: Mode::HighConscious, sensor_on: false, dynamic: true, quiet_since_s: None });
    }

    #[test]
    fn dynamic_is_cleared_while_following_only_when_nothing_moving_is_reported_or_in_range() {
        let s = Situation { dynamic: true, ..following() };
        assert!(!decide(&s, never).dynamic);
        assert!(decide(&Situation { any_reported_moving: true, ..s }, never).dynamic);
        assert!(decide(&Situation { moving_in_range: true, ..s }, never).dynamic);
    }

    #[test]
    fn a_high_conscious_follower_releases_after_release_s_of_quiet() {
        let s = Situation { mode: Mode::HighConscious, sensor_on: true, dynamic: true, ..following() };
        // First quiet tick: the clock starts, still high.
        let d = decide(&s, || false);
        assert_eq!((d.mode, d.quiet_since_s, d.dynamic), (Mode::HighConscious, Some(10.0), true));
        // Just under release_s later: still high.
        let d = decide(&Situation { quiet_since_s: Some(9.1), ..s }, || false);
        assert_eq!(d.mode, Mode::HighConscious);
        // release_s later: low, sensor off, Dynamic cleared.
        let d = decide(&Situation { quiet_since_s: Some(9.0), ..s }, || false);
        assert_eq!(d, Decision { mode: Mode::LowConscious, sensor_on: false, dynamic: false, quiet_since_s: Some(9.0) });
        // Something still to watch resets the clock.
        let d = decide(&Situation { quiet_since_s: Some(5.0), ..s }, || true);
        assert_eq!((d.mode, d.quiet_since_s), (Mode::HighConscious, None));
    }

    #[test]
    fn a_dead_link_makes_a_self_leader_under_every_policy_and_baselines_ignore_threats() {
        for policy in [Policy::Adaptive, Policy::AlwaysOn, Policy::LeaderTriggered] {
            let d = decide(&Situation { policy, link_alive: false, ..following() }, never);
            assert_eq!((d.mode, d.sensor_on), (Mode::SelfLeader, true), "{policy:?}");
        }
        assert_eq!(decide(&Situation { policy: Policy::AlwaysOn, ..following() }, never).mode, Mode::HighConscious);
        let lt = Situation { policy: Policy::LeaderTriggered, ..following() };
        assert_eq!(decide(&lt, never).mode, Mode::LowConscious);
        assert_eq!(decide(&Situation { translated_count: 2, ..lt }, never).mode, Mode::HighConscious);
    }

    #[test]
    fn unseen_space_ahead_keeps_an_adaptive_follower_sensing() {
        let d = decide(&Situation { unseen_ahead: true, quiet_since_s: Some(1.0), ..following() }, never);
        assert_eq!((d.mode, d.sensor_on, d.quiet_since_s), (Mode::HighConscious, true, None));
    }
}
