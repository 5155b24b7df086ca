//! Field geometry and the dimensions the rules set, shared by every stage.
//!
//! Defaults follow the current rules (see the league's rule book): Division B is the
//! default, Division A by option.

#![forbid(unsafe_code)]

use ipc_types::FieldSize;
use serde::{Deserialize, Serialize};

/// The league's divisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Division {
    /// 12 x 9 m, 11 robots a team.
    A,
    /// 9 x 6 m, 6 robots a team.
    #[default]
    B,
}

impl Division {
    /// The field of this division under the current rules, in metres.
    pub fn field(self) -> FieldSize {
        let (length, width, goal, defense_depth, defense_width, robots) = match self {
            Self::A => (12.0, 9.0, 1.8, 1.8, 3.6, 11),
            Self::B => (9.0, 6.0, 1.0, 1.0, 2.0, 6),
        };
        FieldSize {
            field_length: length,
            field_width: width,
            goal_width: goal,
            goal_depth: 0.18,
            goal_height: 0.16,
            boundary_width: 0.7,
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
    }
}
