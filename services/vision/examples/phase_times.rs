//! Times each phase of the pipeline on simulator frames, for both table kinds:
//! `cargo run --release -p vision --example phase_times -- [FRAMES]`.
//!
//! Calibrates as the paper did (35 samples at 1000 lux, 35 at 600 lux), bakes an RGB
//! and an HSV table from the network, then runs a self-play match through each and
//! prints p50 and p99 of every phase in microseconds.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{Match, network};
use ipc_types::{CameraFrame, DetectionFrame};
use vision::{ColorTable, PhaseTimes, TableKind, Vision, VisionConfig};

/// Picks one phase's time out of a frame's.
type Phase = fn(&PhaseTimes) -> u64;

fn percentile(values: &mut [u64], p: f64) -> f64 {
    values.sort_unstable();
    let index = ((values.len() - 1) as f64 * p).round() as usize;
    values[index] as f64 / 1000.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: usize = std::env::args().nth(1).map_or(Ok(600), |s| s.parse())?;
    let mlp = network();
    for kind in [TableKind::Rgb, TableKind::Hsv] {
        let started = std::time::Instant::now();
        let table = ColorTable::bake(mlp, kind);
        let bake_ms = started.elapsed().as_secs_f64() * 1000.0;
        let mut game = Match::new(501);
        let renderer = game.renderer(1000.0, 501);
        let mut vision = Vision::new(
            &VisionConfig::default(),
            table,
            vec![game.camera.clone()],
            game.patterns.clone(),
            game.robot_model(),
            game.field(),
        )?;
        let mut frame = bytemuck::zeroed_box::<CameraFrame>();
        let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
        let mut times: Vec<PhaseTimes> = Vec::with_capacity(frames);
        game.play(18 * 60);
        for index in 0..frames as u64 {
            game.play(1);
            renderer.render(&game.simulation.scene(), index, &mut frame);
            times.push(vision.process(&frame, index * 16_666_667, &mut out)?);
        }
        println!(
            "{kind} table ({} bins, baked in {bake_ms:.0} ms), {frames} frames of 1280 x 1024, us:",
            kind.bin_count()
        );
        let phases: [(&str, Phase); 5] = [
            ("classify + RLE", |t| t.classify_rle_ns),
            ("union-find", |t| t.union_find_ns),
            ("blob statistics", |t| t.blob_stats_ns),
            ("patterns + heuristics", |t| t.patterns_ns),
            ("total", |t| t.total_ns),
        ];
        for (name, phase) in phases {
            let mut values: Vec<u64> = times.iter().map(phase).collect();
            println!(
                "  {name:<22} p50 {:>8.1}  p99 {:>8.1}",
                percentile(&mut values, 0.5),
                percentile(&mut values, 0.99)
            );
        }
    }
    Ok(())
}
