//! Skills, the middle layer (paper section 6, Table 1): short actions built from
//! primitives plus the computation they need (angles, speed estimates, forecasts of
//! where the ball will be, checks that a primitive is done). The set is Table 1's:
//! DribbleToPosition, ShootToGoal (with [`crate::aim`]'s AimToGoal), PassTo on the
//! floor and lifted, ReceivePass, DeltaDefense, TackleBall and DefendGoal; MoveTo and
//! Stop serve the referee's set pieces.
//!
//! Every skill that plays the ball uses [`kick_ball`]: get behind the ball on the kick
//! line (the planner keeps a small distance from the ball on the way), drive onto it with
//! the dribbler on, turn to the target holding it, and kick when the heading is within
//! tolerance (or kick at first touch when arriving already aligned). At our restarts
//! ([`Situation::one_touch`]) the kick is the only touch: the robot lines up and turns
//! clear of the ball, then kicks as it arrives.

use field::{Field, Side, wrap_angle};
use ipc_types::{KickMode, KickTrigger, Skill};
use nalgebra::{Point2, Vector2};
use robot_model::RobotModel;

use crate::aim::{Aim, aim_to_goal};
use crate::ball::BallMotion;
use crate::config::StrategyConfig;
use crate::primitives::Action;
use crate::scene::{BallView, RobotView, Scene, angle_of, segment_distance, unit};

/// Speed of the last approach onto the ball, m/s (the dribbler catches it below 1.5).
const CONTACT_SPEED_M_S: f64 = 1.2;
/// Extra distance behind the ball where the approach lines up, m.
const LINE_UP_GAP_M: f64 = 0.1;
/// A ball this close to the robot's front point is held, m.
const HOLD_DISTANCE_M: f64 = 0.022;
/// Speed of a ball being carried while dribbling, m/s.
const DRIBBLE_SPEED_M_S: f64 = 1.2;
/// A robot further round the ball than this from behind it catches the ball straight on
/// and turns with it, degrees.
const CAPTURE_FROM_SIDE_DEG: f64 = 60.0;
/// Below this the ball counts as lying still, m/s.
const STILL_BALL_M_S: f64 = 0.3;

/// What every skill reads: the field, our robots' model, the settings and the scene.
#[derive(Clone, Copy)]
pub struct Situation<'a> {
    /// The field.
    pub field: &'a Field,
    /// Our robots.
    pub model: &'a RobotModel,
    /// The settings.
    pub config: &'a StrategyConfig,
    /// How the ball rolls.
    pub ball: &'a BallMotion,
    /// The checked world, our frame.
    pub scene: &'a Scene,
    /// We take a restart (kickoff, free kick): the kicker may touch the ball once, with
    /// the kick itself, and must not catch, carry or push it first (the double touch of
    /// the rules, section 8.2).
    pub one_touch: bool,
    /// The ball is out of play as rules 8.4.1.1 count it (STOP, a kick-off or free kick
    /// not yet taken): every robot keeps the rules' distance from their defense area.
    pub out_of_play: bool,
}

impl<'a> Situation<'a> {
    /// The situation of normal play (not a restart of ours).
    pub fn new(
        field: &'a Field,
        model: &'a RobotModel,
        config: &'a StrategyConfig,
        ball: &'a BallMotion,
        scene: &'a Scene,
    ) -> Self {
        Self {
            field,
            model,
            config,
            ball,
            scene,
            one_touch: false,
            out_of_play: false,
        }
    }

    /// Distance from a robot's centre to a ball at its front, m.
    pub fn front(&self) -> f64 {
        self.model.front_distance + f64::from(self.field.size.ball_radius)
    }

    /// Top speed in play, m/s.
    pub fn max_speed(&self) -> f64 {
        self.config.max_speed_m_s.min(self.model.limits.max_speed)
    }

    /// A robot's hull radius, m.
    pub fn hull(&self) -> f64 {
        self.model.hull_radius
    }

    /// Time `robot` needs to reach `point`, s: a reaction time, then accelerating to
    /// top speed.
    pub fn reach_time(&self, robot: &RobotView, point: Point2<f64>) -> f64 {
        reach_time(
            (point - robot.position).norm(),
            self.max_speed(),
            self.config.acceleration_m_s2,
        ) + self.config.reaction_time_s
    }

    /// True when the ball sits at `robot`'s front (in its dribbler): as the camera sees
    /// it, or as the robot's break beam says.
    pub fn has_ball(&self, robot: &RobotView) -> bool {
        robot.ball_contact
            || self.scene.ball.is_some_and(|ball| {
                let front = robot.position + robot.forward() * self.front();
                (ball.position - front).norm() < HOLD_DISTANCE_M && ball.height < 0.05
            })
    }

    /// Where `robot` can meet the ball: where it lies, or for a rolling ball the first
    /// point of its path the robot reaches in time (inside the walls).
    pub fn intercept(&self, robot: &RobotView, ball: &BallView) -> Point2<f64> {
        if ball.velocity.norm() < STILL_BALL_M_S {
            return ball.position;
        }
        let mut at = ball.position;
        for _ in 0..4 {
            let t = self.reach_time(robot, at);
            at = self.ball.position_after(ball.position, ball.velocity, t);
        }
        let (x, y) = self.field.wall_extent();
        let margin = f64::from(self.field.size.ball_radius);
        Point2::new(
            at.x.clamp(-x + margin, x - margin),
            at.y.clamp(-y + margin, y - margin),
        )
    }

    /// Our robots and theirs, except our robot `except`.
    pub fn obstacles(&self, except: usize) -> impl Iterator<Item = Point2<f64>> + '_ {
        self.scene.obstacles_for(except).map(|r| r.position)
    }

    /// AimToGoal from `ball` at the opponent's goal, with every robot but our `shooter`
    /// as an obstacle.
    pub fn aim(&self, ball: Point2<f64>, shooter: usize, rng: &mut impl rand::Rng) -> Aim {
        aim_to_goal(
            ball,
            self.field.goal_posts(Side::Positive),
            self.obstacles(shooter),
            self.hull() + f64::from(self.field.size.ball_radius),
            f64::from(self.field.size.ball_radius) * 2.0,
            rng,
        )
    }
}

/// Time to cover `distance` from standing, accelerating at `acceleration` to `speed`, s.
pub fn reach_time(distance: f64, speed: f64, acceleration: f64) -> f64 {
    let (speed, acceleration) = (speed.max(0.1), acceleration.max(0.1));
    let ramp = speed * speed / acceleration;
    if distance <= ramp {
        2.0 * (distance / acceleration).sqrt()
    } else {
        2.0 * speed / acceleration + (distance - ramp) / speed
    }
}

/// Kicks the ball toward `target` at `speed` (flat or chipped): the behaviour every
/// skill that plays the ball shares.
pub fn kick_ball(
    s: &Situation,
    robot: &RobotView,
    target: Point2<f64>,
    speed: f64,
    mode: KickMode,
) -> Action {
    kick_ball_within(
        s,
        robot,
        target,
        speed,
        mode,
        s.config.kick_heading_tolerance_deg.to_radians(),
    )
}

/// [`kick_ball`] with the heading tolerance of the kick, rad.
pub fn kick_ball_within(
    s: &Situation,
    robot: &RobotView,
    target: Point2<f64>,
    speed: f64,
    mode: KickMode,
    tolerance: f64,
) -> Action {
    let Some(ball) = s.scene.ball else {
        return Action::stand(robot.position, robot.heading);
    };
    if s.has_ball(robot) && !s.one_touch {
        // Turn with the ball to face the target; the kick adds to the robot's own
        // velocity, so the heading leans against it. Kick once on it, nearly still.
        let wanted = (target - ball.position)
            .try_normalize(1e-9)
            .unwrap_or_else(|| robot.forward());
        let heading = angle_of(compensated(wanted, robot.velocity, speed.max(0.5)));
        let error = wrap_angle(heading - robot.heading).abs();
        // Lean onto the ball so the dribbler keeps it.
        let action =
            Action::move_to(robot.position + robot.forward() * 0.03, heading, 0.3).dribbler(true);
        return if error < tolerance && robot.velocity.norm() < 0.5 {
            action.kick(speed, mode, KickTrigger::OnBreakBeam)
        } else {
            action
        };
    }
    let at = s.intercept(robot, &ball);
    let mut direction = (target - at)
        .try_normalize(1e-9)
        .unwrap_or_else(|| Vector2::new(1.0, 0.0));
    let front = s.front();
    // The line-up point, kept inside the walls (near a wall the kick bends inward).
    let (wx, wy) = s.field.wall_extent();
    let inner = s.hull() + 0.03;
    let mut behind = at - direction * (front + LINE_UP_GAP_M);
    let against_wall = behind.x.abs() > wx - inner || behind.y.abs() > wy - inner;
    if against_wall {
        behind = Point2::new(
            behind.x.clamp(-wx + inner, wx - inner),
            behind.y.clamp(-wy + inner, wy - inner),
        );
        direction = (at - behind).try_normalize(1e-9).unwrap_or(direction);
    }
    let to_ball = at - robot.position;
    let distance = to_ball.norm();
    let facing = to_ball
        .try_normalize(1e-9)
        .map_or(0.0, |d| d.dot(&robot.forward()));
    let behind_line = to_ball
        .try_normalize(1e-9)
        .map_or(0.0, |d| d.dot(&direction));
    let heading = angle_of(direction);
    if behind_line < CAPTURE_FROM_SIDE_DEG.to_radians().cos()
        && (mode != KickMode::None || against_wall)
        && !s.one_touch
    {
        // On the wrong side of the ball: catch it straight on with the dribbler, then
        // turn with it (faster than going round it). A ball by the wall has no room
        // behind it, whatever is to be done with it.
        let straight = to_ball.try_normalize(1e-9).unwrap_or(direction);
        let close = distance < front + 0.25;
        let approach = if close {
            CONTACT_SPEED_M_S
        } else {
            s.max_speed()
        };
        let action = Action::move_to(at + straight * 0.05, angle_of(straight), approach)
            .dribbler(distance < 0.6);
        // A wide tolerance (a clearance) kicks at the first touch when facing near enough.
        return if tolerance > 0.3 && straight.dot(&direction) > tolerance.cos() {
            action.kick(speed, mode, KickTrigger::OnBreakBeam)
        } else {
            action
        };
    }
    let lined_up = distance < front + LINE_UP_GAP_M + 0.08
        && facing > 20f64.to_radians().cos()
        && behind_line > 20f64.to_radians().cos();
    if lined_up {
        // Onto the ball: kick at first touch if already aimed, else catch it (at a
        // restart, turn where it stands instead: the ball is touched once, by the kick).
        let aimed = wrap_angle(heading - robot.heading).abs() < tolerance;
        if s.one_touch && !aimed {
            return Action::move_to(behind, heading, CONTACT_SPEED_M_S).avoid_ball(0.03);
        }
        let action = Action::move_to(at + direction * 0.05, heading, CONTACT_SPEED_M_S)
            .dribbler(!s.one_touch);
        return if aimed {
            action.kick(speed, mode, KickTrigger::OnBreakBeam)
        } else {
            action
        };
    }
    Action::move_to(behind, heading, s.max_speed())
        .avoid_ball(0.06)
        .dribbler(distance < 0.5 && !s.one_touch)
}

/// The direction to kick at `speed` from a robot moving at `velocity` so the ball goes
/// along `wanted` (the kick adds the robot's velocity to the ball's).
pub fn compensated(wanted: Vector2<f64>, velocity: Vector2<f64>, speed: f64) -> Vector2<f64> {
    let along = wanted.dot(&velocity);
    let disc = along * along - velocity.norm_squared() + speed * speed;
    if disc <= 0.0 {
        return wanted;
    }
    let k = along + disc.sqrt();
    (wanted * k - velocity)
        .try_normalize(1e-9)
        .unwrap_or(wanted)
}

/// ShootToGoal: AimToGoal from the ball, then [`kick_ball`] at the aim point.
pub fn shoot_to_goal(s: &Situation, robot: &RobotView, aim: &Aim) -> Action {
    // A narrow gap asks for a precise heading.
    let tolerance = s
        .config
        .kick_heading_tolerance_deg
        .to_radians()
        .min(if aim.open { aim.open_rad / 4.0 } else { 0.025 })
        .max(0.025);
    kick_ball_within(
        s,
        robot,
        aim.target,
        s.config.shot_speed_m_s.min(s.model.limits.max_kick_speed),
        KickMode::Flat,
        tolerance,
    )
    .skill(Skill::ShootToGoal)
}

/// How a pass travels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    /// Rolled along the floor.
    Floor,
    /// Chipped over robots.
    Lift,
}

/// PassTo (floor or lift): a kick timed so the ball reaches `point` at the receiving
/// speed (floor), or lands short of it (lift).
pub fn pass_to(s: &Situation, robot: &RobotView, point: Point2<f64>, kind: PassKind) -> Action {
    let from = s.scene.ball.map_or(robot.position, |b| b.position);
    let distance = (point - from).norm();
    match kind {
        PassKind::Floor => {
            let (speed, _) = s.ball.floor_pass(
                distance,
                s.config.pass_arrival_speed_m_s,
                s.model.limits.max_kick_speed,
            );
            kick_ball(s, robot, point, speed, KickMode::Flat).skill(Skill::PassToFloor)
        }
        PassKind::Lift => {
            let landing = (distance * LIFT_LANDING).min(lift_range(s));
            let speed = s.ball.chip_for(landing);
            kick_ball(s, robot, point, speed, KickMode::Chip).skill(Skill::PassToLift)
        }
    }
}

/// A lift pass lands this fraction of the way to the receiver (it hops and rolls on).
pub const LIFT_LANDING: f64 = 0.85;

/// Farthest a chip lands, m.
pub fn lift_range(s: &Situation) -> f64 {
    let v = s.model.limits.max_chip_speed;
    v * v / crate::ball::GRAVITY
}

/// ReceivePass: wait at `point` facing the ball; once the ball rolls toward the robot,
/// step onto its path and catch it with the dribbler.
pub fn receive_pass(s: &Situation, robot: &RobotView, point: Point2<f64>) -> Action {
    let Some(ball) = s.scene.ball else {
        return Action::move_to(point, robot.heading, s.max_speed()).skill(Skill::ReceivePass);
    };
    let speed = ball.velocity.norm();
    if speed > 0.5 {
        let along = ball.velocity / speed;
        let ahead = (robot.position - ball.position).dot(&along);
        if ahead > 0.0 {
            // Onto the ball's path where the robot already is along it, facing the ball:
            // the ball comes to the dribbler (a point further on would keep receding).
            let centre = ball.position + along * ahead.max(s.front());
            return Action::move_to(centre, angle_of(-along), s.max_speed())
                .dribbler(true)
                .skill(Skill::ReceivePass);
        }
    }
    Action::move_to(point, angle_of(ball.position - point), s.max_speed())
        .dribbler((ball.position - robot.position).norm() < 0.6)
        .skill(Skill::ReceivePass)
}

/// DribbleToPosition: carry the ball in the dribbler so it ends at `point`.
pub fn dribble_to_position(s: &Situation, robot: &RobotView, point: Point2<f64>) -> Action {
    if !s.has_ball(robot) {
        // Catch it first, facing where it goes.
        return kick_ball(s, robot, point, 0.0, KickMode::None)
            .no_kick()
            .skill(Skill::DribbleToPosition);
    }
    let to = point - robot.position;
    let heading = if to.norm() > 0.05 {
        angle_of(to)
    } else {
        robot.heading
    };
    let centre = point - unit(heading) * s.front();
    Action::move_to(centre, heading, DRIBBLE_SPEED_M_S)
        .dribbler(true)
        .skill(Skill::DribbleToPosition)
}

/// TackleBall: go to the ball and kick it away from our goal, toward `away`.
pub fn tackle_ball(s: &Situation, robot: &RobotView, away: Point2<f64>) -> Action {
    kick_ball_within(s, robot, away, 4.0, KickMode::Flat, CLEAR_TOLERANCE_RAD)
        .skill(Skill::TackleBall)
}

/// Heading tolerance of a clearance: anything roughly away will do, rad.
pub const CLEAR_TOLERANCE_RAD: f64 = 0.8;

/// A clearance: a chip toward `target`, kicked at the first touch when roughly facing it.
pub fn clear_to(s: &Situation, robot: &RobotView, target: Point2<f64>) -> Action {
    let speed = s.model.limits.max_chip_speed;
    kick_ball_within(s, robot, target, speed, KickMode::Chip, CLEAR_TOLERANCE_RAD)
        .skill(Skill::PassToLift)
}

/// The two DeltaDefense places: just outside our defense area, on the lines from the
/// ball to the points a quarter of the goal's width either side of its centre; with the
/// goalkeeper behind them on the centre line they form the paper's triangle. Index 0 is
/// the one at larger y. Kept a robot's width plus a margin apart.
pub fn delta_positions(s: &Situation) -> [Point2<f64>; 2] {
    let field = s.field;
    let ball = s.scene.ball.map_or(Point2::new(0.0, 0.0), |b| b.position);
    let grow = s.hull() + s.config.defense_area_margin_m + 0.03;
    let goal = field.goal_center(Side::Negative);
    let quarter = field.half_goal_width() / 2.0;
    let mut places = [1.0, -1.0].map(|sign| {
        let aim = Point2::new(goal.x, sign * quarter);
        exit_point(field, aim, ball, grow)
    });
    // Never on top of each other.
    let apart = 2.0 * s.hull() + 0.04;
    let gap = places[0] - places[1];
    if gap.norm() < apart {
        let mid = nalgebra::center(&places[0], &places[1]);
        let across = (ball - goal)
            .try_normalize(1e-9)
            .map_or(Vector2::new(0.0, 1.0), |d| Vector2::new(-d.y, d.x));
        let across = if across.y < 0.0 { -across } else { across };
        places = [mid + across * apart / 2.0, mid - across * apart / 2.0];
        for place in &mut places {
            *place = field.outside_defense_area(Side::Negative, *place, grow);
        }
        if (places[0] - places[1]).norm() < apart {
            // Pushed onto one point of the area's edge: side by side along that edge.
            let front_x = -field.half_length() + f64::from(field.size.defense_area_depth) + grow;
            let along = if (mid.x - front_x).abs() < 0.05 {
                Vector2::new(0.0, 1.0)
            } else {
                Vector2::new(1.0, 0.0)
            };
            let mid = field.outside_defense_area(Side::Negative, mid, grow);
            places = [mid + along * apart / 2.0, mid - along * apart / 2.0];
            if places[0].y < places[1].y {
                places.swap(0, 1);
            }
        }
    }
    places
}

/// Where the segment from `inside` (in our defense area) toward `toward` leaves the
/// defense area grown by `grow`; `toward` itself if it lies inside.
fn exit_point(field: &Field, inside: Point2<f64>, toward: Point2<f64>, grow: f64) -> Point2<f64> {
    let front_x = -field.half_length() + f64::from(field.size.defense_area_depth) + grow;
    let side_y = f64::from(field.size.defense_area_width) / 2.0 + grow;
    let d = toward - inside;
    let mut t = f64::INFINITY;
    if d.x > 1e-9 {
        t = t.min((front_x - inside.x) / d.x);
    }
    if d.y.abs() > 1e-9 {
        t = t.min((side_y.copysign(d.y) - inside.y) / d.y);
    }
    if !t.is_finite() || t > 1.0 {
        // The ball is inside the grown area: stand at its nearest edge.
        return field.outside_defense_area(Side::Negative, toward, grow);
    }
    inside + d * t.max(0.0)
}

/// DeltaDefense for defender `index` (0 or 1): its place in the triangle, facing the ball.
pub fn delta_defense(s: &Situation, robot: &RobotView, index: usize) -> Action {
    let place = delta_positions(s)[index.min(1)];
    let ball = s.scene.ball.map_or(Point2::origin(), |b| b.position);
    let _ = robot;
    Action::move_to(place, angle_of(ball - place), s.max_speed()).skill(Skill::DeltaDefense)
}

/// DefendGoal: the goalkeeper stands just in front of its goal line where the ball's
/// path (a rolling ball) crosses it, else where it hides the most of the goal from the
/// ball, at least `ball_clearance_m` from the ball (the rules' distance at the
/// opponent's restarts).
pub fn defend_goal(s: &Situation, robot: &RobotView, ball_clearance_m: f64) -> Action {
    let place = goalkeeper_position(s, ball_clearance_m);
    let ball = s.scene.ball.map_or(Point2::origin(), |b| b.position);
    let _ = robot;
    Action::move_to(place, angle_of(ball - place), s.max_speed())
        .may_enter_own_defense_area()
        .skill(Skill::DefendGoal)
}

/// The goalkeeper's place, at least `ball_clearance_m` from the ball unless it rolls at
/// the goal.
pub fn goalkeeper_position(s: &Situation, ball_clearance_m: f64) -> Point2<f64> {
    let field = s.field;
    let goal = field.goal_center(Side::Negative);
    let x = goal.x + s.config.goalkeeper_depth_m.max(s.hull());
    let reach = field.half_goal_width() - 0.05;
    let Some(ball) = s.scene.ball else {
        return Point2::new(x, 0.0);
    };
    let mut y = None;
    if ball.velocity.x < -0.5 {
        // A ball rolling at our goal: where it crosses the keeper's line.
        let t = (x - ball.position.x) / ball.velocity.x;
        let cross = ball.position.y + ball.velocity.y * t;
        if t > 0.0 && cross.abs() < field.half_goal_width() + 0.2 {
            y = Some(cross);
        }
    }
    if let Some(y) = y {
        return Point2::new(x, y.clamp(-reach, reach));
    }
    let to = goal - ball.position;
    let on_line = if to.x.abs() > 1e-6 {
        // On the line from the ball to the goal centre.
        ball.position.y + to.y * (x - ball.position.x) / to.x
    } else {
        ball.position.y.signum() * reach
    };
    let on_line = Point2::new(x, on_line.clamp(-reach, reach));
    narrowed_angle(s, ball.position, on_line, ball_clearance_m)
}

/// Where the goalkeeper hides the most of the goal mouth from a shot from `ball`: the
/// point of our defense area (at most half in the goal), `clearance_m` or more from
/// the ball, whose shadow covers most of the mouth as seen from the ball, the nearest
/// to `on_line` of those that cover as much. For a ball in front of the goal that is
/// `on_line`; for a ball by the goal line (a corner, a free kick by our defense area)
/// it is out towards the ball, where the keeper on its line would leave the far side
/// of the goal open.
fn narrowed_angle(
    s: &Situation,
    ball: Point2<f64>,
    on_line: Point2<f64>,
    clearance_m: f64,
) -> Point2<f64> {
    let field = s.field;
    let goal = field.goal_center(Side::Negative);
    if ball.x <= goal.x {
        return on_line;
    }
    let cover = s.hull() + f64::from(field.size.ball_radius);
    let centre = angle_of(goal - ball);
    let [low, high] = field
        .goal_posts(Side::Negative)
        .map(|post| wrap_angle(angle_of(post - ball) - centre));
    let (low, high) = (low.min(high), low.max(high));
    let mouth = (high - low).max(1e-9);
    let nearest = clearance_m.max(cover + 0.05);
    let hidden = |at: Point2<f64>| {
        let d = (at - ball).norm();
        if d < nearest {
            return -1.0;
        }
        let half = (cover / d).min(1.0).asin();
        let bearing = wrap_angle(angle_of(at - ball) - centre);
        ((bearing + half).min(high) - (bearing - half).max(low)).max(0.0) / mouth
    };
    let area_x = goal.x + f64::from(field.size.defense_area_depth) - s.hull();
    let area_y = f64::from(field.size.defense_area_width) / 2.0 - s.hull();
    let mut best = (on_line, hidden(on_line));
    if best.1 >= 1.0 {
        // Nothing hides more, nor is nearer: no search.
        return on_line;
    }
    let step = KEEPER_SEARCH_STEP_M;
    let first_x = goal.x + s.hull() / 2.0;
    let columns = ((area_x - first_x) / step).max(0.0) as usize;
    let rows = (2.0 * area_y / step).max(0.0) as usize;
    for i in 0..=columns {
        for j in 0..=rows {
            let at = Point2::new(first_x + step * i as f64, -area_y + step * j as f64);
            let value = hidden(at);
            // Clearly better, or as good and nearer the keeper's line.
            let nearer = (at - on_line).norm() < (best.0 - on_line).norm();
            if value > best.1 + 0.02 || (value > best.1 - 1e-9 && nearer) {
                best = (at, value);
            }
        }
    }
    best.0
}

/// Spacing of the points the goalkeeper's place is chosen among, m.
const KEEPER_SEARCH_STEP_M: f64 = 0.04;

/// Whether a floor pass from `from` to `to` passes no robot of theirs closer than a
/// hull and a ball radius plus `margin`.
pub fn floor_lane_clear(s: &Situation, from: Point2<f64>, to: Point2<f64>, margin: f64) -> bool {
    let clearance = s.hull() + f64::from(s.field.size.ball_radius) + margin;
    s.scene
        .theirs
        .iter()
        .all(|r| segment_distance(r.position, from, to).0 > clearance)
}

/// Whether a chip landing at `landing` m along `from`→`to` clears every robot of theirs
/// on the way.
pub fn lift_lane_clear(s: &Situation, from: Point2<f64>, to: Point2<f64>, landing: f64) -> bool {
    let clearance = s.hull() + f64::from(s.field.size.ball_radius);
    let over = s.model.height + 0.05;
    s.scene.theirs.iter().all(|r| {
        let (d, t) = segment_distance(r.position, from, to);
        if d > clearance {
            return true;
        }
        let along = t * (to - from).norm();
        along > 0.2 && along < landing && BallMotion::chip_height(landing, along) > over
    })
}
