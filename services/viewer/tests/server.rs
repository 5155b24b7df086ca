//! The viewer's HTTP server over real TCP on 127.0.0.1, without the pipeline: the
//! request head's deadline, the per-address share of the connection slots, and the
//! `Host` and `Origin` checks that keep other web pages from reading the match.

use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpStream};
use std::sync::Arc;
use std::time::{Duration, Instant};

use viewer::Hub;
use viewer::hosts::HostPort;
use viewer::server::{self, MAX_PER_ADDRESS, ServerConfig};

/// Longest a test waits for an answer that should come at once.
const PATIENCE: Duration = Duration::from_secs(10);

/// A server on an ephemeral loopback port; its address.
fn start(config: ServerConfig) -> SocketAddr {
    let hub = Hub::new(16);
    let config = ServerConfig {
        address: SocketAddr::from((Ipv4Addr::LOCALHOST, 0)),
        ..config
    };
    server::spawn(config, Arc::clone(&hub))
        .expect("server thread")
        .expect("an ephemeral port is free")
}

/// A connection to `server` from the loopback address `from`.
fn connect_from(from: Ipv4Addr, server: SocketAddr) -> TcpStream {
    let socket =
        socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).expect("socket");
    socket
        .bind(&SocketAddr::from((from, 0)).into())
        .expect("bind the client's address");
    socket.connect(&server.into()).expect("connect");
    let stream: TcpStream = socket.into();
    stream
        .set_read_timeout(Some(PATIENCE))
        .expect("read timeout");
    stream
}

/// A GET of `path` with `headers` (each ending in CRLF).
fn request(path: &str, headers: &str) -> String {
    format!("GET {path} HTTP/1.1\r\n{headers}\r\n")
}

/// Sends `request` on `stream` and reads the status code of the answer; `None` when the
/// server closed the connection without one.
fn status_on(mut stream: TcpStream, request: &str) -> Option<u16> {
    // A server that closes at once may reset the connection before all is written.
    let _ = stream.write_all(request.as_bytes());
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n") {
        match stream.read(&mut byte) {
            Ok(0) => break,
            Ok(_) => head.push(byte[0]),
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(error) if error.kind() == ErrorKind::ConnectionReset => break,
            Err(error) => panic!("reading the answer: {error}"),
        }
    }
    let line = String::from_utf8_lossy(&head);
    if line.is_empty() {
        return None;
    }
    Some(
        line.split_whitespace()
            .nth(1)
            .and_then(|code| code.parse().ok())
            .unwrap_or_else(|| panic!("not an HTTP status line: {line:?}")),
    )
}

/// The status of `request` sent from 127.0.0.1.
fn status(server: SocketAddr, request: &str) -> Option<u16> {
    status_on(connect_from(Ipv4Addr::LOCALHOST, server), request)
}

fn host(server: SocketAddr) -> String {
    format!("Host: {server}\r\n")
}

fn upgrade(server: SocketAddr, origin: &str) -> String {
    request(
        "/ws",
        &format!(
            "{}Origin: {origin}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n",
            host(server)
        ),
    )
}

#[test]
fn a_slow_client_loses_its_slot_at_the_head_deadline() {
    let server = start(ServerConfig {
        head_deadline: Duration::from_millis(300),
        ..ServerConfig::default()
    });
    // Every byte comes well within the deadline of the one before, but the whole head
    // would take seconds.
    let head = request(
        "/snapshot.json",
        &format!("{}User-Agent: one byte at a time\r\n", host(server)),
    );
    let mut stream = connect_from(Ipv4Addr::LOCALHOST, server);
    stream
        .set_read_timeout(Some(Duration::from_millis(50)))
        .expect("read timeout");
    let mut sent = 0;
    let mut answer = Vec::new();
    let mut chunk = [0u8; 256];
    let started = Instant::now();
    while sent < head.len() {
        assert!(started.elapsed() < PATIENCE, "the server never let go");
        if stream.write_all(&head.as_bytes()[sent..=sent]).is_err() {
            break;
        }
        sent += 1;
        match stream.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => {
                answer.extend_from_slice(&chunk[..n]);
                break;
            }
            Err(error) if matches!(error.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => break,
        }
    }
    stream.set_read_timeout(Some(PATIENCE)).expect("timeout");
    let _ = stream.read_to_end(&mut answer);
    let answer = String::from_utf8_lossy(&answer);
    assert!(sent < head.len(), "the whole head got through: {answer:?}");
    assert!(answer.starts_with("HTTP/1.1 408 "), "{answer:?}");
    // The next client is served as usual.
    assert_eq!(status(server, &request("/", &host(server))), Some(200));
}

#[test]
fn one_address_cannot_take_every_slot() {
    // Idle connections keep their slots for this long.
    let server = start(ServerConfig {
        head_deadline: Duration::from_secs(600),
        ..ServerConfig::default()
    });
    let page = request("/", &host(server));
    let mut held: Vec<TcpStream> = (0..MAX_PER_ADDRESS)
        .map(|_| connect_from(Ipv4Addr::LOCALHOST, server))
        .collect();
    assert_eq!(status(server, &page), None, "one more from 127.0.0.1");
    let other = Ipv4Addr::new(127, 0, 0, 2);
    assert_eq!(status_on(connect_from(other, server), &page), Some(200));

    // A client that leaves gives its slot back.
    drop(held.pop());
    let started = Instant::now();
    while status(server, &page) != Some(200) {
        assert!(started.elapsed() < PATIENCE, "the slot never came back");
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(held);
}

#[test]
fn a_foreign_origin_is_refused() {
    let server = start(ServerConfig::default());
    let ours = format!("http://{server}");
    assert_eq!(status(server, &upgrade(server, &ours)), Some(101));
    for foreign in [
        "http://evil.example",
        &format!("http://evil.example:{}", server.port()),
        "null",
    ] {
        assert_eq!(
            status(server, &upgrade(server, foreign)),
            Some(403),
            "{foreign}"
        );
        for path in ["/events", "/snapshot.json", "/"] {
            let with_origin = request(path, &format!("{}Origin: {foreign}\r\n", host(server)));
            assert_eq!(status(server, &with_origin), Some(403), "{path} {foreign}");
        }
    }
    // Tools and the page itself send no Origin.
    for path in ["/events", "/snapshot.json", "/"] {
        assert_eq!(
            status(server, &request(path, &host(server))),
            Some(200),
            "{path}"
        );
    }
}

#[test]
fn a_request_for_another_host_is_refused() {
    let server = start(ServerConfig {
        allowed_hosts: vec![HostPort::parse("team-pc.local").expect("name")],
        ..ServerConfig::default()
    });
    let port = server.port();
    for name in ["127.0.0.1", "localhost", "[::1]", "team-pc.local"] {
        let page = request("/", &format!("Host: {name}:{port}\r\n"));
        assert_eq!(status(server, &page), Some(200), "{name}");
    }
    for foreign in [
        format!("evil.example:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        "127.0.0.1".to_owned(),
        format!("team-pc.local:{}", port.wrapping_add(1)),
    ] {
        for path in ["/", "/snapshot.json", "/events"] {
            let foreign_host = request(path, &format!("Host: {foreign}\r\n"));
            assert_eq!(status(server, &foreign_host), Some(403), "{path} {foreign}");
        }
    }
    assert_eq!(status(server, &request("/", "")), Some(400), "no Host");
}
