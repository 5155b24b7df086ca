//! What comes back from the robots' side, whatever the output, turned into the
//! `feedback` topic's [`RobotFeedbackFrame`]: the radio publishes it for grSim, the
//! simulation protocol and the base station (the built-in simulator publishes its own).
//!
//! Each source fills only what it really says:
//!
//! | output | answered | ball contact | kicker charged | battery | errors |
//! |---|---|---|---|---|---|
//! | grSim (`Robots_Status`) | robots named (only those whose state changed) | `infrared` | no | no | no |
//! | simulation (`RobotControlResponse`) | robots named (every robot commanded) | `dribbler_ball_contact`, where sent | no | no | no |
//! | base station (reply packet) | the record's answered flag | break beam | yes | yes | yes |
//!
//! A field a source does not give stays 0. grSim's kick flags say a kick happened,
//! not that the kicker is charged, so they are not used. Values hold from the robot's
//! latest answer; `answered` is set only in the frame after an answer.

use ipc_types::{MAX_ROBOTS, RobotFeedback, RobotFeedbackFrame};
use ssl_proto::robot_feedback::RobotReport;

use crate::base_station::RobotReply;

/// What one reply says of one robot; `None` is "not said".
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Heard {
    /// The robot, 0..=15.
    pub id: u32,
    /// The ball at its kicker.
    pub ball_contact: Option<bool>,
    /// Its kicker charged.
    pub kicker_charged: Option<bool>,
    /// Battery charge, 0..=1.
    pub battery: Option<f32>,
    /// Bits of `ipc_types::feedback_errors`.
    pub errors: Option<u32>,
}

impl From<RobotReport> for Heard {
    fn from(report: RobotReport) -> Self {
        Self {
            id: report.id,
            ball_contact: report.ball_contact,
            ..Self::default()
        }
    }
}

impl Heard {
    /// What a base-station record says; `None` for a robot that did not answer.
    pub fn from_base_station(reply: &RobotReply) -> Option<Self> {
        reply.answered.then(|| Self {
            id: u32::from(reply.id),
            ball_contact: Some(reply.ball_contact),
            kicker_charged: Some(reply.kicker_charged),
            battery: Some(f32::from(reply.battery) / 255.0),
            errors: Some(u32::from(reply.errors)),
        })
    }
}

/// One received reply.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reply {
    /// The robots that answered.
    pub robots: Vec<Heard>,
    /// Errors the simulator reports (unsupported features), as `code: message`.
    pub simulator_errors: Vec<String>,
}

/// A datagram or serial packet that was not a reply; names the source and what was
/// wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what} from {from}: {reason}")]
pub struct BadReply {
    /// The message expected, e.g. `grSim robot status`.
    pub what: &'static str,
    /// Where it came from (an address or a device).
    pub from: String,
    /// What was wrong.
    pub reason: String,
}

/// Each robot's latest answer, gathered between frames.
#[derive(Clone, Debug, Default)]
pub struct Gathered {
    robots: [RobotFeedback; MAX_ROBOTS],
    /// Robots that answered since the last frame, as bits by id.
    answered: u32,
}

impl Gathered {
    /// Takes what `heard` says; ids beyond the team's are ignored (the decoders reject
    /// them already).
    pub fn heard(&mut self, heard: &Heard) {
        let Some(robot) = self.robots.get_mut(heard.id as usize) else {
            return;
        };
        self.answered |= 1 << heard.id;
        let flag = |value: bool| u32::from(value);
        if let Some(contact) = heard.ball_contact {
            robot.ball_contact = flag(contact);
        }
        if let Some(charged) = heard.kicker_charged {
            robot.kicker_charged = flag(charged);
        }
        if let Some(battery) = heard.battery {
            robot.battery = battery;
        }
        if let Some(errors) = heard.errors {
            robot.errors = errors;
        }
    }

    /// Writes the frame of what was heard (`answered` for the robots that answered
    /// since the last frame) and starts the next.
    pub fn write_frame(&mut self, frame: &mut RobotFeedbackFrame) {
        for (id, (out, robot)) in frame.robots.iter_mut().zip(&self.robots).enumerate() {
            *out = RobotFeedback {
                answered: u32::from(self.answered & 1 << id != 0),
                ..*robot
            };
        }
        self.answered = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn values_hold_and_answered_lasts_one_frame() {
        let mut gathered = Gathered::default();
        gathered.heard(&Heard {
            id: 2,
            ball_contact: Some(true),
            ..Heard::default()
        });
        let mut frame = RobotFeedbackFrame::zeroed();
        gathered.write_frame(&mut frame);
        assert_eq!(
            (frame.robots[2].answered, frame.robots[2].ball_contact),
            (1, 1)
        );
        assert_eq!(frame.robots[3], RobotFeedback::default());
        gathered.write_frame(&mut frame);
        assert_eq!(
            (frame.robots[2].answered, frame.robots[2].ball_contact),
            (0, 1),
            "the latest answer holds; answered only once"
        );
        // Unsaid fields keep their value; said ones change.
        gathered.heard(&Heard {
            id: 2,
            battery: Some(0.5),
            ..Heard::default()
        });
        gathered.write_frame(&mut frame);
        assert_eq!(frame.robots[2].ball_contact, 1);
        assert_eq!(frame.robots[2].battery, 0.5);
        gathered.heard(&Heard {
            id: 99,
            ..Heard::default()
        });
    }

    #[test]
    fn a_base_station_robot_that_did_not_answer_says_nothing() {
        let silent = RobotReply {
            id: 4,
            answered: false,
            ball_contact: true,
            ..RobotReply::default()
        };
        assert_eq!(Heard::from_base_station(&silent), None);
        let heard = Heard::from_base_station(&RobotReply {
            answered: true,
            kicker_charged: true,
            battery: 255,
            errors: 4,
            ..silent
        })
        .expect("answered");
        assert_eq!(heard.battery, Some(1.0));
        assert_eq!(heard.errors, Some(ipc_types::feedback_errors::BATTERY_LOW));
    }
}
