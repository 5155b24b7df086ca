//! Vision's time per frame by phase (paper section 3), on simulator frames of a
//! self-play match at 640 x 480 and 1280 x 1024: classify + run-length encoding (one
//! pass), union-find, blob statistics and patterns + heuristics, p50 and p99. The RGB
//! table (the default) and the paper's HSV table process the same frames in the same
//! run; the network evaluated per pixel, on a few frames, shows what the tables save,
//! and how often each table agrees with it.
//!
//! Calibration as in the paper (section 7.1): 35 samples at 1000 lux and 35 at 600 lux.
//! `cargo bench --bench vision` (`VISION_BENCH_FRAMES`, default 1200 a size). Results:
//! `target/bench/vision.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::time::Instant;

use field::camera::CameraModel;
use hdrhistogram::Histogram;
use ipc_types::{CameraFrame, DetectionFrame, RGB8_BYTES_PER_PIXEL};
use serde_json::{Value, json};
use sim::calibration::{Match, PAPER_LEVELS_LUX, Venue};
use stack::stats::{LatencySummary, new_histogram, record};
use support::{latency_header, latency_row, write_json};
use vision::{ColorTable, Hsv, Mlp, PhaseTimes, TableKind, TrainConfig, Vision, VisionConfig};

const SIZES: [(u32, u32); 2] = [(640, 480), (1280, 1024)];
const KINDS: [TableKind; 2] = [TableKind::Rgb, TableKind::Hsv];
const NETWORK_FRAMES: usize = 3;

/// Picks one phase's time out of a frame's.
type Phase = fn(&PhaseTimes) -> u64;

/// The phases a frame's time is split into, by name.
const PHASES: [(&str, Phase); 6] = [
    ("classify_rle", |t| t.classify_rle_ns),
    ("union_find", |t| t.union_find_ns),
    ("blob_stats", |t| t.blob_stats_ns),
    ("blobs", |t| t.union_find_ns + t.blob_stats_ns),
    ("patterns", |t| t.patterns_ns),
    ("total", |t| t.total_ns),
];

fn frames_from_env() -> usize {
    std::env::var("VISION_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &usize| n >= 10)
        .unwrap_or(1200)
}

/// Every pixel of `frame` through `classify`: how long, and how many pixels.
fn per_pixel(frame: &CameraFrame, mut classify: impl FnMut([u8; 3])) -> (u64, u64) {
    let started = Instant::now();
    let mut pixels = 0;
    for y in 0..frame.height {
        let Some(row) = frame.row(y) else { continue };
        for pixel in row.chunks_exact(RGB8_BYTES_PER_PIXEL) {
            classify([pixel[0], pixel[1], pixel[2]]);
            pixels += 1;
        }
    }
    (started.elapsed().as_nanos() as u64, pixels)
}

fn main() {
    let frames = frames_from_env();
    let started = Instant::now();
    let samples = Venue::default().calibration(&PAPER_LEVELS_LUX, |_, _, _| {});
    let network = Mlp::train(&samples, &TrainConfig::default(), |_, _| {}).expect("trains");
    let tables: Vec<ColorTable> = KINDS
        .iter()
        .map(|&kind| ColorTable::bake(&network, kind))
        .collect();
    println!(
        "calibrated on {} samples and baked both tables in {:.1} s",
        samples.len(),
        started.elapsed().as_secs_f64()
    );

    let mut results = serde_json::Map::new();
    for (width, height) in SIZES {
        let venue = Venue {
            camera: CameraModel::layout(&Venue::default().field, 1, width, height, 4.0).remove(0),
            ..Venue::default()
        };
        let mut game = Match::at(&venue, 501);
        let renderer = game.renderer(1000.0, 501);
        let mut visions: Vec<Vision> = tables
            .iter()
            .map(|table| {
                Vision::new(
                    &VisionConfig {
                        table_kind: table.kind(),
                        ..VisionConfig::default()
                    },
                    table.clone(),
                    vec![venue.camera.clone()],
                    venue.patterns.clone(),
                    &venue.robot,
                    &venue.field,
                )
                .expect("vision")
            })
            .collect();
        let mut histograms: Vec<Vec<Histogram<u64>>> = KINDS
            .iter()
            .map(|_| PHASES.iter().map(|_| new_histogram()).collect())
            .collect();
        let mut frame = bytemuck::zeroed_box::<CameraFrame>();
        let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
        let mut robots_seen = [0u64; 2];
        game.play(60);
        for index in 0..frames as u64 {
            game.play(1);
            renderer.render(&game.simulation.scene(), index, &mut frame);
            let time_ns = index * 16_666_667;
            for (k, vision) in visions.iter_mut().enumerate() {
                let times = vision
                    .process(&frame, time_ns, &mut out)
                    .expect("valid frame");
                for (histogram, (_, phase)) in histograms[k].iter_mut().zip(PHASES) {
                    record(histogram, phase(&times));
                }
                robots_seen[k] += u64::from(out.yellow_count + out.blue_count);
            }
        }

        // The network per pixel, against the tables, on a few frames.
        let (mut network_ns, mut pixels) = (0, 0);
        let mut agree = [0u64; 2];
        for index in 0..NETWORK_FRAMES as u64 {
            game.play(30);
            renderer.render(&game.simulation.scene(), frames as u64 + index, &mut frame);
            let (_, n) = per_pixel(&frame, |rgb| {
                let class = network.classify(Hsv::from_rgb(rgb));
                for (count, table) in agree.iter_mut().zip(&tables) {
                    *count += u64::from(table.classify(rgb) == class);
                }
            });
            // Time the network alone.
            let (alone_ns, _) = per_pixel(&frame, |rgb| {
                std::hint::black_box(network.classify(Hsv::from_rgb(rgb)));
            });
            network_ns += alone_ns;
            pixels += n;
        }

        let size = format!("{width}x{height}");
        println!("\n{size}, {frames} frames of a self-play match at 1000 lux");
        let mut by_kind = serde_json::Map::new();
        let mut totals = [0u64; 2];
        for (k, kind) in KINDS.iter().enumerate() {
            println!("{}", latency_header(&format!("{kind} table")));
            let mut phases = serde_json::Map::new();
            for (histogram, (name, _)) in histograms[k].iter().zip(PHASES) {
                let summary = LatencySummary::of(histogram);
                println!("{}", latency_row(&format!("  {name}"), &summary));
                if name == "total" {
                    totals[k] = summary.p50;
                }
                phases.insert(name.to_owned(), json!(summary));
            }
            let agreement = agree[k] as f64 / pixels.max(1) as f64;
            by_kind.insert(
                kind.to_string(),
                json!({
                    "phases_ns": phases,
                    "robots_per_frame": robots_seen[k] as f64 / frames as f64,
                    "pixel_agreement_with_network": agreement,
                }),
            );
        }
        let network_frame_ns = network_ns / NETWORK_FRAMES as u64;
        let ratio = |phase: usize| {
            let p50 = |k: usize| LatencySummary::of(&histograms[k][phase]).p50.max(1);
            p50(1) as f64 / p50(0) as f64
        };
        println!(
            "HSV / RGB p50: total {:.2}x, classify + RLE {:.2}x; network per pixel {:.0} ns, \
             {:.0} ms a frame; pixels where the table agrees with the network: rgb {:.3} %, hsv {:.3} %",
            ratio(5),
            ratio(0),
            network_ns as f64 / pixels.max(1) as f64,
            network_frame_ns as f64 / 1e6,
            100.0 * agree[0] as f64 / pixels.max(1) as f64,
            100.0 * agree[1] as f64 / pixels.max(1) as f64,
        );
        by_kind.insert(
            "hsv_over_rgb_p50".into(),
            json!({ "total": ratio(5), "classify_rle": ratio(0) }),
        );
        by_kind.insert(
            "network_per_pixel".into(),
            json!({
                "frames": NETWORK_FRAMES,
                "ns_per_pixel": network_ns as f64 / pixels.max(1) as f64,
                "ns_per_frame": network_frame_ns,
                "over_rgb_total_p50": network_frame_ns as f64 / totals[0].max(1) as f64,
            }),
        );
        by_kind.insert("frames".into(), json!(frames));
        results.insert(size, Value::Object(by_kind));
    }
    write_json("vision", &Value::Object(results));
}
