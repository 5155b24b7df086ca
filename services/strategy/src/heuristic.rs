//! The heuristic map handed to the planner in every `TaskFrame` (paper sections 5.2 and
//! 6): weights over the field that make the ERRT sample more where robots should go and
//! less where they should not. Free space weighs most; the defense areas (closed to all
//! but the goalkeeper), the room right around an opponent and, when the rules keep us
//! away from the ball, the circle around it weigh little, but never nothing, so a path
//! through them stays possible when nothing else is.

use field::Side;
use ipc_types::{HEURISTIC_MAP_HEIGHT, HEURISTIC_MAP_WIDTH, HeuristicMap};
use nalgebra::Point2;

use crate::game::Game;
use crate::skills::Situation;

/// Weight of free space.
const FREE: u8 = 200;
/// Weight near an opponent.
const NEAR_OPPONENT: u8 = 60;
/// Weight in a defense area or a circle the rules close.
const CLOSED: u8 = 4;

/// The map for `game` in the situation `s` (over the walls' rectangle, as the planner
/// samples it).
pub fn heuristic_map(s: &Situation, game: &Game) -> HeuristicMap {
    let mut map = HeuristicMap {
        valid: 1,
        reserved: 0,
        weights: [FREE; HEURISTIC_MAP_WIDTH * HEURISTIC_MAP_HEIGHT],
    };
    let (wx, wy) = s.field.wall_extent();
    let cell_x = 2.0 * wx / HEURISTIC_MAP_WIDTH as f64;
    let cell_y = 2.0 * wy / HEURISTIC_MAP_HEIGHT as f64;
    let ball = s.scene.ball.map(|b| b.position);
    let keep_away = game.keep_away();
    let stop = s.config.stop_ball_distance_m;
    let opponent_room = 2.0 * s.hull() + 0.1;
    for row in 0..HEURISTIC_MAP_HEIGHT {
        for column in 0..HEURISTIC_MAP_WIDTH {
            let p = Point2::new(
                -wx + (column as f64 + 0.5) * cell_x,
                -wy + (row as f64 + 0.5) * cell_y,
            );
            let mut w = FREE;
            if s.scene
                .theirs
                .iter()
                .any(|r| (r.position - p).norm() < opponent_room)
            {
                w = NEAR_OPPONENT;
            }
            if s.field.in_defense_area(Side::Negative, p, 0.0)
                || s.field.in_defense_area(Side::Positive, p, 0.0)
                || (keep_away && ball.is_some_and(|b| (b - p).norm() < stop))
            {
                w = CLOSED;
            }
            map.weights[row * HEURISTIC_MAP_WIDTH + column] = w;
        }
    }
    map
}
