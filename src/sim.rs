//! A run: the world, the tick schedule(s), and stepping to the end of the mission.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::Schedule;

use std::sync::Arc;

use crate::kinematics::PoseFault;
use crate::policy::{Policy, SensingPolicy, SensingRule};
use crate::scenario::LoadedScenario;
use crate::schedule::{SimSystems, Stages};
use crate::telemetry::{Recorder, RunOutputs, Summary, summarize};
use crate::time::SimClock;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    Completed,
    /// Stopped from outside (SIGINT) before the end.
    Interrupted,
    /// An agent's pose stopped being finite in `tick`.
    NumericalFailure {
        tick: u64,
        agent: u32,
    },
}

impl std::fmt::Display for RunEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunEnd::Completed => write!(f, "completed"),
            RunEnd::Interrupted => write!(f, "interrupted"),
            RunEnd::NumericalFailure { tick, agent } => write!(f, "numerical failure: agent {agent}'s pose is not finite after tick {tick}"),
        }
    }
}

/// Whether the run was stopped from outside. Written by `Simulation::run_until`.
#[derive(Resource, Debug, Clone, Copy, Default)]
pub struct RunStatus {
    pub interrupted: bool,
}

/// One simulation run.
///
/// ```
/// use ecoswarm::prelude::*;
///
/// let loaded = ecoswarm::scenario::load_bundled("paper/dynamic_s1", &Assets::Bundled).unwrap();
/// let mut sim = Simulation::builder(&loaded).policy(Policy::Adaptive).seed(7).build();
/// sim.run();
/// let summary = sim.summary();
/// assert_eq!((summary.policy.as_str(), summary.collisions), ("adaptive", 0));
/// ```
pub struct Simulation {
    pub world: World,
    stages: Stages,
    ticks_run: u64,
    /// The first half of this tick has run (`begin_tick`), not yet the second.
    half_run: bool,
}

/// How a [`Simulation`] is set up: its policy (the file's by default), seed (the file's),
/// and how its tick is stepped.
pub struct SimulationBuilder<'a> {
    loaded: &'a LoadedScenario,
    rule: SensingRule,
    seed: u64,
    stepping: Stepping,
}

/// How a run's tick is stepped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stepping {
    Whole,
    ByStage,
    InHalves,
}

impl SimulationBuilder<'_> {
    /// Runs under `policy`: a built-in [`Policy`] or a user's own [`SensingPolicy`].
    pub fn policy(self, policy: impl SensingPolicy) -> Self {
        self.shared_policy(Arc::new(policy))
    }

    /// Runs under a policy the caller keeps a handle to (an [`crate::policy::ExternalSensing`]
    /// whose choices it sets).
    pub fn shared_policy(mut self, policy: Arc<dyn SensingPolicy>) -> Self {
        self.rule = SensingRule(policy);
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// One schedule per stage, so that each can be timed ([`Simulation::step_stages`]); the
    /// results are the same bytes.
    pub fn timed_stages(mut self) -> Self {
        self.stepping = Stepping::ByStage;
        self
    }

    /// The tick stepped in halves, [`Simulation::begin_tick`] then [`Simulation::end_tick`]:
    /// between them every follower's [`crate::policy::Observation`] is in the world's
    /// `Observations` and an outside policy's choices can be set. The results of a whole tick
    /// are the same bytes.
    pub fn stepped_in_halves(mut self) -> Self {
        self.stepping = Stepping::InHalves;
        self
    }

    pub fn build(self) -> Simulation {
        init_threads(1);
        let stages = match self.stepping {
            Stepping::Whole => Stages::combined(),
            Stepping::ByStage => Stages::split(),
            Stepping::InHalves => Stages::halves(),
        };
        let mut sim = Simulation::with_stages(self.loaded, self.rule, self.seed, stages);
        if self.stepping == Stepping::InHalves {
            sim.world.init_resource::<crate::policy::Observations>();
        }
        sim
    }
}

/// Every stage's plugin into `stages`, for `world` (resources are registered).
pub fn build_stages(world: &mut World, mut stages: Stages) -> Stages {
    for plugin in crate::plugins() {
        plugin.build(world, &mut stages);
    }
    stages
}

/// The one tick schedule with every stage's plugin, for `world`.
pub fn build_schedule(world: &mut World) -> Schedule {
    match build_stages(world, Stages::combined()) {
        Stages::Combined(s) => *s,
        Stages::Split(_) | Stages::Halves(_) => unreachable!("combined() builds one schedule"),
    }
}

/// Sets the number of worker threads the stages' parallel loops use, before the first run in this
/// process (the default is 1). Outputs are byte-identical whatever the count: a parallel loop
/// only lets each entity write its own components. Returns the count in force, which stays the
/// first one set.
pub fn init_threads(threads: usize) -> usize {
    crate::parallel::init(threads)
}

fn initialize(schedule: &mut Schedule, world: &mut World) {
    schedule.initialize(world).unwrap_or_else(|e| panic!("the tick schedule does not build: {}", e.to_string(schedule.graph(), world)));
}

impl Simulation {
    /// A run of `loaded` set up step by step; by default under the file's policy and seed.
    pub fn builder(loaded: &LoadedScenario) -> SimulationBuilder<'_> {
        SimulationBuilder { loaded, rule: loaded.scenario.policy.into(), seed: loaded.scenario.seed, stepping: Stepping::Whole }
    }

    /// A run of `loaded` under `policy` (default: the file's) and `seed` (default: the file's).
    pub fn new(loaded: &LoadedScenario, policy: Option<Policy>, seed: Option<u64>) -> Self {
        Self::defaults(loaded, policy, seed).build()
    }

    /// As [`new`](Self::new), with one schedule per stage so that each can be timed
    /// ([`step_stages`](Self::step_stages)); the results are the same bytes.
    pub fn new_split(loaded: &LoadedScenario, policy: Option<Policy>, seed: Option<u64>) -> Self {
        Self::defaults(loaded, policy, seed).timed_stages().build()
    }

    fn defaults(loaded: &LoadedScenario, policy: Option<Policy>, seed: Option<u64>) -> SimulationBuilder<'_> {
        let builder = Self::builder(loaded).policy(policy.unwrap_or(loaded.scenario.policy));
        match seed {
            Some(seed) => builder.seed(seed),
            None => builder,
        }
    }

    fn with_stages(loaded: &LoadedScenario, rule: SensingRule, seed: u64, stages: Stages) -> Self {
        let mut world = World::new();
        world.init_resource::<RunStatus>();
        let mut stages = build_stages(&mut world, stages);
        crate::spawn::populate(&mut world, loaded, rule, seed);
        stages.schedules_mut().into_iter().for_each(|s| initialize(s, &mut world));
        Self { world, stages, ticks_run: 0, half_run: false }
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
        self.step_stages(|_, _| {});
    }

    /// Runs one tick, calling `around(stage, false)` before and `around(stage, true)` after
    /// each stage when the stages are split (once for the whole tick, as `Script`, otherwise).
    pub fn step_stages(&mut self, mut around: impl FnMut(SimSystems, bool)) {
        if matches!(self.stages, Stages::Halves(_)) {
            around(SimSystems::Script, false);
            self.begin_tick();
            self.end_tick();
            around(SimSystems::Script, true);
            return;
        }
        match &mut self.stages {
            Stages::Combined(s) => {
                around(SimSystems::Script, false);
                s.run(&mut self.world);
                around(SimSystems::Script, true);
            }
            Stages::Split(v) => {
                for (stage, s) in v.iter_mut() {
                    around(*stage, false);
                    s.run(&mut self.world);
                    around(*stage, true);
                }
            }
            Stages::Halves(_) => unreachable!("stepped above"),
        }
        self.ticks_run += 1;
    }

    /// Runs the first half of a tick, up to the followers' decisions (a run built
    /// [`stepped_in_halves`](SimulationBuilder::stepped_in_halves)): their observations are
    /// then in the world's `Observations`. Does nothing if the half has run already.
    pub fn begin_tick(&mut self) {
        let Stages::Halves(h) = &mut self.stages else { panic!("begin_tick needs a run stepped in halves") };
        if !self.half_run {
            h[0].run(&mut self.world);
            self.half_run = true;
        }
    }

    /// Runs the rest of the tick (its first half too if `begin_tick` was not called).
    pub fn end_tick(&mut self) {
        self.begin_tick();
        let Stages::Halves(h) = &mut self.stages else { unreachable!("begin_tick checked") };
        h[1].run(&mut self.world);
        self.half_run = false;
        self.ticks_run += 1;
    }

    /// Whether the mission is over: its last tick run, its `until` met, or a numerical failure.
    pub fn finished(&self) -> bool {
        self.ticks_run >= self.total_ticks()
            || self.world.resource::<crate::energy::Batteries>().over()
            || self.world.resource::<PoseFault>().first.is_some()
    }

    /// Runs to the end of the mission (its `duration_s`, or its `until`), or until a numerical
    /// failure.
    pub fn run(&mut self) -> RunEnd {
        self.run_until(|_| false)
    }

    /// Runs until the end of the mission, a numerical failure, or `stop(ticks run)` says so
    /// (checked before each tick).
    pub fn run_until(&mut self, stop: impl FnMut(u64) -> bool) -> RunEnd {
        self.run_with(stop, |_| Ok(())).unwrap_or(RunEnd::Completed)
    }

    /// As `run_until`, but each tick's `agents.csv` rows are handed to `rows` and not kept
    /// (`telemetry::RowSpool` writes them to disk), so memory does not grow with the run. The
    /// first error from `rows` stops the run and is returned.
    pub fn run_streaming(
        &mut self,
        stop: impl FnMut(u64) -> bool,
        mut rows: impl FnMut(&[crate::telemetry::AgentRow]) -> std::io::Result<()>,
    ) -> std::io::Result<RunEnd> {
        self.run_with(stop, |world| {
            let mut recorder = world.resource_mut::<Recorder>();
            if recorder.rows.is_empty() {
                return Ok(());
            }
            let result = rows(&recorder.rows);
            recorder.hand_off();
            result
        })
    }

    fn run_with(
        &mut self,
        mut stop: impl FnMut(u64) -> bool,
        mut after_tick: impl FnMut(&mut World) -> std::io::Result<()>,
    ) -> std::io::Result<RunEnd> {
        while self.ticks_run < self.total_ticks() {
            if stop(self.ticks_run) {
                self.world.resource_mut::<RunStatus>().interrupted = true;
                return Ok(RunEnd::Interrupted);
            }
            self.step();
            after_tick(&mut self.world)?;
            if let Some((tick, agent)) = self.world.resource::<PoseFault>().first {
                return Ok(RunEnd::NumericalFailure { tick, agent: agent.0 });
            }
            // The scenario's `until` (batteries that ran out) ends the mission early.
            if self.world.resource::<crate::energy::Batteries>().over() {
                break;
            }
        }
        Ok(RunEnd::Completed)
    }

    /// The summary of what has run so far.
    pub fn summary(&mut self) -> Summary {
        let end = match (self.world.resource::<PoseFault>().first, self.world.resource::<RunStatus>().interrupted) {
            (Some((tick, agent)), _) => Some(RunEnd::NumericalFailure { tick, agent: agent.0 }),
            (None, true) => Some(RunEnd::Interrupted),
            (None, false) => None,
        };
        let mut summary = summarize(&mut self.world, self.ticks_run);
        summary.stopped = end.map(|e| e.to_string());
        summary
    }

    /// The three output files of what has run so far.
    pub fn outputs(&mut self) -> std::io::Result<RunOutputs> {
        let summary = self.summary();
        RunOutputs::new(&summary, self.world.resource::<Recorder>())
    }
}
