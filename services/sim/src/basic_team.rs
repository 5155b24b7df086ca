//! The built-in basic team: the opponent every match in the simulator plays against,
//! and the baseline later experiments compare with. It is frozen: its behaviour is
//! pinned by its own tests, so results from different days remain comparable.
//!
//! Roles by id: the referee's goalkeeper stays on its goal line between the ball and the
//! goal; the two lowest other ids are defenders standing on the line from their goal
//! centre to the ball, just outside the defense area; the next one is the attacker,
//! which drives behind the ball and shoots at the opponent's goal; any others hold
//! formation points in their own half that follow the ball's y. It obeys the referee:
//! HALT stops it, STOP keeps it 0.5 m from the ball below 1.5 m/s, kickoffs and free
//! kicks are positioned for, and only the goalkeeper enters its defense area. It knows
//! the true state of the world (it is part of the simulator).

use field::{Field, Side, wrap_angle};
use ipc_types::{KickTrigger, RefereeCommand as Command, TeamColor};
use nalgebra::{Point2, Rotation2, Vector2};
use robot_model::BodyVelocity;

use crate::physics::Kick;
use crate::referee::command_team;

/// Top speed of the basic team, m/s.
const MAX_SPEED: f64 = 2.0;
/// Top speed under STOP, m/s (the rules allow 1.5).
const STOP_SPEED: f64 = 1.4;
/// Distance kept from the ball when the rules ask for 0.5 m.
const BALL_CLEARANCE: f64 = 0.6;
/// Proportional gain from position error to speed, 1/s.
const POSITION_GAIN: f64 = 3.0;
/// Proportional gain from heading error to turn rate, 1/s.
const HEADING_GAIN: f64 = 4.0;
/// Flat kick speed of the attacker's shots, m/s.
const SHOT_SPEED: f64 = 5.0;
/// How far robots keep from a defense area they may not enter (a hull radius and a
/// centimetre), m.
const ROBOT_CLEARANCE: f64 = 0.1;
/// Lateral spacing of the two defenders, m.
const DEFENDER_SPACING: f64 = 0.12;

/// What the basic team sees of one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeenRobot {
    /// Id.
    pub id: u32,
    /// Centre.
    pub position: Point2<f64>,
    /// Heading.
    pub heading: f64,
}

/// What the basic team needs to know of the game.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Situation {
    /// The referee's command.
    pub command: Command,
    /// Whether the ball is in play.
    pub in_play: bool,
    /// The half the basic team defends.
    pub own_side: Side,
    /// The basic team's goalkeeper id.
    pub goalkeeper: u32,
    /// The ball.
    pub ball: Point2<f64>,
}

/// A command for one robot of the basic team.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Order {
    /// The robot.
    pub id: u32,
    /// Body velocity for its firmware.
    pub velocity: BodyVelocity,
    /// Its kick request.
    pub kick: Kick,
}

/// Which job a robot of the basic team has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Guards the goal from the goal line.
    GoalKeeper,
    /// Blocks the line from the ball to the goal; the index spreads the two.
    Defender(usize),
    /// Goes for the ball and shoots.
    Attacker,
    /// Holds a formation point; the index chooses it.
    Support(usize),
}

/// The basic team of one colour.
#[derive(Clone, Debug)]
pub struct BasicTeam {
    /// Its colour.
    pub color: TeamColor,
}

impl BasicTeam {
    /// The basic team playing `color`.
    pub fn new(color: TeamColor) -> Self {
        Self { color }
    }

    /// Roles for the robots with `ids` (ascending), given the goalkeeper id.
    pub fn roles(ids: &[u32], goalkeeper: u32) -> Vec<(u32, Role)> {
        let mut field_players = 0;
        ids.iter()
            .map(|&id| {
                let role = if id == goalkeeper {
                    Role::GoalKeeper
                } else {
                    let role = match field_players {
                        0 | 1 => Role::Defender(field_players),
                        2 => Role::Attacker,
                        n => Role::Support(n - 3),
                    };
                    field_players += 1;
                    role
                };
                (id, role)
            })
            .collect()
    }

    /// Where a robot of `role` wants to be, and which way it wants to face.
    pub fn target(
        &self,
        field: &Field,
        situation: &Situation,
        role: Role,
        robot: &SeenRobot,
    ) -> (Point2<f64>, f64) {
        let own_goal = field.goal_center(situation.own_side);
        let their_goal = field.goal_center(situation.own_side.opposite());
        let ball = situation.ball;
        let face_ball = |from: Point2<f64>| {
            let d = ball - from;
            d.y.atan2(d.x)
        };
        let ours = command_team(situation.command) == Some(self.color);
        let kickoff = matches!(
            situation.command,
            Command::PrepareKickoffYellow | Command::PrepareKickoffBlue
        ) || (situation.command == Command::NormalStart && !situation.in_play);
        let target = match role {
            Role::GoalKeeper => {
                let x = own_goal.x - situation.own_side.sign() * 0.15;
                let reach = field.half_goal_width() - 0.1;
                // Where the line from the ball to the goal centre crosses the keeper's line.
                let toward = own_goal - ball;
                let y = if toward.x.abs() > 1e-6 {
                    ball.y + toward.y * (x - ball.x) / toward.x
                } else {
                    ball.y
                };
                Point2::new(x, y.clamp(-reach, reach))
            }
            Role::Defender(index) => {
                let distance = f64::from(field.size.defense_area_depth) + 0.3;
                let direction = (ball - own_goal)
                    .try_normalize(1e-9)
                    .unwrap_or_else(|| Vector2::new(-situation.own_side.sign(), 0.0));
                let across = Vector2::new(-direction.y, direction.x);
                let offset = if index == 0 { 1.0 } else { -1.0 } * DEFENDER_SPACING;
                let mut at = own_goal + direction * distance + across * offset;
                // Never touching the defense area: step out along the line if it bends in.
                while field.in_defense_area(situation.own_side, at, ROBOT_CLEARANCE) {
                    at += direction * 0.05;
                }
                at
            }
            Role::Attacker => {
                let shot = (their_goal - ball)
                    .try_normalize(1e-9)
                    .unwrap_or_else(|| Vector2::new(-situation.own_side.sign(), 0.0));
                // Near a line the spot behind the ball may be off the field: approach
                // from inside instead, and kick along that line.
                let behind = field.clamp_inside(ball - shot * 0.25, 0.1);
                let approach = (ball - behind).try_normalize(1e-9).unwrap_or(shot);
                let to_ball = ball - robot.position;
                let aligned = (robot.position - behind).norm() < 0.08
                    || (to_ball.norm() < 0.35
                        && to_ball
                            .try_normalize(1e-9)
                            .is_some_and(|d| d.dot(&approach) > 0.95));
                let may_play = situation.in_play
                    || (ours
                        && matches!(
                            situation.command,
                            Command::NormalStart
                                | Command::DirectFreeYellow
                                | Command::DirectFreeBlue
                        ));
                if may_play && aligned {
                    ball + approach * 0.2
                } else {
                    behind
                }
            }
            Role::Support(index) => {
                let row = (index / 2) as f64;
                let column = if index % 2 == 0 { 1.0 } else { -1.0 };
                let x = own_goal.x * (0.45 - 0.15 * row);
                let y = column * field.half_width() * 0.55 + ball.y * 0.3;
                Point2::new(
                    x,
                    y.clamp(-field.half_width() + 0.3, field.half_width() - 0.3),
                )
            }
        };
        let heading = match role {
            Role::Attacker => {
                let d =
                    ball - field.clamp_inside(ball - (their_goal - ball).normalize() * 0.25, 0.1);
                d.y.atan2(d.x)
            }
            _ => face_ball(target),
        };
        let mut target = target;
        // Kickoff: everybody in the own half, outside the centre circle, but the taker.
        if kickoff {
            let taker = ours && role == Role::Attacker;
            let limit = if taker {
                0.0
            } else {
                field.size.center_circle_radius as f64 + 0.15
            };
            let inward = -situation.own_side.sign();
            if target.x * inward > -limit {
                target.x = -inward * limit;
            }
            if !taker && target.coords.norm() < limit {
                target = Point2::new(-inward * limit, target.y);
            }
        }
        // Keep away from the ball when the rules ask for it.
        let keep_away = situation.command == Command::Stop
            || (!situation.in_play && !ours && command_team(situation.command).is_some());
        if keep_away && role != Role::GoalKeeper {
            let from_ball = target - ball;
            if from_ball.norm() < BALL_CLEARANCE {
                let away = from_ball
                    .try_normalize(1e-9)
                    .unwrap_or_else(|| (own_goal - ball).normalize());
                target = ball + away * BALL_CLEARANCE;
            }
        }
        // Only the goalkeeper enters the own defense area; nobody the other one.
        if role != Role::GoalKeeper {
            for side in [Side::Negative, Side::Positive] {
                target = field.outside_defense_area(side, target, ROBOT_CLEARANCE);
            }
        }
        (field.clamp_inside(target, 0.1), heading)
    }

    /// Commands for every robot in `robots`.
    pub fn orders(&self, field: &Field, situation: &Situation, robots: &[SeenRobot]) -> Vec<Order> {
        let ids: Vec<u32> = robots.iter().map(|r| r.id).collect();
        let roles = Self::roles(&ids, situation.goalkeeper);
        let halted = situation.command == Command::Halt;
        let max_speed = if situation.command == Command::Stop {
            STOP_SPEED
        } else {
            MAX_SPEED
        };
        robots
            .iter()
            .zip(roles)
            .map(|(robot, (id, role))| {
                let idle = Kick {
                    flat_speed: 0.0,
                    chip_speed: 0.0,
                    trigger: KickTrigger::StandDown,
                };
                if halted {
                    return Order {
                        id,
                        velocity: BodyVelocity::default(),
                        kick: idle,
                    };
                }
                let (target, heading) = self.target(field, situation, role, robot);
                let mut velocity = (target - robot.position) * POSITION_GAIN;
                if velocity.norm() > max_speed {
                    velocity *= max_speed / velocity.norm();
                }
                let turn = (wrap_angle(heading - robot.heading) * HEADING_GAIN).clamp(-6.0, 6.0);
                let local = Rotation2::new(-robot.heading) * velocity;
                let shoots = role == Role::Attacker
                    && situation.command != Command::Stop
                    && (situation.in_play || command_team(situation.command) == Some(self.color));
                Order {
                    id,
                    velocity: BodyVelocity {
                        forward: local.x,
                        left: local.y,
                        angular: turn,
                    },
                    kick: if shoots {
                        Kick {
                            flat_speed: SHOT_SPEED,
                            chip_speed: 0.0,
                            trigger: KickTrigger::OnBreakBeam,
                        }
                    } else {
                        idle
                    },
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use field::FieldConfig;

    fn situation(ball: Point2<f64>, command: Command) -> Situation {
        Situation {
            command,
            in_play: true,
            own_side: Side::Negative,
            goalkeeper: 0,
            ball,
        }
    }

    fn at(id: u32, x: f64, y: f64) -> SeenRobot {
        SeenRobot {
            id,
            position: Point2::new(x, y),
            heading: 0.0,
        }
    }

    #[test]
    fn roles_follow_the_ids() {
        let roles = BasicTeam::roles(&[0, 1, 2, 3, 4, 5], 2);
        assert_eq!(
            roles,
            vec![
                (0, Role::Defender(0)),
                (1, Role::Defender(1)),
                (2, Role::GoalKeeper),
                (3, Role::Attacker),
                (4, Role::Support(0)),
                (5, Role::Support(1)),
            ]
        );
    }

    #[test]
    fn defenders_stand_between_ball_and_goal() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Blue);
        let goal = field.goal_center(Side::Negative);
        let defenders = |ball: Point2<f64>| {
            let s = situation(ball, Command::ForceStart);
            let (a, _) = team.target(&field, &s, Role::Defender(0), &at(1, 0.0, 0.0));
            let (b, _) = team.target(&field, &s, Role::Defender(1), &at(2, 0.0, 0.0));
            (a, b)
        };
        // Ball straight ahead: 1.3 m out (depth + 0.3), 0.12 m either side of the line.
        let (a, b) = defenders(Point2::origin());
        assert!((a - Point2::new(-3.2, 0.12)).norm() < 1e-9, "{a}");
        assert!((b - Point2::new(-3.2, -0.12)).norm() < 1e-9, "{b}");
        for ball in [
            Point2::new(-1.0, 2.0),
            Point2::new(2.0, -2.5),
            Point2::new(-3.0, -2.8),
        ] {
            let (a, b) = defenders(ball);
            let line = (ball - goal).normalize();
            for defender in [a, b] {
                let along = (defender - goal).dot(&line);
                let across = (defender - goal).perp(&line).abs();
                assert!(
                    (across - 0.12).abs() < 1e-9,
                    "ball {ball}: {defender} off its line"
                );
                assert!(
                    (1.3 - 1e-9..=1.3 + 0.3).contains(&along),
                    "ball {ball}: {along} m out"
                );
                assert!(
                    !field.in_defense_area(Side::Negative, defender, 0.09),
                    "{defender}"
                );
            }
            assert!((a - b).norm() >= 0.2, "defenders overlap");
        }
    }

    #[test]
    fn goalkeeper_guards_the_line_to_the_ball() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Blue);
        let (keeper, _) = team.target(
            &field,
            &situation(Point2::new(-2.5, 1.0), Command::ForceStart),
            Role::GoalKeeper,
            &at(0, -4.3, 0.0),
        );
        // On x = -4.35, on the line from (-2.5, 1) to (-4.5, 0): y = 0.075.
        assert!(
            (keeper.x + 4.35).abs() < 1e-9 && (keeper.y - 0.075).abs() < 1e-9,
            "{keeper}"
        );
        let (wide, _) = team.target(
            &field,
            &situation(Point2::new(-4.0, 2.9), Command::ForceStart),
            Role::GoalKeeper,
            &at(0, -4.3, 0.0),
        );
        assert!((wide.y - 0.4).abs() < 1e-9, "{wide}");
    }

    #[test]
    fn attacker_lines_up_behind_the_ball_toward_their_goal() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Blue);
        let ball = Point2::new(1.0, 1.0);
        let (target, heading) = team.target(
            &field,
            &situation(ball, Command::ForceStart),
            Role::Attacker,
            &at(3, -1.0, -1.0),
        );
        let shot = (field.goal_center(Side::Positive) - ball).normalize();
        assert!((target - (ball - shot * 0.25)).norm() < 1e-9, "{target}");
        assert!((heading - shot.y.atan2(shot.x)).abs() < 1e-9);
        let orders = team.orders(
            &field,
            &situation(ball, Command::ForceStart),
            &[
                at(0, -4.3, 0.0),
                at(1, -3.0, 0.5),
                at(2, -3.0, -0.5),
                at(3, -1.0, -1.0),
            ],
        );
        assert_eq!(orders[3].kick.trigger, KickTrigger::OnBreakBeam);
        assert_eq!(orders[0].kick.trigger, KickTrigger::StandDown);
    }

    #[test]
    fn attacker_takes_a_kick_from_the_touch_line_from_inside_the_field() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Blue);
        let ball = Point2::new(1.73, 2.8);
        let s = situation(ball, Command::ForceStart);
        let (behind, heading) = team.target(&field, &s, Role::Attacker, &at(3, 0.0, 0.0));
        assert!(field.contains(behind) && behind.y <= 2.9, "{behind}");
        // Once there, it drives through the ball along the same line.
        let arrived = SeenRobot {
            id: 3,
            position: behind,
            heading,
        };
        let (through, _) = team.target(&field, &s, Role::Attacker, &arrived);
        let along = (through - ball).normalize();
        let facing = Vector2::new(heading.cos(), heading.sin());
        assert!(
            along.dot(&facing) > 0.999,
            "drives {along} but faces {facing}"
        );
    }

    #[test]
    fn obeys_halt_and_stop() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Yellow);
        let robots = [
            at(0, -4.3, 0.0),
            at(1, 1.0, 0.1),
            at(2, -3.0, 0.5),
            at(3, 0.5, 0.0),
        ];
        let halted = team.orders(
            &field,
            &situation(Point2::new(1.2, 0.0), Command::Halt),
            &robots,
        );
        assert!(halted.iter().all(|o| o.velocity == BodyVelocity::default()));
        let mut stop = situation(Point2::new(1.2, 0.0), Command::Stop);
        stop.in_play = false;
        for (id, role) in BasicTeam::roles(&[0, 1, 2, 3], 0) {
            let robot = robots[id as usize];
            let (target, _) = team.target(&field, &stop, role, &robot);
            if role != Role::GoalKeeper {
                assert!((target - stop.ball).norm() >= 0.5, "{role:?} at {target}");
            }
        }
        for order in team.orders(&field, &stop, &robots) {
            let v = order.velocity;
            assert!(v.forward.hypot(v.left) <= 1.5, "{order:?}");
            assert_eq!(order.kick.trigger, KickTrigger::StandDown);
        }
    }

    #[test]
    fn kickoff_positions_are_in_the_own_half() {
        let field = FieldConfig::default().field();
        let team = BasicTeam::new(TeamColor::Yellow);
        let mut s = situation(Point2::origin(), Command::PrepareKickoffBlue);
        s.in_play = false;
        for (id, role) in BasicTeam::roles(&[0, 1, 2, 3, 4, 5], 0) {
            let (target, _) = team.target(&field, &s, role, &at(id, 1.0, 0.0));
            assert!(target.x <= -0.5, "{role:?} at {target}");
        }
    }
}
