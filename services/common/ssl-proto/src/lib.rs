//! The RoboCup Small Size League's standard wire formats, in one place and in both
//! directions.
//!
//! Everything this stack exchanges with the outside world speaks the
//! league's protobuf (proto2) messages over UDP: ssl-vision and the
//! simulators send [`vision::SslWrapperPacket`]s, ssl-game-controller sends
//! [`referee::Referee`] messages, and robots in grSim or the ER-Force
//! simulator are driven by [`grsim::GrSimPacket`] or
//! [`simulation::RobotControl`]. The league's game logs ([`log_file`]) store
//! the same messages. Keeping the `.proto` files, the generated Rust and the
//! conventions of each peer here means every stage reads and writes the same
//! bytes the same way, and wire compatibility (field numbers and types) is
//! checked once, by this crate's tests against hand-assembled bytes:
//!
//! - [`decode`]: checked datagrams to the pipeline's frames (detections, geometry,
//!   referee), every bad value rejected with an error that names it;
//! - [`encode`]: the pipeline's frames to the league's messages;
//! - [`robot_commands`]: robot commands to and from grSim and the simulation protocol;
//! - [`robot_feedback`]: what grSim's robot status and the simulation protocol's
//!   response say of the robots;
//! - [`log_file`]: the league's `SSL_LOG_FILE`; [`udp`]: loopback-safe sockets.
//!
//! The `.proto` files in `proto/` are written from the league's
//! documentation; the Rust is generated at build time by prost-build, fed by
//! protox (pure Rust, so no system `protoc` is needed).
//!
//! # How proto2 maps to Rust
//!
//! prost 0.14 turns a `required` field into a plain field (`f32`, `String`,
//! or the message type itself) and an `optional` field into an `Option`.
//! Enum fields are `i32` with a typed getter of the same name (for example
//! [`referee::Referee::stage`]) that falls back to the default variant for
//! unknown values. Decoding does **not** check that required fields are
//! present: a missing one decodes as its default (`0`, `""`, an empty
//! message), exactly like prost's proto3 handling.
//!
//! Use [`prost::Message`] (re-exported here as [`Message`]) for `decode`
//! and `encode_to_vec`.

pub use prost::{DecodeError, Message};

pub mod decode;
pub mod encode;
pub mod log_file;
pub mod robot_commands;
pub mod robot_feedback;
pub mod team;
pub mod udp;

/// Vision: detection frames, geometry and the wrapper packet that
/// ssl-vision, grSim and the ER-Force simulator multicast
/// (224.5.23.2:10006, simulators 10020). Millimetres and radians on the
/// wire.
pub mod vision {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.vision.rs"));
}

/// Referee: the ssl-game-controller's message (224.5.23.1:10003).
///
/// The nested `Stage` and `Command` enums are re-exported at this level
/// ([`referee::Stage`], [`referee::Command`]) besides prost's
/// `referee::referee::…` paths.
pub mod referee {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.referee.rs"));
    pub use self::referee::{Command, Stage};
}

/// Tracked vision, as autorefs and trackers multicast it (224.5.23.2:10010): one
/// source's filtered world, in metres.
pub mod tracked {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.tracked.rs"));
}

/// The game controller's team protocol messages (TCP port 10008); [`team`] frames,
/// signs and checks them.
pub mod rcon {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.team.rs"));
}

/// grSim's own robot command and replacement packet (UDP port 20011), and its robot
/// status (sent to the team's status port, 30011 blue, 30012 yellow).
/// Velocities m/s and rad/s; replacements metres and degrees.
pub mod grsim {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.grsim.rs"));
}

/// The league's simulation protocol for robot control (ER-Force simulator,
/// grSim): UDP 10301 for blue robots, 10302 for yellow robots; each `RobotControl`
/// is answered with a `RobotControlResponse` on the same socket.
pub mod simulation {
    #![allow(missing_docs, clippy::all, clippy::pedantic)]
    include!(concat!(env!("OUT_DIR"), "/ssl.simulation.rs"));

    /// The `dribbler_speed` (rpm) this stack sends for a dribbler at full speed and
    /// reads as full speed; the protocol leaves the scale to the simulator.
    pub const DRIBBLER_FULL_RPM: f32 = 1000.0;

    /// The `kick_angle` (degrees) of a chip kick; 0 is a flat kick.
    pub const CHIP_ANGLE_DEG: f32 = 45.0;
}
