use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, StageId, assert_size, impl_frame};

/// What a client asks the running supervisor.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::FromRepr)]
pub enum ControlCommand {
    /// Report every stage's state.
    Status = 0,
    /// Hot-restart one stage.
    Restart = 1,
    /// Operator stop: every robot stops at once and stays stopped until released.
    Halt = 2,
    /// Releases an operator stop.
    Release = 3,
    /// Asks the game controller for another goalkeeper (`argument`: the robot id).
    Keeper = 4,
    /// Asks the game controller to substitute a robot at the next stoppage
    /// (`argument`: the robot id).
    Substitute = 5,
    /// The referee's desk of the built-in game controller: a yellow card for a team
    /// (`argument`: the [`crate::TeamColor`]).
    YellowCard = 6,
}

/// A request to the running supervisor.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct ControlRequest {
    /// A [`ControlCommand`].
    pub command: u32,
    /// A [`StageId`], for commands about one stage.
    pub stage: u32,
    /// The command's value, for commands that take one.
    pub argument: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
}
assert_size!(ControlRequest, 16);

/// The lifecycle state of one supervised stage.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr, strum::Display)]
#[strum(serialize_all = "kebab-case")]
pub enum StageState {
    /// Spawned, not yet ready.
    #[default]
    Starting = 0,
    /// Ready and sending heartbeats.
    Running = 1,
    /// Died; waiting out the restart backoff.
    Backoff = 2,
    /// Restarted too often in a short time; still retried, at the longest backoff.
    CrashLoop = 3,
    /// Stopped by the supervisor.
    Stopped = 4,
    /// Not part of this match's configuration (e.g. vision with network vision).
    Off = 5,
}

/// One stage as the supervisor sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct StageStatus {
    /// A [`StageId`].
    pub stage: u32,
    /// A [`StageState`].
    pub state: u32,
    /// Process id of the current process (0 when none runs).
    pub pid: u32,
    /// Times the stage was restarted.
    pub restarts: u32,
    /// Frames handled per second over the last interval.
    pub rate_hz: f32,
    /// Process id of the stage's warm standby (0 when it has none).
    pub standby_pid: u32,
    /// Processing time over the last interval, ns.
    pub processing_p50_ns: u64,
    /// Processing time over the last interval, ns.
    pub processing_p99_ns: u64,
    /// Age at processing over the last interval, ns.
    pub age_p99_ns: u64,
    /// Frames taken from the trigger topic since the match started.
    pub frames_in: u64,
    /// Wake-ups that published since the match started.
    pub frames_out: u64,
    /// Trigger frames never handled since the match started.
    pub skipped: u64,
}

/// Outcome of a control request.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::FromRepr)]
pub enum ControlOutcome {
    /// Done.
    Ok = 0,
    /// The request named a stage this supervisor does not run.
    UnknownStage = 1,
    /// The request is not one this supervisor knows.
    UnknownCommand = 2,
    /// The supervisor could not carry the request out (its log says why).
    Failed = 3,
}

/// The supervisor's answer: the outcome and a snapshot of every stage.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct ControlResponse {
    /// A [`ControlOutcome`].
    pub outcome: u32,
    /// Number of valid entries in `stages`.
    pub stage_count: u32,
    /// Process id of the supervisor.
    pub supervisor_pid: u32,
    /// Nonzero while an operator stop holds the robots.
    pub operator_stop: u32,
    /// Time since the match started, ns.
    pub uptime_ns: u64,
    /// Camera frames published since the match started.
    pub frames: u64,
    /// Camera frames that missed the deadline since the match started.
    pub deadline_misses: u64,
    /// End-to-end latency over the match, ns.
    pub end_to_end_p50_ns: u64,
    /// End-to-end latency over the match, ns.
    pub end_to_end_p99_ns: u64,
    /// Every stage, in [`StageId`] order.
    pub stages: [StageStatus; StageId::COUNT],
    /// The team client's last word on its connection to the game controller (zero
    /// when it has said none).
    pub team_link: crate::TeamLinkFrame,
}
assert_size!(ControlResponse, 960);

/// The operator's stop, as the supervisor holds it; the radio obeys the newest one.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct OperatorFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Nonzero while every robot must stay stopped.
    pub stop: u32,
    /// The goalkeeper the operator wants, or [`crate::NO_KEEPER`].
    pub desired_keeper: u32,
    /// Counts the operator's substitution requests; a change is a new one.
    pub substitutions: u32,
    /// The robot the newest substitution request takes off.
    pub substituted_robot: u32,
    /// Counts the yellow cards the referee's desk gave (yellow, blue); the built-in
    /// game controller gives one for each new one.
    pub yellow_cards: [u32; 2],
}
assert_size!(OperatorFrame, 56);
impl_frame!(OperatorFrame);
