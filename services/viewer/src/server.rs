//! The HTTP side: one page with its script and style (embedded, no CDN), a WebSocket
//! stream (`/ws`), the same stream as server-sent events (`/events`) and the newest
//! state as one JSON document (`/snapshot.json`). A thread per connection; the stage
//! thread only ever touches the [`Hub`].
//!
//! The plans it serves are the team's: it answers only requests naming its own address
//! and coming from its own page (see [`crate::hosts`]). Connections are bounded in all
//! and per peer address, and a request head has one deadline from the connection, so
//! neither one client nor a slow one can take the slots a match needs.

use std::collections::HashMap;
use std::io::{ErrorKind, Read, Write};
use std::net::{IpAddr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result, bail};
use crossbeam::channel::RecvTimeoutError;
use tracing::{info, warn};
use tungstenite::protocol::{Role, WebSocket};

use crate::DEFAULT_PORT;
use crate::hosts::{HostPort, Hosts};
use crate::hub::{Hub, Kind, Message, Subscription};

/// The page.
pub const INDEX_HTML: &str = include_str!("../web/index.html");
/// Its script.
pub const VIEWER_JS: &str = include_str!("../web/viewer.js");
/// Its style.
pub const VIEWER_CSS: &str = include_str!("../web/viewer.css");

/// A client that takes no data for this long is disconnected.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);

/// How long a client has from its connection to the end of its request head, however
/// it spreads its bytes; [`ServerConfig::head_deadline`] by default.
pub const HEAD_DEADLINE: Duration = Duration::from_secs(5);

/// Longest request head accepted.
const MAX_HEAD: usize = 8 * 1024;

/// Connections handled at once (page loads and streams); more are closed at once.
pub const MAX_CONNECTIONS: usize = 64;

/// Connections one peer address may hold at once; more from it are closed at once, so
/// that one client cannot take every slot.
pub const MAX_PER_ADDRESS: usize = 8;

/// A stream sends a keep-alive after this long without messages.
const KEEP_ALIVE: Duration = Duration::from_secs(2);

/// What the server needs to know.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Where to listen.
    pub address: SocketAddr,
    /// Highest world-frame rate per client, Hz.
    pub max_rate_hz: f64,
    /// Names answered besides the listening address, `localhost` and loopback IPs
    /// (see [`Hosts`]); none by default.
    pub allowed_hosts: Vec<HostPort>,
    /// How long a client has to send its request head, from its connection (at most an
    /// hour); [`HEAD_DEADLINE`] by default.
    pub head_deadline: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            address: SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)),
            max_rate_hz: 60.0,
            allowed_hosts: Vec::new(),
            head_deadline: HEAD_DEADLINE,
        }
    }
}

/// Listens on `config.address` on a thread of its own and serves until the process
/// ends. Returns the address bound (with the port chosen for port 0) when the first
/// attempt to listen succeeds. Otherwise `None`, and the address is retried every two
/// seconds: the viewer stays a healthy stage and never stops the match.
pub fn spawn(config: ServerConfig, hub: Arc<Hub>) -> Result<Option<SocketAddr>> {
    let listener = TcpListener::bind(config.address).ok();
    let bound = listener.as_ref().and_then(|l| l.local_addr().ok());
    if let Some(bound) = bound {
        info!("viewer at http://{bound}/");
    }
    std::thread::Builder::new()
        .name("viewer-http".into())
        .spawn(move || {
            let listener = listener.unwrap_or_else(|| bind(config.address));
            accept_loop(&listener, &config, &hub);
        })
        .context("starting the HTTP thread")?;
    Ok(bound)
}

/// What every client thread shares.
struct Shared {
    hub: Arc<Hub>,
    hosts: Hosts,
    max_rate_hz: f64,
}

fn accept_loop(listener: &TcpListener, config: &ServerConfig, hub: &Arc<Hub>) {
    let listen = listener.local_addr().unwrap_or(config.address);
    let shared = Arc::new(Shared {
        hub: Arc::clone(hub),
        hosts: Hosts::new(listen, &config.allowed_hosts),
        max_rate_hz: config.max_rate_hz,
    });
    let head_deadline = config.head_deadline.min(Duration::from_secs(3600));
    let slots = Slots::new(MAX_CONNECTIONS, MAX_PER_ADDRESS);
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(stream) => stream,
            Err(error) => {
                warn!("accepting a connection: {error}");
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        let deadline = Instant::now() + head_deadline;
        let slot = stream
            .peer_addr()
            .ok()
            .and_then(|peer| slots.take(peer.ip()));
        let Some(slot) = slot else {
            let _ = stream.shutdown(Shutdown::Both);
            continue;
        };
        let shared = Arc::clone(&shared);
        let spawned = spawn_client(slot, move || {
            if let Err(error) = handle(stream, &shared, deadline) {
                tracing::debug!("client: {error:#}");
            }
        });
        if let Err(error) = spawned {
            warn!("no thread for a client: {error}");
        }
    }
}

/// Runs `serve` on a thread of its own that holds `slot`, so the slot is given back
/// however the thread ends, a panic included, and also when no thread could be started.
fn spawn_client(
    slot: Slot,
    serve: impl FnOnce() + Send + 'static,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("viewer-client".into())
        .spawn(move || {
            let _slot = slot;
            serve();
        })
}

/// The connection slots: how many are open, in all and from each peer address.
struct Slots {
    max_total: usize,
    max_per_address: usize,
    open: Mutex<OpenCounts>,
}

#[derive(Default)]
struct OpenCounts {
    total: usize,
    by_address: HashMap<IpAddr, usize>,
}

/// One open connection's slot, given back when dropped.
struct Slot {
    slots: Arc<Slots>,
    address: IpAddr,
}

impl Slots {
    fn new(max_total: usize, max_per_address: usize) -> Arc<Self> {
        Arc::new(Self {
            max_total,
            max_per_address,
            open: Mutex::new(OpenCounts::default()),
        })
    }

    fn lock(&self) -> MutexGuard<'_, OpenCounts> {
        // Nothing panics while the counts are held; keep going regardless.
        self.open
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// A slot for a connection from `address`; `None` when every slot is taken or
    /// `address` holds its share.
    fn take(self: &Arc<Self>, address: IpAddr) -> Option<Slot> {
        // A dual-stack listener sees IPv4 peers as IPv4-mapped IPv6 addresses.
        let address = address.to_canonical();
        let mut open = self.lock();
        let from_address = open.by_address.get(&address).copied().unwrap_or(0);
        if open.total >= self.max_total || from_address >= self.max_per_address {
            return None;
        }
        open.total += 1;
        open.by_address.insert(address, from_address + 1);
        Some(Slot {
            slots: Arc::clone(self),
            address,
        })
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut open = self.slots.lock();
        open.total = open.total.saturating_sub(1);
        if let Some(count) = open.by_address.get_mut(&self.address) {
            *count = count.saturating_sub(1);
            if *count == 0 {
                open.by_address.remove(&self.address);
            }
        }
    }
}

fn bind(address: SocketAddr) -> TcpListener {
    let mut attempts = 0u32;
    loop {
        match TcpListener::bind(address) {
            Ok(listener) => {
                let bound = listener.local_addr().unwrap_or(address);
                info!("viewer at http://{bound}/");
                return listener;
            }
            Err(error) => {
                if attempts.is_multiple_of(30) {
                    warn!("cannot listen on {address} ({error}); retrying every 2 s");
                }
                attempts += 1;
                std::thread::sleep(Duration::from_secs(2));
            }
        }
    }
}

/// A parsed request: path, query and the headers the server looks at.
struct Request {
    path: String,
    query: String,
    host: String,
    origin: Option<String>,
    upgrade_websocket: bool,
    websocket_key: Option<String>,
}

/// Why a request head was not read; answered with its status unless the client left.
#[derive(Debug)]
enum HeadError {
    /// The client closed the connection first.
    Closed,
    /// The head did not arrive by the deadline.
    Late,
    /// Not a request the server reads.
    Bad(String),
}

/// Reads a request head that must be complete by `deadline`: each read may wait only
/// for what is left of it, so trickling bytes does not keep a connection.
fn read_request(stream: &mut TcpStream, deadline: Instant) -> Result<Request, HeadError> {
    let mut head = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(HeadError::Late);
        }
        stream
            .set_read_timeout(Some(left))
            .map_err(|error| HeadError::Bad(format!("setting the read timeout: {error}")))?;
        let n = match stream.read(&mut chunk) {
            Ok(0) => return Err(HeadError::Closed),
            Ok(n) => n,
            Err(error) if error.kind() == ErrorKind::Interrupted => continue,
            Err(error) if matches!(error.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Err(HeadError::Late);
            }
            Err(_) => return Err(HeadError::Closed),
        };
        // The end of the head may straddle two reads.
        let from = head.len().saturating_sub(3);
        head.extend_from_slice(&chunk[..n]);
        if head[from..].windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
        if head.len() > MAX_HEAD {
            return Err(HeadError::Bad(format!(
                "request head longer than {MAX_HEAD} bytes"
            )));
        }
    }
    let mut headers = [httparse::EMPTY_HEADER; 32];
    let mut request = httparse::Request::new(&mut headers);
    match request.parse(&head) {
        Ok(httparse::Status::Complete(_)) => {}
        Ok(httparse::Status::Partial) => return Err(HeadError::Bad("incomplete request".into())),
        Err(error) => return Err(HeadError::Bad(format!("malformed request: {error}"))),
    }
    if request.method != Some("GET") {
        return Err(HeadError::Bad(format!(
            "method {:?} not served",
            request.method
        )));
    }
    let target = request.path.unwrap_or("/");
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let header = |name: &str| {
        request
            .headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case(name))
            .and_then(|h| std::str::from_utf8(h.value).ok())
    };
    let Some(host) = header("host") else {
        return Err(HeadError::Bad("a Host header is required".into()));
    };
    Ok(Request {
        path: path.to_owned(),
        query: query.to_owned(),
        host: host.to_owned(),
        origin: header("origin").map(str::to_owned),
        upgrade_websocket: header("upgrade").is_some_and(|v| v.eq_ignore_ascii_case("websocket")),
        websocket_key: header("sec-websocket-key").map(str::to_owned),
    })
}

/// Why `request` is not answered, if it names another host or comes from another
/// site's page.
fn refusal(request: &Request, hosts: &Hosts) -> Option<String> {
    if !hosts.accepts_host(&request.host) {
        return Some(format!(
            "host {:?} is not served here (see [viewer] allowed_hosts)",
            request.host
        ));
    }
    match &request.origin {
        Some(origin) if !hosts.accepts_origin(origin) => {
            Some(format!("origin {origin:?} is not served here"))
        }
        _ => None,
    }
}

fn respond(stream: &mut TcpStream, status: &str, content_type: &str, body: &[u8]) -> Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()?;
    Ok(())
}

/// The rate a client asked for with `hz=N`, within 1..=`max`.
fn requested_rate(query: &str, max: f64) -> f64 {
    query
        .split('&')
        .filter_map(|pair| pair.split_once('='))
        .find(|(key, _)| *key == "hz")
        .and_then(|(_, value)| value.parse::<f64>().ok())
        .filter(|hz| hz.is_finite())
        .map_or(max, |hz| hz.clamp(1.0, max))
}

fn handle(mut stream: TcpStream, shared: &Shared, deadline: Instant) -> Result<()> {
    stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
    stream.set_nodelay(true)?;
    let request = match read_request(&mut stream, deadline) {
        Ok(request) => request,
        Err(HeadError::Closed) => bail!("connection closed before the request ended"),
        Err(HeadError::Late) => {
            let _ = respond(
                &mut stream,
                "408 Request Timeout",
                "text/plain; charset=utf-8",
                b"the request took too long\n",
            );
            bail!("request head not complete by its deadline");
        }
        Err(HeadError::Bad(reason)) => {
            let _ = respond(
                &mut stream,
                "400 Bad Request",
                "text/plain; charset=utf-8",
                format!("{reason}\n").as_bytes(),
            );
            bail!(reason);
        }
    };
    if let Some(reason) = refusal(&request, &shared.hosts) {
        let _ = respond(
            &mut stream,
            "403 Forbidden",
            "text/plain; charset=utf-8",
            format!("{reason}\n").as_bytes(),
        );
        let _ = stream.shutdown(Shutdown::Both);
        bail!(reason);
    }
    let (hub, max_rate_hz) = (&shared.hub, shared.max_rate_hz);
    let rate = requested_rate(&request.query, max_rate_hz);
    match request.path.as_str() {
        "/" | "/index.html" => respond(
            &mut stream,
            "200 OK",
            "text/html; charset=utf-8",
            INDEX_HTML.as_bytes(),
        ),
        "/viewer.js" => respond(
            &mut stream,
            "200 OK",
            "text/javascript; charset=utf-8",
            VIEWER_JS.as_bytes(),
        ),
        "/viewer.css" => respond(
            &mut stream,
            "200 OK",
            "text/css; charset=utf-8",
            VIEWER_CSS.as_bytes(),
        ),
        "/snapshot.json" => {
            let part = |kind| {
                hub.latest(kind)
                    .map_or("null".to_owned(), |t| t.to_string())
            };
            let body = format!(
                "{{\"geometry\":{},\"world\":{},\"stats\":{}}}",
                part(Kind::Geometry),
                part(Kind::World),
                part(Kind::Stats)
            );
            respond(&mut stream, "200 OK", "application/json", body.as_bytes())
        }
        "/ws" | "/events" => {
            let Some(subscription) = hub.subscribe() else {
                return respond(
                    &mut stream,
                    "503 Service Unavailable",
                    "text/plain; charset=utf-8",
                    b"too many viewers connected\n",
                );
            };
            if request.path == "/ws" {
                websocket(stream, &request, subscription, rate)
            } else {
                events(stream, subscription, rate)
            }
        }
        _ => respond(
            &mut stream,
            "404 Not Found",
            "text/plain; charset=utf-8",
            b"not found\n",
        ),
    }
}

/// Hands the client's messages to `send`, world frames no faster than `rate_hz`; a
/// keep-alive when nothing came for a while. Returns when `send` fails.
fn pump(
    subscription: &Subscription,
    rate_hz: f64,
    mut send: impl FnMut(Option<&Message>) -> Result<()>,
) -> Result<()> {
    // A little slack, so that a 60 Hz client of a 60 Hz pipeline gets every frame.
    let period = Duration::from_secs_f64(1.0 / rate_hz).saturating_sub(Duration::from_millis(2));
    let mut last_world: Option<Instant> = None;
    loop {
        match subscription.receiver.recv_timeout(KEEP_ALIVE) {
            Ok(message) => {
                if message.kind == Kind::World {
                    if last_world.is_some_and(|t| t.elapsed() < period) {
                        continue;
                    }
                    last_world = Some(Instant::now());
                }
                send(Some(&message))?;
            }
            Err(RecvTimeoutError::Timeout) => send(None)?,
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
    }
}

fn websocket(
    mut stream: TcpStream,
    request: &Request,
    subscription: Subscription,
    rate_hz: f64,
) -> Result<()> {
    let (true, Some(key)) = (request.upgrade_websocket, &request.websocket_key) else {
        return respond(
            &mut stream,
            "400 Bad Request",
            "text/plain; charset=utf-8",
            b"a WebSocket upgrade is expected here\n",
        );
    };
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n\r\n"
    );
    stream.write_all(head.as_bytes())?;
    // The page sends nothing that matters; a reader only notices the client leaving
    // and then closes the socket, which ends the writer at its next message.
    let mut reader = stream.try_clone()?;
    reader.set_read_timeout(None)?;
    std::thread::Builder::new()
        .name("viewer-ws-read".into())
        .spawn(move || {
            let mut sink = [0u8; 512];
            loop {
                match reader.read(&mut sink) {
                    Ok(0) => break,
                    Ok(_) => {}
                    Err(error) if error.kind() == ErrorKind::Interrupted => {}
                    Err(_) => break,
                }
            }
            let _ = reader.shutdown(Shutdown::Both);
        })?;
    let mut socket = WebSocket::from_raw_socket(stream, Role::Server, None);
    let result = pump(&subscription, rate_hz, |message| {
        let frame = match message {
            Some(message) => tungstenite::Message::text(message.text.to_string()),
            None => tungstenite::Message::Ping(Vec::new().into()),
        };
        socket.send(frame).context("sending to the browser")
    });
    let _ = socket.get_mut().shutdown(Shutdown::Both);
    result
}

fn events(mut stream: TcpStream, subscription: Subscription, rate_hz: f64) -> Result<()> {
    stream.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
    )?;
    let result = pump(&subscription, rate_hz, |message| {
        match message {
            Some(message) => {
                stream.write_all(b"data: ")?;
                stream.write_all(message.text.as_bytes())?;
                stream.write_all(b"\n\n")?;
            }
            None => stream.write_all(b": keep-alive\n\n")?,
        }
        stream.flush()?;
        Ok(())
    });
    let _ = stream.shutdown(Shutdown::Both);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_client_gives_its_slot_back() {
        let slots = Slots::new(3, 2);
        let peer = IpAddr::from([127, 0, 0, 1]);
        for _ in 0..3 {
            let slot = slots.take(peer).expect("a free slot");
            let client =
                spawn_client(slot, || panic!("a bug in a client thread")).expect("client thread");
            assert!(client.join().is_err(), "the client thread panicked");
        }
        let held = [slots.take(peer), slots.take(peer)];
        assert!(
            held.iter().all(Option::is_some),
            "both of its slots are free"
        );
        assert!(slots.take(peer).is_none(), "its share is two");
        let other = slots
            .take(IpAddr::from([127, 0, 0, 2]))
            .expect("the last slot");
        assert!(
            slots.take(IpAddr::from([127, 0, 0, 3])).is_none(),
            "three in all"
        );
        drop((held, other));
        assert_eq!(slots.lock().total, 0);
        assert!(slots.lock().by_address.is_empty());
    }

    #[test]
    fn rates_stay_within_the_limit() {
        assert_eq!(requested_rate("", 60.0), 60.0);
        assert_eq!(requested_rate("hz=10", 60.0), 10.0);
        assert_eq!(requested_rate("a=1&hz=500", 60.0), 60.0);
        assert_eq!(requested_rate("hz=0", 60.0), 1.0);
        assert_eq!(requested_rate("hz=NaN", 30.0), 30.0);
    }
}
