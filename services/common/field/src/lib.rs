//! Field geometry and the dimensions the rules set, shared by every stage: the
//! simulator moves things on it, vision maps pixels onto it, the planner and the
//! strategy keep robots where the rules allow.
//!
//! Coordinates are field-fixed, in metres, origin at the centre, x along the length.
//! Defaults follow the current rules: Division B (9 x 6 m, 6 robots a team) unless
//! Division A (12 x 9 m, 11 robots) is chosen; the paper's 6.1 x 4.0 m field with 5
//! robots is a preset too. Every dimension can be overridden.

#![forbid(unsafe_code)]

pub mod camera;

use ipc_types::{BallModel, FieldSize, TeamColor};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

/// Field presets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Division {
    /// Division A: 12 x 9 m, 11 robots a team.
    A,
    /// Division B: 9 x 6 m, 6 robots a team.
    #[default]
    B,
    /// The paper's field (RoboCup 2012): 6.1 x 4.0 m, 5 robots a team.
    #[serde(rename = "paper")]
    Paper,
}

impl Division {
    /// The field of this preset, in metres.
    pub fn field(self) -> FieldSize {
        let (length, width, goal, defense_depth, defense_width, robots) = match self {
            Self::A => (12.0, 9.0, 1.8, 1.8, 3.6, 11),
            Self::B => (9.0, 6.0, 1.0, 1.0, 2.0, 6),
            Self::Paper => (6.05, 4.05, 0.7, 0.8, 1.75, 5),
        };
        FieldSize {
            field_length: length,
            field_width: width,
            goal_width: goal,
            goal_depth: 0.18,
            goal_height: 0.16,
            boundary_width: if self == Self::Paper { 0.675 } else { 0.7 },
            defense_area_depth: defense_depth,
            defense_area_width: defense_width,
            center_circle_radius: 0.5,
            line_thickness: 0.01,
            goal_center_to_penalty_mark: defense_depth + 1.0,
            ball_radius: 0.0215,
            max_robot_radius: 0.09,
            robots_per_team: robots,
        }
    }
}

/// The field section of the match configuration: a preset and any overrides.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FieldConfig {
    /// The preset: `A`, `B` or `paper`.
    pub division: Division,
    /// Overrides the preset's length, m.
    pub field_length: Option<f32>,
    /// Overrides the preset's width, m.
    pub field_width: Option<f32>,
    /// Overrides the preset's goal width, m.
    pub goal_width: Option<f32>,
    /// Overrides the preset's defense area depth, m.
    pub defense_area_depth: Option<f32>,
    /// Overrides the preset's defense area width, m.
    pub defense_area_width: Option<f32>,
    /// Overrides the preset's boundary width, m.
    pub boundary_width: Option<f32>,
    /// Overrides the preset's robots a team.
    pub robots_per_team: Option<u32>,
    /// The ball model our side assumes where the venue's geometry carries none
    /// (default: the league's typical ball, [`BallModel::LEAGUE`]).
    pub ball: BallModel,
}

impl FieldConfig {
    /// The configured field.
    pub fn field(&self) -> Field {
        let mut size = self.division.field();
        let set = |value: &mut f32, with: Option<f32>| {
            if let Some(with) = with {
                *value = with;
            }
        };
        set(&mut size.field_length, self.field_length);
        set(&mut size.field_width, self.field_width);
        set(&mut size.goal_width, self.goal_width);
        set(&mut size.defense_area_depth, self.defense_area_depth);
        set(&mut size.defense_area_width, self.defense_area_width);
        set(&mut size.boundary_width, self.boundary_width);
        if let Some(robots) = self.robots_per_team {
            size.robots_per_team = robots;
        }
        Field::new(size)
    }

    /// Checks that the overrides describe a field; errors name the key.
    pub fn validate(&self) -> Result<(), String> {
        validate_size(&self.field().size)?;
        validate_ball_model(&self.ball, "field.ball")
    }
}

/// Checks that `size` describes a field: lengths in metres, the goals and defense
/// areas inside it, 1 to [`ipc_types::MAX_ROBOTS`] robots a team. Errors name the key
/// under `[field]`.
pub fn validate_size(size: &FieldSize) -> Result<(), String> {
    let positive = [
        ("field.field_length", size.field_length),
        ("field.field_width", size.field_width),
        ("field.goal_width", size.goal_width),
        ("field.defense_area_depth", size.defense_area_depth),
        ("field.defense_area_width", size.defense_area_width),
        ("field.boundary_width", size.boundary_width),
    ];
    for (key, value) in positive {
        if !(value.is_finite() && value > 0.0 && value < 100.0) {
            return Err(format!("{key} = {value} must be a length in metres"));
        }
    }
    if size.goal_width >= size.field_width {
        return Err("field.goal_width must be less than field.field_width".into());
    }
    if size.defense_area_width >= size.field_width
        || size.defense_area_depth * 2.0 >= size.field_length
    {
        return Err("the defense areas do not fit in the field".into());
    }
    if !(1..=ipc_types::MAX_ROBOTS as u32).contains(&size.robots_per_team) {
        return Err(format!(
            "field.robots_per_team = {} is outside 1..={}",
            size.robots_per_team,
            ipc_types::MAX_ROBOTS
        ));
    }
    Ok(())
}

/// Checks that `model` describes a ball: decelerations negative and at most 100 m/s²,
/// the switch and damping fractions in (0, 1]. Errors name the key under `section`.
pub fn validate_ball_model(model: &BallModel, section: &str) -> Result<(), String> {
    let decelerations = [("acc_slide", model.acc_slide), ("acc_roll", model.acc_roll)];
    for (key, value) in decelerations {
        if !(value.is_finite() && (-100.0..0.0).contains(&value)) {
            return Err(format!(
                "{section}.{key} = {value} must be a negative deceleration in m/s² (at most 100)"
            ));
        }
    }
    let fractions = [
        ("k_switch", model.k_switch),
        ("chip_damping_xy_first_hop", model.chip_damping_xy_first_hop),
        (
            "chip_damping_xy_other_hops",
            model.chip_damping_xy_other_hops,
        ),
        ("chip_damping_z", model.chip_damping_z),
    ];
    for (key, value) in fractions {
        if !(value > 0.0 && value <= 1.0) {
            return Err(format!("{section}.{key} = {value} must be in (0, 1]"));
        }
    }
    Ok(())
}

/// One half of the field, named by the sign of its x.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The half with x < 0.
    Negative,
    /// The half with x > 0.
    Positive,
}

impl Side {
    /// -1 or +1.
    pub fn sign(self) -> f64 {
        match self {
            Self::Negative => -1.0,
            Self::Positive => 1.0,
        }
    }

    /// The other half.
    pub fn opposite(self) -> Self {
        match self {
            Self::Negative => Self::Positive,
            Self::Positive => Self::Negative,
        }
    }

    /// The half `team` defends, from the referee's `blue_team_on_positive_half`.
    pub fn defended_by(team: TeamColor, blue_on_positive_half: bool) -> Self {
        let blue = if blue_on_positive_half {
            Self::Positive
        } else {
            Self::Negative
        };
        match team {
            TeamColor::Blue => blue,
            TeamColor::Yellow => blue.opposite(),
        }
    }
}

/// Converts between the field-fixed frame and our frame, in which x points toward the
/// opponent's goal. The conversion is its own inverse: a half turn, or nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OurFrame {
    turned: bool,
}

impl OurFrame {
    /// Our frame when we defend the goal on `our_side`.
    pub fn defending(our_side: Side) -> Self {
        Self {
            turned: our_side == Side::Positive,
        }
    }

    /// A point in the other frame.
    pub fn point(&self, point: Point2<f64>) -> Point2<f64> {
        if self.turned { -point } else { point }
    }

    /// A direction or velocity in the other frame.
    pub fn vector(&self, vector: Vector2<f64>) -> Vector2<f64> {
        if self.turned { -vector } else { vector }
    }

    /// A heading in the other frame, wrapped to (-pi, pi].
    pub fn heading(&self, heading: f64) -> f64 {
        wrap_angle(if self.turned {
            heading + std::f64::consts::PI
        } else {
            heading
        })
    }
}

/// `angle` wrapped to (-pi, pi].
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    if wrapped == -PI { PI } else { wrapped }
}

/// A straight wall, as a segment; things collide with it as with a capsule of
/// [`Field::WALL_THICKNESS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// One end.
    pub start: Point2<f64>,
    /// The other end.
    pub end: Point2<f64>,
}

impl Wall {
    /// The point of the wall closest to `point`.
    pub fn closest_point(&self, point: Point2<f64>) -> Point2<f64> {
        let along = self.end - self.start;
        let t = (point - self.start).dot(&along) / along.norm_squared().max(f64::EPSILON);
        self.start + along * t.clamp(0.0, 1.0)
    }
}

/// The field with its derived geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The dimensions, as published in `GeometryFrame`.
    pub size: FieldSize,
}

impl Field {
    /// Thickness of the boundary walls and the goal walls, m.
    pub const WALL_THICKNESS: f64 = 0.02;
    /// How far every robot keeps from the opponent's defense area while the ball is out
    /// of play (STOP, a kick-off or free kick not yet taken), m (rules 8.4.1.1).
    pub const OUT_OF_PLAY_AREA_DISTANCE_M: f64 = 0.2;

    /// A field of `size`.
    pub fn new(size: FieldSize) -> Self {
        Self { size }
    }

    /// Half the length, to a goal line.
    pub fn half_length(&self) -> f64 {
        f64::from(self.size.field_length) / 2.0
    }

    /// Half the width, to a touch line.
    pub fn half_width(&self) -> f64 {
        f64::from(self.size.field_width) / 2.0
    }

    /// Half the inner width of a goal.
    pub fn half_goal_width(&self) -> f64 {
        f64::from(self.size.goal_width) / 2.0
    }

    /// Inner depth of a goal.
    pub fn goal_depth(&self) -> f64 {
        f64::from(self.size.goal_depth)
    }

    /// The boundary walls' inner faces: `(half length, half width)` of the rectangle
    /// that contains everything.
    pub fn wall_extent(&self) -> (f64, f64) {
        let boundary = f64::from(self.size.boundary_width);
        (self.half_length() + boundary, self.half_width() + boundary)
    }

    /// True inside the field lines (line included).
    pub fn contains(&self, point: Point2<f64>) -> bool {
        point.x.abs() <= self.half_length() && point.y.abs() <= self.half_width()
    }

    /// Centre of the goal on `side`, on the goal line.
    pub fn goal_center(&self, side: Side) -> Point2<f64> {
        Point2::new(side.sign() * self.half_length(), 0.0)
    }

    /// The two posts of the goal on `side`, on the goal line (inner faces).
    pub fn goal_posts(&self, side: Side) -> [Point2<f64>; 2] {
        let x = side.sign() * self.half_length();
        [
            Point2::new(x, -self.half_goal_width()),
            Point2::new(x, self.half_goal_width()),
        ]
    }

    /// The three walls of the goal on `side`: two sides ending in the posts, and the back.
    pub fn goal_walls(&self, side: Side) -> [Wall; 3] {
        let (x, back) = (
            side.sign() * self.half_length(),
            side.sign() * (self.half_length() + self.goal_depth()),
        );
        let y = self.half_goal_width() + Self::WALL_THICKNESS / 2.0;
        let back_x = back + side.sign() * Self::WALL_THICKNESS / 2.0;
        [
            Wall {
                start: Point2::new(x, -y),
                end: Point2::new(back_x, -y),
            },
            Wall {
                start: Point2::new(x, y),
                end: Point2::new(back_x, y),
            },
            Wall {
                start: Point2::new(back_x, -y),
                end: Point2::new(back_x, y),
            },
        ]
    }

    /// True if `point` is inside the goal on `side` (beyond the goal line, between the
    /// side walls).
    pub fn in_goal(&self, side: Side, point: Point2<f64>) -> bool {
        let beyond = point.x * side.sign() - self.half_length();
        beyond > 0.0 && beyond <= self.goal_depth() && point.y.abs() < self.half_goal_width()
    }

    /// True if `point` is inside the defense area on `side`, grown by `margin` (negative
    /// shrinks it).
    pub fn in_defense_area(&self, side: Side, point: Point2<f64>, margin: f64) -> bool {
        let depth = f64::from(self.size.defense_area_depth) + margin;
        let half_width = f64::from(self.size.defense_area_width) / 2.0 + margin;
        let inward = self.half_length() - point.x * side.sign();
        inward >= -margin && inward <= depth && point.y.abs() <= half_width
    }

    /// `point`, or if it lies in the defense area on `side` grown by `margin`, the
    /// nearest point on that grown area's edge inside the field.
    pub fn outside_defense_area(&self, side: Side, point: Point2<f64>, margin: f64) -> Point2<f64> {
        if !self.in_defense_area(side, point, margin) {
            return point;
        }
        let depth = f64::from(self.size.defense_area_depth) + margin;
        let half_width = f64::from(self.size.defense_area_width) / 2.0 + margin;
        let front_x = side.sign() * (self.half_length() - depth);
        let to_front = (point.x - front_x).abs();
        let to_side = half_width - point.y.abs();
        if to_front <= to_side {
            Point2::new(front_x, point.y)
        } else {
            Point2::new(
                point.x,
                half_width.copysign(if point.y == 0.0 { 1.0 } else { point.y }),
            )
        }
    }

    /// The penalty mark on `side`.
    pub fn penalty_mark(&self, side: Side) -> Point2<f64> {
        Point2::new(
            side.sign() * (self.half_length() - f64::from(self.size.goal_center_to_penalty_mark)),
            0.0,
        )
    }

    /// `point` moved inside the field lines by at least `margin`.
    pub fn clamp_inside(&self, point: Point2<f64>, margin: f64) -> Point2<f64> {
        Point2::new(
            point
                .x
                .clamp(-self.half_length() + margin, self.half_length() - margin),
            point
                .y
                .clamp(-self.half_width() + margin, self.half_width() - margin),
        )
    }

    /// Unit vector from `from` toward the goal on `side`'s centre.
    pub fn toward_goal(&self, from: Point2<f64>, side: Side) -> Vector2<f64> {
        (self.goal_center(side) - from)
            .try_normalize(f64::EPSILON)
            .unwrap_or_else(|| Vector2::new(side.sign(), 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn divisions_follow_the_rules() {
        let a = Division::A.field();
        assert_eq!(
            (a.field_length, a.field_width, a.robots_per_team),
            (12.0, 9.0, 11)
        );
        assert_eq!((a.defense_area_width, a.defense_area_depth), (3.6, 1.8));
        let b = Division::B.field();
        assert_eq!(
            (b.field_length, b.field_width, b.robots_per_team),
            (9.0, 6.0, 6)
        );
        assert_eq!((b.goal_width, b.defense_area_width), (1.0, 2.0));
        let paper = Division::Paper.field();
        assert_eq!((paper.robots_per_team, paper.field_width), (5, 4.05));
    }

    #[test]
    fn overrides_apply_and_bad_ones_are_named() {
        let config = FieldConfig {
            field_length: Some(10.0),
            robots_per_team: Some(8),
            ..FieldConfig::default()
        };
        assert_eq!(config.field().size.field_length, 10.0);
        assert_eq!(config.field().size.robots_per_team, 8);
        assert_eq!(config.validate(), Ok(()));
        let bad = FieldConfig {
            goal_width: Some(f32::NAN),
            ..FieldConfig::default()
        };
        assert!(bad.validate().unwrap_err().contains("field.goal_width"));
        let crowded = FieldConfig {
            robots_per_team: Some(17),
            ..FieldConfig::default()
        };
        assert!(crowded.validate().unwrap_err().contains("robots_per_team"));
    }

    #[test]
    fn defense_areas_and_goals() {
        let field = FieldConfig::default().field();
        assert!(field.in_defense_area(Side::Negative, Point2::new(-4.2, 0.9), 0.0));
        assert!(!field.in_defense_area(Side::Negative, Point2::new(-3.4, 0.0), 0.0));
        assert!(field.in_defense_area(Side::Negative, Point2::new(-3.4, 0.0), 0.2));
        assert!(!field.in_defense_area(Side::Positive, Point2::new(-4.2, 0.0), 0.0));
        assert!(field.in_goal(Side::Positive, Point2::new(4.6, 0.3)));
        assert!(!field.in_goal(Side::Positive, Point2::new(4.6, 0.6)));
        assert!(!field.in_goal(Side::Positive, Point2::new(4.4, 0.0)));
        assert_eq!(
            field.goal_posts(Side::Positive),
            [Point2::new(4.5, -0.5), Point2::new(4.5, 0.5)]
        );
        assert_eq!(field.penalty_mark(Side::Negative), Point2::new(-2.5, 0.0));
        let walls = field.goal_walls(Side::Negative);
        assert!(walls[2].start.x < -4.5 - 0.18);
    }

    #[test]
    fn sides_and_our_frame() {
        assert_eq!(Side::defended_by(TeamColor::Blue, true), Side::Positive);
        assert_eq!(Side::defended_by(TeamColor::Yellow, true), Side::Negative);
        assert_eq!(Side::defended_by(TeamColor::Blue, false), Side::Negative);
        assert_eq!(Side::defended_by(TeamColor::Yellow, false), Side::Positive);
        let ours = OurFrame::defending(Side::Positive);
        assert_eq!(ours.point(Point2::new(1.0, 2.0)), Point2::new(-1.0, -2.0));
        assert!((ours.heading(0.5) - (0.5 - std::f64::consts::PI)).abs() < 1e-12);
        let same = OurFrame::defending(Side::Negative);
        assert_eq!(same.point(Point2::new(1.0, 2.0)), Point2::new(1.0, 2.0));
        assert_eq!(wrap_angle(3.0 * std::f64::consts::PI), std::f64::consts::PI);
        assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-15);
    }

    #[test]
    fn nearest_point_outside_a_defense_area() {
        let field = FieldConfig::default().field();
        let outside = Point2::new(0.0, 0.0);
        assert_eq!(
            field.outside_defense_area(Side::Positive, outside, 0.1),
            outside
        );
        // Close to the side edge: out sideways.
        let near_side = field.outside_defense_area(Side::Positive, Point2::new(4.075, 1.055), 0.1);
        assert!(
            (near_side - Point2::new(4.075, 1.1)).norm() < 1e-12,
            "{near_side}"
        );
        // Close to the front edge: out forward.
        let near_front = field.outside_defense_area(Side::Negative, Point2::new(-3.45, -0.2), 0.1);
        assert!(
            (near_front - Point2::new(-3.4, -0.2)).norm() < 1e-12,
            "{near_front}"
        );
        assert!(!field.in_defense_area(Side::Negative, near_front, 0.1 - 1e-9));
    }

    #[test]
    fn closest_point_on_a_wall() {
        let wall = Wall {
            start: Point2::new(0.0, 0.0),
            end: Point2::new(2.0, 0.0),
        };
        assert_eq!(
            wall.closest_point(Point2::new(1.0, 3.0)),
            Point2::new(1.0, 0.0)
        );
        assert_eq!(
            wall.closest_point(Point2::new(-1.0, 1.0)),
            Point2::new(0.0, 0.0)
        );
        assert_eq!(
            wall.closest_point(Point2::new(5.0, -1.0)),
            Point2::new(2.0, 0.0)
        );
    }
}
