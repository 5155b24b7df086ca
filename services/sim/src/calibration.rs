//! Labelled colour samples from the simulator's own frames, read with its ground
//! truth: what `sim samples` writes for `vision calibrate --samples FILE` (paper
//! section 7.1: the network was calibrated with 70 samples from the live image, 35 at
//! 1000 lux and 35 at 600 lux).
//!
//! It lives in the simulator because only the simulator knows the truth: vision must
//! never see it, so vision does not link this crate and reads samples only from a
//! [sample file](color_samples#file-format), as it would from a team that labelled its
//! own camera's pixels.
//!
//! An operator knows where things are, not which pixels show them: robots placed at
//! known poses, the ball at a known spot, carpet and lines where the field says. The
//! first helpers turn that knowledge into field points labelled with the class that
//! must be seen there ([`robot_points`], [`ball_points`], [`background_points`]) and
//! read the pixels that show those points through the camera model ([`sample_frame`]);
//! they know nothing of the simulator and serve a real scene as well. A [`Venue`] and
//! a [`Match`] take the poses from a self-play match instead, render its ceiling
//! camera and pick 35 samples a luminance level ([`QUOTA`]); vision's tests and the
//! benchmarks use them to render frames and judge detections against the truth.

use color_samples::{ColorClass, Sample};
use field::camera::CameraModel;
use field::{Field, FieldConfig};
use ipc_types::{CameraFrame, CameraFrameError, RGB8_BYTES_PER_PIXEL, TeamColor};
use nalgebra::{Point2, Point3, Rotation2, Vector2};
use patterns::{DotColor, PatternTable};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use robot_model::RobotModel;
use sim_camera::{RenderSettings, Renderer};

use crate::{Setup, SimConfig, Simulation};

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
) -> Result<Vec<Sample>, CameraFrameError> {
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

/// The paper's calibration levels (section 7.1), lux.
pub const PAPER_LEVELS_LUX: [f64; 2] = [1000.0, 600.0];

/// Camera frames a second.
pub const RATE_HZ: f64 = 60.0;

/// Where a simulated calibration takes place: field, robots, the camera that looks
/// at them and the patterns they wear.
#[derive(Clone, Debug, PartialEq)]
pub struct Venue {
    /// The field.
    pub field: Field,
    /// The robots (both teams).
    pub robot: RobotModel,
    /// The ceiling camera.
    pub camera: CameraModel,
    /// The butterfly patterns on the robots' tops.
    pub patterns: PatternTable,
}

impl Default for Venue {
    /// The default field and robots, the paper's patterns and one 1280 x 1024 camera
    /// 4 m above the centre.
    fn default() -> Self {
        let field = FieldConfig::default().field();
        let camera = CameraModel::layout(&field, 1, 1280, 1024, 4.0).remove(0);
        Self {
            field,
            robot: RobotModel::default(),
            camera,
            patterns: PatternTable::paper(),
        }
    }
}

impl Venue {
    /// The samples of one calibration image: a match seeded with `seed` after
    /// `seconds` of play, seen at `lux` (see [`QUOTA`]).
    pub fn samples(&self, seed: u64, seconds: f64, lux: f64) -> Vec<Sample> {
        let mut game = Match::at(self, seed);
        game.play((seconds * RATE_HZ) as usize);
        let renderer = game.renderer(lux, seed);
        let frame = game.render(&renderer, 0);
        let points = game.labelled_points(20, 10, seed);
        let all = sample_frame(&frame, &game.camera, &points).expect("a rendered frame is valid");
        pick(&all, QUOTA, seed)
    }

    /// The paper's calibration (section 7.1) at `levels` (lux): 35 samples at each,
    /// level `i` from match seed `101 + i` after `3 + 2 i` seconds of play. The
    /// paper's levels are 1000 and 600 lux.
    pub fn calibration(
        &self,
        levels: &[f64],
        mut progress: impl FnMut(usize, f64, usize),
    ) -> Vec<Sample> {
        let mut samples = Vec::new();
        for (i, &lux) in levels.iter().enumerate() {
            let level = self.samples(101 + i as u64, 3.0 + 2.0 * i as f64, lux);
            progress(i, lux, level.len());
            samples.extend(level);
        }
        samples
    }
}

/// A self-play match (both teams run the basic team) and one ceiling camera.
pub struct Match {
    /// The simulator.
    pub simulation: Simulation,
    /// The camera.
    pub camera: CameraModel,
    /// The patterns the robots wear.
    pub patterns: PatternTable,
}

impl Match {
    /// Kickoff formation of a match seeded with `seed` at the default [`Venue`].
    pub fn new(seed: u64) -> Self {
        Self::at(&Venue::default(), seed)
    }

    /// Kickoff formation of a match seeded with `seed` at `venue`.
    pub fn at(venue: &Venue, seed: u64) -> Self {
        let setup = Setup {
            field: venue.field.clone(),
            robot: venue.robot.clone(),
            our_color: TeamColor::Yellow,
            tick_s: 1.0 / RATE_HZ,
            config: SimConfig {
                seed,
                ..SimConfig::default()
            },
        };
        Self {
            simulation: Simulation::new(setup, 0),
            camera: venue.camera.clone(),
            patterns: venue.patterns.clone(),
        }
    }

    /// The field.
    pub fn field(&self) -> &Field {
        &self.simulation.setup().field
    }

    /// The robots.
    pub fn robot_model(&self) -> &RobotModel {
        &self.simulation.setup().robot
    }

    /// Plays `frames` camera periods with both teams moving.
    pub fn play(&mut self, frames: usize) {
        for _ in 0..frames {
            let radio = self.simulation.basic_team_radio();
            self.simulation.step(Some(&radio));
        }
    }

    /// A renderer of this match's camera at `lux`, lamps and noise from `seed`.
    ///
    /// # Panics
    ///
    /// If `lux` is negative, not finite or above 10^6.
    pub fn renderer(&self, lux: f64, seed: u64) -> Renderer {
        let settings = RenderSettings {
            luminance_lux: lux,
            seed,
            ..RenderSettings::default()
        };
        Renderer::new(
            self.field(),
            &self.camera,
            self.robot_model(),
            &self.patterns,
            &settings,
        )
        .expect("the default render settings at a valid illuminance")
    }

    /// The camera's image now.
    pub fn render(&self, renderer: &Renderer, frame_index: u64) -> Box<CameraFrame> {
        let mut frame = bytemuck::zeroed_box::<CameraFrame>();
        renderer.render(&self.simulation.scene(), frame_index, &mut frame);
        frame
    }

    /// Where every robot is (truth).
    pub fn poses(&self) -> Vec<RobotPose> {
        self.simulation
            .physics()
            .robots
            .iter()
            .map(|r| RobotPose {
                team: r.team,
                id: r.id,
                position: r.position,
                heading: r.heading,
            })
            .collect()
    }

    /// The ball's centre (truth).
    pub fn ball(&self) -> Point3<f64> {
        self.simulation.physics().ball.position
    }

    /// Distance in pixels from image point `pixel` to the outline (foot to top) of
    /// robot `robot`, negative inside it.
    pub fn clearance_px(&self, pixel: Point2<f64>, robot: &RobotPose) -> f64 {
        let model = self.robot_model();
        let hull_px = model.hull_radius / self.camera.metres_per_pixel(model.height);
        let p = robot.position;
        let (Some(foot), Some(top)) = (
            self.camera.project(Point3::new(p.x, p.y, 0.0)),
            self.camera.project(Point3::new(p.x, p.y, model.height)),
        ) else {
            return f64::INFINITY;
        };
        let segment = top - foot;
        let t = ((pixel - foot).dot(&segment) / segment.norm_squared().max(1e-12)).clamp(0.0, 1.0);
        (pixel - (foot + segment * t)).norm() - hull_px
    }

    /// True if the camera sees the whole ball: on the field, below the robots' tops,
    /// and clear of every robot's outline by two pixels.
    pub fn ball_visible(&self) -> bool {
        let ball = self.ball();
        if !self.field().contains(ball.xy()) || ball.z > self.robot_model().height {
            return false;
        }
        let Some(ball_px) = self.camera.project(ball) else {
            return false;
        };
        let radius_px =
            f64::from(self.field().size.ball_radius) / self.camera.metres_per_pixel(ball.z);
        self.poses()
            .iter()
            .all(|robot| self.clearance_px(ball_px, robot) > radius_px + 2.0)
    }

    /// Labelled points of everything on the field now: robots, the ball if it is
    /// visible, and `carpet` random carpet points and `lines` points on field lines,
    /// away from robots and ball, drawn from `seed`.
    pub fn labelled_points(&self, carpet: usize, lines: usize, seed: u64) -> Vec<LabelledPoint> {
        let poses = self.poses();
        // The renderer paints robots in list order, so a robot's lower body can cover
        // a neighbour's top near the image edges: keep only points clear of every
        // other robot's outline.
        let mut points = Vec::new();
        for (i, robot) in poses.iter().enumerate() {
            for point in robot_points(&[*robot], &self.patterns, self.robot_model().height) {
                let Some(pixel) = self.camera.project(point.position) else {
                    continue;
                };
                let clear = poses
                    .iter()
                    .enumerate()
                    .all(|(j, other)| i == j || self.clearance_px(pixel, other) > 2.0);
                if clear {
                    points.push(point);
                }
            }
        }
        if self.ball_visible() {
            points.extend(ball_points(
                self.ball(),
                f64::from(self.field().size.ball_radius),
            ));
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let field = self.field();
        let (wall_x, wall_y) = field.wall_extent();
        let (half_x, half_y) = (field.half_length(), field.half_width());
        let clear = |p: Point2<f64>| {
            poses.iter().all(|r| (r.position - p).norm() > 0.35)
                && (self.ball().xy() - p).norm() > 0.1
        };
        let mut background = Vec::new();
        while background.len() < carpet {
            let p = Point2::new(
                rng.random_range(-wall_x + 0.3..wall_x - 0.3),
                rng.random_range(-wall_y + 0.3..wall_y - 0.3),
            );
            let near_line = p.x.abs() < 0.05
                || (p.x.abs() - half_x).abs() < 0.05
                || (p.y.abs() - half_y).abs() < 0.05
                || (p.coords.norm() - 0.5).abs() < 0.05;
            if clear(p) && !near_line {
                background.push(p);
            }
        }
        let mut on_lines = Vec::new();
        while on_lines.len() < lines {
            let t = rng.random_range(-1.0..1.0);
            let p = match rng.random_range(0..3) {
                0 => Point2::new(0.0, t * half_y),
                1 => Point2::new(t * half_x, half_y.copysign(t)),
                _ => Point2::new(half_x.copysign(t), t * half_y * 0.9),
            };
            if clear(p) {
                on_lines.push(p);
            }
        }
        background.extend(on_lines);
        points.extend(background_points(&background));
        points
    }
}

/// Up to `quota[c]` samples of each class `c` from `samples`, taken in a shuffled
/// order drawn from `seed`.
pub fn pick(samples: &[Sample], quota: [usize; ColorClass::COUNT], seed: u64) -> Vec<Sample> {
    let mut order: Vec<usize> = (0..samples.len()).collect();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    for i in (1..order.len()).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut left = quota;
    let mut picked = Vec::new();
    for i in order {
        let class = samples[i].class as usize;
        if left[class] > 0 {
            left[class] -= 1;
            picked.push(samples[i]);
        }
    }
    picked
}

/// 35 samples a luminance level: five of each colour of interest but cyan (which no
/// pattern uses) and ten of background.
pub const QUOTA: [usize; ColorClass::COUNT] = [5, 5, 5, 5, 5, 0, 10];

/// The samples of one calibration image at the default [`Venue`]: match `seed` after
/// `seconds` of play, seen at `lux`.
pub fn calibration_samples(seed: u64, seconds: f64, lux: f64) -> Vec<Sample> {
    Venue::default().samples(seed, seconds, lux)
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
