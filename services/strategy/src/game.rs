//! The referee's commands as the strategy obeys them (paper section 2: the electronic
//! referee; the league's rules for HALT, STOP, kickoffs, free kicks, penalties and ball
//! placement).
//!
//! [`GameTracker`] turns each `RefereeFrame` into a [`Game`]: the command seen from our
//! side (ours or theirs), with the league's "ball in play" rule applied: a kickoff, free
//! kick or penalty stays a restart until the ball has moved 0.05 m from where it lay
//! when the command came, then it is normal play. A frame with a command this version
//! does not know, a team colour out of range or no referee at all is taken as HALT.

use field::{Field, OurFrame, Side};
use ipc_types::{RefereeCommand as Command, RefereeFrame, TeamColor, TeamInfo};
use nalgebra::Point2;

/// How far the ball must move for a restart to be taken, m (the rules' 0.05 m).
const IN_PLAY_DISTANCE_M: f64 = 0.05;
/// A restart not taken within this is normal play, s (the rules' 10 s).
const RESTART_TIMEOUT_S: f64 = 10.0;

/// What the rules ask of our team now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Game {
    /// Every robot stands still.
    Halt,
    /// Keep 0.5 m from the ball, below 1.5 m/s, no kicks (also timeouts and goals).
    Stop,
    /// A kickoff: `prepare` while positioning (PREPARE_KICKOFF), then NORMAL_START
    /// until the ball is in play.
    Kickoff {
        /// Our kickoff.
        ours: bool,
        /// Still positioning.
        prepare: bool,
    },
    /// A free kick until the ball is in play.
    FreeKick {
        /// Our free kick.
        ours: bool,
        /// A direct free kick (a goal may be scored straight from it).
        direct: bool,
    },
    /// A penalty kick: `prepare` while positioning, then NORMAL_START until in play.
    Penalty {
        /// Our penalty.
        ours: bool,
        /// Still positioning.
        prepare: bool,
    },
    /// Ball placement toward `target` (our frame).
    Placement {
        /// We place the ball.
        ours: bool,
        /// Where it must go, in our frame.
        target: Point2<f64>,
    },
    /// Normal play: the ball is in play.
    Play,
}

impl Game {
    /// True when the rules ask every robot to keep away from the ball (STOP, and the
    /// opponent's restarts until the ball is in play).
    pub fn keep_away(&self) -> bool {
        match *self {
            Self::Stop => true,
            Self::Kickoff { ours, .. } | Self::FreeKick { ours, .. } => !ours,
            Self::Placement { ours, .. } => !ours,
            _ => false,
        }
    }

    /// True when the ball is out of play as rules 8.4.1.1 count it (STOP, a kick-off or
    /// free kick not yet taken): every robot keeps 0.2 m from the opponent's defense area.
    pub fn out_of_play(&self) -> bool {
        matches!(
            *self,
            Self::Stop | Self::FreeKick { .. } | Self::Kickoff { prepare: false, .. }
        )
    }

    /// True when our robots may touch the ball.
    pub fn may_play_ball(&self) -> bool {
        match *self {
            Self::Play => true,
            Self::Kickoff { ours, prepare } | Self::Penalty { ours, prepare } => ours && !prepare,
            Self::FreeKick { ours, .. } => ours,
            Self::Placement { ours, .. } => ours,
            Self::Halt | Self::Stop => false,
        }
    }
}

/// The restart the referee says comes next (`next_command`), seen from our side: the
/// team positions for it during the STOP before it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Next {
    /// A kickoff.
    Kickoff {
        /// Ours.
        ours: bool,
    },
    /// A free kick.
    FreeKick {
        /// Ours.
        ours: bool,
    },
    /// A penalty kick.
    Penalty {
        /// Ours.
        ours: bool,
    },
    /// FORCE_START: the ball is free for both.
    ForceStart,
}

impl Next {
    /// The restart `command` names, for `our_color`.
    pub fn of(command: Command, our_color: TeamColor) -> Option<Self> {
        let ours = |team| team == our_color;
        Some(match command {
            Command::PrepareKickoffYellow => Self::Kickoff {
                ours: ours(TeamColor::Yellow),
            },
            Command::PrepareKickoffBlue => Self::Kickoff {
                ours: ours(TeamColor::Blue),
            },
            Command::DirectFreeYellow | Command::IndirectFreeYellow => Self::FreeKick {
                ours: ours(TeamColor::Yellow),
            },
            Command::DirectFreeBlue | Command::IndirectFreeBlue => Self::FreeKick {
                ours: ours(TeamColor::Blue),
            },
            Command::PreparePenaltyYellow => Self::Penalty {
                ours: ours(TeamColor::Yellow),
            },
            Command::PreparePenaltyBlue => Self::Penalty {
                ours: ours(TeamColor::Blue),
            },
            Command::ForceStart => Self::ForceStart,
            _ => return None,
        })
    }
}

/// What the strategy takes from the referee each frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefereeView {
    /// The game state.
    pub game: Game,
    /// Our goalkeeper's id, if the referee names one we can have.
    pub goalkeeper: Option<usize>,
    /// Robots we may field.
    pub max_robots: usize,
    /// The half we defend.
    pub our_side: Side,
    /// The restart the referee announces, if it announces one.
    pub next: Option<Next>,
    /// Time left to take the current restart or placement
    /// (`current_action_time_remaining`), s, while the referee counts one.
    pub action_time_left_s: Option<f64>,
    /// Where the referee wants the ball (`designated_position`, our frame, inside the
    /// field), while it names a place: the ball is put there before the next restart
    /// even when it rolls away during the STOP.
    pub designated: Option<Point2<f64>>,
}

/// Follows the referee's commands and the ball to tell restarts from play.
#[derive(Clone, Debug, Default)]
pub struct GameTracker {
    /// Counter and command of the last frame.
    last: Option<(u32, u32)>,
    /// Where the ball was when the current command came, and when.
    restart_ball: Option<(Point2<f64>, f64)>,
    /// The last PREPARE command (a NORMAL_START continues it).
    prepared: Option<Command>,
    /// The ball has been in play since the current command.
    in_play: bool,
}

impl GameTracker {
    /// A tracker that has seen no referee yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The game from `referee` for `our_color` on `field`, with the ball at `ball` (our
    /// frame) at `time_s`.
    pub fn update(
        &mut self,
        field: &Field,
        referee: Option<&RefereeFrame>,
        our_color: TeamColor,
        ball: Option<Point2<f64>>,
        time_s: f64,
    ) -> RefereeView {
        let robots = field.size.robots_per_team as usize;
        let Some(referee) = referee else {
            return RefereeView {
                game: Game::Halt,
                goalkeeper: None,
                max_robots: robots.min(ipc_types::MAX_ROBOTS),
                our_side: Side::Negative,
                next: None,
                action_time_left_s: None,
                designated: None,
            };
        };
        let our_side = Side::defended_by(our_color, referee.blue_team_on_positive_half != 0);
        let info: &TeamInfo = match our_color {
            TeamColor::Yellow => &referee.yellow,
            TeamColor::Blue => &referee.blue,
        };
        let goalkeeper = Some(info.goalkeeper as usize).filter(|&id| id < ipc_types::MAX_ROBOTS);
        let max_robots = if info.max_allowed_bots == 0 {
            robots
        } else {
            info.max_allowed_bots as usize
        }
        .min(ipc_types::MAX_ROBOTS);
        let key = (referee.command_counter, referee.command);
        let command = referee.command();
        if self.last != Some(key) {
            self.last = Some(key);
            self.restart_ball = ball.map(|b| (b, time_s));
            self.in_play = command == Some(Command::ForceStart);
            if let Some(
                c @ (Command::PrepareKickoffYellow
                | Command::PrepareKickoffBlue
                | Command::PreparePenaltyYellow
                | Command::PreparePenaltyBlue),
            ) = command
            {
                self.prepared = Some(c);
            }
        }
        if self.restart_ball.is_none() {
            self.restart_ball = ball.map(|b| (b, time_s));
        }
        if let (Some((at, since)), Some(ball)) = (self.restart_ball, ball)
            && ((ball - at).norm() > IN_PLAY_DISTANCE_M || time_s - since > RESTART_TIMEOUT_S)
        {
            self.in_play = true;
        }
        let ours = |team: TeamColor| team == our_color;
        let frame = OurFrame::defending(our_side);
        let [x, y] = referee.designated_position;
        let designated = Point2::new(f64::from(x), f64::from(y));
        let designated = (referee.has_designated_position != 0
            && designated.x.is_finite()
            && designated.y.is_finite())
        .then(|| field.clamp_inside(frame.point(designated), 0.0));
        let game = match command {
            None | Some(Command::Halt) => Game::Halt,
            Some(
                Command::Stop
                | Command::TimeoutYellow
                | Command::TimeoutBlue
                | Command::GoalYellow
                | Command::GoalBlue,
            ) => Game::Stop,
            Some(Command::ForceStart) => Game::Play,
            Some(Command::PrepareKickoffYellow) => Game::Kickoff {
                ours: ours(TeamColor::Yellow),
                prepare: true,
            },
            Some(Command::PrepareKickoffBlue) => Game::Kickoff {
                ours: ours(TeamColor::Blue),
                prepare: true,
            },
            Some(Command::PreparePenaltyYellow) => Game::Penalty {
                ours: ours(TeamColor::Yellow),
                prepare: true,
            },
            Some(Command::PreparePenaltyBlue) => Game::Penalty {
                ours: ours(TeamColor::Blue),
                prepare: true,
            },
            Some(Command::NormalStart) if self.in_play => Game::Play,
            Some(Command::NormalStart) => match self.prepared {
                Some(Command::PrepareKickoffYellow) => Game::Kickoff {
                    ours: ours(TeamColor::Yellow),
                    prepare: false,
                },
                Some(Command::PrepareKickoffBlue) => Game::Kickoff {
                    ours: ours(TeamColor::Blue),
                    prepare: false,
                },
                Some(Command::PreparePenaltyYellow) => Game::Penalty {
                    ours: ours(TeamColor::Yellow),
                    prepare: false,
                },
                Some(Command::PreparePenaltyBlue) => Game::Penalty {
                    ours: ours(TeamColor::Blue),
                    prepare: false,
                },
                _ => Game::Play,
            },
            Some(
                c @ (Command::DirectFreeYellow
                | Command::DirectFreeBlue
                | Command::IndirectFreeYellow
                | Command::IndirectFreeBlue),
            ) => {
                if self.in_play {
                    Game::Play
                } else {
                    let team = match c {
                        Command::DirectFreeYellow | Command::IndirectFreeYellow => {
                            TeamColor::Yellow
                        }
                        _ => TeamColor::Blue,
                    };
                    Game::FreeKick {
                        ours: ours(team),
                        direct: matches!(c, Command::DirectFreeYellow | Command::DirectFreeBlue),
                    }
                }
            }
            Some(c @ (Command::BallPlacementYellow | Command::BallPlacementBlue)) => {
                let team = if c == Command::BallPlacementYellow {
                    TeamColor::Yellow
                } else {
                    TeamColor::Blue
                };
                match designated {
                    Some(target) => Game::Placement {
                        ours: ours(team),
                        target,
                    },
                    None => Game::Stop,
                }
            }
        };
        RefereeView {
            game,
            goalkeeper,
            max_robots,
            our_side,
            next: Command::from_repr(referee.next_command).and_then(|c| Next::of(c, our_color)),
            action_time_left_s: (referee.action_time_remaining_us > 0)
                .then(|| referee.action_time_remaining_us as f64 / 1e6),
            designated,
        }
    }
}
