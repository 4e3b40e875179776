//! The scenario file, as serde reads it from RON. Units are in the field names
//! (`_m`, `_s`, `_deg`, `_m_s`); angles in files are degrees, converted once in `spawn`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use crate::formation::FormationSpec;
pub use crate::obstacles::{Point, ShapeSpec};

use crate::policy::Policy;

/// One scenario file. Sections are fixed; all but `name`, `duration_s`, `swarm` and
/// `destination` have defaults.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name; also the default output folder `runs/<name>/`.
    pub name: String,
    /// Seed of every random stream in the run (noise, loss).
    #[serde(default)]
    pub seed: u64,
    /// Fixed steps per simulated second (dt = 1 / ticks_per_second).
    #[serde(default = "default_tps")]
    #[schemars(range(min = 1, max = 1000))]
    pub ticks_per_second: u32,
    /// Mission length, s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub duration_s: f64,
    /// The world's extent.
    #[serde(default)]
    pub arena: Arena,
    /// Name of a hardware profile in `assets/hardware/<name>.ron`.
    #[serde(default = "default_hardware")]
    pub hardware: String,
    /// Who keeps a ranging sensor on (`ecoswarm run --policy` overrides it).
    #[serde(default)]
    pub policy: Policy,
    /// The first swarm: its formation, size, start and airframe.
    pub swarm: SwarmSpec,
    /// More swarms in the same world (beyond the paper), each with its own leader. They share the
    /// first swarm's airframe (`swarm`'s speeds, sizes and gains), the obstacles and the sky:
    /// separation and contacts count across swarms; radio links stay within a swarm.
    #[serde(default)]
    pub more_swarms: Vec<MoreSwarmSpec>,
    /// The ranging sensor (LiDAR) and its scan.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// The radio medium between leader and followers.
    #[serde(default)]
    pub radio: RadioSpec,
    /// Obstacle avoidance (Algorithm 7) and obstacle memory.
    #[serde(default)]
    pub avoidance: AvoidanceSpec,
    /// The adaptive mode's timers and rules.
    #[serde(default)]
    pub mode: ModeSpec,
    /// The leader's cross-check of its followers' translations.
    #[serde(default)]
    pub cross_check: CrossCheckSpec,
    /// Faults injected at given times.
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Destination waypoints; entry k becomes the destination at `t_s`. The first must be at 0.
    /// Give either this or `route`.
    #[serde(default)]
    pub destination: Vec<Waypoint>,
    /// A route instead of a timed destination: the leader flies to each point in turn, the next
    /// as soon as it is within its arrival radius of one (every swarm without a `destination`
    /// of its own flies it).
    #[serde(default)]
    pub route: Vec<Point>,
    /// Fly the route round and round (a patrol): after its last point, its first again.
    #[serde(default, rename = "loop")]
    pub route_loops: bool,
    /// What ends the mission before `duration_s`, which stays its longest.
    #[serde(default)]
    pub until: Until,
    /// Who leads, and when the role changes hands (beyond the paper: its future work).
    #[serde(default)]
    pub leadership: Leadership,
    /// Static and moving obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// What the recorder writes.
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_tps() -> u32 {
    10
}
fn default_hardware() -> String {
    "paper".into()
}

/// The plane, m; (0, 0) is the lower-left corner.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    /// Extent along x, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub width_m: f32,
    /// Extent along y, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub height_m: f32,
}

impl Default for Arena {
    fn default() -> Self {
        Self { width_m: 700.0, height_m: 500.0 }
    }
}

/// A pose in the plane: position (m) and heading (deg, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position along x, m.
    pub x: f32,
    /// Position along y, m.
    pub y: f32,
    /// Heading, deg, counter-clockwise from +x.
    #[serde(default)]
    pub heading_deg: f32,
}

/// The swarm: one leader (agent 1) and `agents - 1` followers.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SwarmSpec {
    /// Where the followers fly relative to their leader.
    pub formation: FormationSpec,
    /// Number of agents including the leader.
    #[schemars(range(min = 1, max = 4_000_000))]
    pub agents: u32,
    /// Leader's start pose; followers start in their slots.
    pub start: PoseSpec,
    /// Leader's constant ground speed, m/s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub cruise_speed_m_s: f32,
    /// Followers' speed limit while keeping or regaining a slot, m/s.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_speed_m_s: Option<f32>,
    /// Turn-rate limit of every agent, deg/s.
    #[serde(default = "default_turn_rate")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_turn_rate_deg_s: f32,
    /// Width of free space an agent can pass through (paper's `safe_dist`), m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub safe_distance_m: f32,
    /// Body radius for contact tests, m.
    #[serde(default = "default_body_radius")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub body_radius_m: f32,
    /// Followers push away from any agent closer than this (centre to centre), m.
    #[serde(default = "default_min_separation")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub min_separation_m: f32,
    /// Gain of the slot-keeping loop, 1/s.
    #[serde(default = "default_slot_gain")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub slot_gain_per_s: f32,
    /// Leader is "there" within this distance of the destination, m.
    #[serde(default = "default_arrival")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub arrival_radius_m: f32,
}

/// A further swarm: its leader is agent `first_id` (the agents of the swarms before it come
/// first), its followers the next `agents - 1` ids.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MoreSwarmSpec {
    /// Where this swarm's followers fly relative to its leader.
    pub formation: FormationSpec,
    /// Number of agents including the leader.
    #[schemars(range(min = 1))]
    pub agents: u32,
    /// Leader's start pose; followers start in their slots.
    pub start: PoseSpec,
    /// This swarm's destination waypoints (as the scenario's `destination`); absent: the
    /// scenario's.
    #[serde(default)]
    pub destination: Option<Vec<Waypoint>>,
}

/// One swarm as it is placed in the world: agents `first_id .. first_id + agents`, the leader
/// first. `Scenario::swarms` lists them.
#[derive(Debug, Clone, Copy)]
pub struct SwarmLayout<'a> {
    pub first_id: u32,
    pub agents: u32,
    pub formation: &'a FormationSpec,
    pub start: PoseSpec,
    pub destination: &'a [Waypoint],
}

impl SwarmLayout<'_> {
    /// Followers of this swarm (agents but the leader).
    pub fn followers(&self) -> usize {
        self.agents as usize - 1
    }
}

impl Scenario {
    /// Every swarm in id order: `swarm`, then `more_swarms`.
    pub fn swarms(&self) -> Vec<SwarmLayout<'_>> {
        let first = SwarmLayout {
            first_id: 1,
            agents: self.swarm.agents,
            formation: &self.swarm.formation,
            start: self.swarm.start,
            destination: &self.destination,
        };
        let mut all = vec![first];
        for more in &self.more_swarms {
            let first_id = all.last().map_or(1, |l| l.first_id.saturating_add(l.agents));
            let destination = more.destination.as_deref().unwrap_or(&self.destination);
            all.push(SwarmLayout { first_id, agents: more.agents, formation: &more.formation, start: more.start, destination });
        }
        all
    }

    /// Which swarm each agent id belongs to.
    pub fn swarm_ranges(&self) -> super::SwarmRanges {
        super::SwarmRanges::new(&self.swarms().iter().map(|l| l.first_id).collect::<Vec<_>>())
    }

    /// Agents of every swarm together.
    pub fn agent_count(&self) -> u64 {
        u64::from(self.swarm.agents) + self.more_swarms.iter().map(|m| u64::from(m.agents)).sum::<u64>()
    }
}

fn default_turn_rate() -> f32 {
    20.0
}
fn default_body_radius() -> f32 {
    0.5
}
fn default_min_separation() -> f32 {
    2.0
}
fn default_slot_gain() -> f32 {
    0.3
}
fn default_arrival() -> f32 {
    3.0
}

/// Overrides of the hardware profile's ranging sensor plus the scan pattern.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Angular step of the 360° sweep, deg.
    #[schemars(extend("exclusiveMinimum" = 0), range(max = 90))]
    pub resolution_deg: f32,
    /// Half-width of the field-of-view crop around the heading, deg (paper: ±30°).
    #[schemars(range(min = 0, max = 180))]
    pub fov_half_deg: f32,
    /// Half-width of the sector a sensing agent watches for moving obstacles, deg: its tracker
    /// also follows what the sweep sees outside the crop, and reports only what moves. 180: the
    /// whole sweep; `fov_half_deg`: no watch (the paper's crop alone).
    #[schemars(range(min = 0, max = 180))]
    pub watch_half_deg: f32,
    /// Overrides the profile's range, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub range_m: Option<f32>,
    /// Overrides the profile's range noise (1 σ), m.
    #[schemars(range(min = 0))]
    pub noise_sigma_m: Option<f32>,
    /// Consecutive hit points farther apart than this start a new detection, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub cluster_gap_m: f32,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self { resolution_deg: 0.2, fov_half_deg: 30.0, watch_half_deg: 180.0, range_m: None, noise_sigma_m: None, cluster_gap_m: 2.0 }
    }
}

/// The radio medium: range-limited, with an independent loss draw per message (Algorithm 4's
/// transfer failure; default 0, the paper's ideal link).
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RadioSpec {
    /// Overrides the profile's range, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub range_m: Option<f32>,
    /// Probability that one message is lost, 0 to 1.
    #[schemars(range(min = 0, max = 1))]
    pub loss_probability: f32,
    /// Delay of every hop (leader → follower, sub-leader → its followers), s; rounded to whole
    /// ticks. A relay adds one tick of its own per hop.
    #[schemars(range(min = 0, max = 60))]
    pub hop_latency_s: f32,
    /// Largest extra delay of a message on top of `hop_latency_s`, s (uniform over whole ticks
    /// 0 ..= jitter, drawn per message and receiver; a receiver uses the newest message arriving).
    #[schemars(range(min = 0, max = 10))]
    pub hop_jitter_s: f32,
    /// Burst loss: a Gilbert–Elliott channel per receiver, replacing `loss_probability`.
    pub burst: Option<BurstSpec>,
    /// Most of each tick a radio may spend transmitting, 0 to 1 (its share of the medium); a
    /// message that does not fit in what is left this tick is dropped and counted.
    #[schemars(extend("exclusiveMinimum" = 0), range(max = 1))]
    pub max_airtime_fraction: f32,
    /// Time between two neighbour beacons of one agent (its id, position and velocity, for
    /// agent–agent avoidance), s; 0 sends none.
    #[schemars(range(min = 0))]
    pub beacon_period_s: f32,
}

/// A two-state (good/bad) Markov channel; transitions are drawn once per tick per receiver.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BurstSpec {
    /// Per-tick probability of going from good to bad.
    #[schemars(range(min = 0, max = 1))]
    pub good_to_bad: f32,
    /// Per-tick probability of going from bad to good.
    #[schemars(range(min = 0, max = 1))]
    pub bad_to_good: f32,
    /// Message loss probability in the good state.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub loss_good: f32,
    /// Message loss probability in the bad state.
    #[serde(default = "default_loss_bad")]
    #[schemars(range(min = 0, max = 1))]
    pub loss_bad: f32,
}

fn default_loss_bad() -> f32 {
    1.0
}

impl Default for RadioSpec {
    fn default() -> Self {
        Self {
            range_m: None,
            loss_probability: 0.0,
            hop_latency_s: 0.0,
            hop_jitter_s: 0.0,
            burst: None,
            max_airtime_fraction: 1.0,
            beacon_period_s: 0.1,
        }
    }
}

/// The leader's reverse cross-check (Algorithm 1, lines 8–13).
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CrossCheckSpec {
    /// `Threshold_c`: largest accepted distance between an edge the leader sees now and the
    /// same edge rebuilt from a follower's reply, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub threshold_c_m: f32,
    /// `Threshold_a`: the same for the edge's bearing from the leader, deg.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub threshold_a_deg: f32,
}

impl Default for CrossCheckSpec {
    fn default() -> Self {
        Self { threshold_c_m: 0.5, threshold_a_deg: 1.0 }
    }
}

/// A fault injected into a run.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
pub enum FaultSpec {
    /// Agent `agent`'s radio sends nothing from `from_s` to `to_s`.
    RadioSilence {
        /// The agent's id (1 = the first swarm's leader).
        #[schemars(range(min = 1))]
        agent: u32,
        /// Start, s.
        #[schemars(range(min = 0))]
        from_s: f64,
        /// End, s; not before `from_s`.
        #[schemars(range(min = 0))]
        to_s: f64,
    },
    /// Agent `agent` is lost at `at_s`: it stops, its radio goes silent and its sensor off. For the
    /// leader (agent 1) its followers elect a new one once they time out.
    AgentLoss {
        /// The agent's id.
        #[schemars(range(min = 1))]
        agent: u32,
        /// When, s.
        #[schemars(range(min = 0))]
        at_s: f64,
    },
    /// From `from_s` agent `agent`'s own position estimate drifts from the truth at
    /// (`drift_x_m_s`, `drift_y_m_s`) (GPS loss with IMU dead reckoning).
    GpsDrift {
        /// The agent's id.
        #[schemars(range(min = 1))]
        agent: u32,
        /// Start, s.
        #[schemars(range(min = 0))]
        from_s: f64,
        /// Drift along x, m/s.
        drift_x_m_s: f32,
        /// Drift along y, m/s.
        drift_y_m_s: f32,
    },
    /// Agent `agent`'s sensor cannot be turned on from `from_s` to `to_s`.
    SensorFailure {
        /// The agent's id.
        #[schemars(range(min = 1))]
        agent: u32,
        /// Start, s.
        #[schemars(range(min = 0))]
        from_s: f64,
        /// End, s; not before `from_s`.
        #[schemars(range(min = 0))]
        to_s: f64,
    },
}

/// Parameters of Algorithm 7 and the agents' obstacle memory.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidanceSpec {
    /// A path is blocked if it comes within safe_dist/2 of an obstacle within this distance, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub horizon_m: f32,
    /// Mapped static obstacles not seen again for this long are forgotten, s: at least; they are
    /// kept until the whole formation has passed them ((sensor range + formation depth +
    /// horizon) / cruise speed) when that is longer.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub memory_s: f32,
    /// Mapped moving obstacles (tracks) not seen again for this long are forgotten, s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub moving_memory_s: f32,
    /// An agent is back in its slot (deviation over) within this distance, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub rejoin_tolerance_m: f32,
    /// An obstacle is assumed to reach this far behind the edges seen of it, m: the unseen
    /// back of a detection is mapped as occupied.
    #[schemars(range(min = 0))]
    pub shadow_depth_m: f32,
    /// How agents keep clear of moving obstacles.
    pub moving: MovingAvoidance,
}

/// How an agent keeps clear of the moving obstacles it believes in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
pub enum MovingAvoidance {
    /// Velocity obstacles (ORCA, a moving obstacle as a disc that does not avoid): heading and
    /// speed change together, to the velocity nearest the wish; Algorithm 7 sees static
    /// obstacles only.
    VelocityObstacles,
    /// Algorithm 7 also on moving obstacles: headings at the preferred speed are tried against
    /// each one's relative motion (the model before velocity obstacles).
    Headings,
}

impl Default for AvoidanceSpec {
    fn default() -> Self {
        Self {
            horizon_m: 30.0,
            memory_s: 60.0,
            moving_memory_s: 10.0,
            rejoin_tolerance_m: 1.0,
            shadow_depth_m: 25.0,
            moving: MovingAvoidance::VelocityObstacles,
        }
    }
}

/// Parameters of the adaptive mode (Algorithms 2, 5, 6).
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[serde(default)]
pub struct ModeSpec {
    /// No leader message for this long makes a follower its own leader (Alg. 5), s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub timeout_s: f32,
    /// A high-conscious follower turns its sensor off after seeing no moving obstacle in range
    /// for this long (Alg. 6, lines 11–16), s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub release_s: f32,
    /// Beyond the paper: a low-conscious follower senses while its path ahead crosses space no
    /// leader has seen free (hidden behind a nearer obstacle, or never in range). Safer; in wide
    /// formations most followers then sense.
    pub sense_unseen_path: bool,
}

impl Default for ModeSpec {
    fn default() -> Self {
        Self { timeout_s: 2.0, release_s: 1.0, sense_unseen_path: true }
    }
}

/// What ends a mission before its `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, JsonSchema)]
pub enum Until {
    /// `duration_s` alone.
    #[default]
    Duration,
    /// When the first battery, half of them or all of them are empty.
    BatteryEmpty(UntilBatteryEmpty),
}

/// Whose empty battery ends the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
pub enum UntilBatteryEmpty {
    /// The first agent's.
    First,
    /// Half of the agents'.
    Half,
    /// Every agent's.
    All,
}

/// When a swarm's leader hands its role to a follower (`leadership/`): by a radio handshake,
/// to the root's follower with the most battery left.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize, JsonSchema)]
pub enum Leadership {
    /// The paper: the leader leads until it is lost.
    #[default]
    Fixed,
    /// When the leader's battery falls below this per cent of its capacity (and, after each
    /// handover, below the per cent it had then minus this again, so the role goes round).
    RotateBelow(#[schemars(extend("exclusiveMinimum" = 0, "exclusiveMaximum" = 100))] f64),
    /// Every this many seconds.
    RotateEvery(#[schemars(extend("exclusiveMinimum" = 0))] f64),
    /// When the leader has this many per cent (of capacity) less left than the best follower.
    RotateBelowRelative(#[schemars(extend("exclusiveMinimum" = 0, "exclusiveMaximum" = 100))] f64),
}

/// A destination waypoint that takes effect at `t_s`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// When the waypoint takes effect, s.
    #[schemars(range(min = 0))]
    pub t_s: f64,
    /// Position along x, m.
    pub x: f32,
    /// Position along y, m.
    pub y: f32,
}

/// One obstacle: a shape at a pose, static unless `path` is given.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// A label for events and plots.
    #[serde(default)]
    pub name: Option<String>,
    /// The outline, about the obstacle's origin.
    pub shape: ShapeSpec,
    /// The origin's pose (for a moving obstacle, where it is before its path starts).
    pub at: PoseSpec,
    /// Timed piecewise-linear path of the shape's origin: (t_s, x, y) in time order.
    #[serde(default)]
    pub path: Vec<Waypoint>,
    /// The obstacle is absent until this time, s (it appears suddenly).
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub appears_s: Option<f64>,
}

/// What the recorder keeps.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// One `agents.csv` row per agent every this many ticks (the last tick is always kept).
    #[schemars(range(min = 1))]
    pub record_every_ticks: u32,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { record_every_ticks: 10 }
    }
}
