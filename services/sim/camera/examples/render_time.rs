//! Times the renderer on a 6 v 6 Division B scene at 1280 x 1024 with the default
//! settings (noise, uneven lighting), robots and ball moving every frame.
//!
//! `cargo run --release -p sim-camera --example render_time [-- FRAMES [OUT.ppm] [blur]]`
//! prints p50/p99/max render times; with `OUT.ppm` it also writes the last frame.

use std::time::Instant;

use field::FieldConfig;
use field::camera::CameraModel;
use ipc_types::{CameraFrame, TeamColor};
use nalgebra::{Point2, Point3, Vector2, Vector3};
use patterns::PatternTable;
use robot_model::RobotModel;
use sim_camera::{RenderSettings, Renderer, Scene, SceneBall, SceneRobot};

fn scene(t: f64) -> Scene {
    let robots = (0..12)
        .map(|i| {
            let team = if i < 6 {
                TeamColor::Yellow
            } else {
                TeamColor::Blue
            };
            let phase = f64::from(i) * 0.9 + t;
            let side = if i < 6 { -1.0 } else { 1.0 };
            SceneRobot {
                team,
                id: i % 6,
                position: Point2::new(side * (0.5 + 0.6 * f64::from(i % 6)), 2.4 * phase.sin()),
                heading: phase * 1.3,
                velocity: Vector2::new(0.0, 2.4 * phase.cos()),
                angular_velocity: 1.3,
            }
        })
        .collect();
    Scene {
        robots,
        ball: Some(SceneBall {
            position: Point3::new(3.0 * (t * 0.7).sin(), 1.5 * (t * 0.5).cos(), 0.0215),
            velocity: Vector3::new(2.1 * (t * 0.7).cos(), -0.75 * (t * 0.5).sin(), 0.0),
        }),
    }
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let frames: usize = args
        .next()
        .map_or(Ok(2000), |n| n.parse())
        .map_err(|e| format!("FRAMES: {e}"))?;
    let out = args.next();
    let blur = args.next().is_some_and(|a| a == "blur");

    let field = FieldConfig::default().field();
    let camera = &CameraModel::layout(&field, 1, 1280, 1024, 4.0)[0];
    let settings = RenderSettings {
        motion_blur: blur,
        ..RenderSettings::default()
    };
    let started = Instant::now();
    let renderer = Renderer::new(
        &field,
        camera,
        &RobotModel::default(),
        &PatternTable::paper(),
        &settings,
    )?;
    println!(
        "construction: {:.1} ms",
        started.elapsed().as_secs_f64() * 1e3
    );

    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    let mut times = Vec::with_capacity(frames);
    for i in 0..frames {
        let scene = scene(i as f64 / 60.0);
        let started = Instant::now();
        renderer.render(&scene, i as u64, &mut frame);
        times.push(started.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!(
        "{frames} frames, blur {blur}: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        at(0.5),
        at(0.99),
        at(1.0)
    );

    if let Some(path) = out {
        let bytes = &frame.pixels[..3 * 1280 * 1024];
        let mut ppm = format!("P6\n{} {}\n255\n", frame.width, frame.height).into_bytes();
        ppm.extend_from_slice(bytes);
        std::fs::write(&path, ppm).map_err(|e| format!("{path}: {e}"))?;
    }
    Ok(())
}
