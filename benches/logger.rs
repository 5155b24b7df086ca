//! The logger: its cost in a match (end-to-end latency with and without it, in the same
//! run, and its CPU share), then offline on the frames it recorded: write throughput
//! (MB/s, records/s) and per-record write latency, full-resolution camera frames,
//! read/inspect speed, and replay speed into topics.
//!
//! `cargo bench --bench logger` (two 20 s matches; `SSL_BENCH_SECONDS` to change).
//! Results: `target/bench/logger.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{Observer, Stack};
use hdrhistogram::Histogram;
use ipc_types::{CameraFrame, FrameHeader, StageId};
use logger::format::{Entry, LogReader};
use logger::recorder::{LoggerConfig, Offer, Recorder};
use logger::{Summary, TopicId};
use nix::sys::signal::Signal;
use serde_json::{Value, json};
use support::{
    cpu_seconds, latency_from_json, latency_header, latency_row, ratio, seconds_from_env,
    write_json,
};

/// The default camera (1280 x 1024 at 60 Hz), logging one camera frame a second.
const MATCH_CONFIG: &str = "[logger]\ncamera_every = 60\n";

/// Plays a match for `seconds`; returns its report, the logger's CPU share over the
/// middle of it, and its log (if it wrote one).
fn play(name: &str, seconds: f64, bin_dir: Option<&str>) -> (Value, f64, Option<PathBuf>) {
    let mut flags = Vec::new();
    if let Some(dir) = bin_dir {
        flags.extend(["--bin-dir", dir]);
    }
    let mut stack = Stack::start_with(name, MATCH_CONFIG, &flags);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the match to flow", Duration::from_secs(60), |o| {
        !o.pids(StageId::Logger).is_empty() && o.newest_id("radio").is_some_and(|id| id > 60)
    });
    let logger = *observer.pids(StageId::Logger).last().expect("logger");
    let (cpu0, t0) = (cpu_seconds(logger), Instant::now());
    let deadline = t0 + Duration::from_secs_f64(seconds);
    observer.wait_until(
        "the match to end",
        Duration::from_secs_f64(seconds + 30.0),
        |_| Instant::now() >= deadline,
    );
    let share = (cpu_seconds(logger) - cpu0) / t0.elapsed().as_secs_f64();
    drop(observer);
    stack.signal(Signal::SIGTERM);
    assert!(
        stack.wait(Duration::from_secs(30)).success(),
        "{name} failed"
    );
    let report = stack.report();
    let log = std::fs::read_dir(stack.recordings())
        .ok()
        .and_then(|entries| {
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .find(|p| p.extension().is_some_and(|e| e == "sslog"))
        });
    // The stack's cleanup removes its test directory: keep the log.
    let kept = log.map(|log| {
        let kept = support::bench_dir().join("logger-match.sslog");
        std::fs::copy(&log, &kept).expect("keep the log");
        kept
    });
    (report, share, kept)
}

/// Every record of a log as (topic, header, frame bytes padded to the frame's size).
fn frames(path: &Path) -> Vec<(TopicId, FrameHeader, Vec<u8>)> {
    let mut reader = LogReader::open(path).expect("open");
    let mut out = Vec::new();
    while let Some(entry) = reader.next_entry().expect("read") {
        let Entry::Record {
            header, payload, ..
        } = entry
        else {
            continue;
        };
        let Some(topic) = TopicId::from_u16(header.topic) else {
            continue;
        };
        if matches!(topic, TopicId::Event | TopicId::Camera) {
            continue;
        }
        let mut frame = vec![0u8; topic.frame_size()];
        logger::payload::decode_into(topic, payload, &mut frame).expect("payload");
        let header = FrameHeader {
            sequence: header.sequence,
            camera_frame_id: header.camera_frame_id,
            capture_time_ns: header.capture_time_ns,
            publish_time_ns: header.publish_time_ns,
        };
        out.push((topic, header, frame));
    }
    out
}

fn histogram_summary(histogram: &Histogram<u64>) -> Value {
    json!({
        "count": histogram.len(),
        "p50_ns": histogram.value_at_quantile(0.5),
        "p99_ns": histogram.value_at_quantile(0.99),
        "p999_ns": histogram.value_at_quantile(0.999),
        "max_ns": histogram.max(),
    })
}

/// Offers `rounds` copies of `frames` to a recorder; throughput and per-record latency.
fn write_speed(dir: &Path, frames: &[(TopicId, FrameHeader, Vec<u8>)], rounds: u64) -> Value {
    let path = dir.join("write.sslog");
    let config = LoggerConfig::default();
    let (mut recorder, _) = Recorder::open(&path, false, &config).expect("recorder");
    let mut latency = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("histogram");
    let mut publish = 1u64;
    let started = Instant::now();
    for round in 0..rounds {
        for (topic, header, frame) in frames {
            publish += 1;
            let header = FrameHeader {
                sequence: header.sequence + round * 1_000_000,
                publish_time_ns: publish,
                ..*header
            };
            let t = Instant::now();
            let offer = recorder.offer(*topic, 0, &header, frame, stack::clock::monotonic_ns());
            assert_eq!(offer, Offer::Written, "{:?}", recorder.stopped());
            latency.saturating_record(t.elapsed().as_nanos() as u64);
        }
    }
    recorder.flush();
    let elapsed = started.elapsed().as_secs_f64();
    let (records, bytes) = recorder.written();
    drop(recorder);
    json!({
        "records": records,
        "file_bytes": bytes,
        "frame_bytes_offered": frames.iter().map(|f| f.2.len() as u64).sum::<u64>() * rounds,
        "seconds": elapsed,
        "records_per_s": records as f64 / elapsed,
        "mb_per_s": bytes as f64 / elapsed / 1e6,
        "write_latency": histogram_summary(&latency),
    })
}

/// Full-resolution camera frames, every one logged.
fn camera_speed(dir: &Path, count: u64) -> Value {
    let path = dir.join("camera.sslog");
    let config = LoggerConfig {
        camera_every: 1,
        ..LoggerConfig::default()
    };
    let (mut recorder, _) = Recorder::open(&path, false, &config).expect("recorder");
    let mut camera: Box<CameraFrame> = bytemuck::zeroed_box();
    camera.set_rgb8_layout(1280, 1024);
    for (i, byte) in camera.pixels.iter_mut().enumerate() {
        *byte = (i % 251) as u8;
    }
    let mut latency = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("histogram");
    let started = Instant::now();
    for n in 0..count {
        let header = FrameHeader {
            sequence: n,
            camera_frame_id: n,
            capture_time_ns: n + 1,
            publish_time_ns: n + 2,
        };
        let t = Instant::now();
        let offer = recorder.offer(
            TopicId::Camera,
            0,
            &header,
            bytemuck::bytes_of(camera.as_ref()),
            stack::clock::monotonic_ns(),
        );
        assert_eq!(offer, Offer::Written, "{:?}", recorder.stopped());
        latency.saturating_record(t.elapsed().as_nanos() as u64);
    }
    recorder.flush();
    let elapsed = started.elapsed().as_secs_f64();
    let (records, bytes) = recorder.written();
    json!({
        "frames": records,
        "mb_per_s": bytes as f64 / elapsed / 1e6,
        "frames_per_s": records as f64 / elapsed,
        "write_latency": histogram_summary(&latency),
    })
}

fn read_speed(path: &Path) -> Value {
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let started = Instant::now();
    let summary = Summary::of_file(path).expect("inspect");
    let inspect_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let mut reader = LogReader::open(path).expect("open");
    let mut headers = 0u64;
    while let Some(entry) = reader.next_header().expect("walk") {
        if matches!(entry, Entry::Record { .. }) {
            headers += 1;
        }
    }
    let walk_s = started.elapsed().as_secs_f64();
    json!({
        "file_bytes": bytes,
        "records": summary.records,
        "inspect_mb_per_s": bytes as f64 / inspect_s / 1e6,
        "inspect_records_per_s": summary.records as f64 / inspect_s,
        "header_walk_records_per_s": headers as f64 / walk_s,
        "header_walk_s": walk_s,
    })
}

/// `logger replay --speed fast` of every topic into a prefix of its own, as
/// `supervisor replay` runs it.
fn replay_speed(path: &Path) -> Value {
    let prefix = common::unique_prefix("bench-replay");
    let out = std::process::Command::new(common::bin_dir().join("logger"))
        .arg("replay")
        .arg(path)
        .args([
            "--speed",
            "fast",
            "--topics",
            "all",
            "--prefix",
            prefix.as_str(),
        ])
        .output()
        .expect("run logger replay");
    let _ = prefix.remove_dead_nodes();
    let _ = prefix.remove_leftovers();
    for file in prefix.shm_files() {
        let _ = std::fs::remove_file(file);
    }
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "logger replay failed: {report}");
    println!("{}", report.trim());
    // "replayed N frames in S s (...": the report's own figures.
    let mut words = report.split_whitespace().skip(1);
    let frames: u64 = words.next().and_then(|n| n.parse().ok()).expect("frames");
    let seconds: f64 = words.nth(2).and_then(|s| s.parse().ok()).expect("seconds");
    json!({
        "frames": frames,
        "seconds": seconds,
        "frames_per_s": frames as f64 / seconds,
    })
}

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 20.0);
    // The same binaries, with the logger replaced by the relay's sink (it takes every
    // frame it is woken for and writes nothing).
    let no_logger = tempfile::tempdir().expect("bin dir");
    for stage in common::all_stages() {
        let target = if stage == StageId::Logger {
            common::bin_dir().join("relay")
        } else {
            common::bin_dir().join(stage.name())
        };
        std::os::unix::fs::symlink(target, no_logger.path().join(stage.name())).expect("link");
    }
    let no_logger_dir = no_logger.path().to_str().expect("utf-8 path");

    println!("match without the logger: {seconds} s");
    let (without, _, _) = play("bench-nolog", seconds, Some(no_logger_dir));
    println!("match with the logger: {seconds} s");
    let (with, cpu_share, log) = play("bench-log", seconds, None);
    let log = log.expect("the logger wrote a log");
    let (e2e_with, e2e_without) = (
        latency_from_json(&with["end_to_end_ns"]),
        latency_from_json(&without["end_to_end_ns"]),
    );
    println!("{}", latency_header("end to end"));
    println!("{}", latency_row("  with the logger", &e2e_with));
    println!("{}", latency_row("  without", &e2e_without));
    println!("logger CPU share: {:.1} % of one core", cpu_share * 100.0);
    let match_log = Summary::of_file(&log).expect("inspect the match log");
    print!("{match_log}");

    let dir = tempfile::tempdir().expect("dir");
    let recorded = frames(&log);
    let rounds = (200_000 / recorded.len().max(1) as u64).max(1);
    let write = write_speed(dir.path(), &recorded, rounds);
    println!("write: {write}");
    let camera = camera_speed(dir.path(), 120);
    println!("camera frames: {camera}");
    let read = read_speed(&dir.path().join("write.sslog"));
    println!("read: {read}");
    let replay = replay_speed(&log);
    println!("replay: {replay}");

    let results = json!({
        "seconds": seconds,
        "match": {
            "end_to_end_with_logger": with["end_to_end_ns"],
            "end_to_end_without_logger": without["end_to_end_ns"],
            "deadline_misses_with_logger": with["deadline_misses"],
            "deadline_misses_without_logger": without["deadline_misses"],
            "with_over_without": {
                "p50": ratio(e2e_with.p50, e2e_without.p50),
                "p99": ratio(e2e_with.p99, e2e_without.p99),
                "max": ratio(e2e_with.max, e2e_without.max),
            },
            "logger_cpu_share_of_one_core": cpu_share,
            "logger_processing_ns": with["stages"]["logger"]["processing_ns"],
            "log": match_log.to_json(),
        },
        "write": write,
        "camera_1280x1024": camera,
        "read": read,
        "replay_fast": replay,
    });
    write_json("logger", &results);
    let _ = std::fs::remove_file(&log);
}
