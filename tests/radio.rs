//! The radio stage alone, sending to a grSim port on loopback: commands leave within
//! the robots' limits, bad values become stops, and the watchdog, the referee's HALT
//! and the operator stop each hold every robot until they are over. Then in a whole
//! match: a dead planner and `supervisor halt` stop the robots.

mod common;

use std::net::UdpSocket;
use std::time::Duration;

use common::{
    LoneStage, Observer, Stack, TEST_CONFIG, Wakeups, own_ports, send_signal, supervisor,
};
use iceoryx2::prelude::*;
use ipc_types::{
    CommandFrame, FrameHeader, KickTrigger, MAX_ROBOTS, OperatorFrame, RadioFrame, RefereeCommand,
    RefereeFrame, RobotCommand, StageId, StatsFrame, radio_flags,
};
use nix::sys::signal::Signal;
use runtime::{Input, Output, topics};
use ssl_proto::Message;
use ssl_proto::grsim::{GrSimPacket, GrSimRobotCommand};

const WAIT: Duration = Duration::from_secs(20);

/// The test's side of the radio: it plays the planner, the referee and the operator.
struct Bench {
    commands: Output<CommandFrame>,
    referee: Output<RefereeFrame>,
    operator: Output<OperatorFrame>,
    radio: Input<RadioFrame>,
    stats: Input<StatsFrame>,
    wakeups: Wakeups,
    grsim: UdpSocket,
    _node: Node<ipc::Service>,
}

impl Bench {
    fn new(stage: &LoneStage, grsim: UdpSocket) -> Self {
        let node = stage.prefix.node("test").expect("node");
        Self {
            commands: Output::open(&node, &topics::COMMANDS).expect("commands"),
            referee: Output::open(&node, &topics::REFEREE).expect("referee"),
            operator: Output::open(&node, &topics::OPERATOR).expect("operator"),
            radio: Input::open(&node, &topics::RADIO).expect("radio"),
            stats: Input::open(&node, &topics::STATS).expect("stats"),
            wakeups: Wakeups::default()
                .on(&node, &topics::RADIO)
                .on(&node, &topics::STATS),
            grsim,
            _node: node,
        }
    }

    fn wait_ready(&mut self) {
        let stats = &mut self.stats;
        self.wakeups.until("the radio to be ready", WAIT, || {
            let mut ready = false;
            stats
                .drain(|s| ready |= s.stage() == Some(StageId::Radio))
                .expect("stats");
            ready
        });
    }

    /// Sends `robots` as the planner would, then waits for the radio frame of that
    /// camera frame id.
    fn command(&mut self, id: u64, robots: &[(usize, RobotCommand)]) -> RadioFrame {
        let header = FrameHeader {
            camera_frame_id: id,
            capture_time_ns: stack::clock::monotonic_ns(),
            ..FrameHeader::default()
        };
        self.commands
            .send(header, |frame| {
                for &(robot, command) in robots {
                    frame.robots[robot] = command;
                }
            })
            .expect("send commands");
        self.radio_frame(&format!("the radio frame of camera frame {id}"), |f| {
            f.header.camera_frame_id == id
        })
    }

    /// Waits for a radio frame that satisfies `wanted`, feeding nothing.
    fn radio_frame(
        &mut self,
        what: &str,
        mut wanted: impl FnMut(&RadioFrame) -> bool,
    ) -> RadioFrame {
        let mut found = None;
        let radio = &mut self.radio;
        self.wakeups.until(what, WAIT, || {
            radio
                .drain(|frame| {
                    if found.is_none() && wanted(frame) {
                        found = Some(*frame);
                    }
                })
                .expect("radio");
            found.is_some()
        });
        found.expect("found")
    }

    /// The next grSim command for robot `id` that satisfies `wanted` (watchdog stops
    /// may come in between).
    fn grsim_command(
        &self,
        id: u32,
        wanted: impl Fn(&GrSimRobotCommand) -> bool,
    ) -> GrSimRobotCommand {
        let mut buffer = [0u8; 4096];
        loop {
            let (len, _) = self.grsim.recv_from(&mut buffer).expect("a grSim packet");
            let packet = GrSimPacket::decode(&buffer[..len]).expect("a valid grSim packet");
            let commands = packet.commands.expect("commands in the packet");
            if let Some(robot) = commands
                .robot_commands
                .into_iter()
                .find(|r| r.id == id && wanted(r))
            {
                return robot;
            }
        }
    }
}

fn drive(forward: f32, kick_speed: f32) -> RobotCommand {
    RobotCommand {
        active: 1,
        velocity: [forward, 0.0],
        kick_speed,
        kick_trigger: if kick_speed > 0.0 {
            KickTrigger::Immediate as u32
        } else {
            KickTrigger::StandDown as u32
        },
        ..RobotCommand::default()
    }
}

fn all_stopped(frame: &RadioFrame) -> bool {
    frame
        .robots
        .iter()
        .all(|r| r.velocity == [0.0; 2] && r.angular_velocity == 0.0 && r.kick_speed == 0.0)
}

fn start() -> (LoneStage, Bench) {
    start_with_watchdog_ms(50)
}

fn start_with_watchdog_ms(watchdog_ms: u32) -> (LoneStage, Bench) {
    let port = own_ports(0);
    let grsim = UdpSocket::bind(("127.0.0.1", port)).expect("grSim port");
    grsim
        .set_read_timeout(Some(WAIT))
        .expect("grSim read timeout");
    // grSim's status comes to a port of this test's own too.
    let config = format!(
        "[match]\nteam_color = \"yellow\"\n\n[radio]\noutput = \"grsim\"\n\
         grsim_address = \"127.0.0.1:{port}\"\ngrsim_yellow_status_port = {}\n\
         watchdog_ms = {watchdog_ms}\n",
        port + 1
    );
    let stage = LoneStage::start("radio", "radio", &config);
    let mut bench = Bench::new(&stage, grsim);
    bench.wait_ready();
    (stage, bench)
}

#[test]
fn commands_leave_within_the_limits_and_bad_values_become_stops() {
    let (_stage, mut bench) = start();
    let nan = RobotCommand {
        velocity: [f32::NAN, 0.0],
        ..drive(1.0, 0.0)
    };
    let sent = bench.command(1, &[(2, drive(1.0, 12.0)), (3, nan)]);
    assert_eq!(sent.flags, 0, "nothing stops the robots");
    assert_eq!(
        sent.robots[2].velocity,
        [1.0, 0.0],
        "within limits: unchanged"
    );
    assert_eq!(sent.robots[2].kick_speed, 6.5, "kicks capped at 6.5 m/s");
    assert_eq!(sent.robots[3].velocity, [0.0, 0.0], "NaN becomes a stop");
    assert!(sent.robots[3].velocity.iter().all(|v| v.is_finite()));

    bench.command(2, &[(2, drive(1.0, 12.0))]);
    let on_the_wire = bench.grsim_command(2, |r| r.veltangent == 1.0);
    assert_eq!(
        on_the_wire.kickspeedx, 6.5,
        "the capped kick is what grSim gets"
    );
}

/// Stopped (SIGTERM, as `supervisor restart radio` or the end of a match does), the
/// radio's last word is a burst of stops on its output and the radio topic (flagged as
/// a fault, which nothing else but an unreadable input sends), so no robot drives on
/// with its last command.
#[test]
fn a_stopping_radio_sends_a_burst_of_stops() {
    let (mut stage, mut bench) = start_with_watchdog_ms(100);
    bench.command(1, &[(4, drive(1.5, 0.0))]);
    bench.grsim_command(4, |r| r.veltangent == 1.5);
    send_signal(stage.pid(), Signal::SIGTERM);
    let mut last_words = 0;
    let radio = &mut bench.radio;
    bench.wakeups.until("the radio's last stops", WAIT, || {
        radio
            .drain(|frame| {
                if frame.flags & radio_flags::FAULT != 0 {
                    assert!(all_stopped(frame), "{frame:?}");
                    last_words += 1;
                }
            })
            .expect("radio");
        last_words >= 3
    });
    let stopped = bench.grsim_command(4, |r| r.veltangent == 0.0);
    assert_eq!((stopped.velnormal, stopped.kickspeedx), (0.0, 0.0));
    bench
        .wakeups
        .until("the radio to exit", WAIT, || !stage.running());
    assert_eq!(last_words, 3);
}

#[test]
fn the_watchdog_stops_every_robot_until_commands_return() {
    let (_stage, mut bench) = start();
    let moving = bench.command(1, &[(4, drive(1.5, 0.0))]);
    assert_eq!(moving.robots[4].velocity, [1.5, 0.0]);

    // The planner falls silent: the watchdog takes over.
    let stop = bench.radio_frame("a watchdog stop", |f| f.flags & radio_flags::WATCHDOG != 0);
    assert!(all_stopped(&stop), "every robot stopped: {stop:?}");
    let stopped = bench.grsim_command(4, |r| r.veltangent == 0.0);
    assert_eq!(stopped.kickspeedx, 0.0, "grSim is sent the stop");

    // Fresh commands end it at once.
    let resumed = bench.command(2, &[(4, drive(1.5, 0.0))]);
    assert_eq!(resumed.flags, 0);
    assert_eq!(resumed.robots[4].velocity, [1.5, 0.0]);
}

#[test]
fn halt_and_the_operator_stop_hold_every_robot_until_they_end() {
    let (_stage, mut bench) = start();
    let referee = |command: RefereeCommand| {
        move |frame: &mut RefereeFrame| {
            frame.command = command as u32;
        }
    };

    bench
        .referee
        .send(FrameHeader::default(), referee(RefereeCommand::Halt))
        .expect("referee");
    let halted = bench.command(1, &[(0, drive(1.0, 3.0))]);
    assert_eq!(halted.flags, radio_flags::HALTED);
    assert!(all_stopped(&halted));

    bench
        .referee
        .send(FrameHeader::default(), referee(RefereeCommand::ForceStart))
        .expect("referee");
    let playing = bench.command(2, &[(0, drive(1.0, 3.0))]);
    assert_eq!(playing.flags, 0);
    assert_eq!(playing.robots[0].velocity, [1.0, 0.0]);

    bench
        .operator
        .send(FrameHeader::default(), |frame| frame.stop = 1)
        .expect("operator");
    for id in 3..6 {
        let held = bench.command(id, &[(0, drive(1.0, 3.0))]);
        assert_eq!(held.flags, radio_flags::OPERATOR_STOP);
        assert!(all_stopped(&held));
        assert_eq!(held.robots.len(), MAX_ROBOTS);
    }

    bench
        .operator
        .send(FrameHeader::default(), |frame| frame.stop = 0)
        .expect("operator");
    let released = bench.command(6, &[(0, drive(1.0, 3.0))]);
    assert_eq!(released.flags, 0);
    assert_eq!(released.robots[0].velocity, [1.0, 0.0]);
}

/// The radio frames of a running match, kept as they come.
struct RadioLog {
    input: Input<RadioFrame>,
    frames: Vec<RadioFrame>,
    _node: Node<ipc::Service>,
}

impl RadioLog {
    fn new(stack: &Stack) -> Self {
        let node = stack.prefix.node("radiolog").expect("node");
        Self {
            input: Input::open(&node, &topics::RADIO).expect("radio"),
            frames: Vec::new(),
            _node: node,
        }
    }

    /// Takes what arrived; true if a frame after the first `from` satisfies `wanted`.
    fn any_since(&mut self, from: usize, wanted: impl Fn(&RadioFrame) -> bool) -> bool {
        let frames = &mut self.frames;
        self.input.drain(|f| frames.push(*f)).expect("radio");
        self.frames.iter().skip(from).any(wanted)
    }
}

/// Radio frames that came from the planner's commands, not from a stop.
fn commanded(frame: &RadioFrame) -> bool {
    frame.flags == 0 && frame.header.camera_frame_id > 0
}

fn match_flowing(name: &str, config: &str) -> (Stack, Observer, RadioLog) {
    let stack = Stack::start_with(name, config, &[]);
    let mut observer = Observer::new(&stack.prefix);
    let mut radio = RadioLog::new(&stack);
    observer.wait_until("commands at the radio", WAIT * 2, |o| {
        !o.pids(StageId::Planner).is_empty() && radio.any_since(0, commanded)
    });
    (stack, observer, radio)
}

#[test]
fn pipeline_a_dead_planner_stops_the_robots_until_it_is_back() {
    // Restarts wait a second, so the watchdog has the robots for a while.
    let config = TEST_CONFIG.replace(
        "[supervisor]\n",
        "[supervisor]\nrestart_backoff_initial_ms = 1000\n",
    );
    assert!(config.contains("restart_backoff_initial_ms"));
    let (_stack, mut observer, mut radio) = match_flowing("radiowd", &config);
    let planner = observer.pids(StageId::Planner)[0];

    let from = radio.frames.len();
    send_signal(planner, Signal::SIGKILL);
    observer.wait_until("watchdog stops", WAIT, |_| {
        radio.any_since(from, |f| {
            f.flags & radio_flags::WATCHDOG != 0 && all_stopped(f)
        })
    });
    let stopped_at = radio
        .frames
        .iter()
        .rposition(|f| f.flags & radio_flags::WATCHDOG != 0)
        .expect("a watchdog stop");

    observer.wait_until("the planner's commands again", WAIT, |o| {
        o.pids(StageId::Planner).len() == 2 && radio.any_since(stopped_at, commanded)
    });
}

#[test]
fn pipeline_operator_stop_holds_every_robot_until_released() {
    let (stack, mut observer, mut radio) = match_flowing("radioop", TEST_CONFIG);
    let prefix = stack.prefix.as_str();

    let from = radio.frames.len();
    let halt = supervisor(&["halt", "--prefix", prefix]);
    assert!(halt.status.success(), "halt failed: {halt:?}");
    observer.wait_until("operator stops", WAIT, |_| {
        radio.any_since(from, |f| {
            f.flags & radio_flags::OPERATOR_STOP != 0
                && f.header.camera_frame_id > 0
                && all_stopped(f)
        })
    });
    assert_eq!(stack.status()["operator_stop"], true);
    let held_from = radio.frames.len();
    observer.wait_until("more frames while held", WAIT, |_| {
        radio.any_since(held_from + 30, |_| true)
    });
    assert!(
        radio.frames[held_from..]
            .iter()
            .all(|f| f.flags & radio_flags::OPERATOR_STOP != 0 && all_stopped(f)),
        "the stop holds"
    );

    let release = supervisor(&["release", "--prefix", prefix]);
    assert!(release.status.success(), "release failed: {release:?}");
    let released_from = radio.frames.len();
    observer.wait_until("commands after the release", WAIT, |_| {
        radio.any_since(released_from, commanded)
    });
    assert_eq!(stack.status()["operator_stop"], false);
}
