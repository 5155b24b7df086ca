//! The league's transport: UDP, mostly multicast, on an interface the team chooses.
//! Nothing leaves the machine unless asked: the interface defaults to 127.0.0.1 and a
//! loopback sender uses TTL 0 (delivered to this host only).

use std::io;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};

use socket2::{Domain, Protocol, Socket, Type};

/// The largest datagram the league's messages use.
pub const MAX_DATAGRAM: usize = 65_507;

/// Datagrams a stage takes from one socket in one wake-up: a flood of them cannot
/// starve the stage's other inputs or its heartbeat; the socket stays readable and the
/// rest come on the next wake-up.
pub const DATAGRAMS_PER_WAKE: usize = 32;

/// Where a multicast stream is: group, port and the local interface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MulticastAddress {
    /// The multicast group, e.g. 224.5.23.2.
    pub group: Ipv4Addr,
    /// The port, e.g. 10006.
    pub port: u16,
    /// The local interface's address (127.0.0.1 keeps it on this machine).
    pub interface: Ipv4Addr,
}

impl MulticastAddress {
    /// `group:port` on the loopback interface.
    pub fn loopback(group: Ipv4Addr, port: u16) -> Self {
        Self {
            group,
            port,
            interface: Ipv4Addr::LOCALHOST,
        }
    }
}

/// A socket that sends to a multicast group through one interface; TTL 0 on the
/// loopback interface, 1 elsewhere (the local network only).
pub fn multicast_sender(address: MulticastAddress) -> io::Result<(UdpSocket, SocketAddr)> {
    let socket = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    socket.set_multicast_if_v4(&address.interface)?;
    let ttl = if address.interface.is_loopback() {
        0
    } else {
        1
    };
    socket.set_multicast_ttl_v4(ttl)?;
    socket.set_multicast_loop_v4(true)?;
    socket.bind(&SocketAddr::V4(SocketAddrV4::new(address.interface, 0)).into())?;
    let socket: UdpSocket = socket.into();
    Ok((
        socket,
        SocketAddr::V4(SocketAddrV4::new(address.group, address.port)),
    ))
}

/// A non-blocking socket that receives a multicast group on one interface; several
/// receivers on one machine may share the port. It gets only the group it joined
/// (`IP_MULTICAST_ALL` off: Linux otherwise delivers every group any socket of the
/// host joined on that port).
pub fn multicast_receiver(address: MulticastAddress) -> io::Result<UdpSocket> {
    let socket = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    socket.set_reuse_address(true)?;
    socket.set_reuse_port(true)?;
    socket.bind(&SocketAddr::V4(SocketAddrV4::new(address.group, address.port)).into())?;
    socket.join_multicast_v4(&address.group, &address.interface)?;
    #[cfg(target_os = "linux")]
    socket.set_multicast_all_v4(false)?;
    socket.set_nonblocking(true)?;
    Ok(socket.into())
}

/// A non-blocking socket that receives unicast datagrams at `address`.
pub fn unicast_receiver(address: SocketAddr) -> io::Result<UdpSocket> {
    let socket = UdpSocket::bind(address)?;
    socket.set_nonblocking(true)?;
    Ok(socket)
}

/// Hands the datagrams waiting on a non-blocking `socket`, at most `max`, to `each`
/// with their sender; returns how many.
pub fn drain(
    socket: &UdpSocket,
    buffer: &mut [u8],
    max: usize,
    mut each: impl FnMut(&[u8], SocketAddr),
) -> io::Result<usize> {
    let mut count = 0;
    while count < max {
        match socket.recv_from(buffer) {
            Ok((len, from)) => {
                each(&buffer[..len], from);
                count += 1;
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
            Err(e) => return Err(e),
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multicast_on_loopback_reaches_every_receiver() {
        // A port of this test's own; the group is the league's vision group.
        let address = MulticastAddress::loopback(Ipv4Addr::new(224, 5, 23, 2), 47_113);
        let first = multicast_receiver(address).expect("receiver");
        let second = multicast_receiver(address).expect("second receiver");
        let (sender, to) = multicast_sender(address).expect("sender");
        sender.send_to(b"hello", to).expect("send");
        let mut buffer = [0u8; 64];
        for receiver in [&first, &second] {
            receiver
                .set_read_timeout(Some(std::time::Duration::from_secs(2)))
                .expect("timeout");
            receiver.set_nonblocking(false).expect("blocking");
            let len = receiver.recv(&mut buffer).expect("datagram");
            assert_eq!(&buffer[..len], b"hello");
        }
    }

    #[test]
    fn drain_takes_everything_waiting() {
        let receiver = unicast_receiver("127.0.0.1:0".parse().expect("address")).expect("bind");
        let to = receiver.local_addr().expect("address");
        let sender = UdpSocket::bind("127.0.0.1:0").expect("sender");
        for n in 0..3u8 {
            sender.send_to(&[n], to).expect("send");
        }
        let mut seen = Vec::new();
        let mut buffer = [0u8; 16];
        let from = sender.local_addr().expect("address");
        // Loopback UDP queues a datagram at the receiver before send returns.
        let count = drain(&receiver, &mut buffer, 16, |d, by| {
            assert_eq!(by, from);
            seen.push(d[0]);
        })
        .expect("drain");
        assert_eq!((count, seen), (3, vec![0, 1, 2]));
        assert_eq!(
            drain(&receiver, &mut buffer, 16, |_, _| {}).expect("drain"),
            0
        );
    }

    #[test]
    fn drain_takes_at_most_its_share_and_leaves_the_rest() {
        let receiver = unicast_receiver("127.0.0.1:0".parse().expect("address")).expect("bind");
        let to = receiver.local_addr().expect("address");
        let sender = UdpSocket::bind("127.0.0.1:0").expect("sender");
        for n in 0..5u8 {
            sender.send_to(&[n], to).expect("send");
        }
        let mut buffer = [0u8; 16];
        let mut seen = Vec::new();
        assert_eq!(
            drain(&receiver, &mut buffer, 3, |d, _| seen.push(d[0])).expect("drain"),
            3
        );
        assert_eq!(
            drain(&receiver, &mut buffer, 3, |d, _| seen.push(d[0])).expect("drain"),
            2
        );
        assert_eq!(seen, [0, 1, 2, 3, 4]);
    }

    #[test]
    fn a_receiver_gets_only_the_group_it_joined() {
        // Two groups on one port: a receiver bound to its group, with IP_MULTICAST_ALL
        // off, gets its own group's datagrams only.
        let port = 47_117;
        let vision = MulticastAddress::loopback(Ipv4Addr::new(224, 5, 23, 2), port);
        let other = MulticastAddress::loopback(Ipv4Addr::new(224, 5, 23, 9), port);
        let receiver = multicast_receiver(vision).expect("receiver");
        let _other_receiver = multicast_receiver(other).expect("other receiver");
        let (sender, to_other) = multicast_sender(other).expect("sender");
        sender.send_to(b"other", to_other).expect("send");
        let (sender, to_vision) = multicast_sender(vision).expect("sender");
        sender.send_to(b"vision", to_vision).expect("send");
        receiver.set_nonblocking(false).expect("blocking");
        receiver
            .set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .expect("timeout");
        let mut buffer = [0u8; 64];
        let len = receiver.recv(&mut buffer).expect("datagram");
        assert_eq!(&buffer[..len], b"vision");
    }
}
