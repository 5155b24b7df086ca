//! Restart time of every stage: from SIGKILL to the first frame the new process
//! publishes (the logger publishes only its stats, so for it: to its first stats
//! frame), 20 kills of each stage, p50 and max. The supervisor restarts at once here
//! (no backoff), so the figure is detection, spawn, set-up and first publish.
//!
//! `cargo bench --bench restart`. Results: `target/bench/restart.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::time::{Duration, Instant};

use common::{Observer, Stack, all_stages, output_topic, send_signal};
use ipc_types::StageId;
use nix::sys::signal::Signal;
use serde_json::json;
use stack::stats::{LatencySummary, new_histogram, record};
use support::{latency_header, latency_row, write_json};

const KILLS: usize = 20;
const CONFIG: &str = "[camera]\nwidth = 640\nheight = 512\n\n[supervisor]\nrestart_backoff_initial_ms = 0\nrestart_backoff_max_ms = 0\n";
const TIMEOUT: Duration = Duration::from_secs(20);

fn main() {
    let mut stack = Stack::start_with("bench-restart", CONFIG, &[]);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the pipeline to flow", TIMEOUT, |o| {
        o.seen("radio").len() >= 10 && all_stages().iter().all(|&s| !o.pids(s).is_empty())
    });
    let mut results = serde_json::Map::new();
    println!("{}", latency_header("kill to first publish"));
    for stage in all_stages() {
        let mut histogram = new_histogram();
        for _ in 0..KILLS {
            let processes = observer.pids(stage).len();
            let old = *observer.pids(stage).last().expect("stage running");
            let published = output_topic(stage).map(|topic| observer.seen(topic).len());
            let killed = Instant::now();
            send_signal(old, Signal::SIGKILL);
            // Where the frames seen stood when the new process was first seen.
            let mut at_restart = None;
            observer.wait_until(&format!("{stage} to publish again"), TIMEOUT, |o| {
                let restarted = o.pids(stage).len() > processes;
                match (output_topic(stage), published) {
                    // A restarted radio first sends stops, which derive from no camera
                    // frame and so are not among the frames seen: for it, to its first
                    // command, the first frame seen after its process appeared.
                    (Some(topic), Some(_)) if stage == StageId::Radio => {
                        let seen = o.seen(topic).len();
                        restarted && *at_restart.get_or_insert(seen) < seen
                    }
                    // A new publisher numbers its frames from zero.
                    (Some(topic), Some(before)) => {
                        restarted && o.seen(topic)[before..].iter().any(|s| s.sequence == 0)
                    }
                    _ => restarted,
                }
            });
            record(&mut histogram, killed.elapsed().as_nanos() as u64);
        }
        let summary = LatencySummary::of(&histogram);
        println!("{}", latency_row(stage.name(), &summary));
        results.insert(stage.name().to_owned(), json!(summary));
    }
    drop(observer);
    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(TIMEOUT).success());
    write_json(
        "restart",
        &json!({ "kills_per_stage": KILLS, "kill_to_first_publish_ns": results }),
    );
}
