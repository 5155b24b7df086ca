//! What the supervisor decides about a stage, kept apart from the processes it decides
//! about: when a slow or silent stage is killed, how long a dead one waits for its
//! restart, when restarts add up to a crash loop, and when a stage is healthy again.
//!
//! It exists so that these rules can be read in one place and tested without starting
//! a process: nothing here spawns, signals or waits for one, touches iceoryx2 or reads
//! the clock (every method takes `now`). `supervise` does what the answers say.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ipc_types::StageState;
use stack::config::SupervisorConfig;

/// How long a stage may take from its start to its first READY heartbeat: at the start
/// of the match, and after every restart (the heartbeat timeout applies only after).
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(10);

/// A stage that ran this long since it was ready is healthy again: its backoff resets.
pub const HEALTHY_AFTER: Duration = Duration::from_secs(10);

/// The backoff doubles at most this many times (then only `backoff_max` caps it).
const MAX_DOUBLINGS: u32 = 20;

/// The limits every stage is watched with.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RestartPolicy {
    /// Wait before the first restart of a stage that died.
    pub backoff_initial: Duration,
    /// Longest wait between restarts of a stage that keeps dying.
    pub backoff_max: Duration,
    /// Restarts within `crash_loop_window` that make a crash loop.
    pub crash_loop_restarts: usize,
    /// Window for counting restarts.
    pub crash_loop_window: Duration,
    /// A ready stage whose heartbeat is silent longer than this is killed.
    pub heartbeat_timeout: Duration,
    /// A stage not ready longer than this after its start is killed.
    pub startup_grace: Duration,
    /// A stage ready this long before it dies counts as healthy: its backoff resets.
    pub healthy_after: Duration,
    /// How long a stage may take to exit after SIGTERM before it is killed.
    pub stop_timeout: Duration,
}

impl RestartPolicy {
    /// The policy of the `[supervisor]` section. The start-up grace is
    /// [`STARTUP_TIMEOUT`], or the heartbeat timeout if that is longer, so that a
    /// starting stage never gets less time than a running one.
    pub fn from_config(config: &SupervisorConfig) -> Self {
        let heartbeat_timeout = Duration::from_millis(config.heartbeat_timeout_ms);
        Self {
            backoff_initial: Duration::from_millis(config.restart_backoff_initial_ms),
            backoff_max: Duration::from_millis(config.restart_backoff_max_ms),
            crash_loop_restarts: config.crash_loop_restarts as usize,
            crash_loop_window: Duration::from_secs(config.crash_loop_window_s),
            heartbeat_timeout,
            startup_grace: STARTUP_TIMEOUT.max(heartbeat_timeout),
            healthy_after: HEALTHY_AFTER,
            stop_timeout: Duration::from_millis(config.stop_timeout_ms),
        }
    }

    /// The wait before the restart after the `failures`-th failure in a row:
    /// `backoff_initial * 2^(failures - 1)`, the exponent at most 20, capped at
    /// `backoff_max`.
    pub fn backoff(&self, failures: u32) -> Duration {
        let exponent = failures.saturating_sub(1).min(MAX_DOUBLINGS);
        self.backoff_initial
            .saturating_mul(1 << exponent)
            .min(self.backoff_max)
    }
}

/// Why [`StageHealth::check`] wants a stage's process killed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kill {
    /// It was sent SIGTERM and did not exit within the stop timeout.
    StopTimedOut,
    /// It was ready, then its heartbeat was silent longer than `timeout`.
    Silent {
        /// The heartbeat timeout it exceeded.
        timeout: Duration,
    },
    /// It did not report ready within `grace` of its start.
    NotReady {
        /// The start-up grace it exceeded.
        grace: Duration,
    },
}

/// What to do after a stage's process ended (or could not be started).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExitDecision {
    /// The match is ending: the stage stays stopped.
    Stay,
    /// The operator asked for this restart: start it again now. Not a failure.
    RestartNow,
    /// It failed: start it again once [`StageHealth::restart_due`] says so.
    RestartLater(Backoff),
}

/// The restart of a stage that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Backoff {
    /// Wait before the restart.
    pub delay: Duration,
    /// Whether the restarts within the window make a crash loop.
    pub crash_loop: bool,
    /// Restarts within the crash-loop window, this one included.
    pub restarts_in_window: usize,
}

/// What a requested restart needs from the caller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RestartRequest {
    /// The stage is not part of this match: nothing to do.
    Ignored,
    /// Send the running process SIGTERM. [`StageHealth::check`] asks for a kill if it
    /// outlives the stop timeout; [`StageHealth::exited`] then says restart now.
    Terminate,
    /// No process runs: [`StageHealth::restart_due`] is true from now on.
    Queued,
}

/// What the supervisor knows about one stage between its processes: its state, its
/// failures in a row, its recent restarts, its heartbeats and its pending timers.
#[derive(Clone, Debug)]
pub struct StageHealth {
    state: StageState,
    /// Failures in a row; reset by a healthy run.
    failures: u32,
    /// When each restart after a failure was decided, oldest first, within the window.
    recent_restarts: VecDeque<Instant>,
    /// When the current process started; `None` while none runs.
    started_at: Option<Instant>,
    /// When the current process first reported ready.
    ready_at: Option<Instant>,
    last_heartbeat: Option<Instant>,
    /// When the stage is due to start again.
    restart_at: Option<Instant>,
    /// When a process that was sent SIGTERM is killed.
    kill_at: Option<Instant>,
    /// The running process was stopped to restart it: its exit is not a failure.
    restart_requested: bool,
    /// The match is ending: no restarts, no heartbeat kills.
    ending: bool,
}

impl StageHealth {
    /// A stage of this match that has not started yet.
    pub fn new() -> Self {
        Self::with_state(StageState::Stopped)
    }

    /// A stage this match does not run; it never starts.
    pub fn off() -> Self {
        Self::with_state(StageState::Off)
    }

    fn with_state(state: StageState) -> Self {
        Self {
            state,
            failures: 0,
            recent_restarts: VecDeque::new(),
            started_at: None,
            ready_at: None,
            last_heartbeat: None,
            restart_at: None,
            kill_at: None,
            restart_requested: false,
            ending: false,
        }
    }

    /// The state `status` shows.
    pub fn state(&self) -> StageState {
        self.state
    }

    /// A process of the stage started at `now`: it is starting (a crash-looping stage
    /// stays marked as such until it is ready) and has the start-up grace to get ready.
    pub fn started(&mut self, now: Instant) {
        if self.state != StageState::CrashLoop {
            self.state = StageState::Starting;
        }
        self.started_at = Some(now);
        self.ready_at = None;
        self.last_heartbeat = Some(now);
        self.restart_at = None;
        self.kill_at = None;
        self.restart_requested = false;
    }

    /// The current process sent a heartbeat at `now`; `ready` when it carries the READY
    /// flag. The first READY since the start makes the stage running. Ignored while no
    /// process runs.
    pub fn heartbeat(&mut self, now: Instant, ready: bool) {
        if self.started_at.is_none() {
            return;
        }
        self.last_heartbeat = Some(now);
        if ready && self.state != StageState::Running {
            self.state = StageState::Running;
            self.ready_at = Some(now);
        }
    }

    /// Whether the running process must be killed at `now`: it outlived a SIGTERM by
    /// the stop timeout, or (not while the match ends) it was not ready within the
    /// start-up grace, or was ready and then silent past the heartbeat timeout.
    pub fn check(&self, policy: &RestartPolicy, now: Instant) -> Option<Kill> {
        if self.kill_at.is_some_and(|at| at <= now) {
            return Some(Kill::StopTimedOut);
        }
        if self.ending {
            return None;
        }
        let started_at = self.started_at?;
        match self.ready_at {
            None if now.saturating_duration_since(started_at) > policy.startup_grace => {
                Some(Kill::NotReady {
                    grace: policy.startup_grace,
                })
            }
            Some(_)
                if self.last_heartbeat.is_some_and(|at| {
                    now.saturating_duration_since(at) > policy.heartbeat_timeout
                }) =>
            {
                Some(Kill::Silent {
                    timeout: policy.heartbeat_timeout,
                })
            }
            _ => None,
        }
    }

    /// The operator asked at `now` for a restart; `running` when a process runs.
    /// Neither the request nor the exit it causes counts as a failure.
    pub fn request_restart(
        &mut self,
        policy: &RestartPolicy,
        now: Instant,
        running: bool,
    ) -> RestartRequest {
        if self.state == StageState::Off {
            RestartRequest::Ignored
        } else if running {
            self.restart_requested = true;
            self.kill_at = Some(now + policy.stop_timeout);
            RestartRequest::Terminate
        } else {
            self.restart_at = Some(now);
            RestartRequest::Queued
        }
    }

    /// Whether the stage, with no process, is due to start again at `now`.
    pub fn restart_due(&self, now: Instant) -> bool {
        !self.ending && self.restart_at.is_some_and(|at| at <= now)
    }

    /// The match is ending: from now on no restart is due, no heartbeat kills, and an
    /// exit leaves the stage stopped.
    pub fn end_of_match(&mut self) {
        self.ending = true;
        self.restart_at = None;
    }

    /// The running process was sent SIGTERM to stop it: [`StageHealth::check`] asks for
    /// a kill from `kill_at`.
    pub fn terminating(&mut self, kill_at: Instant) {
        self.kill_at = Some(kill_at);
    }

    /// The process ended, or could not be started, at `now`: what next. A failure
    /// doubles the backoff (reset first if the stage had been ready for
    /// `healthy_after`) and counts towards a crash loop; a requested restart and the end
    /// of the match do neither.
    pub fn exited(&mut self, policy: &RestartPolicy, now: Instant) -> ExitDecision {
        if self.state == StageState::Running
            && self
                .ready_at
                .is_some_and(|at| now.saturating_duration_since(at) >= policy.healthy_after)
        {
            self.failures = 0;
        }
        self.started_at = None;
        self.ready_at = None;
        self.kill_at = None;
        if self.ending {
            self.state = StageState::Stopped;
            return ExitDecision::Stay;
        }
        if std::mem::take(&mut self.restart_requested) {
            return ExitDecision::RestartNow;
        }
        self.failures = self.failures.saturating_add(1);
        let delay = policy.backoff(self.failures);
        self.restart_at = Some(now + delay);
        self.recent_restarts.push_back(now);
        while self
            .recent_restarts
            .front()
            .is_some_and(|&at| now.saturating_duration_since(at) > policy.crash_loop_window)
        {
            self.recent_restarts.pop_front();
        }
        let restarts_in_window = self.recent_restarts.len();
        let crash_loop = restarts_in_window >= policy.crash_loop_restarts;
        self.state = if crash_loop {
            StageState::CrashLoop
        } else {
            StageState::Backoff
        };
        ExitDecision::RestartLater(Backoff {
            delay,
            crash_loop,
            restarts_in_window,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(millis: u64) -> Duration {
        Duration::from_millis(millis)
    }

    fn secs(seconds: u64) -> Duration {
        Duration::from_secs(seconds)
    }

    /// The defaults: 50 ms doubling to 5 s, 5 restarts in 30 s, 3 s heartbeat timeout.
    fn policy() -> RestartPolicy {
        RestartPolicy::from_config(&SupervisorConfig::default())
    }

    /// The delay of a failure exit at `now`; panics on any other decision.
    fn fail(health: &mut StageHealth, policy: &RestartPolicy, now: Instant) -> Backoff {
        match health.exited(policy, now) {
            ExitDecision::RestartLater(backoff) => backoff,
            other => panic!("expected a failure, got {other:?}"),
        }
    }

    #[test]
    fn from_config_reads_the_supervisor_section() {
        let policy = policy();
        assert_eq!(policy.backoff_initial, ms(50));
        assert_eq!(policy.backoff_max, ms(5_000));
        assert_eq!(policy.crash_loop_restarts, 5);
        assert_eq!(policy.crash_loop_window, secs(30));
        assert_eq!(policy.heartbeat_timeout, ms(3_000));
        assert_eq!(policy.startup_grace, STARTUP_TIMEOUT);
        assert_eq!(policy.healthy_after, HEALTHY_AFTER);
        assert_eq!(policy.stop_timeout, ms(900));
    }

    #[test]
    fn startup_grace_is_never_shorter_than_the_heartbeat_timeout() {
        let config = SupervisorConfig {
            heartbeat_timeout_ms: 30_000,
            ..SupervisorConfig::default()
        };
        assert_eq!(RestartPolicy::from_config(&config).startup_grace, secs(30));
    }

    #[test]
    fn backoff_doubles_and_caps() {
        let policy = policy();
        let delays: Vec<Duration> = (1..=9).map(|failures| policy.backoff(failures)).collect();
        let expected = [50, 100, 200, 400, 800, 1_600, 3_200, 5_000, 5_000].map(ms);
        assert_eq!(delays, expected);
        // The exponent stops at 20: no overflow however many failures.
        let uncapped = RestartPolicy {
            backoff_max: Duration::MAX,
            ..policy.clone()
        };
        assert_eq!(uncapped.backoff(21), ms(50) * (1 << 20));
        assert_eq!(uncapped.backoff(u32::MAX), ms(50) * (1 << 20));
        assert_eq!(policy.backoff(u32::MAX), ms(5_000));
    }

    #[test]
    fn consecutive_failures_double_the_restart_delay() {
        let policy = policy();
        let mut health = StageHealth::new();
        let mut now = Instant::now();
        let mut delays = Vec::new();
        for _ in 0..4 {
            health.started(now);
            now += ms(10);
            let backoff = fail(&mut health, &policy, now);
            assert_eq!(health.state(), StageState::Backoff);
            assert!(!health.restart_due(now + backoff.delay - ms(1)));
            assert!(health.restart_due(now + backoff.delay));
            delays.push(backoff.delay);
            now += backoff.delay;
        }
        assert_eq!(delays, [50, 100, 200, 400].map(ms));
    }

    #[test]
    fn failures_reset_after_a_healthy_run() {
        let policy = policy();
        let mut health = StageHealth::new();
        let mut now = Instant::now();
        for _ in 0..3 {
            health.started(now);
            now += ms(10);
            now += fail(&mut health, &policy, now).delay;
        }
        // Ready, but dies just before it counts as healthy: the backoff keeps doubling.
        health.started(now);
        health.heartbeat(now + ms(10), true);
        let delay = fail(&mut health, &policy, now + ms(10) + HEALTHY_AFTER - ms(1)).delay;
        assert_eq!(delay, ms(400));
        now += secs(20);
        // Ready for HEALTHY_AFTER: the next failure waits the initial backoff again.
        health.started(now);
        health.heartbeat(now + ms(10), true);
        let delay = fail(&mut health, &policy, now + ms(10) + HEALTHY_AFTER).delay;
        assert_eq!(delay, ms(50));
    }

    #[test]
    fn a_long_run_that_never_got_ready_is_not_healthy() {
        let policy = policy();
        let mut health = StageHealth::new();
        let now = Instant::now();
        health.started(now);
        let _ = fail(&mut health, &policy, now);
        health.started(now + secs(1));
        health.heartbeat(now + secs(2), false);
        assert_eq!(health.state(), StageState::Starting);
        let delay = fail(&mut health, &policy, now + secs(1) + HEALTHY_AFTER * 2).delay;
        assert_eq!(delay, ms(100));
    }

    #[test]
    fn crash_loop_detected_at_n_restarts_within_the_window() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        for restart in 1..=5 {
            let now = start + secs(restart);
            health.started(now);
            let backoff = fail(&mut health, &policy, now + ms(500));
            assert_eq!(backoff.restarts_in_window, restart as usize);
            assert_eq!(backoff.crash_loop, restart == 5, "restart {restart}");
        }
        assert_eq!(health.state(), StageState::CrashLoop);
        // Still retried; it stays marked as crash-looping until it is ready.
        assert!(health.restart_due(start + secs(10)));
        health.started(start + secs(10));
        assert_eq!(health.state(), StageState::CrashLoop);
        health.heartbeat(start + secs(11), true);
        assert_eq!(health.state(), StageState::Running);
    }

    #[test]
    fn no_crash_loop_when_restarts_are_spread_out() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        // One failure every 10 s: a 30 s window holds at most 4 of them (a restart
        // exactly a window old still counts, one older does not).
        for restart in 0..10 {
            let now = start + secs(10 * restart);
            health.started(now);
            let backoff = fail(&mut health, &policy, now + ms(500));
            assert!(!backoff.crash_loop, "restart {restart}");
            assert_eq!(backoff.restarts_in_window, (restart as usize + 1).min(4));
            assert_eq!(health.state(), StageState::Backoff);
        }
    }

    #[test]
    fn heartbeat_timeout_kills_only_after_ready() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        // Silent while starting: longer than the heartbeat timeout is fine ...
        assert_eq!(
            health.check(&policy, start + policy.heartbeat_timeout * 2),
            None
        );
        assert_eq!(health.check(&policy, start + STARTUP_TIMEOUT), None);
        // ... but not longer than the start-up grace.
        assert_eq!(
            health.check(&policy, start + STARTUP_TIMEOUT + ms(1)),
            Some(Kill::NotReady {
                grace: STARTUP_TIMEOUT
            })
        );
        // Ready after 8 s: from now on the heartbeat timeout applies, the grace no more.
        let ready = start + secs(8);
        health.heartbeat(ready, true);
        assert_eq!(health.state(), StageState::Running);
        assert_eq!(
            health.check(&policy, ready + policy.heartbeat_timeout),
            None
        );
        assert_eq!(
            health.check(&policy, ready + policy.heartbeat_timeout + ms(1)),
            Some(Kill::Silent {
                timeout: policy.heartbeat_timeout
            })
        );
        // Heartbeats keep it alive past the grace.
        let later = ready + secs(2);
        health.heartbeat(later, false);
        assert_eq!(
            health.check(&policy, later + policy.heartbeat_timeout),
            None
        );
    }

    #[test]
    fn startup_grace_restarts_with_every_process() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        health.heartbeat(start + secs(1), true);
        let _ = fail(&mut health, &policy, start + secs(2));
        // The new process gets the grace, not the heartbeat timeout of the old one.
        let restart = start + secs(3);
        health.started(restart);
        assert_eq!(health.state(), StageState::Starting);
        assert_eq!(health.check(&policy, restart + secs(9)), None);
        assert!(matches!(
            health.check(&policy, restart + secs(11)),
            Some(Kill::NotReady { .. })
        ));
    }

    #[test]
    fn a_requested_restart_is_not_a_failure() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        let _ = fail(&mut health, &policy, start + secs(1));
        health.started(start + secs(2));
        health.heartbeat(start + secs(3), true);

        let asked = start + secs(4);
        assert_eq!(
            health.request_restart(&policy, asked, true),
            RestartRequest::Terminate
        );
        // A process that ignores SIGTERM is killed after the stop timeout.
        assert_eq!(
            health.check(&policy, asked + policy.stop_timeout - ms(1)),
            None
        );
        assert_eq!(
            health.check(&policy, asked + policy.stop_timeout),
            Some(Kill::StopTimedOut)
        );
        assert_eq!(
            health.exited(&policy, asked + policy.stop_timeout),
            ExitDecision::RestartNow
        );
        // The next failure is the second in a row, and the second restart in the window.
        health.started(start + secs(5));
        let backoff = fail(&mut health, &policy, start + secs(6));
        assert_eq!(backoff.delay, ms(100));
        assert_eq!(backoff.restarts_in_window, 2);
    }

    #[test]
    fn a_requested_restart_without_a_process_is_due_at_once() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        let delay = fail(&mut health, &policy, start).delay;
        assert!(!health.restart_due(start + ms(1)));
        assert_eq!(
            health.request_restart(&policy, start + ms(1), false),
            RestartRequest::Queued
        );
        assert!(health.restart_due(start + ms(1)));
        assert!(delay > ms(1));
    }

    #[test]
    fn an_off_stage_ignores_restart_requests() {
        let policy = policy();
        let mut health = StageHealth::off();
        let now = Instant::now();
        assert_eq!(
            health.request_restart(&policy, now, false),
            RestartRequest::Ignored
        );
        assert!(!health.restart_due(now));
        assert_eq!(health.state(), StageState::Off);
    }

    #[test]
    fn the_end_of_the_match_stops_restarts_and_heartbeat_kills() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        health.heartbeat(start, true);
        health.end_of_match();
        // Silent for long, but the match is ending: no heartbeat kill ...
        assert_eq!(health.check(&policy, start + secs(60)), None);
        // ... only the stop timeout after SIGTERM.
        health.terminating(start + secs(61));
        assert_eq!(
            health.check(&policy, start + secs(61)),
            Some(Kill::StopTimedOut)
        );
        assert_eq!(health.exited(&policy, start + secs(61)), ExitDecision::Stay);
        assert_eq!(health.state(), StageState::Stopped);
        assert!(!health.restart_due(start + secs(3600)));
    }

    #[test]
    fn a_stage_that_dies_in_backoff_at_the_end_is_not_restarted() {
        let policy = policy();
        let mut health = StageHealth::new();
        let start = Instant::now();
        health.started(start);
        let delay = fail(&mut health, &policy, start).delay;
        health.end_of_match();
        assert!(!health.restart_due(start + delay));
        assert_eq!(health.state(), StageState::Backoff);
    }
}
