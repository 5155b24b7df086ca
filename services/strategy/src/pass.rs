//! Pass selection (paper section 6): a probability grid map of where a pass from the
//! ball would arrive and be worth having.
//!
//! For every cell of a grid over the field: the floor pass's kick speed and travel time
//! from the ball model, each opponent's time to the pass line against the ball's time to
//! the same point, and the best receiver's time against the nearest opponent's at the
//! cell give the probability the pass gets through (a logistic function of the worst
//! time margin); a chip (lift pass) is tried where the floor lane is blocked and the
//! robots in the way are low enough under the ball's flight. The probability times a
//! weighted quality (open angle to the goal, progress toward it, a comfortable length,
//! room around the point; [`PassWeights`] differ between the attacker, who wants chances
//! to score, and the defender and goalkeeper, who want safe passes forward) is the
//! cell's value. The best cell names the receiver (the teammate there soonest).

use field::Side;
use nalgebra::Point2;

use crate::config::PassWeights;
use crate::scene::{RobotView, segment_distance};
use crate::skills::{LIFT_LANDING, PassKind, Situation, lift_lane_clear, lift_range};

/// A pass worth playing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassChoice {
    /// Where the ball should arrive.
    pub point: Point2<f64>,
    /// Our robot that receives it.
    pub receiver: usize,
    /// Floor or lift.
    pub kind: PassKind,
    /// The cell's value, 0..1.
    pub value: f64,
}

/// The grid of pass values from one ball position.
#[derive(Clone, Debug, PartialEq)]
pub struct PassMap {
    /// Centre of cell (0, 0).
    pub origin: Point2<f64>,
    /// Side of a cell, m.
    pub cell_m: f64,
    /// Cells along x.
    pub columns: usize,
    /// Cells along y.
    pub rows: usize,
    /// Values, row-major from the most negative y; 0 where no pass goes.
    pub values: Vec<f32>,
    /// The best pass, if any cell is worth one.
    pub best: Option<PassChoice>,
}

impl PassMap {
    /// The value at `point` (0 outside the grid).
    pub fn value_at(&self, point: Point2<f64>) -> f64 {
        let c = ((point.x - self.origin.x) / self.cell_m).round();
        let r = ((point.y - self.origin.y) / self.cell_m).round();
        if !(c >= 0.0 && r >= 0.0) || c as usize >= self.columns || r as usize >= self.rows {
            return 0.0;
        }
        f64::from(self.values[r as usize * self.columns + c as usize])
    }

    /// The best cell within `radius` of `around` and its value.
    pub fn best_near(&self, around: Point2<f64>, radius: f64) -> Option<(Point2<f64>, f64)> {
        let mut best: Option<(Point2<f64>, f64)> = None;
        for r in 0..self.rows {
            for c in 0..self.columns {
                let p = self.cell(c, r);
                if (p - around).norm() > radius {
                    continue;
                }
                let v = f64::from(self.values[r * self.columns + c]);
                if best.is_none_or(|(_, b)| v > b) {
                    best = Some((p, v));
                }
            }
        }
        best
    }

    fn cell(&self, c: usize, r: usize) -> Point2<f64> {
        self.origin + nalgebra::Vector2::new(c as f64, r as f64) * self.cell_m
    }
}

/// Time margin a lift pass gives up against a floor pass, s.
const LIFT_PENALTY_S: f64 = 0.2;

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The pass map from the ball for our robot `passer` with `weights`; `receivers` are
/// the teammates that may receive (the goalkeeper excluded by the caller).
pub fn pass_map(
    s: &Situation,
    passer: usize,
    receivers: &[RobotView],
    weights: &PassWeights,
) -> PassMap {
    let field = s.field;
    let config = s.config;
    let cell_m = config.pass_grid_cell_m.clamp(0.1, 2.0);
    let margin = 0.2;
    let columns = ((2.0 * (field.half_length() - margin)) / cell_m).floor() as usize + 1;
    let rows = ((2.0 * (field.half_width() - margin)) / cell_m).floor() as usize + 1;
    let origin = Point2::new(-field.half_length() + margin, -field.half_width() + margin);
    let mut map = PassMap {
        origin,
        cell_m,
        columns,
        rows,
        values: vec![0.0; columns * rows],
        best: None,
    };
    let Some(ball) = s.scene.ball else {
        return map;
    };
    let from = ball.position;
    let goal = field.goal_center(Side::Positive);
    let posts = field.goal_posts(Side::Positive);
    let grow = s.hull() + 0.05;
    let receivers: Vec<&RobotView> = receivers.iter().filter(|r| r.id != passer).collect();
    if receivers.is_empty() {
        return map;
    }
    let total = weights.goal_angle + weights.progress + weights.distance + weights.space;
    let total = if total > 0.0 { total } else { 1.0 };
    let gain = config.pass_margin_gain_per_s;
    let max_kick = s.model.limits.max_kick_speed;
    let (min_d, max_d) = (config.min_pass_distance_m, config.max_pass_distance_m);
    let lift_max = lift_range(s) / LIFT_LANDING;
    for r in 0..rows {
        for c in 0..columns {
            let point = map.cell(c, r);
            let distance = (point - from).norm();
            if distance < min_d
                || distance > max_d
                || field.in_defense_area(Side::Negative, point, grow)
                || field.in_defense_area(Side::Positive, point, grow)
            {
                continue;
            }
            let (receiver, receive_t) = receivers
                .iter()
                .map(|robot| (robot.id, s.reach_time(robot, point)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((passer, f64::INFINITY));
            let (speed, ball_t) =
                s.ball
                    .floor_pass(distance, config.pass_arrival_speed_m_s, max_kick);
            // The receiver must be there about when the ball is.
            let mut floor_margin = ball_t + 0.3 - receive_t;
            let mut lift_margin = floor_margin;
            let mut nearest_opponent = f64::INFINITY;
            let landing = (distance * LIFT_LANDING).min(lift_range(s));
            let flight_t =
                std::f64::consts::SQRT_2 * s.ball.chip_for(landing) / crate::ball::GRAVITY;
            for opponent in &s.scene.theirs {
                nearest_opponent = nearest_opponent.min((opponent.position - point).norm());
                let at_point = s.reach_time(opponent, point) - receive_t.max(ball_t);
                floor_margin = floor_margin.min(at_point);
                lift_margin = lift_margin.min(at_point);
                let (lane, t) = segment_distance(opponent.position, from, point);
                let along = t * distance;
                let to_line = (lane - s.hull() - 0.02).max(0.0);
                let opp_t =
                    crate::skills::reach_time(to_line, s.max_speed(), config.acceleration_m_s2)
                        + config.reaction_time_s;
                let ball_there = s.ball.flat_time_to(speed, along).min(ball_t);
                floor_margin = floor_margin.min(opp_t - ball_there);
                if along > landing {
                    lift_margin = lift_margin.min(opp_t - flight_t);
                }
            }
            let lift_ok = distance <= lift_max && lift_lane_clear(s, from, point, landing);
            // A chip is harder to receive: it must win clearly.
            lift_margin -= LIFT_PENALTY_S;
            let (kind, margin) = if floor_margin >= lift_margin || !lift_ok {
                (PassKind::Floor, floor_margin)
            } else {
                (PassKind::Lift, lift_margin)
            };
            let probability = logistic(gain * margin);
            let to_post = |p: Point2<f64>| (p.y - point.y).atan2(p.x - point.x);
            let goal_angle = (to_post(posts[1]) - to_post(posts[0])).abs().min(1.0);
            let progress =
                ((point.x + field.half_length()) / (2.0 * field.half_length())).clamp(0.0, 1.0);
            let comfortable = (1.0 - (distance - 2.5).abs() / 3.5).clamp(0.0, 1.0);
            let space = (nearest_opponent / 1.5).min(1.0);
            let closeness =
                (1.0 - (goal - point).norm() / (2.0 * field.half_length())).clamp(0.0, 1.0);
            let quality = (weights.goal_angle * goal_angle * closeness
                + weights.progress * progress
                + weights.distance * comfortable
                + weights.space * space)
                / total;
            let value = (probability * quality).clamp(0.0, 1.0);
            map.values[r * columns + c] = value as f32;
            if map.best.is_none_or(|b| value > b.value) {
                map.best = Some(PassChoice {
                    point,
                    receiver,
                    kind,
                    value,
                });
            }
        }
    }
    map
}
