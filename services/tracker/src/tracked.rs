//! Tracked input (`--vision tracked`): a tracker or autoref on the network already
//! filtered the world (`TrackerWrapperPacket`, checked by `ssl_proto::decode`), so its
//! state is only turned into our frame, not filtered again.

use field::{OurFrame, Side};
use ipc_types::{BallState, RobotState, TeamColor, WorldFrame};
use nalgebra::{Point2, Vector2};
use ssl_proto::decode::TrackedWorld;

/// Writes `tracked` (field-fixed, by colour) into `out` in our frame (x toward the
/// opponent goal, our robots in `ours`), stamped as predicted for `at_ns`.
pub fn write_tracked_world(
    tracked: &TrackedWorld,
    our_color: TeamColor,
    blue_on_positive_half: bool,
    at_ns: u64,
    out: &mut WorldFrame,
) {
    let frame = OurFrame::defending(Side::defended_by(our_color, blue_on_positive_half));
    out.our_color = our_color as u32;
    out.predicted_time_ns = at_ns;
    let (ours, theirs) = match our_color {
        TeamColor::Yellow => (&tracked.yellow, &tracked.blue),
        TeamColor::Blue => (&tracked.blue, &tracked.yellow),
    };
    let turn = |robot: &RobotState| -> RobotState {
        if robot.valid == 0 {
            return RobotState::default();
        }
        let position = frame.point(point(robot.position));
        let velocity = frame.vector(vector(robot.velocity));
        RobotState {
            heading: frame.heading(f64::from(robot.heading)) as f32,
            position: [position.x as f32, position.y as f32],
            velocity: [velocity.x as f32, velocity.y as f32],
            ..*robot
        }
    };
    for (slot, robot) in out.ours.iter_mut().zip(ours) {
        *slot = turn(robot);
    }
    for (slot, robot) in out.theirs.iter_mut().zip(theirs) {
        *slot = turn(robot);
    }
    out.ball = match &tracked.ball {
        Some(ball) => {
            let [x, y, z] = ball.position;
            let [vx, vy, vz] = ball.velocity;
            let position = frame.point(Point2::new(f64::from(x), f64::from(y)));
            let velocity = frame.vector(Vector2::new(f64::from(vx), f64::from(vy)));
            BallState {
                valid: 1,
                reserved: 0,
                position: [position.x as f32, position.y as f32, z],
                velocity: [velocity.x as f32, velocity.y as f32, vz],
            }
        }
        None => BallState::default(),
    };
}

fn point([x, y]: [f32; 2]) -> Point2<f64> {
    Point2::new(f64::from(x), f64::from(y))
}

fn vector([x, y]: [f32; 2]) -> Vector2<f64> {
    Vector2::new(f64::from(x), f64::from(y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    fn tracked() -> TrackedWorld {
        let mut world = TrackedWorld {
            uuid: "a".to_owned(),
            frame_number: 1,
            timestamp_s: 0.0,
            ball: Some(BallState {
                valid: 1,
                reserved: 0,
                position: [1.0, -0.5, 0.0],
                velocity: [2.0, 0.0, 0.0],
            }),
            yellow: [RobotState::default(); ipc_types::MAX_ROBOTS],
            blue: [RobotState::default(); ipc_types::MAX_ROBOTS],
            dropped: Vec::new(),
        };
        world.yellow[3] = RobotState {
            valid: 1,
            heading: 0.5,
            position: [-2.0, 1.0],
            velocity: [1.0, 0.0],
            angular_velocity: 0.25,
            reserved: 0,
        };
        world.blue[7] = RobotState {
            valid: 1,
            position: [3.0, 0.0],
            ..RobotState::default()
        };
        world
    }

    #[test]
    fn the_tracked_world_is_turned_into_ours() {
        let mut out = WorldFrame::zeroed();
        // Yellow defends the negative half unless blue is on the positive one.
        write_tracked_world(&tracked(), TeamColor::Yellow, true, 42, &mut out);
        assert_eq!(out.predicted_time_ns, 42);
        assert_eq!(out.ours[3].position, [-2.0, 1.0]);
        assert_eq!(out.theirs[7].position, [3.0, 0.0]);
        assert_eq!(out.ball.position, [1.0, -0.5, 0.0]);
        // Blue, on the positive half: everything turns half a turn.
        write_tracked_world(&tracked(), TeamColor::Blue, true, 42, &mut out);
        assert_eq!(out.ours[7].position, [-3.0, 0.0]);
        assert_eq!(out.theirs[3].position, [2.0, -1.0]);
        assert_eq!(out.theirs[3].velocity, [-1.0, 0.0]);
        assert!((f64::from(out.theirs[3].heading) - (0.5 - std::f64::consts::PI)).abs() < 1e-6);
        assert_eq!(out.theirs[3].angular_velocity, 0.25);
        assert_eq!(out.ball.position, [-1.0, 0.5, 0.0]);
        assert_eq!(out.ours[3].valid, 0);
    }
}
