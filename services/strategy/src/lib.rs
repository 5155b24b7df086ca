//! Strategy: the world and the referee to a task for every robot of our team (paper
//! section 6).
//!
//! Three layers, as the paper's Primitives, Skills and Roles:
//! - [`primitives`]: kick with a strength, dribbler on or off, rotate to, move to a pose
//!   (the planner finds the path); an [`Action`] is a `RobotTask` built from them.
//! - [`skills`]: Table 1's skills from primitives: DribbleToPosition, ShootToGoal with
//!   [`aim`]'s AimToGoal (Algorithm 1), PassTo floor and lift chosen on [`pass`]'s
//!   probability grid map, ReceivePass, DeltaDefense, TackleBall, DefendGoal.
//! - [`roles`]: Attacker, Defender, MidFielder and GoalKeeper, each choosing among its
//!   Table 1 skills, and the cost-based role assignment with hysteresis.
//!
//! [`game`] reads the referee (section 2) and [`rules`] keeps every task within the
//! league's rules for HALT, STOP, kickoffs, free kicks, penalties, ball placement and the
//! defense areas. [`heuristic`] fills the map that biases the planner's samples
//! (sections 5.2 and 6). [`Strategy::tick`] does it all for one frame; it never panics
//! on a bad frame: [`scene`] drops non-finite or impossible robots and balls, ids are
//! bounded by the frame, and a command it does not know is HALT.

#![forbid(unsafe_code)]

pub mod aim;
pub mod ball;
pub mod config;
pub mod game;
pub mod heuristic;
pub mod pass;
pub mod primitives;
pub mod roles;
pub mod rules;
pub mod scene;
pub mod skills;

use field::{Field, Side};
use ipc_types::{
    BallModel, GeometryFrame, MAX_ROBOTS, RefereeFrame, RobotFeedbackFrame, RobotTask, Role, Skill,
    TaskFrame, TeamColor, WorldFrame,
};
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use robot_model::RobotModel;

pub use ball::BallMotion;
pub use config::StrategyConfig;
pub use game::{Game, GameTracker, RefereeView};
pub use pass::{PassChoice, PassMap};
pub use primitives::Action;
pub use roles::{Assignment, Slot};
pub use skills::{PassKind, Situation};

use scene::{RobotView, Scene, angle_of, unit};

/// The pass map is recomputed at least this often for positioning, frames.
const PASS_MAP_EVERY_FRAMES: u64 = 10;
/// A robot this close to the ball decides what to do with it and sticks to it, m.
const ENGAGE_DISTANCE_M: f64 = 0.6;
/// A pass not received within this after the kick is over, s.
const PASS_TIMEOUT_S: f64 = 4.0;
/// An opponent this close to the ball presses our defender or goalkeeper on it: it
/// clears at the first touch instead of lining up a pass, m.
const PRESSURE_DISTANCE_M: f64 = 1.0;
/// The goalkeeper leaves its line only for a ball at least this far inside the defense
/// area (a ball rolling out is the field players'), m.
const KEEPER_CLEAR_DEPTH_M: f64 = 0.1;

/// Another robot this much beyond touching the ball has touched it, m (what the camera
/// sees of a touch).
const TOUCH_MARGIN_M: f64 = 0.03;

/// How far a robot that may not touch the ball keeps from it, m.
const BARRED_BALL_CLEARANCE_M: f64 = 0.15;

/// True in our kickoff or free kick, while the ball is ours to kick.
fn restart_taken_by_us(game: Game) -> bool {
    matches!(
        game,
        Game::FreeKick { ours: true, .. }
            | Game::Kickoff {
                ours: true,
                prepare: false
            }
    )
}

/// True when an opponent is within [`PRESSURE_DISTANCE_M`] of the ball.
fn pressed(s: &Situation) -> bool {
    s.scene.ball.is_some_and(|ball| {
        s.scene
            .theirs
            .iter()
            .any(|r| (r.position - ball.position).norm() < PRESSURE_DISTANCE_M)
    })
}

/// What a robot on the ball means to do with it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Intent {
    /// ShootToGoal.
    Shoot,
    /// PassTo a teammate.
    Pass(PassChoice),
    /// DribbleToPosition to open a shot.
    Dribble(Point2<f64>),
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Memory {
    intent: Option<Intent>,
    /// Where the robot got the ball, while it holds it (the dribbling limit).
    possession_from: Option<Point2<f64>>,
    /// Seeds AimToGoal's random post: one choice for each time on the ball.
    post_seed: u64,
}

/// A pass being played.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassPlan {
    /// The pass.
    pub choice: PassChoice,
    /// Who passes.
    pub passer: usize,
    /// When it was kicked, if it was, s.
    pub kicked_s: Option<f64>,
}

/// The strategy: keeps the roles, the game state and the pass being played between
/// frames.
pub struct Strategy {
    config: StrategyConfig,
    field: Field,
    /// How the ball rolls: the venue's model, or the one our side assumes ...
    ball: BallMotion,
    /// ... which is this (`[field.ball]`).
    assumed_ball: BallModel,
    model: RobotModel,
    rng: Pcg64Mcg,
    game: GameTracker,
    assignment: Assignment,
    memory: [Memory; MAX_ROBOTS],
    pass: Option<PassPlan>,
    map: Option<PassMap>,
    /// The robot the map was made for.
    map_passer: Option<usize>,
    frames: u64,
    view: Option<RefereeView>,
    /// Our robot that takes, or took, the last restart, until another robot touches the
    /// ball: it may not touch the ball again before (the double touch, rules 8.2).
    restart_taker: Option<usize>,
}

impl Strategy {
    /// A strategy for our robots (`model`) on `field`.
    pub fn new(config: StrategyConfig, field: Field, model: RobotModel, ball: &BallModel) -> Self {
        Self {
            rng: Pcg64Mcg::seed_from_u64(config.seed),
            config,
            field,
            ball: BallMotion::new(ball),
            assumed_ball: *ball,
            model,
            game: GameTracker::new(),
            assignment: Assignment::default(),
            memory: [Memory::default(); MAX_ROBOTS],
            pass: None,
            map: None,
            map_passer: None,
            frames: 0,
            view: None,
            restart_taker: None,
        }
    }

    /// Plays on a different field from now on (a new `GeometryFrame`).
    pub fn set_field(&mut self, field: Field) {
        if field != self.field {
            self.field = field;
            self.map = None;
        }
    }

    /// Plays on the venue's field and predicts the ball by its model, each where the
    /// geometry gives one that makes sense: else the field stays, and the ball model is
    /// the one our side assumes (`[field.ball]`).
    pub fn set_geometry(&mut self, geometry: &GeometryFrame) {
        let mut size = geometry.field;
        let lengths = [
            size.field_length,
            size.field_width,
            size.goal_width,
            size.defense_area_depth,
            size.defense_area_width,
        ];
        if lengths
            .iter()
            .all(|v| v.is_finite() && *v > 0.0 && *v < 100.0)
        {
            if size.robots_per_team == 0 {
                size.robots_per_team = self.field.size.robots_per_team;
            }
            self.set_field(Field::new(size));
        }
        let venue = geometry
            .ball_model()
            .filter(|model| field::validate_ball_model(model, "geometry.ball_model").is_ok());
        self.ball = BallMotion::new(venue.unwrap_or(&self.assumed_ball));
    }

    /// How the strategy predicts the ball.
    pub fn ball(&self) -> &BallMotion {
        &self.ball
    }

    /// The field played on.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// The settings.
    pub fn config(&self) -> &StrategyConfig {
        &self.config
    }

    /// Our robots' model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The roles of the last frame.
    pub fn assignment(&self) -> &Assignment {
        &self.assignment
    }

    /// The game state of the last frame.
    pub fn referee_view(&self) -> Option<RefereeView> {
        self.view
    }

    /// The pass being played, if any.
    pub fn pass(&self) -> Option<PassPlan> {
        self.pass
    }

    /// The robots and tasks of one frame: fills `tasks` (all but its header) from
    /// `world`, the newest `referee` frame and our robots' current `feedback`, if any.
    pub fn tick(
        &mut self,
        world: &WorldFrame,
        referee: Option<&RefereeFrame>,
        feedback: Option<&RobotFeedbackFrame>,
        tasks: &mut TaskFrame,
    ) {
        self.frames += 1;
        tasks.robots = [RobotTask::default(); MAX_ROBOTS];
        let scene = Scene::from_world(&self.field, world).with_feedback(feedback);
        let color = TeamColor::from_repr(world.our_color);
        let ball = scene.ball.map(|b| b.position);
        let mut view = self.game.update(
            &self.field,
            referee,
            color.unwrap_or_default(),
            ball,
            scene.time_s,
        );
        if color.is_none() {
            view.game = Game::Halt;
        }
        self.view = Some(view);
        let config = self.config.clone();
        let field = self.field.clone();
        let model = self.model.clone();
        let ball = self.ball;
        let s = Situation {
            out_of_play: view.game.out_of_play(),
            ..Situation::new(&field, &model, &config, &ball, &scene)
        };
        self.assignment = roles::assign(&s, view.goalkeeper, view.max_robots, &self.assignment);
        self.update_restart_taker(&s, view.game);
        self.update_memory(&s);
        self.update_pass(&s);
        let refresh = self.map.is_none() || self.frames.is_multiple_of(PASS_MAP_EVERY_FRAMES);
        if refresh && view.game.may_play_ball() {
            let receivers = self.receivers(&s);
            let passer = self.ball_player(&s).unwrap_or(MAX_ROBOTS);
            self.map = Some(pass::pass_map(
                &s,
                passer,
                &receivers,
                &config.attacker_pass,
            ));
            self.map_passer = Some(passer);
        }
        for robot in &scene.ours {
            let id = robot.id;
            let slot = self.assignment.slots[id];
            let action = match slot {
                None => rules::bench(&s, self.assignment.benched.iter().position(|&b| b == id)),
                Some(slot) => {
                    let taking = restart_taken_by_us(view.game) && self.restart_taker == Some(id);
                    let s = Situation {
                        one_touch: taking,
                        ..s
                    };
                    let play = self.play(&s, robot, slot, view.game);
                    rules::obey(&s, &view, robot, slot, play, &self.assignment)
                }
            };
            let mut task = action.task;
            task.role = slot.map_or(Role::None, |s| s.role) as u32;
            if let Some(out) = tasks.robots.get_mut(id) {
                *out = task;
            }
        }
        tasks.heuristic_map = heuristic::heuristic_map(&s, &view.game);
    }

    /// Our attacker takes our restarts; once the ball is in play it stays the taker
    /// until another robot comes to the ball.
    fn update_restart_taker(&mut self, s: &Situation, game: Game) {
        let attacker = self.assignment.robot_in(Slot {
            role: Role::Attacker,
            index: 0,
        });
        let reach = s.hull() + f64::from(s.field.size.ball_radius) + TOUCH_MARGIN_M;
        let touched_by_another = |taker: usize| {
            s.scene.ball.is_none_or(|ball| {
                s.scene
                    .ours
                    .iter()
                    .filter(|r| r.id != taker)
                    .chain(&s.scene.theirs)
                    .any(|r| (r.position - ball.position).norm() < reach)
            })
        };
        self.restart_taker = match game {
            _ if restart_taken_by_us(game) => attacker,
            Game::Play => self
                .restart_taker
                .filter(|&taker| !touched_by_another(taker)),
            _ => None,
        };
    }

    /// True when `id` may not touch the ball now: it took the restart and nobody else
    /// has touched the ball since, or we take a restart and it is not the taker.
    fn barred_from_ball(&self, id: usize, game: Game) -> bool {
        let taker = self.restart_taker == Some(id);
        (game == Game::Play && taker) || (restart_taken_by_us(game) && !taker)
    }

    /// Robots that may receive a pass: every fielded robot but the goalkeeper.
    fn receivers(&self, s: &Situation) -> Vec<RobotView> {
        s.scene
            .ours
            .iter()
            .filter(|r| {
                matches!(
                    self.assignment.role(r.id),
                    Role::Attacker | Role::MidFielder | Role::Defender
                )
            })
            .copied()
            .collect()
    }

    /// Our robot on the ball: the one holding it, else the attacker.
    fn ball_player(&self, s: &Situation) -> Option<usize> {
        s.scene
            .ours
            .iter()
            .find(|r| s.has_ball(r))
            .map(|r| r.id)
            .or_else(|| {
                self.assignment.robot_in(Slot {
                    role: Role::Attacker,
                    index: 0,
                })
            })
    }

    fn update_memory(&mut self, s: &Situation) {
        for id in 0..MAX_ROBOTS {
            let Some(robot) = s.scene.our(id) else {
                self.memory[id] = Memory::default();
                continue;
            };
            let memory = &mut self.memory[id];
            if s.has_ball(robot) {
                memory.possession_from.get_or_insert(robot.position);
            } else {
                memory.possession_from = None;
            }
            let near = s
                .scene
                .ball
                .is_some_and(|b| (b.position - robot.position).norm() < ENGAGE_DISTANCE_M);
            if !near {
                memory.intent = None;
                memory.post_seed = self.rng.random();
            }
        }
    }

    fn update_pass(&mut self, s: &Situation) {
        let Some(mut plan) = self.pass else {
            return;
        };
        let Some(ball) = s.scene.ball else {
            self.pass = None;
            return;
        };
        let now = s.scene.time_s;
        let receiver = s.scene.our(plan.choice.receiver);
        let passer = s.scene.our(plan.passer);
        let over = match (receiver, plan.kicked_s) {
            (None, _) => true,
            (Some(r), _) if s.has_ball(r) => true,
            (_, Some(kicked)) => {
                now - kicked > PASS_TIMEOUT_S
                    || ball.velocity.norm() < 0.2
                    || s.scene.theirs.iter().any(|o| s.has_ball(o))
            }
            (_, None) => {
                let kicked = passer.is_some_and(|p| {
                    !s.has_ball(p)
                        && ball.velocity.norm() > 0.8
                        && ball.velocity.dot(&(plan.choice.point - ball.position)) > 0.0
                        && (ball.position - p.position).norm() < 1.0
                });
                if kicked {
                    plan.kicked_s = Some(now);
                }
                let lost = passer
                    .is_none_or(|p| (ball.position - p.position).norm() > ENGAGE_DISTANCE_M + 0.2);
                lost && !kicked
            }
        };
        self.pass = if over { None } else { Some(plan) };
        if self.pass.is_none() {
            for memory in &mut self.memory {
                if matches!(memory.intent, Some(Intent::Pass(_))) {
                    memory.intent = None;
                }
            }
        }
    }

    /// What `robot` in `slot` does in normal play (the rules shape it afterwards).
    fn play(&mut self, s: &Situation, robot: &RobotView, slot: Slot, game: Game) -> Action {
        let ball_player = self.ball_player(s);
        let receiving = self
            .pass
            .filter(|p| p.choice.receiver == robot.id && !s.has_ball(robot))
            .map(|p| p.choice.point);
        let direct = !matches!(game, Game::FreeKick { direct: false, .. });
        // The passer leaves a pass in flight to its receiver.
        let passed = self
            .pass
            .is_some_and(|p| p.passer == robot.id && p.kicked_s.is_some() && !s.has_ball(robot));
        if slot.role == Role::Attacker
            && matches!(
                game,
                Game::Penalty {
                    ours: true,
                    prepare: false
                }
            )
            && let Some(ball) = s.scene.ball
        {
            // A penalty is a shot.
            let mut post = Pcg64Mcg::seed_from_u64(self.memory[robot.id].post_seed);
            let aim = s.aim(ball.position, robot.id, &mut post);
            return skills::shoot_to_goal(s, robot, &aim).role(slot.role);
        }
        let action = match slot.role {
            Role::GoalKeeper => self.goalkeeper(s, robot, game),
            Role::Defender if self.barred_from_ball(robot.id, game) => {
                skills::delta_defense(s, robot, slot.index)
            }
            Role::Defender => self.defender(s, robot, slot.index),
            Role::Attacker | Role::MidFielder => {
                if self.barred_from_ball(robot.id, game) {
                    // Get open, clear of the ball.
                    let anchor = self.open_point(s, robot, slot.index, self.count(slot.role));
                    let heading = s
                        .scene
                        .ball
                        .map_or(robot.heading, |b| angle_of(b.position - anchor));
                    Action::move_to(anchor, heading, s.max_speed()).skill(Skill::MoveTo)
                } else if let Some(point) = receiving {
                    skills::receive_pass(s, robot, point)
                } else if !passed
                    && (slot.role == Role::Attacker && ball_player == Some(robot.id)
                        || s.has_ball(robot)
                        || (slot.role == Role::MidFielder
                            && self.closest_to_ball(s, robot.id, game)))
                {
                    if s.scene.ball.is_some_and(|b| b.position.x < 0.0) && pressed(s) {
                        // Pressed in our half: play it forward at once, as a defender.
                        self.clear_or_pass(s, robot, slot.role)
                    } else {
                        self.on_ball(s, robot, slot.role, direct)
                    }
                } else if slot.role == Role::Attacker {
                    // The ball is a teammate's: get open near the ball's goal side.
                    let anchor = self.open_point(s, robot, 0, 1);
                    skills::receive_pass(s, robot, anchor)
                } else {
                    let count = self.count(Role::MidFielder);
                    let anchor = self.open_point(s, robot, slot.index, count);
                    skills::receive_pass(s, robot, anchor)
                }
            }
            Role::None => Action::stand(robot.position, robot.heading),
        };
        if self.barred_from_ball(robot.id, game) {
            // Around the ball, not through it: a robot that may not touch the ball must
            // not bump it on its way either.
            let clearance = f64::from(action.task.ball_avoid_distance).max(BARRED_BALL_CLEARANCE_M);
            action
                .no_kick()
                .dribbler(false)
                .avoid_ball(clearance)
                .role(slot.role)
        } else {
            action.role(slot.role)
        }
    }

    fn count(&self, role: Role) -> usize {
        self.assignment
            .slots
            .iter()
            .filter(|s| s.is_some_and(|s| s.role == role))
            .count()
    }

    /// True when `id` is our robot closest to a loose ball, clearly.
    fn closest_to_ball(&self, s: &Situation, id: usize, game: Game) -> bool {
        let Some(ball) = s.scene.ball else {
            return false;
        };
        let Some(me) = s.scene.our(id) else {
            return false;
        };
        let mine = (me.position - ball.position).norm();
        mine < 1.0
            && s.scene
                .ours
                .iter()
                .filter(|r| {
                    r.id != id
                        && self.assignment.role(r.id) != Role::GoalKeeper
                        && !self.barred_from_ball(r.id, game)
                })
                .all(|r| (r.position - ball.position).norm() > mine + 0.3)
    }

    /// The best pass-map point near a midfield anchor.
    fn open_point(
        &self,
        s: &Situation,
        robot: &RobotView,
        index: usize,
        count: usize,
    ) -> Point2<f64> {
        let anchor = roles::midfield_anchor(s, index, count.max(1));
        let anchor = rules::legal_place(s, anchor, false);
        let Some(map) = &self.map else {
            return anchor;
        };
        let _ = robot;
        map.best_near(anchor, 0.8)
            .filter(|&(_, v)| v > 0.0)
            .map_or(anchor, |(p, _)| p)
    }

    /// The attacker's (or a midfielder's) play with the ball: shoot when the goal is
    /// open enough and near, else pass when a pass is likely to arrive, else dribble to
    /// open a shot, and when the dribbling limit is reached shoot or pass anyway.
    fn on_ball(
        &mut self,
        s: &Situation,
        robot: &RobotView,
        role: Role,
        shots_allowed: bool,
    ) -> Action {
        let Some(ball) = s.scene.ball else {
            return Action::stand(robot.position, robot.heading);
        };
        let id = robot.id;
        let mut post = Pcg64Mcg::seed_from_u64(self.memory[id].post_seed);
        let aim = s.aim(ball.position, id, &mut post);
        let goal = s.field.goal_center(Side::Positive);
        let goal_distance = (goal - ball.position).norm();
        let shot_ok = shots_allowed
            && aim.open
            && aim.open_rad >= s.config.min_shot_angle_deg.to_radians()
            && goal_distance <= s.config.max_shot_distance_m;
        let has = s.has_ball(robot);
        let near = (ball.position - robot.position).norm() < ENGAGE_DISTANCE_M;
        let dribbled = self.memory[id]
            .possession_from
            .map_or(0.0, |from| (robot.position - from).norm());
        let weights = if role == Role::Attacker {
            &s.config.attacker_pass
        } else {
            &s.config.defender_pass
        };
        // The frame's map serves when it was made for this passer with these weights.
        let cached = (self.map_passer == Some(id) && role == Role::Attacker)
            .then(|| self.map.as_ref().and_then(|m| m.best))
            .flatten();
        let pass_choice = || -> Option<PassChoice> {
            if cached.is_some() {
                return cached;
            }
            let receivers = self.receivers(s);
            let map = pass::pass_map(s, id, &receivers, weights);
            map.best
        };
        let mut intent = self.memory[id].intent.filter(|_| near);
        if intent == Some(Intent::Shoot) && has && !aim.open {
            // The gap closed while lining up: think again rather than shoot at a robot.
            intent = None;
        }
        if let Some(Intent::Dribble(point)) = intent
            && (shot_ok
                || dribbled > s.config.max_dribble_distance_m * 0.6
                || (ball.position - point).norm() < 0.1)
        {
            intent = None;
        }
        let intent = match intent {
            Some(intent) => intent,
            None => {
                let can_dribble = has && dribbled < s.config.max_dribble_distance_m * 0.6;
                let decided = if shot_ok {
                    Intent::Shoot
                } else if can_dribble
                    && shots_allowed
                    && goal_distance < s.config.max_shot_distance_m
                {
                    // Near enough to score: carry the ball sideways, the defense lags.
                    Intent::Dribble(self.dribble_point(s, robot))
                } else if let Some(pass) =
                    pass_choice().filter(|p| p.value >= s.config.min_pass_score)
                {
                    Intent::Pass(pass)
                } else if can_dribble {
                    Intent::Dribble(self.dribble_point(s, robot))
                } else if shots_allowed
                    && aim.open
                    && goal_distance <= s.config.max_shot_distance_m * 1.3
                {
                    Intent::Shoot
                } else if let Some(pass) = pass_choice().filter(|p| p.value > 0.0) {
                    Intent::Pass(pass)
                } else {
                    Intent::Shoot
                };
                if near {
                    self.memory[id].intent = Some(decided);
                }
                decided
            }
        };
        if !matches!(intent, Intent::Pass(_))
            && self
                .pass
                .is_some_and(|p| p.passer == id && p.kicked_s.is_none())
        {
            // The passer changed its mind: nobody waits for that pass.
            self.pass = None;
        }
        match intent {
            Intent::Shoot => skills::shoot_to_goal(s, robot, &aim),
            Intent::Pass(choice) => {
                if near && self.pass.is_none_or(|p| p.kicked_s.is_none()) {
                    self.pass = Some(PassPlan {
                        choice,
                        passer: id,
                        kicked_s: None,
                    });
                }
                skills::pass_to(s, robot, choice.point, choice.kind)
            }
            Intent::Dribble(point) => skills::dribble_to_position(s, robot, point),
        }
    }

    /// Where dribbling opens the widest shot: a few points half a metre away.
    fn dribble_point(&mut self, s: &Situation, robot: &RobotView) -> Point2<f64> {
        let from = s.scene.ball.map_or(robot.position, |b| b.position);
        let toward = angle_of(s.field.goal_center(Side::Positive) - from);
        let mut best = (from, -1.0);
        for offset_deg in [0.0f64, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0] {
            let point = from + unit(toward + offset_deg.to_radians()) * 0.4;
            let point = rules::legal_place(s, point, false);
            let aim = s.aim(point, robot.id, &mut self.rng);
            let value = if aim.open { aim.open_rad } else { 0.0 };
            if value > best.1 {
                best = (point, value);
            }
        }
        best.0
    }

    fn defender(&mut self, s: &Situation, robot: &RobotView, index: usize) -> Action {
        let Some(ball) = s.scene.ball else {
            return skills::delta_defense(s, robot, index);
        };
        let own_area = s
            .field
            .in_defense_area(Side::Negative, ball.position, s.hull() + 0.05);
        if s.has_ball(robot) {
            return self.clear_or_pass(s, robot, Role::Defender);
        }
        let place = skills::delta_positions(s)[index.min(1)];
        let loose = !s.scene.ours.iter().any(|r| s.has_ball(r))
            && !s.scene.theirs.iter().any(|r| s.has_ball(r));
        let nearest_defender = s
            .scene
            .ours
            .iter()
            .filter(|r| self.assignment.role(r.id) == Role::Defender)
            .min_by(|a, b| {
                (a.position - ball.position)
                    .norm()
                    .total_cmp(&(b.position - ball.position).norm())
            })
            .map(|r| r.id);
        if !own_area
            && loose
            && (ball.position - place).norm() < s.config.tackle_radius_m
            && nearest_defender == Some(robot.id)
        {
            let away = (ball.position - s.field.goal_center(Side::Negative))
                .try_normalize(1e-9)
                .unwrap_or(nalgebra::Vector2::new(1.0, 0.0));
            return skills::tackle_ball(s, robot, ball.position + away * 3.0);
        }
        skills::delta_defense(s, robot, index)
    }

    /// The defender's or goalkeeper's play with the ball: a safe pass forward, else a
    /// chip away from our goal.
    fn clear_or_pass(&mut self, s: &Situation, robot: &RobotView, role: Role) -> Action {
        let from = s.scene.ball.map_or(robot.position, |b| b.position);
        let away = (from - s.field.goal_center(Side::Negative))
            .try_normalize(1e-9)
            .unwrap_or(nalgebra::Vector2::new(1.0, 0.0));
        let near = (from - robot.position).norm() < ENGAGE_DISTANCE_M;
        let pressed = pressed(s);
        // Decided once while on the ball; pressed, it clears.
        let kept = match self.memory[robot.id].intent {
            _ if pressed => Some(None),
            Some(Intent::Pass(choice)) if near => Some(Some(choice)),
            Some(Intent::Shoot) if near => Some(None),
            _ => None,
        };
        let best = kept.unwrap_or_else(|| {
            let receivers = self.receivers(s);
            pass::pass_map(s, robot.id, &receivers, &s.config.defender_pass).best
        });
        let forward = |p: &PassChoice| {
            (p.point - from)
                .try_normalize(1e-9)
                .is_some_and(|d| d.dot(&away) > 0.5)
        };
        let choice = best.filter(|p| p.value >= s.config.min_pass_score * 0.5 && forward(p));
        if near {
            // A clearance is remembered as Shoot: away, not at a teammate.
            self.memory[robot.id].intent = Some(choice.map_or(Intent::Shoot, Intent::Pass));
        }
        match choice {
            Some(choice) => {
                if near && self.pass.is_none_or(|p| p.kicked_s.is_none()) {
                    self.pass = Some(PassPlan {
                        choice,
                        passer: robot.id,
                        kicked_s: None,
                    });
                }
                skills::pass_to(s, robot, choice.point, choice.kind)
            }
            None => {
                // Clear: chip up the field, toward their goal, where it stays in play.
                let upfield = (s.field.goal_center(Side::Positive) - from)
                    .try_normalize(1e-9)
                    .unwrap_or(away);
                let target = from + upfield * 3.0;
                let _ = role;
                skills::clear_to(s, robot, target)
            }
        }
    }

    fn goalkeeper(&mut self, s: &Situation, robot: &RobotView, game: Game) -> Action {
        // Where the rules keep robots from the ball, the keeper's place respects it.
        let clearance = if game.keep_away() {
            s.config.stop_ball_distance_m.max(0.5)
        } else {
            0.0
        };
        let Some(ball) = s.scene.ball else {
            return skills::defend_goal(s, robot, clearance);
        };
        let in_area = s
            .field
            .in_defense_area(Side::Negative, ball.position, -KEEPER_CLEAR_DEPTH_M);
        if (in_area && ball.velocity.norm() < 1.0) || s.has_ball(robot) {
            return self
                .clear_or_pass(s, robot, Role::GoalKeeper)
                .may_enter_own_defense_area();
        }
        skills::defend_goal(s, robot, clearance)
    }
}
