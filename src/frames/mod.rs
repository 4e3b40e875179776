//! Translational coordinates (paper Fig. 2): a detection in the leader's frame becomes the same
//! obstacle edge in a follower's frame; each follower's estimate of the reported obstacles'
//! motion; and every agent's obstacle map, fed by translated detections (low-conscious) or by
//! its own sensor (high-conscious).

mod map;
mod motion;
mod systems;
mod translate;

pub use crate::shared::Shared;
pub use map::{MapState, MappedObstacle, ObstacleMap, TrackKey};
pub use motion::{MotionState, MotionTrack, ObstacleMotion};
pub use systems::{FramesPlugin, LeaderEstimate, MapMemory, TranslatedDetections, shadowed_points};
pub use translate::{AgentFrame, TranslatedDetection, polar, translate_detection, translate_edge, world_to_edge};
