//! Robot feedback from each external output, end to end over real UDP on loopback. The
//! simulator in league mode (its own prefix) answers grSim packets with grSim's robot
//! status and `RobotControl` with `RobotControlResponse`, as grSim and the ER-Force
//! simulator do, and publishes its truth as its own `feedback`; the radio stage (another
//! prefix) sends to it, reads the answers and publishes them as `feedback`. The test
//! plays the planner, driving robot 2 onto the ball, and checks the radio's ball
//! contact against the simulator's, and that robot 5, which falls silent, is reported
//! within `FEEDBACK_TIMEOUT_NS`. The simulator cannot be a base station, so for that
//! output the test is the base station, answering the radio's packets with the reply
//! packet the radio library documents.

mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use common::{LoneStage, Wakeups, own_ports};
use iceoryx2::prelude::*;
use ipc_types::{
    CommandFrame, FEEDBACK_TIMEOUT_NS, FrameHeader, MAX_ROBOTS, RadioFrame, RobotCommand,
    RobotFeedbackFrame, StageId, StatsFrame, TruthFrame, TruthRobot,
};
use radio::base_station::{self, RobotReply};
use runtime::{Input, Output, topics};

const WAIT: Duration = Duration::from_secs(40);
/// The robot driven onto the ball.
const CHASER: usize = 2;
/// The robot that falls silent.
const SILENT: usize = 5;
/// A reply is the state at most this long before the radio publishes it.
const REPLY_LAG_NS: u64 = 250_000_000;
/// Slack beyond the timeout for reporting a silent robot: a wake and a frame.
const SILENT_SLACK_NS: u64 = 150_000_000;

/// A flag over time, as the test saw it.
#[derive(Default)]
struct Timeline(Vec<(u64, bool)>);

impl Timeline {
    fn push(&mut self, at_ns: u64, value: bool) {
        self.0.push((at_ns, value));
    }

    /// True if the flag was `value` at some point in `from_ns..=to_ns`, or was so
    /// last before it.
    fn was(&self, value: bool, from_ns: u64, to_ns: u64) -> bool {
        let before = self.0.iter().rev().find(|(at, _)| *at < from_ns);
        before.is_some_and(|(_, v)| *v == value)
            || self
                .0
                .iter()
                .any(|(at, v)| (from_ns..=to_ns).contains(at) && *v == value)
    }

    fn any(&self, value: bool) -> bool {
        self.0.iter().any(|(_, v)| *v == value)
    }
}

/// Drives `robot` at the ball with its dribbler on, so that it gets the ball.
fn chase(robot: &TruthRobot, ball: [f32; 3]) -> RobotCommand {
    let (dx, dy) = (ball[0] - robot.position[0], ball[1] - robot.position[1]);
    let (sin, cos) = robot.heading.sin_cos();
    let (ahead, left) = (cos * dx + sin * dy, -sin * dx + cos * dy);
    let bearing = left.atan2(ahead);
    let distance = dx.hypot(dy);
    let forward = if bearing.abs() < 0.4 {
        (1.5 * (distance - 0.09)).clamp(0.15, 1.2)
    } else {
        0.0
    };
    RobotCommand {
        active: 1,
        velocity: [forward, (2.0 * left).clamp(-0.3, 0.3)],
        angular_velocity: (5.0 * bearing).clamp(-4.0, 4.0),
        dribbler: 1.0,
        ..RobotCommand::default()
    }
}

/// What a test saw of the radio's frames.
#[derive(Default)]
struct Seen {
    /// The chaser's ball contact in the radio's feedback.
    contact: Timeline,
    /// When the silent robot last answered, in the radio's feedback.
    last_answer_ns: Option<u64>,
    /// When a radio frame first named it silent.
    silent_at_ns: Option<u64>,
    /// Robots any radio frame named silent.
    any_silent: u32,
    /// Feedback frames from the radio.
    frames: u64,
}

impl Seen {
    fn feedback(&mut self, frame: &RobotFeedbackFrame, now: u64) {
        self.frames += 1;
        self.contact
            .push(now, frame.robots[CHASER].ball_contact != 0);
        if frame.robots[SILENT].answered != 0 {
            self.last_answer_ns = Some(now);
        }
    }

    fn radio(&mut self, frame: &RadioFrame, now: u64) {
        self.any_silent |= frame.silent_robots;
        if frame.silent_robots & 1 << SILENT != 0 && self.silent_at_ns.is_none() {
            self.silent_at_ns = Some(now);
        }
    }

    /// Checks that the silent robot was reported after the timeout and not much later.
    fn check_silence(&self) {
        let (Some(last), Some(silent)) = (self.last_answer_ns, self.silent_at_ns) else {
            panic!("robot {SILENT} answered and then was reported silent");
        };
        let after = silent.saturating_sub(last);
        assert!(
            after + 50_000_000 >= FEEDBACK_TIMEOUT_NS
                && after <= FEEDBACK_TIMEOUT_NS + SILENT_SLACK_NS,
            "robot {SILENT} reported silent {after} ns after its last answer"
        );
        assert_eq!(
            self.any_silent,
            1 << SILENT,
            "only robot {SILENT} is silent"
        );
    }
}

/// The simulator in league mode, and the radio sending to it.
struct SimRig {
    _sim: LoneStage,
    _radio: LoneStage,
    commands: Output<CommandFrame>,
    radio: Input<RadioFrame>,
    feedback: Input<RobotFeedbackFrame>,
    truth: Input<TruthFrame>,
    truth_feedback: Input<RobotFeedbackFrame>,
    wakeups: Wakeups,
    _nodes: [Node<ipc::Service>; 2],
}

impl SimRig {
    /// Starts both with ports of slots `slot` and `slot + 1`, the radio's `[radio]`
    /// section being `radio`.
    fn start(name: &str, slot: u16, radio: impl Fn(u16, u16) -> String) -> Self {
        let (p, q) = (own_ports(slot), own_ports(slot + 1));
        let sim_config = format!(
            "[camera]\nwidth = 640\nheight = 512\n\n\
             [match]\nteam_color = \"yellow\"\nvision = \"network\"\n\n\
             [sim]\nno_opponent = true\n\n[sim.team_server]\nenabled = false\n\n\
             [sim.feedback]\nsilent_robots = [{SILENT}]\nsilent_from_s = 6.0\n\n\
             [sim.league]\nenabled = true\nvision_port = {p}\ngrsim_port = {}\n\
             blue_port = {}\nyellow_port = {}\ngrsim_yellow_status_port = {q}\n\
             grsim_blue_status_port = {}\ntracked_port = {}\nreferee_port = {}\n",
            p + 1,
            p + 2,
            p + 3,
            q + 1,
            q + 2,
            q + 3,
        );
        let sim = LoneStage::start("sim", &format!("{name}s"), &sim_config);
        let radio_config = format!("[match]\nteam_color = \"yellow\"\n\n{}", radio(p, q));
        let radio = LoneStage::start("radio", &format!("{name}r"), &radio_config);
        let sim_node = sim.prefix.node("test").expect("node");
        let radio_node = radio.prefix.node("test").expect("node");
        Self {
            commands: Output::open(&radio_node, &topics::COMMANDS).expect("commands"),
            radio: Input::open(&radio_node, &topics::RADIO).expect("radio"),
            feedback: Input::open(&radio_node, &topics::FEEDBACK).expect("feedback"),
            truth: Input::open(&sim_node, &topics::TRUTH).expect("truth"),
            truth_feedback: Input::open(&sim_node, &topics::FEEDBACK).expect("sim feedback"),
            wakeups: Wakeups::default()
                .on(&sim_node, &topics::TRUTH)
                .on(&radio_node, &topics::RADIO),
            _sim: sim,
            _radio: radio,
            _nodes: [sim_node, radio_node],
        }
    }

    /// Plays the planner on every truth frame (the chaser at the ball, the silent
    /// robot standing) until `done`; returns the simulator's contact and what the radio
    /// said.
    fn run(&mut self, what: &str, done: impl Fn(&Seen) -> bool) -> (Timeline, Seen) {
        let mut truth_contact = Timeline::default();
        let mut seen = Seen::default();
        let (commands, radio, feedback, truth, truth_feedback) = (
            &mut self.commands,
            &mut self.radio,
            &mut self.feedback,
            &mut self.truth,
            &mut self.truth_feedback,
        );
        self.wakeups.until(what, WAIT, || {
            let now = stack::clock::monotonic_ns();
            let mut latest = None;
            truth.drain(|t| latest = Some(*t)).expect("truth");
            truth_feedback
                .drain(|f| truth_contact.push(now, f.robots[CHASER].ball_contact != 0))
                .expect("sim feedback");
            if let Some(t) = latest {
                let header = FrameHeader {
                    camera_frame_id: t.header.camera_frame_id,
                    capture_time_ns: now,
                    ..FrameHeader::default()
                };
                commands
                    .send(header, |frame| {
                        frame.robots[CHASER] = chase(&t.yellow[CHASER], t.ball.position);
                        frame.robots[SILENT].active = 1;
                    })
                    .expect("commands");
            }
            feedback.drain(|f| seen.feedback(f, now)).expect("feedback");
            radio.drain(|f| seen.radio(f, now)).expect("radio");
            done(&seen)
        });
        (truth_contact, seen)
    }
}

/// Every contact the radio reported is one the simulator had shortly before, and it
/// reported the chaser on the ball at least once.
fn check_contact(truth: &Timeline, radio: &Timeline) {
    assert!(
        radio.any(true),
        "the radio never reported the ball at robot {CHASER}"
    );
    // Before the simulator's first frame the test knows no truth to compare with.
    let first_truth = truth.0.first().map_or(u64::MAX, |(at, _)| *at);
    for &(at, contact) in radio.0.iter().filter(|(at, _)| *at > first_truth) {
        let near: Vec<_> = truth
            .0
            .iter()
            .filter(|(t, _)| t.abs_diff(at) < 2 * REPLY_LAG_NS)
            .collect();
        assert!(
            truth.was(contact, at.saturating_sub(REPLY_LAG_NS), at),
            "the radio said contact {contact} at {at} ns, the simulator did not just \
             before: {near:?}"
        );
    }
}

#[test]
fn grsim_status_becomes_feedback_with_the_simulators_ball_contact() {
    let mut rig = SimRig::start("fbgrsim", 0, |p, q| {
        format!(
            "[radio]\noutput = \"grsim\"\ngrsim_address = \"127.0.0.1:{}\"\n\
             grsim_yellow_status_port = {q}\n",
            p + 1
        )
    });
    // Contact, then a second without a change of robot 2's status.
    let (truth, seen) = rig.run("robot 2 on the ball in grSim's status", |seen| {
        seen.contact.any(true)
            && seen
                .contact
                .0
                .last()
                .zip(seen.contact.0.iter().find(|(_, c)| *c))
                .is_some_and(|((last, _), (first, _))| last - first > 1_000_000_000)
    });
    check_contact(&truth, &seen.contact);
    // grSim names a robot only when its state changes: silence says nothing, so no
    // robot is ever reported silent, not even robot 5.
    assert_eq!(seen.any_silent, 0, "no robot reported silent");
    assert!(seen.last_answer_ns.is_none(), "robot 5 never changed state");
}

#[test]
fn robot_control_responses_become_feedback_and_a_robot_that_stops_is_silent() {
    let mut rig = SimRig::start("fbsim", 2, |p, _| {
        format!(
            "[radio]\noutput = \"simulation\"\nsimulation_yellow_address = \"127.0.0.1:{}\"\n",
            p + 3
        )
    });
    let (truth, seen) = rig.run("robot 2 on the ball and robot 5 silent", |seen| {
        seen.contact.any(true) && seen.silent_at_ns.is_some()
    });
    check_contact(&truth, &seen.contact);
    seen.check_silence();
}

/// The test as the base station: answers every command packet the radio sends.
#[test]
fn base_station_replies_become_feedback_and_a_robot_that_stops_is_silent() {
    let port = own_ports(4);
    let station = UdpSocket::bind(("127.0.0.1", port)).expect("the base station's port");
    station
        .set_read_timeout(Some(Duration::from_millis(200)))
        .expect("timeout");
    // No planner: the radio's watchdog sends every robot a stop at 60 Hz.
    let config = format!(
        "[match]\nteam_color = \"blue\"\n\n[radio]\noutput = \"base-station\"\n\n\
         [radio.base_station]\nudp_address = \"127.0.0.1:{port}\"\n"
    );
    let radio = LoneStage::start("radio", "fbstation", &config);
    let node = radio.prefix.node("test").expect("node");
    let mut feedback: Input<RobotFeedbackFrame> =
        Input::open(&node, &topics::FEEDBACK).expect("feedback");
    let mut frames: Input<RadioFrame> = Input::open(&node, &topics::RADIO).expect("radio");
    let mut stats: Input<StatsFrame> = Input::open(&node, &topics::STATS).expect("stats");

    // Robot 2's ball contact turns every 20 packets; robot 5 answers the first 60.
    let script = |sequence: u32| {
        let mut robots = vec![RobotReply {
            id: CHASER as u8,
            answered: true,
            ball_contact: sequence / 20 % 2 == 1,
            kicker_charged: true,
            battery: 200,
            errors: 0,
        }];
        if sequence < 60 {
            robots.push(RobotReply {
                id: SILENT as u8,
                answered: true,
                battery: 100,
                errors: ipc_types::feedback_errors::KICKER as u8,
                ..RobotReply::default()
            });
        }
        robots
    };
    let mut sent = Timeline::default();
    let mut seen = Seen::default();
    let mut rejected = 0;
    let (mut buffer, mut reply) = ([0u8; 512], Vec::new());
    let deadline = Instant::now() + WAIT;
    while seen.silent_at_ns.is_none() || rejected == 0 || seen.frames < 100 {
        assert!(
            Instant::now() < deadline,
            "timed out: {} frames",
            seen.frames
        );
        if let Ok((len, from)) = station.recv_from(&mut buffer) {
            let packet = &buffer[..len];
            assert_eq!(&packet[..2], &base_station::SYNC, "a command packet");
            let sequence = u32::from_le_bytes([packet[4], packet[5], packet[6], packet[7]]);
            assert_eq!(usize::from(packet[3]), MAX_ROBOTS, "a stop for every robot");
            let robots = script(sequence);
            base_station::encode_reply(sequence, &robots, &mut reply);
            station.send_to(&reply, from).expect("reply");
            sent.push(stack::clock::monotonic_ns(), robots[0].ball_contact);
            if sequence == 30 {
                station.send_to(b"\x5A\xA5\x01", from).expect("garbage");
            }
        }
        let now = stack::clock::monotonic_ns();
        feedback
            .drain(|f| {
                seen.feedback(f, now);
                if f.robots[CHASER].answered != 0 {
                    assert_eq!(f.robots[CHASER].kicker_charged, 1);
                    assert!((f.robots[CHASER].battery - 200.0 / 255.0).abs() < 1e-6);
                    assert_eq!(f.robots[CHASER].errors, 0);
                }
                if f.robots[SILENT].answered != 0 {
                    assert_eq!(f.robots[SILENT].ball_contact, 0);
                    assert_eq!(f.robots[SILENT].errors, ipc_types::feedback_errors::KICKER);
                }
            })
            .expect("feedback");
        frames.drain(|f| seen.radio(f, now)).expect("radio");
        stats
            .drain(|s| {
                if s.stage() == Some(StageId::Radio) {
                    rejected += s.rejected;
                }
            })
            .expect("stats");
    }
    check_contact(&sent, &seen.contact);
    seen.check_silence();
    assert!(rejected >= 1, "the garbage reply was counted as rejected");
}
