//! A headless match at 60 Hz with every process, and in the same run the bare spine
//! (every stage replaced by the relay, which does no work) for the same time: the
//! end-to-end latency the stages' work adds to the transport's floor.
//!
//! `cargo bench --bench pipeline` (60 s each; `SSL_BENCH_SECONDS` to change).
//! Results: `target/bench/pipeline.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use common::Stack;
use serde_json::{Value, json};
use support::{
    latency_from_json, latency_header, latency_row, ratio, seconds_from_env, write_json,
};

/// The default match configuration: the full 1280 x 1024 camera at 60 Hz.
const MATCH_CONFIG: &str = "";

fn play(name: &str, seconds: f64, bin_dir: Option<&str>) -> Value {
    let duration = seconds.to_string();
    let mut flags = vec!["--duration", duration.as_str()];
    if let Some(dir) = bin_dir {
        flags.extend(["--bin-dir", dir]);
    }
    let mut stack = Stack::start_with(name, MATCH_CONFIG, &flags);
    let status = stack.wait(std::time::Duration::from_secs_f64(seconds + 60.0));
    assert!(status.success(), "{name} match failed: {status}");
    stack.report()
}

fn print(label: &str, report: &Value) {
    println!(
        "{label}: {} frames in {:.1} s, {} deadline misses",
        report["frames"],
        report["duration_s"].as_f64().unwrap_or(0.0),
        report["deadline_misses"]
    );
    println!("{}", latency_header("  stage processing"));
    if let Some(stages) = report["stages"].as_object() {
        for (stage, entry) in stages {
            println!(
                "{}",
                latency_row(
                    &format!("  {stage}"),
                    &latency_from_json(&entry["processing_ns"])
                )
            );
        }
    }
    println!(
        "{}",
        latency_row("  end to end", &latency_from_json(&report["end_to_end_ns"]))
    );
}

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 60.0);
    let bare_bins = tempfile::tempdir().expect("temporary bin dir");
    for stage in common::all_stages() {
        std::os::unix::fs::symlink(
            common::bin_dir().join("relay"),
            bare_bins.path().join(stage.name()),
        )
        .expect("link the relay");
    }
    let bare_dir = bare_bins.path().to_str().expect("utf-8 path");

    println!("bare spine: {seconds} s");
    let bare = play("bench-bare", seconds, Some(bare_dir));
    print("bare spine", &bare);
    println!("full pipeline: {seconds} s");
    let full = play("bench-full", seconds, None);
    print("full pipeline", &full);

    let (full_e2e, bare_e2e) = (
        latency_from_json(&full["end_to_end_ns"]),
        latency_from_json(&bare["end_to_end_ns"]),
    );
    let ratios = json!({
        "end_to_end_p50": ratio(full_e2e.p50, bare_e2e.p50),
        "end_to_end_p99": ratio(full_e2e.p99, bare_e2e.p99),
        "end_to_end_max": ratio(full_e2e.max, bare_e2e.max),
    });
    println!("full / bare: {ratios}");
    write_json(
        "pipeline",
        &json!({ "seconds": seconds, "full": full, "bare_spine": bare, "full_over_bare": ratios }),
    );
}
