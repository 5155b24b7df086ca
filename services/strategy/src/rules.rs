//! The league's rules applied to every task (section 2 of the paper names the referee;
//! the rules are the league's): HALT stands every robot still; STOP keeps every robot
//! [`StrategyConfig::stop_ball_distance_m`](crate::config::StrategyConfig) (the rules'
//! 0.5 m plus a margin) from the ball below `stop_speed_m_s` (the rules' 1.5 m/s) with
//! no kicks; at kickoffs every robot is in our half and outside the centre circle but our
//! kicker; the opponent's free kicks and ball placement keep the same distance; at
//! penalties every robot but the kicker and the goalkeepers is 1 m behind the ball; our
//! ball placement carries the ball to the referee's point and lets go; only the
//! goalkeeper enters our defense area and nobody enters theirs, nor comes within 0.2 m
//! of it out of running play.

use field::{Field, Side};
use ipc_types::{Role, Skill, task_flags};
use nalgebra::{Point2, Vector2};

use crate::game::{Game, Next, RefereeView};
use crate::primitives::Action;
use crate::roles::{Assignment, Slot};
use crate::scene::{RobotView, angle_of};
use crate::skills::{self, Situation};

/// A placed ball this close to its target is let go, m.
const PLACED_M: f64 = 0.08;
/// How far the placer's hull stands from a placed ball, m: the rules' 0.05 m, the game
/// controller's 0.05 m measuring margin, and 0.05 m to spare.
const PLACED_CLEARANCE_M: f64 = 0.15;
/// A placer slower than this holds the ball still enough to let go, m/s.
const PLACEMENT_STILL_M_S: f64 = 0.05;
/// How far outside the field lines a target may lie, m.
const OUTSIDE_LINES_M: f64 = 0.25;
/// Time left of our free kick below which the kicker kicks at once, s.
const RESTART_HURRY_S: f64 = 2.0;
/// Distance from their defense area out of running play beyond the rules' (8.4.1.1), m.
const THEIR_AREA_SPARE_M: f64 = 0.05;
/// Distance kept behind the ball at a penalty beyond the rules' 1 m, m.
const PENALTY_MARGIN_M: f64 = 0.15;

/// `point` where a robot may stand: inside the field lines (a little inside), out of
/// both defense areas with a hull and a margin to spare (the goalkeeper may use ours),
/// and the rules' distance from theirs while the ball is out of play.
pub fn legal_place(s: &Situation, point: Point2<f64>, goalkeeper: bool) -> Point2<f64> {
    // A little outside the lines at most (to play a ball on a line from outside).
    let (wx, wy) = s.field.wall_extent();
    let inner = s.hull() + 0.05;
    let (x, y) = (
        (s.field.half_length() + OUTSIDE_LINES_M).min(wx - inner),
        (s.field.half_width() + OUTSIDE_LINES_M).min(wy - inner),
    );
    let mut p = Point2::new(
        finite_or(point.x, 0.0).clamp(-x, x),
        finite_or(point.y, 0.0).clamp(-y, y),
    );
    let grow = s.hull() + s.config.defense_area_margin_m;
    let theirs = if s.out_of_play {
        grow.max(s.hull() + Field::OUT_OF_PLAY_AREA_DISTANCE_M + THEIR_AREA_SPARE_M)
    } else {
        grow
    };
    p = s.field.outside_defense_area(Side::Positive, p, theirs);
    if !goalkeeper {
        p = s.field.outside_defense_area(Side::Negative, p, grow);
    }
    p
}

fn finite_or(v: f64, or: f64) -> f64 {
    if v.is_finite() { v } else { or }
}

/// `point`, moved out of the circle of `radius` around `centre` and kept legal: the
/// nearest legal point on a slightly larger circle when the two disagree.
pub fn outside_circle(
    s: &Situation,
    point: Point2<f64>,
    centre: Point2<f64>,
    radius: f64,
    goalkeeper: bool,
) -> Point2<f64> {
    let mut p = legal_place(s, point, goalkeeper);
    for _ in 0..3 {
        let from = p - centre;
        if from.norm() >= radius {
            return p;
        }
        let away = from.try_normalize(1e-9).unwrap_or_else(|| {
            (s.field.goal_center(Side::Negative) - centre)
                .try_normalize(1e-9)
                .unwrap_or(Vector2::new(-1.0, 0.0))
        });
        p = legal_place(s, centre + away * (radius + 0.01), goalkeeper);
    }
    if (p - centre).norm() >= radius {
        return p;
    }
    // Try points around the circle, nearest to the wanted one first.
    let mut best: Option<(f64, Point2<f64>)> = None;
    for k in 0..36 {
        let angle = f64::from(k) * std::f64::consts::TAU / 36.0;
        let candidate = legal_place(
            s,
            centre + Vector2::new(angle.cos(), angle.sin()) * (radius + 0.05),
            goalkeeper,
        );
        if (candidate - centre).norm() >= radius {
            let d = (candidate - point).norm();
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, candidate));
            }
        }
    }
    best.map_or(p, |(_, c)| c)
}

/// `point` moved out of the circles of `radius` around both `centres`, the second one
/// last (the one that matters more).
fn outside_both_circles(
    s: &Situation,
    point: Point2<f64>,
    centres: [Point2<f64>; 2],
    radius: f64,
    goalkeeper: bool,
) -> Point2<f64> {
    let [first, second] = centres;
    let p = outside_circle(s, point, first, radius, goalkeeper);
    outside_circle(s, p, second, radius, goalkeeper)
}

/// Where to head on the way from `from` to `to` to keep out of the circle of `radius`
/// around `centre`: `to` when the straight way clears the circle, else the tangent point
/// on `to`'s side of a slightly larger circle (straight out first from inside it).
fn detour(from: Point2<f64>, to: Point2<f64>, centre: Point2<f64>, radius: f64) -> Point2<f64> {
    if crate::scene::segment_distance(centre, from, to).0 >= radius {
        return to;
    }
    let wide = radius + 0.1;
    let out = from - centre;
    let d = out.norm();
    if d < wide {
        let away = out
            .try_normalize(1e-9)
            .or_else(|| (from - to).try_normalize(1e-9))
            .unwrap_or(Vector2::new(-1.0, 0.0));
        return centre + away * (wide + 0.05);
    }
    let (cos, sin) = ((wide / d).acos().cos(), (wide / d).acos().sin());
    let unit = out / d;
    let tangent = |side: f64| {
        centre
            + Vector2::new(
                unit.x * cos - side * unit.y * sin,
                side * unit.x * sin + unit.y * cos,
            ) * wide
    };
    let (left, right) = (tangent(1.0), tangent(-1.0));
    if (left - to).norm() <= (right - to).norm() {
        left
    } else {
        right
    }
}

/// Where the `index`-th robot over `max_allowed_bots` leaves the field: outside our
/// touch line by the halfway line, where the robot handler takes it off (0.3 m apart,
/// all within 1 m of the halfway line).
pub fn bench_spot(s: &Situation, index: usize) -> Point2<f64> {
    let boundary = f64::from(s.field.size.boundary_width);
    let y = -(s.field.half_width() + (boundary / 2.0).max(s.hull() + 0.02));
    Point2::new(-0.2 - 0.3 * (index % 3) as f64, y)
}

/// A robot over `max_allowed_bots`: it leaves the field at its [`bench_spot`].
pub fn bench(s: &Situation, index: Option<usize>) -> Action {
    let target = bench_spot(s, index.unwrap_or(0));
    Action::move_to(target, std::f64::consts::FRAC_PI_2, s.max_speed().min(1.5))
        .avoid_ball(s.config.stop_ball_distance_m)
        .skill(Skill::MoveTo)
        .role(Role::None)
}

/// `play` (what the role wants in normal play), shaped by the game state and the rules.
pub fn obey(
    s: &Situation,
    view: &RefereeView,
    robot: &RobotView,
    slot: Slot,
    play: Action,
    assignment: &Assignment,
) -> Action {
    let goalkeeper = slot.role == Role::GoalKeeper;
    let kicker = slot.role == Role::Attacker;
    let ball = s.scene.ball.map(|b| b.position);
    let face_ball = |at: Point2<f64>| ball.map_or(robot.heading, |b| angle_of(b - at));
    let stop_distance = s.config.stop_ball_distance_m.max(0.5);
    // Stand between the ball (or where the referee will put it) and our goal, at the
    // distance the rules ask.
    let guard_ball = || {
        let b = view.designated.or(ball).unwrap_or_else(Point2::origin);
        let toward = (s.field.goal_center(Side::Negative) - b)
            .try_normalize(1e-9)
            .unwrap_or(Vector2::new(-1.0, 0.0));
        let at = b + toward * (stop_distance + 0.1);
        Action::move_to(at, face_ball(at), s.max_speed()).skill(Skill::MoveTo)
    };
    // Kickoff positions: all in our half outside the centre circle, the kicker facing
    // the ball from just outside it.
    let kickoff_positions = |play: Action| {
        let wanted = if kicker {
            Point2::new(-(f64::from(s.field.size.center_circle_radius) + 0.3), 0.0)
        } else {
            play.target()
        };
        let at = own_half_outside_circle(s, wanted, goalkeeper);
        let plays_ball = matches!(
            Skill::from_repr(play.task.skill),
            Some(
                Skill::ShootToGoal
                    | Skill::PassToFloor
                    | Skill::PassToLift
                    | Skill::DribbleToPosition
                    | Skill::TackleBall
            )
        );
        let mut a = if kicker || plays_ball {
            Action::move_to(at, face_ball(at), s.max_speed()).skill(Skill::MoveTo)
        } else {
            play
        };
        a.set_target(at);
        a.no_kick().dribbler(false)
    };
    let action = match view.game {
        Game::Halt => return Action::stand(robot.position, robot.heading).role(slot.role),
        Game::Play => play,
        // The STOP before a kickoff is the time to take its positions (`next_command`);
        // before a free kick the kicker keeps guarding (standing behind the ball as seen
        // from their goal instead was no better over seeded matches).
        Game::Stop => match view.next {
            Some(Next::Kickoff { .. }) => kickoff_positions(play),
            _ if kicker => guard_ball(),
            _ => play,
        },
        Game::Kickoff { ours, prepare } => {
            if ours && kicker {
                if prepare {
                    let b = ball.unwrap_or_else(Point2::origin);
                    let at = Point2::new(b.x.min(0.0) - s.front() - 0.12, b.y);
                    Action::move_to(at, 0.0, s.max_speed())
                        .avoid_ball(0.05)
                        .skill(Skill::MoveTo)
                } else {
                    play
                }
            } else {
                kickoff_positions(play)
            }
        }
        Game::FreeKick { ours, .. } => {
            let hurry = view
                .action_time_left_s
                .is_some_and(|left| left < RESTART_HURRY_S);
            if ours && kicker && hurry {
                // Kick now, roughly toward their goal, rather than lose the free kick.
                skills::tackle_ball(s, robot, s.field.goal_center(Side::Positive))
            } else if ours {
                play
            } else if kicker {
                guard_ball()
            } else {
                play
            }
        }
        Game::Penalty { ours, prepare } => {
            let b = ball.unwrap_or_else(|| {
                s.field
                    .penalty_mark(if ours { Side::Positive } else { Side::Negative })
            });
            if goalkeeper {
                if ours {
                    play
                } else {
                    // On the goal line until the kick.
                    let keeper = skills::goalkeeper_position(s, 0.0);
                    let at = Point2::new(-s.field.half_length() + s.hull() * 0.5, keeper.y);
                    Action::move_to(at, 0.0, s.max_speed())
                        .may_enter_own_defense_area()
                        .skill(Skill::DefendGoal)
                }
            } else if ours && kicker {
                if prepare {
                    let at = Point2::new(b.x - s.front() - 0.12, b.y);
                    Action::move_to(at, 0.0, s.max_speed())
                        .avoid_ball(0.05)
                        .skill(Skill::MoveTo)
                } else {
                    play
                }
            } else {
                // Everybody else 1 m behind the ball, as the kicker faces.
                let (limit, behind_sign) = if ours {
                    (b.x - 1.0 - PENALTY_MARGIN_M - s.hull(), -1.0)
                } else {
                    (b.x + 1.0 + PENALTY_MARGIN_M + s.hull(), 1.0)
                };
                let mut at = play.target();
                if (at.x - limit) * behind_sign < 0.0 {
                    at.x = limit;
                }
                at = legal_place(s, at, false);
                if (at.x - limit) * behind_sign < 0.0 {
                    at.x = limit;
                }
                Action::move_to(at, face_ball(at), s.max_speed()).skill(Skill::MoveTo)
            }
        }
        Game::Placement { ours, target } => {
            if ours && kicker {
                return place_ball(s, robot, target).role(slot.role);
            }
            let b = ball.unwrap_or(target);
            let mut at = play.target();
            // Clear of the ball and of the line it is carried along.
            let (d, t) = crate::scene::segment_distance(at, b, target);
            if d < stop_distance {
                let closest = b + (target - b) * t;
                let away = (at - closest)
                    .try_normalize(1e-9)
                    .unwrap_or(Vector2::new(0.0, 1.0));
                at = closest + away * (stop_distance + 0.05);
            }
            let at = outside_both_circles(s, at, [target, b], stop_distance, goalkeeper);
            // Around the ball, not through it, on the way.
            let mut a = Action::move_to(at, face_ball(at), s.max_speed())
                .skill(Skill::MoveTo)
                .avoid_ball(stop_distance - s.hull().min(stop_distance));
            if goalkeeper {
                a = a.may_enter_own_defense_area();
            }
            a
        }
    };
    let _ = assignment;
    constrain(s, view, robot, action, goalkeeper).role(slot.role)
}

/// Our ball placement: catch the ball, carry it to `target` slowing down on the way,
/// stop there, and let go only when robot and ball are still (a ball let go in motion
/// rolls on past the point); then stand clear as the game controller asks.
fn place_ball(s: &Situation, robot: &RobotView, target: Point2<f64>) -> Action {
    let Some(ball) = s.scene.ball else {
        return Action::stand(robot.position, robot.heading);
    };
    let to_go = (ball.position - target).norm();
    let held = s.has_ball(robot);
    if to_go < PLACED_M && (!held || robot.velocity.norm() < PLACEMENT_STILL_M_S) {
        // Let go and stand clear.
        let away = (robot.position - ball.position)
            .try_normalize(1e-9)
            .unwrap_or(Vector2::new(-1.0, 0.0));
        let at = ball.position + away * (s.hull() + PLACED_CLEARANCE_M);
        return Action::move_to(at, angle_of(ball.position - at), 0.5)
            .dribbler(false)
            .skill(Skill::MoveTo)
            .may_enter_own_defense_area();
    }
    // The defense area rules hold in running play only: a ball by our area is fetched
    // from inside it.
    skills::dribble_to_position(s, robot, target)
        .limit_speed((0.2 + 1.5 * to_go).min(1.0))
        .may_enter_own_defense_area()
}

/// `wanted` in our half (the whole robot) and outside the centre circle.
fn own_half_outside_circle(s: &Situation, wanted: Point2<f64>, goalkeeper: bool) -> Point2<f64> {
    let margin = s.hull() + 0.05;
    let mut p = legal_place(s, wanted, goalkeeper);
    p.x = p.x.min(-margin);
    let radius = f64::from(s.field.size.center_circle_radius) + margin;
    if p.coords.norm() < radius {
        let away = if p.coords.norm() > 1e-6 {
            p.coords.normalize()
        } else {
            Vector2::new(-1.0, 0.0)
        };
        p = Point2::from(away * (radius + 0.01));
        p.x = p.x.min(-margin);
        if p.coords.norm() < radius {
            p = Point2::new(-(radius + 0.01), p.y);
        }
    }
    p
}

/// What holds for every task in `view.game`: no kick or dribbler when we may not play
/// the ball; the distance from the ball and the speed limit when the rules ask; the
/// defense areas; a target inside the walls.
fn constrain(
    s: &Situation,
    view: &RefereeView,
    robot: &RobotView,
    mut action: Action,
    goalkeeper: bool,
) -> Action {
    let game = view.game;
    if !game.may_play_ball() {
        action = action.no_kick().dribbler(false);
    }
    let ball = s.scene.ball.map(|b| b.position);
    let mut target = legal_place(s, action.target(), goalkeeper);
    if game.keep_away()
        && let Some(ball) = ball
    {
        let distance = s.config.stop_ball_distance_m.max(0.5);
        // Also clear of where the referee will put the ball before the restart, and
        // around it on the way (the planner keeps clear of the ball only): a ball pushed
        // away during the STOP comes back there.
        let spot = view.designated.unwrap_or(ball);
        target = outside_both_circles(s, target, [spot, ball], distance, goalkeeper);
        if (spot - ball).norm() > s.hull() {
            target = legal_place(
                s,
                detour(robot.position, target, spot, distance),
                goalkeeper,
            );
        }
        // The planner keeps the hull this far from the ball: the centre stays `distance` away.
        action = action.avoid_ball(distance - s.hull().min(distance));
    }
    if s.out_of_play {
        action.task.flags |= task_flags::KEEP_OFF_THEIR_DEFENSE_AREA;
    }
    action.set_target(target);
    if game == Game::Stop {
        action = action.limit_speed(s.config.stop_speed_m_s.min(1.5));
    }
    if goalkeeper {
        action = action.may_enter_own_defense_area();
    } else {
        action.task.flags &= !task_flags::MAY_ENTER_OWN_DEFENSE_AREA;
    }
    action.task.flags &= !task_flags::MAY_ENTER_THEIR_DEFENSE_AREA;
    action
}
