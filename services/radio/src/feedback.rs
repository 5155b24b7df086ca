//! Which robots stopped answering: a robot that has sent feedback and then says nothing
//! for [`FEEDBACK_TIMEOUT_NS`] while it is commanded is silent (a flat battery, a
//! robot out of radio range, a crashed firmware), until it answers again. A robot never
//! heard from is not reported: not every output has feedback. The radio feeds it only
//! from outputs that answer every command (the built-in simulator, the simulation
//! protocol, the base station): grSim names only robots whose state changed, so its
//! silence says nothing.

use ipc_types::{FEEDBACK_TIMEOUT_NS, MAX_ROBOTS, RobotCommand, RobotFeedbackFrame};

/// When each robot last answered.
#[derive(Clone, Debug, Default)]
pub struct FeedbackWatch {
    last_answer_ns: [Option<u64>; MAX_ROBOTS],
}

impl FeedbackWatch {
    /// A frame of feedback that arrived at `now_ns`.
    pub fn heard(&mut self, feedback: &RobotFeedbackFrame, now_ns: u64) {
        for (last, robot) in self.last_answer_ns.iter_mut().zip(&feedback.robots) {
            if robot.answered != 0 {
                *last = Some(now_ns);
            }
        }
    }

    /// The robots commanded in `commands` that answered once and not in the last
    /// [`FEEDBACK_TIMEOUT_NS`] before `now_ns`, as bits by id.
    pub fn silent(&self, commands: &[RobotCommand; MAX_ROBOTS], now_ns: u64) -> u32 {
        self.last_answer_ns
            .iter()
            .zip(commands)
            .enumerate()
            .filter(|(_, (last, command))| {
                command.active != 0
                    && last.is_some_and(|at| now_ns.saturating_sub(at) > FEEDBACK_TIMEOUT_NS)
            })
            .fold(0, |bits, (id, _)| bits | 1 << id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn a_robot_that_stops_answering_is_silent_after_half_a_second() {
        let mut watch = FeedbackWatch::default();
        let mut commands = [RobotCommand::default(); MAX_ROBOTS];
        for id in [1, 2, 5] {
            commands[id].active = 1;
        }
        let mut feedback = RobotFeedbackFrame::zeroed();
        for id in [1, 2] {
            feedback.robots[id].answered = 1;
        }
        watch.heard(&feedback, 0);
        // Robot 5 was never heard: not reported. 1 and 2 are fine until 0.5 s.
        assert_eq!(watch.silent(&commands, FEEDBACK_TIMEOUT_NS), 0);
        feedback.robots[2].answered = 0;
        watch.heard(&feedback, 400_000_000);
        assert_eq!(watch.silent(&commands, FEEDBACK_TIMEOUT_NS + 1), 1 << 2);
        assert_eq!(watch.silent(&commands, 900_000_001), 1 << 1 | 1 << 2);
        // An uncommanded robot is nobody's concern; an answer clears it.
        commands[1].active = 0;
        assert_eq!(watch.silent(&commands, 900_000_001), 1 << 2);
        feedback.robots[2].answered = 1;
        watch.heard(&feedback, 950_000_000);
        assert_eq!(watch.silent(&commands, 960_000_000), 0);
    }
}
