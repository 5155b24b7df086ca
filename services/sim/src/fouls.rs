//! Fouls as a referee calls them, counted per team and kind, so that matches in the
//! simulator show how often each team breaks each rule. The built-in game controller
//! calls goals, balls out, no progress, too many robots and placement interference
//! itself; [`FoulWatch`] counts the league's other fouls the way the automatic referees
//! detect them, and never changes the game: a foul that would stop a real game is
//! counted, and play goes on.
//!
//! Sources, cited per kind and threshold below: the rules (RoboCup-SSL/ssl-rules at
//! 4300196f9e11e8f79c28d1804db852d4a8067330, `chapters/offenses.adoc`), the game
//! controller (RoboCup-SSL/ssl-game-controller at
//! 78a9b3bbbc06d1869f37d57923f2106418f2572e) and TIGERs Mannheim's AutoReferee
//! (TIGERs-Mannheim/AutoReferee at 9a2394c6f4e7dc87d986cb8209d35420157cdb6f, the
//! detectors in `modules/moduli-autoreferee/src/main/java/edu/tigers/autoreferee/engine/detector/`).
//! Where an autoref works around tracking noise, the simulator's exact world is used
//! instead, as said where it is decided.

use std::ops::{Add, AddAssign};

use field::{Division, Field, Side};
use ipc_types::{RefereeCommand as Command, RefereeStage as Stage, TeamColor};
use nalgebra::{Point2, Vector2};

use crate::Simulation;
use crate::physics::{BallMotion, Physics, Robot, RobotContact};
use crate::referee::{GameController, is_running};

/// The grace period and cooldown of the rules, s: robots have 2 s to obey a new
/// command (8.4.1.1, 8.4.3.2), a foul while the ball is out of play is raised again
/// after 2 s per team (8.4.3), and a non-stopping foul after 2 s (8.4.2). TIGERs'
/// `RuleConstraints.gracePeriod` and the detectors' cooldowns are the same 2 s.
const GRACE_S: f64 = 2.0;

/// Robots must move slower than this during STOP, m/s (rules 5.1.1 and 8.4.3.2).
const STOP_SPEED_M_S: f64 = 1.5;
/// How long a robot must be too fast in STOP before it is called, s (TIGERs
/// `BotStopSpeedDetector.minViolationDuration`, against tracking glitches).
const STOP_SPEED_MIN_S: f64 = 0.3;

/// How far the defending team keeps from the ball at a kick-off or free kick, m (rules
/// 5.3.3 and 8.4.3.1; the game controller's `DistanceToBallInStop`).
const KICK_POINT_DISTANCE_M: f64 = 0.5;
/// Tolerance on that distance, m (TIGERs `DefenderToKickPointDistanceDetector.margin`).
const KICK_POINT_TOLERANCE_M: f64 = 0.02;

/// Tolerance on [`Field::OUT_OF_PLAY_AREA_DISTANCE_M`], m (TIGERs
/// `AttackerToDefenseAreaDistanceDetector.INACCURACY_TOLERANCE`).
const DEFENSE_AREA_TOLERANCE_M: f64 = 0.015;

/// An attacker is partially inside a defense area once this much of its hull is inside,
/// m (TIGERs `BotInDefenseAreaDetector.partialTouchMargin`).
const PARTIAL_INSIDE_M: f64 = 0.02;
/// Touches right after the ball came into play are not judged for the defense areas,
/// s (TIGERs `BotInDefenseAreaDetector`, for penalty kicks).
const IN_PLAY_WAIT_S: f64 = 0.5;

/// A robot must not dribble the ball further than this, m (rules 8.4.1.8; TIGERs
/// `DribblingDetector.maxDribblingLength`).
const DRIBBLE_LIMIT_M: f64 = 1.0;
/// A ball this close to a robot's hull has not come observably away from it, m (the
/// 10 mm TIGERs' `BotLastTouchedBallCalculator` adds to the robot's and ball's radii).
const TOUCH_MARGIN_M: f64 = 0.01;

/// How long the ball may stay in a defense area in Division A and B, s (rules
/// 8.4.1.7 and the appendix's timings; the game controller's `KeeperHeldBallTimeout`
/// in `internal/app/config/config.go`).
const KEEPER_HELD_BALL_S: [f64; 2] = [5.0, 10.0];

/// The ball must not be accelerated faster than this in 3D, m/s (rules 8.4.2.2).
const BALL_SPEED_LIMIT_M_S: f64 = 6.5;
/// Tolerance on the ball speed, m/s (TIGERs `BallSpeedingDetector`: above the limit
/// plus 0.01).
const BALL_SPEED_TOLERANCE_M_S: f64 = 0.01;
/// A ball faster than this is a measuring error, not a kick, m/s (TIGERs
/// `BallSpeedingDetector.topSpeedThreshold`).
const BALL_SPEED_IMPLAUSIBLE_M_S: f64 = 12.0;

/// Robots meeting faster than this along the line between them crash, m/s (rules
/// 8.4.2.3; TIGERs `BotCollisionDetector.crashVelThreshold`).
const CRASH_SPEED_M_S: f64 = 1.5;
/// Robots whose speeds differ by less than this are both at fault, m/s (rules 8.4.2.3;
/// TIGERs `BotCollisionDetector.minSpeedDiff`).
const CRASH_DRAWN_SPEED_DIFFERENCE_M_S: f64 = 0.3;

/// A push longer than this is a foul, m (TIGERs `PushingDetector.maxAllowedPushDistance`).
const PUSH_DISTANCE_M: f64 = 0.2;
/// A push counts only when the pushed robot moved within this angle of the line from
/// the pusher through it, rad (TIGERs `PushingDetector.maxPushAngle`).
const PUSH_ANGLE_RAD: f64 = 0.7;
/// Robots this close (between hulls) touch each other, m (TIGERs
/// `PushingDetector.botExtraMargin`).
const PUSH_TOUCH_MARGIN_M: f64 = 0.01;

/// A kind of foul, named by its game event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FoulKind {
    /// A robot near the opponent's defense area during STOP or before a kick-off or free
    /// kick is in play (rules 8.4.1.1 "Robot Too Close To Opponent Defense Area"): its
    /// hull closer than 0.2 m (less TIGERs' 15 mm tolerance) to the area, 2 s after the
    /// command, again every 2 s per robot, unless a defender pushes it there (TIGERs
    /// `AttackerToDefenseAreaDistanceDetector`).
    AttackerTooCloseToDefenseArea,
    /// A robot other than the keeper touching the ball while entirely inside its own
    /// defense area (rules 8.4.1.5 "Multiple Defenders"; the foul counter is not raised,
    /// a penalty kick follows), unless an attacker touches it, nor while both teams
    /// touch the ball (TIGERs `BotInDefenseAreaDetector`).
    DefenderInDefenseArea,
    /// The ball kept in a defense area longer than 5 s (Division A) or 10 s (B) while the
    /// game runs, for the team defending it (rules 8.4.1.7 "Keeper Held Ball"; called by
    /// the game controller, `internal/app/engine/process_keeper_held_ball.go`), once per
    /// stay.
    KeeperHeldBall,
    /// A robot dribbling the ball further than 1 m from where its contact began (rules
    /// 8.4.1.8 "Excessive Dribbling"); the contact lasts until the ball is 10 mm clear
    /// of the hull (TIGERs `DribblingDetector`), and counts once.
    BotDribbledBallTooFar,
    /// A robot pushing an opponent it touches (or that touches the ball with it) more
    /// than 0.2 m, or into the opponent's own defense area (rules 8.4.1.2 "Pushing",
    /// called by the human referee; detected as TIGERs `PushingDetector` does).
    BotPushedBot,
    /// A robot touching the ball while partially or fully inside the opponent's defense
    /// area (rules 8.4.2.1 "Attacker Touched Ball In Opponent Defense Area"): 20 mm of
    /// its hull inside, again after 2 s per robot (TIGERs `BotInDefenseAreaDetector`).
    AttackerTouchedBallInDefenseArea,
    /// A robot accelerating the ball faster than 6.5 m/s in 3D (rules 8.4.2.2 "Ball
    /// Speed"; TIGERs `BallSpeedingDetector`: above 6.51 m/s, below an implausible
    /// 12 m/s), once per touch.
    BotKickedBallTooFast,
    /// Two robots of different teams meeting faster than 1.5 m/s along the line between
    /// them, their speeds differing by 0.3 m/s or more: the faster one's foul (rules
    /// 8.4.2.3 "Crashing"; TIGERs `BotCollisionDetector`, 2 s cooldown per robot).
    BotCrashUnique,
    /// The same crash with speeds differing by less than 0.3 m/s: a foul of both teams
    /// (rules 8.4.2.3 "Crashing"; the game controller counts an event without a team
    /// for both, `internal/app/statemachine/change_gameevent.go`).
    BotCrashDrawn,
    /// A robot closer than 0.5 m to the ball (less TIGERs' 20 mm tolerance, measured
    /// from the hull) at the opponent's kick-off or free kick, before the ball is in play
    /// (rules 8.4.3.1 "Defender Too Close To Ball"; in STOP the rules set no automatic
    /// sanction). Once per robot while it stays close, at most every 2 s (TIGERs
    /// `DefenderToKickPointDistanceDetector`).
    DefenderTooCloseToKickPoint,
    /// A robot faster than 1.5 m/s in STOP, after a grace period of 2 s, for 0.3 s on
    /// end, once per robot and stoppage, at most every 2 s per team (rules 8.4.3.2
    /// "Robot Stop Speed"; TIGERs `BotStopSpeedDetector`).
    BotTooFastInStop,
    /// The kicker of a kick-off or free kick touching the ball again after it came into
    /// play (moved 0.05 m) and before another robot touched it, or staying in contact
    /// with it (rules 8.2 "Double Touch"; TIGERs `DoubleTouchDetector`).
    AttackerDoubleTouchedBall,
}

impl FoulKind {
    /// Every kind, in the order of [`FoulCount`].
    pub const ALL: [FoulKind; 12] = [
        Self::AttackerTooCloseToDefenseArea,
        Self::DefenderInDefenseArea,
        Self::KeeperHeldBall,
        Self::BotDribbledBallTooFar,
        Self::BotPushedBot,
        Self::AttackerTouchedBallInDefenseArea,
        Self::BotKickedBallTooFast,
        Self::BotCrashUnique,
        Self::BotCrashDrawn,
        Self::DefenderTooCloseToKickPoint,
        Self::BotTooFastInStop,
        Self::AttackerDoubleTouchedBall,
    ];

    /// Its game event's name, as in the game controller's `GameEvent.Type`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::AttackerTooCloseToDefenseArea => "ATTACKER_TOO_CLOSE_TO_DEFENSE_AREA",
            Self::DefenderInDefenseArea => "DEFENDER_IN_DEFENSE_AREA",
            Self::KeeperHeldBall => "KEEPER_HELD_BALL",
            Self::BotDribbledBallTooFar => "BOT_DRIBBLED_BALL_TOO_FAR",
            Self::BotPushedBot => "BOT_PUSHED_BOT",
            Self::AttackerTouchedBallInDefenseArea => "ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA",
            Self::BotKickedBallTooFast => "BOT_KICKED_BALL_TOO_FAST",
            Self::BotCrashUnique => "BOT_CRASH_UNIQUE",
            Self::BotCrashDrawn => "BOT_CRASH_DRAWN",
            Self::DefenderTooCloseToKickPoint => "DEFENDER_TOO_CLOSE_TO_KICK_POINT",
            Self::BotTooFastInStop => "BOT_TOO_FAST_IN_STOP",
            Self::AttackerDoubleTouchedBall => "ATTACKER_DOUBLE_TOUCHED_BALL",
        }
    }

    /// The section of the rules that defines it. The sections are numbered as the
    /// rules' source nests them; the published rules print numbers to the third level
    /// (8.4.1) and the fourth-level headings by their title, [`FoulKind::rule_title`].
    pub fn rule_section(&self) -> &'static str {
        match self {
            Self::AttackerTooCloseToDefenseArea => "8.4.1.1",
            Self::BotPushedBot => "8.4.1.2",
            Self::DefenderInDefenseArea => "8.4.1.5",
            Self::KeeperHeldBall => "8.4.1.7",
            Self::BotDribbledBallTooFar => "8.4.1.8",
            Self::AttackerTouchedBallInDefenseArea => "8.4.2.1",
            Self::BotKickedBallTooFast => "8.4.2.2",
            Self::BotCrashUnique | Self::BotCrashDrawn => "8.4.2.3",
            Self::DefenderTooCloseToKickPoint => "8.4.3.1",
            Self::BotTooFastInStop => "8.4.3.2",
            Self::AttackerDoubleTouchedBall => "8.2",
        }
    }

    /// The title of that section.
    pub fn rule_title(&self) -> &'static str {
        match self {
            Self::AttackerTooCloseToDefenseArea => "Robot Too Close To Opponent Defense Area",
            Self::BotPushedBot => "Pushing",
            Self::DefenderInDefenseArea => "Multiple Defenders",
            Self::KeeperHeldBall => "Keeper Held Ball",
            Self::BotDribbledBallTooFar => "Excessive Dribbling",
            Self::AttackerTouchedBallInDefenseArea => {
                "Attacker Touched Ball In Opponent Defense Area"
            }
            Self::BotKickedBallTooFast => "Ball Speed",
            Self::BotCrashUnique | Self::BotCrashDrawn => "Crashing",
            Self::DefenderTooCloseToKickPoint => "Defender Too Close To Ball",
            Self::BotTooFastInStop => "Robot Stop Speed",
            Self::AttackerDoubleTouchedBall => "Double Touch",
        }
    }

    /// True when the game controller raises the team's foul counter for it (its
    /// `incrementsFoulCounter`): every kind but DEFENDER_IN_DEFENSE_AREA and
    /// ATTACKER_DOUBLE_TOUCHED_BALL.
    pub fn raises_foul_counter(&self) -> bool {
        !matches!(
            self,
            Self::DefenderInDefenseArea | Self::AttackerDoubleTouchedBall
        )
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Fouls counted per team and kind; counts of several runs add up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FoulCount {
    /// Per team (yellow, blue), per kind in the order of [`FoulKind::ALL`].
    counts: [[u32; FoulKind::ALL.len()]; 2],
}

impl FoulCount {
    /// Fouls of `kind` by `team`.
    pub fn get(&self, team: TeamColor, kind: FoulKind) -> u32 {
        self.counts[team as usize][kind.index()]
    }

    /// Every foul of `team`.
    pub fn team(&self, team: TeamColor) -> u32 {
        self.counts[team as usize].iter().sum()
    }

    /// Fouls of `kind` by both teams.
    pub fn kind(&self, kind: FoulKind) -> u32 {
        self.counts.iter().map(|team| team[kind.index()]).sum()
    }

    /// Every foul of both teams.
    pub fn total(&self) -> u32 {
        self.counts.iter().flatten().sum()
    }

    /// The fouls of `team` that raise the game controller's foul counter.
    pub fn foul_counter(&self, team: TeamColor) -> u32 {
        FoulKind::ALL
            .iter()
            .filter(|kind| kind.raises_foul_counter())
            .map(|&kind| self.get(team, kind))
            .sum()
    }

    /// The same count with the colours swapped.
    pub fn swapped(&self) -> Self {
        Self {
            counts: [self.counts[1], self.counts[0]],
        }
    }

    /// Counts one foul of `kind` by `team`.
    pub fn record(&mut self, team: TeamColor, kind: FoulKind) {
        self.counts[team as usize][kind.index()] += 1;
    }
}

impl AddAssign for FoulCount {
    fn add_assign(&mut self, other: Self) {
        for (mine, theirs) in self.counts.iter_mut().zip(other.counts) {
            for (a, b) in mine.iter_mut().zip(theirs) {
                *a += b;
            }
        }
    }
}

impl Add for FoulCount {
    type Output = Self;

    fn add(mut self, other: Self) -> Self {
        self += other;
        self
    }
}

impl std::iter::Sum for FoulCount {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::default(), Add::add)
    }
}

/// One foul as it was called.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foul {
    /// What it was.
    pub kind: FoulKind,
    /// The team at fault.
    pub team: TeamColor,
    /// The robot at fault, where one is.
    pub robot: Option<u32>,
    /// When it was called, s of simulated time.
    pub at_s: f64,
}

/// What the watch reads of the game controller at a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefereeState {
    /// The stage of the match.
    pub stage: Stage,
    /// The command in force.
    pub command: Command,
    /// Whether the ball is in play: a force start, or a kick-off or free kick whose ball
    /// moved 0.05 m (rules 5.4).
    pub ball_in_play: bool,
    /// Whether blue defends the positive half now.
    pub blue_on_positive_half: bool,
    /// The goalkeepers' ids, yellow's then blue's.
    pub goalkeepers: [u32; 2],
}

impl RefereeState {
    /// The state `referee` is in now.
    pub fn of(referee: &GameController) -> Self {
        Self {
            stage: referee.stage(),
            command: referee.command(),
            ball_in_play: referee.in_play(),
            blue_on_positive_half: referee.blue_on_positive_half(),
            goalkeepers: [
                referee.goalkeeper(TeamColor::Yellow),
                referee.goalkeeper(TeamColor::Blue),
            ],
        }
    }

    fn side_of(&self, team: TeamColor) -> Side {
        Side::defended_by(team, self.blue_on_positive_half)
    }

    fn goalkeeper(&self, team: TeamColor) -> u32 {
        self.goalkeepers[team as usize]
    }
}

/// What the rules let happen, as the autorefs tell the game states apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Nothing is judged: HALT, a timeout, a break between halves, after the match.
    Idle,
    /// STOP.
    Stop,
    /// A ball placement, or a kick-off or penalty kick being prepared.
    Preparing,
    /// A kick-off or free kick for the team, before the ball is in play.
    Restart(TeamColor),
    /// The ball is in play.
    Running,
}

/// When a detector became active, forgotten while it is not (the autorefs reset a
/// detector when the game enters a state it works in).
#[derive(Clone, Copy, Debug, Default)]
struct Activity {
    since_s: Option<f64>,
}

impl Activity {
    /// Marks the detector active or not at `now_s`; true when it just became active.
    fn update(&mut self, active: bool, now_s: f64) -> bool {
        match (active, self.since_s) {
            (false, _) => {
                self.since_s = None;
                false
            }
            (true, None) => {
                self.since_s = Some(now_s);
                true
            }
            (true, Some(_)) => false,
        }
    }

    /// How long it has been active.
    fn for_s(&self, now_s: f64) -> f64 {
        self.since_s.map_or(0.0, |since| now_s - since)
    }
}

/// A robot, by team and id.
type RobotId = (TeamColor, u32);

fn id_of(robot: &Robot) -> RobotId {
    (robot.team, robot.id)
}

/// A robot whose state is a number everywhere (others are skipped).
fn finite(robot: &Robot) -> bool {
    robot.position.x.is_finite()
        && robot.position.y.is_finite()
        && robot.velocity.x.is_finite()
        && robot.velocity.y.is_finite()
}

/// A dribbling contact: where the ball was when it began.
#[derive(Clone, Copy, Debug)]
struct Dribble {
    robot: RobotId,
    start: Point2<f64>,
    called: bool,
}

/// A pair of opponents in contact: where both stood when it began.
#[derive(Clone, Copy, Debug)]
struct Push {
    pusher: RobotId,
    pushed: RobotId,
    pusher_start: Point2<f64>,
    pushed_start: Point2<f64>,
}

/// The double touch of the kicker at a kick-off or free kick.
#[derive(Clone, Copy, Debug, PartialEq)]
enum DoubleTouch {
    /// No kick-off or free kick to watch.
    Idle,
    /// The kick is being taken by `team`; `kicker` touched the ball last.
    Taking {
        team: TeamColor,
        kicker: Option<RobotId>,
    },
    /// The ball is in play; nobody but `kicker` has touched it since `touches`.
    InPlay { kicker: RobotId, touches: u64 },
    /// Decided until the next kick-off or free kick.
    Done,
}

/// Watches a match step by step and counts, for both teams, the fouls of the rules
/// that the built-in game controller does not call (see [`FoulKind`]).
#[derive(Clone, Debug)]
pub struct FoulWatch {
    field: Field,
    keeper_held_ball_s: f64,
    count: FoulCount,
    fouls: Vec<Foul>,
    /// The team of the last PREPARE_KICKOFF, for the NORMAL_START that follows it.
    kickoff_team: Option<TeamColor>,
    /// The ball's touch counter and 3D speed at the last look.
    last_touches: Option<u64>,
    last_ball_speed: f64,

    stop: Activity,
    /// Robots too fast in STOP, since when.
    too_fast_since: Vec<(RobotId, f64)>,
    /// Robots called too fast in this stoppage.
    too_fast_called: Vec<RobotId>,
    /// When each team (yellow, blue) was last called too fast.
    too_fast_last_s: [f64; 2],

    restart: Activity,
    kick_point: Option<Point2<f64>>,
    /// Robots called too close to the kick point, and when they last were.
    too_close_to_ball: Vec<(RobotId, f64)>,
    too_close_to_ball_last_s: f64,

    out_of_play: Activity,
    /// When each robot was last called too close to a defense area.
    too_close_to_area: Vec<(RobotId, f64)>,

    running: Activity,
    /// When each robot was last called for touching the ball in a defense area.
    area_touches: Vec<(RobotId, f64)>,
    dribbles: Vec<Dribble>,
    pushes: Vec<Push>,
    /// Pairs (pusher, pushed) called for pushing, and when.
    pushes_called: Vec<(RobotId, RobotId, f64)>,

    /// The ball in a defense area while the game runs: its defender, since when, and
    /// whether that stay was called.
    ball_held: Option<(TeamColor, f64, bool)>,

    /// The robot contacts seen at the last look.
    contacts: Vec<RobotContact>,
    /// When each robot last crashed.
    crashed: Vec<(RobotId, f64)>,

    double_touch: DoubleTouch,
}

impl FoulWatch {
    /// A watch of a match on `field`, with Division B's timings.
    pub fn new(field: Field) -> Self {
        Self {
            field,
            keeper_held_ball_s: KEEPER_HELD_BALL_S[1],
            count: FoulCount::default(),
            fouls: Vec::new(),
            kickoff_team: None,
            last_touches: None,
            last_ball_speed: 0.0,
            stop: Activity::default(),
            too_fast_since: Vec::new(),
            too_fast_called: Vec::new(),
            too_fast_last_s: [f64::NEG_INFINITY; 2],
            restart: Activity::default(),
            kick_point: None,
            too_close_to_ball: Vec::new(),
            too_close_to_ball_last_s: f64::NEG_INFINITY,
            out_of_play: Activity::default(),
            too_close_to_area: Vec::new(),
            running: Activity::default(),
            area_touches: Vec::new(),
            dribbles: Vec::new(),
            pushes: Vec::new(),
            pushes_called: Vec::new(),
            ball_held: None,
            contacts: Vec::new(),
            crashed: Vec::new(),
            double_touch: DoubleTouch::Idle,
        }
    }

    /// The same watch with `division`'s timings (the ball may stay 5 s in a defense
    /// area in Division A, 10 s in B; the paper's field plays B's).
    pub fn with_division(mut self, division: Division) -> Self {
        self.keeper_held_ball_s = match division {
            Division::A => KEEPER_HELD_BALL_S[0],
            Division::B | Division::Paper => KEEPER_HELD_BALL_S[1],
        };
        self
    }

    /// Every foul counted so far.
    pub fn count(&self) -> FoulCount {
        self.count
    }

    /// Every foul called so far, oldest first.
    pub fn fouls(&self) -> &[Foul] {
        &self.fouls
    }

    /// Looks at `simulation` after one of its steps; returns the fouls called at it.
    pub fn observe_simulation(&mut self, simulation: &Simulation) -> &[Foul] {
        let referee = RefereeState::of(simulation.referee());
        self.observe(simulation.time_s(), simulation.physics(), &referee)
    }

    /// Looks at the world once, at simulated time `now_s`, as `physics` and the
    /// referee's `state` are after a step; returns the fouls called at this look. Call
    /// it after every step: what happens between two looks is judged at the second.
    pub fn observe(&mut self, now_s: f64, physics: &Physics, state: &RefereeState) -> &[Foul] {
        let first_new = self.fouls.len();
        let phase = self.phase(state);
        let ball = &physics.ball;
        let touched = self.last_touches.is_some_and(|last| last != ball.touches);
        let touching = touching(physics, touched);
        let ball_at = Some(ball.position.xy()).filter(|p| p.x.is_finite() && p.y.is_finite());

        self.stop_speed(now_s, physics, phase);
        self.kick_point(now_s, physics, phase, ball_at);
        self.defense_area_distance(now_s, physics, state, phase);
        self.defense_area_touches(now_s, physics, state, phase, &touching);
        self.dribbling(now_s, physics, phase, ball_at, &touching);
        self.keeper_held_ball(now_s, state, phase, ball_at);
        self.pushing(now_s, physics, state, phase, &touching);
        self.crashes(now_s, physics, phase);
        self.ball_speed(now_s, physics, state, touched);
        let forced = state.command == Command::ForceStart;
        self.double_touch(now_s, physics, phase, forced, touched, &touching);

        self.last_touches = Some(ball.touches);
        let speed = ball.velocity.norm();
        self.last_ball_speed = if speed.is_finite() { speed } else { 0.0 };
        &self.fouls[first_new..]
    }

    fn call(&mut self, kind: FoulKind, team: TeamColor, robot: Option<u32>, now_s: f64) {
        self.count.record(team, kind);
        self.fouls.push(Foul {
            kind,
            team,
            robot,
            at_s: now_s,
        });
    }

    /// The game state as TIGERs' `GameStateCalculator` tells it from the command, the
    /// stage and whether the ball is in play.
    fn phase(&mut self, state: &RefereeState) -> Phase {
        use Command::*;
        let breaks = matches!(
            state.stage,
            Stage::NormalHalfTime
                | Stage::ExtraTimeBreak
                | Stage::ExtraHalfTime
                | Stage::PenaltyShootoutBreak
                | Stage::PostGame
        );
        match state.command {
            PrepareKickoffYellow => self.kickoff_team = Some(TeamColor::Yellow),
            PrepareKickoffBlue => self.kickoff_team = Some(TeamColor::Blue),
            NormalStart => {}
            _ => self.kickoff_team = None,
        }
        if breaks {
            return Phase::Idle;
        }
        match state.command {
            Halt | TimeoutYellow | TimeoutBlue | GoalYellow | GoalBlue => Phase::Idle,
            Stop => Phase::Stop,
            BallPlacementYellow | BallPlacementBlue | PrepareKickoffYellow | PrepareKickoffBlue
            | PreparePenaltyYellow | PreparePenaltyBlue => Phase::Preparing,
            _ if state.ball_in_play => Phase::Running,
            ForceStart => Phase::Running,
            NormalStart => self.kickoff_team.map_or(Phase::Preparing, Phase::Restart),
            DirectFreeYellow | IndirectFreeYellow => Phase::Restart(TeamColor::Yellow),
            DirectFreeBlue | IndirectFreeBlue => Phase::Restart(TeamColor::Blue),
        }
    }

    /// BOT_TOO_FAST_IN_STOP (rules 8.4.3.2).
    fn stop_speed(&mut self, now_s: f64, physics: &Physics, phase: Phase) {
        if self.stop.update(phase == Phase::Stop, now_s) {
            self.too_fast_since.clear();
            self.too_fast_called.clear();
            self.too_fast_last_s = [f64::NEG_INFINITY; 2];
        }
        if phase != Phase::Stop || self.stop.for_s(now_s) < GRACE_S {
            return;
        }
        let fast: Vec<RobotId> = physics
            .robots
            .iter()
            .filter(|r| finite(r) && r.velocity.norm() > STOP_SPEED_M_S)
            .map(id_of)
            .filter(|id| !self.too_fast_called.contains(id))
            .collect();
        self.too_fast_since.retain(|(id, _)| fast.contains(id));
        for id in fast {
            if !self.too_fast_since.iter().any(|(known, _)| *known == id) {
                self.too_fast_since.push((id, now_s));
            }
        }
        let due: Vec<RobotId> = self
            .too_fast_since
            .iter()
            .filter(|(_, since)| now_s - since > STOP_SPEED_MIN_S)
            .map(|&(id, _)| id)
            .collect();
        for (team, robot) in due {
            if now_s - self.too_fast_last_s[team as usize] < GRACE_S {
                continue;
            }
            self.too_fast_last_s[team as usize] = now_s;
            self.too_fast_called.push((team, robot));
            self.too_fast_since.retain(|(id, _)| *id != (team, robot));
            self.call(FoulKind::BotTooFastInStop, team, Some(robot), now_s);
        }
    }

    /// DEFENDER_TOO_CLOSE_TO_KICK_POINT (rules 8.4.3.1): the kick point is where the
    /// ball lay when the kick-off or free kick began.
    fn kick_point(
        &mut self,
        now_s: f64,
        physics: &Physics,
        phase: Phase,
        ball: Option<Point2<f64>>,
    ) {
        let kicking = match phase {
            Phase::Restart(team) => Some(team),
            _ => None,
        };
        if self.restart.update(kicking.is_some(), now_s) {
            self.kick_point = ball;
            self.too_close_to_ball.clear();
            self.too_close_to_ball_last_s = f64::NEG_INFINITY;
        }
        let (Some(kicking), Some(kick_point)) = (kicking, self.kick_point) else {
            return;
        };
        let reach = KICK_POINT_DISTANCE_M + physics.model.hull_radius - KICK_POINT_TOLERANCE_M;
        let close: Vec<&Robot> = physics
            .robots
            .iter()
            .filter(|r| finite(r) && r.team != kicking && (r.position - kick_point).norm() < reach)
            .collect();
        for (id, last_s) in &mut self.too_close_to_ball {
            if close.iter().any(|r| id_of(r) == *id) {
                *last_s = now_s;
            }
        }
        self.too_close_to_ball
            .retain(|&(_, last_s)| now_s - last_s <= GRACE_S);
        let new = close
            .iter()
            .map(|r| id_of(r))
            .find(|id| !self.too_close_to_ball.iter().any(|(known, _)| known == id));
        if let Some((team, robot)) = new
            && now_s - self.too_close_to_ball_last_s > GRACE_S
        {
            self.too_close_to_ball.push(((team, robot), now_s));
            self.too_close_to_ball_last_s = now_s;
            self.call(
                FoulKind::DefenderTooCloseToKickPoint,
                team,
                Some(robot),
                now_s,
            );
        }
    }

    /// ATTACKER_TOO_CLOSE_TO_DEFENSE_AREA (rules 8.4.1.1): during STOP and before a
    /// kick-off or free kick is in play.
    fn defense_area_distance(
        &mut self,
        now_s: f64,
        physics: &Physics,
        state: &RefereeState,
        phase: Phase,
    ) {
        let active = matches!(phase, Phase::Stop | Phase::Restart(_));
        if self.out_of_play.update(active, now_s) {
            self.too_close_to_area.clear();
        }
        if !active || self.out_of_play.for_s(now_s) < GRACE_S {
            return;
        }
        let radius = physics.model.hull_radius;
        let reach = Field::OUT_OF_PLAY_AREA_DISTANCE_M + radius - DEFENSE_AREA_TOLERANCE_M;
        let mut close = Vec::new();
        for robot in physics.robots.iter().filter(|r| finite(r)) {
            let area = state.side_of(robot.team.opponent());
            if distance_to_defense_area(&self.field, area, robot.position) >= reach {
                continue;
            }
            // A defender pushing it toward the area is not its fault.
            let pushed = physics.robots.iter().any(|other| {
                finite(other)
                    && other.team != robot.team
                    && (other.position - robot.position).norm() <= 2.0 * radius
                    && heads_into_defense_area(&self.field, area, other.position, robot.position)
            });
            let recent = self
                .too_close_to_area
                .iter()
                .any(|&(id, at_s)| id == id_of(robot) && now_s - at_s <= GRACE_S);
            if !pushed && !recent {
                close.push(id_of(robot));
            }
        }
        for (team, robot) in close {
            self.too_close_to_area
                .retain(|(id, _)| *id != (team, robot));
            self.too_close_to_area.push(((team, robot), now_s));
            self.call(
                FoulKind::AttackerTooCloseToDefenseArea,
                team,
                Some(robot),
                now_s,
            );
        }
    }

    /// ATTACKER_TOUCHED_BALL_IN_DEFENSE_AREA (rules 8.4.2.1) and DEFENDER_IN_DEFENSE_AREA
    /// (8.4.1.5), while the ball is in play.
    fn defense_area_touches(
        &mut self,
        now_s: f64,
        physics: &Physics,
        state: &RefereeState,
        phase: Phase,
        touching: &[usize],
    ) {
        if self.running.update(phase == Phase::Running, now_s) {
            self.area_touches.clear();
        }
        if phase != Phase::Running || self.running.for_s(now_s) < IN_PLAY_WAIT_S {
            return;
        }
        let teams = |team: TeamColor| touching.iter().any(|&i| physics.robots[i].team == team);
        if teams(TeamColor::Yellow) && teams(TeamColor::Blue) {
            // Both teams at the ball: most likely pushed by each other.
            return;
        }
        let radius = physics.model.hull_radius;
        for &index in touching {
            let robot = &physics.robots[index];
            let id = id_of(robot);
            if self
                .area_touches
                .iter()
                .any(|&(known, at_s)| known == id && now_s - at_s < GRACE_S)
            {
                continue;
            }
            let own = state.side_of(robot.team);
            let kind = if self.field.in_defense_area(
                own.opposite(),
                robot.position,
                radius - PARTIAL_INSIDE_M,
            ) {
                FoulKind::AttackerTouchedBallInDefenseArea
            } else if robot.id != state.goalkeeper(robot.team)
                && self.field.in_defense_area(own, robot.position, -radius)
                && !physics.robots.iter().any(|other| {
                    finite(other)
                        && other.team != robot.team
                        && (other.position - robot.position).norm()
                            <= 2.0 * radius + PUSH_TOUCH_MARGIN_M
                })
            {
                FoulKind::DefenderInDefenseArea
            } else {
                continue;
            };
            self.area_touches.retain(|(known, _)| *known != id);
            self.area_touches.push((id, now_s));
            self.call(kind, robot.team, Some(robot.id), now_s);
        }
    }

    /// BOT_DRIBBLED_BALL_TOO_FAR (rules 8.4.1.8), while the ball is in play.
    fn dribbling(
        &mut self,
        now_s: f64,
        physics: &Physics,
        phase: Phase,
        ball: Option<Point2<f64>>,
        touching: &[usize],
    ) {
        let Some(ball) = ball.filter(|_| phase == Phase::Running) else {
            self.dribbles.clear();
            return;
        };
        let reach =
            physics.model.hull_radius + f64::from(physics.field.size.ball_radius) + TOUCH_MARGIN_M;
        let low = ball_low(physics);
        self.dribbles.retain(|dribble| {
            physics.robots.iter().enumerate().any(|(index, r)| {
                id_of(r) == dribble.robot
                    && finite(r)
                    && (touching.contains(&index) || (low && (r.position - ball).norm() < reach))
            })
        });
        for &index in touching {
            let id = id_of(&physics.robots[index]);
            if !self.dribbles.iter().any(|d| d.robot == id) {
                self.dribbles.push(Dribble {
                    robot: id,
                    start: ball,
                    called: false,
                });
            }
        }
        let mut called = Vec::new();
        for dribble in &mut self.dribbles {
            if !dribble.called && (ball - dribble.start).norm() > DRIBBLE_LIMIT_M {
                dribble.called = true;
                called.push(dribble.robot);
            }
        }
        for (team, robot) in called {
            self.call(FoulKind::BotDribbledBallTooFar, team, Some(robot), now_s);
        }
    }

    /// KEEPER_HELD_BALL (rules 8.4.1.7), as the game controller calls it: the ball in a
    /// defense area while the command lets the game run (its `Command.IsRunning`).
    fn keeper_held_ball(
        &mut self,
        now_s: f64,
        state: &RefereeState,
        phase: Phase,
        ball: Option<Point2<f64>>,
    ) {
        let running = phase != Phase::Idle && is_running(state.command);
        let defender = ball.filter(|_| running).and_then(|ball| {
            [TeamColor::Yellow, TeamColor::Blue]
                .into_iter()
                .find(|&team| self.field.in_defense_area(state.side_of(team), ball, 0.0))
        });
        let Some(team) = defender else {
            self.ball_held = None;
            return;
        };
        let (since_s, called) = match self.ball_held {
            Some((held_by, since_s, called)) if held_by == team => (since_s, called),
            _ => (now_s, false),
        };
        let call = !called && now_s - since_s > self.keeper_held_ball_s;
        self.ball_held = Some((team, since_s, called || call));
        if call {
            self.call(FoulKind::KeeperHeldBall, team, None, now_s);
        }
    }

    /// BOT_PUSHED_BOT (rules 8.4.1.2), while the ball is in play.
    fn pushing(
        &mut self,
        now_s: f64,
        physics: &Physics,
        state: &RefereeState,
        phase: Phase,
        touching: &[usize],
    ) {
        if phase != Phase::Running {
            self.pushes.clear();
            return;
        }
        self.pushes_called
            .retain(|&(_, _, at_s)| now_s - at_s <= GRACE_S);
        let reach = 2.0 * physics.model.hull_radius + PUSH_TOUCH_MARGIN_M;
        let robots = &physics.robots;
        let mut pairs = Vec::new();
        for (i, a) in robots.iter().enumerate() {
            for (j, b) in robots.iter().enumerate() {
                let in_contact = (a.position - b.position).norm() < reach
                    || (touching.contains(&i) && touching.contains(&j));
                if a.team != b.team && finite(a) && finite(b) && in_contact {
                    pairs.push((a, b));
                }
            }
        }
        pairs.retain(|(a, b)| {
            !self
                .pushes_called
                .iter()
                .any(|&(pusher, pushed, _)| pusher == id_of(a) && pushed == id_of(b))
        });
        self.pushes.retain(|push| {
            pairs
                .iter()
                .any(|(a, b)| id_of(a) == push.pusher && id_of(b) == push.pushed)
        });
        let mut called = Vec::new();
        for (pusher, pushed) in pairs {
            let Some(push) = self
                .pushes
                .iter()
                .find(|p| p.pusher == id_of(pusher) && p.pushed == id_of(pushed))
                .copied()
            else {
                self.pushes.push(Push {
                    pusher: id_of(pusher),
                    pushed: id_of(pushed),
                    pusher_start: pusher.position,
                    pushed_start: pushed.position,
                });
                continue;
            };
            let moved = pushed.position - push.pushed_start;
            let away = push.pushed_start - push.pusher_start;
            if moved.norm() < 1e-9 || moved.angle(&away) > PUSH_ANGLE_RAD {
                continue;
            }
            let own = state.side_of(pushed.team);
            let radius = physics.model.hull_radius;
            let into_area = self.field.in_defense_area(own, pushed.position, radius)
                && !self.field.in_defense_area(own, push.pushed_start, radius);
            if moved.norm() > PUSH_DISTANCE_M || into_area {
                called.push((push.pusher, push.pushed));
            }
        }
        for (pusher, pushed) in called {
            self.pushes
                .retain(|p| !(p.pusher == pusher && p.pushed == pushed));
            self.pushes_called.push((pusher, pushed, now_s));
            self.call(FoulKind::BotPushedBot, pusher.0, Some(pusher.1), now_s);
        }
    }

    /// BOT_CRASH_UNIQUE and BOT_CRASH_DRAWN (rules 8.4.2.3), whenever the game is not
    /// halted. The velocities are the robots' exact ones the moment their hulls met;
    /// TIGERs' autoref takes tracked ones and subtracts 0.1 s of braking the tracker
    /// cannot see yet, which an exact world does not need.
    fn crashes(&mut self, now_s: f64, physics: &Physics, phase: Phase) {
        let seen = |contact: &RobotContact, seen: &[RobotContact]| {
            seen.iter()
                .any(|c| c.robots == contact.robots && c.since_s == contact.since_s)
        };
        let new: Vec<RobotContact> = physics
            .robot_contacts()
            .iter()
            .filter(|c| !seen(c, &self.contacts))
            .copied()
            .collect();
        self.contacts = physics.robot_contacts().to_vec();
        if phase == Phase::Idle {
            return;
        }
        self.crashed.retain(|&(_, at_s)| now_s - at_s < GRACE_S);
        for contact in new {
            let [a, b] = contact.robots;
            if a.0 == b.0 || self.crashed.iter().any(|(id, _)| *id == a || *id == b) {
                continue;
            }
            let [va, vb] = contact.velocities;
            let [pa, pb] = contact.positions;
            let numbers = [va.x, va.y, vb.x, vb.y, pa.x, pa.y, pb.x, pb.y];
            if !numbers.iter().all(|v| v.is_finite()) {
                continue;
            }
            let Some(line) = (pb - pa).try_normalize(1e-9) else {
                continue;
            };
            let crash_speed = (va - vb).dot(&line).abs();
            if crash_speed <= CRASH_SPEED_M_S {
                continue;
            }
            self.crashed.push((a, now_s));
            self.crashed.push((b, now_s));
            let speed_difference = va.norm() - vb.norm();
            if speed_difference.abs() < CRASH_DRAWN_SPEED_DIFFERENCE_M_S {
                self.call(FoulKind::BotCrashDrawn, a.0, Some(a.1), now_s);
                self.call(FoulKind::BotCrashDrawn, b.0, Some(b.1), now_s);
            } else {
                let faster = if speed_difference > 0.0 { a } else { b };
                self.call(FoulKind::BotCrashUnique, faster.0, Some(faster.1), now_s);
            }
        }
    }

    /// BOT_KICKED_BALL_TOO_FAST (rules 8.4.2.2): a touch since the last look that sent
    /// the ball off faster than it came, above the limit, while the game runs.
    fn ball_speed(&mut self, now_s: f64, physics: &Physics, state: &RefereeState, touched: bool) {
        let running = is_running(state.command);
        let ball = &physics.ball;
        let speed = ball.speed_off_touch;
        let too_fast = speed > BALL_SPEED_LIMIT_M_S + BALL_SPEED_TOLERANCE_M_S
            && speed < BALL_SPEED_IMPLAUSIBLE_M_S
            && speed > self.last_ball_speed;
        if let (true, true, Some((team, robot))) = (running && touched, too_fast, ball.last_touch) {
            self.call(FoulKind::BotKickedBallTooFast, team, Some(robot), now_s);
        }
    }

    /// ATTACKER_DOUBLE_TOUCHED_BALL (rules 8.2): the kicker is the robot that touched
    /// the ball last before it came into play; touching it again after that (a touch
    /// counted since, or the ball still on its dribbler) before another robot did is the
    /// foul. The touch that brought the ball into play is not judged, and a restart
    /// not taken in time and `forced` into play (FORCE_START) has no kicker.
    fn double_touch(
        &mut self,
        now_s: f64,
        physics: &Physics,
        phase: Phase,
        forced: bool,
        touched: bool,
        touching: &[usize],
    ) {
        let ball = &physics.ball;
        let holder = match ball.motion {
            BallMotion::Held { robot } => physics.robots.get(robot).map(id_of),
            _ => None,
        };
        // The robot that touched the ball last at this look.
        let toucher = holder
            .or(ball.last_touch.filter(|_| touched))
            .or(touching.first().map(|&i| id_of(&physics.robots[i])));
        self.double_touch = match (self.double_touch, phase) {
            (DoubleTouch::Idle | DoubleTouch::Done, Phase::Restart(team)) => {
                DoubleTouch::Taking { team, kicker: None }
            }
            (DoubleTouch::Taking { team, kicker }, Phase::Restart(now_team))
                if team == now_team =>
            {
                DoubleTouch::Taking {
                    team,
                    kicker: toucher.or(kicker),
                }
            }
            (DoubleTouch::Taking { .. }, Phase::Running) if forced => DoubleTouch::Done,
            (DoubleTouch::Taking { team, kicker }, Phase::Running) => {
                match toucher.or(kicker).filter(|kicker| kicker.0 == team) {
                    Some(kicker) if holder == Some(kicker) => {
                        self.call(
                            FoulKind::AttackerDoubleTouchedBall,
                            kicker.0,
                            Some(kicker.1),
                            now_s,
                        );
                        DoubleTouch::Done
                    }
                    Some(kicker) => DoubleTouch::InPlay {
                        kicker,
                        touches: ball.touches,
                    },
                    None => DoubleTouch::Done,
                }
            }
            (DoubleTouch::InPlay { kicker, touches }, Phase::Running) => {
                let again = holder == Some(kicker)
                    || (ball.touches != touches && ball.last_touch == Some(kicker));
                if again {
                    self.call(
                        FoulKind::AttackerDoubleTouchedBall,
                        kicker.0,
                        Some(kicker.1),
                        now_s,
                    );
                    DoubleTouch::Done
                } else if ball.touches != touches {
                    DoubleTouch::Done
                } else {
                    DoubleTouch::InPlay { kicker, touches }
                }
            }
            (DoubleTouch::Done, Phase::Running) => DoubleTouch::Done,
            _ => DoubleTouch::Idle,
        };
    }
}

/// True when the ball is low enough for a robot to touch it.
fn ball_low(physics: &Physics) -> bool {
    let radius = f64::from(physics.field.size.ball_radius);
    physics.ball.position.z - radius <= physics.model.height
}

/// The robots (indices) touching the ball at this look: the one holding it on its
/// dribbler, those whose break beam it breaks, and the one that touched it last if it
/// was touched since the last look (`touched`). TIGERs' autoref takes every robot within
/// 10 mm of the ball for touching, against tracking noise; the simulator knows.
fn touching(physics: &Physics, touched: bool) -> Vec<usize> {
    let ball = &physics.ball;
    if !ball_low(physics) {
        return Vec::new();
    }
    let last = ball.last_touch.filter(|_| touched);
    physics
        .robots
        .iter()
        .enumerate()
        .filter(|&(index, robot)| {
            finite(robot)
                && (ball.motion == (BallMotion::Held { robot: index })
                    || physics.ball_contact(index)
                    || last == Some(id_of(robot)))
        })
        .map(|(index, _)| index)
        .collect()
}

/// The defense area on `side`: x from the goal line to its front, and its half width.
fn defense_area(field: &Field, side: Side) -> (f64, f64, f64) {
    let goal_line = side.sign() * field.half_length();
    let front = side.sign() * (field.half_length() - f64::from(field.size.defense_area_depth));
    let half_width = f64::from(field.size.defense_area_width) / 2.0;
    (goal_line.min(front), goal_line.max(front), half_width)
}

/// How far `point` is from the defense area on `side` (0 inside).
fn distance_to_defense_area(field: &Field, side: Side, point: Point2<f64>) -> f64 {
    let (x_min, x_max, half_width) = defense_area(field, side);
    let dx = (x_min - point.x).max(point.x - x_max).max(0.0);
    let dy = (point.y.abs() - half_width).max(0.0);
    dx.hypot(dy)
}

/// True when the half-line from `from` through `through` meets the defense area on
/// `side`.
fn heads_into_defense_area(
    field: &Field,
    side: Side,
    from: Point2<f64>,
    through: Point2<f64>,
) -> bool {
    let (x_min, x_max, half_width) = defense_area(field, side);
    let direction: Vector2<f64> = through - from;
    let (mut enter, mut leave) = (0.0_f64, f64::INFINITY);
    for (origin, step, low, high) in [
        (from.x, direction.x, x_min, x_max),
        (from.y, direction.y, -half_width, half_width),
    ] {
        if step.abs() < 1e-12 {
            if origin < low || origin > high {
                return false;
            }
            continue;
        }
        let (a, b) = ((low - origin) / step, (high - origin) / step);
        enter = enter.max(a.min(b));
        leave = leave.min(a.max(b));
        if enter > leave {
            return false;
        }
    }
    true
}
