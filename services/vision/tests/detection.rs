//! The whole pipeline on simulator frames (paper section 3): self-play matches at the
//! two calibration luminance levels and one the network never saw, robots of both
//! teams moving. Vision sees only pixels; the tests compare with the truth.

mod common;

use common::{Match, RATE_HZ, table};
use ipc_types::{CameraFrame, DetectionFrame, TeamColor};
use nalgebra::{Point3, Rotation2, Vector2};
use sim::calibration::RobotPose;
use vision::heuristics::wrap_angle;
use vision::{TableKind, Vision, VisionConfig};

const FRAME_NS: u64 = 16_666_667;

/// Frames of each kind of play; fewer in debug builds, which render slowly.
const FRAMES: usize = if cfg!(debug_assertions) { 12 } else { 100 };

fn vision_for(game: &Match, kind: TableKind) -> Vision {
    Vision::new(
        &VisionConfig::default(),
        table(kind).clone(),
        vec![game.camera.clone()],
        game.patterns.clone(),
        game.robot_model(),
        game.field(),
    )
    .expect("valid setup")
}

fn detected(out: &DetectionFrame, team: TeamColor) -> &[ipc_types::DetectedRobot] {
    match team {
        TeamColor::Yellow => &out.yellow[..out.yellow_count as usize],
        TeamColor::Blue => &out.blue[..out.blue_count as usize],
    }
}

/// How one robot was seen in one frame.
#[derive(Debug, PartialEq)]
enum Outcome {
    Right,
    Missing,
    Off { error_mm: f64, error_deg: f64 },
}

fn judge(out: &DetectionFrame, truth: &RobotPose) -> Outcome {
    let Some(seen) = detected(out, truth.team).iter().find(|r| r.id == truth.id) else {
        return Outcome::Missing;
    };
    let error_mm = (f64::from(seen.position[0]) - truth.position.x)
        .hypot(f64::from(seen.position[1]) - truth.position.y)
        * 1000.0;
    let error_deg = wrap_angle(f64::from(seen.heading) - truth.heading)
        .abs()
        .to_degrees();
    if error_mm <= 20.0 && error_deg <= 5.0 {
        Outcome::Right
    } else {
        Outcome::Off {
            error_mm,
            error_deg,
        }
    }
}

#[derive(Debug, Default)]
struct Tally {
    robots: usize,
    right: usize,
    detections: usize,
    misplaced: usize,
    balls: usize,
    balls_found: usize,
    worst_ball_mm: f64,
    failures: Vec<String>,
}

impl Tally {
    fn frame(&mut self, game: &Match, out: &DetectionFrame, label: &str) {
        let poses = game.poses();
        for truth in &poses {
            self.robots += 1;
            match judge(out, truth) {
                Outcome::Right => self.right += 1,
                outcome => self.failures.push(format!(
                    "{label} {:?} {}: {outcome:?}",
                    truth.team, truth.id
                )),
            }
        }
        // A detection far from the robot that wears its id is a misidentification.
        for team in [TeamColor::Yellow, TeamColor::Blue] {
            for seen in detected(out, team) {
                self.detections += 1;
                let truth = poses.iter().find(|p| p.team == team && p.id == seen.id);
                let far = truth.is_none_or(|t| {
                    (f64::from(seen.position[0]) - t.position.x)
                        .hypot(f64::from(seen.position[1]) - t.position.y)
                        > 0.05
                });
                if far {
                    self.misplaced += 1;
                    self.failures
                        .push(format!("{label} {team:?} {} misplaced", seen.id));
                }
            }
        }
        if game.ball_visible() {
            self.balls += 1;
            let ball = game.ball();
            let best = (out.ball_count > 0).then(|| out.balls[0]);
            let error_mm = best.map_or(f64::INFINITY, |b| {
                (f64::from(b.position[0]) - ball.x).hypot(f64::from(b.position[1]) - ball.y)
                    * 1000.0
            });
            if error_mm <= 20.0 {
                self.balls_found += 1;
                self.worst_ball_mm = self.worst_ball_mm.max(error_mm);
            } else {
                self.failures
                    .push(format!("{label} ball off by {error_mm:.0} mm"));
            }
        }
    }
}

/// Plays match `seed` at `lux` through vision: the first seconds (both teams driving
/// into their formation) and a stretch of open play after the kickoff.
fn play_through(seed: u64, lux: f64, kind: TableKind, tally: &mut Tally) {
    let mut game = Match::new(seed);
    let renderer = game.renderer(lux, seed);
    let mut vision = vision_for(&game, kind);
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    let mut index = 0u64;
    for (start_s, frames) in [(0.0, FRAMES), (19.0, FRAMES)] {
        let now = index as f64 / RATE_HZ;
        if start_s > now {
            let skip = ((start_s - now) * RATE_HZ) as usize;
            game.play(skip);
            index += skip as u64;
        }
        for _ in 0..frames {
            game.play(1);
            index += 1;
            renderer.render(&game.simulation.scene(), index, &mut frame);
            vision
                .process(&frame, index * FRAME_NS, &mut out)
                .expect("valid frame");
            tally.frame(&game, &out, &format!("seed {seed} {lux} lux frame {index}"));
        }
    }
}

#[test]
fn robots_and_ball_under_self_play() {
    let mut tally = Tally::default();
    for (seed, lux) in [
        (401, 1000.0),
        (402, 600.0),
        (403, 1300.0),
        (404, 1000.0),
        (405, 600.0),
        (406, 1300.0),
    ] {
        play_through(seed, lux, TableKind::Rgb, &mut tally);
    }
    let rate = tally.right as f64 / tally.robots as f64;
    let ball_rate = tally.balls_found as f64 / tally.balls.max(1) as f64;
    println!(
        "robots right {} of {} ({:.2} %), misplaced {} of {} detections, ball found {} of {} \
         visible ({:.2} %, worst {:.1} mm)",
        tally.right,
        tally.robots,
        rate * 100.0,
        tally.misplaced,
        tally.detections,
        tally.balls_found,
        tally.balls,
        ball_rate * 100.0,
        tally.worst_ball_mm
    );
    let failures = tally
        .failures
        .iter()
        .take(20)
        .cloned()
        .collect::<Vec<_>>()
        .join("\n");
    assert!(rate >= 0.99, "{rate}\n{failures}");
    assert!(tally.misplaced * 200 <= tally.detections, "{failures}");
    assert!(
        tally.balls > 0 && ball_rate >= 0.99,
        "{ball_rate}\n{failures}"
    );
}

#[test]
fn the_papers_hsv_table_sees_the_same() {
    let mut tally = Tally::default();
    play_through(407, 800.0, TableKind::Hsv, &mut tally);
    let rate = tally.right as f64 / tally.robots as f64;
    println!(
        "hsv table: robots right {} of {}",
        tally.right, tally.robots
    );
    let failures = tally
        .failures
        .iter()
        .take(20)
        .cloned()
        .collect::<Vec<_>>()
        .join("\n");
    assert!(rate >= 0.99, "{rate}\n{failures}");
}

/// Paints the dot of `slot` of `robot` over with the colour of the robot's top next
/// to it.
fn hide_dot(game: &Match, frame: &mut CameraFrame, robot: &RobotPose, slot: usize) {
    let h = game.robot_model().height;
    let layout = game.patterns.layout();
    let rotation = Rotation2::new(robot.heading);
    let at = |mm: [f64; 2]| {
        let p = robot.position + rotation * Vector2::new(mm[0], mm[1]) / 1000.0;
        game.camera
            .project(Point3::new(p.x, p.y, h))
            .expect("visible")
    };
    let top = at([40.0, 0.0]);
    let stride = frame.stride_bytes as usize;
    let offset = |x: usize, y: usize| y * stride + 3 * x;
    let t = offset(top.x as usize, top.y as usize);
    let color = [frame.pixels[t], frame.pixels[t + 1], frame.pixels[t + 2]];
    let center = at(layout.dots_mm[slot]);
    let radius_px = layout.dot_radius_mm / 1000.0 / game.camera.metres_per_pixel(h) + 1.5;
    let r = radius_px.ceil() as i64;
    for dy in -r..=r {
        for dx in -r..=r {
            let (x, y) = (center.x as i64 + dx, center.y as i64 + dy);
            let pixel_center = nalgebra::Point2::new(x as f64 + 0.5, y as f64 + 0.5);
            if (pixel_center - center).norm() <= radius_px {
                let o = offset(x as usize, y as usize);
                frame.pixels[o..o + 3].copy_from_slice(&color);
            }
        }
    }
}

/// The robot of `team` standing furthest from any other robot (so that nothing but
/// the painted dot hides its pattern).
fn loneliest(poses: &[RobotPose], team: TeamColor) -> RobotPose {
    let clearance = |a: &RobotPose| {
        poses
            .iter()
            .filter(|b| (b.team, b.id) != (a.team, a.id))
            .map(|b| (a.position - b.position).norm())
            .fold(f64::INFINITY, f64::min)
    };
    *poses
        .iter()
        .filter(|p| p.team == team)
        .max_by(|a, b| clearance(a).total_cmp(&clearance(b)))
        .expect("a robot of the team")
}

#[test]
fn a_robot_with_a_hidden_dot_keeps_its_id() {
    let mut game = Match::new(408);
    let renderer = game.renderer(1000.0, 408);
    let mut vision = vision_for(&game, TableKind::Rgb);
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    let mut index = 0u64;
    let frames = if cfg!(debug_assertions) { 4 } else { 20 };
    let mut hidden_frames = 0;
    for (start_s, team) in [(1.0, TeamColor::Yellow), (20.0, TeamColor::Blue)] {
        let skip = (start_s * RATE_HZ) as u64 - index;
        game.play(skip as usize);
        index += skip;
        for hidden in 0..4 {
            let target = loneliest(&game.poses(), team);
            // Seen whole for a few frames, then with one dot painted over.
            for step in 0..2 * frames {
                game.play(1);
                index += 1;
                let mut frame = game.render(&renderer, index);
                let poses = game.poses();
                let truth = poses
                    .iter()
                    .find(|p| (p.team, p.id) == (target.team, target.id))
                    .expect("robot on the field");
                let hiding = step >= frames;
                if hiding {
                    hide_dot(&game, &mut frame, truth, hidden);
                    hidden_frames += 1;
                }
                vision
                    .process(&frame, index * FRAME_NS, &mut out)
                    .expect("valid frame");
                if hiding {
                    // The dot is gone from the blobs.
                    let dots = vision
                        .blobs()
                        .iter()
                        .filter(|b| {
                            matches!(
                                b.class,
                                vision::ColorClass::Green | vision::ColorClass::Pink
                            )
                        })
                        .filter(|b| {
                            let p = game
                                .camera
                                .unproject(b.centroid_px, game.robot_model().height);
                            (p - truth.position).norm() < 0.1
                        })
                        .count();
                    assert_eq!(dots, 3, "slot {hidden} not hidden");
                }
                assert_eq!(
                    judge(&out, truth),
                    Outcome::Right,
                    "{team:?} {} slot {hidden} hidden {hiding}, step {step}",
                    truth.id
                );
            }
        }
    }
    assert_eq!(hidden_frames, 8 * frames);
}

#[test]
fn two_turned_cameras_each_see_their_half() {
    let mut game = Match::new(409);
    let cameras = field::camera::CameraModel::layout(game.field(), 2, 1280, 1024, 4.0);
    let renderers: Vec<_> = cameras
        .iter()
        .map(|camera| {
            game.camera = camera.clone();
            game.renderer(800.0, 409)
        })
        .collect();
    let mut vision = Vision::new(
        &VisionConfig::default(),
        table(TableKind::Rgb).clone(),
        cameras.clone(),
        game.patterns.clone(),
        game.robot_model(),
        game.field(),
    )
    .expect("valid setup");
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    let (mut seen, mut right) = (0, 0);
    let mut failures = Vec::new();
    game.play(20 * 60);
    for index in 0..FRAMES as u64 / 2 {
        game.play(1);
        for (camera, renderer) in cameras.iter().zip(&renderers) {
            game.camera = camera.clone();
            let frame = game.render(renderer, index);
            vision
                .process(&frame, index * FRAME_NS, &mut out)
                .expect("valid frame");
            assert_eq!(out.camera_id, camera.camera_id);
            let h = game.robot_model().height;
            for truth in game.poses() {
                let p = truth.position;
                let Some(pixel) = camera.project(Point3::new(p.x, p.y, h)) else {
                    continue;
                };
                let margin = 20.0;
                let inside = (margin..f64::from(camera.width) - margin).contains(&pixel.x)
                    && (margin..f64::from(camera.height) - margin).contains(&pixel.y);
                if inside {
                    seen += 1;
                    match judge(&out, &truth) {
                        Outcome::Right => right += 1,
                        outcome => failures.push(format!(
                            "camera {} frame {index} {:?} {}: {outcome:?}",
                            camera.camera_id, truth.team, truth.id
                        )),
                    }
                }
            }
        }
    }
    assert!(seen > 0);
    assert!(right * 100 >= seen * 99, "{right} of {seen}: {failures:?}");
}
