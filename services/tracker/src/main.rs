//! The tracker stage: wakes on every detection frame of our vision (or on every
//! ssl-vision datagram), filters, and publishes the world in our frame. With the game
//! controller on the network it also publishes its referee state, and with an external
//! world the geometry it receives.

use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::Parser;
use ipc_types::{
    DetectionFrame, FrameHeader, GeometryFrame, RefereeFrame, StageId, TeamColor, WorldFrame,
};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use ssl_proto::decode::{PacketError, RefereeDecoder, TrackedDecoder, VisionDecoder};
use ssl_proto::udp;
use stack::config::{GameConfig, RefereeInput, VisionSource, WorldSource};
use tracker::{Detections, NetworkInputs, Tracker, TrackerConfig};

#[derive(Parser)]
#[command(about = "Detections to the tracked world")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

/// Where detections come from.
enum VisionInput {
    /// Our vision stage: every frame (one per camera).
    Topic(Input<DetectionFrame>),
    /// ssl-vision packets.
    Network {
        socket: UdpSocket,
        decoder: VisionDecoder,
    },
    /// A tracker's packets: the world already filtered.
    Tracked {
        socket: UdpSocket,
        decoder: TrackedDecoder,
    },
}

/// Where the referee's state comes from.
enum RefereeIn {
    /// The topic, published by the simulator.
    Topic(Input<RefereeFrame>),
    /// The game controller's packets, which this stage publishes on the topic.
    Network {
        socket: UdpSocket,
        decoder: RefereeDecoder,
        output: Box<Output<RefereeFrame>>,
        /// The last frame decoded.
        latest: Option<Box<RefereeFrame>>,
    },
}

impl RefereeIn {
    /// Who we are now: our colour (the one the game controller names us, else the
    /// configured one) and whether blue defends the positive half.
    fn identity(&mut self, game: &GameConfig) -> Result<(TeamColor, bool)> {
        let latest = match self {
            Self::Topic(input) => input.latest()?,
            Self::Network { latest, .. } => latest.as_deref(),
        };
        Ok((
            game.our_color(latest),
            latest.is_some_and(|r| r.blue_team_on_positive_half != 0),
        ))
    }
}

struct TrackerStage {
    tracker: Tracker,
    /// Who we are: our name, and our colour where no controller names us.
    game: GameConfig,
    vision: VisionInput,
    vision_trigger: usize,
    referee: RefereeIn,
    referee_trigger: Option<usize>,
    /// Geometry from the topic (the simulator's), with the last one taken ...
    geometry_in: Option<(Input<GeometryFrame>, u64)>,
    /// ... or from the network, published for every stage when the world is external.
    geometry_out: Option<Output<GeometryFrame>>,
    world: Output<WorldFrame>,
    /// Which senders are taken.
    network: NetworkInputs,
    buffer: Vec<u8>,
}

impl TrackerStage {
    fn follow_geometry(&mut self) -> Result<()> {
        if let Some((input, seen)) = &mut self.geometry_in
            && let Some(geometry) = input.latest()?
            && geometry.header.publish_time_ns != *seen
        {
            *seen = geometry.header.publish_time_ns;
            self.tracker.set_geometry(geometry)?;
        }
        Ok(())
    }

    fn receive_vision(&mut self, ctx: &mut Context) -> Result<()> {
        let (our_color, blue_on_positive_half) = self.referee.identity(&self.game)?;
        let Self {
            tracker,
            vision,
            geometry_out,
            world,
            network,
            buffer,
            ..
        } = self;
        let mut track = |ctx: &mut Context, tracker: &mut Tracker, detections: &Detections| {
            tracker.update(detections);
            let tracker = &*tracker;
            world.publish(ctx, |world| {
                tracker.write_world(our_color, blue_on_positive_half, world);
            })
        };
        match vision {
            VisionInput::Topic(input) => {
                input.take_each(ctx, |ctx, frame| {
                    track(ctx, tracker, &Detections::from(frame))
                })?;
            }
            VisionInput::Network { socket, decoder } => {
                let received_ns = stack::clock::monotonic_ns();
                let packets = receive(
                    socket,
                    buffer,
                    ("vision", "vision_sources"),
                    |datagram, from| {
                        network
                            .takes_vision_from(from.ip())
                            .then(|| decoder.decode_from(datagram, from, received_ns))
                    },
                )?;
                for packet in packets {
                    let packet = match packet {
                        Ok(packet) => packet,
                        Err(error) => {
                            ctx.reject(&error);
                            continue;
                        }
                    };
                    // Each ball or robot left out counts as a rejected input, and says why.
                    for error in packet.dropped {
                        ctx.reject(&anyhow::Error::from(error).context("dropped"));
                    }
                    if let Some(geometry) = packet.geometry {
                        tracker.set_geometry(&geometry)?;
                        if let Some(output) = geometry_out {
                            output.send(FrameHeader::default(), |frame| {
                                let header = frame.header;
                                *frame = geometry;
                                frame.header = header;
                            })?;
                        }
                    }
                    if let Some(frame) = packet.detections {
                        let source = frame.header;
                        ctx.begin_source(source.camera_frame_id, source.capture_time_ns);
                        track(ctx, tracker, &Detections::from(&frame))?;
                    }
                }
            }
            VisionInput::Tracked { socket, decoder } => {
                let received_ns = stack::clock::monotonic_ns();
                let packets = receive(
                    socket,
                    buffer,
                    ("tracked", "vision_sources"),
                    |datagram, from| {
                        network
                            .takes_vision_from(from.ip())
                            .then(|| decoder.decode(datagram, received_ns))
                    },
                )?;
                for packet in packets {
                    let tracked = match packet {
                        Ok(tracked) => tracked,
                        Err(error) => {
                            ctx.reject(&error);
                            continue;
                        }
                    };
                    for error in &tracked.dropped {
                        ctx.reject(&anyhow::anyhow!("dropped {error}"));
                    }
                    // The packet carries no capture time of ours: it is as old as its
                    // arrival.
                    ctx.begin_source(u64::from(tracked.frame_number), received_ns);
                    world.publish(ctx, |world| {
                        tracker::write_tracked_world(
                            &tracked,
                            our_color,
                            blue_on_positive_half,
                            received_ns,
                            world,
                        );
                    })?;
                }
            }
        }
        Ok(())
    }

    fn receive_referee(&mut self, ctx: &mut Context) -> Result<()> {
        let RefereeIn::Network {
            socket,
            decoder,
            output,
            latest,
        } = &mut self.referee
        else {
            return Ok(());
        };
        let network = &self.network;
        let frames = receive(
            socket,
            &mut self.buffer,
            ("referee", "referee_sources"),
            |datagram, from| {
                network
                    .takes_referee_from(from.ip())
                    .then(|| decoder.decode_from(datagram, from, stack::clock::monotonic_ns()))
            },
        )?;
        for frame in frames {
            match frame {
                Ok(frame) => {
                    output.send(FrameHeader::default(), |out| *out = frame)?;
                    *latest = Some(Box::new(frame));
                }
                Err(error) => ctx.reject(&error),
            }
        }
        Ok(())
    }
}

/// The datagrams waiting at `socket` (at most a wake-up's worth), each decoded by
/// `decode`, which returns `None` for a sender `[tracker.network]` does not take; such
/// a `what` packet is an error naming the sender and the `sources` setting.
fn receive<T>(
    socket: &UdpSocket,
    buffer: &mut [u8],
    (what, sources): (&str, &str),
    mut decode: impl FnMut(&[u8], SocketAddr) -> Option<Result<T, PacketError>>,
) -> Result<Vec<Result<T>>> {
    let mut packets = Vec::new();
    udp::drain(socket, buffer, udp::DATAGRAMS_PER_WAKE, |datagram, from| {
        packets.push(match decode(datagram, from) {
            Some(packet) => packet.map_err(anyhow::Error::from),
            None => Err(anyhow::anyhow!(
                "{what} packet from {from}, not a configured source (tracker.network.{sources})"
            )),
        });
    })?;
    Ok(packets)
}

impl Handler for TrackerStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        self.follow_geometry()?;
        match wake {
            Wake::Input(index) if index == self.vision_trigger => self.receive_vision(ctx),
            Wake::Input(index) if Some(index) == self.referee_trigger => self.receive_referee(ctx),
            _ => Ok(()),
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Tracker,
        &args.stage,
        |stage, settings: TrackerConfig| {
            let config = stage.config();
            if config.game.vision == VisionSource::Camera {
                stage.hold_trigger(&topics::DETECTIONS, &topics::WORLD)?;
            }
            let tracker = Tracker::new(&settings, &config.field.field(), &config.field.ball)?;
            Ok((tracker, settings))
        },
        |stage, (tracker, settings)| {
            let config = stage.config().clone();
            let field = config.field.field();
            let network = &settings.network;
            let interface = network.interface;
            let game = &config.game;
            let (vision, vision_trigger) = match game.vision {
                VisionSource::Tracked => {
                    let (group, port) = (network.tracked_group, network.tracked_port);
                    let socket = udp::multicast_receiver(udp::MulticastAddress {
                        group,
                        port,
                        interface,
                    })
                    .with_context(|| format!("joining {group}:{port} on {interface}"))?;
                    let trigger = stage.wake_on_socket(&socket)?;
                    let decoder = TrackedDecoder::new(&field, network.tracked_uuid.clone());
                    (VisionInput::Tracked { socket, decoder }, trigger)
                }
                VisionSource::Camera => (
                    VisionInput::Topic(stage.subscribe(&topics::DETECTIONS)?),
                    stage.wake_on(&topics::DETECTIONS)?,
                ),
                VisionSource::Network => {
                    let port = network.vision_port_for(game.world);
                    let group = network.vision_group;
                    let socket = udp::multicast_receiver(udp::MulticastAddress {
                        group,
                        port,
                        interface,
                    })
                    .with_context(|| format!("joining {group}:{port} on {interface}"))?;
                    let trigger = stage.wake_on_socket(&socket)?;
                    let decoder = VisionDecoder::new(&field);
                    (VisionInput::Network { socket, decoder }, trigger)
                }
            };
            let (referee, referee_trigger) = match game.referee {
                RefereeInput::Sim => (RefereeIn::Topic(stage.subscribe(&topics::REFEREE)?), None),
                RefereeInput::Network => {
                    let (group, port) = (network.referee_group, network.referee_port);
                    let socket = udp::multicast_receiver(udp::MulticastAddress {
                        group,
                        port,
                        interface,
                    })
                    .with_context(|| format!("joining {group}:{port} on {interface}"))?;
                    let trigger = stage.wake_on_socket(&socket)?;
                    let input = RefereeIn::Network {
                        socket,
                        decoder: RefereeDecoder::new(&field),
                        output: Box::new(stage.publish(&topics::REFEREE)?),
                        latest: None,
                    };
                    (input, Some(trigger))
                }
            };
            let external = game.world == WorldSource::External;
            let geometry_in = match external {
                false => Some((stage.subscribe(&topics::GEOMETRY)?, 0)),
                true => None,
            };
            Ok(TrackerStage {
                tracker,
                game: game.clone(),
                vision,
                vision_trigger,
                referee,
                referee_trigger,
                geometry_in,
                geometry_out: external
                    .then(|| stage.publish(&topics::GEOMETRY))
                    .transpose()?,
                world: stage.publish(&topics::WORLD)?,
                network: network.clone(),
                buffer: vec![0; udp::MAX_DATAGRAM],
            })
        },
    )
}
