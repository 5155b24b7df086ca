//! The HTTP side: one page with its script and style (embedded, no CDN), a WebSocket
//! stream (`/ws`), the same stream as server-sent events (`/events`) and the newest
//! state as one JSON document (`/snapshot.json`). A thread per connection; the stage
//! thread only ever touches the [`Hub`].

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result, bail};
use crossbeam::channel::RecvTimeoutError;
use tracing::{info, warn};
use tungstenite::protocol::{Role, WebSocket};

use crate::hub::{Hub, Kind, Message, Subscription};

/// The page.
pub const INDEX_HTML: &str = include_str!("../web/index.html");
/// Its script.
pub const VIEWER_JS: &str = include_str!("../web/viewer.js");
/// Its style.
pub const VIEWER_CSS: &str = include_str!("../web/viewer.css");

/// A client that takes no data for this long is disconnected.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);

/// How long a client may take to send its request.
const READ_TIMEOUT: Duration = Duration::from_secs(5);

/// Longest request head accepted.
const MAX_HEAD: usize = 8 * 1024;

/// Connections handled at once (page loads and streams); more are closed at once.
const MAX_CONNECTIONS: usize = 64;

/// A stream sends a keep-alive after this long without messages.
const KEEP_ALIVE: Duration = Duration::from_secs(2);

/// What the server needs to know.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Where to listen.
    pub address: SocketAddr,
    /// Highest world-frame rate per client, Hz.
    pub max_rate_hz: f64,
}

/// Listens on `config.address` on a thread of its own and serves until the process
/// ends. An address in use is retried every two seconds: the viewer stays a healthy
/// stage and never stops the match.
pub fn spawn(config: ServerConfig, hub: Arc<Hub>) -> Result<()> {
    std::thread::Builder::new()
        .name("viewer-http".into())
        .spawn(move || accept_loop(&config, &hub))
        .context("starting the HTTP thread")?;
    Ok(())
}

fn accept_loop(config: &ServerConfig, hub: &Arc<Hub>) {
    let listener = bind(config.address);
    let open = Arc::new(AtomicUsize::new(0));
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(stream) => stream,
            Err(error) => {
                warn!("accepting a connection: {error}");
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        if open.load(Ordering::Relaxed) >= MAX_CONNECTIONS {
            let _ = stream.shutdown(Shutdown::Both);
            continue;
        }
        open.fetch_add(1, Ordering::Relaxed);
        let (hub, open, max_rate_hz) = (Arc::clone(hub), Arc::clone(&open), config.max_rate_hz);
        let spawned = std::thread::Builder::new()
            .name("viewer-client".into())
            .spawn(move || {
                if let Err(error) = handle(stream, &hub, max_rate_hz) {
                    tracing::debug!("client: {error:#}");
                }
                open.fetch_sub(1, Ordering::Relaxed);
            });
        if let Err(error) = spawned {
            warn!("no thread for a client: {error}");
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
    upgrade_websocket: bool,
    websocket_key: Option<String>,
}

fn read_request(stream: &mut TcpStream) -> Result<Request> {
    let mut head = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        let n = stream.read(&mut chunk).context("reading the request")?;
        if n == 0 {
            bail!("connection closed before the request ended");
        }
        head.extend_from_slice(&chunk[..n]);
        if head.windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
        if head.len() > MAX_HEAD {
            bail!("request head longer than {MAX_HEAD} bytes");
        }
    }
    let mut headers = [httparse::EMPTY_HEADER; 32];
    let mut request = httparse::Request::new(&mut headers);
    match request.parse(&head) {
        Ok(httparse::Status::Complete(_)) => {}
        Ok(httparse::Status::Partial) => bail!("incomplete request"),
        Err(error) => bail!("malformed request: {error}"),
    }
    if request.method != Some("GET") {
        bail!("method {:?} not served", request.method);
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
    Ok(Request {
        path: path.to_owned(),
        query: query.to_owned(),
        upgrade_websocket: header("upgrade").is_some_and(|v| v.eq_ignore_ascii_case("websocket")),
        websocket_key: header("sec-websocket-key").map(str::to_owned),
    })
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

fn handle(mut stream: TcpStream, hub: &Arc<Hub>, max_rate_hz: f64) -> Result<()> {
    stream.set_read_timeout(Some(READ_TIMEOUT))?;
    stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
    stream.set_nodelay(true)?;
    let request = match read_request(&mut stream) {
        Ok(request) => request,
        Err(error) => {
            let _ = respond(
                &mut stream,
                "400 Bad Request",
                "text/plain; charset=utf-8",
                format!("{error:#}\n").as_bytes(),
            );
            return Err(error);
        }
    };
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
    fn rates_stay_within_the_limit() {
        assert_eq!(requested_rate("", 60.0), 60.0);
        assert_eq!(requested_rate("hz=10", 60.0), 10.0);
        assert_eq!(requested_rate("a=1&hz=500", 60.0), 60.0);
        assert_eq!(requested_rate("hz=0", 60.0), 1.0);
        assert_eq!(requested_rate("hz=NaN", 30.0), 30.0);
    }
}
