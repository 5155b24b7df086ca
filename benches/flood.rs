//! A flood of malformed and mutated datagrams at every league port the stack listens
//! on, in the middle of a match over the network inputs, beside the same match without
//! the flood in the same run.
//!
//! The match runs the simulator's league mode into the tracker (`--vision network
//! --referee network`), so the stack listens where a match does: vision and referee
//! multicast (the tracker), grSim commands and the two robot-control ports (the
//! simulator). One sender sends about 60,000 datagrams a second, spread over those
//! ports and the ssl-vision port nobody of ours listens on, for 3 s: mutations of the
//! match's own vision and referee datagrams (bytes flipped, cut, repeated) and random
//! bytes. Reported: deadline misses and restarts of both matches, each stage's
//! rejected inputs, and per port what was sent and what the kernel dropped because the
//! receiver's buffer was full (`/proc/net/udp`).
//!
//! `cargo bench --bench flood` (40 s matches, `SSL_BENCH_SECONDS`; the flood rate
//! `SSL_FLOOD_RATE`). Results: `target/bench/flood.json`.

#[path = "../tests/common/mod.rs"]
mod common;
mod support;

use std::collections::BTreeMap;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{Observer, Stack};
use ipc_types::StageId;
use rand::{Rng, RngExt as _, SeedableRng};
use serde_json::{Value, json};
use ssl_proto::udp::{self, MulticastAddress};
use support::{latency_from_json, latency_header, latency_row, seconds_from_env, write_json};

const VISION_GROUP: Ipv4Addr = Ipv4Addr::new(224, 5, 23, 2);
const REFEREE_GROUP: Ipv4Addr = Ipv4Addr::new(224, 5, 23, 1);
const FLOOD: Duration = Duration::from_secs(3);

/// The ports of one match, by the role of the league port they stand for.
#[derive(Clone, Copy)]
struct Ports {
    base: u16,
}

impl Ports {
    fn targets(self) -> Vec<(&'static str, SocketAddr)> {
        let at = |ip: Ipv4Addr, offset: u16| SocketAddr::from((ip, self.base + offset));
        vec![
            ("vision (simulator, 10020)", at(VISION_GROUP, 0)),
            ("referee (10003)", at(REFEREE_GROUP, 1)),
            ("grSim commands (20011)", at(Ipv4Addr::LOCALHOST, 2)),
            ("blue robot control (10301)", at(Ipv4Addr::LOCALHOST, 3)),
            ("yellow robot control (10302)", at(Ipv4Addr::LOCALHOST, 4)),
            ("ssl-vision (10006), unused", at(VISION_GROUP, 6)),
        ]
    }

    fn config(self) -> String {
        let p = self.base;
        format!(
            "[sim.league]\nvision_port = {p}\nreferee_port = {}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\ntracked_port = {}\n\n\
             [tracker.network]\nvision_port = {p}\nreferee_port = {}\n",
            p + 1,
            p + 2,
            p + 3,
            p + 4,
            p + 5,
            p + 1,
        )
    }
}

/// Datagrams dropped by the kernel per local port, over every UDP socket of the host.
fn kernel_drops() -> BTreeMap<u16, u64> {
    let mut drops = BTreeMap::new();
    let Ok(table) = std::fs::read_to_string("/proc/net/udp") else {
        return drops;
    };
    for line in table.lines().skip(1) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let port = fields
            .get(1)
            .and_then(|local| local.split(':').nth(1))
            .and_then(|hex| u16::from_str_radix(hex, 16).ok());
        let dropped = fields.last().and_then(|d| d.parse::<u64>().ok());
        if let (Some(port), Some(dropped)) = (port, dropped) {
            *drops.entry(port).or_default() += dropped;
        }
    }
    drops
}

/// Collects datagrams of the match's vision and referee groups until `stop`, as the
/// seeds of the mutations.
fn capture(ports: Ports, stop: Arc<AtomicBool>, seeds: Arc<Mutex<Vec<Vec<u8>>>>) {
    let sockets: Vec<UdpSocket> = [(VISION_GROUP, 0), (REFEREE_GROUP, 1)]
        .into_iter()
        .map(|(group, offset)| {
            udp::multicast_receiver(MulticastAddress::loopback(group, ports.base + offset))
                .expect("join a group")
        })
        .collect();
    let mut buffer = vec![0; udp::MAX_DATAGRAM];
    while !stop.load(Ordering::Relaxed) {
        let mut taken = 0;
        for socket in &sockets {
            taken += udp::drain(socket, &mut buffer, usize::MAX, |datagram, _| {
                let mut seeds = seeds.lock().expect("seeds");
                if seeds.len() < 256 {
                    seeds.push(datagram.to_vec());
                }
            })
            .expect("receive");
        }
        if taken == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

fn random_bytes(rng: &mut impl Rng, len: usize) -> Vec<u8> {
    (0..len).map(|_| rng.random::<u8>()).collect()
}

/// A malformed or mutated datagram.
fn mutant(rng: &mut impl Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    if seeds.is_empty() || rng.random_bool(0.25) {
        let len = rng.random_range(0..512);
        return random_bytes(rng, len);
    }
    let mut bytes = seeds[rng.random_range(0..seeds.len())].clone();
    match rng.random_range(0..4) {
        0 => {
            for _ in 0..rng.random_range(1..8) {
                if !bytes.is_empty() {
                    let at = rng.random_range(0..bytes.len());
                    bytes[at] ^= 1 << rng.random_range(0..8);
                }
            }
        }
        1 => bytes.truncate(rng.random_range(0..=bytes.len())),
        2 => {
            let copy = bytes.clone();
            bytes.extend_from_slice(&copy);
        }
        _ => {
            let at = rng.random_range(0..=bytes.len());
            let len = rng.random_range(1..64);
            let junk = random_bytes(rng, len);
            bytes.splice(at..at, junk);
        }
    }
    bytes.truncate(udp::MAX_DATAGRAM);
    bytes
}

/// Sends `rate` datagrams a second for [`FLOOD`], round robin over `targets`; returns
/// what was sent to each.
fn flood(
    targets: &[(&'static str, SocketAddr)],
    seeds: &[Vec<u8>],
    rate: f64,
) -> (Vec<u64>, Duration) {
    let (socket, _) = udp::multicast_sender(MulticastAddress::loopback(VISION_GROUP, 0))
        .expect("a sender on the loopback interface");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
    let mutants: Vec<Vec<u8>> = (0..4096).map(|_| mutant(&mut rng, seeds)).collect();
    let mut sent = vec![0u64; targets.len()];
    let started = Instant::now();
    let mut n = 0usize;
    while started.elapsed() < FLOOD {
        // Keep to the rate in steps of a millisecond.
        let due = (started.elapsed().as_secs_f64() * rate) as usize;
        while n < due {
            let target = n % targets.len();
            if socket
                .send_to(&mutants[n % mutants.len()], targets[target].1)
                .is_ok()
            {
                sent[target] += 1;
            }
            n += 1;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    (sent, started.elapsed())
}

/// What one match gave.
struct Played {
    report: Value,
    flood: Option<Value>,
}

fn play(name: &str, ports: Ports, seconds: f64, rate: Option<f64>) -> Played {
    let duration = seconds.to_string();
    let flags = [
        "--duration",
        duration.as_str(),
        "--vision",
        "network",
        "--referee",
        "network",
    ];
    let stop = Arc::new(AtomicBool::new(false));
    let seeds = Arc::new(Mutex::new(Vec::new()));
    let capturing = {
        let (stop, seeds) = (Arc::clone(&stop), Arc::clone(&seeds));
        std::thread::spawn(move || capture(ports, stop, seeds))
    };
    let mut stack = Stack::start_with(name, &ports.config(), &flags);
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("the match to flow", Duration::from_secs(60), |o| {
        o.newest_id("radio").is_some_and(|id| id > 120)
    });
    let flooded = rate.map(|rate| {
        // A third into the match, after the start-up.
        let start = Instant::now() + Duration::from_secs_f64((seconds / 3.0 - 2.0).max(1.0));
        observer.wait_until("the flood's start", Duration::from_secs(120), |_| {
            Instant::now() >= start
        });
        let seeds = seeds.lock().expect("seeds").clone();
        let targets = ports.targets();
        let before = kernel_drops();
        let (sent, took) = flood(&targets, &seeds, rate);
        // What the receivers had not taken yet is still theirs to drop or take.
        std::thread::sleep(Duration::from_millis(500));
        let after = kernel_drops();
        let by_port: Vec<Value> = targets
            .iter()
            .zip(&sent)
            .map(|((role, address), sent)| {
                let port = address.port();
                let count = |drops: &BTreeMap<u16, u64>| drops.get(&port).copied().unwrap_or(0);
                let dropped = count(&after).saturating_sub(count(&before));
                json!({ "role": role, "port": port, "sent": sent, "kernel_dropped": dropped })
            })
            .collect();
        let total: u64 = sent.iter().sum();
        json!({
            "datagrams": total,
            "seconds": took.as_secs_f64(),
            "rate_per_s": total as f64 / took.as_secs_f64(),
            "seeds": seeds.len(),
            "by_port": by_port,
        })
    });
    drop(observer);
    let status = stack.wait(Duration::from_secs_f64(seconds + 60.0));
    stop.store(true, Ordering::Relaxed);
    capturing.join().expect("capture");
    assert!(status.success(), "{name} match failed: {status}");
    Played {
        report: stack.report(),
        flood: flooded,
    }
}

fn stage_figures(report: &Value) -> Value {
    let stages: serde_json::Map<String, Value> = [StageId::Tracker, StageId::Sim]
        .iter()
        .chain(&[StageId::Strategy, StageId::Planner, StageId::Radio])
        .map(|stage| {
            let figures = &report["stages"][stage.name()];
            (
                stage.name().to_owned(),
                json!({
                    "rejected": figures["rejected"],
                    "restarts": figures["restarts"],
                    "skipped": figures["skipped"],
                }),
            )
        })
        .collect();
    Value::Object(stages)
}

fn print(label: &str, played: &Played) {
    let report = &played.report;
    println!(
        "{label}: {} frames, {} deadline misses; rejected: tracker {} (vision, referee), sim {} (commands); restarts: tracker {}, sim {}",
        report["frames"],
        report["deadline_misses"],
        report["stages"]["tracker"]["rejected"],
        report["stages"]["sim"]["rejected"],
        report["stages"]["tracker"]["restarts"],
        report["stages"]["sim"]["restarts"],
    );
    println!("{}", latency_header("  "));
    println!(
        "{}",
        latency_row("  end to end", &latency_from_json(&report["end_to_end_ns"]))
    );
    if let Some(flood) = &played.flood {
        println!(
            "  flood: {} datagrams in {:.2} s ({:.0}/s) from {} seeds",
            flood["datagrams"],
            flood["seconds"].as_f64().unwrap_or(0.0),
            flood["rate_per_s"].as_f64().unwrap_or(0.0),
            flood["seeds"]
        );
        for port in flood["by_port"].as_array().into_iter().flatten() {
            println!(
                "    {:<30} port {:>5}: sent {:>6}, dropped by the kernel {:>6}",
                port["role"].as_str().unwrap_or(""),
                port["port"],
                port["sent"],
                port["kernel_dropped"]
            );
        }
    }
}

fn main() {
    let seconds = seconds_from_env("SSL_BENCH_SECONDS", 40.0);
    let rate = seconds_from_env("SSL_FLOOD_RATE", 60_000.0);
    let ports = Ports {
        base: common::own_ports(8),
    };
    println!("network inputs, no flood: {seconds} s");
    let quiet = play("bench-quiet", ports, seconds, None);
    print("no flood", &quiet);
    println!("network inputs, {rate}/s for {FLOOD:?}: {seconds} s");
    let flooded = play("bench-flood", ports, seconds, Some(rate));
    print("flooded", &flooded);
    let summary = |played: &Played| {
        json!({
            "frames": played.report["frames"],
            "deadline_misses": played.report["deadline_misses"],
            "end_to_end_ns": played.report["end_to_end_ns"],
            "stages": stage_figures(&played.report),
        })
    };
    write_json(
        "flood",
        &json!({
            "seconds": seconds,
            "rate_per_s": rate,
            "quiet": summary(&quiet),
            "flooded": summary(&flooded),
            "flood": flooded.flood,
            "reports": { "quiet": quiet.report, "flooded": flooded.report },
        }),
    );
}
