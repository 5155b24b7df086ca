//! What the league's two simulator protocols say back about the robots: grSim's
//! `Robots_Status` (sent to the team's status port, 30011 blue, 30012 yellow) and the
//! simulation protocol's `RobotControlResponse` (the answer to each `RobotControl`, on
//! the same socket). The radio decodes them here into [`RobotReport`]s; the built-in
//! simulator, answering as grSim and the ER-Force simulator do, builds the messages
//! ([`crate::grsim::RobotsStatus`], [`crate::simulation::RobotControlResponse`])
//! itself.
//!
//! What each gives, and nothing more:
//!
//! - grSim: per robot whose state changed since its last status, `infrared` (the ball
//!   in front of the kicker, which is ball contact) and `flat_kick`/`chip_kick` (the
//!   kicker fired within its last ten steps: a kick happened, not whether the kicker is
//!   charged). Robots whose state did not change are not named, so silence says nothing
//!   about a robot.
//! - The simulation protocol: per robot commanded in the `RobotControl` answered,
//!   `dribbler_ball_contact` (optional) and simulator-specific `custom` data (ignored),
//!   plus the simulator's errors (unsupported features).
//!
//! Neither reports a battery, a kicker charge or robot faults.

use prost::Message;

use crate::grsim::RobotsStatus;
use crate::simulation::RobotControlResponse;

/// Robot ids a team can have: 0..=15.
const MAX_ID: u32 = ipc_types::MAX_ROBOTS as u32 - 1;

/// What a reply says of one robot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RobotReport {
    /// The robot, 0..=15.
    pub id: u32,
    /// Whether the ball is at its kicker, where the reply says.
    pub ball_contact: Option<bool>,
    /// Whether it kicked (flat or chip) within the last moments, where the reply says
    /// (grSim's kick flags).
    pub kicked: Option<bool>,
}

/// A `RobotControlResponse`'s content.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ControlResponse {
    /// The robots it names, in its order.
    pub robots: Vec<RobotReport>,
    /// The simulator's errors, each as `code: message`.
    pub errors: Vec<String>,
}

/// Why a reply was not taken; names what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum FeedbackError {
    /// The bytes are not the message.
    #[error("malformed {message}: {source}")]
    Malformed {
        /// The message expected.
        message: &'static str,
        /// What prost said.
        source: prost::DecodeError,
    },
    /// A robot id beyond the 16 a team can have.
    #[error("{message} names robot id {id}, out of range (0..=15)")]
    RobotId {
        /// The message.
        message: &'static str,
        /// The id on the wire.
        id: i64,
    },
}

fn check_id(message: &'static str, id: i64) -> Result<u32, FeedbackError> {
    u32::try_from(id)
        .ok()
        .filter(|&id| id <= MAX_ID)
        .ok_or(FeedbackError::RobotId { message, id })
}

/// The robots a grSim `Robots_Status` datagram names.
pub fn grsim_status(bytes: &[u8]) -> Result<Vec<RobotReport>, FeedbackError> {
    const MESSAGE: &str = "grSim Robots_Status";
    let status = RobotsStatus::decode(bytes).map_err(|source| FeedbackError::Malformed {
        message: MESSAGE,
        source,
    })?;
    status
        .robots_status
        .iter()
        .map(|robot| {
            Ok(RobotReport {
                id: check_id(MESSAGE, i64::from(robot.robot_id))?,
                ball_contact: Some(robot.infrared),
                kicked: Some(robot.flat_kick || robot.chip_kick),
            })
        })
        .collect()
}

/// The robots and errors of a simulation protocol `RobotControlResponse` datagram.
pub fn robot_control_response(bytes: &[u8]) -> Result<ControlResponse, FeedbackError> {
    const MESSAGE: &str = "RobotControlResponse";
    let response =
        RobotControlResponse::decode(bytes).map_err(|source| FeedbackError::Malformed {
            message: MESSAGE,
            source,
        })?;
    let robots = response
        .feedback
        .iter()
        .map(|robot| {
            Ok(RobotReport {
                id: check_id(MESSAGE, i64::from(robot.id))?,
                ball_contact: robot.dribbler_ball_contact,
                kicked: None,
            })
        })
        .collect::<Result<_, FeedbackError>>()?;
    let errors = response
        .errors
        .iter()
        .map(|error| format!("{}: {}", error.code(), error.message()))
        .collect();
    Ok(ControlResponse { robots, errors })
}
