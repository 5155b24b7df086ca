//! The tracker: detections to the world the strategy plays on.
//!
//! Vision reports, per camera and image, where it saw the ball and each robot, with
//! noise, misses and false positives, in the field-fixed frame with teams by colour.
//! The strategy needs one believable state per object, with velocities, in our frame
//! (x toward the opponent goal, our robots in `ours`), and as it will be when its
//! commands act, not when the camera saw it. So:
//!
//! - [`RobotFilter`] and [`BallFilter`] are Kalman filters (constant velocity for
//!   robots with a wrapped heading; the league's two-phase deceleration and kick
//!   detection for the ball), always in the field-fixed frame;
//! - [`Tracker`] gates outliers, merges cameras, confirms and drops tracks, picks the
//!   ball among candidates, and writes the [`ipc_types::WorldFrame`] in our frame,
//!   predicted by the configured latency;
//! - the league's vision and referee datagrams become the same inputs through
//!   `ssl_proto::decode`, which rejects anything malformed or nonsensical;
//! - [`write_tracked_world`] takes a tracker's already filtered world instead
//!   (`--vision tracked`), only turned into our frame.
//!
//! Everything here is pure: the stage binary owns sockets and shared memory.
//!
//! ```
//! # use bytemuck::Zeroable;
//! use ipc_types::{BallModel, DetectionFrame, TeamColor, WorldFrame};
//! use tracker::{Detections, Tracker, TrackerConfig};
//!
//! let field = field::FieldConfig::default().field();
//! // In the stage: the `[tracker]` section, and the `[field.ball]` model.
//! let mut tracker = Tracker::new(&TrackerConfig::default(), &field, &BallModel::default())?;
//! let frame = DetectionFrame::zeroed(); // from the vision stage
//! tracker.update(&Detections::from(&frame));
//! let mut world = WorldFrame::zeroed(); // a sample to publish
//! tracker.write_world(TeamColor::Yellow, true, &mut world);
//! # Ok::<(), tracker::ConfigError>(())
//! ```

#![forbid(unsafe_code)]

mod ball_filter;
pub mod check;
mod config;
mod detections;
mod kalman;
mod robot_filter;
mod tracked;
mod tracker;

pub use ball_filter::{BallEstimate, BallFilter, BallMatch, BallPhase, BallSettings, TwoPhase};
pub use config::{ConfigError, NetworkInputs, TrackerConfig};
pub use detections::{BallDetection, Detections, RobotDetection};
pub use kalman::Outcome;
pub use robot_filter::{RobotEstimate, RobotFilter, RobotSettings};
pub use tracked::write_tracked_world;
pub use tracker::{Tracker, TrackerStats};
