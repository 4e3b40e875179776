//! Sensing: a 2D LiDAR cast through the obstacle `Bvh`, cropped to the field of view and
//! clustered into obstacle detections with left and right edges (paper Fig. 2, Table 1); the rest
//! of the sweep watched for moving obstacles.

mod components;
mod coverage;
mod lidar;
mod systems;
mod track;

pub use components::{Detection, Detections, Edge, RangingParams, SensorState, scanning};
pub use coverage::{COVERAGE_CELL_M, Coverage};
pub use lidar::{Cluster, InView, ScanPoint, cluster_points, cluster_points_into, scan, scan_into, watch_scan, watch_scan_into};
pub use systems::{RunSeed, SensingPlugin};
pub use track::{Track, TrackRoom, TrackScan, TrackerParams, Tracks, WATCH_TRACK_IDS, WatchTracks};
