//! A match over the league's network inputs as other producers send them, beside the
//! same match with the built-in inputs, in one run: the simulator's protocol mode with
//! every producer quirk on (orientations in [0, 2π) added in single precision, no ball
//! models, two overlapping cameras a camera, a sender clock an hour ahead, geometry
//! every 5 s) into the tracker, against our camera and vision stage. A listener of its
//! own decodes every vision datagram of the quirky match, so what the decoder would
//! reject or drop is reported by reason, and the tracker's own rejections are counted.
//!
//! `cargo bench --bench league` (600 s each; `SSL_BENCH_SECONDS` to change).
//! Results: `target/bench/league.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::Stack;
use serde_json::{Value, json};
use ssl_proto::decode::VisionDecoder;
use ssl_proto::udp::{self, MulticastAddress};
use support::{latency_from_json, latency_header, latency_row, seconds_from_env, write_json};

fn quirky_config(port: u16) -> String {
    format!(
        "[sim.league]\nvision_port = {port}\nreferee_port = {}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\ntracked_port = {}\ngeometry_every = 300\n\n\
         [sim.league.quirks]\norientation_zero_to_two_pi = true\nno_ball_models = true\nsplit_cameras = true\nclock_offset_s = 3600.25\n\n\
         [tracker.network]\nvision_port = {port}\nreferee_port = {}\n",
        port + 1,
        port + 2,
        port + 3,
        port + 4,
        port + 5,
        port + 1,
    )
}

fn play(name: &str, config: &str, flags: &[&str], seconds: f64) -> Value {
    let duration = seconds.to_string();
    let mut all = vec!["--duration", duration.as_str()];
    all.extend_from_slice(flags);
    let mut stack = Stack::start_with(name, config, &all);
    let status = stack.wait(Duration::from_secs_f64(seconds + 60.0));
    assert!(status.success(), "{name} match failed: {status}");
    stack.report()
}

fn print(label: &str, report: &Value) {
    println!(
        "{label}: {} frames in {:.1} s, {} deadline misses; tracker rejected {}",
        report["frames"],
        report["duration_s"].as_f64().unwrap_or(0.0),
        report["deadline_misses"],
        report["stages"]["tracker"]["rejected"]
    );
    println!("{}", latency_header("  "));
    println!(
        "{}",
        latency_row("  end to end", &latency_from_json(&report["end_to_end_ns"]))
    );
}

/// Decodes every datagram on the vision group until `stop`, as the tracker does.
fn listen(port: u16, stop: Arc<AtomicBool>, decoder: Arc<Mutex<VisionDecoder>>) {
    let socket = udp::multicast_receiver(MulticastAddress::loopback(
        std::net::Ipv4Addr::new(224, 5, 23, 2),
        port,
    ))
    .expect("join the vision group");
    let mut buffer = vec![0; udp::MAX_DATAGRAM];
    while !stop.load(Ordering::Relaxed) {
        let mut decoder = decoder.lock().expect("decoder");
        let now = stack::clock::monotonic_ns();
        let taken = udp::drain(&socket, &mut buffer, usize::MAX, |datagram, _| {
            let _ = decoder.decode(datagram, now);
        })
        .expect("receive");
        drop(decoder);
        if taken == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 600.0);
    println!("built-in inputs (camera and vision): {seconds} s");
    let built_in = play("bench-builtin", "", &[], seconds);
    print("built-in inputs", &built_in);

    let port = common::own_ports(6);
    let field = field::FieldConfig::default().field();
    let decoder = Arc::new(Mutex::new(VisionDecoder::new(&field)));
    let stop = Arc::new(AtomicBool::new(false));
    let listener = {
        let (stop, decoder) = (Arc::clone(&stop), Arc::clone(&decoder));
        std::thread::spawn(move || listen(port, stop, decoder))
    };
    println!("network inputs with every producer quirk: {seconds} s");
    let quirky = play(
        "bench-quirks",
        &quirky_config(port),
        &["--vision", "network", "--referee", "network"],
        seconds,
    );
    stop.store(true, Ordering::Relaxed);
    listener.join().expect("listener");
    print("network inputs, quirks", &quirky);
    let decoder = decoder.lock().expect("decoder");
    let counts = decoder.counts();
    println!(
        "  vision datagrams decoded {}, rejected {}, balls and robots dropped {}",
        counts.accepted, counts.rejected, counts.dropped
    );
    for (reason, count) in decoder.dropped() {
        println!("    dropped {count}: {reason}");
    }
    let summary = |report: &Value| {
        json!({
            "frames": report["frames"],
            "deadline_misses": report["deadline_misses"],
            "tracker_rejected": report["stages"]["tracker"]["rejected"],
            "end_to_end_ns": report["end_to_end_ns"],
        })
    };
    write_json(
        "league",
        &json!({
            "seconds": seconds,
            "built_in": summary(&built_in),
            "network_quirks": summary(&quirky),
            "quirky_vision_datagrams": {
                "accepted": counts.accepted,
                "rejected": counts.rejected,
                "dropped": counts.dropped,
                "dropped_by_reason": decoder.dropped(),
            },
            "reports": { "built_in": built_in, "network_quirks": quirky },
        }),
    );
}
