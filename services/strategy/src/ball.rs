//! The ball's motion as the strategy predicts it, by the league's two-phase straight
//! model ([`BallModel`]: the venue's, from the geometry, or `[field.ball]`): where a
//! rolling ball will be, how fast to kick a floor pass so it arrives at a comfortable
//! speed, how far a chip flies. Used to time passes (paper section 6, "speed
//! estimation or forecasting of objects' positions").

use ipc_types::BallModel;
use nalgebra::{Point2, Vector2};

/// Gravity, m/s².
pub const GRAVITY: f64 = 9.81;

/// The straight two-phase part of a [`BallModel`], ready for predictions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallMotion {
    /// Deceleration while sliding, positive, m/s².
    slide: f64,
    /// Deceleration while rolling, positive, m/s².
    roll: f64,
    /// Sliding turns into rolling at this fraction of the kick speed.
    k_switch: f64,
}

impl Default for BallMotion {
    /// The league's typical ball.
    fn default() -> Self {
        Self::new(&BallModel::default())
    }
}

impl BallMotion {
    /// The motion `model` describes (decelerations of at least 0.01 m/s²).
    pub fn new(model: &BallModel) -> Self {
        Self {
            slide: (-model.acc_slide).max(0.01),
            roll: (-model.acc_roll).max(0.01),
            k_switch: model.k_switch.clamp(0.0, 1.0),
        }
    }

    /// Distance a ball rolling at `speed` covers until it stops, m (assumed rolling).
    pub fn stopping_distance(&self, speed: f64) -> f64 {
        speed * speed / (2.0 * self.roll)
    }

    /// Where a ball at `position` moving at `velocity` (already rolling) is after `t` s.
    pub fn position_after(
        &self,
        position: Point2<f64>,
        velocity: Vector2<f64>,
        t: f64,
    ) -> Point2<f64> {
        let speed = velocity.norm();
        if speed < 1e-6 || !t.is_finite() || t <= 0.0 {
            return position;
        }
        let stop_t = speed / self.roll;
        let t = t.min(stop_t);
        let travelled = speed * t - 0.5 * self.roll * t * t;
        position + velocity / speed * travelled
    }

    /// The kick speed that brings a flat kick `distance` m away at `arrival` m/s, and
    /// how long it takes, s; capped at `max_kick`.
    pub fn floor_pass(&self, distance: f64, arrival: f64, max_kick: f64) -> (f64, f64) {
        let distance = distance.max(0.0);
        let arrival = arrival.max(0.0);
        let (slide, roll, k) = (self.slide, self.roll, self.k_switch);
        // Sliding from v0 to k v0, then rolling down to the arrival speed.
        let per_v2 = (1.0 - k * k) / (2.0 * slide) + k * k / (2.0 * roll);
        let mut v0 = ((distance + arrival * arrival / (2.0 * roll)) / per_v2).sqrt();
        if k * v0 < arrival {
            // Still sliding on arrival.
            v0 = (2.0 * slide * distance + arrival * arrival).sqrt();
        }
        if !v0.is_finite() || v0 > max_kick {
            let v0 = max_kick.max(0.1);
            return (v0, self.flat_time_to(v0, distance));
        }
        (v0, self.flat_distance_and_time(v0, arrival).1)
    }

    /// Distance and time for a flat kick at `v0` to slow to `until` m/s.
    fn flat_distance_and_time(&self, v0: f64, until: f64) -> (f64, f64) {
        let switch = (self.k_switch * v0).max(until);
        let slide_d = (v0 * v0 - switch * switch).max(0.0) / (2.0 * self.slide);
        let slide_t = (v0 - switch).max(0.0) / self.slide;
        let roll_d = (switch * switch - until * until).max(0.0) / (2.0 * self.roll);
        let roll_t = (switch - until).max(0.0) / self.roll;
        (slide_d + roll_d, slide_t + roll_t)
    }

    /// Time for a flat kick at `v0` to cover `distance`, s (infinite if it stops first).
    pub fn flat_time_to(&self, v0: f64, distance: f64) -> f64 {
        let switch = self.k_switch * v0;
        let slide_d = (v0 * v0 - switch * switch) / (2.0 * self.slide);
        if distance <= slide_d {
            let disc = v0 * v0 - 2.0 * self.slide * distance;
            return (v0 - disc.max(0.0).sqrt()) / self.slide;
        }
        let slide_t = (v0 - switch) / self.slide;
        let rest = distance - slide_d;
        let disc = switch * switch - 2.0 * self.roll * rest;
        if disc < 0.0 {
            return f64::INFINITY;
        }
        slide_t + (switch - disc.sqrt()) / self.roll
    }

    /// The chip speed (along its 45° flight) that lands `distance` m away.
    pub fn chip_for(&self, distance: f64) -> f64 {
        (distance.max(0.0) * GRAVITY).sqrt()
    }

    /// Height of a 45° chip that lands at `landing` m, `x` m from the kick, m.
    pub fn chip_height(landing: f64, x: f64) -> f64 {
        if landing <= 0.0 {
            return 0.0;
        }
        x * (1.0 - x / landing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_floor_pass_arrives_at_the_asked_speed() {
        let model = BallMotion::default();
        for distance in [1.0, 2.5, 4.0] {
            let (v0, t) = model.floor_pass(distance, 1.2, 6.5);
            let (d, t2) = model.flat_distance_and_time(v0, 1.2);
            assert!((d - distance).abs() < 1e-3, "{distance}: {d}");
            assert!((t - t2).abs() < 1e-9 && t > 0.0);
            assert!((model.flat_time_to(v0, distance) - t).abs() < 1e-3);
        }
    }

    #[test]
    fn a_rolling_ball_stops() {
        let model = BallMotion::default();
        let stop = model.position_after(Point2::origin(), Vector2::new(1.0, 0.0), 100.0);
        assert!((stop.x - model.stopping_distance(1.0)).abs() < 1e-9);
    }
}
