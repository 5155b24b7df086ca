//! The world as the strategy reasons about it: the `WorldFrame` checked and turned into
//! `nalgebra` points, in our frame (our goal at negative x).
//!
//! A frame can carry anything: a robot or ball with a non-finite coordinate, or one far
//! outside the walls, is treated as not seen, so no NaN ever reaches a decision.
//!
//! Our robots' own word on the ball (the break beam of their feedback) joins the scene
//! where it comes: the camera may not see a ball in the dribbler, the robot feels it.

use field::Field;
use ipc_types::{MAX_ROBOTS, RobotFeedbackFrame, RobotState, WorldFrame};
use nalgebra::{Point2, Vector2};

/// Anything farther than this outside the walls is not believed, m.
const BELIEVABLE_MARGIN_M: f64 = 1.0;
/// Fastest believable robot, m/s.
const MAX_ROBOT_SPEED_M_S: f64 = 10.0;
/// Fastest believable ball, m/s.
const MAX_BALL_SPEED_M_S: f64 = 20.0;

/// One robot, ours or theirs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotView {
    /// Robot id.
    pub id: usize,
    /// Centre.
    pub position: Point2<f64>,
    /// Heading, rad.
    pub heading: f64,
    /// Velocity.
    pub velocity: Vector2<f64>,
    /// The robot reports the ball at its kicker's beam (ours, with feedback).
    pub ball_contact: bool,
}

impl RobotView {
    /// The unit vector the robot faces.
    pub fn forward(&self) -> Vector2<f64> {
        Vector2::new(self.heading.cos(), self.heading.sin())
    }
}

/// The ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallView {
    /// Centre on the carpet.
    pub position: Point2<f64>,
    /// Velocity on the carpet.
    pub velocity: Vector2<f64>,
    /// Height of the centre, m.
    pub height: f64,
}

/// The checked world.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// The ball, if it is seen.
    pub ball: Option<BallView>,
    /// Our robots that are seen, by ascending id.
    pub ours: Vec<RobotView>,
    /// Their robots that are seen, by ascending id.
    pub theirs: Vec<RobotView>,
    /// Time the world is predicted to, s.
    pub time_s: f64,
}

fn finite_point(xy: [f32; 2]) -> Option<Point2<f64>> {
    let p = Point2::new(f64::from(xy[0]), f64::from(xy[1]));
    (p.x.is_finite() && p.y.is_finite()).then_some(p)
}

fn believable(field: &Field, p: Point2<f64>) -> bool {
    let (x, y) = field.wall_extent();
    p.x.abs() <= x + BELIEVABLE_MARGIN_M && p.y.abs() <= y + BELIEVABLE_MARGIN_M
}

fn robot(field: &Field, id: usize, state: &RobotState) -> Option<RobotView> {
    if state.valid == 0 {
        return None;
    }
    let position = finite_point(state.position).filter(|&p| believable(field, p))?;
    let heading = f64::from(state.heading);
    if !heading.is_finite() {
        return None;
    }
    // A bad velocity alone does not hide the robot: it is taken as standing still.
    let velocity = finite_point(state.velocity)
        .map(|v| v.coords)
        .filter(|v| v.norm() <= MAX_ROBOT_SPEED_M_S)
        .unwrap_or_else(Vector2::zeros);
    Some(RobotView {
        id,
        position,
        heading: field::wrap_angle(heading),
        velocity,
        ball_contact: false,
    })
}

impl Scene {
    /// The believable part of `world` on `field`.
    pub fn from_world(field: &Field, world: &WorldFrame) -> Self {
        let collect = |robots: &[RobotState; MAX_ROBOTS]| {
            robots
                .iter()
                .enumerate()
                .filter_map(|(id, state)| robot(field, id, state))
                .collect()
        };
        let ball = (world.ball.valid != 0)
            .then(|| {
                let [x, y, z] = world.ball.position;
                let [vx, vy, _] = world.ball.velocity;
                let position = finite_point([x, y]).filter(|&p| believable(field, p))?;
                let velocity = finite_point([vx, vy])
                    .map(|v| v.coords)
                    .filter(|v| v.norm() <= MAX_BALL_SPEED_M_S)
                    .unwrap_or_else(Vector2::zeros);
                let height = f64::from(z);
                Some(BallView {
                    position,
                    velocity,
                    height: if height.is_finite() { height } else { 0.0 },
                })
            })
            .flatten();
        let time_s = world.predicted_time_ns as f64 / 1e9;
        Self {
            ball,
            ours: collect(&world.ours),
            theirs: collect(&world.theirs),
            time_s,
        }
    }

    /// The scene with our robots' ball contact from `feedback` (robots that answered in
    /// it); without feedback, contact is the camera's alone.
    pub fn with_feedback(mut self, feedback: Option<&RobotFeedbackFrame>) -> Self {
        if let Some(feedback) = feedback {
            for robot in &mut self.ours {
                robot.ball_contact = feedback
                    .robots
                    .get(robot.id)
                    .is_some_and(|f| f.answered != 0 && f.ball_contact != 0);
            }
        }
        self
    }

    /// Our robot `id`, if seen.
    pub fn our(&self, id: usize) -> Option<&RobotView> {
        self.ours.iter().find(|r| r.id == id)
    }

    /// Every robot seen, ours and theirs, except our robot `except`.
    pub fn obstacles_for(&self, except: usize) -> impl Iterator<Item = &RobotView> {
        self.ours
            .iter()
            .filter(move |r| r.id != except)
            .chain(self.theirs.iter())
    }
}

/// `p` as the `[f32; 2]` of a frame.
pub fn to_xy(p: Point2<f64>) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

/// The angle of `v`, rad.
pub fn angle_of(v: Vector2<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// The unit vector at `angle`.
pub fn unit(angle: f64) -> Vector2<f64> {
    Vector2::new(angle.cos(), angle.sin())
}

/// Distance from `p` to the segment `a`-`b`, and the fraction of the way along it of
/// the closest point.
pub fn segment_distance(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> (f64, f64) {
    let along = b - a;
    let length2 = along.norm_squared();
    let t = if length2 > 1e-12 {
        ((p - a).dot(&along) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + along * t - p).norm(), t)
}
