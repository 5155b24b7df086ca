//! A match under fire: after a quiet spell (a tenth of the run, no kills: the baseline),
//! every 2 s a random stage is killed with SIGKILL (a stage is
//! spared while it has had 4 kills in the last 30 s, so that none reaches the
//! supervisor's crash-loop threshold of 5), with warm standbys and the default
//! configuration. A tick is lost when the commands derived from the camera frame captured
//! in it did not leave the radio within the deadline, or when no frame was captured in
//! it at all (a killed simulator's missing ticks count against 60 Hz wall-clock time). Each
//! lost tick is put down to the last kill within 2 s before it, else to the baseline
//! (no kill), and set beside the quiet spell's lost ticks per 2 s; the kills that lost
//! more than 2 are listed with when their ticks were
//! lost. Then the logger's files are checked for lost records and the prefix for
//! leftover files.
//!
//! `cargo bench --bench chaos` (10 minutes; `SSL_BENCH_SECONDS` to change).
//! Results: `target/bench/chaos.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::collections::{BTreeMap, HashSet, VecDeque};
use std::time::{Duration, Instant};

use common::{Observer, Seen, Stack, all_stages, send_signal};
use ipc_types::StageId;
use logger::Summary;
use nix::sys::signal::Signal;
use rand::{RngExt as _, SeedableRng};
use serde_json::json;
use support::{seconds_from_env, write_json};

const KILL_EVERY: Duration = Duration::from_secs(2);
/// Kills a stage may have had within [`WINDOW`] and still be chosen.
const KILLS_IN_WINDOW: usize = 4;
const WINDOW: Duration = Duration::from_secs(30);
/// Lost ticks this long after a kill are put down to it.
const BLAME: Duration = Duration::from_secs(2);
const TIMEOUT: Duration = Duration::from_secs(30);
const CONFIG: &str = "[supervisor]\nwarm_standby = true\n";

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 600.0);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2026);
    let mut stack = Stack::start_with("bench-chaos", CONFIG, &[]);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the pipeline to flow", TIMEOUT, |o| {
        o.seen("radio").len() >= 10 && all_stages().iter().all(|&s| !o.pids(s).is_empty())
    });
    let deadline_ns = stack::MatchConfig::default().camera.deadline_ns();
    let start_ns = stack::clock::monotonic_ns();
    let quiet = Duration::from_secs_f64(seconds / 10.0);
    observer.wait_until("the end of the quiet spell", quiet + TIMEOUT, |_| {
        stack::clock::monotonic_ns() >= start_ns + quiet.as_nanos() as u64
    });
    let chaos_ns = stack::clock::monotonic_ns();
    let start = Instant::now();
    let mut kills: Vec<(u64, StageId)> = Vec::new();
    let mut recent: BTreeMap<StageId, VecDeque<Instant>> = BTreeMap::new();
    let mut next_kill = start + KILL_EVERY;
    while start.elapsed().as_secs_f64() < seconds {
        observer.wait_until("the next kill", TIMEOUT, |_| Instant::now() >= next_kill);
        next_kill += KILL_EVERY;
        let now = Instant::now();
        let choices: Vec<StageId> = all_stages()
            .into_iter()
            .filter(|stage| {
                let times = recent.entry(*stage).or_default();
                times.retain(|&t| now.duration_since(t) < WINDOW);
                times.len() < KILLS_IN_WINDOW
            })
            .collect();
        let stage = choices[rng.random_range(0..choices.len())];
        let Some(&pid) = observer.pids(stage).last() else {
            continue;
        };
        send_signal(pid, Signal::SIGKILL);
        kills.push((stack::clock::monotonic_ns(), stage));
        recent.entry(stage).or_default().push_back(now);
    }
    let end_ns = stack::clock::monotonic_ns();
    let status = stack.status();
    observer.wait_until("the last frames", TIMEOUT, |_| true);
    let radio = observer.seen("radio").to_vec();
    let truth = observer.seen("truth").to_vec();
    drop(observer);
    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(TIMEOUT).success());

    let ticks = (end_ns - start_ns) / deadline_ns;
    let lost = lost_ticks(&truth, &radio, deadline_ns, start_ns);
    let mut lost_by_stage: BTreeMap<StageId, Vec<u64>> = BTreeMap::new();
    let mut per_kill = vec![0u64; kills.len()];
    let mut offsets: Vec<Vec<i64>> = vec![Vec::new(); kills.len()];
    let mut baseline = 0u64;
    let mut quiet_lost = 0u64;
    for &at in &lost {
        if at + deadline_ns <= chaos_ns {
            quiet_lost += 1;
            continue;
        }
        let blamed = kills.iter().rposition(|&(killed, _)| {
            killed <= at + deadline_ns && at < killed + BLAME.as_nanos() as u64
        });
        match blamed {
            Some(kill) => {
                per_kill[kill] += 1;
                offsets[kill].push((at.saturating_sub(kills[kill].0) / 1_000_000) as i64);
            }
            None => baseline += 1,
        }
    }
    // The kills that cost most, and when after the kill their ticks were lost.
    let mut worst: Vec<serde_json::Value> = Vec::new();
    for (i, &(killed, stage)) in kills.iter().enumerate() {
        if per_kill[i] > 2 {
            let at_s = (killed - start_ns) as f64 / 1e9;
            println!(
                "kill at {at_s:.1} s of {stage} lost {} ticks, at {:?} ms after it",
                per_kill[i], offsets[i]
            );
            worst.push(json!({ "at_s": at_s, "stage": stage.name(), "lost_ticks": per_kill[i], "lost_at_ms": offsets[i] }));
        }
    }
    for (&(_, stage), &lost) in kills.iter().zip(&per_kill) {
        lost_by_stage.entry(stage).or_default().push(lost);
    }

    let quiet_s = (chaos_ns - start_ns) as f64 / 1e9;
    let quiet_per_window = quiet_lost as f64 / (quiet_s / KILL_EVERY.as_secs_f64());
    println!(
        "quiet {quiet_s:.0} s: {quiet_lost} lost ticks, {quiet_per_window:.2} per 2 s (what a kill's figure compares with)"
    );
    println!(
        "under fire {:.0} s: {} kills; lost ticks with no kill in the 2 s before: {baseline}",
        seconds,
        kills.len()
    );
    println!(
        "{:<12} {:>6} {:>12} {:>10} {:>8}",
        "stage", "kills", "lost ticks", "per kill", "max"
    );
    let mut stages = serde_json::Map::new();
    for (stage, lost) in &lost_by_stage {
        let total: u64 = lost.iter().sum();
        let mean = total as f64 / lost.len() as f64;
        let max = lost.iter().copied().max().unwrap_or(0);
        println!(
            "{:<12} {:>6} {total:>12} {mean:>10.2} {max:>8}",
            stage.name(),
            lost.len()
        );
        stages.insert(
            stage.name().to_owned(),
            json!({ "kills": lost.len(), "lost_ticks": total, "lost_per_kill": mean, "max_per_kill": max }),
        );
    }
    let restarts: serde_json::Map<String, serde_json::Value> = all_stages()
        .iter()
        .map(|s| {
            (
                s.name().to_owned(),
                status["stages"][s.name()]["restarts"].clone(),
            )
        })
        .collect();

    let recording = recording_check(&stack);
    println!("logger: {recording}");
    let leftovers = stack.prefix.leftovers();
    println!("leftover files of the prefix: {}", leftovers.len());
    write_json(
        "chaos",
        &json!({
            "seconds": seconds,
            "quiet_seconds": quiet_s,
            "quiet_lost_ticks": quiet_lost,
            "quiet_lost_per_2_s": quiet_per_window,
            "ticks": ticks,
            "kills": kills.len(),
            "baseline_lost_ticks": baseline,
            "by_stage": stages,
            "kills_that_lost_more_than_2": worst,
            "restarts": restarts,
            "logger": recording,
            "leftover_files": leftovers.len(),
        }),
    );
}

/// When each lost tick was, from `start_ns` on: a camera frame whose commands did not
/// leave the radio within the deadline, or a tick in which the simulator captured
/// nothing (it was dead: the capture times of two frames with consecutive ids lie more
/// than a tick apart). Ticks are counted from the simulator's captures rather than on a
/// fixed grid, whose boundaries the captures' jitter would cross.
fn lost_ticks(truth: &[Seen], radio: &[Seen], deadline_ns: u64, start_ns: u64) -> Vec<u64> {
    let on_time: HashSet<u64> = radio
        .iter()
        .filter(|f| f.publish_time_ns.saturating_sub(f.capture_time_ns) <= deadline_ns)
        .map(|f| f.camera_frame_id)
        .collect();
    let mut captures: Vec<(u64, u64)> = truth
        .iter()
        .filter(|f| f.capture_time_ns >= start_ns)
        .map(|f| (f.camera_frame_id, f.capture_time_ns))
        .collect();
    captures.sort_unstable();
    captures.dedup_by_key(|c| c.0);
    let mut lost = Vec::new();
    for pair in captures.windows(2) {
        let ((id, at), (next_id, next_at)) = (pair[0], pair[1]);
        if !on_time.contains(&id) {
            lost.push(at);
        }
        // Frames between two seen ones that the observer missed: judged by the radio.
        let span = next_id - id;
        for missed in 1..span {
            if !on_time.contains(&(id + missed)) {
                lost.push(at + missed * deadline_ns);
            }
        }
        // Ticks with no capture at all: the simulator was down.
        let wall_ticks = (next_at - at + deadline_ns / 2) / deadline_ns;
        for empty in span..wall_ticks {
            lost.push(at + empty * deadline_ns);
        }
    }
    lost.sort_unstable();
    lost
}

/// The recording's records lost across the logger's kills, and its damage.
fn recording_check(stack: &Stack) -> serde_json::Value {
    let Some(first) = std::fs::read_dir(stack.recordings())
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "sslog"))
    else {
        return json!({ "error": "no recording" });
    };
    match logger::parts::log_set(&first).and_then(|set| Summary::of_set(&set)) {
        Ok(summary) => json!({
            "records": summary.records,
            "lost_records": summary.lost(),
            "lost_events": summary.lost_events,
            "resumes": summary.resumes,
            "damage": summary.damage,
            "parts": summary.parts,
        }),
        Err(error) => json!({ "error": format!("{error:#}") }),
    }
}
