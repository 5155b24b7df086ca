//! The filters on synthetic noisy tracks (seeded): error bounds against the truth, and
//! kicks found within a few frames. Run with `--nocapture` to see the errors achieved.

use std::f64::consts::FRAC_PI_2;

use field::wrap_angle;
use nalgebra::{Point2, Vector2};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use tracker::{
    BallFilter, BallPhase, BallSettings, Outcome, RobotFilter, RobotSettings, TrackerConfig,
    TwoPhase,
};

mod common;
use common::gaussian;

const FRAME_S: f64 = 1.0 / 60.0;
/// Measurement noise of the synthetic detections: the configuration's defaults.
const POSITION_NOISE_M: f64 = 0.003;
const HEADING_NOISE_RAD: f64 = 0.02;

fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// Largest errors seen over a window.
#[derive(Debug, Default)]
struct Errors {
    position_m: f64,
    velocity_m_s: f64,
    heading_rad: f64,
    angular_velocity_rad_s: f64,
    /// Detections the filter rejected.
    rejected: u32,
}

impl Errors {
    fn add(&mut self, position: f64, velocity: f64, heading: f64, angular_velocity: f64) {
        self.position_m = self.position_m.max(position);
        self.velocity_m_s = self.velocity_m_s.max(velocity);
        self.heading_rad = self.heading_rad.max(heading.abs());
        self.angular_velocity_rad_s = self.angular_velocity_rad_s.max(angular_velocity.abs());
    }
}

/// Runs a robot filter over `seconds` of a trajectory; the largest errors after the
/// first half second.
fn track_robot(
    seconds: f64,
    truth: impl Fn(f64) -> (Point2<f64>, Vector2<f64>, f64, f64),
    seed: u64,
) -> Errors {
    track_robot_with(
        &RobotSettings::from(&TrackerConfig::default()),
        seconds,
        truth,
        seed,
    )
}

fn track_robot_with(
    settings: &RobotSettings,
    seconds: f64,
    truth: impl Fn(f64) -> (Point2<f64>, Vector2<f64>, f64, f64),
    seed: u64,
) -> Errors {
    let settings = *settings;
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut measure = |t: f64| {
        let (position, _, heading, _) = truth(t);
        let noise = Vector2::new(
            gaussian(&mut rng, POSITION_NOISE_M),
            gaussian(&mut rng, POSITION_NOISE_M),
        );
        (
            position + noise,
            wrap_angle(heading + gaussian(&mut rng, HEADING_NOISE_RAD)),
        )
    };
    let (position, heading) = measure(0.0);
    let mut filter = RobotFilter::new(position, Some(heading), 0, &settings);
    let mut errors = Errors::default();
    let frames = (seconds / FRAME_S) as u64;
    for frame in 1..=frames {
        let t = frame as f64 * FRAME_S;
        let (position, heading) = measure(t);
        if filter.update(position, Some(heading), ns(t), &settings) != Outcome::Accepted {
            errors.rejected += 1;
        }
        if t >= 0.5 {
            let (p, v, heading, omega) = truth(t);
            let e = filter.estimate();
            errors.add(
                (e.position - p).norm(),
                (e.velocity - v).norm(),
                wrap_angle(e.heading - heading),
                e.angular_velocity - omega,
            );
        }
    }
    errors
}

#[test]
fn constant_velocity_robot() {
    let start = Point2::new(-2.0, 1.0);
    let velocity = Vector2::new(1.5, -0.8);
    let errors = track_robot(4.0, |t| (start + velocity * t, velocity, 2.5, 0.0), 1);
    eprintln!("constant velocity robot: {errors:?}");
    assert_eq!(errors.rejected, 0);
    assert!(errors.position_m < 0.009, "{errors:?}");
    assert!(errors.velocity_m_s < 0.22, "{errors:?}");
    assert!(errors.heading_rad < 0.04, "{errors:?}");
    assert!(errors.angular_velocity_rad_s < 0.8, "{errors:?}");
}

#[test]
fn turning_robot_through_the_wrap_of_its_heading() {
    // A circle of 1.2 m at 1.5 rad/s (1.8 m/s, 2.7 m/s² inwards), facing along it: the
    // heading turns 9 rad, through +-pi, in 6 s.
    let (radius, rate) = (1.2, 1.5);
    let errors = track_robot(
        6.0,
        |t| {
            let phase = rate * t;
            let position = Point2::new(radius * phase.cos(), radius * phase.sin());
            let velocity = Vector2::new(-phase.sin(), phase.cos()) * radius * rate;
            (position, velocity, wrap_angle(phase + FRAC_PI_2), rate)
        },
        2,
    );
    eprintln!("turning robot: {errors:?}");
    assert_eq!(errors.rejected, 0);
    assert!(errors.position_m < 0.010, "{errors:?}");
    assert!(errors.velocity_m_s < 0.28, "{errors:?}");
    assert!(errors.heading_rad < 0.05, "{errors:?}");
    assert!(errors.angular_velocity_rad_s < 0.9, "{errors:?}");
}

#[test]
fn accelerating_and_braking_robot() {
    // Still for 0.5 s, 3 m/s² to 2.4 m/s, cruise, brake at 3 m/s² from 2.5 s to rest,
    // all the while turning back and forth (heading sin 3t, up to 9 rad/s²). The
    // constant-velocity model lags behind the steps of acceleration.
    let a = 3.0;
    let errors = track_robot(
        4.0,
        |t| {
            let (x, v) = if t < 0.5 {
                (0.0, 0.0)
            } else if t < 1.3 {
                let s = t - 0.5;
                (0.5 * a * s * s, a * s)
            } else if t < 2.5 {
                (0.96 + 2.4 * (t - 1.3), 2.4)
            } else if t < 3.3 {
                let s = t - 2.5;
                (3.84 + 2.4 * s - 0.5 * a * s * s, 2.4 - a * s)
            } else {
                (4.8, 0.0)
            };
            let heading = (3.0 * t).sin();
            (
                Point2::new(x - 2.4, 0.0),
                Vector2::new(v, 0.0),
                heading,
                3.0 * (3.0 * t).cos(),
            )
        },
        3,
    );
    eprintln!("accelerating robot: {errors:?}");
    assert_eq!(errors.rejected, 0);
    assert!(errors.position_m < 0.010, "{errors:?}");
    assert!(errors.velocity_m_s < 0.35, "{errors:?}");
    assert!(errors.heading_rad < 0.06, "{errors:?}");
    assert!(errors.angular_velocity_rad_s < 1.2, "{errors:?}");
}

/// The two-phase model, written out independently of the library: distance and speed
/// `t` after a kick at `v0`.
fn two_phase(v0: f64, t: f64) -> (f64, f64) {
    let (slide, roll, k) = (-3.6, -0.35, 0.69);
    let switch = k * v0;
    let slide_time = (v0 - switch) / -slide;
    if t <= slide_time {
        return (v0 * t + 0.5 * slide * t * t, v0 + slide * t);
    }
    let slid = v0 * slide_time + 0.5 * slide * slide_time * slide_time;
    let rolled = (t - slide_time).min(switch / -roll);
    (
        slid + switch * rolled + 0.5 * roll * rolled * rolled,
        switch + roll * rolled,
    )
}

/// A ball at rest, then kicked at the given times (kick time, speed, direction).
fn kicked_ball(
    start: Point2<f64>,
    kicks: &[(f64, f64, f64)],
) -> impl Fn(f64) -> (Point2<f64>, Vector2<f64>) + '_ {
    move |t| {
        let (mut position, mut velocity) = (start, Vector2::zeros());
        let mut from = 0.0;
        for (i, &(at, speed, angle)) in kicks.iter().enumerate() {
            if t < at {
                break;
            }
            // Where the previous kick left the ball at this kick.
            if i > 0 {
                let (previous_at, previous_speed, previous_angle) = kicks[i - 1];
                let (distance, _) = two_phase(previous_speed, at - previous_at);
                position += Vector2::new(previous_angle.cos(), previous_angle.sin()) * distance;
            }
            from = at;
            velocity = Vector2::new(angle.cos(), angle.sin()) * speed;
        }
        let speed = velocity.norm();
        if speed == 0.0 {
            return (position, velocity);
        }
        let direction = velocity / speed;
        let (distance, now) = two_phase(speed, t - from);
        (position + direction * distance, direction * now)
    }
}

struct BallRun {
    /// Largest errors in the windows from 0.1 s after each kick on (and at rest).
    settled: Errors,
    /// Largest position error anywhere, m.
    worst_position_m: f64,
    /// Frames from each kick to its detection.
    kick_delays: Vec<u32>,
    /// Time the filter turned to rolling after each kick, s after the kick.
    rolling_after_s: Vec<f64>,
}

fn track_ball(seconds: f64, start: Point2<f64>, kicks: &[(f64, f64, f64)], seed: u64) -> BallRun {
    track_ball_with(&TrackerConfig::default(), seconds, start, kicks, seed)
}

fn track_ball_with(
    config: &TrackerConfig,
    seconds: f64,
    start: Point2<f64>,
    kicks: &[(f64, f64, f64)],
    seed: u64,
) -> BallRun {
    let model = TwoPhase::new(&ipc_types::BallModel::default()).expect("default model");
    let settings = BallSettings::new(config, model);
    let truth = kicked_ball(start, kicks);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut filter = BallFilter::new(start, 0, &settings);
    let mut run = BallRun {
        settled: Errors::default(),
        worst_position_m: 0.0,
        kick_delays: Vec::new(),
        rolling_after_s: Vec::new(),
    };
    let mut kicks_seen = 0;
    let mut sliding_since: Option<f64> = None;
    for frame in 1..=(seconds / FRAME_S) as u64 {
        let t = frame as f64 * FRAME_S;
        let (position, velocity) = truth(t);
        let noise = Vector2::new(
            gaussian(&mut rng, POSITION_NOISE_M),
            gaussian(&mut rng, POSITION_NOISE_M),
        );
        let outcome = filter.update(position + noise, ns(t), &settings);
        assert_ne!(
            outcome,
            Outcome::Outlier,
            "frame {frame} at {t:.3} s rejected"
        );
        if filter.kicks() > kicks_seen {
            kicks_seen = filter.kicks();
            let kick = kicks
                .iter()
                .rev()
                .find(|kick| kick.0 <= t)
                .expect("a detected kick follows a real one");
            run.kick_delays.push(((t - kick.0) / FRAME_S).ceil() as u32);
            sliding_since = Some(kick.0);
        }
        if let (Some(kicked_at), BallPhase::Rolling) = (sliding_since, filter.estimate().phase) {
            run.rolling_after_s.push(t - kicked_at);
            sliding_since = None;
        }
        let estimate = filter.estimate();
        let position_error = (estimate.position - position).norm();
        run.worst_position_m = run.worst_position_m.max(position_error);
        let last_kick = kicks
            .iter()
            .rev()
            .find(|kick| kick.0 <= t)
            .map_or(0.0, |k| k.0);
        if t - last_kick >= 0.1 && t >= 0.2 {
            run.settled.add(
                position_error,
                (estimate.velocity - velocity).norm(),
                0.0,
                0.0,
            );
        }
    }
    run
}

#[test]
fn kicked_ball_slides_then_rolls() {
    // At rest for 0.5 s, kicked at 5 m/s 7 ms after a frame.
    let kick = (0.5 + 0.007, 5.0, 0.3);
    let slide_time = (5.0 - 0.69 * 5.0) / 3.6;
    let run = track_ball(3.0, Point2::new(-3.0, -0.5), &[kick], 3);
    eprintln!(
        "kicked ball: settled {:?}, worst position {:.4} m, kick after {:?} frames, rolling {:?} s after the kick (truth {slide_time:.3} s)",
        run.settled, run.worst_position_m, run.kick_delays, run.rolling_after_s
    );
    assert_eq!(
        run.kick_delays,
        [1],
        "the frame right after the kick shows it"
    );
    assert!(run.settled.position_m < 0.008, "{:?}", run.settled);
    assert!(run.settled.velocity_m_s < 0.2, "{:?}", run.settled);
    assert!(run.worst_position_m < 0.015, "{}", run.worst_position_m);
    assert_eq!(run.rolling_after_s.len(), 1);
    assert!(
        (run.rolling_after_s[0] - slide_time).abs() < 0.05,
        "rolling after {:?} s, truth {slide_time}",
        run.rolling_after_s
    );
}

#[test]
fn ball_kicked_again_mid_roll() {
    // Kicked at 3 m/s along +x, rolling at about 1.7 m/s when kicked at 4 m/s
    // towards 100 degrees.
    let kicks = [
        (0.2 + 0.004, 3.0, 0.0),
        (1.6 + 0.011, 4.0, 100f64.to_radians()),
    ];
    let run = track_ball(3.5, Point2::new(-2.0, -1.0), &kicks, 4);
    eprintln!(
        "ball kicked twice: settled {:?}, worst position {:.4} m, kicks after {:?} frames, rolling {:?} s after",
        run.settled, run.worst_position_m, run.kick_delays, run.rolling_after_s
    );
    assert_eq!(
        run.kick_delays.len(),
        2,
        "both kicks seen once: {:?}",
        run.kick_delays
    );
    assert!(
        run.kick_delays.iter().all(|&frames| frames <= 2),
        "{:?}",
        run.kick_delays
    );
    assert!(run.settled.position_m < 0.008, "{:?}", run.settled);
    assert!(run.settled.velocity_m_s < 0.2, "{:?}", run.settled);
    assert!(run.worst_position_m < 0.015, "{}", run.worst_position_m);
}

#[test]
fn a_ball_at_rest_is_not_kicked_by_noise() {
    let run = track_ball(20.0, Point2::new(1.0, 1.0), &[], 5);
    eprintln!("ball at rest: settled {:?}", run.settled);
    assert!(
        run.kick_delays.is_empty(),
        "false kicks: {:?}",
        run.kick_delays
    );
    assert!(run.settled.position_m < 0.009, "{:?}", run.settled);
    assert!(run.settled.velocity_m_s < 0.18, "{:?}", run.settled);
}
