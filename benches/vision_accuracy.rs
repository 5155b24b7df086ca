//! The paper's vision experiment (section 7.1, Fig. 9) in the simulator: the neural
//! network calibrated once (35 samples at 1000 lux and 35 at 600 lux) against manual
//! thresholds (one HSV box a colour, fitted to 35 samples at each of 6 levels from 400
//! to 1600 lux), both baked into RGB tables and run through the same pipeline on the
//! same frames.
//!
//! The robots of both teams wander: each drives at 1.5 m/s to a random point on the
//! field and turns to a random heading, and picks a new point on arrival or after 3 s
//! stopped (a robot stops rather than come within 0.3 m of another, centre to centre:
//! 12 cm between hulls, as robots that avoid each other keep). Cycles of 4,000 frames at
//! each of 4 luminance levels (400, 600, 1000 and 1600 lux: the two the network was
//! trained at, one darker and one brighter). A robot counts as correctly detected in a
//! frame when a detection of its team and id lies within 50 mm of it. Reported per
//! level and method: the worst-case robot's detection percentage (Fig. 9's measure),
//! the mean, id errors (a detection with no robot of that team and id within 100 mm),
//! and the position and heading errors of the correct detections.
//!
//! `cargo bench --bench vision_accuracy` (`VISION_ACCURACY_FRAMES`, default 4000 a
//! level). Results: `target/bench/vision_accuracy.json`, chart
//! `target/bench/vision_accuracy.svg`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::time::Instant;

use ipc_types::{CameraFrame, DetectionFrame, TeamColor};
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde_json::{Value, json};
use sim::calibration::{Match, PAPER_LEVELS_LUX, Venue};
use support::chart::{Series, line_chart};
use vision::{
    ColorClass, ColorTable, Hsv, Mlp, Sample, TableKind, TrainConfig, Vision, VisionConfig,
};

const LEVELS_LUX: [f64; 4] = [400.0, 600.0, 1000.0, 1600.0];
const THRESHOLD_LEVELS_LUX: [f64; 6] = [400.0, 640.0, 880.0, 1120.0, 1360.0, 1600.0];
const SPEED_M_S: f64 = 1.5;
const TURN_RAD_S: f64 = 4.0;
const STOPPED_LIMIT_S: f64 = 3.0;
/// Closest two robots' centres may come, m. Closer (0.2 m, hulls 2 cm apart) both
/// methods lose and misread robots in contact alike, which says nothing about colour.
const CLEARANCE_M: f64 = 0.3;
const CORRECT_M: f64 = 0.05;
const ID_ERROR_M: f64 = 0.1;
const DT_S: f64 = 1.0 / 60.0;

fn frames_from_env() -> usize {
    std::env::var("VISION_ACCURACY_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &usize| n >= 10)
        .unwrap_or(4000)
}

/// Manual thresholds: one HSV box a colour of interest, the smallest that holds every
/// sample of the colour (hue as the shortest arc); the first box that holds a pixel
/// names its class, none is background.
struct Thresholds {
    boxes: Vec<HsvBox>,
}

/// A colour's box: hue from `start` along `arc` degrees, saturation and value ranges.
struct HsvBox {
    class: ColorClass,
    start: f32,
    arc: f32,
    s: [f32; 2],
    v: [f32; 2],
}

impl Thresholds {
    fn fit(samples: &[Sample]) -> Self {
        let mut boxes = Vec::new();
        for class in ColorClass::ALL {
            if class == ColorClass::Background {
                continue;
            }
            let colours: Vec<Hsv> = samples
                .iter()
                .filter(|s| s.class == class)
                .map(|s| Hsv::from_rgb(s.rgb))
                .collect();
            if colours.is_empty() {
                continue;
            }
            // The shortest arc holding every hue: the complement of the widest gap.
            let mut hues: Vec<f32> = colours.iter().map(|c| c.h_deg).collect();
            hues.sort_by(f32::total_cmp);
            let (mut gap, mut start) = (360.0 - hues[hues.len() - 1] + hues[0], hues[0]);
            for pair in hues.windows(2) {
                if pair[1] - pair[0] > gap {
                    gap = pair[1] - pair[0];
                    start = pair[1];
                }
            }
            let range = |f: fn(&Hsv) -> f32| {
                colours
                    .iter()
                    .map(f)
                    .fold([f32::MAX, f32::MIN], |[lo, hi], v| [lo.min(v), hi.max(v)])
            };
            boxes.push(HsvBox {
                class,
                start,
                arc: 360.0 - gap,
                s: range(|c| c.s),
                v: range(|c| c.v),
            });
        }
        Self { boxes }
    }

    fn classify(&self, hsv: Hsv) -> ColorClass {
        for b in &self.boxes {
            let along = (hsv.h_deg - b.start).rem_euclid(360.0);
            if along <= b.arc
                && (b.s[0]..=b.s[1]).contains(&hsv.s)
                && (b.v[0]..=b.v[1]).contains(&hsv.v)
            {
                return b.class;
            }
        }
        ColorClass::Background
    }
}

/// Where each robot is going and how long it has stood still.
struct Wanderer {
    target: Point2<f64>,
    heading: f64,
    stopped_s: f64,
}

fn random_target(rng: &mut Pcg64Mcg, half: (f64, f64)) -> (Point2<f64>, f64) {
    (
        Point2::new(
            rng.random_range(-half.0..half.0),
            rng.random_range(-half.1..half.1),
        ),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    )
}

/// Moves every robot one frame toward its target.
fn wander(game: &mut Match, wanderers: &mut [Wanderer], rng: &mut Pcg64Mcg) {
    let field = game.field().clone();
    let half = (field.half_length() - 0.1, field.half_width() - 0.1);
    let robots = &mut game.simulation.physics_mut().robots;
    for i in 0..robots.len() {
        let w = &mut wanderers[i];
        let to_target = w.target - robots[i].position;
        let step = to_target.norm().min(SPEED_M_S * DT_S);
        let next = robots[i].position + to_target.try_normalize(1e-9).unwrap_or_default() * step;
        let blocked = robots
            .iter()
            .enumerate()
            .any(|(j, other)| j != i && (other.position - next).norm() < CLEARANCE_M);
        let robot = &mut robots[i];
        if blocked || step < 1e-6 {
            w.stopped_s += DT_S;
        } else {
            robot.position = next;
            w.stopped_s = 0.0;
        }
        let turn = field::wrap_angle(w.heading - robot.heading);
        robot.heading =
            field::wrap_angle(robot.heading + turn.clamp(-TURN_RAD_S * DT_S, TURN_RAD_S * DT_S));
        let arrived = (w.target - robot.position).norm() < 0.01;
        if arrived || w.stopped_s > STOPPED_LIMIT_S {
            (w.target, w.heading) = random_target(rng, half);
            w.stopped_s = 0.0;
        }
    }
}

/// One method's tally over a cycle.
#[derive(Default)]
struct Tally {
    /// Per robot (in physics order): frames correctly detected.
    correct: Vec<u64>,
    id_errors: u64,
    detections: u64,
    position_errors_m: Vec<f64>,
    heading_errors_rad: Vec<f64>,
}

impl Tally {
    fn judge(&mut self, game: &Match, out: &DetectionFrame) {
        let poses = game.poses();
        self.correct.resize(poses.len(), 0);
        for (team, list) in [
            (TeamColor::Yellow, &out.yellow[..out.yellow_count as usize]),
            (TeamColor::Blue, &out.blue[..out.blue_count as usize]),
        ] {
            for seen in list {
                self.detections += 1;
                let position =
                    Point2::new(f64::from(seen.position[0]), f64::from(seen.position[1]));
                let Some((index, pose)) = poses
                    .iter()
                    .enumerate()
                    .find(|(_, p)| p.team == team && p.id == seen.id)
                else {
                    self.id_errors += 1;
                    continue;
                };
                let error = (position - pose.position).norm();
                if error > ID_ERROR_M {
                    self.id_errors += 1;
                }
                if error <= CORRECT_M {
                    self.correct[index] += 1;
                    self.position_errors_m.push(error);
                    let turn = field::wrap_angle(f64::from(seen.heading) - pose.heading).abs();
                    self.heading_errors_rad.push(turn);
                }
            }
        }
    }

    fn summary(&mut self, frames: usize) -> Value {
        let percent: Vec<f64> = self
            .correct
            .iter()
            .map(|&c| 100.0 * c as f64 / frames as f64)
            .collect();
        let worst = percent.iter().copied().fold(f64::INFINITY, f64::min);
        let mean = percent.iter().sum::<f64>() / percent.len().max(1) as f64;
        let stats = |values: &mut Vec<f64>, scale: f64| {
            values.sort_by(f64::total_cmp);
            let at = |q: f64| {
                values
                    .get(((values.len().max(1) - 1) as f64 * q).round() as usize)
                    .map_or(0.0, |v| v * scale)
            };
            let mean = values.iter().sum::<f64>() / values.len().max(1) as f64 * scale;
            json!({ "mean": mean, "p50": at(0.5), "p99": at(0.99), "max": at(1.0) })
        };
        json!({
            "worst_robot_percent": worst,
            "mean_robot_percent": mean,
            "per_robot_percent": percent,
            "detections": self.detections,
            "id_errors": self.id_errors,
            "position_error_mm": stats(&mut self.position_errors_m, 1e3),
            "heading_error_deg": stats(&mut self.heading_errors_rad, 180.0 / std::f64::consts::PI),
        })
    }
}

fn pipeline(table: ColorTable, venue: &Venue) -> Vision {
    Vision::new(
        &VisionConfig::default(),
        table,
        vec![venue.camera.clone()],
        venue.patterns.clone(),
        &venue.robot,
        &venue.field,
    )
    .expect("vision")
}

fn main() {
    let frames = frames_from_env();
    let started = Instant::now();
    let venue = Venue::default();
    let samples = venue.calibration(&PAPER_LEVELS_LUX, |_, _, _| {});
    let network = Mlp::train(&samples, &TrainConfig::default(), |_, _| {}).expect("trains");
    let threshold_samples = venue.calibration(&THRESHOLD_LEVELS_LUX, |_, _, _| {});
    let thresholds = Thresholds::fit(&threshold_samples);
    let methods: [(&str, ColorTable); 2] = [
        ("neural network", ColorTable::bake(&network, TableKind::Rgb)),
        (
            "manual thresholds",
            ColorTable::bake_with(TableKind::Rgb, |hsv| thresholds.classify(hsv)),
        ),
    ];
    println!(
        "calibrated: network on {} samples (1000 and 600 lux), thresholds on {} (6 levels, 400..1600 lux) in {:.1} s",
        samples.len(),
        threshold_samples.len(),
        started.elapsed().as_secs_f64()
    );

    let mut game = Match::at(&venue, 901);
    let mut rng = Pcg64Mcg::seed_from_u64(901);
    let field = game.field().clone();
    let half = (field.half_length() - 0.1, field.half_width() - 0.1);
    let mut wanderers: Vec<Wanderer> = game
        .simulation
        .physics()
        .robots
        .iter()
        .map(|_| {
            let (target, heading) = random_target(&mut rng, half);
            Wanderer {
                target,
                heading,
                stopped_s: 0.0,
            }
        })
        .collect();
    // The ball lies still, clear of the robots' paths as much as chance allows.
    game.simulation
        .physics_mut()
        .place_ball(Point2::new(0.0, field.half_width() + 0.2));

    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    let mut visions: Vec<Vision> = methods
        .iter()
        .map(|(_, table)| pipeline(table.clone(), &venue))
        .collect();
    let mut levels = Vec::new();
    let mut series: Vec<Series> = methods
        .iter()
        .map(|(name, _)| Series {
            label: format!("{name} (worst robot)"),
            points: Vec::new(),
        })
        .collect();
    println!(
        "{:<8} {:<18} {:>12} {:>11} {:>9} {:>12} {:>12}",
        "lux", "method", "worst robot", "mean robot", "id errors", "pos p99 mm", "head p99 deg"
    );
    let mut frame_index = 0u64;
    for (level, &lux) in LEVELS_LUX.iter().enumerate() {
        let renderer = game.renderer(lux, 1000 + level as u64);
        for vision in &mut visions {
            vision.reset_history();
        }
        let mut tallies: Vec<Tally> = methods.iter().map(|_| Tally::default()).collect();
        for _ in 0..frames {
            wander(&mut game, &mut wanderers, &mut rng);
            renderer.render(&game.simulation.scene(), frame_index, &mut frame);
            let time_ns = frame_index * 16_666_667;
            for (vision, tally) in visions.iter_mut().zip(&mut tallies) {
                vision
                    .process(&frame, time_ns, &mut out)
                    .expect("valid frame");
                tally.judge(&game, &out);
            }
            frame_index += 1;
        }
        let mut by_method = serde_json::Map::new();
        for (((name, _), tally), line) in methods.iter().zip(&mut tallies).zip(&mut series) {
            let summary = tally.summary(frames);
            let worst = summary["worst_robot_percent"].as_f64().unwrap_or(0.0);
            println!(
                "{lux:<8} {name:<18} {worst:>11.1}% {:>10.1}% {:>9} {:>12.1} {:>12.2}",
                summary["mean_robot_percent"].as_f64().unwrap_or(0.0),
                summary["id_errors"],
                summary["position_error_mm"]["p99"].as_f64().unwrap_or(0.0),
                summary["heading_error_deg"]["p99"].as_f64().unwrap_or(0.0),
            );
            line.points.push((lux, worst));
            by_method.insert((*name).to_owned(), summary);
        }
        levels.push(json!({ "lux": lux, "frames": frames, "methods": by_method }));
    }
    line_chart(
        "vision_accuracy",
        "Frames where the worst-detected robot was found (cf. paper Fig. 9)",
        "luminance (lux)",
        "frames detected (%)",
        &series,
    );
    support::write_json(
        "vision_accuracy",
        &json!({
            "protocol": {
                "network_calibration_lux": PAPER_LEVELS_LUX,
                "threshold_calibration_lux": THRESHOLD_LEVELS_LUX,
                "samples_per_level": 35,
                "robots": wanderers.len(),
                "speed_m_s": SPEED_M_S,
                "correct_within_mm": CORRECT_M * 1e3,
                "id_error_beyond_mm": ID_ERROR_M * 1e3,
                "frames_per_level": frames,
            },
            "levels": levels,
            "wall_s": started.elapsed().as_secs_f64(),
        }),
    );
}
