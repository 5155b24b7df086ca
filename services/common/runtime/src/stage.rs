//! The stage loop: set up ports, then block on a WaitSet and hand each wake-up to the
//! stage's [`Handler`], recording what every frame cost.

use std::cell::RefCell;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result, anyhow};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use ipc_types::{Frame, FrameHeader, StageId, StatsFrame, stats_flags};
use tracing::{info, warn};

use stack::clock::monotonic_ns;
use stack::config::{DEFAULT_PREFIX, MatchConfig, PREFIX_ENV, StageConfig};
use stack::stats::{IntervalStats, record};

use crate::handover::Handover;
use crate::ipc::Prefix;
use crate::ports::{Input, Output, Services, listener};
use crate::standby::{self, Order};
use crate::topics::{self, Topic};

/// How often a stage publishes its stats heartbeat.
pub const STATS_INTERVAL: Duration = Duration::from_secs(1);

/// Command-line arguments every stage binary accepts.
#[derive(Clone, Debug, clap::Args)]
pub struct StageArgs {
    /// Name that isolates this stack's shared memory.
    #[arg(long, env = PREFIX_ENV, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Match configuration file (TOML); built-in defaults without one.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Only check this match configuration file, as this stage would read it, and exit:
    /// status 0 if it is good, else 1 with the error naming the key.
    #[arg(long, value_name = "FILE", conflicts_with = "config")]
    pub check_config: Option<PathBuf>,
    /// Check, live, what this stage would use in the match this configuration file
    /// describes (addresses reachable, packets arriving), print one line a check, and
    /// exit: status 0 if every check holds, else 1.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["config", "check_config"])]
    pub check_match: Option<PathBuf>,
    /// Start as a warm standby: read the configuration, load what the stage needs,
    /// create its node and hold its trigger, then wait for SIGUSR1 (from the
    /// supervisor, when the running process of this stage dies) before opening any
    /// other port; SIGTERM ends it.
    #[arg(long, conflicts_with_all = ["check_config", "check_match"])]
    pub standby: bool,
}

impl StageArgs {
    /// Arguments for a stage under `prefix` with the default configuration.
    pub fn with_prefix(prefix: &Prefix) -> Self {
        Self {
            prefix: prefix.as_str().to_owned(),
            config: None,
            check_config: None,
            check_match: None,
            standby: false,
        }
    }
}

/// Why the loop woke a handler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// The trigger registered `n`-th (with [`Stage::wake_on`] or [`Stage::wake_on_socket`])
    /// has input.
    Input(usize),
    /// The period given to [`Stage::wake_every`] passed.
    Tick,
}

/// What a stage does when it wakes.
pub trait Handler {
    /// Handles one wake-up. An error is counted as rejected and logged (rate-limited);
    /// the stage keeps running.
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()>;

    /// Runs once as the stage stops (SIGTERM, SIGINT, or its loop failing), before its
    /// final heartbeat: a stage whose silence is unsafe says its last word here.
    fn on_exit(&mut self) -> Result<()> {
        Ok(())
    }
}

/// A file descriptor a WaitSet waits on (a socket, a pidfd), borrowed: whoever owns the
/// descriptor keeps it open while the WaitSet waits on it.
#[derive(Debug)]
pub struct Descriptor(FileDescriptor);

impl Descriptor {
    /// Borrows `fd`; fails if it is not an open descriptor.
    pub fn borrow(fd: &impl std::os::fd::AsRawFd) -> Result<Self> {
        FileDescriptor::non_owning_new(fd.as_raw_fd())
            .map(Self)
            .ok_or_else(|| anyhow!("not an open file descriptor"))
    }
}

impl FileDescriptorBased for Descriptor {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.0
    }
}

impl SynchronousMultiplexing for Descriptor {}

/// Something that wakes the stage.
enum Trigger {
    /// A topic's event listener; the loop drains its notifications.
    Topic(Box<Listener<ipc::Service>>),
    /// A socket; the handler drains its datagrams.
    Socket(Descriptor),
}

/// A stage process: its node, its wake-up sources and its stats heartbeat.
pub struct Stage {
    id: StageId,
    prefix: Prefix,
    config: MatchConfig,
    /// Declared before the node, so that they drop before it.
    services: Services,
    handover: RefCell<Handover>,
    node: Node<ipc::Service>,
    triggers: Vec<Trigger>,
    tick: Option<Duration>,
}

impl Stage {
    /// Sets up stage `id`: reads its configuration and creates its node. No port is
    /// open yet; the heartbeat opens with [`Stage::run`].
    pub fn new(id: StageId, args: &StageArgs) -> Result<Self> {
        let prefix = Prefix::new(&args.prefix)?;
        let config = match &args.config {
            Some(path) => MatchConfig::load(path)?,
            None => MatchConfig::default(),
        };
        let node = prefix.node(id.name())?;
        Ok(Self {
            id,
            prefix,
            config,
            services: Services::default(),
            handover: RefCell::default(),
            node,
            triggers: Vec::new(),
            tick: None,
        })
    }

    /// Opens the services of every topic of the stack, so that ports are created from
    /// them later without opening them (a standby does this while it loads).
    pub fn open_all_services(&self) -> Result<()> {
        struct Opener<'a>(&'a Stage, Result<()>);
        impl topics::Visit for Opener<'_> {
            fn topic<T: Frame>(&mut self, topic: &Topic<T>) {
                if self.1.is_ok() {
                    self.1 = self.0.services.open(&self.0.node, topic);
                }
            }
        }
        let mut opener = Opener(self, Ok(()));
        topics::each(&mut opener);
        opener.1
    }

    /// Which stage this is.
    pub fn id(&self) -> StageId {
        self.id
    }

    /// The stack's prefix.
    pub fn prefix(&self) -> &Prefix {
        &self.prefix
    }

    /// The match configuration.
    pub fn config(&self) -> &MatchConfig {
        &self.config
    }

    /// The stage's iceoryx2 node, for services beyond topics.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Holds `trigger` from now on, for the stage's open step to take
    /// ([`Stage::subscribe`], [`Stage::wake_on`]): the stage's frames in flight when its
    /// previous process died are handed over ([`crate::handover`]). `output` is the
    /// topic the stage publishes what it makes of each trigger frame on. Called from a
    /// stage's load step, so that a standby holds the trigger while it waits.
    pub fn hold_trigger<I: Frame, O: Frame>(
        &self,
        trigger: &Topic<I>,
        output: &Topic<O>,
    ) -> Result<()> {
        let input = self.subscribe(trigger)?;
        let listener = self.services.events(&self.node, trigger, |events| {
            listener(&self.node, events, trigger)
        })?;
        let watcher = self.subscribe(output)?;
        self.handover.borrow_mut().hold((input, listener), watcher);
        Ok(())
    }

    /// Takes over from the stage's previous process, gone by now: the held triggers
    /// skip what it handled ([`crate::handover`]).
    pub(crate) fn take_over(&mut self) -> Result<()> {
        self.handover.get_mut().take_over()
    }

    /// Subscribes to `topic` (the input held since the load step, if it is a held
    /// trigger).
    pub fn subscribe<T: Frame>(&self, topic: &Topic<T>) -> Result<Input<T>> {
        if let Some(input) = self.handover.borrow_mut().input(topic) {
            return Ok(input);
        }
        self.services.pubsub(&self.node, topic, |service| {
            Input::subscribe(&self.node, service, topic, false)
        })
    }

    /// Subscribes to `topic` asking for its logger catch-up ([`Topic::catch_up`]) rather
    /// than its history: a restarted logger gets the frames it missed.
    pub fn subscribe_catching_up<T: Frame>(&self, topic: &Topic<T>) -> Result<Input<T>> {
        self.services.pubsub(&self.node, topic, |service| {
            Input::subscribe(&self.node, service, topic, true)
        })
    }

    /// Opens `topic` for publishing.
    pub fn publish<T: Frame>(&self, topic: &Topic<T>) -> Result<Output<T>> {
        self.services.pubsub(&self.node, topic, |service| {
            self.services.events(&self.node, topic, |events| {
                Output::create(&self.node, service, events, topic)
            })
        })
    }

    /// Wakes the handler with [`Wake::Input`] whenever `topic` has a new frame; returns
    /// the trigger's index in [`Wake::Input`].
    pub fn wake_on<T: Frame>(&mut self, topic: &Topic<T>) -> Result<usize> {
        let held = self.handover.get_mut().listener(topic);
        let listener = match held {
            Some(listener) => listener,
            None => self.services.events(&self.node, topic, |events| {
                listener(&self.node, events, topic)
            })?,
        };
        self.triggers.push(Trigger::Topic(Box::new(listener)));
        Ok(self.triggers.len() - 1)
    }

    /// Wakes the handler with [`Wake::Input`] whenever `socket` has datagrams. The
    /// handler must own the socket for as long as the stage runs, and read every waiting
    /// datagram when woken (or it is woken again at once).
    /// Returns the trigger's index in [`Wake::Input`].
    pub fn wake_on_socket(&mut self, socket: &impl std::os::fd::AsRawFd) -> Result<usize> {
        let descriptor = Descriptor::borrow(socket).context("not an open socket")?;
        self.triggers.push(Trigger::Socket(descriptor));
        Ok(self.triggers.len() - 1)
    }

    /// Wakes the handler with [`Wake::Tick`] every `period`, the first time as the loop
    /// starts.
    pub fn wake_every(&mut self, period: Duration) {
        self.tick = Some(period);
    }

    /// Runs the loop until SIGTERM or SIGINT, then publishes a final heartbeat.
    pub fn run(self, handler: &mut impl Handler) -> Result<()> {
        let stats = self.publish(&topics::STATS)?;
        let Self {
            id,
            config,
            services,
            node,
            triggers,
            tick,
            ..
        } = self;
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| anyhow!("creating the waitset: {e:?}"))?;
        let trigger_guards = triggers
            .iter()
            .map(|trigger| match trigger {
                Trigger::Topic(listener) => waitset.attach_notification(listener.as_ref()),
                Trigger::Socket(socket) => waitset.attach_notification(socket),
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow!("attaching a trigger: {e:?}"))?;
        let tick_guard = tick
            .map(|period| waitset.attach_interval(period))
            .transpose()
            .map_err(|e| anyhow!("attaching the tick: {e:?}"))?;
        let stats_guard = waitset
            .attach_interval(STATS_INTERVAL)
            .map_err(|e| anyhow!("attaching the heartbeat: {e:?}"))?;

        let mut ctx = Context::new(config.camera.deadline_ns());
        let mut heartbeat = Heartbeat {
            output: stats,
            stage: id,
            pid: std::process::id(),
        };
        heartbeat.publish(&mut ctx, stats_flags::READY)?;
        info!("ready");
        // The first tick comes at once, not a period late: a simulator that replaced a
        // dead one publishes its first frame as soon as it is ready.
        if tick.is_some() {
            if let Err(error) = handler.on_wake(&mut ctx, Wake::Tick) {
                ctx.reject(&error);
            }
            ctx.finish_wake();
        }

        let mut wakes = Vec::with_capacity(triggers.len() + 1);
        loop {
            wakes.clear();
            let mut stats_due = false;
            let result = match waitset.wait_and_process_once(|attachment| {
                for (index, guard) in trigger_guards.iter().enumerate() {
                    if attachment.has_event_from(guard) {
                        // The WaitSet does not consume notifications: drain them, or
                        // it wakes again at once (sockets are the handler's to read).
                        if let Trigger::Topic(listener) = &triggers[index] {
                            let _drained = listener.try_wait(|_| {});
                        }
                        wakes.push(Wake::Input(index));
                    }
                }
                if tick_guard
                    .as_ref()
                    .is_some_and(|guard| attachment.has_event_from(guard))
                {
                    wakes.push(Wake::Tick);
                }
                if attachment.has_event_from(&stats_guard) {
                    stats_due = true;
                }
                CallbackProgression::Continue
            }) {
                Ok(result) => result,
                Err(error) => {
                    say_last_word(handler);
                    return Err(anyhow!("waiting: {error:?}"));
                }
            };
            for &wake in &wakes {
                if let Err(error) = handler.on_wake(&mut ctx, wake) {
                    ctx.reject(&error);
                }
                ctx.finish_wake();
            }
            if stats_due {
                heartbeat.publish(&mut ctx, 0)?;
            }
            if matches!(
                result,
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
            ) {
                break;
            }
        }
        say_last_word(handler);
        heartbeat.publish(&mut ctx, stats_flags::FINAL)?;
        info!("stopped");
        drop(services);
        drop(node);
        Ok(())
    }
}

/// Runs the handler's [`Handler::on_exit`]; its error is logged, the stage stops anyway.
fn say_last_word(handler: &mut impl Handler) {
    if let Err(error) = handler.on_exit() {
        tracing::warn!("stopping: {error:#}");
    }
}

/// Publishes the interval's stats and starts the next interval.
struct Heartbeat {
    output: Output<StatsFrame>,
    stage: StageId,
    pid: u32,
}

impl Heartbeat {
    fn publish(&mut self, ctx: &mut Context, flags: u32) -> Result<()> {
        let now = monotonic_ns();
        self.output.send(FrameHeader::default(), |frame| {
            frame.stage = self.stage as u32;
            frame.pid = self.pid;
            frame.flags = flags;
            ctx.interval.write_into(frame, now);
        })?;
        ctx.interval.reset(now);
        Ok(())
    }
}

/// The frame a stage is handling, and when it began.
#[derive(Clone, Copy)]
struct InFlight {
    source: FrameHeader,
    started_ns: u64,
}

/// What the loop tracks for the handler: the current frame and the interval's stats.
pub struct Context {
    interval: IntervalStats,
    current: Option<InFlight>,
    published: bool,
    deadline_ns: u64,
    last_end_to_end_id: Option<u64>,
    rejected_log: RateLimitedLog,
}

impl Context {
    /// A context judging end-to-end latency against `deadline_ns`.
    pub fn new(deadline_ns: u64) -> Self {
        Self {
            interval: IntervalStats::new(monotonic_ns()),
            current: None,
            published: false,
            deadline_ns,
            last_end_to_end_id: None,
            rejected_log: RateLimitedLog::default(),
        }
    }

    /// Begins handling a frame this stage produces itself (a camera, a network
    /// receiver): outputs carry `camera_frame_id` and `capture_time_ns`.
    pub fn begin_source(&mut self, camera_frame_id: u64, capture_time_ns: u64) {
        self.begin(&FrameHeader {
            camera_frame_id,
            capture_time_ns,
            ..FrameHeader::default()
        });
    }

    /// The header of the frame being handled; outputs derive theirs from it.
    pub fn source(&self) -> FrameHeader {
        self.current.map(|c| c.source).unwrap_or_default()
    }

    /// Marks that the frame being handled reached its end of the pipeline now (the radio
    /// sent it). Each camera frame id counts once, the first time.
    pub fn mark_end_to_end(&mut self) {
        let Some(current) = self.current else {
            return;
        };
        let id = current.source.camera_frame_id;
        if current.source.capture_time_ns == 0 || self.last_end_to_end_id.is_some_and(|l| id <= l) {
            return;
        }
        self.last_end_to_end_id = Some(id);
        let latency = monotonic_ns().saturating_sub(current.source.capture_time_ns);
        record(&mut self.interval.end_to_end, latency);
        if latency <= self.deadline_ns {
            self.interval.end_to_end_on_time += 1;
        } else {
            self.interval.end_to_end_late += 1;
        }
    }

    /// Counts a rejected input or failed wake-up and logs it, at most once a second.
    pub fn reject(&mut self, error: &anyhow::Error) {
        self.interval.rejected += 1;
        self.rejected_log.log(error);
    }

    pub(crate) fn begin(&mut self, source: &FrameHeader) {
        self.finish_frame();
        let now = monotonic_ns();
        self.current = Some(InFlight {
            source: *source,
            started_ns: now,
        });
        self.interval.frames_in += 1;
        // Frames that derive from no camera frame (stats, geometry) have no age.
        if source.capture_time_ns != 0 {
            record(
                &mut self.interval.age,
                now.saturating_sub(source.capture_time_ns),
            );
            self.interval.saw_camera_frame(source.camera_frame_id);
        }
    }

    pub(crate) fn count_skipped(&mut self, frames: u64) {
        self.interval.skipped += frames;
    }

    pub(crate) fn mark_published(&mut self) {
        self.published = true;
    }

    fn finish_frame(&mut self) {
        if let Some(current) = self.current.take() {
            record(
                &mut self.interval.processing,
                monotonic_ns().saturating_sub(current.started_ns),
            );
        }
    }

    fn finish_wake(&mut self) {
        self.finish_frame();
        if std::mem::take(&mut self.published) {
            self.interval.frames_out += 1;
        }
    }
}

/// Logs the first error of each second and how many were left out before it.
#[derive(Default)]
struct RateLimitedLog {
    last_ns: u64,
    suppressed: u64,
}

impl RateLimitedLog {
    fn log(&mut self, error: &anyhow::Error) {
        let now = monotonic_ns();
        if self.last_ns != 0 && now - self.last_ns < 1_000_000_000 {
            self.suppressed += 1;
            return;
        }
        warn!(
            suppressed = self.suppressed,
            "rejected: {error:#} ({} more rejected since the last report)", self.suppressed
        );
        self.last_ns = now;
        self.suppressed = 0;
    }
}

/// Sends tracing output to stderr, tagged with the process's name; `SSL_LOG` filters it
/// (default `info`). iceoryx2's own log shows errors only unless `IOX2_LOG_LEVEL` says
/// otherwise.
pub fn init_logging(name: &'static str) -> tracing::span::EnteredSpan {
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    init_logging_with(name, std::io::stderr, ansi)
}

/// Like [`init_logging`], to any writer.
pub fn init_logging_with<W>(name: &'static str, writer: W, ansi: bool) -> tracing::span::EnteredSpan
where
    W: for<'w> tracing_subscriber::fmt::MakeWriter<'w> + Send + Sync + 'static,
{
    let filter = tracing_subscriber::EnvFilter::try_from_env("SSL_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _already_set = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(writer)
        .with_ansi(ansi)
        .with_target(false)
        .try_init();
    iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
    tracing::info_span!("stage", name).entered()
}

/// The `main` of a stage binary: logging, then the stage in two steps with its own
/// section `C` (read and checked): `load` does what needs no port (tables, models,
/// anything slow) and holds the stage's trigger ([`Stage::hold_trigger`]), `open` opens
/// the ports and returns the handler; then the loop, and
/// an exit code with the error chain printed when a step or the loop fails. With
/// `--standby` the process waits between the two steps until it is promoted
/// ([`crate::standby`]). With `--check-config FILE` it only reads and checks the file as
/// this stage would, prints what is wrong and exits.
pub fn run_stage<C: StageConfig, L, H: Handler>(
    id: StageId,
    args: &StageArgs,
    load: impl FnOnce(&Stage, C) -> Result<L>,
    open: impl FnOnce(&mut Stage, L) -> Result<H>,
) -> std::process::ExitCode {
    if let Some(path) = &args.check_match {
        return check_match::<C>(path);
    }
    run(
        id,
        args,
        |config| config.stage::<C>().map(drop),
        |stage| {
            let section = stage.config().stage::<C>()?;
            load(stage, section)
        },
        open,
    )
}

/// `--check-match FILE`: the stage's live checks of that match, one line each.
fn check_match<C: StageConfig>(path: &std::path::Path) -> std::process::ExitCode {
    let checks = MatchConfig::load(path).and_then(|config| {
        let section = config.stage::<C>()?;
        let taken =
            stack::config::MatchCheck::ok("configuration", format!("[{}] taken", C::SECTION));
        Ok(std::iter::once(taken)
            .chain(section.check_match(&config))
            .collect::<Vec<_>>())
    });
    match checks {
        Ok(checks) => {
            for check in &checks {
                println!("{check}");
            }
            if checks.iter().all(|c| c.outcome.is_ok()) {
                std::process::ExitCode::SUCCESS
            } else {
                std::process::ExitCode::FAILURE
            }
        }
        Err(error) => {
            println!("FAIL  configuration: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// [`run_stage`] for a binary with no section of its own (the benchmarks' relay, which
/// stands in for any stage): `--check-config` checks the match configuration only.
pub fn run_stage_without_section<H: Handler>(
    id: StageId,
    args: &StageArgs,
    open: impl FnOnce(&mut Stage) -> Result<H>,
) -> std::process::ExitCode {
    run(id, args, |_| Ok(()), |_| Ok(()), |stage, ()| open(stage))
}

fn run<L, H: Handler>(
    id: StageId,
    args: &StageArgs,
    check: impl FnOnce(&MatchConfig) -> Result<()>,
    load: impl FnOnce(&Stage) -> Result<L>,
    open: impl FnOnce(&mut Stage, L) -> Result<H>,
) -> std::process::ExitCode {
    if let Some(path) = &args.check_config {
        return match MatchConfig::load(path).and_then(|config| check(&config)) {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("error: {error:#}");
                std::process::ExitCode::FAILURE
            }
        };
    }
    let _span = init_logging(id.name());
    let result = Stage::new(id, args).and_then(|mut stage| {
        let loaded = load(&stage)?;
        if args.standby {
            stage.open_all_services()?;
            info!("standing by");
            if standby::wait_for_order()? == Order::Stop {
                info!("stopped without being promoted");
                return Ok(());
            }
            info!("promoted");
        }
        stage.take_over()?;
        let mut handler = open(&mut stage, loaded)?;
        stage.run(&mut handler)
    });
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            tracing::error!("{error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
