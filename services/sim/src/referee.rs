//! The built-in game controller: the referee of a match in the simulator (paper section
//! 2 asks for the electronic referee's commands). It runs the league's flow: HALT,
//! STOP while the ball is placed, PREPARE_KICKOFF then NORMAL_START, DIRECT_FREE after
//! the ball leaves the field, goals with the score and a kickoff for the conceding team,
//! FORCE_START when a restart is not taken in time, halves of configurable length with
//! the sides swapped, and HALT after the match.
//!
//! Cards and the number of robots are handled as the ssl-game-controller handles them
//! (`internal/app/engine/process_botremoved.go`, `process_tick.go`): a yellow card
//! lowers the team's `max_allowed_bots` for 120 s of running game; a team keeps a
//! robot too many for 10 s after a card, after which TOO_MANY_ROBOTS is a foul (a STOP
//! and a free kick for the other team) unless the other team's advantage choice is to
//! continue; every third foul is a yellow card. Robots in the substitution area behind
//! a team's own goal line do not count. Ball placement succeeds as in
//! `process_ballplacement.go`: the ball within 0.15 m of the point and steady, the
//! placing team 0.05 m from it, within 30 s.
//!
//! Its whole state is what a `RefereeFrame` carries (the pending restart is the
//! `next_command`), so a restarted simulator resumes the game from its last frame.

use field::{Field, Side};
use ipc_types::{AdvantageChoice, NO_COMMAND, TeamColor, TeamInfo, flag};
use ipc_types::{RefereeCommand as Command, RefereeFrame, RefereeSource, RefereeStage as Stage};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::physics::Event;

/// Timings and rules of the built-in referee.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefereeConfig {
    /// Length of a half, s.
    pub half_duration_s: f64,
    /// Break between the halves, s.
    pub half_time_s: f64,
    /// STOP before a restart, while the ball is placed, s.
    pub stop_s: f64,
    /// PREPARE_KICKOFF before NORMAL_START, s.
    pub prepare_kickoff_s: f64,
    /// A kickoff or free kick not taken within this is followed by FORCE_START, s.
    pub restart_timeout_s: f64,
    /// The team with the first kickoff.
    pub first_kickoff: TeamColor,
    /// Whether blue defends the positive half in the first half.
    pub blue_on_positive_half: bool,
    /// Yellow's goalkeeper id.
    pub yellow_goalkeeper: u32,
    /// Blue's goalkeeper id.
    pub blue_goalkeeper: u32,
    /// Teams that place the ball themselves (BALL_PLACEMENT); the simulator places it
    /// for the others.
    pub placing_teams: Vec<TeamColor>,
    /// Time a team has to place the ball before the simulator does it, s.
    pub placement_timeout_s: f64,
    /// A ball in play that does not move for this long restarts the game, s (the
    /// league's "no progress in game").
    pub no_progress_s: f64,
    /// Yellow's name (empty: ours if we are yellow, else the basic team's).
    pub yellow_name: String,
    /// Blue's name (empty: ours if we are blue, else the basic team's).
    pub blue_name: String,
    /// Substitutions a team may make in a half.
    pub bot_substitutions: u32,
    /// How long a substitution holds the game in HALT, s.
    pub bot_substitution_s: f64,
    /// Running-game time a yellow card lasts, s.
    pub yellow_card_s: f64,
    /// Running-game time a team has to take a robot off after a yellow card, s.
    pub yellow_card_removal_s: f64,
    /// Every this many fouls of a team is a yellow card.
    pub fouls_per_card: u32,
}

/// The basic team's name in the built-in game controller.
pub const BASIC_TEAM_NAME: &str = "Basic team";

impl Default for RefereeConfig {
    fn default() -> Self {
        Self {
            half_duration_s: 300.0,
            half_time_s: 10.0,
            stop_s: 2.0,
            prepare_kickoff_s: 3.0,
            restart_timeout_s: 10.0,
            first_kickoff: TeamColor::Yellow,
            blue_on_positive_half: false,
            yellow_goalkeeper: 0,
            blue_goalkeeper: 0,
            placing_teams: Vec::new(),
            placement_timeout_s: 30.0,
            no_progress_s: 10.0,
            yellow_name: String::new(),
            blue_name: String::new(),
            bot_substitutions: 5,
            bot_substitution_s: 20.0,
            yellow_card_s: 120.0,
            yellow_card_removal_s: 10.0,
            fouls_per_card: 3,
        }
    }
}

/// Distance from the lines at which free kicks are taken, m.
const RESTART_MARGIN: f64 = 0.2;
/// How far the ball must move for a restart to count as taken, m.
const TAKEN_DISTANCE: f64 = 0.05;
/// How close a placed ball must be to its target, m.
const PLACED_DISTANCE: f64 = 0.15;
/// A ball slower than this is steady, m/s (the game controller's threshold).
const BALL_STEADY_M_S: f64 = 0.2;
/// How far the placing team's robots keep from a placed ball, m (the rules' 0.05 m).
const PLACEMENT_ROBOT_DISTANCE: f64 = 0.05;
/// Distance from the ball the rules ask in STOP, m.
const STOP_DISTANCE: f64 = 0.5;
/// The game controller's robot radius and measuring margin, added to the distances
/// robots keep from the ball, m.
const ROBOT_RADIUS_AND_MARGIN: f64 = 0.09 + 0.05;
/// How long the other team may stand too close to a placed ball, s (the autorefs'
/// BOT_INTERFERED_PLACEMENT time).
const INTERFERENCE_S: f64 = 2.0;
/// Running time before the number of robots is checked, s (the game controller's).
const ROBOT_COUNT_GRACE_S: f64 = 2.0;
/// HALT at the very start, s.
const OPENING_HALT_S: f64 = 0.5;

/// The game state the referee publishes and the simulator obeys.
#[derive(Clone, Debug)]
pub struct GameController {
    config: RefereeConfig,
    field: Field,
    robots_per_team: u32,
    stage: Stage,
    command: Command,
    next_command: Option<Command>,
    counter: u32,
    command_us: u64,
    stage_time_left_us: i64,
    score: [u32; 2],
    blue_on_positive_half: bool,
    designated: Option<Point2<f64>>,
    restart_ball: Point2<f64>,
    in_play: bool,
    /// Where the ball in play last moved, and when.
    progress: (Point2<f64>, u64),
    now_us: u64,
    epoch_us: u64,
    /// Per team (yellow, blue): what the team protocol changes.
    teams: [TeamDesk; 2],
    /// The game events since the game last ran, as lines.
    events: Vec<String>,
    /// The game ran since the last event: the next one starts a new list.
    events_stale: bool,
    /// Since when the game runs, if it does.
    running_since_us: Option<u64>,
    /// Since when a placement is done but for the other team's distance.
    placed_since_us: Option<u64>,
}

/// What the controller sees of the field at an update, as its tracker would.
#[derive(Clone, Copy, Debug)]
pub struct Sight<'a> {
    /// Where the ball is.
    pub ball: Point2<f64>,
    /// How fast it rolls, m/s.
    pub ball_speed: f64,
    /// The team that touched it last.
    pub last_touch: Option<TeamColor>,
    /// The robots on the field, both teams.
    pub robots: &'a [crate::physics::Robot],
}

impl<'a> Sight<'a> {
    /// The ball lying still at `ball`, no robots.
    pub fn ball_at(ball: Point2<f64>) -> Self {
        Self {
            ball,
            ball_speed: 0.0,
            last_touch: None,
            robots: &[],
        }
    }
}

/// What a team asked through the team protocol, and what it was granted.
#[derive(Clone, Debug, Default)]
struct TeamDesk {
    goalkeeper: u32,
    advantage: AdvantageChoice,
    substitution_intent: bool,
    /// Time left of the substitution under way, if one is, µs.
    substitution_left_us: Option<u64>,
    substitutions_left: u32,
    /// Running-game time left of each yellow card, µs (zero: over).
    cards_us: Vec<u64>,
    yellow_cards: u32,
    fouls: u32,
    placement_failures: u32,
}

/// Simulated seconds as whole microseconds, the referee's clock (exact across resumes).
fn micros(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e6).round() as u64
}

fn team_index(team: TeamColor) -> usize {
    team as usize
}

/// True for the commands in which the game runs (the game controller's `IsRunning`).
pub(crate) fn is_running(command: Command) -> bool {
    use Command::*;
    matches!(
        command,
        NormalStart
            | ForceStart
            | DirectFreeYellow
            | DirectFreeBlue
            | IndirectFreeYellow
            | IndirectFreeBlue
    )
}

fn color_name(team: TeamColor) -> &'static str {
    match team {
        TeamColor::Yellow => "yellow",
        TeamColor::Blue => "blue",
    }
}

fn kickoff(team: TeamColor) -> Command {
    match team {
        TeamColor::Yellow => Command::PrepareKickoffYellow,
        TeamColor::Blue => Command::PrepareKickoffBlue,
    }
}

fn free_kick(team: TeamColor) -> Command {
    match team {
        TeamColor::Yellow => Command::DirectFreeYellow,
        TeamColor::Blue => Command::DirectFreeBlue,
    }
}

fn placement(team: TeamColor) -> Command {
    match team {
        TeamColor::Yellow => Command::BallPlacementYellow,
        TeamColor::Blue => Command::BallPlacementBlue,
    }
}

/// The team a command is for, if it is for one.
pub fn command_team(command: Command) -> Option<TeamColor> {
    use Command::*;
    match command {
        PrepareKickoffYellow | PreparePenaltyYellow | DirectFreeYellow | IndirectFreeYellow
        | TimeoutYellow | GoalYellow | BallPlacementYellow => Some(TeamColor::Yellow),
        PrepareKickoffBlue | PreparePenaltyBlue | DirectFreeBlue | IndirectFreeBlue
        | TimeoutBlue | GoalBlue | BallPlacementBlue => Some(TeamColor::Blue),
        _ => None,
    }
}

impl GameController {
    /// A match about to start, on `field`; `epoch_us` is the unix time of its start.
    pub fn new(config: RefereeConfig, field: Field, epoch_us: u64) -> Self {
        let desk = |goalkeeper| TeamDesk {
            goalkeeper,
            substitutions_left: config.bot_substitutions,
            ..TeamDesk::default()
        };
        Self {
            teams: [desk(config.yellow_goalkeeper), desk(config.blue_goalkeeper)],
            robots_per_team: field.size.robots_per_team,
            blue_on_positive_half: config.blue_on_positive_half,
            stage_time_left_us: micros(config.half_duration_s) as i64,
            next_command: Some(kickoff(config.first_kickoff)),
            events: Vec::new(),
            events_stale: false,
            running_since_us: None,
            placed_since_us: None,
            config,
            field,
            stage: Stage::NormalFirstHalfPre,
            command: Command::Halt,
            counter: 0,
            command_us: 0,
            score: [0, 0],
            designated: Some(Point2::origin()),
            restart_ball: Point2::origin(),
            in_play: false,
            progress: (Point2::origin(), 0),
            now_us: 0,
            epoch_us,
        }
    }

    /// The game as `frame` left it, at simulated time `now_s`.
    pub fn resume(config: RefereeConfig, field: Field, frame: &RefereeFrame, now_s: f64) -> Self {
        let now_us = micros(now_s);
        let since_command_us = frame
            .packet_timestamp_us
            .saturating_sub(frame.command_timestamp_us);
        let command = frame.command().unwrap_or(Command::Halt);
        let next_command = Command::from_repr(frame.next_command);
        let designated = (frame.has_designated_position != 0).then(|| {
            Point2::new(
                f64::from(frame.designated_position[0]),
                f64::from(frame.designated_position[1]),
            )
        });
        let waiting = frame.action_time_remaining_us > 0;
        let desk = |team: &TeamInfo| TeamDesk {
            goalkeeper: team.goalkeeper,
            substitution_intent: team.bot_substitution_intent != 0,
            substitution_left_us: (team.bot_substitution_allowed != 0)
                .then_some(u64::from(team.bot_substitution_time_left_us)),
            substitutions_left: team.bot_substitutions_left,
            advantage: AdvantageChoice::Stop,
            cards_us: team
                .yellow_card_times_us
                .iter()
                .filter(|&&t| t > 0)
                .map(|&t| u64::from(t))
                .collect(),
            yellow_cards: team.yellow_cards,
            fouls: team.foul_counter,
            placement_failures: team.ball_placement_failures,
        };
        Self {
            teams: [desk(&frame.yellow), desk(&frame.blue)],
            robots_per_team: field.size.robots_per_team,
            config,
            field,
            stage: frame.stage().unwrap_or(Stage::NormalFirstHalfPre),
            command,
            next_command,
            counter: frame.command_counter,
            command_us: now_us.saturating_sub(since_command_us),
            stage_time_left_us: frame.stage_time_left_us,
            score: [frame.yellow.score, frame.blue.score],
            blue_on_positive_half: frame.blue_team_on_positive_half != 0,
            restart_ball: designated.unwrap_or_else(Point2::origin),
            designated,
            in_play: match command {
                Command::ForceStart => true,
                Command::NormalStart | Command::DirectFreeYellow | Command::DirectFreeBlue => {
                    !waiting
                }
                _ => false,
            },
            progress: (Point2::origin(), now_us),
            events: frame.game_event_lines().map(str::to_owned).collect(),
            events_stale: is_running(command),
            running_since_us: is_running(command).then_some(now_us),
            placed_since_us: None,
            now_us,
            epoch_us: frame.packet_timestamp_us.saturating_sub(now_us),
        }
    }

    /// The current command.
    pub fn command(&self) -> Command {
        self.command
    }

    /// The current stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Goals of `team`.
    pub fn score(&self, team: TeamColor) -> u32 {
        self.score[team_index(team)]
    }

    /// True while the ball is in play.
    pub fn in_play(&self) -> bool {
        self.in_play
    }

    /// Whether blue defends the positive half now.
    pub fn blue_on_positive_half(&self) -> bool {
        self.blue_on_positive_half
    }

    /// Where the ball must be placed now, if anywhere.
    pub fn designated(&self) -> Option<Point2<f64>> {
        self.designated
    }

    /// The goalkeeper of `team` now.
    pub fn goalkeeper(&self, team: TeamColor) -> u32 {
        self.teams[team_index(team)].goalkeeper
    }

    /// The advantage choice `team` made last (STOP unless connected and said).
    pub fn advantage(&self, team: TeamColor) -> AdvantageChoice {
        self.teams[team_index(team)].advantage
    }

    /// Robots `team` may have on the field now: the field's number less its active
    /// yellow cards.
    pub fn max_allowed_bots(&self, team: TeamColor) -> u32 {
        let cards = self.teams[team_index(team)]
            .cards_us
            .iter()
            .filter(|&&t| t > 0)
            .count() as u32;
        self.robots_per_team.saturating_sub(cards)
    }

    /// Yellow cards `team` received in the match.
    pub fn yellow_cards(&self, team: TeamColor) -> u32 {
        self.teams[team_index(team)].yellow_cards
    }

    /// Fouls of `team` in the match.
    pub fn fouls(&self, team: TeamColor) -> u32 {
        self.teams[team_index(team)].fouls
    }

    /// The game events since the game last ran, as lines, oldest first.
    pub fn game_events(&self) -> &[String] {
        &self.events
    }

    /// True when a robot at `at` is in `team`'s substitution area: wholly behind its own
    /// goal line and not in the goal, where robots do not count as on the field.
    fn in_substitution_area(&self, team: TeamColor, at: Point2<f64>) -> bool {
        let own = Side::defended_by(team, self.blue_on_positive_half);
        let behind = at.x * own.sign()
            - self.field.half_length()
            - f64::from(self.field.size.max_robot_radius);
        let in_goal = at.y.abs() < self.field.half_goal_width() + Field::WALL_THICKNESS
            && behind < f64::from(self.field.size.goal_depth);
        behind > 0.0 && !in_goal
    }

    /// Robots of `team` among `robots` that count as on the field (not in its
    /// substitution area).
    pub fn robots_on_field(&self, team: TeamColor, robots: &[crate::physics::Robot]) -> u32 {
        robots
            .iter()
            .filter(|r| r.team == team && !self.in_substitution_area(team, r.position))
            .count() as u32
    }

    /// A yellow card for `team` (the referee's desk; the controller gives its own for
    /// every third foul).
    pub fn yellow_card(&mut self, team: TeamColor) {
        self.card(team, format!("Yellow card for {}", color_name(team)));
    }

    fn card(&mut self, team: TeamColor, line: String) {
        let duration = micros(self.config.yellow_card_s).max(1);
        let desk = &mut self.teams[team_index(team)];
        desk.cards_us.retain(|&t| t > 0);
        desk.cards_us.push(duration);
        desk.yellow_cards += 1;
        self.event(line);
    }

    /// A foul of `team`; every `fouls_per_card`-th is a yellow card.
    fn foul(&mut self, team: TeamColor) {
        let desk = &mut self.teams[team_index(team)];
        desk.fouls += 1;
        let per_card = self.config.fouls_per_card;
        if per_card > 0 && desk.fouls.is_multiple_of(per_card) {
            self.card(
                team,
                format!("Multiple fouls: yellow card for {}", color_name(team)),
            );
        }
    }

    fn event(&mut self, line: String) {
        if std::mem::take(&mut self.events_stale) {
            self.events.clear();
        }
        self.events.push(line);
    }

    /// True while `team` may substitute robots (the game is halted for it).
    pub fn substituting(&self, team: TeamColor) -> bool {
        self.teams[team_index(team)].substitution_left_us.is_some()
    }

    /// A request of `team` through the team protocol, decided as the
    /// ssl-game-controller decides it (`server_team.go`, `processRequest`): a keeper
    /// change only while the game neither runs nor is being prepared; an advantage
    /// choice and a substitution intent always taken. The error is the controller's
    /// reason.
    pub fn request(
        &mut self,
        team: TeamColor,
        request: crate::team_server::TeamRequest,
    ) -> Result<(), String> {
        use crate::team_server::TeamRequest;
        let desk = &mut self.teams[team_index(team)];
        match request {
            TeamRequest::DesiredKeeper(id) => {
                if u32::try_from(id).is_ok_and(|id| id == desk.goalkeeper) {
                    return Ok(());
                }
                use Command::*;
                if matches!(
                    self.command,
                    DirectFreeYellow
                        | DirectFreeBlue
                        | NormalStart
                        | ForceStart
                        | PrepareKickoffYellow
                        | PrepareKickoffBlue
                        | PreparePenaltyYellow
                        | PreparePenaltyBlue
                ) {
                    return Err("Can not change keeper while game is running.".to_owned());
                }
                let id = u32::try_from(id)
                    .ok()
                    .filter(|&id| (id as usize) < ipc_types::MAX_ROBOTS)
                    .ok_or_else(|| format!("Keeper id {id} is not a robot id (0..=15)."))?;
                desk.goalkeeper = id;
            }
            TeamRequest::Advantage(choice) => desk.advantage = choice,
            TeamRequest::SubstituteBot(intent) => {
                desk.substitution_intent = intent;
                // Done substituting: the game may go on.
                if !intent {
                    desk.substitution_left_us = None;
                }
            }
            TeamRequest::Disconnected => desk.advantage = AdvantageChoice::Stop,
            TeamRequest::Ping => {}
        }
        Ok(())
    }

    /// A team that asked to substitute gets a HALT for it at the next stoppage
    /// (`BOT_SUBSTITUTION`), for `bot_substitution_s` or until it withdraws the intent;
    /// the game then goes on with a STOP before the restart it was waiting for.
    /// Returns true while a substitution holds the game.
    fn substitutions(&mut self, dt_us: u64) -> bool {
        let stoppage =
            matches!(self.command, Command::Stop | Command::Halt) && self.stage != Stage::PostGame;
        let mut holding = false;
        let mut granted = Vec::new();
        for (desk, team) in self
            .teams
            .iter_mut()
            .zip([TeamColor::Yellow, TeamColor::Blue])
        {
            match desk.substitution_left_us {
                Some(left) => {
                    let left = left.saturating_sub(dt_us);
                    if left == 0 {
                        desk.substitution_left_us = None;
                        desk.substitution_intent = false;
                    } else {
                        desk.substitution_left_us = Some(left);
                        holding = true;
                    }
                }
                None if desk.substitution_intent && stoppage && desk.substitutions_left > 0 => {
                    desk.substitutions_left -= 1;
                    desk.substitution_left_us = Some(micros(self.config.bot_substitution_s));
                    holding = true;
                    granted.push(team);
                }
                None => {}
            }
        }
        for team in granted {
            self.event(format!("Bot substitution by {}", color_name(team)));
        }
        if holding && self.command != Command::Halt {
            let next = self.next_command;
            self.issue(Command::Halt, next);
        }
        holding
    }

    /// FORCE_START now, as a human referee's button gives it: the game runs, whoever
    /// touches the ball first.
    pub fn force_start(&mut self) {
        self.issue(Command::ForceStart, None);
    }

    fn issue(&mut self, command: Command, next: Option<Command>) {
        self.command = command;
        self.next_command = next;
        self.counter += 1;
        self.command_us = self.now_us;
        if is_running(command) {
            self.events_stale = true;
            self.running_since_us.get_or_insert(self.now_us);
        } else {
            self.running_since_us = None;
        }
    }

    fn since_command(&self) -> f64 {
        self.now_us.saturating_sub(self.command_us) as f64 / 1e6
    }

    /// The team defending `side` now.
    pub fn defender_of(&self, side: Side) -> TeamColor {
        if Side::defended_by(TeamColor::Blue, self.blue_on_positive_half) == side {
            TeamColor::Blue
        } else {
            TeamColor::Yellow
        }
    }

    /// Where a free kick is taken after the ball left the field at `at`: near where it
    /// left, inside the lines, never in a defense area.
    fn free_kick_spot(&self, at: Point2<f64>) -> Point2<f64> {
        let over_goal_line = at.x.abs() > self.field.half_length();
        let mut spot = self.field.clamp_inside(at, RESTART_MARGIN);
        if over_goal_line {
            spot.x = at.x.signum() * (self.field.half_length() - 0.5);
        }
        for side in [Side::Negative, Side::Positive] {
            if self.field.in_defense_area(side, spot, RESTART_MARGIN) {
                spot.x = side.sign()
                    * (self.field.half_length()
                        - f64::from(self.field.size.defense_area_depth)
                        - 2.0 * RESTART_MARGIN);
            }
        }
        spot
    }

    /// Advances the game to simulated time `now_s`. `sight` is the field as it is now,
    /// `events` what happened since the last update. Returns where the simulator must
    /// place the ball, if it must.
    pub fn update(&mut self, now_s: f64, sight: &Sight, events: &[Event]) -> Option<Point2<f64>> {
        let ball = sight.ball;
        let last_touch = sight.last_touch;
        let now_us = micros(now_s);
        let dt_us = now_us.saturating_sub(self.now_us);
        self.now_us = now_us;
        if is_running(self.command) {
            for desk in &mut self.teams {
                for card in &mut desk.cards_us {
                    *card = card.saturating_sub(dt_us);
                }
            }
        }
        if matches!(
            self.stage,
            Stage::NormalFirstHalf | Stage::NormalSecondHalf | Stage::NormalHalfTime
        ) {
            self.stage_time_left_us -= dt_us as i64;
        }
        // A ball the simulator places is put on its spot as the STOP begins, as a human
        // referee would, so that robots see it there for the whole STOP.
        let mut placed = None;
        // The first event ends play; later ones in the same update are its echoes.
        if self.in_play
            && let Some(&event) = events.first()
        {
            self.in_play = false;
            match event {
                Event::Goal { side } => {
                    let conceding = self.defender_of(side);
                    self.score[team_index(conceding.opponent())] += 1;
                    self.event(format!("Goal for {}", color_name(conceding.opponent())));
                    self.designated = Some(Point2::origin());
                    self.issue(Command::Stop, Some(kickoff(conceding)));
                    placed = self.designated;
                }
                Event::BallOut { at } => {
                    let team = match last_touch {
                        Some(touched) => touched.opponent(),
                        None => self.defender_of(if at.x > 0.0 {
                            Side::Positive
                        } else {
                            Side::Negative
                        }),
                    };
                    let line = if at.x.abs() > self.field.half_length() {
                        "goal"
                    } else {
                        "touch"
                    };
                    self.event(match last_touch {
                        Some(by) => format!(
                            "Ball left the field over the {line} line, last touched by {}",
                            color_name(by)
                        ),
                        None => format!("Ball left the field over the {line} line"),
                    });
                    // Kept as the frame stores it, so a resumed game places it alike.
                    let spot = self.free_kick_spot(at).map(|c| f64::from(c as f32));
                    self.designated = Some(spot);
                    self.issue(Command::Stop, Some(free_kick(team)));
                    placed = self.placed_at_stop(free_kick(team));
                }
            }
        }
        if self.in_play
            && let Some(spot) = self.check_progress(ball)
        {
            placed = Some(spot);
        }
        self.check_robot_count(sight);
        if self.stage_time_left_us <= 0 {
            return self.end_of_stage();
        }
        if self.substitutions(dt_us) {
            return placed;
        }
        self.advance(sight).or(placed)
    }

    /// TOO_MANY_ROBOTS, as the game controller checks it: after the game has run for
    /// 2 s, a team with more robots on the field than it may have (a card younger than
    /// the removal time still allows its robot) fouls, unless the other team chose to
    /// play on.
    fn check_robot_count(&mut self, sight: &Sight) {
        let Some(since) = self.running_since_us else {
            return;
        };
        if ((self.now_us - since) as f64) < ROBOT_COUNT_GRACE_S * 1e6 {
            return;
        }
        let grace_us = micros(self.config.yellow_card_s - self.config.yellow_card_removal_s);
        for team in [TeamColor::Yellow, TeamColor::Blue] {
            let new_cards = self.teams[team_index(team)]
                .cards_us
                .iter()
                .filter(|&&t| t > grace_us)
                .count() as u32;
            let allowed = self.max_allowed_bots(team) + new_cards;
            let on_field = self.robots_on_field(team, sight.robots);
            if on_field <= allowed
                || self.teams[team_index(team.opponent())].advantage == AdvantageChoice::Continue
            {
                continue;
            }
            self.event(format!(
                "Too many robots: {} has {on_field} on the field, {allowed} allowed",
                color_name(team)
            ));
            self.foul(team);
            self.in_play = false;
            self.designated = Some(self.free_kick_spot(sight.ball).map(|c| f64::from(c as f32)));
            self.issue(Command::Stop, Some(free_kick(team.opponent())));
            return;
        }
    }

    /// A ball placement is done, as the game controller decides (`process_ballplacement.go`):
    /// the ball steady within 0.15 m of the point and the placing team's robots 0.05 m
    /// from it. The other team's robots must keep the STOP distance too; the game
    /// controller waits for them, and a placement they keep from finishing for 2 s
    /// counts as done, with their foul (BOT_INTERFERED_PLACEMENT, as the autorefs call
    /// it).
    fn placement_done(
        &mut self,
        team: TeamColor,
        spot: Point2<f64>,
        sight: &Sight,
    ) -> Option<bool> {
        let near = |of: TeamColor, distance: f64| {
            sight.robots.iter().any(|r| {
                r.team == of
                    && (r.position - sight.ball).norm() < distance + ROBOT_RADIUS_AND_MARGIN
            })
        };
        let placed = (sight.ball - spot).norm() <= PLACED_DISTANCE
            && sight.ball_speed < BALL_STEADY_M_S
            && !near(team, PLACEMENT_ROBOT_DISTANCE);
        let opponent_clear = !near(team.opponent(), STOP_DISTANCE);
        let timed_out = self.since_command() >= self.config.placement_timeout_s;
        if !placed || opponent_clear {
            self.placed_since_us = None;
        }
        match (placed, opponent_clear, timed_out) {
            (true, true, _) => Some(true),
            (true, false, _) => {
                let since = *self.placed_since_us.get_or_insert(self.now_us);
                let waited = (self.now_us - since) as f64 / 1e6;
                if waited < INTERFERENCE_S && !timed_out {
                    return None;
                }
                self.placed_since_us = None;
                let opponent = team.opponent();
                self.event(format!(
                    "Bot interfered placement: {} within 0.5 m of the ball",
                    color_name(opponent)
                ));
                self.foul(opponent);
                Some(true)
            }
            (false, _, true) => Some(false),
            (false, _, false) => None,
        }
    }

    /// A ball in play that lies still too long: STOP, then a free kick for the defenders
    /// if it lies in a defense area, else FORCE_START where it lies. Returns where the
    /// simulator places the ball as the STOP begins, if it does.
    fn check_progress(&mut self, ball: Point2<f64>) -> Option<Point2<f64>> {
        let (at, since_us) = self.progress;
        if (ball - at).norm() > TAKEN_DISTANCE {
            self.progress = (ball, self.now_us);
            return None;
        }
        if (self.now_us - since_us) as f64 / 1e6 < self.config.no_progress_s {
            return None;
        }
        let defended = [Side::Negative, Side::Positive]
            .into_iter()
            .find(|&side| self.field.in_defense_area(side, ball, 0.0));
        let next = match defended {
            Some(side) => free_kick(self.defender_of(side)),
            None => Command::ForceStart,
        };
        self.in_play = false;
        self.event(format!(
            "No progress in game at ({:.2}, {:.2})",
            ball.x, ball.y
        ));
        self.designated = Some(self.free_kick_spot(ball).map(|c| f64::from(c as f32)));
        self.issue(Command::Stop, Some(next));
        self.placed_at_stop(next)
    }

    /// Where the simulator places the ball as the STOP before `next` begins: on the
    /// designated point, unless the team taking `next` places it itself.
    fn placed_at_stop(&self, next: Command) -> Option<Point2<f64>> {
        match command_team(next) {
            Some(team) if self.config.placing_teams.contains(&team) => None,
            _ => self.designated,
        }
    }

    fn end_of_stage(&mut self) -> Option<Point2<f64>> {
        self.in_play = false;
        match self.stage {
            Stage::NormalFirstHalf => {
                self.stage = Stage::NormalHalfTime;
                self.stage_time_left_us = micros(self.config.half_time_s) as i64;
                self.designated = Some(Point2::origin());
                self.issue(Command::Stop, None);
                None
            }
            Stage::NormalHalfTime => {
                self.stage = Stage::NormalSecondHalfPre;
                self.stage_time_left_us = micros(self.config.half_duration_s) as i64;
                self.blue_on_positive_half = !self.blue_on_positive_half;
                for desk in &mut self.teams {
                    desk.substitutions_left = self.config.bot_substitutions;
                }
                self.designated = Some(Point2::origin());
                self.issue(
                    Command::Stop,
                    Some(kickoff(self.config.first_kickoff.opponent())),
                );
                None
            }
            Stage::NormalSecondHalf => {
                self.stage = Stage::PostGame;
                self.stage_time_left_us = 0;
                self.designated = None;
                self.issue(Command::Halt, None);
                None
            }
            _ => None,
        }
    }

    fn advance(&mut self, sight: &Sight) -> Option<Point2<f64>> {
        let ball = sight.ball;
        let since = self.since_command();
        match (self.stage, self.command) {
            (Stage::PostGame, _) => None,
            (Stage::NormalHalfTime, _) => None,
            (_, Command::Halt) if since >= OPENING_HALT_S && self.next_command.is_some() => {
                self.issue(Command::Stop, self.next_command);
                None
            }
            (_, Command::Stop) if since >= self.config.stop_s => {
                let next = self.next_command?;
                let spot = self.designated.unwrap_or_else(Point2::origin);
                if let Some(team) = command_team(next)
                    && matches!(next, Command::DirectFreeYellow | Command::DirectFreeBlue)
                    && self.config.placing_teams.contains(&team)
                {
                    self.issue(placement(team), Some(next));
                    return None;
                }
                self.restart_ball = spot;
                self.issue(next, None);
                self.designated = None;
                if next == Command::ForceStart {
                    self.start_play(spot);
                }
                Some(spot)
            }
            (_, c @ (Command::BallPlacementYellow | Command::BallPlacementBlue)) => {
                let team = command_team(c).unwrap_or_default();
                let spot = self.designated.unwrap_or_else(Point2::origin);
                let placed = self.placement_done(team, spot, sight)?;
                let off = (ball - spot).norm();
                if placed {
                    self.event(format!(
                        "Placement succeeded by {} in {since:.1} s, {off:.2} m off",
                        color_name(team)
                    ));
                } else {
                    self.teams[team_index(team)].placement_failures += 1;
                    self.event(format!(
                        "Placement failed by {}, {off:.2} m to go",
                        color_name(team)
                    ));
                }
                let next = self.next_command.unwrap_or(Command::ForceStart);
                self.restart_ball = if placed { ball } else { spot };
                self.issue(next, None);
                self.designated = None;
                (!placed).then_some(spot)
            }
            (_, Command::PrepareKickoffYellow | Command::PrepareKickoffBlue)
                if since >= self.config.prepare_kickoff_s =>
            {
                self.stage = match self.stage {
                    Stage::NormalFirstHalfPre => Stage::NormalFirstHalf,
                    Stage::NormalSecondHalfPre => Stage::NormalSecondHalf,
                    other => other,
                };
                self.restart_ball = ball;
                self.issue(Command::NormalStart, None);
                None
            }
            (_, Command::NormalStart | Command::DirectFreeYellow | Command::DirectFreeBlue)
                if !self.in_play =>
            {
                if (ball - self.restart_ball).norm() > TAKEN_DISTANCE {
                    self.start_play(ball);
                } else if since >= self.config.restart_timeout_s {
                    self.start_play(ball);
                    self.issue(Command::ForceStart, None);
                }
                None
            }
            (_, Command::ForceStart) if !self.in_play => {
                self.start_play(ball);
                None
            }
            _ => None,
        }
    }

    fn start_play(&mut self, ball: Point2<f64>) {
        self.in_play = true;
        self.progress = (ball, self.now_us);
    }

    /// Writes the referee message (all but the header).
    pub fn write(&self, frame: &mut RefereeFrame) {
        let header = frame.header;
        *frame = bytemuck::Zeroable::zeroed();
        frame.header = header;
        frame.packet_timestamp_us = self.epoch_us + self.now_us;
        frame.command_timestamp_us = self.epoch_us + self.command_us;
        frame.stage_time_left_us = self.stage_time_left_us;
        let waiting = matches!(
            self.command,
            Command::NormalStart | Command::DirectFreeYellow | Command::DirectFreeBlue
        ) && !self.in_play;
        let placing = matches!(
            self.command,
            Command::BallPlacementYellow | Command::BallPlacementBlue
        );
        let left = |limit_s: f64| (((limit_s - self.since_command()).max(0.0) * 1e6) as i64).max(1);
        frame.action_time_remaining_us = if waiting {
            left(self.config.restart_timeout_s)
        } else if placing {
            left(self.config.placement_timeout_s)
        } else {
            0
        };
        frame.stage = self.stage as u32;
        frame.command = self.command as u32;
        frame.command_counter = self.counter;
        frame.next_command = self.next_command.map_or(NO_COMMAND, |c| c as u32);
        if let Some(spot) = self.designated {
            frame.designated_position = [spot.x as f32, spot.y as f32];
            frame.has_designated_position = 1;
        }
        frame.blue_team_on_positive_half = flag(self.blue_on_positive_half);
        frame.source = RefereeSource::Simulator as u32;
        let team = |color: TeamColor, name: &str| {
            let desk = &self.teams[team_index(color)];
            let mut info = TeamInfo {
                score: self.score(color),
                timeouts: 4,
                timeout_time_us: 300_000_000,
                goalkeeper: desk.goalkeeper,
                can_place_ball: flag(self.config.placing_teams.contains(&color)),
                bot_substitution_intent: flag(desk.substitution_intent),
                bot_substitution_allowed: flag(desk.substitution_left_us.is_some()),
                bot_substitutions_left: desk.substitutions_left,
                bot_substitution_time_left_us: desk
                    .substitution_left_us
                    .map_or(0, |us| us.min(u64::from(u32::MAX)) as u32),
                yellow_cards: desk.yellow_cards,
                foul_counter: desk.fouls,
                ball_placement_failures: desk.placement_failures,
                ..TeamInfo::default()
            };
            info.max_allowed_bots = self.max_allowed_bots(color);
            let mut cards: Vec<u64> = desk.cards_us.iter().copied().filter(|&t| t > 0).collect();
            cards.sort_unstable();
            for (slot, card) in info.yellow_card_times_us.iter_mut().zip(cards) {
                *slot = card.min(u64::from(u32::MAX)) as u32;
            }
            ipc_types::write_text(&mut info.name, name);
            info
        };
        frame.yellow = team(TeamColor::Yellow, &self.config.yellow_name);
        frame.blue = team(TeamColor::Blue, &self.config.blue_name);
        frame.set_game_events(self.events.iter().map(String::as_str));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::Robot;
    use bytemuck::Zeroable;
    use field::FieldConfig;
    use nalgebra::Vector2;

    const TICK: f64 = 1.0 / 60.0;

    struct Game {
        referee: GameController,
        now: f64,
        ball: Point2<f64>,
    }

    impl Game {
        fn new(config: RefereeConfig) -> Self {
            Self {
                referee: GameController::new(config, FieldConfig::default().field(), 1_000_000),
                now: 0.0,
                ball: Point2::origin(),
            }
        }

        /// Runs until `command` or `limit_s` passes, placing the ball when asked.
        fn until(&mut self, command: Command, limit_s: f64) -> bool {
            let end = self.now + limit_s;
            while self.now < end {
                self.step(&[], None);
                if self.referee.command() == command {
                    return true;
                }
            }
            false
        }

        fn step(&mut self, events: &[Event], touch: Option<TeamColor>) {
            self.now += TICK;
            let sight = Sight {
                last_touch: touch,
                ..Sight::ball_at(self.ball)
            };
            if let Some(spot) = self.referee.update(self.now, &sight, events) {
                self.ball = spot;
            }
        }

        /// Runs to `command` and takes the restart: moves the ball.
        fn kick_off_from(&mut self, command: Command) {
            assert!(self.until(command, 30.0));
            self.ball.x += 0.5;
            self.step(&[], None);
            assert!(self.referee.in_play());
        }

        /// Starts play: runs to NORMAL_START and moves the ball.
        fn kick_off(&mut self) {
            self.kick_off_from(Command::NormalStart);
        }
    }

    #[test]
    fn match_opens_with_a_kickoff() {
        let mut game = Game::new(RefereeConfig::default());
        assert_eq!(game.referee.command(), Command::Halt);
        assert!(game.until(Command::Stop, 2.0));
        assert!(game.until(Command::PrepareKickoffYellow, 5.0));
        assert_eq!(game.referee.stage(), Stage::NormalFirstHalfPre);
        assert!(game.until(Command::NormalStart, 5.0));
        assert_eq!(game.referee.stage(), Stage::NormalFirstHalf);
    }

    #[test]
    fn goal_scores_and_gives_the_conceding_team_the_kickoff() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        // Blue defends the negative half in the first half: a goal there is yellow's.
        game.step(
            &[Event::Goal {
                side: Side::Negative,
            }],
            Some(TeamColor::Yellow),
        );
        assert_eq!(game.referee.score(TeamColor::Yellow), 1);
        assert_eq!(game.referee.score(TeamColor::Blue), 0);
        assert_eq!(game.referee.command(), Command::Stop);
        game.ball = Point2::new(-4.6, 0.0);
        assert!(game.until(Command::PrepareKickoffBlue, 5.0));
        assert_eq!(game.ball, Point2::origin(), "ball placed at the centre");
        // A second goal event without play resuming counts nothing.
        game.step(
            &[Event::Goal {
                side: Side::Negative,
            }],
            None,
        );
        assert_eq!(game.referee.score(TeamColor::Yellow), 1);
    }

    #[test]
    fn ball_out_gives_the_other_team_a_free_kick_inside_the_field() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        let out = Point2::new(1.0, 3.05);
        game.step(&[Event::BallOut { at: out }], Some(TeamColor::Blue));
        assert_eq!(game.referee.command(), Command::Stop);
        let mut frame = RefereeFrame::zeroed();
        game.referee.write(&mut frame);
        assert_eq!(frame.next_command, Command::DirectFreeYellow as u32);
        assert_eq!(frame.designated_position, [1.0, 2.8]);
        assert!(game.until(Command::DirectFreeYellow, 5.0));
        assert_eq!(game.ball, Point2::new(1.0, f64::from(2.8f32)));
        // Not taken in time: FORCE_START.
        assert!(game.until(Command::ForceStart, 11.0));
        assert!(game.referee.in_play());
    }

    #[test]
    fn a_ball_the_simulator_places_lies_on_its_spot_for_the_whole_stop() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        game.ball = Point2::new(1.0, 3.05);
        game.step(&[Event::BallOut { at: game.ball }], Some(TeamColor::Blue));
        assert_eq!(game.referee.command(), Command::Stop);
        assert_eq!(
            game.ball,
            Point2::new(1.0, f64::from(2.8f32)),
            "placed as STOP begins"
        );
        game.kick_off_from(Command::DirectFreeYellow);
        game.step(
            &[Event::Goal {
                side: Side::Negative,
            }],
            Some(TeamColor::Yellow),
        );
        assert_eq!(game.ball, Point2::origin(), "at the centre as STOP begins");
        // A team that places the ball itself finds it where it went out.
        let mut game = Game::new(RefereeConfig {
            placing_teams: vec![TeamColor::Yellow],
            ..RefereeConfig::default()
        });
        game.kick_off();
        game.ball = Point2::new(1.0, 3.05);
        game.step(&[Event::BallOut { at: game.ball }], Some(TeamColor::Blue));
        assert_eq!(game.ball, Point2::new(1.0, 3.05));
    }

    #[test]
    fn a_ball_lying_still_restarts_the_game() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        // Still in the field: STOP, then FORCE_START where it lies.
        game.ball = Point2::new(1.0, 1.0);
        assert!(game.until(Command::Stop, 11.0));
        assert!(game.until(Command::ForceStart, 3.0));
        assert_eq!(game.ball, Point2::new(1.0, 1.0));
        assert!(game.referee.in_play());
        // In blue's defense area (the negative half in the first half): blue's free kick,
        // from outside the area.
        game.ball = Point2::new(-4.2, 0.3);
        assert!(game.until(Command::Stop, 11.0));
        assert!(game.until(Command::DirectFreeBlue, 3.0));
        let field = FieldConfig::default().field();
        assert!(
            !field.in_defense_area(Side::Negative, game.ball, 0.1),
            "{}",
            game.ball
        );
    }

    #[test]
    fn a_ball_lying_still_in_a_defense_area_is_placed_out_of_it_as_the_stop_begins() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        let still = Point2::new(-4.2, 0.3);
        game.ball = still;
        assert!(game.until(Command::Stop, 11.0));
        let field = FieldConfig::default().field();
        assert!(
            !field.in_defense_area(Side::Negative, game.ball, 0.1),
            "placed as STOP begins, not as the free kick does: {}",
            game.ball
        );
        // A team that places the ball itself finds it where it lay.
        let mut game = Game::new(RefereeConfig {
            placing_teams: vec![TeamColor::Blue],
            ..RefereeConfig::default()
        });
        game.kick_off();
        game.ball = still;
        assert!(game.until(Command::Stop, 11.0));
        assert_eq!(game.ball, still);
    }

    #[test]
    fn free_kicks_stay_out_of_defense_areas() {
        let game = Game::new(RefereeConfig::default());
        let spot = game.referee.free_kick_spot(Point2::new(-4.6, 0.7));
        let field = FieldConfig::default().field();
        assert!(!field.in_defense_area(Side::Negative, spot, 0.1), "{spot}");
        assert!(field.contains(spot));
    }

    #[test]
    fn placing_team_places_or_the_simulator_does() {
        let mut game = yellow_placing(3.0);
        // Yellow does not manage: after the timeout the simulator places it.
        assert!(game.until(Command::DirectFreeYellow, 5.0));
        assert_eq!(game.ball, Point2::new(0.0, f64::from(-2.8f32)));
    }

    /// Six robots of `team` spread over its half, `off` of them in its substitution
    /// area.
    fn team_of_six(team: TeamColor, referee: &GameController, off: usize) -> Vec<Robot> {
        let own = Side::defended_by(team, referee.blue_on_positive_half()).sign();
        (0..6)
            .map(|id| {
                let x = if id < off { own * 4.65 } else { own * 2.0 };
                Robot::new(team, id as u32, Point2::new(x, -2.0 + 0.6 * id as f64), 0.0)
            })
            .collect()
    }

    /// Runs for `seconds` with `robots` on the field and the ball rolling in circles
    /// while in play (so the game keeps running).
    fn run_with(game: &mut Game, robots: &[Robot], seconds: f64) {
        let end = game.now + seconds;
        while game.now < end {
            game.now += TICK;
            if game.referee.in_play() {
                game.ball = Point2::new(1.0 + 0.5 * game.now.cos(), 0.5 * game.now.sin());
            }
            let sight = Sight {
                robots,
                ..Sight::ball_at(game.ball)
            };
            if let Some(spot) = game.referee.update(game.now, &sight, &[]) {
                game.ball = spot;
            }
        }
    }

    #[test]
    fn a_yellow_card_takes_a_robot_off_for_two_minutes_of_running_game() {
        let mut game = Game::new(RefereeConfig::default());
        game.referee.yellow_card(TeamColor::Blue);
        assert_eq!(game.referee.max_allowed_bots(TeamColor::Blue), 5);
        assert_eq!(game.referee.max_allowed_bots(TeamColor::Yellow), 6);
        // The card's time does not run before the game does.
        assert!(game.until(Command::PrepareKickoffYellow, 5.0));
        let mut frame = RefereeFrame::zeroed();
        game.referee.write(&mut frame);
        assert_eq!(frame.blue.yellow_card_times_us, [120_000_000, 0, 0, 0]);
        assert_eq!(
            (frame.blue.yellow_cards, frame.blue.max_allowed_bots),
            (1, 5)
        );
        assert_eq!(
            frame.game_event_lines().collect::<Vec<_>>(),
            ["Yellow card for blue"]
        );
        game.kick_off();
        let robots = team_of_six(TeamColor::Blue, &game.referee, 1);
        run_with(&mut game, &robots, 119.0);
        assert_eq!(game.referee.max_allowed_bots(TeamColor::Blue), 5);
        run_with(&mut game, &robots, 1.5);
        assert_eq!(game.referee.max_allowed_bots(TeamColor::Blue), 6);
        assert!(game.referee.in_play(), "one robot off: no foul");
    }

    #[test]
    fn too_many_robots_is_a_foul_after_the_removal_time_unless_the_other_team_plays_on() {
        use crate::team_server::TeamRequest;
        for choice in [AdvantageChoice::Stop, AdvantageChoice::Continue] {
            let mut game = Game::new(RefereeConfig::default());
            game.referee
                .request(TeamColor::Yellow, TeamRequest::Advantage(choice))
                .expect("taken");
            game.kick_off();
            game.referee.yellow_card(TeamColor::Blue);
            // Blue keeps all six on the field; the two robots in its substitution area
            // would not count, so with them there it has four.
            let inside = team_of_six(TeamColor::Blue, &game.referee, 0);
            run_with(&mut game, &inside, 9.5);
            assert!(game.referee.in_play(), "the removal time has not passed");
            run_with(&mut game, &inside, 1.0);
            match choice {
                AdvantageChoice::Stop => {
                    assert_eq!(game.referee.command(), Command::Stop);
                    assert_eq!(game.referee.fouls(TeamColor::Blue), 1);
                    let mut frame = RefereeFrame::zeroed();
                    game.referee.write(&mut frame);
                    assert_eq!(frame.next_command, Command::DirectFreeYellow as u32);
                    assert_eq!(
                        frame.game_event_lines().last(),
                        Some("Too many robots: blue has 6 on the field, 5 allowed")
                    );
                }
                AdvantageChoice::Continue => {
                    assert!(game.referee.in_play(), "yellow plays on");
                    assert_eq!(game.referee.fouls(TeamColor::Blue), 0);
                }
            }
        }
        // Robots behind the own goal line are off the field.
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        game.referee.yellow_card(TeamColor::Blue);
        let one_off = team_of_six(TeamColor::Blue, &game.referee, 1);
        run_with(&mut game, &one_off, 15.0);
        assert!(game.referee.in_play());
    }

    #[test]
    fn every_third_foul_is_a_yellow_card() {
        let mut game = Game::new(RefereeConfig::default());
        for foul in 1..=3 {
            game.referee.foul(TeamColor::Yellow);
            let cards = game.referee.yellow_cards(TeamColor::Yellow);
            assert_eq!(cards, u32::from(foul == 3), "after foul {foul}");
        }
        assert_eq!(
            game.referee.game_events().last().map(String::as_str),
            Some("Multiple fouls: yellow card for yellow")
        );
    }

    /// A game in which yellow places the ball (within `placement_timeout_s`), at the
    /// point of asking it to: after blue put the ball over the touch line at (0, -3.1).
    fn yellow_placing(placement_timeout_s: f64) -> Game {
        let mut game = Game::new(RefereeConfig {
            placing_teams: vec![TeamColor::Yellow],
            placement_timeout_s,
            ..RefereeConfig::default()
        });
        game.kick_off();
        game.step(
            &[Event::BallOut {
                at: Point2::new(0.0, -3.1),
            }],
            Some(TeamColor::Blue),
        );
        assert!(game.until(Command::BallPlacementYellow, 5.0));
        game
    }

    #[test]
    fn a_placement_is_done_when_the_ball_is_steady_and_the_placing_team_keeps_clear() {
        let mut game = yellow_placing(RefereeConfig::default().placement_timeout_s);
        let spot = Point2::new(0.0, f64::from(-2.8f32));
        game.ball = spot + Vector2::new(0.1, 0.0);
        let placer = |at: Point2<f64>| vec![Robot::new(TeamColor::Yellow, 1, at, 0.0)];
        // The placer still at the ball: not done (0.05 m plus the controller's margins).
        let close = placer(game.ball + Vector2::new(-0.18, 0.0));
        run_with(&mut game, &close, 1.0);
        assert_eq!(game.referee.command(), Command::BallPlacementYellow);
        // Rolling: not done.
        let far = placer(game.ball + Vector2::new(-0.3, 0.0));
        game.now += TICK;
        let rolling = Sight {
            ball_speed: 0.5,
            robots: &far,
            ..Sight::ball_at(game.ball)
        };
        game.referee.update(game.now, &rolling, &[]);
        assert_eq!(game.referee.command(), Command::BallPlacementYellow);
        run_with(&mut game, &far, TICK);
        assert_eq!(game.referee.command(), Command::DirectFreeYellow);
        assert!(
            game.referee
                .game_events()
                .last()
                .is_some_and(|e| e.starts_with("Placement succeeded by yellow in")
                    && e.ends_with("0.10 m off")),
            "{:?}",
            game.referee.game_events()
        );
    }

    #[test]
    fn a_placement_not_done_in_30_s_fails_and_the_simulator_places_the_ball() {
        let mut game = yellow_placing(RefereeConfig::default().placement_timeout_s);
        let started = game.now;
        let mut frame = RefereeFrame::zeroed();
        game.referee.write(&mut frame);
        assert_eq!(frame.action_time_remaining_us, 30_000_000);
        assert!(game.until(Command::DirectFreeYellow, 31.0));
        assert!((game.now - started - 30.0).abs() < 2.0 * TICK);
        game.referee.write(&mut frame);
        assert_eq!(frame.yellow.ball_placement_failures, 1);
        assert_eq!(game.ball, Point2::new(0.0, f64::from(-2.8f32)));
    }

    #[test]
    fn halves_end_on_time_and_sides_swap() {
        let mut game = Game::new(RefereeConfig {
            half_duration_s: 20.0,
            half_time_s: 3.0,
            ..RefereeConfig::default()
        });
        game.kick_off();
        let started = game.now;
        assert!(!game.referee.blue_on_positive_half());
        while game.referee.stage() == Stage::NormalFirstHalf {
            game.step(&[], None);
        }
        let played = game.now - started;
        assert!((played - 20.0).abs() <= 2.0 * TICK, "{played}");
        assert_eq!(game.referee.stage(), Stage::NormalHalfTime);
        assert!(game.until(Command::PrepareKickoffBlue, 10.0));
        assert_eq!(game.referee.stage(), Stage::NormalSecondHalfPre);
        assert!(game.referee.blue_on_positive_half());
        game.kick_off();
        assert_eq!(game.referee.stage(), Stage::NormalSecondHalf);
        while game.referee.stage() == Stage::NormalSecondHalf {
            game.step(&[], None);
        }
        assert_eq!(game.referee.stage(), Stage::PostGame);
        assert_eq!(game.referee.command(), Command::Halt);
    }

    #[test]
    fn resumes_from_its_frame() {
        let mut game = Game::new(RefereeConfig::default());
        game.kick_off();
        game.step(
            &[Event::BallOut {
                at: Point2::new(2.0, -3.1),
            }],
            Some(TeamColor::Yellow),
        );
        for _ in 0..30 {
            game.step(&[], None);
        }
        let mut frame = RefereeFrame::zeroed();
        game.referee.write(&mut frame);
        let mut resumed = GameController::resume(
            RefereeConfig::default(),
            FieldConfig::default().field(),
            &frame,
            game.now,
        );
        let mut again = RefereeFrame::zeroed();
        resumed.write(&mut again);
        assert_eq!(bytemuck::bytes_of(&frame), bytemuck::bytes_of(&again));
        // And it goes on the same way: STOP then the free kick for blue.
        let mut original = game.referee.clone();
        for step in 1..200 {
            let now = game.now + f64::from(step) * TICK;
            let a = original.update(now, &Sight::ball_at(game.ball), &[]);
            let b = resumed.update(now, &Sight::ball_at(game.ball), &[]);
            assert_eq!(a, b);
            assert_eq!(original.command(), resumed.command());
        }
        assert_eq!(resumed.command(), Command::DirectFreeBlue);
    }
}
