//! The field viewer in a real match: its HTTP and stream endpoints, a client that never
//! reads, killing it mid-match, `--no-viewer`, and the page in headless Chromium.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{Observer, Stack, own_ports, send_signal};
use ipc_types::StageId;
use nix::sys::signal::Signal;
use serde_json::Value;

const TIMEOUT: Duration = Duration::from_secs(20);

/// A small match with the viewer on `port`.
fn config(port: u16) -> String {
    format!(
        "[camera]\nwidth = 640\nheight = 512\n\n[supervisor]\nheartbeat_timeout_ms = 1500\n\n[viewer]\naddress = \"127.0.0.1:{port}\"\n"
    )
}

/// One HTTP/1.1 GET: status code, lower-case headers, body.
struct Response {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Response {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Sends a GET for `path` and reads the status line and headers, then at most
/// `body_limit` bytes of the body (streams never end).
fn get(port: u16, path: &str, body_limit: usize) -> std::io::Result<Response> {
    let mut stream = TcpStream::connect(("127.0.0.1", port))?;
    stream.set_read_timeout(Some(Duration::from_secs(5)))?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )?;
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    reader.read_line(&mut line)?;
    let status = line
        .split_whitespace()
        .nth(1)
        .and_then(|code| code.parse().ok())
        .unwrap_or(0);
    let mut headers = Vec::new();
    loop {
        line.clear();
        reader.read_line(&mut line)?;
        let trimmed = line.trim_end();
        if trimmed.is_empty() {
            break;
        }
        if let Some((name, value)) = trimmed.split_once(':') {
            headers.push((name.trim().to_ascii_lowercase(), value.trim().to_owned()));
        }
    }
    // Read to the stated length: a server may keep the connection open regardless.
    let length = headers
        .iter()
        .find(|(name, _)| name == "content-length")
        .and_then(|(_, value)| value.parse::<usize>().ok());
    let mut body = Vec::new();
    match length {
        Some(length) => {
            body.resize(length.min(body_limit), 0);
            reader.read_exact(&mut body)?;
        }
        None => {
            reader.take(body_limit as u64).read_to_end(&mut body)?;
        }
    }
    Ok(Response {
        status,
        headers,
        body,
    })
}

/// Waits until the viewer on `port` serves its page.
fn await_viewer(port: u16) {
    let deadline = Instant::now() + TIMEOUT;
    loop {
        if get(port, "/", 1 << 16).is_ok_and(|r| r.status == 200) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "the viewer never served its page"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

fn connect_stream(port: u16, query: &str) -> Socket {
    let (socket, response) = tungstenite::connect(format!("ws://127.0.0.1:{port}/ws{query}"))
        .expect("WebSocket handshake");
    assert_eq!(response.status(), 101);
    if let tungstenite::stream::MaybeTlsStream::Plain(stream) = socket.get_ref() {
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
    }
    socket
}

/// The next JSON message of the stream.
fn next_message(socket: &mut Socket) -> Value {
    loop {
        match socket.read().expect("stream message") {
            tungstenite::Message::Text(text) => {
                return serde_json::from_str(text.as_str()).expect("JSON message");
            }
            _ => continue,
        }
    }
}

/// Reads world messages until `count` arrived; returns them.
fn worlds(socket: &mut Socket, count: usize) -> Vec<Value> {
    let deadline = Instant::now() + TIMEOUT;
    let mut seen = Vec::new();
    while seen.len() < count {
        assert!(Instant::now() < deadline, "too few world messages");
        let message = next_message(socket);
        if message["type"] == "world" {
            seen.push(message);
        }
    }
    seen
}

fn viewer_pid(stack: &Stack) -> u32 {
    let status = stack.status();
    status["stages"]["viewer"]["pid"]
        .as_u64()
        .expect("viewer pid") as u32
}

/// Resident memory of `pid`, kB.
fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("proc status");
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("VmRSS")
}

#[test]
fn pipeline_viewer_serves_the_page_and_streams_the_world() {
    let port = own_ports(0);
    let stack = Stack::start_with("viewer-http", &config(port), &[]);
    await_viewer(port);

    for (path, content_type) in [
        ("/", "text/html; charset=utf-8"),
        ("/viewer.js", "text/javascript; charset=utf-8"),
        ("/viewer.css", "text/css; charset=utf-8"),
        ("/snapshot.json", "application/json"),
    ] {
        let response = get(port, path, 1 << 20).expect("GET");
        assert_eq!(response.status, 200, "{path}");
        assert_eq!(
            response.header("content-type"),
            Some(content_type),
            "{path}"
        );
        let length: usize = response
            .header("content-length")
            .and_then(|l| l.parse().ok())
            .expect("length");
        assert_eq!(response.body.len(), length, "{path}");
    }
    let page = get(port, "/", 1 << 20).expect("page");
    let page = String::from_utf8(page.body).expect("utf-8 page");
    assert!(page.contains("viewer.js") && !page.contains("http://") && !page.contains("https://"));
    assert_eq!(get(port, "/nothing", 1024).expect("GET").status, 404);
    // /ws without an upgrade is refused.
    assert_eq!(get(port, "/ws", 1024).expect("GET").status, 400);

    let events = get(port, "/events", 256).expect("events");
    assert_eq!(events.status, 200);
    assert_eq!(events.header("content-type"), Some("text/event-stream"));
    assert!(events.body.starts_with(b"data: {"), "{:?}", events.body);

    let mut socket = connect_stream(port, "");
    let seen = worlds(&mut socket, 30);
    let frames: Vec<u64> = seen.iter().filter_map(|w| w["frame"].as_u64()).collect();
    assert!(frames.windows(2).all(|w| w[1] > w[0]), "{frames:?}");
    let last = seen.last().expect("a world");
    assert!(
        last["ours"].as_array().is_some_and(|r| !r.is_empty()),
        "{last}"
    );
    assert!(
        last["theirs"].as_array().is_some_and(|r| !r.is_empty()),
        "{last}"
    );
    assert!(last["referee"]["stage"].is_string(), "{last}");
    // 30 frames at 60 Hz take half a second; allow a loaded machine four times that.
    let snapshot: Value =
        serde_json::from_slice(&get(port, "/snapshot.json", 1 << 20).expect("GET").body)
            .expect("snapshot JSON");
    assert!(
        snapshot["geometry"]["field"]["length"]
            .as_f64()
            .is_some_and(|l| l > 0.0)
    );
    assert_eq!(snapshot["world"]["type"], "world");

    // A client may ask for fewer frames.
    let mut slow = connect_stream(port, "?hz=10");
    let started = Instant::now();
    worlds(&mut slow, 6);
    assert!(
        started.elapsed() >= Duration::from_millis(400),
        "{:?}",
        started.elapsed()
    );
    drop((socket, slow, stack));
}

#[test]
fn pipeline_a_client_that_never_reads_does_not_grow_the_viewer() {
    let port = own_ports(1);
    let stack = Stack::start_with("viewer-slow", &config(port), &[]);
    await_viewer(port);
    let pid = viewer_pid(&stack);

    // Two WebSocket and two event-stream clients that never read a byte.
    let mut stuck = Vec::new();
    for i in 0..4 {
        let mut stream = TcpStream::connect(("127.0.0.1", port)).expect("connect");
        stream.set_nonblocking(false).expect("blocking socket");
        let request = if i % 2 == 0 {
            format!(
                "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
            )
        } else {
            format!("GET /events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n")
        };
        stream.write_all(request.as_bytes()).expect("request");
        stuck.push(stream);
    }
    // One client that reads: it must keep getting frames at the pipeline's rate.
    let mut reader = connect_stream(port, "");
    worlds(&mut reader, 5);
    let baseline = rss_kb(pid);
    let mut highest = baseline;
    let started = Instant::now();
    let mut received = 0;
    while started.elapsed() < Duration::from_secs(10) {
        if next_message(&mut reader)["type"] == "world" {
            received += 1;
        }
        highest = highest.max(rss_kb(pid));
    }
    println!(
        "viewer RSS {baseline} kB at the start, at most {highest} kB over 10 s; {received} world frames read meanwhile"
    );
    assert!(
        highest < baseline + 16 * 1024,
        "viewer grew from {baseline} kB to {highest} kB"
    );
    assert!(
        received >= 300,
        "the reading client got only {received} frames in 10 s"
    );
    assert_eq!(viewer_pid(&stack), pid, "the viewer was restarted");
    drop((stuck, reader, stack));
}

#[test]
fn pipeline_killing_the_viewer_affects_no_other_stage() {
    let port = own_ports(2);
    let mut stack = Stack::start_with("viewer-kill", &config(port), &[]);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the pipeline to flow", TIMEOUT, |o| {
        o.seen("radio").len() >= 30 && common::all_stages().iter().all(|&s| !o.pids(s).is_empty())
    });
    await_viewer(port);
    let mut socket = connect_stream(port, "");
    worlds(&mut socket, 5);

    let viewer = *observer.pids(StageId::Viewer).last().expect("viewer");
    let radio_before = observer.seen("radio").len();
    let killed = Instant::now();
    send_signal(viewer, Signal::SIGKILL);
    observer.wait_until("the viewer to come back", TIMEOUT, |o| {
        o.pids(StageId::Viewer).len() == 2
    });
    observer.wait_until("two more seconds of radio", TIMEOUT, |o| {
        killed.elapsed() >= Duration::from_secs(2) && o.seen("radio").len() >= radio_before + 60
    });
    let seconds = killed.elapsed().as_secs_f64();
    let radio = observer.seen("radio")[radio_before..].to_vec();
    // Every camera frame that reached the radio meanwhile, without a hole.
    let ids: Vec<u64> = radio.iter().map(|s| s.camera_frame_id).collect();
    let holes = ids.windows(2).filter(|w| w[1] > w[0] + 2).count();
    assert_eq!(holes, 0, "radio frames missing after the kill: {ids:?}");
    assert!(
        radio.len() as f64 >= 0.8 * 60.0 * seconds,
        "{} radio frames in {seconds:.1} s",
        radio.len()
    );
    for stage in common::all_stages()
        .into_iter()
        .filter(|&s| s != StageId::Viewer)
    {
        assert_eq!(observer.pids(stage).len(), 1, "{stage} was restarted");
    }
    // The restarted viewer serves again, and the old stream reconnects.
    drop(socket);
    await_viewer(port);
    let mut socket = connect_stream(port, "");
    worlds(&mut socket, 5);
    drop(socket);

    stack.signal(Signal::SIGTERM);
    assert!(stack.wait(TIMEOUT).success());
    let report = stack.report();
    assert_eq!(report["stages"]["viewer"]["restarts"], 1, "{report}");
    for stage in [
        "sim", "vision", "tracker", "strategy", "planner", "radio", "logger",
    ] {
        assert_eq!(report["stages"][stage]["restarts"], 0, "{stage}: {report}");
    }
}

#[test]
fn pipeline_no_viewer_starts_no_viewer() {
    let port = own_ports(1) + 2;
    let mut stack = Stack::start_with(
        "viewer-off",
        &config(port),
        &["--no-viewer", "--duration", "2"],
    );
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the pipeline to flow", TIMEOUT, |o| {
        o.seen("radio").len() >= 10
    });
    assert!(
        TcpStream::connect(("127.0.0.1", port)).is_err(),
        "something listens on {port}"
    );
    assert!(stack.wait(TIMEOUT).success());
    let report = stack.report();
    assert_eq!(report["stages"]["viewer"]["frames_in"], 0, "{report}");
    assert_eq!(report["stages"]["viewer"]["pid"], 0, "{report}");
}

/// Headless Chromium on a DevTools port of its own, killed on drop.
struct Chromium {
    child: Child,
    profile: tempfile::TempDir,
}

impl Drop for Chromium {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = &self.profile;
    }
}

fn chromium_binary() -> String {
    if let Ok(path) = std::env::var("CHROMIUM") {
        return path;
    }
    for candidate in [
        "/usr/bin/chromium",
        "/usr/bin/chromium-browser",
        "/usr/bin/google-chrome",
    ] {
        if std::path::Path::new(candidate).is_file() {
            return candidate.to_owned();
        }
    }
    panic!(
        "no Chromium found: .ci/install-test-tools installs Debian's chromium package (or set CHROMIUM)"
    );
}

impl Chromium {
    fn start(url: &str, devtools_port: u16) -> Self {
        let profile = tempfile::tempdir().expect("profile dir");
        let mut command = Command::new(chromium_binary());
        command
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-dev-shm-usage",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--force-device-scale-factor=1",
                "--window-size=1280,800",
            ])
            .arg(format!("--remote-debugging-port={devtools_port}"))
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg(url)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        // SAFETY: only prctl, which is async-signal-safe, runs between fork and exec.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut command, || {
                nix::sys::prctl::set_pdeathsig(Signal::SIGKILL)?;
                Ok(())
            });
        }
        let child = command.spawn().expect("start Chromium");
        Self { child, profile }
    }
}

/// A DevTools protocol session with one page.
struct DevTools {
    socket: Socket,
    next_id: u64,
}

impl DevTools {
    fn attach(devtools_port: u16, url_prefix: &str) -> Self {
        let deadline = Instant::now() + TIMEOUT;
        let address = loop {
            let targets = get(devtools_port, "/json/list", 1 << 20)
                .ok()
                .and_then(|r| serde_json::from_slice::<Value>(&r.body).ok());
            let page = targets.as_ref().and_then(Value::as_array).and_then(|list| {
                list.iter().find(|t| {
                    t["type"] == "page"
                        && t["url"].as_str().is_some_and(|u| u.starts_with(url_prefix))
                })
            });
            if let Some(address) = page.and_then(|p| p["webSocketDebuggerUrl"].as_str()) {
                break address.to_owned();
            }
            assert!(Instant::now() < deadline, "Chromium never opened the page");
            std::thread::sleep(Duration::from_millis(100));
        };
        let (socket, _) = tungstenite::connect(address).expect("DevTools connection");
        Self { socket, next_id: 1 }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let request = serde_json::json!({ "id": id, "method": method, "params": params });
        self.socket
            .send(tungstenite::Message::text(request.to_string()))
            .expect("DevTools send");
        loop {
            let message = next_message(&mut self.socket);
            if message["id"].as_u64() == Some(id) {
                assert!(message["error"].is_null(), "{method}: {message}");
                return message["result"].clone();
            }
        }
    }

    fn evaluate(&mut self, expression: &str) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            serde_json::json!({ "expression": expression, "returnByValue": true }),
        );
        result["result"]["value"].clone()
    }
}

#[test]
fn pipeline_the_page_draws_the_match_in_headless_chromium() {
    let port = own_ports(0) + 2;
    let devtools_port = own_ports(0) + 3;
    let stack = Stack::start_with("viewer-chrome", &config(port), &[]);
    await_viewer(port);
    let url = format!("http://127.0.0.1:{port}/");
    let _chromium = Chromium::start(&url, devtools_port);
    let mut page = DevTools::attach(devtools_port, &url);

    let deadline = Instant::now() + TIMEOUT;
    let drawn = loop {
        let drawn = page.evaluate("JSON.stringify(window.viewerDrawn || null)");
        let drawn: Value = drawn
            .as_str()
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or(Value::Null);
        if drawn["robots"].as_u64().unwrap_or(0) >= 2 && drawn["ball"] == 1 {
            break drawn;
        }
        assert!(Instant::now() < deadline, "the page drew no match: {drawn}");
        std::thread::sleep(Duration::from_millis(100));
    };
    println!("drawn: {drawn}");
    assert!(drawn["ours"].as_u64().unwrap_or(0) >= 1, "{drawn}");
    assert!(drawn["theirs"].as_u64().unwrap_or(0) >= 1, "{drawn}");

    // Freeze the picture, then read where the robots are and look at those pixels.
    let robots = page.evaluate(
        "window.viewerPause = true; JSON.stringify({ robots: window.viewerRobotPixels, drawn: window.viewerDrawn })",
    );
    let robots: Value = serde_json::from_str(robots.as_str().expect("string")).expect("JSON");
    let screenshot = page.call(
        "Page.captureScreenshot",
        serde_json::json!({ "format": "png" }),
    );
    let png = base64::Engine::decode(
        &base64::engine::general_purpose::STANDARD,
        screenshot["data"].as_str().expect("screenshot data"),
    )
    .expect("base64");
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut pixels).expect("PNG frame");
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{:?}", info.color_type);
    let pixel = |x: f64, y: f64| -> [u8; 3] {
        let (x, y) = (x.round() as usize, y.round() as usize);
        assert!(
            x < info.width as usize && y < info.height as usize,
            "({x}, {y}) off the screenshot"
        );
        let at = y * info.line_size + x * channels;
        [pixels[at], pixels[at + 1], pixels[at + 2]]
    };
    let expected = |team: &str| -> [u8; 3] {
        if team == "blue" {
            [42, 108, 255]
        } else {
            [255, 212, 0]
        }
    };
    let close = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(&a, b)| a.abs_diff(b) <= 40);
    let list = robots["robots"].as_array().expect("robot pixels");
    assert!(!list.is_empty());
    let mut matching = 0;
    for robot in list {
        let dpr = robot["dpr"].as_f64().unwrap_or(1.0);
        let (x, y) = (
            robot["x"].as_f64().expect("x") * dpr,
            robot["y"].as_f64().expect("y") * dpr,
        );
        let team = robot["team"].as_str().expect("team");
        let seen = pixel(x, y);
        if close(seen, expected(team)) {
            matching += 1;
        } else {
            println!(
                "robot {} of {team} at ({x:.0}, {y:.0}) shows {seen:?}",
                robot["id"]
            );
        }
    }
    println!(
        "{matching} of {} robots show their team's colour at their centre",
        list.len()
    );
    // Robots may overlap each other or the ball; most stand alone.
    assert!(
        matching * 2 >= list.len(),
        "only {matching} of {} robots seen",
        list.len()
    );
    // Somewhere without a robot is not a team's colour: the top-left corner.
    let corner = pixel(2.0, 2.0);
    assert!(!close(corner, expected("yellow")) && !close(corner, expected("blue")));
    drop(stack);
}
