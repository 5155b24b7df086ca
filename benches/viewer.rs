//! The viewer's cost: its CPU share with one connected client streaming every world
//! frame, and the end-to-end latency of a match with the viewer (and that client)
//! against one without it (`--no-viewer`), both in the same run for the same time.
//!
//! `cargo bench --bench viewer` (30 s each; `SSL_BENCH_SECONDS` to change).
//! Results: `target/bench/viewer.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::{Stack, own_ports};
use serde_json::{Value, json};
use support::{
    cpu_seconds, latency_from_json, latency_header, latency_row, ratio, seconds_from_env,
    write_json,
};

/// The default camera (1280 x 1024 at 60 Hz), the viewer on a port of this run's own.
fn config(port: u16) -> String {
    format!("[viewer]\naddress = \"127.0.0.1:{port}\"\n")
}

/// Every stage's pid from `supervisor status --json`.
fn stage_pids(stack: &Stack) -> Vec<(String, u32)> {
    let status = stack.status();
    status["stages"]
        .as_object()
        .map(|stages| {
            stages
                .iter()
                .filter_map(|(name, s)| Some((name.clone(), s["pid"].as_u64()? as u32)))
                .filter(|(_, pid)| *pid != 0)
                .collect()
        })
        .unwrap_or_default()
}

/// What the connected client saw.
#[derive(Default)]
struct ClientCount {
    worlds: u64,
    bytes: u64,
}

/// A WebSocket client reading every message until `stop`.
fn client(port: u16, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<ClientCount> {
    std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut socket = loop {
            match tungstenite::connect(format!("ws://127.0.0.1:{port}/ws")) {
                Ok((socket, _)) => break socket,
                Err(_) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(50));
                }
                Err(error) => panic!("connecting to the viewer: {error}"),
            }
        };
        if let tungstenite::stream::MaybeTlsStream::Plain(stream) = socket.get_ref() {
            let _ = TcpStream::set_read_timeout(stream, Some(Duration::from_secs(2)));
        }
        let mut count = ClientCount::default();
        while !stop.load(Ordering::Relaxed) {
            match socket.read() {
                Ok(tungstenite::Message::Text(text)) => {
                    count.bytes += text.len() as u64;
                    if text.as_str().starts_with("{\"type\":\"world\"") {
                        count.worlds += 1;
                    }
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        count
    })
}

struct Run {
    report: Value,
    cpu: Value,
}

/// One match of `seconds`; with the viewer, a client reads its stream and the CPU of
/// every stage is measured over the middle of the match.
fn play(name: &str, seconds: f64, port: u16, viewer: bool) -> Run {
    let duration = seconds.to_string();
    let mut flags = vec!["--duration", duration.as_str()];
    if !viewer {
        flags.push("--no-viewer");
    }
    let mut stack = Stack::start_with(name, &config(port), &flags);
    let stop = Arc::new(AtomicBool::new(false));
    let reader = viewer.then(|| client(port, Arc::clone(&stop)));
    // Measure from 2 s in to 1 s before the end: set-up and shut-down left out.
    std::thread::sleep(Duration::from_secs(2));
    let pids = stage_pids(&stack);
    let start: Vec<f64> = pids.iter().map(|(_, pid)| cpu_seconds(*pid)).collect();
    let window_start = Instant::now();
    std::thread::sleep(Duration::from_secs_f64((seconds - 3.0).max(1.0)));
    let end: Vec<f64> = pids.iter().map(|(_, pid)| cpu_seconds(*pid)).collect();
    let window = window_start.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    let status = stack.wait(Duration::from_secs_f64(seconds + 60.0));
    assert!(status.success(), "{name} match failed: {status}");
    let report = stack.report();

    let mut per_stage = serde_json::Map::new();
    let mut total = 0.0;
    for (((stage, _), a), b) in pids.iter().zip(&start).zip(&end) {
        let share = (b - a) / window;
        total += share;
        per_stage.insert(stage.clone(), json!(share));
    }
    let viewer_share = per_stage
        .get("viewer")
        .and_then(Value::as_f64)
        .unwrap_or(0.0);
    let mut cpu = json!({
        "window_s": window,
        "cores_per_stage": per_stage,
        "cores_all_stages": total,
        "viewer_cores": viewer_share,
        "viewer_share_of_stack": if total > 0.0 { viewer_share / total } else { 0.0 },
    });
    if let Some(reader) = reader {
        let count = reader.join().expect("client thread");
        let rate = count.worlds as f64 / (seconds - 2.0).max(1.0);
        cpu["client"] = json!({
            "world_frames": count.worlds,
            "world_hz": rate,
            "bytes_per_s": count.bytes as f64 / (seconds - 2.0).max(1.0),
        });
    }
    Run { report, cpu }
}

fn print(label: &str, run: &Run) {
    let report = &run.report;
    println!(
        "{label}: {} frames in {:.1} s, {} deadline misses; stages use {:.3} cores",
        report["frames"],
        report["duration_s"].as_f64().unwrap_or(0.0),
        report["deadline_misses"],
        run.cpu["cores_all_stages"].as_f64().unwrap_or(0.0)
    );
    println!(
        "{}",
        latency_row("  end to end", &latency_from_json(&report["end_to_end_ns"]))
    );
}

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 30.0).max(5.0);
    let port = own_ports(0);
    println!("with the viewer and one client: {seconds} s");
    let with = play("bench-viewer", seconds, port, true);
    println!("without the viewer: {seconds} s");
    let without = play("bench-noviewer", seconds, port, false);
    println!("{}", latency_header(""));
    print("with viewer", &with);
    print("without viewer", &without);
    let viewer_cores = with.cpu["viewer_cores"].as_f64().unwrap_or(0.0);
    println!(
        "viewer: {:.2} % of one core, {:.1} % of the stack's CPU; client got {} world frames/s, {:.0} kB/s",
        viewer_cores * 100.0,
        with.cpu["viewer_share_of_stack"].as_f64().unwrap_or(0.0) * 100.0,
        with.cpu["client"]["world_hz"]
            .as_f64()
            .map_or("?".into(), |hz| format!("{hz:.1}")),
        with.cpu["client"]["bytes_per_s"].as_f64().unwrap_or(0.0) / 1e3
    );
    let (a, b) = (
        latency_from_json(&with.report["end_to_end_ns"]),
        latency_from_json(&without.report["end_to_end_ns"]),
    );
    let ratios = json!({
        "end_to_end_p50": ratio(a.p50, b.p50),
        "end_to_end_p99": ratio(a.p99, b.p99),
        "end_to_end_max": ratio(a.max, b.max),
    });
    println!("with / without the viewer: {ratios}");
    write_json(
        "viewer",
        &json!({
            "seconds": seconds,
            "viewer_cpu": with.cpu,
            "without_viewer_cpu": without.cpu,
            "with_viewer": with.report,
            "without_viewer": without.report,
            "with_over_without": ratios,
        }),
    );
}
