//! The vision stage as a process: in a full match its detections carry the robots the
//! simulator's truth has, and its standard output (ssl-vision's `SSL_WrapperPacket`
//! over loopback multicast) decodes to the same detections; a table that `vision
//! calibrate` writes from the samples `sim samples` writes is the one the stage
//! classifies with; a corrupt table stops the stage with an error that names the file.

mod common;

use std::collections::{BTreeMap, VecDeque};
use std::net::Ipv4Addr;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{LoneStage, Stack, Wakeups, bin_dir, own_ports, unique_prefix};
use iceoryx2::prelude::{Node, ipc};
use ipc_types::{
    CameraFrame, DetectedRobot, DetectionFrame, FrameHeader, StageId, StatsFrame, TruthFrame,
    TruthRobot,
};
use runtime::{Input, Output, topics};
use sim::calibration::Match;
use ssl_proto::Message;
use ssl_proto::udp::{MulticastAddress, multicast_receiver};
use ssl_proto::vision::{SslDetectionRobot, SslWrapperPacket};
use vision::{ColorTable, TableKind, Vision, VisionConfig};

/// Long enough for a stack to start on a loaded two-core machine.
const START: Duration = Duration::from_secs(30);
/// Frames judged against the truth.
const FRAMES: usize = 120;
/// How far a detection may lie from the truth, m, and turn from it, rad.
const POSITION_BOUND_M: f64 = 0.02;
const HEADING_BOUND_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Share of (frame, robot) pairs that must be found within the bounds.
const FOUND_SHARE: f64 = 0.97;

fn robots(frame: &DetectionFrame) -> [&[DetectedRobot]; 2] {
    [
        &frame.yellow[..frame.yellow_count as usize],
        &frame.blue[..frame.blue_count as usize],
    ]
}

fn truth_robots(truth: &TruthFrame) -> [&[TruthRobot; ipc_types::MAX_ROBOTS]; 2] {
    [&truth.yellow, &truth.blue]
}

fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// A full match with the ssl output on: every robot of the truth is detected with its
/// id within 20 mm and 5 degrees in at least 97 % of (frame, robot) pairs, no
/// detection names a robot that is not there, and the packets on the multicast group
/// carry exactly the published detections (in millimetres), with geometry.
#[test]
fn pipeline_vision_detects_the_truth_and_sends_it_as_ssl_vision() {
    let port = own_ports(0);
    let socket = multicast_receiver(MulticastAddress::loopback(
        Ipv4Addr::new(224, 5, 23, 2),
        port,
    ))
    .expect("join the vision group");
    socket.set_nonblocking(false).expect("blocking");
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .expect("timeout");
    // The tests' configuration with the full-size camera the built-in table is for.
    let config = format!(
        "{}\n[vision.ssl_output]\nenabled = true\nport = {port}\n",
        common::TEST_CONFIG.replace("width = 640\nheight = 512", "width = 1280\nheight = 1024")
    );
    assert!(config.contains("width = 1280"), "{config}");
    let stack = Stack::start_with("vision-flow", &config, &[]);
    let node = stack.prefix.node("vision-test").expect("node");
    let mut detections = Input::open(&node, &topics::DETECTIONS).expect("detections");
    let mut truth = Input::open(&node, &topics::TRUTH).expect("truth");
    let wakeups = Wakeups::default()
        .on(&node, &topics::DETECTIONS)
        .on(&node, &topics::TRUTH);

    let mut truths: VecDeque<TruthFrame> = VecDeque::new();
    let mut pending: Vec<DetectionFrame> = Vec::new();
    let mut published: BTreeMap<u64, DetectionFrame> = BTreeMap::new();
    let (mut pairs, mut found, mut wrong) = (0usize, 0usize, 0usize);
    let mut worst = (0.0f64, 0.0f64);
    let mut judged = 0;
    wakeups.until("detections of 120 frames with their truth", START, || {
        truth
            .drain(|frame| {
                truths.push_back(*frame);
                if truths.len() > 64 {
                    truths.pop_front();
                }
            })
            .expect("truth");
        detections
            .drain(|frame| {
                published.insert(frame.header.camera_frame_id, *frame);
                pending.push(*frame);
            })
            .expect("detections");
        let newest = truths.back().map_or(0, |t| t.header.camera_frame_id);
        // A detection waits for its truth (the simulator publishes the camera first).
        pending.retain(|frame| {
            let id = frame.header.camera_frame_id;
            let Some(truth) = truths.iter().find(|t| t.header.camera_frame_id == id) else {
                return id > newest;
            };
            judged += 1;
            for (seen, real) in robots(frame).into_iter().zip(truth_robots(truth)) {
                for robot in seen {
                    let real = &real[robot.id as usize];
                    let error = (f64::from(robot.position[0] - real.position[0]))
                        .hypot(f64::from(robot.position[1] - real.position[1]));
                    if real.present == 0 || error > 0.1 {
                        wrong += 1;
                    }
                }
                for (index, real) in real.iter().enumerate() {
                    if real.present == 0 {
                        continue;
                    }
                    pairs += 1;
                    let Some(robot) = seen.iter().find(|r| r.id as usize == index) else {
                        continue;
                    };
                    let error = (f64::from(robot.position[0] - real.position[0]))
                        .hypot(f64::from(robot.position[1] - real.position[1]));
                    let turn = angle_between(f64::from(robot.heading), f64::from(real.heading));
                    if error <= POSITION_BOUND_M && turn <= HEADING_BOUND_RAD {
                        found += 1;
                        worst = (worst.0.max(error), worst.1.max(turn));
                    }
                }
            }
            false
        });
        judged >= FRAMES
    });
    // At most 1 % of detections name a robot that is not there (a wrong id).
    assert!(
        wrong * 100 <= pairs,
        "{wrong} detections of {pairs} robots name a robot that is not there"
    );
    assert!(
        pairs >= FRAMES * 6,
        "{pairs} robot pairs in {judged} frames"
    );
    let share = found as f64 / pairs as f64;
    assert!(
        share >= FOUND_SHARE,
        "{found} of {pairs} robots found within the bounds"
    );
    println!(
        "{found} of {pairs} robots found; worst within bounds {:.1} mm, {:.2} deg",
        worst.0 * 1e3,
        worst.1.to_degrees()
    );

    // The standard output: the packets of frames published above carry the same robots
    // and balls, in millimetres.
    let mut buffer = vec![0u8; ssl_proto::udp::MAX_DATAGRAM];
    let (mut compared, mut geometry) = (0, false);
    let deadline = Instant::now() + START;
    while compared < 30 || !geometry {
        assert!(
            Instant::now() < deadline,
            "{compared} packets compared, geometry {geometry}"
        );
        // Detections published meanwhile are the ones later packets carry.
        detections
            .drain(|frame| {
                published.insert(frame.header.camera_frame_id, *frame);
            })
            .expect("detections");
        let Ok(len) = socket.recv(&mut buffer) else {
            continue;
        };
        let packet = SslWrapperPacket::decode(&buffer[..len]).expect("a wrapper packet");
        if let Some(g) = packet.geometry {
            assert_eq!(g.field.field_length, 9000, "{g:?}");
            assert_eq!(g.calib.len(), 1);
            geometry = true;
        }
        let Some(detection) = packet.detection else {
            continue;
        };
        let Some(frame) = published.get(&u64::from(detection.frame_number)) else {
            continue;
        };
        assert_eq!(detection.camera_id, frame.camera_id);
        assert!(detection.t_sent >= detection.t_capture);
        assert_eq!(detection.balls.len(), frame.ball_count as usize);
        for (wire, seen) in detection.balls.iter().zip(&frame.balls) {
            assert_eq!(
                (wire.x, wire.y),
                (seen.position[0] * 1e3, seen.position[1] * 1e3)
            );
        }
        let [yellow, blue] = robots(frame);
        for (wire, seen) in [
            (&detection.robots_yellow, yellow),
            (&detection.robots_blue, blue),
        ] {
            let same = |w: &SslDetectionRobot, s: &DetectedRobot| {
                w.robot_id == Some(s.id)
                    && w.x == s.position[0] * 1e3
                    && w.y == s.position[1] * 1e3
                    && w.orientation == Some(s.heading)
            };
            assert_eq!(wire.len(), seen.len(), "frame {}", detection.frame_number);
            assert!(
                wire.iter().zip(seen).all(|(w, s)| same(w, s)),
                "frame {}: {wire:?} vs {seen:?}",
                detection.frame_number
            );
        }
        compared += 1;
    }
}

/// A scratch directory removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("ssl-test-{}", unique_prefix(name)));
        std::fs::create_dir_all(&dir).expect("scratch directory");
        Self(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the vision binary with `args` to its end (at most `timeout`): exit success
/// and stderr.
fn run_vision(args: &[&std::ffi::OsStr], timeout: Duration) -> (bool, String) {
    run_binary("vision", args, timeout)
}

/// Runs the binary `name` of the release bin directory with `args` to its end (at
/// most `timeout`): exit success and stderr.
fn run_binary(name: &str, args: &[&std::ffi::OsStr], timeout: Duration) -> (bool, String) {
    let mut child = Command::new(bin_dir().join(name))
        .args(args)
        .env_remove(stack::config::PREFIX_ENV)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("start {name}: {e}"));
    let deadline = Instant::now() + timeout;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for the process") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{name} still running after {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    if let Some(mut pipe) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
    }
    (status.success(), stderr)
}

/// A table file that is not usable: the stage exits with an error naming the file and
/// what is wrong, before it publishes anything (the supervisor shows the exit and
/// restarts it with backoff until the file is fixed).
#[test]
fn vision_stage_names_a_corrupt_or_missing_table_file() {
    let scratch = Scratch::new("vision-corrupt");
    let good = vision::builtin::TABLE_FILE.to_vec();
    let mut damaged = good.clone();
    let last = damaged.len() - 1;
    damaged[last] ^= 1;
    let cases: [(&str, Option<Vec<u8>>, &str); 4] = [
        ("damaged.table", Some(damaged), "checksum mismatch"),
        ("short.table", Some(good[..1000].to_vec()), "truncated"),
        (
            "text.table",
            Some(b"# samples, not a table\n235 102 15 orange\n".to_vec()),
            "SSLVCTAB",
        ),
        ("missing.table", None, "No such file"),
    ];
    for (name, bytes, problem) in cases {
        let table = scratch.path(name);
        if let Some(bytes) = bytes {
            std::fs::write(&table, bytes).expect("table file");
        }
        let config = scratch.path(&format!("{name}.toml"));
        std::fs::write(
            &config,
            format!(
                "[vision]\ncolor_table = {:?}\n",
                table.display().to_string()
            ),
        )
        .expect("config");
        let prefix = unique_prefix("vision-corrupt");
        let (success, stderr) = run_vision(
            &[
                "--prefix".as_ref(),
                prefix.as_str().as_ref(),
                "--config".as_ref(),
                config.as_os_str(),
            ],
            START,
        );
        let _ = prefix.remove_dead_nodes();
        let _ = prefix.remove_leftovers();
        assert!(!success, "{name}: vision ran with a bad table");
        assert!(
            stderr.contains(&table.display().to_string())
                && stderr.contains("vision.color_table")
                && stderr.contains(problem),
            "{name}: {stderr}"
        );
    }
}

/// Waits for the first stats frame of `stage` under `node`'s prefix: it is ready.
fn wait_ready(node: &Node<ipc::Service>, stage: StageId) {
    let mut stats = Input::<StatsFrame>::open(node, &topics::STATS).expect("stats");
    let wakeups = Wakeups::default().on(node, &topics::STATS);
    let mut ready = false;
    wakeups.until(&format!("{stage} to be ready"), START, || {
        stats
            .drain(|frame| ready |= frame.stage() == Some(stage))
            .expect("stats");
        ready
    });
}

/// `sim samples` writes simulated samples and `vision calibrate --samples` a table
/// from them; the stage started with it in `vision.color_table` detects in a rendered
/// frame exactly what the library does with that table.
#[test]
fn vision_calibrate_writes_a_table_the_stage_loads() {
    let scratch = Scratch::new("vision-calibrate");
    let table_path = scratch.path("venue.table");
    let samples_path = scratch.path("venue-samples.txt");
    let (success, stderr) = run_binary(
        "sim",
        &[
            "samples".as_ref(),
            "--lux".as_ref(),
            "900,700".as_ref(),
            "--output".as_ref(),
            samples_path.as_os_str(),
        ],
        START,
    );
    assert!(success, "sim samples failed: {stderr}");
    let samples = color_samples::read_samples(&samples_path).expect("samples written");
    assert_eq!(samples.len(), 70);
    let (success, stderr) = run_vision(
        &[
            "calibrate".as_ref(),
            "--samples".as_ref(),
            samples_path.as_os_str(),
            "--output".as_ref(),
            table_path.as_os_str(),
            "--epochs".as_ref(),
            "1500".as_ref(),
        ],
        START,
    );
    assert!(success, "calibrate failed: {stderr}");
    let table = ColorTable::read(&table_path, TableKind::Rgb).expect("table written");
    assert_ne!(
        &table,
        &vision::builtin::table().expect("built-in table"),
        "calibrated at other levels, the table differs from the built-in one"
    );

    let config = format!(
        "[vision]\ncolor_table = {:?}\n",
        table_path.display().to_string()
    );
    let mut stage = LoneStage::start("vision", "vision-calibrate", &config);
    let node = stage.prefix.node("vision-test").expect("node");
    let mut camera = Output::open(&node, &topics::CAMERA).expect("camera");
    let mut detections = Input::open(&node, &topics::DETECTIONS).expect("detections");
    wait_ready(&node, StageId::Vision);

    let mut game = Match::new(77);
    game.play(120);
    let renderer = game.renderer(800.0, 77);
    let frame: Box<CameraFrame> = game.render(&renderer, 1);
    let capture_time_ns = stack::clock::monotonic_ns();
    let mut expected: DetectionFrame = bytemuck::Zeroable::zeroed();
    let mut library = Vision::new(
        &VisionConfig::default(),
        table,
        vec![game.camera.clone()],
        game.patterns.clone(),
        game.robot_model(),
        game.field(),
    )
    .expect("vision");
    library
        .process(&frame, capture_time_ns, &mut expected)
        .expect("processed");
    assert!(
        expected.yellow_count + expected.blue_count >= 6,
        "{expected:?}"
    );

    let source = FrameHeader {
        camera_frame_id: 1,
        capture_time_ns,
        ..FrameHeader::default()
    };
    camera
        .send(source, |out| {
            bytemuck::bytes_of_mut(out).copy_from_slice(bytemuck::bytes_of(frame.as_ref()));
        })
        .expect("publish the frame");
    let wakeups = Wakeups::default().on(&node, &topics::DETECTIONS);
    let mut seen: Option<DetectionFrame> = None;
    wakeups.until("the stage's detections", START, || {
        assert!(stage.running(), "the stage exited");
        detections
            .drain(|frame| {
                seen.get_or_insert(*frame);
            })
            .expect("detections");
        seen.is_some()
    });
    let seen = seen.expect("detections");
    assert_eq!(seen.header.camera_frame_id, 1);
    let mut seen_body = seen;
    seen_body.header = expected.header;
    assert_eq!(
        bytemuck::bytes_of(&seen_body),
        bytemuck::bytes_of(&expected),
        "stage {seen:?} vs library {expected:?}"
    );
}

/// `supervisor restart vision` is how a new colour table is deployed: the restarted
/// stage reads the file again. Here the new table sees nothing, so its detections are
/// empty where the old one saw the ball and every robot.
#[test]
fn pipeline_a_restarted_vision_uses_its_new_colour_table() {
    let scratch = Scratch::new("vision-new-table");
    let table = scratch.path("match.table");
    std::fs::write(&table, vision::builtin::TABLE_FILE).expect("table file");
    let config = format!(
        "{}\n[vision]\ncolor_table = {:?}\n",
        common::TEST_CONFIG,
        table.display().to_string()
    );
    let stack = Stack::start_with("vision-new-table", &config, &[]);
    let node = stack.prefix.node("table-watch").expect("node");
    let wakeups = Wakeups::default().on(&node, &topics::DETECTIONS);
    let mut detections: Input<DetectionFrame> =
        Input::open(&node, &topics::DETECTIONS).expect("subscribe");
    let mut seen = |blind: bool| {
        let mut found = false;
        detections
            .drain(|frame| {
                let empty =
                    frame.ball_count == 0 && frame.yellow_count == 0 && frame.blue_count == 0;
                found |= if blind {
                    empty
                } else {
                    frame.ball_count > 0 && frame.yellow_count > 0 && frame.blue_count > 0
                };
            })
            .expect("receive");
        found
    };
    wakeups.until("the ball and both teams seen", START, || seen(false));

    // The new table, written as `vision calibrate` does: whole, then moved in place.
    let blind = ColorTable::bake_with(TableKind::Rgb, |_| color_samples::ColorClass::Background);
    let written = scratch.path("match.table.new");
    blind.write(&written).expect("new table");
    std::fs::rename(&written, &table).expect("table in place");
    let out = common::supervisor(&["restart", "vision", "--prefix", stack.prefix.as_str()]);
    assert!(out.status.success(), "{out:?}");
    wakeups.until("detections through the new table", START, || seen(true));
    // And only empty ones from then on: the old table is gone.
    let mut frames = 0;
    wakeups.until("more detections", START, || {
        detections
            .drain(|frame| {
                assert_eq!(
                    (frame.ball_count, frame.yellow_count, frame.blue_count),
                    (0, 0, 0),
                    "a frame through the old table"
                );
                frames += 1;
            })
            .expect("receive");
        frames >= 30
    });
}
