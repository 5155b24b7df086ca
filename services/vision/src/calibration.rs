//! Collecting labelled samples from a camera image (paper section 7.1: the network was
//! calibrated with 70 samples from the live image, 35 at 1000 lux and 35 at 600 lux).
//!
//! An operator knows where things are, not which pixels show them: robots placed at
//! known poses, the ball at a known spot, carpet and lines where the field says. These
//! helpers turn that knowledge into field points labelled with the class that must be
//! seen there ([`robot_points`], [`ball_points`], [`background_points`]) and read the
//! pixels that show those points through the camera model ([`sample_frame`]). Nothing
//! here knows about the simulator; its tests simply take the poses from it.

use field::camera::CameraModel;
use ipc_types::{CameraFrame, RGB8_BYTES_PER_PIXEL, TeamColor};
use nalgebra::{Point2, Point3, Rotation2, Vector2};
use patterns::{DotColor, PatternTable};

use crate::color::ColorClass;
use crate::error::VisionError;
use crate::samples::Sample;

/// A field point (m, z up from the carpet) and the class a camera must see there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelledPoint {
    /// Where, m.
    pub position: Point3<f64>,
    /// What shows there.
    pub class: ColorClass,
}

/// Where a robot stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotPose {
    /// Its team (the centre dot's colour).
    pub team: TeamColor,
    /// Its id in the pattern table.
    pub id: u32,
    /// Centre on the field, m.
    pub position: Point2<f64>,
    /// Forward direction, counter-clockwise from +x, rad.
    pub heading: f64,
}

/// Points of the black top, in the robot frame (mm), that lie clear of every dot by
/// at least 10 mm: ahead of and behind the centre dot and at both sides.
const TOP_POINTS_MM: [[f64; 2]; 4] = [[40.0, 0.0], [-65.0, 0.0], [0.0, 65.0], [0.0, -65.0]];

/// The class of a team's centre dot.
pub fn team_class(team: TeamColor) -> ColorClass {
    match team {
        TeamColor::Yellow => ColorClass::Yellow,
        TeamColor::Blue => ColorClass::Blue,
    }
}

/// The class of an identification dot.
pub fn dot_class(color: DotColor) -> ColorClass {
    match color {
        DotColor::Green => ColorClass::Green,
        DotColor::Pink => ColorClass::Pink,
    }
}

/// Labelled points on the tops (at `robot_height_m`) of `robots`: each robot's centre
/// dot, its four dots' centres coloured as `patterns` says, and four points of its
/// black top (background). Robots whose id is not in the table wear no pattern and
/// give no points.
pub fn robot_points(
    robots: &[RobotPose],
    patterns: &PatternTable,
    robot_height_m: f64,
) -> Vec<LabelledPoint> {
    let layout = patterns.layout();
    let mut points = Vec::new();
    for robot in robots {
        let Some(colors) = patterns.colors(robot.id) else {
            continue;
        };
        let rotation = Rotation2::new(robot.heading);
        let at = |[x_mm, y_mm]: [f64; 2]| {
            let p = robot.position + rotation * Vector2::new(x_mm, y_mm) / 1000.0;
            Point3::new(p.x, p.y, robot_height_m)
        };
        points.push(LabelledPoint {
            position: at([0.0, 0.0]),
            class: team_class(robot.team),
        });
        for (dot, color) in layout.dots_mm.iter().zip(colors) {
            points.push(LabelledPoint {
                position: at(*dot),
                class: dot_class(color),
            });
        }
        for top in TOP_POINTS_MM {
            points.push(LabelledPoint {
                position: at(top),
                class: ColorClass::Background,
            });
        }
    }
    points
}

/// Labelled points of the ball whose centre is at `center` (m): the centre and four
/// points half a radius from it, all orange.
pub fn ball_points(center: Point3<f64>, ball_radius_m: f64) -> Vec<LabelledPoint> {
    let r = ball_radius_m / 2.0;
    [(0.0, 0.0), (r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)]
        .into_iter()
        .map(|(dx, dy)| LabelledPoint {
            position: Point3::new(center.x + dx, center.y + dy, center.z),
            class: ColorClass::Orange,
        })
        .collect()
}

/// Carpet points the caller chose (carpet, lines, walls: anything of no interest),
/// labelled background.
pub fn background_points(points: &[Point2<f64>]) -> Vec<LabelledPoint> {
    points
        .iter()
        .map(|p| LabelledPoint {
            position: Point3::new(p.x, p.y, 0.0),
            class: ColorClass::Background,
        })
        .collect()
}

/// Every labelled point of a calibration scene: the robots' tops ([`robot_points`]),
/// the ball if its centre is given ([`ball_points`]) and the background points the
/// caller chose on the carpet and lines ([`background_points`]).
pub fn labelled_points(
    robots: &[RobotPose],
    ball_center: Option<Point3<f64>>,
    background: &[Point2<f64>],
    patterns: &PatternTable,
    robot_height_m: f64,
    ball_radius_m: f64,
) -> Vec<LabelledPoint> {
    let mut points = robot_points(robots, patterns, robot_height_m);
    if let Some(center) = ball_center {
        points.extend(ball_points(center, ball_radius_m));
    }
    points.extend(background_points(background));
    points
}

/// The pixel of `frame` that shows each of `points` through `camera`, as a labelled
/// sample. Points outside the image give no sample, so the result may be shorter than
/// `points`. Fails, naming the problem, on a frame whose layout is invalid.
pub fn sample_frame(
    frame: &CameraFrame,
    camera: &CameraModel,
    points: &[LabelledPoint],
) -> Result<Vec<Sample>, VisionError> {
    frame.validate()?;
    let mut samples = Vec::with_capacity(points.len());
    for point in points {
        let Some(pixel) = camera.project(point.position) else {
            continue;
        };
        let (x, y) = (pixel.x.floor(), pixel.y.floor());
        if !(0.0..f64::from(frame.width)).contains(&x)
            || !(0.0..f64::from(frame.height)).contains(&y)
        {
            continue;
        }
        let Some(row) = frame.row(y as u32) else {
            continue;
        };
        let start = x as usize * RGB8_BYTES_PER_PIXEL;
        if let Some(&[r, g, b]) = row.get(start..start + 3) {
            samples.push(Sample {
                rgb: [r, g, b],
                class: point.class,
            });
        }
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_points_follow_the_pattern() {
        let table = PatternTable::paper();
        let robot = RobotPose {
            team: TeamColor::Blue,
            id: 0,
            position: Point2::new(1.0, -1.0),
            heading: std::f64::consts::FRAC_PI_2,
        };
        let points = robot_points(&[robot], &table, 0.15);
        assert_eq!(points.len(), 9);
        assert_eq!(points[0].class, ColorClass::Blue);
        assert_eq!(points[0].position, Point3::new(1.0, -1.0, 0.15));
        // Id 0 is pink at the front right; facing +y, front right is toward +x.
        assert_eq!(points[1].class, ColorClass::Pink);
        assert!(points[1].position.x > 1.0 && points[1].position.y > -1.0);
        assert!(points[2..5].iter().all(|p| p.class == ColorClass::Green));
        assert!(
            points[5..]
                .iter()
                .all(|p| p.class == ColorClass::Background)
        );
        let unknown = RobotPose { id: 12, ..robot };
        assert!(robot_points(&[unknown], &table, 0.15).is_empty());
        let all = labelled_points(
            &[robot, unknown],
            Some(Point3::new(0.0, 0.0, 0.0215)),
            &[Point2::new(2.0, 2.0)],
            &table,
            0.15,
            0.0215,
        );
        assert_eq!(all.len(), 9 + 5 + 1);
        assert_eq!(all[9].class, ColorClass::Orange);
        assert_eq!(all[14].class, ColorClass::Background);
        assert_eq!(all[14].position.z, 0.0);
    }

    #[test]
    fn samples_read_the_projected_pixels() {
        let field = field::FieldConfig::default().field();
        let camera = &CameraModel::layout(&field, 1, 64, 48, 4.0)[0];
        let mut frame = bytemuck::zeroed_box::<CameraFrame>();
        frame.set_rgb8_layout(64, 48);
        let center = camera.project(Point3::origin()).expect("visible");
        let (x, y) = (center.x as usize, center.y as usize);
        let at = y * frame.stride_bytes as usize + 3 * x;
        frame.pixels[at..at + 3].copy_from_slice(&[1, 2, 3]);
        let points = [
            LabelledPoint {
                position: Point3::origin(),
                class: ColorClass::Cyan,
            },
            LabelledPoint {
                position: Point3::new(100.0, 0.0, 0.0),
                class: ColorClass::Cyan,
            },
        ];
        let samples = sample_frame(&frame, camera, &points).expect("valid frame");
        assert_eq!(
            samples,
            vec![Sample {
                rgb: [1, 2, 3],
                class: ColorClass::Cyan
            }]
        );
        frame.width = 0;
        assert!(sample_frame(&frame, camera, &points).is_err());
    }
}
