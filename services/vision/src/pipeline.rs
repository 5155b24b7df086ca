//! The whole pipeline behind one type: a camera frame in, a [`DetectionFrame`] out
//! (paper section 3: colour table, run-length blobs, butterfly patterns with the
//! minimum-change and best-matching heuristics).
//!
//! [`Vision`] keeps, per camera, the last second of each object's detections for the
//! minimum-change heuristic, so ids stay with the robots that wear them from frame to
//! frame. It allocates nothing per frame once its buffers have grown.

use std::path::PathBuf;
use std::time::Instant;

use color_samples::ColorClass;
use field::Field;
use field::camera::CameraModel;
use ipc_types::{CameraFrame, DetectedBall, DetectedRobot, DetectionFrame, MAX_BALLS, MAX_ROBOTS};
use nalgebra::{Point2, Point3};
use patterns::{DotColor, PatternTable};
use robot_model::RobotModel;
use serde::{Deserialize, Serialize};

use crate::blobs::{Blob, BlobDetector};
use crate::butterfly::{ButterflyDetector, Candidate, MatchParams};
use crate::error::VisionError;
use crate::heuristics::{ChangeModel, MotionHistory};
use crate::ssl_output::SslOutputConfig;
use crate::table::{ColorTable, TableError, TableKind};

/// The `[vision]` section of the match configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {
    /// Colour table file to load (see [`crate::table`] for the format; `vision
    /// calibrate` writes one); none: the stage uses the built-in table
    /// ([`crate::builtin`]). A relative path is taken from the working directory.
    pub color_table: Option<PathBuf>,
    /// Kind of table to load or bake: `"rgb"` (default, one load a pixel) or `"hsv"`
    /// (the paper's).
    pub table_kind: TableKind,
    /// Blobs of fewer pixels are noise (a dot is about 20 pixels at 4 m).
    pub min_blob_area_px: u32,
    /// How far a dot's distance from the team dot may differ from the layout's
    /// 65 mm, mm.
    pub ring_tolerance_mm: f64,
    /// Standard deviation of the fit-quality factor on the layout fit's error, mm.
    pub fit_sigma_mm: f64,
    /// Largest root-mean-square error of a layout fit, mm.
    pub max_fit_error_mm: f64,
    /// Weight of the minimum-change likelihood in the sum (paper section 3.3).
    pub change_weight: f64,
    /// Weight of the best-matching probability in the sum.
    pub match_weight: f64,
    /// A-priori probability that a complete pattern is a robot.
    pub complete_probability: f64,
    /// A-priori probability that three dots fitting the layout are a given robot
    /// whose fourth dot was not seen.
    pub missing_dot_probability: f64,
    /// A-priori probability that four dots fitting the layout whose colours name no
    /// id are a robot one dot's colour away.
    pub misread_dot_probability: f64,
    /// How far back detections feed the minimum-change kernel, s.
    pub history_s: f64,
    /// Floor of the displacement's standard deviation in the kernel, mm.
    pub min_displacement_sigma_mm: f64,
    /// Floor of the heading change's standard deviation in the kernel, degrees.
    pub min_turn_sigma_deg: f64,
    /// Speed spread assumed before an object has two detections, m/s.
    pub prior_speed_sigma_m_s: f64,
    /// Minimum-change likelihood of an object not seen within `history_s`.
    pub no_history_likelihood: f64,
    /// Standard deviation of the log of a ball blob's area over the expected area.
    pub ball_area_log_sigma: f64,
    /// Candidates whose weighted sum (over the weights' sum) is below this are not
    /// reported.
    pub min_confidence: f64,
    /// The standard output (`[vision.ssl_output]`): detections as ssl-vision sends
    /// them, off by default.
    pub ssl_output: SslOutputConfig,
}

impl stack::StageConfig for VisionConfig {
    const SECTION: &'static str = "vision";

    fn validate(&self) -> anyhow::Result<()> {
        Ok(Self::validate(self)?)
    }
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            color_table: None,
            table_kind: TableKind::Rgb,
            min_blob_area_px: 4,
            ring_tolerance_mm: 20.0,
            fit_sigma_mm: 5.0,
            max_fit_error_mm: 10.0,
            change_weight: 0.5,
            match_weight: 0.5,
            complete_probability: 1.0,
            missing_dot_probability: 0.6,
            misread_dot_probability: 0.4,
            history_s: 1.0,
            min_displacement_sigma_mm: 20.0,
            min_turn_sigma_deg: 12.0,
            prior_speed_sigma_m_s: 3.0,
            no_history_likelihood: 0.5,
            ball_area_log_sigma: 0.7,
            min_confidence: 0.2,
            ssl_output: SslOutputConfig::default(),
        }
    }
}

/// A setting out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("vision.{name} = {value} is outside {range}")]
pub struct ConfigError {
    /// The setting.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub range: &'static str,
}

impl VisionConfig {
    /// Checks every setting; the error names the first out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(&'static str, f64, bool, &'static str); 16] = [
            (
                "min_blob_area_px",
                f64::from(self.min_blob_area_px),
                self.min_blob_area_px >= 1,
                "1..",
            ),
            (
                "ring_tolerance_mm",
                self.ring_tolerance_mm,
                positive(self.ring_tolerance_mm) && self.ring_tolerance_mm < 65.0,
                "(0, 65)",
            ),
            (
                "fit_sigma_mm",
                self.fit_sigma_mm,
                positive(self.fit_sigma_mm),
                "(0, inf)",
            ),
            (
                "max_fit_error_mm",
                self.max_fit_error_mm,
                positive(self.max_fit_error_mm),
                "(0, inf)",
            ),
            (
                "change_weight",
                self.change_weight,
                self.change_weight.is_finite() && self.change_weight >= 0.0,
                "[0, inf)",
            ),
            (
                "match_weight",
                self.match_weight,
                self.match_weight.is_finite()
                    && self.match_weight >= 0.0
                    && self.match_weight + self.change_weight > 0.0,
                "[0, inf), with change_weight + match_weight > 0",
            ),
            (
                "complete_probability",
                self.complete_probability,
                unit(self.complete_probability),
                "[0, 1]",
            ),
            (
                "missing_dot_probability",
                self.missing_dot_probability,
                unit(self.missing_dot_probability),
                "[0, 1]",
            ),
            (
                "misread_dot_probability",
                self.misread_dot_probability,
                unit(self.misread_dot_probability),
                "[0, 1]",
            ),
            (
                "history_s",
                self.history_s,
                positive(self.history_s) && self.history_s <= 60.0,
                "(0, 60]",
            ),
            (
                "min_displacement_sigma_mm",
                self.min_displacement_sigma_mm,
                positive(self.min_displacement_sigma_mm),
                "(0, inf)",
            ),
            (
                "min_turn_sigma_deg",
                self.min_turn_sigma_deg,
                positive(self.min_turn_sigma_deg),
                "(0, inf)",
            ),
            (
                "prior_speed_sigma_m_s",
                self.prior_speed_sigma_m_s,
                positive(self.prior_speed_sigma_m_s),
                "(0, inf)",
            ),
            (
                "no_history_likelihood",
                self.no_history_likelihood,
                unit(self.no_history_likelihood),
                "[0, 1]",
            ),
            (
                "ball_area_log_sigma",
                self.ball_area_log_sigma,
                positive(self.ball_area_log_sigma),
                "(0, inf)",
            ),
            (
                "min_confidence",
                self.min_confidence,
                unit(self.min_confidence),
                "[0, 1]",
            ),
        ];
        for (name, value, ok, range) in checks {
            if !ok {
                return Err(ConfigError { name, value, range });
            }
        }
        self.ssl_output.validate()
    }

    /// The table named by `color_table`, of kind `table_kind`, or `None` if no file
    /// is configured.
    pub fn load_table(&self) -> Result<Option<ColorTable>, TableError> {
        self.color_table
            .as_deref()
            .map(|path| ColorTable::read(path, self.table_kind))
            .transpose()
    }

    fn match_params(&self) -> MatchParams {
        MatchParams {
            ring_tolerance_mm: self.ring_tolerance_mm,
            fit_sigma_mm: self.fit_sigma_mm,
            max_fit_error_mm: self.max_fit_error_mm,
            complete: self.complete_probability,
            missing_dot: self.missing_dot_probability,
            misread_dot: self.misread_dot_probability,
        }
    }

    fn change_model(&self) -> ChangeModel {
        ChangeModel {
            window_ns: (self.history_s * 1e9) as u64,
            min_sigma_m: self.min_displacement_sigma_mm / 1000.0,
            min_turn_sigma_rad: self.min_turn_sigma_deg.to_radians(),
            prior_speed_sigma_m_s: self.prior_speed_sigma_m_s,
            no_history_likelihood: self.no_history_likelihood,
        }
    }
}

/// Time spent in each phase of one frame, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    /// Classifying every pixel and run-length encoding the rows.
    pub classify_rle_ns: u64,
    /// Joining runs into regions.
    pub union_find_ns: u64,
    /// Region statistics and the minimum-area filter.
    pub blob_stats_ns: u64,
    /// Patterns, heuristics and filling the detection frame.
    pub patterns_ns: u64,
    /// All of it, validation included.
    pub total_ns: u64,
}

/// Why a vision pipeline could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// A setting is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// No camera was given.
    #[error("vision needs at least one camera model")]
    NoCameras,
    /// Two camera models have one id.
    #[error("camera id {0} is configured twice")]
    DuplicateCamera(u32),
    /// A camera that is not above the robots' tops.
    #[error(
        "camera {camera_id} at {height_m} m is not above the robots' tops at {robot_height_m} m"
    )]
    CameraTooLow {
        /// The camera.
        camera_id: u32,
        /// Its height.
        height_m: f64,
        /// The robots' height.
        robot_height_m: f64,
    },
}

/// What vision remembers of one camera's view.
#[derive(Clone, Debug)]
struct CameraState {
    model: CameraModel,
    /// Per team (yellow, blue), per id.
    robots: [[MotionHistory; MAX_ROBOTS]; 2],
    ball: MotionHistory,
    last_time_ns: Option<u64>,
}

impl CameraState {
    fn new(model: CameraModel) -> Self {
        Self {
            model,
            robots: std::array::from_fn(|_| std::array::from_fn(|_| MotionHistory::new())),
            ball: MotionHistory::new(),
            last_time_ns: None,
        }
    }

    fn forget(&mut self) {
        for history in self.robots.iter_mut().flatten() {
            history.clear();
        }
        self.ball.clear();
    }
}

/// A candidate with its team and its weighted sum.
#[derive(Clone, Copy, Debug)]
struct Scored {
    team: usize,
    candidate: Candidate,
    score: f64,
}

/// Camera frames to detections (paper section 3).
#[derive(Debug)]
pub struct Vision {
    config: VisionConfig,
    change: ChangeModel,
    table: ColorTable,
    cameras: Vec<CameraState>,
    robot_height_m: f64,
    ball_radius_m: f64,
    blobs: BlobDetector,
    butterfly: ButterflyDetector,
    // Per-frame buffers, kept to avoid allocation.
    centers: Vec<Point2<f64>>,
    center_blobs: Vec<Blob>,
    dots: Vec<(Point2<f64>, DotColor)>,
    candidates: Vec<Candidate>,
    scored: Vec<Scored>,
    used_dots: Vec<bool>,
    /// Per team: whether each team-colour blob became a robot.
    used_centers: [Vec<bool>; 2],
    balls: Vec<(f64, DetectedBall)>,
}

const TEAM_CLASSES: [ColorClass; 2] = [ColorClass::Yellow, ColorClass::Blue];

impl Vision {
    /// A pipeline classifying with `table`, seeing through `cameras`, reading robots
    /// that wear `patterns` on top of `robot` (its `height`) on `field` (its ball
    /// radius). Fails, naming the problem, on a bad setting or camera list.
    pub fn new(
        config: &VisionConfig,
        table: ColorTable,
        cameras: Vec<CameraModel>,
        patterns: PatternTable,
        robot: &RobotModel,
        field: &Field,
    ) -> Result<Self, SetupError> {
        config.validate()?;
        if cameras.is_empty() {
            return Err(SetupError::NoCameras);
        }
        for (i, camera) in cameras.iter().enumerate() {
            if cameras[..i].iter().any(|c| c.camera_id == camera.camera_id) {
                return Err(SetupError::DuplicateCamera(camera.camera_id));
            }
            let above = camera.position[2] - robot.height;
            if above.is_nan() || above <= 0.0 {
                return Err(SetupError::CameraTooLow {
                    camera_id: camera.camera_id,
                    height_m: camera.position[2],
                    robot_height_m: robot.height,
                });
            }
        }
        Ok(Self {
            config: config.clone(),
            change: config.change_model(),
            table,
            cameras: cameras.into_iter().map(CameraState::new).collect(),
            robot_height_m: robot.height,
            ball_radius_m: f64::from(field.size.ball_radius),
            blobs: BlobDetector::new(),
            butterfly: ButterflyDetector::new(patterns, config.match_params()),
            centers: Vec::new(),
            center_blobs: Vec::new(),
            dots: Vec::new(),
            candidates: Vec::new(),
            scored: Vec::new(),
            used_dots: Vec::new(),
            used_centers: [Vec::new(), Vec::new()],
            balls: Vec::new(),
        })
    }

    /// The settings in use.
    pub fn config(&self) -> &VisionConfig {
        &self.config
    }

    /// The colour table in use.
    pub fn table(&self) -> &ColorTable {
        &self.table
    }

    /// Forgets every camera's history of detections (the minimum-change heuristic
    /// starts afresh), as after a restart of the match. Time running backwards in
    /// [`process`](Self::process) does the same for that camera.
    pub fn reset_history(&mut self) {
        for camera in &mut self.cameras {
            camera.forget();
            camera.last_time_ns = None;
        }
    }

    /// The blobs of the last frame processed.
    pub fn blobs(&self) -> &[Blob] {
        self.blobs.blobs()
    }

    /// Detects the ball and the robots in `frame`, captured at `capture_time_ns`,
    /// into `out` (all but its header): camera id, balls best first, robots of each
    /// team by id, at most one per team and id. Returns the time each phase took.
    ///
    /// A frame whose layout is invalid, whose camera is not configured or whose size
    /// is not its camera's is an error naming the problem; `out` then holds no
    /// detections.
    pub fn process(
        &mut self,
        frame: &CameraFrame,
        capture_time_ns: u64,
        out: &mut DetectionFrame,
    ) -> Result<PhaseTimes, VisionError> {
        let start = Instant::now();
        out.camera_id = frame.camera_id;
        out.ball_count = 0;
        out.yellow_count = 0;
        out.blue_count = 0;
        let camera_index = self.camera_index(frame)?;
        let mut times = PhaseTimes::default();
        let mut lap = Instant::now();
        let mut phase = |slot: &mut u64| {
            let now = Instant::now();
            *slot = (now - lap).as_nanos() as u64;
            lap = now;
        };
        self.blobs.encode_frame(frame, &self.table)?;
        phase(&mut times.classify_rle_ns);
        self.blobs.connect();
        phase(&mut times.union_find_ns);
        self.blobs.extract(self.config.min_blob_area_px);
        phase(&mut times.blob_stats_ns);
        self.detect(camera_index, capture_time_ns, out);
        phase(&mut times.patterns_ns);
        times.total_ns = start.elapsed().as_nanos() as u64;
        Ok(times)
    }

    /// Checks that `frame` can be processed (what [`process`](Self::process) checks
    /// first): a valid layout, a configured camera, its camera's size. A stage checks
    /// before it loans an output frame, so that bad input publishes nothing.
    pub fn check(&self, frame: &CameraFrame) -> Result<(), VisionError> {
        self.camera_index(frame).map(|_| ())
    }

    fn camera_index(&self, frame: &CameraFrame) -> Result<usize, VisionError> {
        frame.validate()?;
        let camera_index = self
            .cameras
            .iter()
            .position(|c| c.model.camera_id == frame.camera_id)
            .ok_or_else(|| VisionError::UnknownCamera {
                camera_id: frame.camera_id,
                configured: self.cameras.iter().map(|c| c.model.camera_id).collect(),
            })?;
        let model = &self.cameras[camera_index].model;
        if (frame.width, frame.height) != (model.width, model.height) {
            return Err(VisionError::CameraSizeMismatch {
                camera_id: frame.camera_id,
                width: frame.width,
                height: frame.height,
                expected_width: model.width,
                expected_height: model.height,
            });
        }
        Ok(camera_index)
    }

    fn detect(&mut self, camera_index: usize, time_ns: u64, out: &mut DetectionFrame) {
        let Some(camera) = self.cameras.get_mut(camera_index) else {
            return;
        };
        if camera.last_time_ns.is_some_and(|last| time_ns < last) {
            camera.forget();
        }
        camera.last_time_ns = Some(time_ns);
        let weights = self.config.change_weight + self.config.match_weight;
        let score = |change: f64, probability: f64| {
            (self.config.change_weight * change + self.config.match_weight * probability) / weights
        };

        // Identification dots, at the robots' top.
        let h = self.robot_height_m;
        self.dots.clear();
        for (class, color) in [
            (ColorClass::Green, DotColor::Green),
            (ColorClass::Pink, DotColor::Pink),
        ] {
            for blob in self.blobs.blobs_of(class) {
                self.dots
                    .push((camera.model.unproject(blob.centroid_px, h), color));
            }
        }
        self.used_dots.clear();
        self.used_dots.resize(self.dots.len(), false);

        // Candidates of both teams, scored.
        self.scored.clear();
        for (team, class) in TEAM_CLASSES.into_iter().enumerate() {
            self.center_blobs.clear();
            self.center_blobs
                .extend_from_slice(self.blobs.blobs_of(class));
            self.centers.clear();
            self.centers.extend(
                self.center_blobs
                    .iter()
                    .map(|b| camera.model.unproject(b.centroid_px, h)),
            );
            self.used_centers[team].clear();
            self.used_centers[team].resize(self.centers.len(), false);
            self.candidates.clear();
            self.butterfly
                .candidates(&self.centers, &self.dots, &mut self.candidates);
            for candidate in &self.candidates {
                let Some(history) = camera.robots[team].get(candidate.id as usize) else {
                    continue;
                };
                let change = history.likelihood(
                    &self.change,
                    time_ns,
                    candidate.position,
                    Some(candidate.heading),
                );
                self.scored.push(Scored {
                    team,
                    candidate: *candidate,
                    score: score(change, candidate.probability),
                });
            }
        }
        // The largest sums become robots, each id and blob used once.
        self.scored.sort_by(|a, b| {
            b.score
                .total_cmp(&a.score)
                .then(a.team.cmp(&b.team))
                .then(a.candidate.id.cmp(&b.candidate.id))
        });
        let mut taken = [[false; MAX_ROBOTS]; 2];
        let mut robots = [[DetectedRobot::default(); MAX_ROBOTS]; 2];
        let mut found = [[false; MAX_ROBOTS]; 2];
        for scored in &self.scored {
            let c = &scored.candidate;
            let id = c.id as usize;
            let dots_free = c
                .dots
                .iter()
                .flatten()
                .all(|&d| !self.used_dots.get(d).copied().unwrap_or(true));
            if scored.score < self.config.min_confidence
                || id >= MAX_ROBOTS
                || taken[scored.team][id]
                || self.used_centers[scored.team]
                    .get(c.center)
                    .is_none_or(|&used| used)
                || !dots_free
            {
                continue;
            }
            taken[scored.team][id] = true;
            if let Some(used) = self.used_centers[scored.team].get_mut(c.center) {
                *used = true;
            }
            for &d in c.dots.iter().flatten() {
                if let Some(used) = self.used_dots.get_mut(d) {
                    *used = true;
                }
            }
            let pixel = camera
                .model
                .project(Point3::new(c.position.x, c.position.y, h))
                .unwrap_or_default();
            robots[scored.team][id] = DetectedRobot {
                id: c.id,
                confidence: scored.score as f32,
                position: [c.position.x as f32, c.position.y as f32],
                heading: c.heading as f32,
                height: h as f32,
                pixel: [pixel.x as f32, pixel.y as f32],
                no_heading: 0,
            };
            found[scored.team][id] = true;
        }
        for team in 0..2 {
            let (list, count) = match team {
                0 => (&mut out.yellow, &mut out.yellow_count),
                _ => (&mut out.blue, &mut out.blue_count),
            };
            *list = [DetectedRobot::default(); MAX_ROBOTS];
            let mut n = 0;
            for id in 0..MAX_ROBOTS {
                if found[team][id] {
                    let robot = robots[team][id];
                    list[n] = robot;
                    n += 1;
                    let position =
                        Point2::new(f64::from(robot.position[0]), f64::from(robot.position[1]));
                    camera.robots[team][id].record(
                        &self.change,
                        time_ns,
                        position,
                        f64::from(robot.heading),
                    );
                }
            }
            *count = n as u32;
        }

        // The ball: orange blobs, scored by size and minimum change.
        let z = self.ball_radius_m;
        let radius_px = z / camera.model.metres_per_pixel(z);
        let expected_area_px = std::f64::consts::PI * radius_px * radius_px;
        self.balls.clear();
        for blob in self.blobs.blobs_of(ColorClass::Orange) {
            let position = camera.model.unproject(blob.centroid_px, z);
            let log_ratio = (f64::from(blob.area_px) / expected_area_px).ln();
            let sigma = self.config.ball_area_log_sigma;
            let size = (-0.5 * (log_ratio / sigma) * (log_ratio / sigma)).exp();
            let change = camera
                .ball
                .likelihood(&self.change, time_ns, position, None);
            let confidence = score(change, size);
            if confidence >= self.config.min_confidence {
                self.balls.push((
                    confidence,
                    DetectedBall {
                        position: [position.x as f32, position.y as f32],
                        height: 0.0,
                        confidence: confidence as f32,
                        pixel: [blob.centroid_px.x as f32, blob.centroid_px.y as f32],
                        area_px: blob.area_px,
                        reserved: 0,
                    },
                ));
            }
        }
        self.balls.sort_by(|a, b| b.0.total_cmp(&a.0));
        out.balls = [DetectedBall::default(); MAX_BALLS];
        for (slot, (_, ball)) in out.balls.iter_mut().zip(&self.balls) {
            *slot = *ball;
        }
        out.ball_count = self.balls.len().min(MAX_BALLS) as u32;
        if let Some((_, best)) = self.balls.first() {
            let position = Point2::new(f64::from(best.position[0]), f64::from(best.position[1]));
            camera.ball.record(&self.change, time_ns, position, 0.0);
        }
    }
}
