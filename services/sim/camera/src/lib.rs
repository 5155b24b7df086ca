//! The simulator's ceiling camera: renders the field, the robots with their butterfly
//! patterns (paper section 3.3) and the ball into RGB8 [`CameraFrame`]s, as a camera
//! 4 m up sees them. Vision classifies these pixels with a neural-network colour table
//! trained across lighting levels (section 3.1, experiment 7.1: 400 to 1600 lux), so
//! the colours follow one fixed, documented luminance model and are reproducible from
//! a seed.
//!
//! The static field is rendered once (and again when the lux level changes); a frame
//! copies it, draws the moving things inside their bounding boxes and adds precomputed
//! noise, so it costs about two passes over the image.
//!
//! # Geometry
//!
//! Everything goes through [`CameraModel`]: the carpet, lines and goal feet at z = 0,
//! goal walls swept up to `goal_height`, a robot's body swept from its foot to its top
//! at `RobotModel::height` (so tops look slightly larger and shifted outward, and near
//! the image edges the black side shows), its five dots on the top, and the ball as the
//! outline of a sphere around its centre (a disc of radius 21.5 mm at its height,
//! stretched away from the image centre by `1 / cos` of its angle off the camera's
//! axis). Edges are anti-aliased by per-pixel coverage with a one-pixel ramp.
//!
//! Robots whose id has no pattern in the table are not drawn at all: a robot without a
//! valid pattern could not take part in a match. Things are drawn lowest first: a ball
//! below the robots' tops before the robots, a higher one after them.
//!
//! # Luminance model
//!
//! A pixel showing material `m` with linear albedo `a_m` (RGB, 0..1) at `lux` has, per
//! channel `c`, before noise,
//!
//! ```text
//! value_c = sat(round(255 · a_m,c · B(lux) · S_c(lux) · G(p, q)))
//! B(lux)  = (max(lux, 0) / 1000)^0.8                          brightness
//! S(lux)  = (1 + 0.15 t, 1, 1 − 0.15 t),  t = clamp(1 − lux / 1000, −1, 1)
//! G(p, q) = max(0, 1 + u · (0.4 · H(p) − 0.5 · ρ(q)²))         uneven lighting
//! H(p)    = Σ_{k=1..4} w_k · exp(−|p − c_k|² / (2 σ_k²))       lamp hot spots
//! ```
//!
//! where `sat` saturates to 0..=255; `S` makes low light warmer (400 lux: red × 1.09,
//! blue × 0.91) and bright light cooler (1600 lux: red × 0.91, blue × 1.09); `u` is
//! [`RenderSettings::uneven_lighting`]; `p` is the field point (m) and `q` the image
//! point (px); the lamps' centres `c_k` are uniform over the area inside the boundary
//! walls, their weights `w_k` uniform in [0.5, 1] and their widths `σ_k` uniform in
//! [0.75, 1.5] m, all drawn from [`RenderSettings::seed`]; `ρ(q)` is the distance of
//! `q` from the image centre over half the image diagonal (vignetting: 0 at the centre,
//! 1 in the corners). The background takes `G` at each pixel (`p` the carpet point it
//! sees); a robot or the ball takes `G` at its centre for all its pixels. An edge pixel
//! is the coverage-weighted mean of the values either side; with motion blur, the mean
//! over the sub-exposure instants.
//!
//! | material        | albedo (R, G, B)   | 8 bits at 1000 lux, G = 1 |
//! |-----------------|--------------------|---------------------------|
//! | carpet          | 0.20, 0.42, 0.22   | 51, 107, 56               |
//! | field line      | 0.82, 0.84, 0.82   | 209, 214, 209             |
//! | goal wall       | 0.60, 0.60, 0.62   | 153, 153, 158             |
//! | robot body/top  | 0.07, 0.07, 0.08   | 18, 18, 20                |
//! | yellow marker   | 0.86, 0.78, 0.12   | 219, 199, 31              |
//! | blue marker     | 0.11, 0.27, 0.78   | 28, 69, 199               |
//! | green dot       | 0.15, 0.80, 0.28   | 38, 204, 71               |
//! | pink dot        | 0.91, 0.31, 0.62   | 232, 79, 158              |
//! | orange ball     | 0.92, 0.40, 0.06   | 235, 102, 15              |
//!
//! Yellow, orange and pink stay apart across 400..1600 lux: yellow keeps green near
//! red, orange has half the green of yellow and no blue, pink has much blue. White
//! lines saturate above about 1200 lux, as on a real camera with fixed exposure.
//!
//! # Noise
//!
//! Sensor noise `n = σ √3 (U1 + U2 + U3 + U4 − 2)` (four uniforms, Irwin–Hall: standard
//! deviation `σ` = [`RenderSettings::noise_sigma`], bounded at ±3.46 σ), rounded, is
//! drawn once for one image's worth of channels from the seed; frame `f` reads that
//! table cyclically from an offset hashed from the seed and `f`, and adds it with
//! saturation: `final = clamp(value + n, 0, 255)`. σ = 0 adds nothing. The same scene,
//! settings, seed and frame index give the same bytes.
//!
//! # Motion blur
//!
//! Off by default. When on, a moving object is drawn at `S` instants
//! `t_k = T ((k + ½) / S − ½)`, k = 0..S, of the exposure `T` =
//! [`RenderSettings::exposure_ms`] centred on the scene's time, at `position + velocity ·
//! t_k` and `heading + angular_velocity · t_k`, and each pixel is the mean of the `S`
//! renders; `S = min(16, 1 + ⌈2 · smear⌉)` for a smear of `smear` pixels over `T`.

#![forbid(unsafe_code)]

mod light;
mod noise;
mod raster;
mod sprite;

pub use light::{GAMMA, Material, WARMTH, brightness, color_shift, exposure, pixel_value};

use field::Field;
use field::camera::CameraModel;
use ipc_types::{CameraFrame, MAX_CAMERA_HEIGHT, MAX_CAMERA_WIDTH, TeamColor};
use nalgebra::{Point2, Point3, Vector2, Vector3};
use patterns::{DotColor, PatternTable};
use robot_model::RobotModel;
use serde::{Deserialize, Serialize};

use light::Lighting;
use noise::NoiseTable;
use sprite::{BallSprite, RobotColors, RobotSprite, Sprite, draw};

/// A robot as the renderer needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRobot {
    /// Its team, which colours the centre dot.
    pub team: TeamColor,
    /// Its id in the pattern table; a robot whose id is not in it is not drawn.
    pub id: u32,
    /// Centre on the carpet, m.
    pub position: Point2<f64>,
    /// Angle from field +x to the robot's forward, counter-clockwise, rad.
    pub heading: f64,
    /// Velocity, m/s (for motion blur).
    pub velocity: Vector2<f64>,
    /// Angular velocity, counter-clockwise, rad/s (for motion blur).
    pub angular_velocity: f64,
}

/// The ball as the renderer needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneBall {
    /// Centre, m; z is the centre's height above the carpet.
    pub position: Point3<f64>,
    /// Velocity, m/s (for motion blur).
    pub velocity: Vector3<f64>,
}

/// Everything that moves, at the middle of the exposure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Robots of both teams.
    pub robots: Vec<SceneRobot>,
    /// The ball, if it is on the field.
    pub ball: Option<SceneBall>,
}

/// How the camera renders: lighting, noise and blur.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    /// Illuminance on the field, lux.
    pub luminance_lux: f64,
    /// Standard deviation of the sensor noise, on 0..255.
    pub noise_sigma: f64,
    /// Strength of the lamps' hot spots and the vignetting, 0..1.
    pub uneven_lighting: f64,
    /// Smears moving things over the exposure.
    pub motion_blur: bool,
    /// Exposure time for motion blur, ms.
    pub exposure_ms: f64,
    /// Seeds the lamps and the noise.
    pub seed: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            luminance_lux: 1000.0,
            noise_sigma: 3.0,
            uneven_lighting: 0.25,
            motion_blur: false,
            exposure_ms: 4.0,
            seed: 0,
        }
    }
}

impl RenderSettings {
    /// Checks that every setting is in range; errors name the setting.
    pub fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("luminance_lux", self.luminance_lux, 0.0, 1e6),
            ("noise_sigma", self.noise_sigma, 0.0, 32.0),
            ("uneven_lighting", self.uneven_lighting, 0.0, 1.0),
            ("exposure_ms", self.exposure_ms, 0.0, 100.0),
        ];
        for (name, value, min, max) in ranges {
            if !(min..=max).contains(&value) {
                return Err(format!("{name} = {value} is outside {min}..={max}"));
            }
        }
        Ok(())
    }
}

/// Renders camera frames of one camera.
#[derive(Clone)]
pub struct Renderer {
    camera: CameraModel,
    robot: RobotModel,
    patterns: PatternTable,
    settings: RenderSettings,
    ball_radius_m: f64,
    lighting: Lighting,
    /// Per pixel: the albedo mix of carpet, lines and goals times `G`.
    shading: Vec<[f32; 3]>,
    /// `255 B S` per channel at the current lux level.
    exposure: [f64; 3],
    /// The field at the current lux level, RGB8.
    background: Vec<u8>,
    noise: NoiseTable,
}

impl std::fmt::Debug for Renderer {
    /// The camera and settings; not the megabytes of background and noise.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("camera", &self.camera)
            .field("patterns", &self.patterns.set())
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Renderer {
    /// A renderer for `camera` over `field`, drawing robots shaped as `robot` wearing
    /// `patterns`. Fails, naming the problem, if the settings are out of range or the
    /// image does not fit a [`CameraFrame`].
    pub fn new(
        field: &Field,
        camera: &CameraModel,
        robot: &RobotModel,
        patterns: &PatternTable,
        settings: &RenderSettings,
    ) -> Result<Self, String> {
        settings.validate()?;
        let (width, height) = (camera.width as usize, camera.height as usize);
        if !(1..=MAX_CAMERA_WIDTH).contains(&width) || !(1..=MAX_CAMERA_HEIGHT).contains(&height) {
            return Err(format!(
                "a {width} x {height} image does not fit a camera frame of at most \
                 {MAX_CAMERA_WIDTH} x {MAX_CAMERA_HEIGHT}"
            ));
        }
        if camera.position[2] <= robot.height {
            return Err(format!(
                "camera {} is not above the robots",
                camera.camera_id
            ));
        }
        let lighting = Lighting::new(field, camera, settings.uneven_lighting, settings.seed);
        let shading = Self::shade_field(field, camera, &lighting);
        let mut renderer = Self {
            camera: camera.clone(),
            robot: robot.clone(),
            patterns: patterns.clone(),
            settings: settings.clone(),
            ball_radius_m: f64::from(field.size.ball_radius),
            lighting,
            shading,
            exposure: [0.0; 3],
            background: vec![0; 3 * width * height],
            noise: NoiseTable::new(3 * width * height, settings.noise_sigma, settings.seed),
        };
        renderer.set_luminance(settings.luminance_lux);
        Ok(renderer)
    }

    /// Albedo times gain at every pixel of the static field.
    fn shade_field(field: &Field, camera: &CameraModel, lighting: &Lighting) -> Vec<[f32; 3]> {
        let cover = raster::field_cover(field, camera);
        let [carpet, line, goal] = [Material::Carpet, Material::Line, Material::Goal]
            .map(|m| m.albedo().map(|a| a as f32));
        let width = camera.width as usize;
        cover
            .lines
            .iter()
            .zip(&cover.goals)
            .enumerate()
            .map(|(i, (&on_line, &on_goal))| {
                let gain = if lighting.is_even() {
                    1.0
                } else {
                    let pixel = Point2::new((i % width) as f64 + 0.5, (i / width) as f64 + 0.5);
                    lighting.gain(camera.unproject(pixel, 0.0), pixel) as f32
                };
                std::array::from_fn(|c| {
                    let ground = carpet[c] + (line[c] - carpet[c]) * on_line;
                    (ground + (goal[c] - ground) * on_goal) * gain
                })
            })
            .collect()
    }

    /// The settings in use (with the current lux level).
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// The camera rendered for.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Changes the illuminance (negative or NaN counts as 0) and re-renders the
    /// background.
    pub fn set_luminance(&mut self, lux: f64) {
        let lux = lux.max(0.0);
        self.settings.luminance_lux = lux;
        self.exposure = light::exposure(lux);
        let exposure = self.exposure.map(|e| e as f32);
        for (rgb, shade) in self.background.chunks_exact_mut(3).zip(&self.shading) {
            for c in 0..3 {
                // Saturating cast: rounds to nearest and clamps to 0..=255.
                rgb[c] = (shade[c] * exposure[c] + 0.5) as u8;
            }
        }
    }

    /// Renders `scene` into `frame`: sets its camera id and layout and writes every
    /// pixel of the image. `frame_index` picks the frame's noise.
    pub fn render(&self, scene: &Scene, frame_index: u64, frame: &mut CameraFrame) {
        frame.camera_id = self.camera.camera_id;
        frame.set_rgb8_layout(self.camera.width, self.camera.height);
        let pixels = &mut frame.pixels[..self.background.len()];
        pixels.copy_from_slice(&self.background);
        let (low_ball, high_ball) = match &scene.ball {
            Some(ball) if ball.position.z < self.robot.height => (Some(ball), None),
            ball => (None, ball.as_ref()),
        };
        if let Some(ball) = low_ball {
            self.draw_ball(pixels, ball);
        }
        for robot in &scene.robots {
            self.draw_robot(pixels, robot);
        }
        if let Some(ball) = high_ball {
            self.draw_ball(pixels, ball);
        }
        self.noise.apply(pixels, frame_index);
    }

    /// Sub-exposure times (s) for an object smearing `smear_px` over the exposure.
    fn instants(&self, smear_px: f64) -> impl Iterator<Item = f64> + use<> {
        let exposure_s = self.settings.exposure_ms / 1000.0;
        let count = if self.settings.motion_blur && smear_px > 0.0 {
            (1.0 + (2.0 * smear_px).ceil()).min(16.0) as u32
        } else {
            1
        };
        (0..count).map(move |k| exposure_s * ((f64::from(k) + 0.5) / f64::from(count) - 0.5))
    }

    /// `material`'s colour (0..255, unrounded) lit as at field point `point`.
    fn color(&self, material: Material, point: Point2<f64>, z: f64) -> [f64; 3] {
        let pixel = self
            .camera
            .project(Point3::new(point.x, point.y, z))
            .unwrap_or_else(Point2::origin);
        let gain = self.lighting.gain(point, pixel);
        std::array::from_fn(|c| material.albedo()[c] * self.exposure[c] * gain)
    }

    fn draw_robot(&self, pixels: &mut [u8], robot: &SceneRobot) {
        let Some(dots) = self.patterns.colors(robot.id) else {
            return;
        };
        let (h, position) = (self.robot.height, robot.position);
        let team = match robot.team {
            TeamColor::Yellow => Material::Yellow,
            TeamColor::Blue => Material::Blue,
        };
        let dot = |color| match color {
            DotColor::Green => Material::Green,
            DotColor::Pink => Material::Pink,
        };
        let mut colors: RobotColors = [[0.0; 3]; 6];
        for (slot, material) in colors
            .iter_mut()
            .zip([Material::Robot, team].into_iter().chain(dots.map(dot)))
        {
            *slot = self.color(material, position, h);
        }
        let scale = 1.0 / self.camera.metres_per_pixel(h);
        let exposure_s = self.settings.exposure_ms / 1000.0;
        let smear_px = (robot.velocity.norm()
            + robot.angular_velocity.abs() * self.robot.hull_radius)
            * exposure_s
            * scale;
        let instants: Vec<RobotSprite> = self
            .instants(smear_px)
            .filter_map(|t| {
                let pose = (
                    position + robot.velocity * t,
                    robot.heading + robot.angular_velocity * t,
                );
                RobotSprite::new(
                    &self.camera,
                    &self.robot,
                    self.patterns.layout(),
                    pose,
                    colors,
                )
            })
            .collect();
        self.draw(pixels, &instants);
    }

    fn draw_ball(&self, pixels: &mut [u8], ball: &SceneBall) {
        let center = ball.position;
        let color = self.color(Material::Ball, center.xy(), center.z);
        let smear_px = ball.velocity.norm() * self.settings.exposure_ms
            / 1000.0
            / self.camera.metres_per_pixel(center.z);
        let instants: Vec<BallSprite> = self
            .instants(smear_px)
            .filter_map(|t| {
                let at = center + ball.velocity * t;
                BallSprite::new(&self.camera, at, self.ball_radius_m, color)
            })
            .collect();
        self.draw(pixels, &instants);
    }

    fn draw<S: Sprite>(&self, pixels: &mut [u8], instants: &[S]) {
        let (width, height) = (self.camera.width as usize, self.camera.height as usize);
        draw(pixels, width, height, instants);
    }
}
