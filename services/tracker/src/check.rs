//! `tracker --check-match`: before kickoff, are the league's packets arriving where the
//! match will listen, and does the tracker take them? Each network input of the match
//! is listened to for [`LISTEN`], decoded as the stage decodes it, and summed up.

use std::collections::BTreeSet;
use std::net::{IpAddr, SocketAddr};
use std::time::{Duration, Instant};

use ssl_proto::decode::{PacketError, RefereeDecoder, TrackedDecoder, VisionDecoder};
use ssl_proto::udp::{self, MulticastAddress};
use stack::MatchConfig;
use stack::config::{MatchCheck, RefereeInput, VisionSource};

use crate::TrackerConfig;

/// How long each input is listened to.
pub const LISTEN: Duration = Duration::from_secs(2);

/// The checks of every network input the match `config` uses.
pub fn network_inputs(settings: &TrackerConfig, config: &MatchConfig) -> Vec<MatchCheck> {
    let network = &settings.network;
    let field = config.field.field();
    let interface = network.interface;
    let at = |group, port| MulticastAddress {
        group,
        port,
        interface,
    };
    let (vision_group, vision_port) = match config.game.vision {
        VisionSource::Tracked => (network.tracked_group, network.tracked_port),
        _ => (
            network.vision_group,
            network.vision_port_for(config.game.world),
        ),
    };
    let named = |what: &str, address: &MulticastAddress| {
        format!("{what} {}:{} on {interface}", address.group, address.port)
    };
    std::thread::scope(|scope| {
        let mut listening = Vec::new();
        let vision = at(vision_group, vision_port);
        match config.game.vision {
            VisionSource::Camera => {}
            VisionSource::Network => {
                let field = field.clone();
                listening.push((
                    named("vision", &vision),
                    scope.spawn(move || {
                        let mut decoder = VisionDecoder::new(&field);
                        let mut cameras = BTreeSet::new();
                        listen("vision", vision, |bytes, _| {
                            let packet = decoder.decode(bytes, stack::clock::monotonic_ns())?;
                            if let Some(detections) = &packet.detections {
                                cameras.insert(detections.camera_id);
                            }
                            Ok(())
                        })
                        .and_then(|heard| {
                            let cameras: Vec<String> = cameras.iter().map(u32::to_string).collect();
                            match cameras.is_empty() {
                                true => Err(format!("{heard}, but no detections")),
                                false => Ok(format!("{heard}; cameras {}", cameras.join(", "))),
                            }
                        })
                    }),
                ));
            }
            VisionSource::Tracked => {
                let (field, uuid) = (field.clone(), network.tracked_uuid.clone());
                listening.push((
                    named("tracked vision", &vision),
                    scope.spawn(move || {
                        let mut decoder = TrackedDecoder::new(&field, uuid);
                        listen("tracked vision", vision, |bytes, _| {
                            decoder
                                .decode(bytes, stack::clock::monotonic_ns())
                                .map(drop)
                        })
                    }),
                ));
            }
        }
        if config.game.referee == RefereeInput::Network {
            let referee = at(network.referee_group, network.referee_port);
            let field = field.clone();
            listening.push((
                named("referee", &referee),
                scope.spawn(move || {
                    let mut decoder = RefereeDecoder::new(&field);
                    listen("referee", referee, |bytes, from| {
                        decoder
                            .decode_from(bytes, from, stack::clock::monotonic_ns())
                            .map(drop)
                    })
                }),
            ));
        }
        listening
            .into_iter()
            .map(|(what, handle)| match handle.join() {
                Ok(Ok(found)) => MatchCheck::ok(what, found),
                Ok(Err(why)) => MatchCheck::failed(what, why),
                Err(_) => MatchCheck::failed(what, "the check itself failed"),
            })
            .collect()
    })
}

/// Listens at `address` for [`LISTEN`], handing every datagram to `take`; says how
/// many came from whom and how many were taken, or why none was.
fn listen(
    what: &str,
    address: MulticastAddress,
    mut take: impl FnMut(&[u8], SocketAddr) -> Result<(), PacketError>,
) -> Result<String, String> {
    let socket = udp::multicast_receiver(address).map_err(|e| format!("cannot listen: {e}"))?;
    socket
        .set_nonblocking(false)
        .and_then(|()| socket.set_read_timeout(Some(Duration::from_millis(50))))
        .map_err(|e| format!("cannot listen: {e}"))?;
    let mut buffer = vec![0; udp::MAX_DATAGRAM];
    let (mut taken, mut refused) = (0u32, 0u32);
    let mut first_refusal = None;
    let mut senders = BTreeSet::<IpAddr>::new();
    let deadline = Instant::now() + LISTEN;
    while Instant::now() < deadline {
        match socket.recv_from(&mut buffer) {
            Ok((length, from)) => {
                senders.insert(from.ip());
                match take(&buffer[..length], from) {
                    Ok(()) => taken += 1,
                    Err(why) => {
                        refused += 1;
                        first_refusal.get_or_insert(why.to_string());
                    }
                }
            }
            Err(error)
                if matches!(
                    error.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(error) => return Err(format!("receiving: {error}")),
        }
    }
    let senders: Vec<String> = senders.iter().map(IpAddr::to_string).collect();
    let seconds = LISTEN.as_secs_f64();
    match (taken, first_refusal) {
        (0, None) => Err(format!("no {what} packet in {seconds} s")),
        (0, Some(why)) => Err(format!(
            "{refused} packets from {} in {seconds} s, none taken: {why}",
            senders.join(", ")
        )),
        (_, refusal) => Ok(format!(
            "{taken} packets taken in {seconds} s from {}{}",
            senders.join(", "),
            refusal.map_or_else(String::new, |why| format!(" ({refused} refused: {why})"))
        )),
    }
}
