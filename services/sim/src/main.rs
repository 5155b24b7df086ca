//! The simulator stage: on every camera period it applies the newest radio frame to our
//! robots, steps the world, and publishes the camera frame, the ground truth and the
//! referee state; the geometry is kept available to every stage that joins.
//! `sim samples` writes labelled colour samples from its rendered frames for `vision
//! calibrate`.

mod samples_command;

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};
use field::camera::CameraModel;
use ipc_types::{
    CameraFrame, FrameHeader, GeometryFrame, OperatorFrame, RadioFrame, RefereeFrame,
    RobotFeedbackFrame, SimSnapshot, StageId, TeamColor, TruthFrame,
};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use sim::network::{self, LeagueConfig};
use sim::realism::{DelayLine, Realism};
use sim::team_server::TeamServer;
use sim::{Setup, SimConfig, Simulation};
use sim_camera::Renderer;
use ssl_proto::robot_commands::{self, CommandError, NetworkCommand};
use ssl_proto::vision::SslWrapperPacket;
use ssl_proto::{Message, udp};
use stack::MatchConfig;
use stack::config::{RefereeInput, VisionSource};

#[derive(Parser)]
#[command(
    about = "The built-in world: physics, both teams, referee and camera; \
             `sim samples` writes colour samples for `vision calibrate`",
    args_conflicts_with_subcommands = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    stage: StageArgs,
    /// Resume after the truth and referee state in this snapshot (written by the
    /// supervisor when it restarts the simulator).
    #[arg(long)]
    resume: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Writes labelled colour samples read from rendered frames with the simulator's
    /// ground truth (35 a luminance level), for `vision calibrate --samples FILE`.
    Samples(samples_command::SamplesArgs),
}

/// Datagrams taken from each command port a tick. The simulator reads its command
/// ports once a tick, not when they are readable; a team sends a packet or two a tick,
/// but under a flood the socket's buffer (a few hundred datagrams) must be emptied each
/// tick, or the teams' own commands are dropped by the kernel with the flood. Garbage
/// is refused at the first bytes, so even a full drain costs well under a millisecond.
const COMMANDS_PER_TICK: usize = 512;

/// The league-protocol mode's sockets.
struct League {
    config: LeagueConfig,
    vision: (UdpSocket, SocketAddr),
    referee: (UdpSocket, SocketAddr),
    tracked: (UdpSocket, SocketAddr),
    /// The tracked packets' source id.
    uuid: String,
    grsim: UdpSocket,
    /// What grSim's robot status last said of each robot.
    status: network::StatusMemory,
    commands: [(TeamColor, UdpSocket); 2],
    rng: Pcg64Mcg,
    buffer: Vec<u8>,
    packets: u32,
    /// How imperfect the detections are.
    realism: Realism,
    /// Detections captured, waiting for their sending time.
    delayed: DelayLine<SslWrapperPacket>,
}

impl League {
    fn open(config: &LeagueConfig, realism: Realism, seed: u64) -> Result<Self> {
        let interface = config.interface;
        let listen = |port: u16| {
            udp::unicast_receiver(SocketAddr::from((interface, port)))
                .with_context(|| format!("listening on {interface}:{port}"))
        };
        Ok(Self {
            vision: udp::multicast_sender(udp::MulticastAddress {
                group: config.vision_group,
                port: config.vision_port,
                interface,
            })
            .context("opening the vision sender")?,
            referee: udp::multicast_sender(udp::MulticastAddress {
                group: config.referee_group,
                port: config.referee_port,
                interface,
            })
            .context("opening the referee sender")?,
            tracked: udp::multicast_sender(udp::MulticastAddress {
                group: config.vision_group,
                port: config.tracked_port,
                interface,
            })
            .context("opening the tracked vision sender")?,
            // Stable across restarts of the simulator, as one source.
            uuid: format!("ssl-stack-simulator-{seed}"),
            grsim: listen(config.grsim_port)?,
            status: network::StatusMemory::default(),
            commands: [
                (TeamColor::Blue, listen(config.blue_port)?),
                (TeamColor::Yellow, listen(config.yellow_port)?),
            ],
            rng: Pcg64Mcg::seed_from_u64(seed),
            buffer: vec![0; udp::MAX_DATAGRAM],
            packets: 0,
            realism,
            delayed: DelayLine::new(realism.vision_delay_ms / 1e3),
            config: config.clone(),
        })
    }

    /// Applies every command datagram that arrived (at most [`COMMANDS_PER_TICK`] a
    /// port) and answers it as its producer's
    /// simulator does: grSim's robot status to the sender's status ports, a
    /// `RobotControlResponse` to the sender of a `RobotControl`. A bad datagram is
    /// rejected, counted and not answered.
    fn receive(&mut self, ctx: &mut Context, simulation: &mut Simulation) -> Result<()> {
        type Received<T> = (Result<T, CommandError>, SocketAddr);
        let mut grsim: Vec<Received<(TeamColor, Vec<NetworkCommand>)>> = Vec::new();
        let mut control: Vec<(usize, Received<Vec<NetworkCommand>>)> = Vec::new();
        let most = COMMANDS_PER_TICK;
        udp::drain(&self.grsim, &mut self.buffer, most, |datagram, from| {
            grsim.push((robot_commands::grsim_commands(datagram), from));
        })?;
        for (index, (_, socket)) in self.commands.iter().enumerate() {
            udp::drain(socket, &mut self.buffer, most, |datagram, from| {
                control.push((index, (robot_commands::simulation_commands(datagram), from)));
            })?;
        }
        for (packet, from) in grsim {
            match packet {
                Ok((team, commands)) => {
                    simulation.obey_network(team, &commands);
                    self.send_status(ctx, simulation, from);
                }
                Err(error) => ctx.reject(&error.into()),
            }
        }
        for (index, (packet, from)) in control {
            let (team, socket) = &self.commands[index];
            match packet {
                Ok(commands) => {
                    simulation.obey_network(*team, &commands);
                    let response = network::robot_control_response(
                        simulation,
                        *team,
                        commands.iter().map(|c| c.id),
                    );
                    answer(ctx, socket, &response.encode_to_vec(), from);
                }
                Err(error) => ctx.reject(&error.into()),
            }
        }
        Ok(())
    }

    /// grSim's robot status of each team whose robots changed, to `from`'s address at
    /// that team's status port.
    fn send_status(&mut self, ctx: &mut Context, simulation: &Simulation, from: SocketAddr) {
        for (team, port) in [
            (TeamColor::Blue, self.config.grsim_blue_status_port),
            (TeamColor::Yellow, self.config.grsim_yellow_status_port),
        ] {
            if let Some(status) = self.status.changes(simulation, team) {
                let to = SocketAddr::new(from.ip(), port);
                answer(ctx, &self.grsim, &status.encode_to_vec(), to);
            }
        }
    }

    /// Sends what the cameras see now and the referee's state, and now and then the
    /// geometry. The packets are numbered by camera frame id.
    fn send(
        &mut self,
        simulation: &Simulation,
        cameras: &[CameraModel],
        frame_id: u64,
    ) -> Result<()> {
        let now = stack::clock::unix_us() as f64 / 1e6;
        let mut referee = bytemuck::Zeroable::zeroed();
        simulation.write_referee(&mut referee);
        let (socket, to) = &self.referee;
        socket.send_to(&network::referee_packet(&referee).encode_to_vec(), to)?;
        for camera in cameras {
            let packets = network::detection_packets(
                simulation,
                camera,
                frame_id as u32,
                (now, now),
                &self.realism,
                &self.config.quirks,
                &mut self.rng,
            );
            for packet in packets {
                self.delayed.push(now, packet);
            }
        }
        // Sent when due, saying when: the reported capture is the processing time
        // before the sending, and what came before it is hidden from the receiver.
        let (socket, to) = &self.vision;
        let offset = self.config.quirks.clock_offset_s;
        let processing_s = self.realism.vision_processing_ms / 1e3;
        for mut packet in self.delayed.due(now) {
            if let Some(frame) = packet.detection.as_mut() {
                frame.t_sent = now + offset;
                frame.t_capture = now - processing_s + offset;
            }
            socket.send_to(&network::encode(&packet), to)?;
        }
        if self
            .packets
            .is_multiple_of(self.config.geometry_every.max(1))
        {
            socket.send_to(
                &network::encode(&network::geometry_packet(
                    simulation,
                    cameras,
                    &self.config.quirks,
                )),
                to,
            )?;
        }
        let (socket, to) = &self.tracked;
        let tracked = network::tracked_packet(simulation, frame_id as u32, now, &self.uuid);
        socket.send_to(&tracked.encode_to_vec(), to)?;
        self.packets = self.packets.wrapping_add(1);
        Ok(())
    }
}

/// Sends an answer to `to`; nobody listening there is no error (a UDP answer may go
/// unheard), any other failure is counted as rejected.
fn answer(ctx: &mut Context, socket: &UdpSocket, bytes: &[u8], to: SocketAddr) {
    match socket.send_to(bytes, to) {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
        Err(error) => {
            ctx.reject(&anyhow::Error::new(error).context(format!("answering {to}")));
        }
    }
}

/// Whether the radio sends to this simulator through the `radio` topic (`[radio]
/// output`, by default `simulator`). Only then does this stage publish our robots'
/// feedback; with any other output the radio publishes what that output answers, and
/// the topic takes one publisher.
fn radio_is_built_in(config: &MatchConfig) -> bool {
    config
        .radio
        .get("output")
        .and_then(|output| output.as_str())
        .is_none_or(|output| output == "simulator")
}

impl SimStage {
    /// The operator's hands and the referee's desk: while the game is halted for our
    /// substitution, the robot the operator named leaves and its replacement enters at
    /// the substitution spot; each new yellow card from the desk goes to the built-in
    /// game controller.
    fn operator_desk(&mut self) -> Result<()> {
        let Some(operator) = self.operator.latest()? else {
            return Ok(());
        };
        for (team, (&given, done)) in [TeamColor::Yellow, TeamColor::Blue]
            .into_iter()
            .zip(operator.yellow_cards.iter().zip(&mut self.cards_done))
        {
            for _ in *done..given {
                self.simulation.referee_mut().yellow_card(team);
                tracing::info!("yellow card for {team:?} from the referee's desk");
            }
            *done = given;
        }
        let ours = self.simulation.setup().our_color;
        if operator.substitutions != self.substitutions_done
            && self.simulation.referee().substituting(ours)
        {
            self.substitutions_done = operator.substitutions;
            let robot = operator.substituted_robot;
            if self.simulation.substitute(ours, robot) {
                tracing::info!("robot {robot} substituted");
            } else {
                tracing::warn!("robot {robot} is not on the field: nothing to substitute");
            }
        }
        Ok(())
    }
}

struct SimStage {
    simulation: Simulation,
    league: Option<League>,
    cameras: Vec<CameraModel>,
    renderers: Vec<Renderer>,
    radio: Input<RadioFrame>,
    last_radio: Option<u64>,
    /// The camera topic, unless vision comes from the network (35 MB of samples saved).
    camera: Option<Output<CameraFrame>>,
    truth: Output<TruthFrame>,
    /// The referee topic, unless the referee comes from the network (one publisher).
    referee: Option<Output<RefereeFrame>>,
    geometry: Output<GeometryFrame>,
    /// The game controller's team port.
    team_server: Option<TeamServer>,
    /// What our robots report of themselves, unless the radio publishes what its output
    /// answers.
    feedback: Option<Output<RobotFeedbackFrame>>,
    /// The operator's substitution requests, and how many were carried out.
    operator: Input<OperatorFrame>,
    substitutions_done: u32,
    /// The referee desk's yellow cards carried out (yellow, blue).
    cards_done: [u32; 2],
}

impl Handler for SimStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        if let Some(server) = &self.team_server {
            let referee = self.simulation.referee_mut();
            server.serve(|team, request| referee.request(team, request));
        }
        self.operator_desk()?;
        // Only a radio frame not applied before is a new command, and only one the radio
        // meant for this simulator (not one it sent to grSim or real robots).
        let radio = self
            .radio
            .latest()?
            .filter(|radio| radio.output == ipc_types::RadioOutput::Simulator as u32)
            .filter(|radio| Some(radio.header.publish_time_ns) != self.last_radio);
        self.last_radio = radio.map(|r| r.header.publish_time_ns).or(self.last_radio);
        if let Some(league) = &mut self.league {
            league.receive(ctx, &mut self.simulation)?;
        }
        let frame_id = self.simulation.step(radio);
        // The image shows the world as this step left it: that is its capture; rendering
        // it is the camera's readout, part of the latency.
        ctx.begin_source(frame_id, stack::clock::monotonic_ns());
        if let Some(league) = &mut self.league {
            league.send(&self.simulation, &self.cameras, frame_id)?;
        }
        // The camera first: it is what the pipeline waits for. Rendered in place, in
        // the shared-memory sample vision reads.
        if let Some(camera) = &mut self.camera {
            let scene = self.simulation.scene();
            for renderer in &self.renderers {
                camera.publish(ctx, |image| renderer.render(&scene, frame_id, image))?;
            }
        }
        self.truth
            .publish(ctx, |truth| self.simulation.write_truth(truth))?;
        if let Some(output) = &mut self.feedback {
            output.publish(ctx, |feedback| self.simulation.write_feedback(feedback))?;
        }
        if let Some(referee) = &mut self.referee {
            referee.publish(ctx, |referee| self.simulation.write_referee(referee))?;
        }
        self.geometry.update_connections()?;
        Ok(())
    }
}

fn load_snapshot(path: &Path) -> Result<SimSnapshot> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    SimSnapshot::from_bytes(&bytes).with_context(|| format!("in {}", path.display()))
}

/// The simulation the match configuration describes. The built-in game controller
/// names us `[match] team_name` on our configured colour and the basic team on the
/// other, unless `[sim.referee]` names the teams; we then play the colour it names us.
fn setup(config: &MatchConfig, mut settings: SimConfig) -> Setup {
    let game = &config.game;
    let referee = &mut settings.referee;
    for (color, name) in [
        (TeamColor::Yellow, &mut referee.yellow_name),
        (TeamColor::Blue, &mut referee.blue_name),
    ] {
        if name.is_empty() {
            *name = if color == game.team_color {
                game.team_name.clone()
            } else {
                sim::referee::BASIC_TEAM_NAME.to_owned()
            };
        }
    }
    let mut names: RefereeFrame = bytemuck::Zeroable::zeroed();
    ipc_types::write_text(&mut names.yellow.name, &referee.yellow_name);
    ipc_types::write_text(&mut names.blue.name, &referee.blue_name);
    Setup {
        field: config.field.field(),
        robot: config.robot.clone(),
        our_color: game.our_color(Some(&names)),
        tick_s: config.camera.deadline_ns() as f64 / 1e9,
        config: settings,
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match &args.command {
        Some(Command::Samples(samples)) => samples_command::run(samples),
        None => run(&args),
    }
}

fn run(args: &Args) -> ExitCode {
    runtime::run_stage(
        StageId::Sim,
        &args.stage,
        |stage, settings: SimConfig| load_world(stage.config(), settings),
        |stage, world| sim_stage(stage, world, args),
    )
}

/// What the simulator loads before it opens a port: the setup, the cameras and their
/// renderers.
struct LoadedWorld {
    setup: Setup,
    cameras: Vec<CameraModel>,
    renderers: Vec<Renderer>,
}

fn load_world(config: &MatchConfig, settings: SimConfig) -> Result<LoadedWorld> {
    let setup = setup(config, settings);
    let camera = &config.camera;
    let cameras = CameraModel::layout(
        &setup.field,
        camera.count,
        camera.width,
        camera.height,
        camera.height_m,
    );
    let patterns = config.game.patterns.table();
    // With network vision there is no camera: nobody would look at its frames.
    let camera_frames = config.game.vision == VisionSource::Camera;
    let renderers = cameras
        .iter()
        .filter(|_| camera_frames)
        .map(|camera| {
            Renderer::new(
                &setup.field,
                camera,
                &setup.robot,
                &patterns,
                &setup.config.camera,
            )
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(|e| anyhow::anyhow!("in section [sim.camera]: {e}"))?;
    Ok(LoadedWorld {
        setup,
        cameras,
        renderers,
    })
}

/// Starts the world (resumed from the snapshot `--resume` names, if any: a standby
/// reads it when promoted, after the supervisor wrote it) and opens the ports.
fn sim_stage(stage: &mut runtime::Stage, world: LoadedWorld, args: &Args) -> Result<SimStage> {
    let LoadedWorld {
        setup,
        cameras,
        renderers,
    } = world;
    let config = stage.config().clone();
    let camera = &config.camera;
    let camera_frames = config.game.vision == VisionSource::Camera;
    let resume = args
        .resume
        .as_deref()
        .filter(|path| !args.stage.standby || path.exists());
    let simulation = match resume {
        Some(path) => {
            let snapshot = load_snapshot(path)?;
            let simulation = Simulation::resume(setup, &snapshot.truth, &snapshot.referee);
            tracing::info!(
                "resuming after camera frame {}",
                simulation.last_frame_id().unwrap_or_default()
            );
            simulation
        }
        None => Simulation::new(setup, stack::clock::unix_us()),
    };
    let mut geometry = stage.publish(&topics::GEOMETRY)?;
    geometry.send(FrameHeader::default(), |frame| {
        simulation.write_geometry(frame, &cameras)
    })?;
    stage.wake_every(Duration::from_nanos(camera.deadline_ns()));
    let league_config = &simulation.setup().config.league;
    let network =
        config.game.vision != VisionSource::Camera || config.game.referee == RefereeInput::Network;
    let realism = *simulation.realism();
    let league = (league_config.enabled || network)
        .then(|| League::open(league_config, realism, simulation.setup().config.seed))
        .transpose()?;
    let referee = (config.game.referee == RefereeInput::Sim)
        .then(|| stage.publish(&topics::REFEREE))
        .transpose()?;
    let team_server = open_team_server(&simulation);
    let mut operator: Input<OperatorFrame> = stage.subscribe(&topics::OPERATOR)?;
    // A restarted simulator does not carry out its predecessor's substitutions again.
    let (substitutions_done, cards_done) = operator
        .latest()?
        .map_or((0, [0; 2]), |o| (o.substitutions, o.yellow_cards));
    Ok(SimStage {
        simulation,
        league,
        cameras,
        renderers,
        radio: stage.subscribe(&topics::RADIO)?,
        last_radio: None,
        camera: camera_frames
            .then(|| stage.publish(&topics::CAMERA))
            .transpose()?,
        truth: stage.publish(&topics::TRUTH)?,
        referee,
        geometry,
        team_server,
        feedback: radio_is_built_in(&config)
            .then(|| stage.publish(&topics::FEEDBACK))
            .transpose()?,
        operator,
        substitutions_done,
        cards_done,
    })
}

/// The team port of the built-in game controller, if enabled. A port already taken
/// (another stack on this machine) leaves the match without one, said in the log.
fn open_team_server(simulation: &Simulation) -> Option<TeamServer> {
    let config = &simulation.setup().config;
    if !config.team_server.enabled {
        return None;
    }
    let referee = &config.referee;
    match TeamServer::start(
        &config.team_server,
        &referee.yellow_name,
        &referee.blue_name,
    ) {
        Ok(server) => {
            tracing::info!("team port listening on {}", server.address());
            Some(server)
        }
        Err(error) => {
            tracing::warn!(
                "team port {}: {error}; teams cannot connect to this game controller",
                config.team_server.address
            );
            None
        }
    }
}
