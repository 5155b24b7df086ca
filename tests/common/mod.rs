//! Harness for tests that start real processes: a supervisor under a prefix of its own
//! that is cleaned up even when the test fails, and an observer that waits on iceoryx2
//! events instead of sleeping.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use ipc_types::{Frame, StageId, StatsFrame};
use runtime::{Input, Prefix, Topic, topics};

/// The directory of the release binaries next to the running test.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("tests run from target/<profile>/deps")
        .to_path_buf();
    assert!(
        dir.join("supervisor").is_file(),
        "no supervisor in {}: run `cargo build --release --workspace --bins` first",
        dir.display()
    );
    dir
}

/// A prefix no other test or stack uses: `name`, shortened to fit, the process id and
/// a counter.
pub fn unique_prefix(name: &str) -> Prefix {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let unique = format!("-{}-{n}", std::process::id());
    let keep = 20usize.saturating_sub(unique.len()).min(name.len());
    Prefix::new(&format!("{}{unique}", &name[..keep])).expect("valid prefix")
}

/// Runs the supervisor binary to completion with `args`.
pub fn supervisor(args: &[&str]) -> Output {
    Command::new(bin_dir().join("supervisor"))
        .args(args)
        .env_remove(stack::config::PREFIX_ENV)
        .output()
        .expect("run the supervisor")
}

/// A match configuration for tests: a small camera, a short heartbeat timeout, and the
/// viewer on a port the system picks (so that parallel stacks never collide).
pub const TEST_CONFIG: &str = "[camera]\nwidth = 640\nheight = 512\n\n[supervisor]\nheartbeat_timeout_ms = 1500\n\n[viewer]\naddress = \"127.0.0.1:0\"\n";

/// A running supervisor under its own prefix. Dropping it kills whatever still runs
/// and removes every resource of the prefix, so a failing test leaves nothing behind.
pub struct Stack {
    pub prefix: Prefix,
    pub report: PathBuf,
    child: Option<Child>,
    dir: PathBuf,
}

impl Stack {
    /// Starts `supervisor match --headless` with [`TEST_CONFIG`] and `extra` flags.
    pub fn start(name: &str, extra: &[&str]) -> Self {
        Self::start_with(name, TEST_CONFIG, extra)
    }

    /// Starts `supervisor match --headless` with the configuration `config` (TOML).
    pub fn start_with(name: &str, config_text: &str, extra: &[&str]) -> Self {
        let prefix = unique_prefix(name);
        let dir = std::env::temp_dir().join(format!("ssl-test-{prefix}"));
        std::fs::create_dir_all(&dir).expect("test directory");
        let config = dir.join("match.toml");
        std::fs::write(&config, config_text).expect("test config");
        let report = dir.join("report.json");
        let mut command = Command::new(bin_dir().join("supervisor"));
        command
            .args(["match", "--headless", "--prefix", prefix.as_str()])
            .arg("--config")
            .arg(&config)
            .arg("--report")
            .arg(&report)
            .args(extra)
            // Recordings and stage logs go to the test's directory, removed with it.
            .env(stack::paths::DATA_ENV, &dir)
            .stdin(Stdio::null());
        // SAFETY: only prctl, which is async-signal-safe, runs between fork and exec.
        // A test killed by its harness takes its supervisor (and so its stages) along.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut command, || {
                nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)?;
                Ok(())
            });
        }
        let child = command.spawn().expect("start the supervisor");
        Self {
            prefix,
            report,
            child: Some(child),
            dir,
        }
    }

    /// The supervisor's process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Sends `signal` to the supervisor.
    pub fn signal(&self, signal: nix::sys::signal::Signal) {
        send_signal(self.pid(), signal);
    }

    /// Waits for the supervisor to exit (failing the test after `timeout`).
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let child = self.child.as_mut().expect("supervisor running");
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = child.try_wait().expect("wait for the supervisor") {
                self.child = None;
                return status;
            }
            assert!(
                Instant::now() < deadline,
                "supervisor still running after {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Where the stack's logger records (the default directory under the test's data
    /// directory).
    pub fn recordings(&self) -> PathBuf {
        self.dir.join("ssl-stack").join("recordings")
    }

    /// The report the supervisor wrote.
    pub fn report(&self) -> serde_json::Value {
        let text = std::fs::read_to_string(&self.report).expect("report written");
        serde_json::from_str(&text).expect("report is JSON")
    }

    /// `supervisor status --json` against this stack.
    pub fn status(&self) -> serde_json::Value {
        let output = supervisor(&["status", "--json", "--prefix", self.prefix.as_str()]);
        assert!(output.status.success(), "status failed: {output:?}");
        serde_json::from_slice(&output.stdout).expect("status is JSON")
    }

    /// The pid of `stage`'s standby once it has loaded and waits for its promotion
    /// (asleep in `sigwait`); fails the test after `timeout`.
    pub fn waiting_standby(&self, stage: StageId, timeout: Duration) -> u32 {
        let deadline = Instant::now() + timeout;
        loop {
            let status = self.status();
            let pid = status["stages"][stage.name()]["standby_pid"]
                .as_u64()
                .unwrap_or(0) as u32;
            let waiting = std::fs::read_to_string(format!("/proc/{pid}/wchan"))
                .is_ok_and(|wchan| wchan.contains("sigtimedwait"));
            if pid != 0 && waiting {
                return pid;
            }
            assert!(
                Instant::now() < deadline,
                "{stage} has no waiting standby: {status}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            // The stages get SIGTERM from the kernel when their supervisor dies.
            let _ = child.kill();
            let _ = child.wait();
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        while self
            .prefix
            .live_nodes()
            .is_ok_and(|nodes| !nodes.is_empty())
            && Instant::now() < deadline
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.prefix.remove_dead_nodes();
        let _ = self.prefix.remove_leftovers();
        for file in self.prefix.shm_files() {
            let _ = std::fs::remove_file(file);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Sends `signal` to process `pid`.
pub fn send_signal(pid: u32, signal: nix::sys::signal::Signal) {
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid as i32), signal)
        .unwrap_or_else(|e| panic!("signal {signal} to {pid}: {e}"));
}

/// True while process `pid` exists.
pub fn alive(pid: u32) -> bool {
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid as i32), None).is_ok()
}

/// One frame as the observer saw it.
#[derive(Clone, Copy, Debug)]
pub struct Seen {
    pub camera_frame_id: u64,
    pub capture_time_ns: u64,
    pub publish_time_ns: u64,
    pub sequence: u64,
}

/// A stats frame as the observer saw it.
#[derive(Clone, Copy, Debug)]
pub struct Heartbeat {
    pub pid: u32,
    pub flags: u32,
    pub frames_in: u64,
}

/// What an observer has seen so far.
#[derive(Default)]
pub struct Records {
    pub stats: BTreeMap<StageId, Vec<Heartbeat>>,
    pub topics: BTreeMap<&'static str, Vec<Seen>>,
}

impl Records {
    /// Distinct processes of `stage` that sent stats, oldest first. A restarted stage
    /// shows up at once: its first stats frame says it is ready.
    pub fn pids(&self, stage: StageId) -> Vec<u32> {
        let mut pids: Vec<u32> = Vec::new();
        for heartbeat in self.stats.get(&stage).into_iter().flatten() {
            if !pids.contains(&heartbeat.pid) {
                pids.push(heartbeat.pid);
            }
        }
        pids
    }

    /// Frames seen on `topic`.
    pub fn seen(&self, topic: &str) -> &[Seen] {
        self.topics.get(topic).map_or(&[], Vec::as_slice)
    }

    /// Highest camera frame id seen on `topic`.
    pub fn newest_id(&self, topic: &str) -> Option<u64> {
        self.seen(topic).iter().map(|s| s.camera_frame_id).max()
    }
}

/// Watches a stack from a node of its own: every stats frame and every frame of the
/// pipeline's small topics that derives from a camera frame.
pub struct Observer {
    records: Records,
    inputs: Vec<Box<dyn Drain>>,
    stats_input: Input<StatsFrame>,
    wakeups: Wakeups,
    _node: Node<ipc::Service>,
}

impl std::ops::Deref for Observer {
    type Target = Records;
    fn deref(&self) -> &Records {
        &self.records
    }
}

trait Drain {
    fn drain_into(&mut self, seen: &mut BTreeMap<&'static str, Vec<Seen>>);
}

struct Watched<T: Frame> {
    name: &'static str,
    input: Input<T>,
}

impl<T: Frame> Drain for Watched<T> {
    fn drain_into(&mut self, seen: &mut BTreeMap<&'static str, Vec<Seen>>) {
        let list = seen.entry(self.name).or_default();
        self.input
            .drain(|frame| {
                let header = frame.header();
                // Frames derived from no camera frame (the radio's watchdog stops) say
                // nothing about the flow of camera frames.
                if header.capture_time_ns == 0 {
                    return;
                }
                list.push(Seen {
                    camera_frame_id: header.camera_frame_id,
                    capture_time_ns: header.capture_time_ns,
                    publish_time_ns: header.publish_time_ns,
                    sequence: header.sequence,
                });
            })
            .expect("receive");
    }
}

fn watch<T: Frame>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
    inputs: &mut Vec<Box<dyn Drain>>,
    wakeups: Wakeups,
) -> Wakeups {
    inputs.push(Box::new(Watched {
        name: topic.name,
        input: Input::open(node, topic).expect("subscribe"),
    }));
    wakeups.on(node, topic)
}

impl Observer {
    /// Starts watching the stack under `prefix`.
    pub fn new(prefix: &Prefix) -> Self {
        let node = prefix.node("observer").expect("observer node");
        let mut inputs: Vec<Box<dyn Drain>> = Vec::new();
        let mut wakeups = Wakeups::default().on(&node, &topics::STATS);
        wakeups = watch(&node, &topics::TRUTH, &mut inputs, wakeups);
        wakeups = watch(&node, &topics::DETECTIONS, &mut inputs, wakeups);
        wakeups = watch(&node, &topics::WORLD, &mut inputs, wakeups);
        wakeups = watch(&node, &topics::TASKS, &mut inputs, wakeups);
        wakeups = watch(&node, &topics::COMMANDS, &mut inputs, wakeups);
        wakeups = watch(&node, &topics::RADIO, &mut inputs, wakeups);
        Self {
            records: Records::default(),
            inputs,
            stats_input: Input::open(&node, &topics::STATS).expect("subscribe to stats"),
            wakeups,
            _node: node,
        }
    }

    /// Waits, woken by the stack's frames, until `done` holds; fails the test with
    /// `what` after `timeout`.
    pub fn wait_until(
        &mut self,
        what: &str,
        timeout: Duration,
        mut done: impl FnMut(&Records) -> bool,
    ) {
        let (inputs, records, stats_input) =
            (&mut self.inputs, &mut self.records, &mut self.stats_input);
        self.wakeups.until(what, timeout, || {
            for input in inputs.iter_mut() {
                input.drain_into(&mut records.topics);
            }
            let stats = &mut records.stats;
            stats_input
                .drain(|frame| {
                    if let Some(stage) = frame.stage() {
                        stats.entry(stage).or_default().push(Heartbeat {
                            pid: frame.pid,
                            flags: frame.flags,
                            frames_in: frame.frames_in,
                        });
                    }
                })
                .expect("receive stats");
            done(records)
        });
    }
}

/// Event listeners on topics: a test sleeps on them until what it waits for holds,
/// instead of sleeping for a guessed time.
#[derive(Default)]
pub struct Wakeups {
    listeners: Vec<Listener<ipc::Service>>,
}

impl Wakeups {
    /// Also wakes when `topic` has a new frame.
    pub fn on<T: Frame>(self, node: &Node<ipc::Service>, topic: &Topic<T>) -> Self {
        self.try_on(node, topic).expect("listen")
    }

    /// [`Wakeups::on`], or why the topic's events could not be opened.
    pub fn try_on<T: Frame>(
        mut self,
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
    ) -> anyhow::Result<Self> {
        self.listeners.push(runtime::open_listener(node, topic)?);
        Ok(self)
    }

    /// Calls `done` whenever one of the topics has news (and at least every 200 ms)
    /// until it returns true; fails the test with `what` after `timeout`.
    pub fn until(&self, what: &str, timeout: Duration, mut done: impl FnMut() -> bool) {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .expect("waitset");
        let _guards: Vec<_> = self
            .listeners
            .iter()
            .map(|listener| waitset.attach_notification(listener).expect("attach"))
            .collect();
        let deadline = Instant::now() + timeout;
        while !done() {
            let left = deadline.saturating_duration_since(Instant::now());
            assert!(
                !left.is_zero(),
                "timed out after {timeout:?} waiting for {what}"
            );
            waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        for listener in &self.listeners {
                            let _ = listener.try_wait(|_| {});
                        }
                        CallbackProgression::Continue
                    },
                    left.min(Duration::from_millis(200)),
                )
                .expect("wait");
        }
    }
}

/// Every stage, in data-flow order.
pub fn all_stages() -> Vec<StageId> {
    use strum::IntoEnumIterator;
    StageId::iter().collect()
}

/// The topic each stage publishes its frames on, for the ones that have one.
pub fn output_topic(stage: StageId) -> Option<&'static str> {
    match stage {
        StageId::Sim => Some(topics::TRUTH.name),
        StageId::Vision => Some(topics::DETECTIONS.name),
        StageId::Tracker => Some(topics::WORLD.name),
        StageId::Strategy => Some(topics::TASKS.name),
        StageId::Planner => Some(topics::COMMANDS.name),
        StageId::Radio => Some(topics::RADIO.name),
        StageId::Logger | StageId::Viewer | StageId::TeamClient => None,
    }
}

/// One stage binary started alone under a prefix of its own, with `config` (TOML);
/// killed and cleaned up on drop.
pub struct LoneStage {
    pub prefix: Prefix,
    child: Child,
    dir: PathBuf,
}

impl LoneStage {
    /// Starts `binary` with `config`.
    pub fn start(binary: &str, name: &str, config: &str) -> Self {
        let prefix = unique_prefix(name);
        let dir = std::env::temp_dir().join(format!("ssl-test-{prefix}"));
        std::fs::create_dir_all(&dir).expect("test directory");
        let path = dir.join("match.toml");
        std::fs::write(&path, config).expect("config");
        let mut command = Command::new(bin_dir().join(binary));
        command
            .args(["--prefix", prefix.as_str()])
            .arg("--config")
            .arg(&path)
            .env(stack::paths::DATA_ENV, &dir)
            .stdin(Stdio::null());
        // SAFETY: only prctl, which is async-signal-safe, runs between fork and exec.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut command, || {
                nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)?;
                Ok(())
            });
        }
        let child = command.spawn().expect("start the stage");
        Self { prefix, child, dir }
    }

    /// True while the process runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for LoneStage {
    fn drop(&mut self) {
        // A stage the test already stopped has nothing left to signal.
        if self.running() {
            send_signal(self.child.id(), nix::sys::signal::Signal::SIGTERM);
        }
        let _ = self.child.wait();
        let _ = self.prefix.remove_dead_nodes();
        let _ = self.prefix.remove_leftovers();
        for file in self.prefix.shm_files() {
            let _ = std::fs::remove_file(file);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Slots of four ports each a test process has.
pub const PORT_SLOTS: u16 = 10;

/// Four UDP ports of this test process's own (from its process id and `slot`, below
/// [`PORT_SLOTS`]): each process has a range of its own, so no two processes' slots
/// meet (they did when the range was narrower than the slots).
pub fn own_ports(slot: u16) -> u16 {
    assert!(slot < PORT_SLOTS, "port slot {slot} of {PORT_SLOTS}");
    20_000 + (std::process::id() % 1_000) as u16 * (4 * PORT_SLOTS) + slot * 4
}
