//! Sensing policies: when a follower turns its ranging sensor on.
//!
//! A policy is a [`SensingPolicy`]: it is asked once per tick for every follower whose leader
//! link is alive, with what that follower knows ([`FollowerView`]), and answers high-conscious
//! (sensor on) or low-conscious (sensor off, following on translated coordinates). The paper's
//! three (Figure 8) are [`Policy`]; a user's own is handed to
//! [`Simulation::builder`](crate::sim::Simulation::builder) and needs no change to the crate.
//!
//! What a policy does not decide (`mode::decide`): a follower whose leader is silent for
//! `timeout_s` is a self-leader with its sensor on (Algorithm 5); a failed sensor stays off; a
//! follower taking over the lead keeps its sensor on; leaders always sense.

use std::sync::Arc;

use bevy_ecs::prelude::*;

mod builtin;
mod external;
mod kind;
mod view;

pub use builtin::adaptive;
pub use external::{EXTERNAL_POLICY_NAME, ExternalSensing, OBSERVATION_LEN, OBSERVED_OBSTACLES, Observation, Observations, Outcome, outcomes};
pub use kind::Policy;
pub use view::{FollowerView, Memory};

/// A follower's choice for this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Conscious {
    /// Sensor on; it senses and avoids on its own detections, still keeping its slot.
    High,
    /// Sensor off; it follows on the leader's translated coordinates.
    Low,
}

/// A rule for when a follower senses. Called from the Adapt stage's parallel loop, so it is
/// `Send + Sync` and takes `&self`: whatever a follower must remember between ticks belongs in
/// its [`Memory`] or can be read back from its view (`sensor_on`, `mode`).
///
/// ```
/// use ecoswarm::policy::{Conscious, FollowerView, Memory, SensingPolicy};
///
/// /// On while any obstacle the follower knows of is within 30 m.
/// struct Near;
///
/// impl SensingPolicy for Near {
///     fn name(&self) -> &str { "near-30m" }
///     fn decide(&self, view: &FollowerView<'_>, _memory: &mut Memory) -> Conscious {
///         match view.nearest_obstacle_m() {
///             Some(d) if d < 30.0 => Conscious::High,
///             _ => Conscious::Low,
///         }
///     }
/// }
/// ```
pub trait SensingPolicy: Send + Sync + 'static {
    /// The name in outputs (`summary.json`'s `policy`, sweep tables).
    fn name(&self) -> &str;

    /// The choice for one follower this tick. `memory` is the follower's own state kept
    /// between ticks by the paper's rule (its `Dynamic` flag, its quiet timer); a policy may
    /// read and write it, or leave it alone.
    fn decide(&self, view: &FollowerView<'_>, memory: &mut Memory) -> Conscious;

    /// Whether followers' sensors are on from the first tick (always-on).
    fn senses_from_start(&self) -> bool {
        false
    }

    /// Whether the leader cross-checks its followers' translations (Algorithm 1, lines 8–13):
    /// followers reply (radio energy) and the leader's Set-Dynamic sets their `Dynamic` flag,
    /// which the threat test ([`FollowerView::threatened`]) needs.
    fn cross_checks(&self) -> bool {
        true
    }
}

/// The run's sensing policy. Inserted by `spawn`; read by `apply_sensing_policy` (Adapt).
#[derive(Resource, Clone)]
pub struct SensingRule(pub Arc<dyn SensingPolicy>);

impl SensingRule {
    pub fn name(&self) -> &str {
        self.0.name()
    }
}

impl std::fmt::Debug for SensingRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SensingRule({})", self.0.name())
    }
}

impl From<Policy> for SensingRule {
    fn from(p: Policy) -> Self {
        SensingRule(Arc::new(p))
    }
}
