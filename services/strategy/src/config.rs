//! The `[strategy]` section of the match configuration. Every key is optional; the
//! defaults are what the lockstep matches against the basic team were tuned with.

use serde::{Deserialize, Serialize};

/// Weights of a pass probability map (paper section 6: the attacker's map favours
/// chances to score, the defender's safe passes toward the opponent's goal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PassWeights {
    /// Weight of the open angle to the opponent's goal from the point.
    pub goal_angle: f64,
    /// Weight of the point's closeness to the opponent's goal.
    pub progress: f64,
    /// Weight of the pass being of a comfortable length.
    pub distance: f64,
    /// Weight of the room around the point (distance to the nearest opponent).
    pub space: f64,
}

impl PassWeights {
    /// The attacker's map: where a receiver has the best chance to score.
    pub fn attacker() -> Self {
        Self {
            goal_angle: 0.55,
            progress: 0.2,
            distance: 0.1,
            space: 0.15,
        }
    }

    /// The defender's (and goalkeeper's) map: safe passes, toward the opponent's goal.
    pub fn defender() -> Self {
        Self {
            goal_angle: 0.1,
            progress: 0.45,
            distance: 0.15,
            space: 0.3,
        }
    }
}

impl Default for PassWeights {
    fn default() -> Self {
        Self::attacker()
    }
}

/// The strategy's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StrategyConfig {
    /// Seed of the strategy's random choices (AimToGoal's post when the goal is covered).
    pub seed: u64,
    /// Top speed asked of a robot in play, m/s (the robot model's limit caps it).
    pub max_speed_m_s: f64,
    /// Top speed under STOP, m/s (the rules allow 1.5).
    pub stop_speed_m_s: f64,
    /// Distance kept from the ball when the rules ask for 0.5 m, m.
    pub stop_ball_distance_m: f64,
    /// Clearance kept from a defense area a robot may not enter, beyond its hull, m.
    pub defense_area_margin_m: f64,
    /// Flat shot speed, m/s (the robot model's kick limit caps it).
    pub shot_speed_m_s: f64,
    /// Shortest open interval of the goal worth a shot, as seen from the ball, degrees.
    pub min_shot_angle_deg: f64,
    /// Farthest a shot is taken from, m.
    pub max_shot_distance_m: f64,
    /// Speed a floor pass should arrive with, m/s (the dribbler holds below about 1.5).
    pub pass_arrival_speed_m_s: f64,
    /// Shortest pass, m.
    pub min_pass_distance_m: f64,
    /// Longest pass, m.
    pub max_pass_distance_m: f64,
    /// A pass is played only if its map value is at least this (0..1).
    pub min_pass_score: f64,
    /// Side of a pass map cell, m.
    pub pass_grid_cell_m: f64,
    /// Sharpness of the race between receiver and interceptor, 1/s: the probability a
    /// pass gets through is a logistic function of the time margin times this.
    pub pass_margin_gain_per_s: f64,
    /// Time a robot needs to react before it moves, s (added to every reach time).
    pub reaction_time_s: f64,
    /// Acceleration assumed for reach times, m/s².
    pub acceleration_m_s2: f64,
    /// The attacker's pass map weights.
    pub attacker_pass: PassWeights,
    /// The defender's and goalkeeper's pass map weights.
    pub defender_pass: PassWeights,
    /// A role or slot kept from the last frame costs this much less, s of reach time
    /// (the hysteresis of the role assignment).
    pub role_hysteresis_s: f64,
    /// Heading error within which a kick is armed, degrees.
    pub kick_heading_tolerance_deg: f64,
    /// Farthest a robot dribbles the ball (the rules allow 1 m), m.
    pub max_dribble_distance_m: f64,
    /// How far in front of the goal line the goalkeeper stands, m.
    pub goalkeeper_depth_m: f64,
    /// A defender tackles a loose ball this close to its place, m.
    pub tackle_radius_m: f64,
}

impl stack::StageConfig for StrategyConfig {
    const SECTION: &'static str = "strategy";
}

impl Default for StrategyConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            max_speed_m_s: 3.0,
            stop_speed_m_s: 1.3,
            stop_ball_distance_m: 0.65,
            defense_area_margin_m: 0.05,
            shot_speed_m_s: 6.0,
            min_shot_angle_deg: 1.5,
            max_shot_distance_m: 6.0,
            pass_arrival_speed_m_s: 1.2,
            min_pass_distance_m: 0.8,
            max_pass_distance_m: 6.0,
            min_pass_score: 0.3,
            pass_grid_cell_m: 0.3,
            pass_margin_gain_per_s: 6.0,
            reaction_time_s: 0.1,
            acceleration_m_s2: 3.0,
            attacker_pass: PassWeights::attacker(),
            defender_pass: PassWeights::defender(),
            role_hysteresis_s: 0.4,
            kick_heading_tolerance_deg: 4.0,
            max_dribble_distance_m: 0.8,
            goalkeeper_depth_m: 0.12,
            tackle_radius_m: 0.6,
        }
    }
}
