use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, assert_size, impl_frame};

/// Game stages, numbered as in the league's `Referee.Stage`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, strum::FromRepr)]
#[allow(missing_docs)]
pub enum RefereeStage {
    #[default]
    NormalFirstHalfPre = 0,
    NormalFirstHalf = 1,
    NormalHalfTime = 2,
    NormalSecondHalfPre = 3,
    NormalSecondHalf = 4,
    ExtraTimeBreak = 5,
    ExtraFirstHalfPre = 6,
    ExtraFirstHalf = 7,
    ExtraHalfTime = 8,
    ExtraSecondHalfPre = 9,
    ExtraSecondHalf = 10,
    PenaltyShootoutBreak = 11,
    PenaltyShootout = 12,
    PostGame = 13,
}

/// Referee commands, numbered as in the league's `Referee.Command`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, strum::FromRepr)]
#[allow(missing_docs)]
pub enum RefereeCommand {
    #[default]
    Halt = 0,
    Stop = 1,
    NormalStart = 2,
    ForceStart = 3,
    PrepareKickoffYellow = 4,
    PrepareKickoffBlue = 5,
    PreparePenaltyYellow = 6,
    PreparePenaltyBlue = 7,
    DirectFreeYellow = 8,
    DirectFreeBlue = 9,
    IndirectFreeYellow = 10,
    IndirectFreeBlue = 11,
    TimeoutYellow = 12,
    TimeoutBlue = 13,
    GoalYellow = 14,
    GoalBlue = 15,
    BallPlacementYellow = 16,
    BallPlacementBlue = 17,
}

/// Marks `next_command` as absent.
pub const NO_COMMAND: u32 = u32::MAX;

/// Where a referee frame came from.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
pub enum RefereeSource {
    /// The simulator's built-in game controller.
    #[default]
    Simulator = 0,
    /// A game controller on the network.
    Network = 1,
}

/// One team's referee information, as in the league's `Referee.TeamInfo`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable, ZeroCopySend)]
pub struct TeamInfo {
    /// Goals scored.
    pub score: u32,
    /// Red cards received.
    pub red_cards: u32,
    /// Yellow cards received.
    pub yellow_cards: u32,
    /// Timeouts left.
    pub timeouts: u32,
    /// Timeout time left, in microseconds.
    pub timeout_time_us: u32,
    /// Robot id of the goalkeeper.
    pub goalkeeper: u32,
    /// Fouls committed.
    pub foul_counter: u32,
    /// Failed ball placements.
    pub ball_placement_failures: u32,
    /// Nonzero if the team may place the ball.
    pub can_place_ball: u32,
    /// Robots the team may have on the field.
    pub max_allowed_bots: u32,
    /// Nonzero when the team asked to substitute a robot at the next stoppage.
    pub bot_substitution_intent: u32,
    /// Nonzero while the team may substitute robots.
    pub bot_substitution_allowed: u32,
    /// Substitutions the team has left in this half.
    pub bot_substitutions_left: u32,
    /// Time left for the substitution under way, microseconds.
    pub bot_substitution_time_left_us: u32,
    /// Time left of each active yellow card, microseconds, the soonest first; zero
    /// past the last (the league's `yellow_card_times`, cut at [`YELLOW_CARD_SLOTS`]).
    pub yellow_card_times_us: [u32; YELLOW_CARD_SLOTS],
    /// The team's name, as the game controller spells it ([`crate::read_text`]).
    pub name: [u8; TEAM_NAME_BYTES],
}

/// Active yellow cards a frame carries per team (the league's rules give a team a red
/// card long before it holds more at once).
pub const YELLOW_CARD_SLOTS: usize = 4;

/// Game events a frame carries as lines.
pub const GAME_EVENT_SLOTS: usize = 4;

/// Bytes a game event's line may take in a frame.
pub const GAME_EVENT_BYTES: usize = 64;

/// Bytes a team's name may take in a frame.
pub const TEAM_NAME_BYTES: usize = 32;

/// Bytes the referee's status message may take in a frame.
pub const STATUS_MESSAGE_BYTES: usize = 96;

impl TeamInfo {
    /// The team's name.
    pub fn name(&self) -> &str {
        crate::read_text(&self.name)
    }
}

/// The referee's state, field-fixed, as in the league's `Referee` message. One
/// publisher per stack (the simulator's referee or the network input), with history,
/// so a stage that starts late knows the game state at once.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct RefereeFrame {
    /// Common header.
    pub header: FrameHeader,
    /// When the referee sent this, unix microseconds.
    pub packet_timestamp_us: u64,
    /// When the current command was issued, unix microseconds.
    pub command_timestamp_us: u64,
    /// Time left in the stage, microseconds (negative in overtime).
    pub stage_time_left_us: i64,
    /// Time left for the current action, microseconds.
    pub action_time_remaining_us: i64,
    /// A [`RefereeStage`].
    pub stage: u32,
    /// A [`RefereeCommand`].
    pub command: u32,
    /// Counts issued commands; a change means a new command.
    pub command_counter: u32,
    /// The command that follows, a [`RefereeCommand`] or [`NO_COMMAND`].
    pub next_command: u32,
    /// Ball placement target, field-fixed.
    pub designated_position: [f32; 2],
    /// Nonzero when `designated_position` is set.
    pub has_designated_position: u32,
    /// Nonzero when the blue team defends the positive-x half.
    pub blue_team_on_positive_half: u32,
    /// A [`RefereeSource`].
    pub source: u32,
    /// Game events since the game last ran (the league's `game_events`); the newest
    /// are in `game_events`.
    pub game_event_count: u32,
    /// The yellow team.
    pub yellow: TeamInfo,
    /// The blue team.
    pub blue: TeamInfo,
    /// A message for the teams from the game controller ([`crate::read_text`]).
    pub status_message: [u8; STATUS_MESSAGE_BYTES],
    /// The game events since the game last ran, as readable lines
    /// ([`crate::read_text`]): the newest `min(game_event_count, GAME_EVENT_SLOTS)`,
    /// oldest first, then empty slots.
    pub game_events: [[u8; GAME_EVENT_BYTES]; GAME_EVENT_SLOTS],
}
assert_size!(RefereeFrame, 664);
impl_frame!(RefereeFrame);

impl RefereeFrame {
    /// The current command, if it is one this version knows.
    pub fn command(&self) -> Option<RefereeCommand> {
        RefereeCommand::from_repr(self.command)
    }

    /// The current stage, if it is one this version knows.
    pub fn stage(&self) -> Option<RefereeStage> {
        RefereeStage::from_repr(self.stage)
    }

    /// The team named `name`, if exactly one is; `None` for an empty name.
    pub fn color_named(&self, name: &str) -> Option<crate::TeamColor> {
        let yellow = !name.is_empty() && self.yellow.name() == name;
        let blue = !name.is_empty() && self.blue.name() == name;
        match (yellow, blue) {
            (true, false) => Some(crate::TeamColor::Yellow),
            (false, true) => Some(crate::TeamColor::Blue),
            _ => None,
        }
    }

    /// The team of `color`.
    pub fn team(&self, color: crate::TeamColor) -> &TeamInfo {
        match color {
            crate::TeamColor::Yellow => &self.yellow,
            crate::TeamColor::Blue => &self.blue,
        }
    }

    /// The lines of the game events the frame carries, oldest first.
    pub fn game_event_lines(&self) -> impl Iterator<Item = &str> {
        let carried = (self.game_event_count as usize).min(GAME_EVENT_SLOTS);
        self.game_events[..carried]
            .iter()
            .map(|line| crate::read_text(line))
    }

    /// Sets the game events to `lines` (all since the game last ran, oldest first);
    /// the newest [`GAME_EVENT_SLOTS`] are kept.
    pub fn set_game_events<'a>(&mut self, lines: impl ExactSizeIterator<Item = &'a str>) {
        let count = lines.len();
        self.game_event_count = u32::try_from(count).unwrap_or(u32::MAX);
        self.game_events = [[0; GAME_EVENT_BYTES]; GAME_EVENT_SLOTS];
        let skip = count.saturating_sub(GAME_EVENT_SLOTS);
        for (slot, line) in self.game_events.iter_mut().zip(lines.skip(skip)) {
            crate::write_text(slot, line);
        }
    }

    /// The team of `color`, to change.
    pub fn team_mut(&mut self, color: crate::TeamColor) -> &mut TeamInfo {
        match color {
            crate::TeamColor::Yellow => &mut self.yellow,
            crate::TeamColor::Blue => &mut self.blue,
        }
    }
}
