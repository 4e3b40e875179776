//! A run: the world, the tick schedule, and stepping to the end of the mission.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::Schedule;

use crate::policy::Policy;
use crate::scenario::LoadedScenario;
use crate::schedule::new_tick_schedule;
use crate::telemetry::{Recorder, RunOutputs, Summary, summarize};
use crate::time::SimClock;

/// One simulation run.
pub struct Simulation {
    pub world: World,
    schedule: Schedule,
    ticks_run: u64,
}

/// The tick schedule with every stage's plugin, for `world` (resources are registered).
pub fn build_schedule(world: &mut World) -> Schedule {
    let mut schedule = new_tick_schedule();
    for plugin in crate::plugins() {
        plugin.build(world, &mut schedule);
    }
    schedule
}

impl Simulation {
    /// A run of `loaded` under `policy` (default: the file's) and `seed` (default: the file's).
    pub fn new(loaded: &LoadedScenario, policy: Option<Policy>, seed: Option<u64>) -> Self {
        let mut world = World::new();
        let mut schedule = build_schedule(&mut world);
        crate::spawn::populate(&mut world, loaded, policy.unwrap_or(loaded.scenario.policy), seed.unwrap_or(loaded.scenario.seed));
        schedule.initialize(&mut world).unwrap_or_else(|e| panic!("the tick schedule does not build: {}", e.to_string(schedule.graph(), &world)));
        Self { world, schedule, ticks_run: 0 }
    }

    /// Ticks in the mission.
    pub fn total_ticks(&self) -> u64 {
        self.world.resource::<SimClock>().total_ticks
    }

    /// Ticks run so far.
    pub fn ticks_run(&self) -> u64 {
        self.ticks_run
    }

    /// Runs one tick.
    pub fn step(&mut self) {
        self.schedule.run(&mut self.world);
        self.ticks_run += 1;
    }

    /// Runs to the end of the mission.
    pub fn run(&mut self) {
        while self.ticks_run < self.total_ticks() {
            self.step();
        }
    }

    /// The summary of what has run so far.
    pub fn summary(&mut self) -> Summary {
        summarize(&mut self.world, self.ticks_run)
    }

    /// The three output files of what has run so far.
    pub fn outputs(&mut self) -> std::io::Result<RunOutputs> {
        let summary = self.summary();
        RunOutputs::new(&summary, self.world.resource::<Recorder>())
    }
}
