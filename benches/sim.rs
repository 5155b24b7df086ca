//! The built-in world's costs: render time per 1280 x 1024 frame, and headless steps
//! per second (real-time factor) with both teams playing, 6 v 6 and 11 v 11.
//!
//! `cargo bench --bench sim`. Results: `target/bench/sim.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::time::Instant;

use field::camera::CameraModel;
use field::{Division, FieldConfig};
use ipc_types::TeamColor;
use robot_model::RobotModel;
use serde_json::json;
use sim::{Setup, SimConfig, Simulation};
use sim_camera::Renderer;
use stack::stats::{LatencySummary, new_histogram, record};
use support::{latency_header, latency_row, write_json};

/// Simulated time for the headless figures, s.
const HEADLESS_S: f64 = 300.0;
/// Frames rendered for the render figures.
const RENDERED: usize = 2_000;

fn simulation(division: Division) -> Simulation {
    let setup = Setup {
        field: FieldConfig {
            division,
            ..FieldConfig::default()
        }
        .field(),
        robot: RobotModel::default(),
        our_color: TeamColor::Yellow,
        tick_s: 1.0 / 60.0,
        config: SimConfig::default(),
    };
    Simulation::new(setup, 0)
}

/// Steps per second and real-time factor over `HEADLESS_S` of self-play.
fn headless(division: Division) -> serde_json::Value {
    let mut simulation = simulation(division);
    let ticks = (HEADLESS_S * 60.0) as usize;
    let started = Instant::now();
    for _ in 0..ticks {
        let radio = simulation.basic_team_radio();
        simulation.step(Some(&radio));
    }
    let wall = started.elapsed().as_secs_f64();
    let robots = simulation.physics().robots.len();
    let steps_per_s = ticks as f64 / wall;
    let real_time_factor = HEADLESS_S / wall;
    println!(
        "headless {robots} robots: {steps_per_s:.0} steps/s, {real_time_factor:.0}x real time"
    );
    json!({ "robots": robots, "simulated_s": HEADLESS_S, "wall_s": wall,
            "steps_per_s": steps_per_s, "real_time_factor": real_time_factor })
}

/// Render time per frame while the match is played, 6 v 6.
fn render() -> LatencySummary {
    let mut simulation = simulation(Division::B);
    let camera = &CameraModel::layout(&simulation.setup().field, 1, 1280, 1024, 4.0)[0];
    let renderer = Renderer::new(
        &simulation.setup().field,
        camera,
        &simulation.setup().robot,
        &patterns::PatternTable::paper(),
        &simulation.setup().config.camera,
    )
    .expect("renderer");
    let mut frame = bytemuck::zeroed_box::<ipc_types::CameraFrame>();
    let mut histogram = new_histogram();
    for index in 0..RENDERED {
        let radio = simulation.basic_team_radio();
        simulation.step(Some(&radio));
        let scene = simulation.scene();
        let started = Instant::now();
        renderer.render(&scene, index as u64, &mut frame);
        record(&mut histogram, started.elapsed().as_nanos() as u64);
    }
    LatencySummary::of(&histogram)
}

fn main() {
    let render = render();
    println!("{}", latency_header("render 1280x1024"));
    println!("{}", latency_row("6 v 6, noise, uneven light", &render));
    let six = headless(Division::B);
    let eleven = headless(Division::A);
    write_json(
        "sim",
        &json!({
            "render_1280x1024_ns": render,
            "headless_6v6": six,
            "headless_11v11": eleven,
        }),
    );
}
