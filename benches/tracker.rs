//! The tracker's cost and what its filters are worth, in the headless simulator.
//!
//! Both teams play (the basic team on each side) while every frame the truth is
//! measured the way a camera would: Gaussian noise on positions and headings, one
//! robot in twenty and one ball in ten missed. The tracker filters those detections;
//! the same run scores the raw measurements (velocities by finite differences) against
//! the truth, so the filters' gain is a ratio from one run. 6 v 6 (division B) and
//! 11 v 11 (division A).
//!
//! `cargo bench --bench tracker` (seconds per division: `TRACKER_BENCH_S`, default 30).
//! Results: `target/bench/tracker.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::collections::HashMap;

use bytemuck::Zeroable;
use field::Division;
use ipc_types::{MAX_ROBOTS, TeamColor, WorldFrame};
use nalgebra::{Point2, Vector2};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use runtime::stats::{LatencySummary, new_histogram, record};
use serde_json::json;
use tracker::{BallDetection, Detections, RobotDetection, Tracker, TrackerConfig};

/// Camera noise on positions, m (ssl-vision on a calibrated field: a few millimetres).
const POSITION_NOISE_M: f64 = 0.004;
/// Camera noise on headings, rad.
const HEADING_NOISE_RAD: f64 = 0.03;
/// Share of robot detections missed.
const ROBOT_MISS: f64 = 0.05;
/// Share of ball detections missed.
const BALL_MISS: f64 = 0.1;
/// Seconds of play before scoring starts, while tracks are confirmed.
const SETTLE_S: f64 = 1.0;

/// Root-mean-square error accumulator.
#[derive(Default)]
struct Rms {
    sum: f64,
    count: u64,
}

impl Rms {
    fn add(&mut self, error: f64) {
        self.sum += error * error;
        self.count += 1;
    }

    fn value(&self) -> f64 {
        if self.count == 0 {
            f64::NAN
        } else {
            (self.sum / self.count as f64).sqrt()
        }
    }
}

/// Errors of one estimator: robot position, heading and velocity, ball position and
/// velocity.
#[derive(Default)]
struct Errors {
    robot_position: Rms,
    robot_heading: Rms,
    robot_velocity: Rms,
    ball_position: Rms,
    ball_velocity: Rms,
}

impl Errors {
    fn json(&self) -> serde_json::Value {
        json!({
            "robot_position_rms_mm": self.robot_position.value() * 1e3,
            "robot_heading_rms_deg": self.robot_heading.value().to_degrees(),
            "robot_velocity_rms_m_s": self.robot_velocity.value(),
            "ball_position_rms_mm": self.ball_position.value() * 1e3,
            "ball_velocity_rms_m_s": self.ball_velocity.value(),
        })
    }
}

fn angle_error(a: f64, b: f64) -> f64 {
    (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn point(p: [f32; 2]) -> Point2<f64> {
    Point2::new(f64::from(p[0]), f64::from(p[1]))
}

fn vector(v: [f32; 2]) -> Vector2<f64> {
    Vector2::new(f64::from(v[0]), f64::from(v[1]))
}

fn run(division: Division, seconds: f64) -> serde_json::Value {
    let mut simulation = support::simulation(division, 11);
    let field = simulation.setup().field.clone();
    let mut tracker = Tracker::new(
        &TrackerConfig {
            // Scored at the capture time: no prediction past the measurement.
            latency_ms: 0.0,
            ..TrackerConfig::default()
        },
        &field,
        &tracker::DEFAULT_BALL_MODEL,
    )
    .expect("valid tracker settings");
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let position_noise = Normal::new(0.0, POSITION_NOISE_M).expect("valid sigma");
    let heading_noise = Normal::new(0.0, HEADING_NOISE_RAD).expect("valid sigma");
    let (mut filtered, mut raw) = (Errors::default(), Errors::default());
    let mut previous: HashMap<(TeamColor, u32), (Point2<f64>, u64)> = HashMap::new();
    let mut previous_ball: Option<(Point2<f64>, u64)> = None;
    let mut per_frame = new_histogram();
    let mut world = WorldFrame::zeroed();
    let frames = (seconds / support::TICK_S) as u64;
    for frame in 0..frames {
        let radio = simulation.basic_team_radio();
        simulation.step(Some(&radio));
        let capture_time_ns = (simulation.time_s() * 1e9) as u64;
        let scored = frame as f64 * support::TICK_S > SETTLE_S;
        let physics = simulation.physics();

        let mut detections = Detections {
            camera_frame_id: frame,
            capture_time_ns,
            ..Detections::default()
        };
        for robot in &physics.robots {
            if rng.random::<f64>() < ROBOT_MISS {
                continue;
            }
            let measured = RobotDetection {
                id: robot.id,
                position: robot.position
                    + Vector2::new(
                        position_noise.sample(&mut rng),
                        position_noise.sample(&mut rng),
                    ),
                heading: Some(robot.heading + heading_noise.sample(&mut rng)),
                confidence: 0.9,
            };
            let key = (robot.team, robot.id);
            if scored {
                raw.robot_position
                    .add((measured.position - robot.position).norm());
                raw.robot_heading
                    .add(angle_error(measured.heading.unwrap_or(0.0), robot.heading));
                if let Some((before, at)) = previous.get(&key) {
                    let dt = (capture_time_ns - at) as f64 / 1e9;
                    raw.robot_velocity
                        .add(((measured.position - before) / dt - robot.velocity).norm());
                }
            }
            previous.insert(key, (measured.position, capture_time_ns));
            match robot.team {
                TeamColor::Yellow => detections.yellow.push(measured),
                TeamColor::Blue => detections.blue.push(measured),
            }
        }
        let ball = &physics.ball;
        let ball_seen = field.contains(ball.position.xy()) && rng.random::<f64>() >= BALL_MISS;
        if ball_seen {
            let measured = ball.position.xy()
                + Vector2::new(
                    position_noise.sample(&mut rng),
                    position_noise.sample(&mut rng),
                );
            if scored {
                raw.ball_position
                    .add((measured - ball.position.xy()).norm());
                if let Some((before, at)) = previous_ball {
                    let dt = (capture_time_ns - at) as f64 / 1e9;
                    raw.ball_velocity
                        .add(((measured - before) / dt - ball.velocity.xy()).norm());
                }
            }
            previous_ball = Some((measured, capture_time_ns));
            detections.balls.push(BallDetection {
                position: measured,
                height: 0.0,
                confidence: 0.9,
            });
        } else {
            previous_ball = None;
        }

        let started = std::time::Instant::now();
        tracker.update(&detections);
        tracker.write_world(TeamColor::Yellow, true, &mut world);
        record(&mut per_frame, started.elapsed().as_nanos() as u64);

        if !scored {
            continue;
        }
        // Yellow is us and defends the negative half: our frame is the field's.
        for robot in &physics.robots {
            let id = robot.id as usize;
            if id >= MAX_ROBOTS {
                continue;
            }
            let state = match robot.team {
                TeamColor::Yellow => &world.ours[id],
                TeamColor::Blue => &world.theirs[id],
            };
            if state.valid == 0 {
                continue;
            }
            filtered
                .robot_position
                .add((point(state.position) - robot.position).norm());
            filtered
                .robot_heading
                .add(angle_error(f64::from(state.heading), robot.heading));
            filtered
                .robot_velocity
                .add((vector(state.velocity) - robot.velocity).norm());
        }
        if world.ball.valid != 0 && ball.position.z < 0.01 {
            let [x, y, _] = world.ball.position;
            let [vx, vy, _] = world.ball.velocity;
            filtered
                .ball_position
                .add((point([x, y]) - ball.position.xy()).norm());
            filtered
                .ball_velocity
                .add((vector([vx, vy]) - ball.velocity.xy()).norm());
        }
    }

    let robots = field.size.robots_per_team;
    let time = LatencySummary::of(&per_frame);
    println!("\n{robots} v {robots}: {frames} frames, tracker time per frame (update + world)");
    println!("{}", support::latency_header("tracker"));
    println!("{}", support::latency_row("per frame", &time));
    println!(
        "{:<10} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "RMS error", "robot mm", "heading deg", "robot m/s", "ball mm", "ball m/s"
    );
    for (label, errors) in [("raw", &raw), ("filtered", &filtered)] {
        println!(
            "{label:<10} {:>12.2} {:>12.2} {:>12.3} {:>12.2} {:>12.3}",
            errors.robot_position.value() * 1e3,
            errors.robot_heading.value().to_degrees(),
            errors.robot_velocity.value(),
            errors.ball_position.value() * 1e3,
            errors.ball_velocity.value(),
        );
    }
    let gain = |raw: &Rms, filtered: &Rms| raw.value() / filtered.value();
    json!({
        "robots_per_team": robots,
        "frames": frames,
        "per_frame_ns": time,
        "raw": raw.json(),
        "filtered": filtered.json(),
        "raw_over_filtered": {
            "robot_position": gain(&raw.robot_position, &filtered.robot_position),
            "robot_heading": gain(&raw.robot_heading, &filtered.robot_heading),
            "robot_velocity": gain(&raw.robot_velocity, &filtered.robot_velocity),
            "ball_position": gain(&raw.ball_position, &filtered.ball_position),
            "ball_velocity": gain(&raw.ball_velocity, &filtered.ball_velocity),
        },
        "noise": {
            "position_m": POSITION_NOISE_M,
            "heading_rad": HEADING_NOISE_RAD,
            "robot_miss": ROBOT_MISS,
            "ball_miss": BALL_MISS,
        },
    })
}

fn main() {
    let seconds = support::seconds_from_env("TRACKER_BENCH_S", 30.0);
    let results = json!({
        "6v6": run(Division::B, seconds),
        "11v11": run(Division::A, seconds),
    });
    support::write_json("tracker", &results);
}
