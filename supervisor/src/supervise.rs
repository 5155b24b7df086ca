//! A match: start the stages in order, watch them, restart the ones that die or fall
//! silent, answer `status` and `restart`, and stop everything cleanly at the end.
//!
//! Every stage that runs gets a warm standby (`[supervisor] warm_standby`): a spare
//! process that has loaded and waits. The WaitSet wakes on each child's pidfd, so a
//! death is seen at once, and the standby is promoted within the same wake-up; a new
//! standby is started in the background once the promoted process is ready. A
//! requested restart, a rebuilt binary or a crash loop gets a fresh process instead.

use std::collections::VecDeque;
use std::os::fd::RawFd;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result, anyhow, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use ipc_types::{
    ControlCommand, ControlOutcome, ControlRequest, ControlResponse, FrameHeader, NO_KEEPER,
    OperatorFrame, RadioFrame, RefereeFrame, SimSnapshot, StageId, StageState, StageStatus,
    StatsFrame, TeamLinkFrame, TruthFrame, stats_flags,
};
use runtime::{Descriptor, Input, Output, Prefix, topics};
use stack::MatchConfig;
use strum::IntoEnumIterator;
use tracing::{info, warn};

use crate::accounting::{Accounting, Report, Score, StageReport};
use crate::control;
use crate::policy::{
    ExitDecision, Kill, RestartPolicy, RestartRequest, STARTUP_TIMEOUT, StageHealth,
};
use crate::process::{Launcher, Role, StageProcess, describe_exit};

/// Stages started before the simulator, downstream first, so the first camera frame
/// finds every stage listening.
const DOWNSTREAM_FIRST: [StageId; 8] = [
    StageId::TeamClient,
    StageId::Viewer,
    StageId::Logger,
    StageId::Radio,
    StageId::Planner,
    StageId::Strategy,
    StageId::Tracker,
    StageId::Vision,
];

/// How long the loop waits for stats before checking children, timers and requests.
const LOOP_PERIOD: Duration = Duration::from_millis(20);

/// After the simulator stops, time for the frames in flight to reach the radio.
const DRAIN: Duration = Duration::from_millis(100);

/// Events kept for the live table.
const EVENTS_KEPT: usize = 6;

/// Standbys are started one at a time, this far apart, so that their loading (the
/// simulator's takes tens of milliseconds of a core) never lands all at once.
const STANDBY_SPACING: Duration = Duration::from_millis(200);

/// A standby that died, or could not be started, is tried again after this long.
const STANDBY_RETRY: Duration = Duration::from_secs(5);

/// One supervised stage: its process, and what the policy knows about its health.
struct Slot {
    id: StageId,
    process: Option<StageProcess>,
    /// Process id of the newest process, running or not.
    last_pid: u32,
    restarts: u32,
    health: StageHealth,
    /// The warm standby, loaded and waiting to be promoted.
    standby: Option<StageProcess>,
    /// No standby is started before this (one died or failed to start).
    standby_after: Option<Instant>,
}

impl Slot {
    fn new(id: StageId, enabled: bool) -> Self {
        Self {
            id,
            process: None,
            last_pid: 0,
            restarts: 0,
            standby: None,
            standby_after: None,
            health: if enabled {
                StageHealth::new()
            } else {
                StageHealth::off()
            },
        }
    }

    fn pid(&self) -> u32 {
        self.process.as_ref().map_or(0, |p| p.pid)
    }
}

/// The running match.
pub struct Supervisor {
    config: MatchConfig,
    policy: RestartPolicy,
    prefix: Prefix,
    launcher: Launcher,
    slots: Vec<Slot>,
    /// Processes sent SIGTERM that are not part of the match any more (replaced
    /// standbys), and when each is killed if it has not exited.
    retired: Vec<(StageProcess, Instant)>,
    /// When the next standby may be started.
    next_standby_at: Instant,
    accounting: Accounting,
    events: VecDeque<String>,
    started: Instant,
    sim_started: Option<Instant>,
    sim_stopped: Option<Instant>,
    stopping: bool,
    // iceoryx2 ports, declared before the node so that they drop before it.
    server: Server<ipc::Service, ControlRequest, (), ControlResponse, ()>,
    stats: Input<StatsFrame>,
    /// What the radio sent: the deadline is judged from it ([`Accounting::sent`]).
    radio: Input<RadioFrame>,
    /// The operator's stop, held here and published for the radio (history 1, so a
    /// restarted radio obeys it at once).
    operator_stop: bool,
    /// The goalkeeper the operator asked for, or `NO_KEEPER`.
    desired_keeper: u32,
    /// The operator's substitution requests so far, and the robot of the newest.
    substitutions: (u32, u32),
    /// The referee desk's yellow cards so far (yellow, blue).
    yellow_cards: [u32; 2],
    operator: Output<OperatorFrame>,
    /// The team client's connection, and its last word on it.
    team_link: Input<TeamLinkFrame>,
    last_team_link: TeamLinkFrame,
    /// The last truth and referee state the simulator published: a restarted simulator
    /// resumes from them. The subscriber keeps only the newest, and iceoryx2 keeps a dead
    /// publisher's frames readable.
    truth: Input<TruthFrame>,
    referee: Input<RefereeFrame>,
    /// Copies of the newest of both, taken as they come: a simulator that stops
    /// cleanly takes its shared memory, and its last frames, with it.
    last_truth: Option<Box<TruthFrame>>,
    last_referee: Option<Box<RefereeFrame>>,
    node: Node<ipc::Service>,
}

/// What the supervisor's loop sleeps on: stats heartbeats and the children's pidfds,
/// for at most [`LOOP_PERIOD`] (requests and timers are checked on every pass).
struct Pump {
    waitset: WaitSet<ipc::Service>,
    stats: Listener<ipc::Service>,
}

impl Pump {
    fn new(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            waitset: WaitSetBuilder::new()
                .create::<ipc::Service>()
                .map_err(|e| anyhow!("creating the waitset: {e:?}"))?,
            stats: runtime::open_listener(node, &topics::STATS)?,
        })
    }

    /// Sleeps until a heartbeat comes, one of `children` (pidfds) exits, or the loop
    /// period passes; true on SIGINT or SIGTERM.
    fn wait(&self, children: &[RawFd]) -> Result<bool> {
        let _stats = self
            .waitset
            .attach_notification(&self.stats)
            .map_err(|e| anyhow!("attaching the stats listener: {e:?}"))?;
        let children = children
            .iter()
            .map(Descriptor::borrow)
            .collect::<Result<Vec<_>>>()?;
        let _children = children
            .iter()
            .map(|child| self.waitset.attach_notification(child))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow!("attaching a child's pidfd: {e:?}"))?;
        let result = self
            .waitset
            .wait_and_process_once_with_timeout(
                |_| {
                    let _drained = self.stats.try_wait(|_| {});
                    CallbackProgression::Continue
                },
                LOOP_PERIOD,
            )
            .map_err(|e| anyhow!("waiting: {e:?}"))?;
        Ok(matches!(
            result,
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
        ))
    }
}

/// The stages a match with `config` runs.
pub fn match_stages(config: &MatchConfig) -> Vec<StageId> {
    let mut stages = config.game.stages();
    // The viewer and the team client check their own sections; a value that is no
    // `false` starts them, and they name the bad value.
    for (section, stage) in [
        (&config.viewer, StageId::Viewer),
        (&config.team_client, StageId::TeamClient),
    ] {
        if section.get("enabled") == Some(&toml::Value::Boolean(false)) {
            stages.retain(|&s| s != stage);
        }
    }
    stages
}

impl Supervisor {
    /// Claims the prefix and opens the supervisor's ports; starts no stage yet.
    pub fn new(config: MatchConfig, bin_dir: PathBuf, log_dir: Option<PathBuf>) -> Result<Self> {
        let prefix = Prefix::new(&config.supervisor.prefix)?;
        let dir = prefix.private_run_dir()?;
        let config_path = dir.join("match.toml");
        let snapshot = dir.join("sim-snapshot.bin");
        // A snapshot left by a match whose supervisor died is not this match's.
        match std::fs::remove_file(&snapshot) {
            Err(error) if error.kind() != std::io::ErrorKind::NotFound => {
                return Err(error).with_context(|| format!("removing {}", snapshot.display()));
            }
            _ => {}
        }
        let launcher = Launcher::new(
            bin_dir,
            prefix.as_str(),
            config_path.clone(),
            snapshot,
            log_dir,
        );
        let stages = match_stages(&config);
        launcher.check_binaries(&stages)?;

        if let Some((_, pid)) = prefix
            .live_nodes()?
            .into_iter()
            .find(|(name, _)| name == control::NODE_NAME)
        {
            bail!("a supervisor is already running on prefix {prefix} (pid {pid})");
        }
        std::fs::write(&config_path, config.to_toml()?)
            .with_context(|| format!("writing {}", config_path.display()))?;
        launcher.check_config(&stages)?;
        let node = prefix.node(control::NODE_NAME)?;
        let server = control::service(&node)?
            .server_builder()
            .create()
            .map_err(|e| anyhow!("a supervisor is already running on prefix {prefix} ({e:?})"))?;
        let stats = Input::open(&node, &topics::STATS)?;
        let radio = Input::open_catching_up(&node, &topics::RADIO)?;
        let mut operator = Output::open(&node, &topics::OPERATOR)?;
        operator.send(FrameHeader::default(), |frame| {
            frame.stop = 0;
            frame.desired_keeper = NO_KEEPER;
        })?;
        let team_link = Input::open(&node, &topics::TEAM_LINK)?;
        let truth = Input::open(&node, &topics::TRUTH)?;
        let referee = Input::open(&node, &topics::REFEREE)?;
        let deadline_ns = config.camera.deadline_ns();
        let source = config.game.source_stage();
        let slots = StageId::iter()
            .map(|id| Slot::new(id, stages.contains(&id)))
            .collect();
        Ok(Self {
            policy: RestartPolicy::from_config(&config.supervisor),
            config,
            prefix,
            launcher,
            slots,
            retired: Vec::new(),
            next_standby_at: Instant::now(),
            accounting: Accounting::new(deadline_ns, source),
            events: VecDeque::new(),
            started: Instant::now(),
            sim_started: None,
            sim_stopped: None,
            stopping: false,
            server,
            stats,
            radio,
            operator_stop: false,
            desired_keeper: NO_KEEPER,
            substitutions: (0, 0),
            yellow_cards: [0; 2],
            operator,
            team_link,
            last_team_link: bytemuck::Zeroable::zeroed(),
            truth,
            referee,
            last_truth: None,
            last_referee: None,
            node,
        })
    }

    /// Plays the match until `duration_s` passes or SIGINT/SIGTERM, calling `show` about
    /// once a second with the current status; then stops every stage and returns the
    /// report. The prefix's shared memory is gone when this returns.
    pub fn run(mut self, mut show: impl FnMut(&ControlResponse, &[String])) -> Result<Report> {
        let played = {
            let pump = Pump::new(&self.node)?;
            let played = self.play(&pump, &mut show);
            self.stop(&pump);
            played
        };
        let report = self.report();
        let prefix = self.prefix.clone();
        drop(self);
        if prefix.live_nodes().is_ok_and(|nodes| nodes.is_empty()) {
            prefix.remove_leftovers()?;
        }
        played?;
        Ok(report)
    }

    fn play(
        &mut self,
        pump: &Pump,
        show: &mut impl FnMut(&ControlResponse, &[String]),
    ) -> Result<()> {
        let downstream = self.enabled(&DOWNSTREAM_FIRST);
        for &stage in &downstream {
            self.spawn(stage)?;
        }
        self.await_ready(&downstream, pump)?;
        if self.is_enabled(StageId::Sim) {
            self.spawn(StageId::Sim)?;
            self.await_ready(&[StageId::Sim], pump)?;
        }
        self.sim_started = Some(Instant::now());
        info!("match started under prefix {}", self.prefix);

        let duration = match_duration(self.config.supervisor.duration_s)?;
        let mut next_show = Instant::now();
        loop {
            let interrupted = self.wait(pump)?;
            self.handle_everything();
            if Instant::now() >= next_show {
                show(
                    &self.status(ControlOutcome::Ok),
                    self.events.make_contiguous(),
                );
                next_show += Duration::from_secs(1);
            }
            let done =
                !duration.is_zero() && self.sim_started.is_some_and(|t| t.elapsed() >= duration);
            if interrupted || done {
                return Ok(());
            }
        }
    }

    /// Waits until every stage in `stages` reported ready; a stage that dies or stays
    /// silent fails the start.
    fn await_ready(&mut self, stages: &[StageId], pump: &Pump) -> Result<()> {
        let deadline = Instant::now() + STARTUP_TIMEOUT;
        loop {
            if self.wait(pump)? {
                bail!("interrupted while starting");
            }
            self.receive_stats();
            for slot in &mut self.slots {
                if let Some(process) = &mut slot.process
                    && let Some(status) = process.try_wait()
                {
                    bail!(
                        "{} failed to start: {} (see its output)",
                        slot.id,
                        describe_exit(status)
                    );
                }
            }
            let waiting: Vec<&str> = self
                .slots
                .iter()
                .filter(|s| stages.contains(&s.id) && s.health.state() != StageState::Running)
                .map(|s| s.id.name())
                .collect();
            if waiting.is_empty() {
                return Ok(());
            }
            if Instant::now() >= deadline {
                bail!(
                    "stages not ready after {} s: {}",
                    STARTUP_TIMEOUT.as_secs(),
                    waiting.join(", ")
                );
            }
        }
    }

    fn is_enabled(&self, stage: StageId) -> bool {
        self.slots[stage as usize].health.state() != StageState::Off
    }

    /// The stages of `stages` this match runs, in the same order.
    fn enabled(&self, stages: &[StageId]) -> Vec<StageId> {
        stages
            .iter()
            .copied()
            .filter(|&stage| self.is_enabled(stage))
            .collect()
    }

    fn handle_everything(&mut self) {
        self.receive_stats();
        self.serve_requests();
        self.watch_children();
    }

    /// Waits on `pump` for the next thing to handle.
    fn wait(&self, pump: &Pump) -> Result<bool> {
        let children: Vec<RawFd> = self
            .slots
            .iter()
            .flat_map(|slot| [&slot.process, &slot.standby])
            .flatten()
            .chain(self.retired.iter().map(|(process, _)| process))
            .filter_map(StageProcess::pidfd)
            .collect();
        pump.wait(&children)
    }

    fn spawn(&mut self, stage: StageId) -> Result<()> {
        let process = self.launcher.spawn(stage, Role::Active)?;
        info!("started {stage} (pid {})", process.pid);
        let slot = &mut self.slots[stage as usize];
        slot.last_pid = process.pid;
        slot.process = Some(process);
        slot.health.started(Instant::now());
        Ok(())
    }

    fn receive_stats(&mut self) {
        match self.team_link.latest() {
            Ok(Some(link)) => self.last_team_link = *link,
            Ok(None) => {}
            Err(error) => warn!("team link: {error:#}"),
        }
        if let Err(error) = self.keep_sim_state() {
            warn!("reading the simulator's state: {error:#}");
        }
        let accounting = &mut self.accounting;
        if let Err(error) = self.radio.drain(|frame| accounting.sent(&frame.header)) {
            warn!("{error:#}");
        }
        let mut frames = Vec::new();
        if let Err(error) = self.stats.drain(|frame| frames.push(*frame)) {
            warn!("{error:#}");
        }
        let now = Instant::now();
        for frame in frames {
            let Some(stage) = frame.stage() else {
                warn!("stats from an unknown stage {}", frame.stage);
                continue;
            };
            let slot = &mut self.slots[stage as usize];
            if slot.pid() == frame.pid {
                slot.health
                    .heartbeat(now, frame.flags & stats_flags::READY != 0);
            }
            if let Err(error) = self.accounting.merge(stage, &frame) {
                warn!("stats of {stage} refused: {error:#}");
            }
        }
    }

    fn serve_requests(&mut self) {
        loop {
            let request = match self.server.receive() {
                Ok(Some(request)) => request,
                Ok(None) => return,
                Err(error) => {
                    warn!("control request failed: {error:?}");
                    return;
                }
            };
            let outcome = match (
                ControlCommand::from_repr(request.command),
                StageId::from_repr(request.stage),
            ) {
                (Some(ControlCommand::Status), _) => ControlOutcome::Ok,
                (Some(ControlCommand::Restart), Some(stage)) => {
                    self.request_restart(stage);
                    ControlOutcome::Ok
                }
                (Some(ControlCommand::Restart), None) => ControlOutcome::UnknownStage,
                (Some(ControlCommand::Halt), _) => self.set_operator_stop(true),
                (Some(ControlCommand::Release), _) => self.set_operator_stop(false),
                (Some(ControlCommand::Keeper), _) => self.set_desired_keeper(request.argument),
                (Some(ControlCommand::Substitute), _) => self.substitute(request.argument),
                (Some(ControlCommand::YellowCard), _) => self.yellow_card(request.argument),
                (None, _) => ControlOutcome::UnknownCommand,
            };
            if let Err(error) = request.send_copy(self.status(outcome)) {
                warn!("control response failed: {error:?}");
            }
        }
    }

    /// Engages or releases the operator stop; the radio stops every robot while it holds.
    fn set_operator_stop(&mut self, stop: bool) -> ControlOutcome {
        if self.operator_stop != stop {
            self.event(if stop {
                "operator stop: every robot stops".to_owned()
            } else {
                "operator stop released".to_owned()
            });
        }
        self.operator_stop = stop;
        self.publish_operator()
    }

    /// Asks the team client for keeper `id`.
    fn set_desired_keeper(&mut self, id: u32) -> ControlOutcome {
        if id as usize >= ipc_types::MAX_ROBOTS {
            return ControlOutcome::Failed;
        }
        self.event(format!("keeper {id} asked of the game controller"));
        self.desired_keeper = id;
        self.publish_operator()
    }

    /// Asks the team client to substitute robot `id` at the next stoppage.
    fn substitute(&mut self, id: u32) -> ControlOutcome {
        if id as usize >= ipc_types::MAX_ROBOTS {
            return ControlOutcome::Failed;
        }
        self.event(format!(
            "substitution of robot {id} asked of the game controller"
        ));
        self.substitutions = (self.substitutions.0 + 1, id);
        self.publish_operator()
    }

    /// The referee's desk: a yellow card for `team` from the built-in game controller.
    fn yellow_card(&mut self, team: u32) -> ControlOutcome {
        let Some(team) = ipc_types::TeamColor::from_repr(team) else {
            return ControlOutcome::Failed;
        };
        let network = self
            .last_referee
            .as_ref()
            .is_some_and(|r| r.source == ipc_types::RefereeSource::Network as u32);
        if network {
            self.event(format!(
                "no yellow card for {team:?}: the referee comes from the network, whose game controller gives the cards"
            ));
            return ControlOutcome::Failed;
        }
        self.event(format!("yellow card for {team:?} from the referee's desk"));
        self.yellow_cards[team as usize] += 1;
        self.publish_operator()
    }

    fn publish_operator(&mut self) -> ControlOutcome {
        let (stop, keeper) = (ipc_types::flag(self.operator_stop), self.desired_keeper);
        let (substitutions, robot) = self.substitutions;
        let yellow_cards = self.yellow_cards;
        match self.operator.send(FrameHeader::default(), |frame| {
            frame.stop = stop;
            frame.desired_keeper = keeper;
            frame.substitutions = substitutions;
            frame.substituted_robot = robot;
            frame.yellow_cards = yellow_cards;
        }) {
            Ok(()) => ControlOutcome::Ok,
            Err(error) => {
                warn!("publishing the operator's frame: {error:#}");
                ControlOutcome::Failed
            }
        }
    }

    fn request_restart(&mut self, stage: StageId) {
        let slot = &mut self.slots[stage as usize];
        let running = slot.process.is_some();
        match slot
            .health
            .request_restart(&self.policy, Instant::now(), running)
        {
            RestartRequest::Ignored => return,
            RestartRequest::Terminate => {
                if let Some(process) = &slot.process {
                    process.terminate();
                }
            }
            RestartRequest::Queued => {}
        }
        // The restart is to deploy new code or configuration: so is the next standby.
        self.retire_standby(stage);
        self.event(format!("{stage} restart requested"));
    }

    /// Stops the stage's standby, if it has one; it is reaped as it exits.
    fn retire_standby(&mut self, stage: StageId) {
        if let Some(standby) = self.slots[stage as usize].standby.take() {
            standby.terminate();
            self.retired
                .push((standby, Instant::now() + self.policy.stop_timeout));
        }
    }

    /// Promotes the stage's standby in place of its dead process; false if it has no
    /// standby that runs the current binary.
    fn promote_standby(&mut self, stage: StageId) -> bool {
        let slot = &mut self.slots[stage as usize];
        let Some(standby) = slot.standby.take_if(|s| s.binary_is_current()) else {
            self.retire_standby(stage);
            return false;
        };
        if !standby.promote() {
            slot.standby = Some(standby);
            self.retire_standby(stage);
            return false;
        }
        slot.last_pid = standby.pid;
        slot.process = Some(standby);
        slot.restarts += 1;
        slot.health.started(Instant::now());
        true
    }

    /// Starts a standby for one running stage that has none, at most one every
    /// [`STANDBY_SPACING`].
    fn keep_standbys(&mut self, now: Instant) {
        if !self.config.supervisor.warm_standby || self.stopping || now < self.next_standby_at {
            return;
        }
        let Some(slot) = self.slots.iter_mut().find(|slot| {
            slot.standby.is_none()
                && slot.health.state() == StageState::Running
                && slot.standby_after.is_none_or(|at| at <= now)
        }) else {
            return;
        };
        self.next_standby_at = now + STANDBY_SPACING;
        match self.launcher.spawn(slot.id, Role::Standby) {
            Ok(standby) => {
                info!("standby of {} started (pid {})", slot.id, standby.pid);
                slot.standby = Some(standby);
                slot.standby_after = None;
            }
            Err(error) => {
                warn!("{}: no standby: {error:#}", slot.id);
                slot.standby_after = Some(now + STANDBY_RETRY);
            }
        }
    }

    /// Reaps standbys that died (a new one is started after [`STANDBY_RETRY`]) and
    /// retired processes that exited, killing those past their stop timeout.
    fn watch_spares(&mut self, now: Instant) {
        for slot in &mut self.slots {
            let Some(standby) = &mut slot.standby else {
                continue;
            };
            if let Some(status) = standby.try_wait() {
                slot.standby = None;
                if !self.stopping {
                    warn!(
                        "the standby of {} {}; another in {} s",
                        slot.id,
                        describe_exit(status),
                        STANDBY_RETRY.as_secs()
                    );
                    slot.standby_after = Some(now + STANDBY_RETRY);
                }
            }
        }
        self.retired.retain_mut(|(process, kill_at)| {
            if process.try_wait().is_some() {
                return false;
            }
            if *kill_at <= now {
                process.kill();
                return false;
            }
            true
        });
    }

    /// Reaps the stages that exited, kills the ones the policy gives up on, and starts
    /// the ones whose restart is due.
    fn watch_children(&mut self) {
        let now = Instant::now();
        self.watch_spares(now);
        for index in 0..self.slots.len() {
            let slot = &mut self.slots[index];
            let stage = slot.id;
            let Some(process) = &mut slot.process else {
                if slot.health.restart_due(now) {
                    self.respawn(stage);
                }
                continue;
            };
            let ended = if let Some(status) = process.try_wait() {
                Some(describe_exit(status))
            } else if let Some(kill) = slot.health.check(&self.policy, now) {
                process.kill();
                Some(describe_kill(kill))
            } else {
                None
            };
            if let Some(how) = ended {
                self.on_exit(stage, &how);
            }
        }
        self.keep_standbys(now);
    }

    /// The stage's process is gone (`how` says why): restart it as the policy says.
    fn on_exit(&mut self, stage: StageId, how: &str) {
        if stage == StageId::Sim {
            if self.stopping {
                self.sim_stopped = Some(Instant::now());
            } else if let Err(error) = self.save_sim_snapshot() {
                warn!("the restarted simulator starts anew: {error:#}");
            }
        }
        let slot = &mut self.slots[stage as usize];
        slot.process = None;
        match slot.health.exited(&self.policy, Instant::now()) {
            ExitDecision::Stay => {}
            ExitDecision::RestartNow => {
                self.event(format!("{stage} {how}; restarting"));
                self.respawn(stage);
            }
            ExitDecision::RestartLater(backoff)
                if !backoff.crash_loop && self.promote_standby(stage) =>
            {
                let pid = self.slots[stage as usize].pid();
                self.event(format!("{stage} {how}; its standby took over (pid {pid})"));
            }
            ExitDecision::RestartLater(backoff) => {
                let delay = backoff.delay.as_millis();
                let message = if backoff.crash_loop {
                    format!(
                        "{stage} {how}; CRASH LOOP: {} restarts in {} s, next in {delay} ms",
                        backoff.restarts_in_window,
                        self.policy.crash_loop_window.as_secs()
                    )
                } else {
                    format!("{stage} {how}; restarting in {delay} ms")
                };
                self.event(message);
            }
        }
        // After the promotion, which need not wait for it: the promoted process's own
        // ports clean up after the dead one as they open.
        if let Err(error) = self.prefix.remove_dead_nodes() {
            warn!("removing what {stage} left behind: {error:#}");
        }
        if self.slots[stage as usize]
            .health
            .restart_due(Instant::now())
        {
            self.respawn(stage);
        }
    }

    /// Copies the newest truth and referee state, if new ones came.
    fn keep_sim_state(&mut self) -> Result<()> {
        if let Some(truth) = self.truth.latest()? {
            **self.last_truth.get_or_insert_with(bytemuck::zeroed_box) = *truth;
        }
        if let Some(referee) = self.referee.latest()? {
            **self.last_referee.get_or_insert_with(bytemuck::zeroed_box) = *referee;
        }
        Ok(())
    }

    /// Saves the simulator's last published truth and referee state, read before its
    /// resources are removed, for the next simulator to resume from.
    fn save_sim_snapshot(&mut self) -> Result<()> {
        self.keep_sim_state()?;
        let Some(truth) = self.last_truth.as_deref() else {
            return Ok(());
        };
        let referee = self
            .last_referee
            .as_deref()
            .context("the simulator published truth but no referee state")?;
        let path = self.launcher.sim_snapshot();
        std::fs::write(path, bytemuck::bytes_of(&SimSnapshot::new(truth, referee)))
            .with_context(|| format!("writing {}", path.display()))?;
        self.launcher.resume_sim();
        Ok(())
    }

    fn respawn(&mut self, stage: StageId) {
        match self.spawn(stage) {
            Ok(()) => self.slots[stage as usize].restarts += 1,
            Err(error) => {
                self.event(format!("{stage} could not be started: {error:#}"));
                self.on_exit(stage, "was not started");
            }
        }
    }

    fn event(&mut self, message: String) {
        warn!("{message}");
        let elapsed = self.started.elapsed().as_secs();
        self.events.push_back(format!(
            "{:02}:{:02}:{:02} {message}",
            elapsed / 3600,
            elapsed / 60 % 60,
            elapsed % 60
        ));
        while self.events.len() > EVENTS_KEPT {
            self.events.pop_front();
        }
    }

    /// Stops the simulator, lets the frames in flight arrive, then stops the rest.
    fn stop(&mut self, pump: &Pump) {
        self.stopping = true;
        for slot in &mut self.slots {
            slot.health.end_of_match();
        }
        for stage in StageId::iter() {
            self.retire_standby(stage);
        }
        let timeout = self.policy.stop_timeout;
        self.stop_stages(&[StageId::Sim], timeout, pump);
        let drain_until = Instant::now() + DRAIN;
        while Instant::now() < drain_until {
            let _ = self.wait(pump);
            self.receive_stats();
        }
        let rest: Vec<StageId> = DOWNSTREAM_FIRST.to_vec();
        self.stop_stages(&rest, timeout, pump);
        self.receive_stats();
        if let Err(error) = self.prefix.remove_dead_nodes() {
            warn!("removing stale resources: {error:#}");
        }
        info!("all stages stopped");
    }

    fn stop_stages(&mut self, stages: &[StageId], timeout: Duration, pump: &Pump) {
        let deadline = Instant::now() + timeout;
        for &stage in stages {
            let slot = &mut self.slots[stage as usize];
            if let Some(process) = &slot.process {
                process.terminate();
                slot.health.terminating(deadline);
            }
        }
        while !self.retired.is_empty()
            || stages
                .iter()
                .any(|&stage| self.slots[stage as usize].process.is_some())
        {
            let _ = self.wait(pump);
            self.receive_stats();
            self.watch_children();
        }
    }

    /// A snapshot of every stage and the end-to-end figures.
    pub fn status(&self, outcome: ControlOutcome) -> ControlResponse {
        let mut response = ControlResponse {
            outcome: outcome as u32,
            stage_count: self.slots.len() as u32,
            supervisor_pid: std::process::id(),
            operator_stop: ipc_types::flag(self.operator_stop),
            uptime_ns: self.started.elapsed().as_nanos() as u64,
            frames: self.accounting.frames(),
            deadline_misses: self.accounting.deadline_misses(self.sim_stopped.is_some()),
            end_to_end_p50_ns: self.accounting.end_to_end().p50,
            end_to_end_p99_ns: self.accounting.end_to_end().p99,
            stages: [StageStatus::default(); StageId::COUNT],
            team_link: self.last_team_link,
        };
        for (slot, status) in self.slots.iter().zip(response.stages.iter_mut()) {
            *status = StageStatus {
                stage: slot.id as u32,
                state: slot.health.state() as u32,
                pid: slot.pid(),
                standby_pid: slot.standby.as_ref().map_or(0, |s| s.pid),
                restarts: slot.restarts,
                ..StageStatus::default()
            };
            if let Some(totals) = self.accounting.stage(slot.id) {
                let interval = totals.last_interval;
                status.rate_hz = interval.rate_hz as f32;
                status.processing_p50_ns = interval.processing.p50;
                status.processing_p99_ns = interval.processing.p99;
                status.age_p99_ns = interval.age.p99;
                status.frames_in = totals.frames_in;
                status.frames_out = totals.frames_out;
                status.skipped = totals.skipped;
            }
        }
        response
    }

    fn report(&mut self) -> Report {
        let score = match self.referee.latest() {
            Ok(Some(referee)) => Score {
                blue: referee.blue.score,
                yellow: referee.yellow.score,
            },
            _ => Score::default(),
        };
        let played = match (self.sim_started, self.sim_stopped) {
            (Some(start), Some(stop)) => stop.duration_since(start),
            (Some(start), None) => start.elapsed(),
            _ => Duration::ZERO,
        };
        Report {
            duration_s: played.as_secs_f64(),
            frames: self.accounting.frames(),
            deadline_ms: self.accounting.deadline_ms(),
            deadline_misses: self.accounting.deadline_misses(true),
            end_to_end_ns: self.accounting.end_to_end(),
            stages: self
                .slots
                .iter()
                .map(|slot| {
                    (
                        slot.id.name(),
                        StageReport::new(
                            slot.last_pid,
                            slot.restarts,
                            self.accounting.stage(slot.id),
                        ),
                    )
                })
                .collect(),
            score,
        }
    }
}

/// How long a match of `duration_s` seconds plays (zero: until stopped). The
/// configuration's check refuses what no [`Duration`] holds; this refuses it again
/// rather than panic, should a value ever get past it.
fn match_duration(duration_s: f64) -> Result<Duration> {
    Duration::try_from_secs_f64(duration_s)
        .map_err(|e| anyhow!("supervisor.duration_s = {duration_s} is no duration: {e}"))
}

/// What the event says of a process the policy had killed.
fn describe_kill(kill: Kill) -> String {
    match kill {
        Kill::StopTimedOut => "killed after it did not stop in time".to_owned(),
        Kill::Silent { timeout } => {
            format!("killed: no heartbeat for {:.1} s", timeout.as_secs_f64())
        }
        Kill::NotReady { grace } => {
            format!(
                "killed: not ready {:.1} s after its start",
                grace.as_secs_f64()
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn match_duration_of_huge_negative_or_nan_seconds_is_an_error_not_a_panic() {
        assert_eq!(match_duration(0.0).expect("zero"), Duration::ZERO);
        assert_eq!(
            match_duration(1.5).expect("valid"),
            Duration::from_millis(1_500)
        );
        for bad in [1e30, -1.0, f64::NAN, f64::INFINITY] {
            let error = match_duration(bad).expect_err("no duration").to_string();
            assert!(
                error.contains(&format!("supervisor.duration_s = {bad}")),
                "{error}"
            );
        }
    }
}
