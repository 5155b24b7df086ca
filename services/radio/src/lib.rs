//! Radio: the planner's commands out to the robots (the built-in simulator, grSim, the
//! league's simulation protocol, or real robots through a base station), within the
//! safety limits; where end-to-end latency is measured.
//!
//! Every frame of commands passes [`safety`] first: each command is clamped to the
//! robot's limits (a NaN becomes a stop), and every robot is sent a stop while the
//! referee halts the game, an operator stop holds (`supervisor halt`), or the
//! [`Watchdog`] sees no commands arriving. Then [`RadioLink`] encodes the frame for the
//! configured output (`ssl_proto::robot_commands` for grSim and the simulation
//! protocol, [`base_station`] for real robots) and sends it. What comes back (grSim's
//! robot status, the simulation protocol's responses, the base station's replies) is
//! read without blocking and published as the `feedback` topic ([`replies`]);
//! [`FeedbackWatch`] reports the robots that stopped answering.

pub mod base_station;
pub mod config;
pub mod feedback;
pub mod link;
pub mod replies;
pub mod safety;

pub use config::{BaseStationConfig, ConfigError, OutputKind, RadioConfig};
pub use feedback::FeedbackWatch;
pub use link::{LinkError, RadioLink};
pub use replies::{BadReply, Gathered, Heard, Reply};
pub use safety::{STOP, SafetyLimits, StopReasons, Watchdog, outgoing};
