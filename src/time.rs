//! Simulated time. There is no wall clock anywhere in the simulation.

use bevy_ecs::prelude::*;

/// The fixed-step clock. Advanced by `advance_clock`, the first system of every tick.
#[derive(Resource, Debug, Clone, Copy)]
pub struct SimClock {
    /// Ticks completed before this one; 0 during the first tick.
    pub tick: u64,
    /// Step, s.
    pub dt_s: f64,
    /// Time at the start of this tick, s (= tick · dt).
    pub t_s: f64,
    /// Ticks in the mission.
    pub total_ticks: u64,
    /// Ticks per second.
    pub ticks_per_second: u32,
    started: bool,
}

impl SimClock {
    pub fn new(ticks_per_second: u32, total_ticks: u64) -> Self {
        Self { tick: 0, dt_s: 1.0 / f64::from(ticks_per_second), t_s: 0.0, total_ticks, ticks_per_second, started: false }
    }

    /// Time at the end of tick `tick`, s, as the nearest double to the decimal value.
    pub fn time_after(&self, tick: u64) -> f64 {
        (tick + 1) as f64 / f64::from(self.ticks_per_second)
    }

    /// This tick as a 32-bit stamp, for components that note when they were written
    /// (validation keeps a mission within `u32::MAX` ticks; saturates beyond).
    pub fn stamp(&self) -> u32 {
        u32::try_from(self.tick).unwrap_or(u32::MAX)
    }

    /// The time at the start of the tick `stamp` was taken in, s: the very value `t_s` had then.
    pub fn time_of(&self, stamp: u32) -> f64 {
        f64::from(stamp) / f64::from(self.ticks_per_second)
    }

    /// True during the last tick of the mission.
    pub fn is_last_tick(&self) -> bool {
        self.tick + 1 == self.total_ticks
    }
}

/// Moves the clock to the tick about to run.
pub(crate) fn advance_clock(mut clock: ResMut<SimClock>) {
    if clock.started {
        clock.tick += 1;
    }
    clock.started = true;
    clock.t_s = clock.tick as f64 / f64::from(clock.ticks_per_second);
}
