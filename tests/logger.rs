//! The logger in real matches: what it writes reads back whole, a SIGKILL or a hot
//! restart of the logger mid-match loses no frame within the history window, and a
//! replayed log drives the tracker again; recorded data through the tracker and
//! planner libraries in lockstep gives the same outputs every time.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use bytemuck::Zeroable;
use common::{LoneStage, Observer, Stack, TEST_CONFIG, bin_dir, send_signal, supervisor};
use ipc_types::{
    CommandFrame, DebugFrame, DetectionFrame, FrameHeader, GeometryFrame, RefereeFrame, StageId,
    TaskFrame, TeamColor, WorldFrame,
};
use logger::format::{Entry, FileHeader, LogReader, LogWriter, RecordHeader};
use logger::payload::{decode, encode};
use logger::{Summary, TopicId};
use nix::sys::signal::Signal;

const START: Duration = Duration::from_secs(30);
const RESTART: Duration = Duration::from_secs(15);

/// The logs of `stack` (in its test directory, which the stack's cleanup removes).
fn logs(stack: &Stack) -> Vec<PathBuf> {
    let dir = stack.recordings();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "sslog"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

fn only_log(stack: &Stack) -> PathBuf {
    let files = logs(stack);
    assert_eq!(files.len(), 1, "one log per match: {files:?}");
    files[0].clone()
}

/// Every record of a log, with its payload.
fn records(path: &Path) -> Vec<(RecordHeader, Vec<u8>)> {
    let mut reader = LogReader::open(path).expect("open the log");
    let mut out = Vec::new();
    while let Some(entry) = reader.next_entry().expect("read the log") {
        match entry {
            Entry::Record {
                header, payload, ..
            } => out.push((header, payload.to_vec())),
            Entry::Corrupt(damage) => panic!("damage in {}: {damage}", path.display()),
        }
    }
    out
}

fn of_topic(records: &[(RecordHeader, Vec<u8>)], topic: TopicId) -> Vec<&(RecordHeader, Vec<u8>)> {
    records
        .iter()
        .filter(|(h, _)| h.topic == topic as u16)
        .collect()
}

fn assert_whole(summary: &Summary) {
    assert_eq!(summary.checksum_errors, 0, "{summary}");
    assert_eq!(summary.corrupt_bytes, 0, "{summary}");
    assert_eq!(summary.unknown_topic_records, 0, "{summary}");
}

/// Waits until the radio has sent `frames` more camera frames than it had.
fn wait_frames(observer: &mut Observer, frames: u64) {
    let from = observer.newest_id("radio").unwrap_or(0);
    observer.wait_until(&format!("{frames} more radio frames"), START, |o| {
        o.newest_id("radio").is_some_and(|id| id >= from + frames)
    });
}

/// The world frames the tracker library makes of a log's geometry and detections.
fn track(records: &[(RecordHeader, Vec<u8>)]) -> Vec<WorldFrame> {
    let field = field::FieldConfig::default().field();
    let mut tracker = tracker::Tracker::new(
        &tracker::TrackerConfig::default(),
        &field,
        &ipc_types::BallModel::default(),
    )
    .expect("tracker");
    let mut blue_on_positive_half = false;
    let mut worlds = Vec::new();
    for (header, payload) in records {
        match TopicId::from_u16(header.topic) {
            Some(TopicId::Geometry) => {
                let geometry =
                    decode::<GeometryFrame>(TopicId::Geometry, payload).expect("geometry");
                // A geometry without a ball model is declined, as live.
                let _ = tracker.set_geometry(&geometry);
            }
            Some(TopicId::Referee) => {
                let referee = decode::<RefereeFrame>(TopicId::Referee, payload).expect("referee");
                blue_on_positive_half = referee.blue_team_on_positive_half != 0;
            }
            Some(TopicId::Detections) => {
                let frame = decode::<DetectionFrame>(TopicId::Detections, payload).expect("frame");
                tracker.update(&tracker::Detections::from(frame.as_ref()));
                let mut world = WorldFrame::zeroed();
                tracker.write_world(TeamColor::Yellow, blue_on_positive_half, &mut world);
                world.header = frame.header;
                worlds.push(world);
            }
            _ => {}
        }
    }
    worlds
}

/// The commands the planner library makes of a log's tasks, each against the newest
/// world recorded before it.
fn plan(records: &[(RecordHeader, Vec<u8>)]) -> Vec<CommandFrame> {
    let config = stack::MatchConfig::default();
    let mut planner = planner::TeamPlanner::new(
        planner::PlannerConfig::default(),
        config.field.field(),
        config.robot.clone(),
    );
    let period_s = config.camera.deadline_ns() as f64 / 1e9;
    let mut world: Option<Box<WorldFrame>> = None;
    let mut commands = Vec::new();
    let mut paths: Box<DebugFrame> = bytemuck::zeroed_box();
    for (header, payload) in records {
        match TopicId::from_u16(header.topic) {
            Some(TopicId::World) => {
                world = Some(decode(TopicId::World, payload).expect("world"));
            }
            Some(TopicId::Tasks) => {
                let Some(world) = &world else { continue };
                let tasks = decode::<TaskFrame>(TopicId::Tasks, payload).expect("tasks");
                let mut out = CommandFrame::zeroed();
                bytemuck::write_zeroes(paths.as_mut());
                planner.plan(
                    world,
                    &tasks,
                    header.camera_frame_id,
                    period_s,
                    &mut out,
                    &mut paths,
                );
                commands.push(out);
            }
            _ => {}
        }
    }
    commands
}

fn logger_tool(args: &[&str]) -> std::process::Output {
    Command::new(bin_dir().join("logger"))
        .args(args)
        .output()
        .expect("run the logger tool")
}

#[test]
fn pipeline_logger_records_a_match_that_replays_in_lockstep_and_exports() {
    let config = format!("{TEST_CONFIG}\n[logger]\ncamera_every = 30\n");
    let mut stack = Stack::start_with("logrec", &config, &["--duration", "4"]);
    assert!(stack.wait(START).success());
    let path = only_log(&stack);
    let summary = Summary::of_file(&path).expect("inspect");
    assert_whole(&summary);
    assert_eq!(summary.torn_tail, None, "a clean stop leaves a clean tail");
    assert_eq!(summary.lost(), 0, "{summary}");
    for topic in [
        TopicId::Truth,
        TopicId::Detections,
        TopicId::World,
        TopicId::Referee,
        TopicId::Tasks,
        TopicId::Commands,
        TopicId::Radio,
    ] {
        let count = summary.topics.get(&topic).map_or(0, |t| t.records);
        assert!(
            count >= 150,
            "{} records of {}: {summary}",
            count,
            topic.name()
        );
    }
    assert!(summary.topics.contains_key(&TopicId::Geometry), "{summary}");
    assert!(summary.topics.contains_key(&TopicId::Stats), "{summary}");
    let all = records(&path);
    let cameras = of_topic(&all, TopicId::Camera);
    assert!(cameras.len() >= 4, "{} camera frames", cameras.len());
    assert!(cameras.iter().all(|(h, _)| h.camera_frame_id % 30 == 0));
    let detections = of_topic(&all, TopicId::Detections);
    assert!(
        detections
            .windows(2)
            .all(|w| w[1].0.sequence == w[0].0.sequence + 1),
        "every detection frame, in order"
    );

    // Lockstep: the same recorded inputs give the same outputs, twice.
    let worlds = track(&all);
    assert_eq!(worlds.len(), detections.len());
    assert!(
        worlds.iter().any(|w| w.ball.valid != 0),
        "the tracker saw the ball"
    );
    let again = track(&all);
    assert!(
        worlds
            .iter()
            .zip(&again)
            .all(|(a, b)| bytemuck::bytes_of(a) == bytemuck::bytes_of(b)),
        "the tracker's outputs differ between two replays"
    );
    let commands = plan(&all);
    assert!(commands.len() >= 150, "{} commands", commands.len());
    let again = plan(&all);
    assert!(
        commands
            .iter()
            .zip(&again)
            .all(|(a, b)| bytemuck::bytes_of(a) == bytemuck::bytes_of(b)),
        "the planner's outputs differ between two replays"
    );

    // Through the league's format and back, with the command-line tools.
    let dir = tempfile::tempdir().expect("dir");
    let league = dir.path().join("match.log.gz");
    let back = dir.path().join("back.sslog");
    let out = logger_tool(&[
        "export",
        path.to_str().expect("utf-8"),
        league.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{out:?}");
    let out = logger_tool(&[
        "import",
        league.to_str().expect("utf-8"),
        back.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{out:?}");
    let imported = Summary::of_file(&back).expect("inspect");
    assert_eq!(
        imported.topics[&TopicId::Detections].records,
        detections.len() as u64,
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(
        imported.topics[&TopicId::Referee].records,
        summary.topics[&TopicId::Referee].records
    );
    let out = logger_tool(&["inspect", "--json", back.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{out:?}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(json["checksum_errors"], 0);
    assert_eq!(json["torn_tail"], serde_json::Value::Null);
}

#[test]
fn pipeline_logger_killed_or_restarted_mid_match_loses_no_frame() {
    let mut stack = Stack::start("logkill", &[]);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the logger to be ready", START, |o| {
        !o.pids(StageId::Logger).is_empty()
    });
    wait_frames(&mut observer, 60);
    let path = only_log(&stack);

    // SIGKILL: what is on disk at once reads back whole, up to a torn tail at most.
    let old = *observer.pids(StageId::Logger).last().expect("logger");
    send_signal(old, Signal::SIGKILL);
    let snapshot = tempfile::NamedTempFile::new().expect("temp file");
    std::fs::copy(&path, snapshot.path()).expect("copy the log");
    let killed = Summary::of_file(snapshot.path()).expect("a killed logger's file reads");
    assert_whole(&killed);
    assert!(killed.records > 100, "{killed}");
    observer.wait_until("the logger to restart", RESTART, |o| {
        o.pids(StageId::Logger).len() == 2
    });
    wait_frames(&mut observer, 60);

    // A hot restart on request.
    let out = supervisor(&["restart", "logger", "--prefix", stack.prefix.as_str()]);
    assert!(out.status.success(), "{out:?}");
    observer.wait_until("the logger to restart on request", RESTART, |o| {
        o.pids(StageId::Logger).len() == 3
    });
    wait_frames(&mut observer, 60);
    drop(observer);
    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(START).success());

    assert_eq!(
        only_log(&stack),
        path,
        "a restarted logger continues the file"
    );
    let summary = Summary::of_file(&path).expect("inspect");
    assert_whole(&summary);
    assert_eq!(summary.torn_tail, None, "{summary}");
    assert_eq!(summary.resumes, 2, "{summary}");
    assert_eq!(
        summary.lost(),
        0,
        "frames lost across the restarts: {summary}"
    );
    assert_eq!(summary.lost_events, 0, "{summary}");
    let all = records(&path);
    for topic in [
        TopicId::Truth,
        TopicId::Detections,
        TopicId::World,
        TopicId::Commands,
    ] {
        let list = of_topic(&all, topic);
        let sequences: Vec<u64> = list.iter().map(|(h, _)| h.sequence).collect();
        assert!(
            sequences.windows(2).all(|w| w[1] == w[0] + 1),
            "{} frames missing or twice: {sequences:?}",
            topic.name()
        );
        assert!(
            sequences.len() >= 180,
            "{}: {}",
            topic.name(),
            sequences.len()
        );
    }
    let out = logger_tool(&["inspect", path.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("resumed the file 2 times") && text.contains("tail: clean"),
        "{text}"
    );
}

/// A log of a ball rolling along x in front of two robots, as vision would see it.
fn rolling_ball_log(path: &Path, frames: u64) {
    let file = std::fs::File::create(path).expect("create");
    let header = FileHeader::now(0);
    let mut writer = LogWriter::create(std::io::BufWriter::new(file), &header).expect("log header");
    let start = header.created_monotonic_ns;
    let mut write = |topic: TopicId, frame: &[u8], h: &FrameHeader| {
        writer
            .write(
                &RecordHeader::of(topic as u16, h, h.publish_time_ns),
                encode(topic, frame),
            )
            .expect("write");
    };
    let mut geometry = GeometryFrame::zeroed();
    geometry.field = field::FieldConfig::default().field().size;
    geometry.ball_model = ipc_types::BallModel::default();
    geometry.header.publish_time_ns = start;
    write(
        TopicId::Geometry,
        bytemuck::bytes_of(&geometry),
        &geometry.header,
    );
    let mut referee = RefereeFrame::zeroed();
    referee.command = 2;
    referee.next_command = ipc_types::NO_COMMAND;
    referee.yellow.max_allowed_bots = 6;
    referee.blue.max_allowed_bots = 6;
    referee.header.publish_time_ns = start + 1;
    write(
        TopicId::Referee,
        bytemuck::bytes_of(&referee),
        &referee.header,
    );
    for n in 0..frames {
        let mut frame = DetectionFrame::zeroed();
        let t = start + 10_000_000 + n * 16_666_667;
        frame.header = FrameHeader {
            sequence: n,
            camera_frame_id: 1_000 + n,
            capture_time_ns: t,
            publish_time_ns: t + 2_000_000,
        };
        frame.ball_count = 1;
        frame.balls[0].position = [-1.0 + n as f32 * 0.01, 0.2];
        frame.balls[0].confidence = 1.0;
        frame.yellow_count = 1;
        frame.yellow[0].id = 1;
        frame.yellow[0].position = [-2.0, 0.0];
        frame.yellow[0].confidence = 1.0;
        frame.blue_count = 1;
        frame.blue[0].id = 2;
        frame.blue[0].position = [2.0, 0.0];
        frame.blue[0].confidence = 1.0;
        write(
            TopicId::Detections,
            bytemuck::bytes_of(&frame),
            &frame.header,
        );
    }
}

#[test]
fn pipeline_replay_into_a_prefix_drives_the_tracker() {
    let dir = tempfile::tempdir().expect("dir");
    let path = dir.path().join("rolling.sslog");
    rolling_ball_log(&path, 90);
    let tracker = LoneStage::start("tracker", "replay", "");
    let mut observer = Observer::new(&tracker.prefix);
    observer.wait_until("the tracker to be ready", START, |o| {
        !o.pids(StageId::Tracker).is_empty()
    });
    // The observer drains while the replay runs: what a subscriber did not take before
    // the replay's publisher leaves is gone with it.
    let replay = Command::new(bin_dir().join("supervisor"))
        .args(["replay", path.to_str().expect("utf-8"), "--prefix"])
        .arg(tracker.prefix.as_str())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start the replay");
    observer.wait_until(
        "the tracker's world from every replayed frame",
        START,
        |o| o.seen("world").len() >= 90,
    );
    let out = replay.wait_with_output().expect("replay");
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("replayed 92 frames"), "{text}");
    // Recorded speed: 90 frames at 60 Hz take about 1.5 s.
    assert!(text.contains("in 1.") || text.contains("in 2."), "{text}");
    assert_eq!(observer.seen("detections").len(), 90);
    let ids: Vec<u64> = observer
        .seen("world")
        .iter()
        .map(|s| s.camera_frame_id)
        .collect();
    assert_eq!(ids, (1_000..1_090).collect::<Vec<u64>>());

    // As fast as possible, then errors that name what is wrong.
    let out = supervisor(&[
        "replay",
        path.to_str().expect("utf-8"),
        "--speed",
        "fast",
        "--topics",
        "geometry,detections",
        "--prefix",
        tracker.prefix.as_str(),
    ]);
    assert!(out.status.success(), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("replayed 91 frames"));
    let out = supervisor(&["replay", path.to_str().expect("utf-8"), "--topics", "wrld"]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("unknown topic \"wrld\""),
        "{out:?}"
    );
    let league = dir.path().join("league.log");
    std::fs::write(&league, [&b"SSL_LOG_FILE\0\0\0\x01"[..], &[0; 64]].concat()).expect("write");
    let out = supervisor(&[
        "replay",
        league.to_str().expect("utf-8"),
        "--prefix",
        tracker.prefix.as_str(),
    ]);
    assert!(!out.status.success());
    let error = String::from_utf8_lossy(&out.stderr);
    assert!(
        error.contains("SSLSTLOG") && error.contains("logger import"),
        "{error}"
    );
}

#[test]
fn replay_refuses_command_topics_unless_asked_and_logs_of_another_layout() {
    let dir = tempfile::tempdir().expect("dir");
    let path = dir.path().join("rolling.sslog");
    rolling_ball_log(&path, 3);
    let prefix = common::unique_prefix("replay-refused");
    let replay = |extra: &[&str]| {
        let mut args = vec![
            "replay",
            path.to_str().expect("utf-8"),
            "--prefix",
            prefix.as_str(),
        ];
        args.extend_from_slice(extra);
        supervisor(&args)
    };
    for topics in ["commands", "detections,radio", "all"] {
        let out = replay(&["--topics", topics]);
        assert!(!out.status.success(), "{topics}: {out:?}");
        let error = String::from_utf8_lossy(&out.stderr);
        assert!(error.contains("--drive-robots"), "{topics}: {error}");
    }
    // Another build's frames: refused before anything is published.
    let mut bytes = std::fs::read(&path).expect("read");
    let mut header = FileHeader::parse(&bytes).expect("header");
    header.layout_version = ipc_types::LAYOUT_VERSION + 1;
    bytes[..logger::format::FILE_HEADER_LEN].copy_from_slice(&header.to_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let out = replay(&["--speed", "fast"]);
    assert!(!out.status.success(), "{out:?}");
    let error = String::from_utf8_lossy(&out.stderr);
    assert!(
        error.contains(&format!(
            "layout version {}, this build's have version {}",
            ipc_types::LAYOUT_VERSION + 1,
            ipc_types::LAYOUT_VERSION
        )),
        "{error}"
    );
    assert!(prefix.leftovers().is_empty(), "{:?}", prefix.leftovers());
}
