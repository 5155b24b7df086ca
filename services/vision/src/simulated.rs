//! Calibration from the built-in simulator (feature `simulator`, on by default): a
//! self-play match, its ceiling camera, and labelled samples read from its rendered
//! frames with the simulator's ground truth, as `vision calibrate --simulate` takes
//! them (paper section 7.1: 35 samples at 1000 lux and 35 at 600 lux).
//!
//! Only calibration and the tests and benchmarks use this; the vision stage never sees
//! the simulator's truth.

use field::camera::CameraModel;
use field::{Field, FieldConfig};
use ipc_types::{CameraFrame, TeamColor};
use nalgebra::{Point2, Point3};
use patterns::PatternTable;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use robot_model::RobotModel;
use sim::{Setup, SimConfig, Simulation};
use sim_camera::{RenderSettings, Renderer};

use crate::calibration::{
    LabelledPoint, RobotPose, background_points, ball_points, robot_points, sample_frame,
};
use crate::color::ColorClass;
use crate::samples::Sample;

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
