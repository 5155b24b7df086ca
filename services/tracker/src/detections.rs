//! What one camera saw in one frame, field-fixed, teams by colour: the tracker's one
//! input type, read from a [`DetectionFrame`] whether our vision stage published it or
//! `ssl_proto::decode` made it from an ssl-vision packet, so both are filtered alike.

use ipc_types::{DetectionFrame, MAX_BALLS, MAX_ROBOTS, TeamColor};
use nalgebra::Point2;

/// A ball candidate, field-fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallDetection {
    /// Position on the field.
    pub position: Point2<f64>,
    /// Height above the carpet (0 when unknown).
    pub height: f64,
    /// Confidence in 0..=1.
    pub confidence: f64,
}

/// A robot, field-fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotDetection {
    /// Robot id, as vision reports it.
    pub id: u32,
    /// Position of its centre.
    pub position: Point2<f64>,
    /// Heading, counter-clockwise from +x, when vision measured one.
    pub heading: Option<f64>,
    /// Confidence in 0..=1.
    pub confidence: f64,
}

/// Everything one camera saw in one image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Detections {
    /// The camera.
    pub camera_id: u32,
    /// Id of the camera frame (the vision stage's, or ssl-vision's frame number).
    pub camera_frame_id: u64,
    /// When the image was captured, `CLOCK_MONOTONIC` ns.
    pub capture_time_ns: u64,
    /// Ball candidates.
    pub balls: Vec<BallDetection>,
    /// Yellow robots.
    pub yellow: Vec<RobotDetection>,
    /// Blue robots.
    pub blue: Vec<RobotDetection>,
}

impl Detections {
    /// The robots of one colour.
    pub fn robots(&self, team: TeamColor) -> &[RobotDetection] {
        match team {
            TeamColor::Yellow => &self.yellow,
            TeamColor::Blue => &self.blue,
        }
    }
}

impl From<&DetectionFrame> for Detections {
    /// Takes the valid entries; counts beyond the capacities are clamped (the frame
    /// comes from another process). Values are checked by the tracker, not here.
    fn from(frame: &DetectionFrame) -> Self {
        let robots = |list: &[ipc_types::DetectedRobot], count: u32| {
            list.iter()
                .take((count as usize).min(MAX_ROBOTS))
                .map(|robot| RobotDetection {
                    id: robot.id,
                    position: point(robot.position),
                    heading: (robot.no_heading == 0).then_some(f64::from(robot.heading)),
                    confidence: f64::from(robot.confidence),
                })
                .collect()
        };
        Self {
            camera_id: frame.camera_id,
            camera_frame_id: frame.header.camera_frame_id,
            capture_time_ns: frame.header.capture_time_ns,
            balls: frame
                .balls
                .iter()
                .take((frame.ball_count as usize).min(MAX_BALLS))
                .map(|ball| BallDetection {
                    position: point(ball.position),
                    height: f64::from(ball.height),
                    confidence: f64::from(ball.confidence),
                })
                .collect(),
            yellow: robots(&frame.yellow, frame.yellow_count),
            blue: robots(&frame.blue, frame.blue_count),
        }
    }
}

fn point([x, y]: [f32; 2]) -> Point2<f64> {
    Point2::new(f64::from(x), f64::from(y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn takes_the_counted_entries_and_clamps_bad_counts() {
        let mut frame = DetectionFrame::zeroed();
        frame.header.capture_time_ns = 42;
        frame.camera_id = 1;
        frame.ball_count = 1;
        frame.balls[0].position = [1.0, -2.0];
        frame.balls[0].confidence = 0.5;
        frame.yellow_count = 99;
        frame.blue_count = 1;
        frame.blue[0].id = 4;
        frame.blue[0].heading = 1.5;
        let detections = Detections::from(&frame);
        assert_eq!(detections.camera_id, 1);
        assert_eq!(detections.capture_time_ns, 42);
        assert_eq!(detections.balls.len(), 1);
        assert_eq!(detections.balls[0].position, Point2::new(1.0, -2.0));
        assert_eq!(detections.yellow.len(), MAX_ROBOTS);
        assert_eq!(detections.robots(TeamColor::Blue)[0].id, 4);
        assert_eq!(detections.blue[0].heading, Some(1.5));
    }

    #[test]
    fn a_robot_seen_without_a_heading_has_none() {
        let mut frame = DetectionFrame::zeroed();
        frame.yellow_count = 1;
        frame.yellow[0].heading = 2.0;
        frame.yellow[0].no_heading = 1;
        assert_eq!(Detections::from(&frame).yellow[0].heading, None);
    }
}
