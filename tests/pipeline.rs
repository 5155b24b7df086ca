//! The whole pipeline as users run it: the supervisor and every stage as real
//! processes on real shared memory. These tests run one at a time (nextest group
//! `pipeline`); they wait on the stack's own frames, never on fixed sleeps, and check
//! behaviour, not timings.

mod common;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use common::{Observer, Stack, alive, all_stages, output_topic, send_signal, supervisor};
use ipc_types::StageId;
use nix::sys::signal::Signal;

/// Long enough for the stack to start on a loaded two-core machine.
const START: Duration = Duration::from_secs(30);
/// Long enough for a restart, including backoff.
const RESTART: Duration = Duration::from_secs(20);

/// Waits until frames reach the radio and every stage has sent stats.
fn wait_for_flow(observer: &mut Observer) {
    observer.wait_until(
        "frames at the radio and stats from every stage",
        START,
        |o| o.seen("radio").len() >= 10 && all_stages().iter().all(|&s| !o.pids(s).is_empty()),
    );
}

#[test]
fn pipeline_match_flows_through_every_stage() {
    let mut stack = Stack::start("flow", &["--duration", "3"]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);
    observer.wait_until("60 frames at the radio", START, |o| {
        o.seen("radio").len() >= 60
    });

    for stage in all_stages() {
        let pids = observer.pids(stage);
        assert_eq!(pids.len(), 1, "{stage} ran as {pids:?}");
        assert!(alive(pids[0]), "{stage} is not running");
    }

    let second = supervisor(&["match", "--headless", "--prefix", stack.prefix.as_str()]);
    assert!(!second.status.success());
    let error = String::from_utf8_lossy(&second.stderr);
    assert!(error.contains("already running"), "{error}");

    // Every topic carries the camera frame id and capture time of the frame it derives
    // from, and each publisher numbers its frames.
    let captured: HashMap<u64, u64> = observer
        .seen("truth")
        .iter()
        .map(|s| (s.camera_frame_id, s.capture_time_ns))
        .collect();
    for topic in ["detections", "world", "tasks", "commands", "radio"] {
        let seen = observer.seen(topic);
        assert!(seen.len() >= 30, "{topic}: {} frames", seen.len());
        let mut matched = 0;
        for frame in seen {
            if let Some(&capture) = captured.get(&frame.camera_frame_id) {
                assert_eq!(frame.capture_time_ns, capture, "{topic} {frame:?}");
                matched += 1;
            }
        }
        assert!(
            matched * 2 >= seen.len(),
            "{topic}: {matched} of {} matched",
            seen.len()
        );
        for pair in seen.windows(2) {
            assert!(pair[1].sequence > pair[0].sequence, "{topic}: {pair:?}");
            assert!(
                pair[1].camera_frame_id > pair[0].camera_frame_id,
                "{topic}: {pair:?}"
            );
        }
    }
    drop(observer);

    assert!(stack.wait(START).success());
    let report = stack.report();
    let frames = report["frames"].as_u64().expect("frames");
    assert!(frames >= 60, "{report}");
    assert!((report["deadline_ms"].as_f64().expect("deadline") - 16.667).abs() < 1e-3);
    assert!(report["deadline_misses"].as_u64().is_some());
    assert!(report["duration_s"].as_f64().expect("duration") >= 3.0);
    let end_to_end = &report["end_to_end_ns"];
    for key in ["count", "p50", "p90", "p99", "p999", "max"] {
        assert!(end_to_end[key].as_u64().is_some(), "end_to_end_ns.{key}");
    }
    assert!(end_to_end["count"].as_u64() > Some(0));
    for stage in all_stages() {
        let entry = &report["stages"][stage.name()];
        assert!(entry["pid"].as_u64() > Some(0), "{stage}: {entry}");
        assert_eq!(entry["restarts"].as_u64(), Some(0), "{stage}");
        assert!(entry["frames_in"].as_u64() > Some(0), "{stage}: {entry}");
        for key in ["frames_out", "skipped"] {
            assert!(entry[key].as_u64().is_some(), "{stage}.{key}");
        }
        for histogram in ["processing_ns", "age_ns"] {
            for key in ["count", "p50", "p90", "p99", "p999", "max"] {
                assert!(
                    entry[histogram][key].as_u64().is_some(),
                    "{stage}.{histogram}.{key}"
                );
            }
        }
    }
    assert!(report["score"]["blue"].as_u64().is_some());
    assert!(report["score"]["yellow"].as_u64().is_some());
}

#[test]
fn pipeline_hot_restart_of_every_stage() {
    let mut stack = Stack::start("restart", &[]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);

    for stage in all_stages() {
        let before: HashMap<StageId, usize> = all_stages()
            .into_iter()
            .map(|s| (s, observer.pids(s).len()))
            .collect();
        let old = *observer.pids(stage).last().expect("stage ready");
        let radio_before = observer.newest_id("radio").expect("radio frames");
        send_signal(old, Signal::SIGKILL);

        observer.wait_until(&format!("{stage} to restart"), RESTART, |o| {
            o.pids(stage).len() == before[&stage] + 1
        });
        let new = *observer.pids(stage).last().expect("restarted");
        assert_ne!(new, old);
        match output_topic(stage) {
            Some(topic) => {
                let published_before = observer.newest_id(topic).unwrap_or(0);
                observer.wait_until(&format!("{stage} to publish again"), RESTART, |o| {
                    o.newest_id(topic) > Some(published_before)
                });
            }
            None => observer.wait_until(&format!("{stage} to take frames again"), RESTART, |o| {
                o.stats[&stage]
                    .iter()
                    .any(|h| h.pid == new && h.frames_in > 0)
            }),
        }
        observer.wait_until(
            &format!("the radio to resume after {stage}"),
            RESTART,
            |o| o.newest_id("radio") > Some(radio_before),
        );
        for other in all_stages().into_iter().filter(|&s| s != stage) {
            assert_eq!(
                observer.pids(other).len(),
                before[&other],
                "{other} restarted when {stage} was killed"
            );
        }
    }

    // The restarted simulator went on from the next camera frame id.
    let truth = observer.seen("truth");
    let resumed = truth
        .windows(2)
        .position(|pair| pair[1].sequence < pair[0].sequence)
        .map(|last_of_first| last_of_first + 1)
        .expect("frames of both simulator processes");
    assert_eq!(
        truth[resumed].camera_frame_id,
        truth[resumed - 1].camera_frame_id + 1,
        "camera frame ids jump across the simulator restart"
    );
    for pair in truth.windows(2) {
        assert!(
            pair[1].camera_frame_id > pair[0].camera_frame_id,
            "{pair:?}"
        );
    }

    // One stage killed again and again: no stale resources, the supervisor carries on.
    for _ in 0..3 {
        let count = observer.pids(StageId::Vision).len();
        let old = *observer.pids(StageId::Vision).last().expect("vision");
        send_signal(old, Signal::SIGKILL);
        observer.wait_until("vision to restart", RESTART, |o| {
            o.pids(StageId::Vision).len() == count + 1
        });
    }
    assert_eq!(stack.prefix.dead_node_count().expect("node list"), 0);
    let status = stack.status();
    for stage in all_stages() {
        assert_eq!(
            status["stages"][stage.name()]["state"],
            "running",
            "{status}"
        );
    }
    assert_eq!(status["stages"]["vision"]["restarts"], 4, "{status}");

    // `supervisor restart STAGE` from another terminal.
    let planner = observer.pids(StageId::Planner).len();
    let output = supervisor(&["restart", "planner", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    observer.wait_until("the planner to restart on request", RESTART, |o| {
        o.pids(StageId::Planner).len() == planner + 1
    });
    assert_eq!(observer.pids(StageId::Vision).len(), 5);
    drop(observer);

    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(START).success());
    let report = stack.report();
    assert_eq!(report["stages"]["vision"]["restarts"], 4, "{report}");
    assert_eq!(report["stages"]["planner"]["restarts"], 2, "{report}");
    assert_eq!(report["stages"]["sim"]["restarts"], 1, "{report}");
    assert!(stack.prefix.leftovers().is_empty());
}

/// Waits until the supervisor reports `pid` as `stage`'s process.
fn wait_promoted(stack: &Stack, stage: StageId, pid: u32) {
    let deadline = Instant::now() + RESTART;
    while stack.status()["stages"][stage.name()]["pid"].as_u64() != Some(u64::from(pid)) {
        assert!(Instant::now() < deadline, "{stage} {pid} was not promoted");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A directory of links to the stage binaries, for a test that replaces one.
fn linked_bin_dir() -> tempfile::TempDir {
    let bins = tempfile::tempdir().expect("temporary bin dir");
    for stage in all_stages().iter().map(|s| s.name()).chain(["supervisor"]) {
        std::os::unix::fs::symlink(common::bin_dir().join(stage), bins.path().join(stage))
            .expect("link binary");
    }
    bins
}

/// Waits until `pid` is gone.
fn wait_gone(pid: u32, what: &str) {
    let deadline = Instant::now() + RESTART;
    while alive(pid) {
        assert!(Instant::now() < deadline, "{what} {pid} still runs");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn pipeline_a_killed_stage_is_replaced_by_its_standby_and_a_requested_restart_is_fresh() {
    let bins = linked_bin_dir();
    let bin_dir = bins.path().to_str().expect("utf-8 path");
    // Five restarts in a few seconds, none of them a crash loop.
    let config =
        common::TEST_CONFIG.replace("[supervisor]\n", "[supervisor]\ncrash_loop_restarts = 20\n");
    let mut stack = Stack::start_with("standby", &config, &["--bin-dir", bin_dir]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);

    // Deaths: the standby that was waiting takes over, and a new one is started. Each
    // takes the frame in flight from its predecessor, and no more: every camera frame
    // reaches the world once.
    let mut standby = stack.waiting_standby(StageId::Tracker, RESTART);
    for deaths in 1..=3 {
        let old = *observer.pids(StageId::Tracker).last().expect("tracker");
        // The last standby is slow to wake (a busy machine): the supervisor has long
        // promoted it and removed what the dead one left when it takes over.
        let slow = deaths == 3;
        if slow {
            send_signal(standby, Signal::SIGSTOP);
        }
        send_signal(old, Signal::SIGKILL);
        if slow {
            wait_promoted(&stack, StageId::Tracker, standby);
            send_signal(standby, Signal::SIGCONT);
        }
        observer.wait_until("the tracker to be replaced", RESTART, |o| {
            o.pids(StageId::Tracker).len() == deaths + 1
        });
        assert_eq!(observer.pids(StageId::Tracker)[deaths], standby);
        let published = observer.newest_id("world").unwrap_or(0);
        observer.wait_until("the promoted tracker to publish", RESTART, |o| {
            o.newest_id("world") > Some(published)
        });
        let next = stack.waiting_standby(StageId::Tracker, RESTART);
        assert_ne!(next, standby);
        standby = next;
    }
    let ids: Vec<u64> = observer
        .seen("world")
        .iter()
        .map(|w| w.camera_frame_id)
        .collect();
    let again: Vec<&[u64]> = ids.windows(2).filter(|pair| pair[1] <= pair[0]).collect();
    assert!(
        again.is_empty(),
        "camera frames reached the world twice: {again:?}"
    );
    let next = standby;

    // A requested restart (new code or configuration): a fresh process, not the
    // standby, and the standby is replaced too.
    let output = supervisor(&["restart", "tracker", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    observer.wait_until("the tracker to restart on request", RESTART, |o| {
        o.pids(StageId::Tracker).len() == 5
    });
    assert_ne!(observer.pids(StageId::Tracker)[4], next);
    wait_gone(next, "the old standby");
    let fresh = stack.waiting_standby(StageId::Tracker, RESTART);

    // A rebuilt binary: the standby runs the old one, so a death gets a fresh process.
    let tracker = bins.path().join("tracker");
    std::fs::remove_file(&tracker).expect("unlink tracker");
    std::fs::copy(common::bin_dir().join("tracker"), &tracker).expect("a new tracker binary");
    let old = *observer.pids(StageId::Tracker).last().expect("tracker");
    send_signal(old, Signal::SIGKILL);
    observer.wait_until("the tracker to start from its new binary", RESTART, |o| {
        o.pids(StageId::Tracker).len() == 6
    });
    assert_ne!(observer.pids(StageId::Tracker)[5], fresh);
    wait_gone(fresh, "the standby of the old binary");
    let rebuilt = stack.waiting_standby(StageId::Tracker, RESTART);
    drop(observer);

    // No standby outlives the match.
    let standbys: Vec<u32> = all_stages()
        .into_iter()
        .map(|stage| stack.waiting_standby(stage, RESTART))
        .chain([rebuilt])
        .collect();
    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(START).success());
    for pid in standbys {
        assert!(!alive(pid), "standby {pid} outlived its supervisor");
    }
    assert!(stack.prefix.leftovers().is_empty());
    assert_eq!(stack.report()["stages"]["tracker"]["restarts"], 5);
}

#[test]
fn pipeline_a_requested_simulator_restart_resumes_the_game() {
    // A simulator stopped cleanly (`supervisor restart sim`) takes its shared memory
    // with it; the next one must still resume from its last truth and referee state.
    let stack = Stack::start("simresume", &[]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);
    observer.wait_until("60 truth frames", START, |o| o.seen("truth").len() >= 60);
    let output = supervisor(&["restart", "sim", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    observer.wait_until("the simulator to restart and publish", RESTART, |o| {
        o.pids(StageId::Sim).len() == 2
            && o.seen("truth")
                .windows(2)
                .any(|pair| pair[1].sequence < pair[0].sequence)
    });
    let truth = observer.seen("truth");
    let first_of_second = truth
        .windows(2)
        .position(|pair| pair[1].sequence < pair[0].sequence)
        .expect("frames of both simulator processes")
        + 1;
    assert!(
        truth[first_of_second].camera_frame_id > truth[first_of_second - 1].camera_frame_id,
        "the game started anew: camera frame {} after {}",
        truth[first_of_second].camera_frame_id,
        truth[first_of_second - 1].camera_frame_id
    );
}

#[test]
fn pipeline_silent_stage_is_killed_and_restarted() {
    let _stack = Stack::start("silent", &[]);
    let mut observer = Observer::new(&_stack.prefix);
    wait_for_flow(&mut observer);
    let tracker = observer.pids(StageId::Tracker)[0];
    send_signal(tracker, Signal::SIGSTOP);
    observer.wait_until("the silent tracker to be replaced", RESTART, |o| {
        o.pids(StageId::Tracker).len() == 2
    });
    assert!(!alive(tracker), "the silent tracker still runs");
    let radio = observer.newest_id("radio");
    observer.wait_until("the radio to resume", RESTART, |o| {
        o.newest_id("radio") > radio
    });
    // Stages starved while the tracker was silent kept their heartbeat: not restarted.
    for stage in [
        StageId::Strategy,
        StageId::Planner,
        StageId::Radio,
        StageId::Sim,
    ] {
        assert_eq!(observer.pids(stage).len(), 1, "{stage} was restarted");
    }
}

#[test]
fn pipeline_crash_loop_is_reported_and_recovers() {
    let bins = linked_bin_dir();
    let bin_dir = bins.path().to_str().expect("utf-8 path");
    let stack = Stack::start("crashloop", &["--bin-dir", bin_dir]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);

    let vision = bins.path().join("vision");
    std::fs::remove_file(&vision).expect("unlink vision");
    std::fs::write(&vision, "#!/bin/sh\nexit 3\n").expect("broken vision");
    std::fs::set_permissions(&vision, std::os::unix::fs::PermissionsExt::from_mode(0o755))
        .expect("make it executable");
    send_signal(observer.pids(StageId::Vision)[0], Signal::SIGKILL);

    let deadline = Instant::now() + RESTART;
    let status = loop {
        let status = stack.status();
        if status["stages"]["vision"]["state"] == "crash-loop" {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "no crash loop reported: {status}"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(
        status["stages"]["vision"]["restarts"].as_u64() >= Some(4),
        "{status}"
    );
    assert_eq!(status["stages"]["sim"]["state"], "running", "{status}");

    std::fs::remove_file(&vision).expect("unlink broken vision");
    std::os::unix::fs::symlink(common::bin_dir().join("vision"), &vision).expect("relink");
    observer.wait_until("vision to recover", Duration::from_secs(30), |o| {
        o.pids(StageId::Vision).len() == 2
    });
    let radio = observer.newest_id("radio");
    observer.wait_until("the radio to resume", RESTART, |o| {
        o.newest_id("radio") > radio
    });
}

fn stop_with(signal: Signal, name: &str) {
    let mut stack = Stack::start(name, &[]);
    let mut observer = Observer::new(&stack.prefix);
    wait_for_flow(&mut observer);
    let pids: Vec<u32> = all_stages()
        .into_iter()
        .map(|stage| observer.pids(stage)[0])
        .collect();
    drop(observer);

    stack.signal(signal);
    assert!(stack.wait(START).success());
    for pid in pids {
        assert!(!alive(pid), "stage {pid} outlived its supervisor");
    }
    let leftovers = stack.prefix.leftovers();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
    let shm = stack.prefix.shm_files();
    assert!(
        shm.iter()
            .all(|path| path.to_string_lossy().ends_with("global_mgmt")),
        "{shm:?}"
    );
    stack.report();
}

#[test]
fn pipeline_sigterm_stops_every_stage_and_removes_the_prefix() {
    stop_with(Signal::SIGTERM, "sigterm");
}

#[test]
fn pipeline_ctrl_c_stops_every_stage_and_removes_the_prefix() {
    stop_with(Signal::SIGINT, "sigint");
}

#[test]
fn pipeline_network_vision_and_referee_from_the_simulators_protocol_mode() {
    // The simulator sends ssl-vision and game-controller packets on loopback; the
    // tracker takes them instead of our camera and vision stage.
    let port = common::own_ports(2);
    let config = format!(
        "{}\n[sim.league]\nvision_port = {port}\nreferee_port = {}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\n\n\
         [tracker.network]\nvision_port = {port}\nreferee_port = {}\n",
        common::TEST_CONFIG,
        port + 1,
        port + 2,
        port + 3,
        port + 4,
        port + 1,
    );
    let mut stack = Stack::start_with(
        "netvision",
        &config,
        &[
            "--vision",
            "network",
            "--referee",
            "network",
            "--duration",
            "3",
        ],
    );
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("world frames from network vision", START, |o| {
        o.seen("world").len() >= 30 && o.seen("radio").len() >= 30
    });
    assert!(observer.pids(StageId::Vision).is_empty(), "vision ran");
    drop(observer);
    assert!(stack.wait(START).success());
    let report = stack.report();
    assert_eq!(report["stages"]["vision"]["pid"], 0, "{report}");
    assert!(
        report["end_to_end_ns"]["count"].as_u64() > Some(30),
        "{report}"
    );
    assert!(report["frames"].as_u64() > Some(60), "{report}");
}

#[test]
fn pipeline_network_inputs_as_other_producers_send_them_lose_no_frame() {
    // The simulator's league mode with every producer's quirk: orientations in
    // [0, 2π), no ball models, two overlapping cameras, a sender clock an hour ahead,
    // geometry every 5 s. The tracker takes every frame: nothing valid is rejected.
    let port = common::own_ports(4);
    let config = format!(
        "{}\n[sim.league]\nvision_port = {port}\nreferee_port = {}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\ngeometry_every = 300\n\n\
         [sim.league.quirks]\norientation_zero_to_two_pi = true\nno_ball_models = true\nsplit_cameras = true\nclock_offset_s = 3600.25\n\n\
         [tracker.network]\nvision_port = {port}\nreferee_port = {}\n",
        common::TEST_CONFIG,
        port + 1,
        port + 2,
        port + 3,
        port + 4,
        port + 1,
    );
    let mut stack = Stack::start_with(
        "quirks",
        &config,
        &[
            "--vision",
            "network",
            "--referee",
            "network",
            "--duration",
            "3",
        ],
    );
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("world frames from quirky network vision", START, |o| {
        o.seen("world").len() >= 60 && o.seen("radio").len() >= 30
    });
    drop(observer);
    assert!(stack.wait(START).success());
    let report = stack.report();
    let tracker = &report["stages"]["tracker"];
    assert_eq!(tracker["rejected"], 0, "{report}");
    // Two camera frames a camera period: the tracker handled both of each.
    let frames = report["frames"].as_u64().unwrap_or(0);
    assert!(frames > 120, "{report}");
    assert!(
        tracker["frames_in"].as_u64().unwrap_or(0) > frames * 3 / 2,
        "{report}"
    );
}

#[test]
fn pipeline_a_match_plays_from_tracked_vision() {
    // The simulator sends TrackerWrapperPackets as a tracker would; the tracker stage
    // takes the world from them (no camera, no vision stage, no filtering).
    let port = common::own_ports(5);
    let config = format!(
        "{}\n[sim.league]\nvision_port = {port}\nreferee_port = {}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\ntracked_port = {}\n\n\
         [tracker.network]\ntracked_port = {}\n",
        common::TEST_CONFIG,
        port + 1,
        port + 2,
        port + 3,
        port + 4,
        port + 5,
        port + 5,
    );
    let mut stack = Stack::start_with(
        "tracked",
        &config,
        &["--vision", "tracked", "--duration", "3"],
    );
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("world frames from tracked vision", START, |o| {
        o.seen("world").len() >= 60 && o.seen("radio").len() >= 30
    });
    assert!(observer.pids(StageId::Vision).is_empty(), "vision ran");
    drop(observer);
    assert!(stack.wait(START).success());
    let report = stack.report();
    assert_eq!(report["stages"]["vision"]["pid"], 0, "{report}");
    assert_eq!(report["stages"]["tracker"]["rejected"], 0, "{report}");
    assert!(
        report["end_to_end_ns"]["count"].as_u64() > Some(60),
        "{report}"
    );
}
