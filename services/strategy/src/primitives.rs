//! Primitives, the lowest layer (paper section 6): actions that switch a hardware module
//! or hand a pose to the planner: kick with a strength, dribbler on or off, rotate to a
//! heading, move to a position (through the path planner, which avoids obstacles).
//!
//! An [`Action`] is one robot's `RobotTask` built from primitives; skills combine them.

use ipc_types::{KickMode, KickTrigger, RobotTask, Role, Skill, task_flags};
use nalgebra::Point2;

/// One robot's task, built from primitives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    /// The task as the planner gets it.
    pub task: RobotTask,
}

impl Action {
    /// Move to `position` and hold `heading` there, at most `max_speed` m/s (the planner
    /// finds the path).
    pub fn move_to(position: Point2<f64>, heading: f64, max_speed: f64) -> Self {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        Self {
            task: RobotTask {
                active: 1,
                skill: Skill::MoveTo as u32,
                target_position: [finite(position.x) as f32, finite(position.y) as f32],
                target_heading: field::wrap_angle(finite(heading)) as f32,
                max_speed: finite(max_speed).max(0.0) as f32,
                ..RobotTask::default()
            },
        }
    }

    /// Stand still where the robot is.
    pub fn stand(position: Point2<f64>, heading: f64) -> Self {
        Self::move_to(position, heading, 0.0).skill(Skill::Stop)
    }

    /// Rotate to `heading` (at the current target).
    pub fn rotate_to(mut self, heading: f64) -> Self {
        if heading.is_finite() {
            self.task.target_heading = field::wrap_angle(heading) as f32;
        }
        self
    }

    /// Kick at `speed` m/s, flat or chipped, when `trigger` says.
    pub fn kick(mut self, speed: f64, mode: KickMode, trigger: KickTrigger) -> Self {
        let speed = if speed.is_finite() {
            speed.max(0.0)
        } else {
            0.0
        };
        self.task.kick_speed = speed as f32;
        self.task.kick_mode = mode as u32;
        self.task.kick_trigger = trigger as u32;
        self
    }

    /// No kick.
    pub fn no_kick(mut self) -> Self {
        self.task.kick_speed = 0.0;
        self.task.kick_mode = KickMode::None as u32;
        self.task.kick_trigger = KickTrigger::StandDown as u32;
        self
    }

    /// Dribbler on (full speed) or off.
    pub fn dribbler(mut self, on: bool) -> Self {
        self.task.dribbler = if on { 1.0 } else { 0.0 };
        self
    }

    /// Keep `distance` m from the ball on the way (0: none).
    pub fn avoid_ball(mut self, distance: f64) -> Self {
        self.task.ball_avoid_distance = if distance.is_finite() {
            distance.max(0.0) as f32
        } else {
            0.0
        };
        self
    }

    /// Speed limit, m/s (only ever lowered).
    pub fn limit_speed(mut self, max_speed: f64) -> Self {
        if max_speed.is_finite() {
            self.task.max_speed = self.task.max_speed.min(max_speed.max(0.0) as f32);
        }
        self
    }

    /// Names the skill the action belongs to.
    pub fn skill(mut self, skill: Skill) -> Self {
        self.task.skill = skill as u32;
        self
    }

    /// Names the role the action belongs to.
    pub fn role(mut self, role: Role) -> Self {
        self.task.role = role as u32;
        self
    }

    /// Lets the robot into our own defense area (the goalkeeper).
    pub fn may_enter_own_defense_area(mut self) -> Self {
        self.task.flags |= task_flags::MAY_ENTER_OWN_DEFENSE_AREA;
        self
    }

    /// The target position.
    pub fn target(&self) -> Point2<f64> {
        Point2::new(
            f64::from(self.task.target_position[0]),
            f64::from(self.task.target_position[1]),
        )
    }

    /// Moves the target to `position`.
    pub fn set_target(&mut self, position: Point2<f64>) {
        if position.x.is_finite() && position.y.is_finite() {
            self.task.target_position = [position.x as f32, position.y as f32];
        }
    }

    /// True when the action kicks.
    pub fn kicks(&self) -> bool {
        self.task.kick_trigger != KickTrigger::StandDown as u32
    }
}
