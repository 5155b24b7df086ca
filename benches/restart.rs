//! Restart time of every stage: from SIGKILL to the first frame the new process
//! publishes (the logger publishes only its stats, so for it: to its first stats
//! frame; the radio: to its first command), 40 kills of each stage, p50, p99 and max;
//! first with warm standbys (each kill waits until the stage's standby is loaded and
//! waiting), then cold, in a second stack of the same run with `warm_standby = false`.
//! The restart backoff is 0 in both, so the cold figure is detection, process start,
//! set-up and first publish. Each kill waits a random fraction of a frame first, so that
//! kills fall at every phase of the 60 Hz frames (a stage's first publish waits for the
//! next frame that reaches it after its ports are open). Also the idle standbys' CPU
//! and memory over a quiet spell.
//!
//! `cargo bench --bench restart`. Results: `target/bench/restart.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::time::{Duration, Instant};

use common::{Observer, Stack, all_stages, output_topic, send_signal};
use ipc_types::StageId;
use nix::sys::signal::Signal;
use rand::{RngExt as _, SeedableRng};
use serde_json::json;
use stack::stats::{LatencySummary, new_histogram, record};
use support::{latency_header, latency_row, write_json};

const KILLS: usize = 40;
const TIMEOUT: Duration = Duration::from_secs(20);
/// How long the idle standbys' CPU time is measured.
const QUIET: Duration = Duration::from_secs(5);

fn config(warm: bool) -> String {
    format!(
        "[camera]\nwidth = 640\nheight = 512\n\n[supervisor]\nrestart_backoff_initial_ms = 0\n\
         restart_backoff_max_ms = 0\ncrash_loop_restarts = 1000\nwarm_standby = {warm}\n"
    )
}

fn main() {
    let mut results = serde_json::Map::new();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    for warm in [true, false] {
        let kind = if warm { "warm" } else { "cold" };
        let mut stack = Stack::start_with(&format!("bench-restart-{kind}"), &config(warm), &[]);
        let mut observer = Observer::new(&stack.prefix);
        observer.wait_until("the pipeline to flow", TIMEOUT, |o| {
            o.seen("radio").len() >= 10 && all_stages().iter().all(|&s| !o.pids(s).is_empty())
        });
        let mut stages = serde_json::Map::new();
        let mut promoted = 0;
        println!(
            "{}",
            latency_header(&format!("{kind}: kill to first publish"))
        );
        for stage in all_stages() {
            let mut histogram = new_histogram();
            for _ in 0..KILLS {
                let standby = warm.then(|| stack.waiting_standby(stage, TIMEOUT));
                std::thread::sleep(Duration::from_micros(rng.random_range(0..16_667)));
                let killed = kill_and_wait(&mut observer, stage);
                record(&mut histogram, killed.as_nanos() as u64);
                let new = observer.pids(stage).last().copied();
                promoted += usize::from(standby.is_some() && new == standby);
            }
            let summary = LatencySummary::of(&histogram);
            println!("{}", latency_row(stage.name(), &summary));
            stages.insert(stage.name().to_owned(), json!(summary));
        }
        let mut result = json!({ "kill_to_first_publish_ns": stages });
        if warm {
            println!(
                "restarts that promoted the standby: {promoted} of {}",
                KILLS * 9
            );
            let idle = idle_standbys(&stack);
            println!(
                "idle standbys: {} processes, {:.3} % of a core over {} s, {:.1} MB resident",
                idle.processes,
                idle.cpu_percent,
                QUIET.as_secs(),
                idle.resident_kb as f64 / 1024.0
            );
            result["promoted"] = json!(promoted);
            result["idle_standbys"] = json!({
                "processes": idle.processes,
                "cpu_percent_of_a_core": idle.cpu_percent,
                "resident_kb": idle.resident_kb,
            });
        }
        drop(observer);
        stack.signal(Signal::SIGTERM);
        assert!(stack.wait(TIMEOUT).success());
        results.insert(kind.to_owned(), result);
    }
    write_json(
        "restart",
        &json!({ "kills_per_stage": KILLS, "restart_backoff_ms": 0, "runs": results }),
    );
}

/// Kills the newest process of `stage` and waits until its successor published; how
/// long that took.
fn kill_and_wait(observer: &mut Observer, stage: StageId) -> Duration {
    let processes = observer.pids(stage).len();
    let old = *observer.pids(stage).last().expect("stage running");
    // Everything published so far, seen: then the frames after `before` are new.
    observer.wait_until("the frames so far", TIMEOUT, |_| true);
    let published = output_topic(stage).map(|topic| observer.seen(topic).len());
    let killed = Instant::now();
    send_signal(old, Signal::SIGKILL);
    observer.wait_until(&format!("{stage} to publish again"), TIMEOUT, |o| {
        let restarted = o.pids(stage).len() > processes;
        match (output_topic(stage), published) {
            // A new publisher numbers its frames from zero: its first frame is numbered
            // no higher than the one before it. (A restarted radio sends stops first, which
            // derive from no camera frame and are not among the frames seen, so its
            // first command is numbered after them, still far below its predecessor's.)
            (Some(topic), Some(before)) => {
                restarted
                    && o.seen(topic)[before.saturating_sub(1)..]
                        .windows(2)
                        .any(|pair| pair[1].sequence <= pair[0].sequence)
            }
            _ => restarted,
        }
    });
    killed.elapsed()
}

struct Idle {
    processes: usize,
    cpu_percent: f64,
    resident_kb: u64,
}

/// CPU time the standbys take over [`QUIET`] while waiting, and their resident memory.
fn idle_standbys(stack: &Stack) -> Idle {
    let pids: Vec<u32> = all_stages()
        .iter()
        .map(|&stage| stack.waiting_standby(stage, TIMEOUT))
        .collect();
    let before: u64 = pids.iter().map(|&pid| cpu_ticks(pid)).sum();
    std::thread::sleep(QUIET);
    let after: u64 = pids.iter().map(|&pid| cpu_ticks(pid)).sum();
    let ticks_per_s = nix::unistd::sysconf(nix::unistd::SysconfVar::CLK_TCK)
        .ok()
        .flatten()
        .unwrap_or(100) as f64;
    Idle {
        processes: pids.len(),
        cpu_percent: (after - before) as f64 / ticks_per_s / QUIET.as_secs_f64() * 100.0,
        resident_kb: pids.iter().map(|&pid| resident_kb(pid)).sum(),
    }
}

/// User plus system time of `pid`, in clock ticks (`/proc/PID/stat` fields 14 and 15).
fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or(Vec::new(), |(_, rest)| rest.split_whitespace().collect());
    // After the command name: field 3 is index 0, so fields 14 and 15 are 11 and 12.
    [11, 12]
        .iter()
        .filter_map(|&i| fields.get(i)?.parse::<u64>().ok())
        .sum()
}

fn resident_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}
