//! One hop between two processes for a 3.9 MB camera frame and a 1.1 KB world frame:
//! iceoryx2 shared memory (zero copy, woken through a WaitSet as the stages are)
//! against a UDP loopback copy and a Unix-socket copy of the same bytes, with an
//! in-process crossbeam channel as the floor. One-way latency: receive time minus send
//! time on `CLOCK_MONOTONIC`.
//!
//! `cargo bench --bench transport`. Results: `target/bench/transport.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::UdpSocket;
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use ipc_types::{CameraFrame, Frame, WorldFrame};
use runtime::{Input, Output, Prefix, Topic, topics};
use serde_json::json;
use stack::clock::monotonic_ns;
use stack::stats::{LatencySummary, new_histogram, record};
use support::{latency_header, latency_row, ratio, write_json};

/// Messages measured per case, after the warm-up.
const MESSAGES: usize = 600;
/// Messages sent first and not measured.
const WARM_UP: usize = 30;
/// Gap between messages: the pipeline's camera period would take 10 s per case.
const PERIOD: Duration = Duration::from_millis(4);
/// Largest UDP payload per datagram when a frame is split.
const UDP_CHUNK: usize = 60_000;
/// Bytes before the payload on sockets: send time and message number.
const PREAMBLE: usize = 16;
/// The receiver gives up this long after the last message.
const IDLE: Duration = Duration::from_secs(2);

const TRANSPORTS: [&str; 4] = ["crossbeam", "iceoryx2", "unix", "udp"];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(at) = args.iter().position(|a| a == "--receive") {
        receive(
            &args[at + 1],
            args[at + 2].parse().expect("size"),
            &args[at + 3],
        );
        return;
    }
    let sizes = [
        ("camera", size_of::<CameraFrame>()),
        ("world", size_of::<WorldFrame>()),
    ];
    let mut results = serde_json::Map::new();
    println!("{}", latency_header("one hop"));
    for (frame, size) in sizes {
        let mut by_transport = serde_json::Map::new();
        let mut summaries = Vec::new();
        for transport in TRANSPORTS {
            let (summary, lost) = measure(transport, frame, size);
            println!(
                "{}",
                latency_row(&format!("{frame} {size} B {transport}"), &summary)
            );
            if lost > 0 {
                println!("  {lost} of {} messages lost", MESSAGES + WARM_UP);
            }
            by_transport.insert(
                transport.to_owned(),
                json!({ "latency_ns": summary, "lost": lost }),
            );
            summaries.push((transport, summary));
        }
        let base = summaries
            .iter()
            .find(|(t, _)| *t == "iceoryx2")
            .map(|(_, s)| *s)
            .unwrap_or_default();
        let ratios: serde_json::Map<String, serde_json::Value> = summaries
            .iter()
            .map(|(transport, s)| {
                (
                    transport.to_string(),
                    json!({ "p50": ratio(s.p50, base.p50), "p99": ratio(s.p99, base.p99) }),
                )
            })
            .collect();
        println!(
            "  {frame}: ratio to iceoryx2 {}",
            serde_json::Value::Object(ratios.clone())
        );
        by_transport.insert("ratio_to_iceoryx2".into(), ratios.into());
        results.insert(format!("{frame}_{size}_bytes"), by_transport.into());
    }
    write_json(
        "transport",
        &json!({ "messages": MESSAGES, "period_ms": PERIOD.as_secs_f64() * 1e3, "results": results }),
    );
}

/// Runs one case; returns the latency and the messages that never arrived.
fn measure(transport: &str, frame: &str, size: usize) -> (LatencySummary, usize) {
    if transport == "crossbeam" {
        return crossbeam_hop(size);
    }
    let prefix = common::unique_prefix("bench-transport");
    let endpoint = match transport {
        "unix" => std::env::temp_dir()
            .join(format!("{prefix}.sock"))
            .display()
            .to_string(),
        "udp" => free_udp_port().to_string(),
        _ => prefix.to_string(),
    };
    let mut receiver = Command::new(std::env::current_exe().expect("own path"))
        .args(["--receive", transport, &size.to_string(), &endpoint])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the receiver");
    let mut lines = BufReader::new(receiver.stdout.take().expect("receiver stdout")).lines();
    assert_eq!(lines.next().and_then(Result::ok).as_deref(), Some("ready"));
    match transport {
        "iceoryx2" => send_iceoryx(&prefix, frame),
        "unix" => send_unix(&endpoint, size),
        _ => send_udp(&endpoint, size),
    }
    let result = lines.next().and_then(Result::ok).expect("receiver result");
    receiver.wait().expect("receiver exit");
    let _ = std::fs::remove_file(&endpoint);
    if transport == "iceoryx2" {
        let _ = prefix.remove_leftovers();
        for file in prefix.shm_files() {
            let _ = std::fs::remove_file(file);
        }
    }
    let value: serde_json::Value = serde_json::from_str(&result).expect("result is JSON");
    let summary = serde_json::from_value::<Vec<u64>>(value["summary"].clone()).expect("summary");
    let lost = value["lost"].as_u64().unwrap_or(0) as usize;
    (
        LatencySummary {
            count: summary[0],
            p50: summary[1],
            p90: summary[2],
            p99: summary[3],
            p999: summary[4],
            max: summary[5],
        },
        lost,
    )
}

fn paced(mut send: impl FnMut(u64)) {
    let start = Instant::now();
    for n in 0..(MESSAGES + WARM_UP) {
        let due = start + PERIOD * n as u32;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        send(n as u64);
    }
}

fn crossbeam_hop(size: usize) -> (LatencySummary, usize) {
    let (tx, rx) = crossbeam::channel::bounded::<(u64, u64, Box<[u8]>)>(4);
    let receiver = std::thread::spawn(move || {
        let mut histogram = new_histogram();
        while let Ok((n, sent, payload)) = rx.recv() {
            let now = monotonic_ns();
            if n as usize >= WARM_UP {
                record(&mut histogram, now - sent);
            }
            drop(payload);
        }
        histogram
    });
    let mut spare: Vec<Box<[u8]>> = (0..8).map(|_| vec![1u8; size].into_boxed_slice()).collect();
    paced(|n| {
        let payload = spare
            .pop()
            .unwrap_or_else(|| vec![1u8; size].into_boxed_slice());
        tx.send((n, monotonic_ns(), payload))
            .expect("receiver alive");
    });
    drop(tx);
    let histogram = receiver.join().expect("receiver thread");
    (LatencySummary::of(&histogram), 0)
}

fn send_iceoryx(prefix: &Prefix, frame: &str) {
    let node = prefix.node("sender").expect("node");
    fn send_all<T: Frame>(node: &Node<ipc::Service>, topic: &Topic<T>) {
        let mut output = Output::open(node, topic).expect("publisher");
        paced(|n| {
            output
                .send(
                    ipc_types::FrameHeader {
                        camera_frame_id: n,
                        ..Default::default()
                    },
                    |_| {},
                )
                .expect("send");
        });
    }
    match frame {
        "camera" => send_all(&node, &topics::CAMERA),
        _ => send_all(&node, &topics::WORLD),
    }
}

fn stamp(buffer: &mut [u8], n: u64) {
    buffer[..8].copy_from_slice(&monotonic_ns().to_le_bytes());
    buffer[8..16].copy_from_slice(&n.to_le_bytes());
}

fn send_unix(path: &str, size: usize) {
    let mut stream = UnixStream::connect(path).expect("connect");
    let mut buffer = vec![1u8; size];
    paced(|n| {
        stamp(&mut buffer, n);
        stream.write_all(&buffer).expect("write");
    });
}

fn send_udp(port: &str, size: usize) {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind");
    socket
        .connect(format!("127.0.0.1:{port}"))
        .expect("connect");
    let mut buffer = vec![1u8; size];
    paced(|n| {
        stamp(&mut buffer, n);
        // Each datagram repeats the preamble, then carries its chunk's offset.
        for (index, chunk) in buffer[PREAMBLE..].chunks(UDP_CHUNK).enumerate() {
            let mut datagram = Vec::with_capacity(PREAMBLE + 4 + chunk.len());
            datagram.extend_from_slice(&buffer[..PREAMBLE]);
            datagram.extend_from_slice(&(index as u32).to_le_bytes());
            datagram.extend_from_slice(chunk);
            let _ = socket.send(&datagram);
        }
    });
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The receiving process: prints `ready`, then one JSON line with its results.
fn receive(transport: &str, size: usize, endpoint: &str) {
    let mut histogram = new_histogram();
    let lost = match transport {
        "iceoryx2" => receive_iceoryx(size, endpoint, &mut histogram),
        "unix" => receive_unix(size, endpoint, &mut histogram),
        _ => receive_udp(size, endpoint, &mut histogram),
    };
    let s = LatencySummary::of(&histogram);
    println!(
        "{}",
        json!({ "summary": [s.count, s.p50, s.p90, s.p99, s.p999, s.max], "lost": lost })
    );
}

fn ready() {
    println!("ready");
    std::io::stdout().flush().expect("stdout");
}

fn measured(n: u64, sent: u64, histogram: &mut Histogram<u64>) {
    if n as usize >= WARM_UP {
        record(histogram, monotonic_ns().saturating_sub(sent));
    }
}

fn receive_iceoryx(size: usize, prefix: &str, histogram: &mut Histogram<u64>) -> usize {
    let prefix = Prefix::new(prefix).expect("prefix");
    let node = prefix.node("receiver").expect("node");
    fn run<T: Frame>(
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
        histogram: &mut Histogram<u64>,
    ) -> usize {
        let mut input = Input::open(node, topic).expect("subscriber");
        let listener = runtime::open_listener(node, topic).expect("listener");
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .expect("waitset");
        let _guard = waitset.attach_notification(&listener).expect("attach");
        ready();
        let mut received = 0;
        let mut last = Instant::now();
        while received < MESSAGES + WARM_UP && last.elapsed() < IDLE {
            waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        let _ = listener.try_wait(|_| {});
                        CallbackProgression::Continue
                    },
                    IDLE,
                )
                .expect("wait");
            received += input
                .drain(|frame| {
                    let header = frame.header();
                    measured(header.camera_frame_id, header.publish_time_ns, histogram);
                })
                .expect("receive");
            last = Instant::now();
        }
        MESSAGES + WARM_UP - received
    }
    match size {
        s if s == size_of::<CameraFrame>() => run(&node, &topics::CAMERA, histogram),
        _ => run(&node, &topics::WORLD, histogram),
    }
}

fn preamble(bytes: &[u8]) -> (u64, u64) {
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    (word(0), word(8))
}

fn receive_unix(size: usize, path: &str, histogram: &mut Histogram<u64>) -> usize {
    let listener = UnixListener::bind(path).expect("bind");
    ready();
    let (mut stream, _) = listener.accept().expect("accept");
    let mut buffer = vec![0u8; size];
    let mut received = 0;
    while stream.read_exact(&mut buffer).is_ok() {
        let (sent, n) = preamble(&buffer);
        measured(n, sent, histogram);
        received += 1;
    }
    MESSAGES + WARM_UP - received
}

fn receive_udp(size: usize, port: &str, histogram: &mut Histogram<u64>) -> usize {
    let socket = UdpSocket::bind(format!("127.0.0.1:{port}")).expect("bind");
    socket.set_read_timeout(Some(IDLE)).expect("timeout");
    let chunks = (size - PREAMBLE).div_ceil(UDP_CHUNK);
    ready();
    let mut datagram = vec![0u8; PREAMBLE + 4 + UDP_CHUNK];
    let (mut current, mut got, mut complete) = (u64::MAX, 0, 0);
    while let Ok(len) = socket.recv(&mut datagram) {
        if len < PREAMBLE + 4 {
            continue;
        }
        let (sent, n) = preamble(&datagram);
        if n != current {
            (current, got) = (n, 0);
        }
        got += 1;
        if got == chunks {
            measured(n, sent, histogram);
            complete += 1;
        }
    }
    MESSAGES + WARM_UP - complete
}
