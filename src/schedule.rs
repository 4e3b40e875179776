//! THE place where the order of a tick is declared.
//!
//! One tick runs these stages in this order (DESIGN.md §3); each is a [`SimSystems`] set,
//! chained here and nowhere else. Plugins only put systems `.in_set(..)`, and order systems
//! *within* their own set. The schedule is built with ambiguity detection as an error, so two
//! systems that touch the same data without an order fail the build (tested).
//!
//! 1. `Script`     clock, messages, destination timeline, faults, obstacle motion, obstacle index
//! 2. `Sense`      agents whose sensor is on scan; detections to the sensor's `Detections`
//! 3. `Broadcast`  leaders publish pose + detections; the medium delivers to inboxes
//! 4. `Translate`  followers turn leader-frame detections into their own frame; maps updated
//! 5. `CrossCheck` leaders check last tick's follower replies; Set-Dynamic; followers reply
//! 6. `Adapt`      leader timeout → self-leader; a lost leader's followers elect one; a rotating
//!    leadership's handover; mode and sensor per policy; memory for sensors switched on (`AdaptSystems`, chained here)
//! 7. `Avoid`      guidance to slot or destination, then Algorithm 7 on each agent's map
//! 8. `Move`       turn-rate and speed limits, integrate poses
//! 9. `Account`    energy per component, battery, clearance, separation, collisions, deviation
//! 10. `Record`    telemetry rows and events

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{IntoScheduleConfigs, LogLevel, Schedule, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor};
use bevy_ecs::system::ScheduleSystem;

/// The stages of one tick, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// [`ScriptSystems`]: `advance_clock`, `message_update_system`, `update_destination`, `apply_faults`,
    /// `reveal_obstacles`, `move_obstacles`, `rebuild_obstacle_index`.
    Script,
    /// `scan_obstacles`.
    Sense,
    /// `broadcast_leader_state`, `deliver_broadcasts`.
    Broadcast,
    /// `translate_detections`, `map_own_detections`, `forget_stale_obstacles`.
    Translate,
    /// `cross_check_replies`, `flag_dynamic_environment`, `send_translation_replies` (Algorithm 1, lines 8–13).
    CrossCheck,
    /// [`AdaptSystems`]: `take_set_dynamic`, `update_leader_links`, `elect_new_leaders`, `hand_over_leadership`, `apply_sensing_policy`, `fit_sensor_memory`.
    Adapt,
    /// `push_apart`, `steer_agents`.
    Avoid,
    /// `integrate_poses`.
    Move,
    /// `account_energy`; `find_neighbour_pairs`, `measure_safety`, `track_deviation`, `measure_latency`.
    Account,
    /// `record_rows`, `record_events`.
    Record,
}

impl SimSystems {
    /// Every stage in tick order.
    pub const ORDER: [SimSystems; 10] = [
        SimSystems::Script,
        SimSystems::Sense,
        SimSystems::Broadcast,
        SimSystems::Translate,
        SimSystems::CrossCheck,
        SimSystems::Adapt,
        SimSystems::Avoid,
        SimSystems::Move,
        SimSystems::Account,
        SimSystems::Record,
    ];
}

/// Sub-stages of `Script`, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScriptSystems {
    /// `advance_clock`, `message_update_system`.
    Clock,
    /// `update_destination`.
    Timeline,
    /// `apply_faults`.
    Faults,
    /// `reveal_obstacles`, `move_obstacles`, `rebuild_obstacle_index`.
    Obstacles,
}

/// Sub-stages of `Adapt`, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AdaptSystems {
    /// `take_set_dynamic` (the leader's Set-Dynamic, Algorithm 3), `update_leader_links`:
    /// timeouts, self-leaders (Algorithm 5).
    Links,
    /// `elect_new_leaders`: a lost leader's followers elect a successor once all have timed out.
    Election,
    /// `hand_over_leadership`: a rotating leadership's handshake (`mode/handover.rs`).
    Handover,
    /// `observe_followers`: every follower's observation, for a policy chosen from outside
    /// (only in a run stepped in halves, `Stages::halves`).
    Observe,
    /// `apply_sensing_policy`: mode and sensor state per policy (Algorithms 2 and 6).
    Policy,
    /// `fit_sensor_memory`: a sensor switched on gets its memory, after every switch.
    Memory,
}

/// Label of the one schedule that runs a tick.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct Tick;

/// A stage's resources and systems. Plugins are added in [`crate::plugins`] order.
pub trait SimPlugin {
    fn build(&self, world: &mut World, stages: &mut Stages);
}

/// Label of one stage's own schedule, when stages run (and are timed) one by one.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct StageTick(pub SimSystems);

/// Label of the first and the second half of a tick stepped in halves.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct HalfTick(pub u8);

/// Where plugins put their systems: one schedule with the stages chained (a normal run), one
/// schedule per stage run in `SimSystems::ORDER` (to time each stage), or two halves split
/// before `AdaptSystems::Policy` (a policy chosen from outside between them). All hold the same
/// systems in the same order.
pub enum Stages {
    // One run builds one `Stages`, so the size difference of the variants costs nothing.
    Combined(Box<Schedule>),
    Split(Vec<(SimSystems, Schedule)>),
    /// Up to and with `AdaptSystems::Observe`, then the rest.
    Halves(Box<[Schedule; 2]>),
}

/// The half of a tick stepped in halves that holds `stage` (`Adapt` is in both).
fn half_of(stage: SimSystems) -> usize {
    let at = |s| SimSystems::ORDER.iter().position(|&o| o == s).expect("every stage is in ORDER");
    usize::from(at(stage) > at(SimSystems::Adapt))
}

/// The half that holds a sub-stage of `Adapt`.
fn half_of_adapt(sub: AdaptSystems) -> usize {
    usize::from(matches!(sub, AdaptSystems::Policy | AdaptSystems::Memory))
}

fn configured(mut schedule: Schedule) -> Schedule {
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(ScheduleBuildSettings { ambiguity_detection: LogLevel::Error, ..Default::default() });
    schedule.configure_sets(
        (ScriptSystems::Clock, ScriptSystems::Timeline, ScriptSystems::Faults, ScriptSystems::Obstacles).chain().in_set(SimSystems::Script),
    );
    schedule.configure_sets(
        (AdaptSystems::Links, AdaptSystems::Election, AdaptSystems::Handover, AdaptSystems::Observe, AdaptSystems::Policy, AdaptSystems::Memory)
            .chain()
            .in_set(SimSystems::Adapt),
    );
    schedule
}

impl Stages {
    /// One tick schedule: stages chained, single-threaded, ambiguities are errors.
    pub fn combined() -> Self {
        let mut schedule = configured(Schedule::new(Tick));
        let [a, b, c, d, e, f, g, h, i, j] = SimSystems::ORDER;
        schedule.configure_sets((a, b, c, d, e, f, g, h, i, j).chain());
        Stages::Combined(Box::new(schedule))
    }

    /// One schedule per stage, each single-threaded with ambiguities as errors.
    pub fn split() -> Self {
        Stages::Split(SimSystems::ORDER.iter().map(|&s| (s, configured(Schedule::new(StageTick(s))))).collect())
    }

    /// Two schedules, the tick split before the policy's decisions (`Simulation::begin_tick`,
    /// `end_tick`); each chains its stages.
    pub fn halves() -> Self {
        let [a, b, c, d, e, f, g, h, i, j] = SimSystems::ORDER;
        let mut first = configured(Schedule::new(HalfTick(0)));
        first.configure_sets((a, b, c, d, e, f).chain());
        let mut second = configured(Schedule::new(HalfTick(1)));
        second.configure_sets((f, g, h, i, j).chain());
        Stages::Halves(Box::new([first, second]))
    }

    fn schedule_of(&mut self, stage: SimSystems) -> &mut Schedule {
        match self {
            Stages::Combined(s) => s,
            Stages::Split(v) => &mut v.iter_mut().find(|(s, _)| *s == stage).expect("every stage has a schedule").1,
            Stages::Halves(h) => {
                assert!(stage != SimSystems::Adapt, "Adapt's systems go into its sub-stages (add_adapt)");
                &mut h[half_of(stage)]
            }
        }
    }

    /// Every schedule, in the order they run.
    pub fn schedules_mut(&mut self) -> Vec<&mut Schedule> {
        match self {
            Stages::Combined(s) => vec![&mut **s],
            Stages::Split(v) => v.iter_mut().map(|(_, s)| s).collect(),
            Stages::Halves(h) => h.iter_mut().collect(),
        }
    }

    /// Puts `systems` in `stage`.
    pub fn add<M>(&mut self, stage: SimSystems, systems: impl IntoScheduleConfigs<ScheduleSystem, M>) {
        self.schedule_of(stage).add_systems(systems.in_set(stage));
    }

    /// Puts `systems` in a sub-stage of `Script`.
    pub fn add_script<M>(&mut self, sub: ScriptSystems, systems: impl IntoScheduleConfigs<ScheduleSystem, M>) {
        self.schedule_of(SimSystems::Script).add_systems(systems.in_set(sub));
    }

    /// Puts `systems` in a sub-stage of `Adapt`.
    pub fn add_adapt<M>(&mut self, sub: AdaptSystems, systems: impl IntoScheduleConfigs<ScheduleSystem, M>) {
        let schedule = match self {
            Stages::Halves(h) => &mut h[half_of_adapt(sub)],
            other => other.schedule_of(SimSystems::Adapt),
        };
        schedule.add_systems(systems.in_set(sub));
    }
}
