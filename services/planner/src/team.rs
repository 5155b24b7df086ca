//! The whole team's planning for one frame: each robot's task becomes obstacles, an
//! ERRT plan and a drive command; the paths (and one tree) go to viewers. With
//! `robot_obstacles = "predicted"` (the default) other robots are obstacles where they
//! will be: opponents straight on, teammates along the paths they were given the frame
//! before (so each robot is still planned on its own, in any order, with the same
//! result); a robot that cannot get through in time at full speed tries slower.

use std::sync::Arc;
use std::time::Instant;

use field::Field;
use ipc_types::{
    CommandFrame, DebugFrame, DriveMode, KickMode, MAX_PATH_POINTS, MAX_ROBOTS, MAX_TREE_EDGES,
    RobotCommand, RobotState, RobotTask, TaskFrame, WorldFrame, task_flags,
};
use nalgebra::Point2;
use robot_model::RobotModel;
use serde::{Deserialize, Serialize};

use crate::control::{ControllerGains, MotionController, RobotPose};
use crate::errt::{Errt, ErrtConfig, Plan, Sampler, plan_rng};
use crate::obstacles::{ApproachGate, Obstacles, OurMotion, Shape};
use crate::prediction::{
    MovingObstacle, SpeedProfile, Trajectory, path_from, project_onto_path, sample_path,
};

/// Clearance from their defense area beyond the rules' distance while the ball is out of
/// play ([`task_flags::KEEP_OFF_THEIR_DEFENSE_AREA`]), for the robot's tracking error, m.
const OUT_OF_PLAY_AREA_MARGIN_M: f64 = 0.02;

/// How other robots become obstacles (`planner.robot_obstacles`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotObstacles {
    /// Circles where they stand, grown by their speed times `speed_inflation_s` (the
    /// paper's ERRT).
    Inflated,
    /// Circles where they will be when the robot gets there (`[planner.prediction]`):
    /// the default.
    #[default]
    Predicted,
}

/// How other robots are predicted with `robot_obstacles = "predicted"` (the
/// `[planner.prediction]` section).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictionConfig {
    /// How far ahead other robots are predicted, s: opponents drive straight on at their
    /// velocity this long and are no obstacle after it (a later frame sees them again),
    /// teammates' paths are followed this far (one that stops at its end within it
    /// stays there).
    pub horizon_s: f64,
    /// A robot predicted at constant velocity grows by this per second ahead, m/s: the
    /// farther the prediction looks, the less sure it is (a teammate along its path
    /// does not grow).
    pub growth_m_per_s: f64,
    /// Whether a teammate is predicted along its path of the frame before (else at
    /// constant velocity, as an opponent).
    pub teammate_paths: bool,
    /// A teammate farther than this from its path of the frame before is predicted at
    /// constant velocity instead, m.
    pub path_deviation_m: f64,
    /// A robot slower than this (and no teammate on its way along a path) is taken to
    /// stand, a circle where it is as with `"inflated"`, m/s: tracking noise is no
    /// motion to predict.
    pub still_speed_m_s: f64,
    /// Shares of the task's top speed tried in turn (with `retry_iterations` each)
    /// when no path at full speed gets through in time: the robot slows down to let
    /// a robot pass.
    pub slowdown_factors: Vec<f64>,
}

impl Default for PredictionConfig {
    fn default() -> Self {
        Self {
            horizon_s: 1.0,
            growth_m_per_s: 0.1,
            teammate_paths: true,
            path_deviation_m: 0.2,
            still_speed_m_s: 0.3,
            slowdown_factors: vec![0.5],
        }
    }
}

/// The planner's settings (the `[planner]` section of the match configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// The ERRT's parameters.
    pub errt: ErrtConfig,
    /// The motion controller's gains and limits.
    pub control: ControllerGains,
    /// Clearance kept from other robots beyond touching, m.
    pub robot_margin_m: f64,
    /// Other robots grow by their speed times this, s (a fast robot needs more room;
    /// with `robot_obstacles = "predicted"` only those taken to stand).
    pub speed_inflation_s: f64,
    /// Radius of the angle-of-approach circle, m (about half a robot's radius).
    pub approach_radius_m: f64,
    /// Opening of the angle-of-approach circle, degrees (the paper's 20).
    pub approach_opening_deg: f64,
    /// The robot whose search tree goes to the debug frame, if any.
    pub debug_tree_robot: Option<u32>,
    /// Keeps following the last frame's path while it stays free and leads to the same
    /// goal, instead of growing a new tree (beyond the paper: most frames then cost a
    /// few segment checks).
    pub reuse_path: bool,
    /// Extensions tried for a target the last frame's plan did not reach (beyond the
    /// paper): a goal boxed in by robots costs this each frame instead of the full
    /// `errt.max_iterations`, while the robot follows the best partial path.
    pub retry_iterations: usize,
    /// How other robots become obstacles: `"predicted"` (where they will be, after
    /// `prediction`; the default) or `"inflated"` (the paper's circles where they
    /// stand, for its ERRT as it was).
    pub robot_obstacles: RobotObstacles,
    /// The prediction of other robots' motion, for `robot_obstacles = "predicted"`.
    pub prediction: PredictionConfig,
}

impl stack::StageConfig for PlannerConfig {
    const SECTION: &'static str = "planner";

    fn validate(&self) -> anyhow::Result<()> {
        PlannerConfig::validate(self).map_err(anyhow::Error::msg)
    }
}

impl PlannerConfig {
    /// Checks values that parse but make no sense; the error names the key and its
    /// value. Probabilities lie in 0..=1, lengths, gains and limits are finite and not
    /// negative (sizes and limits that must move something positive), and a search
    /// tries at least one extension.
    pub fn validate(&self) -> Result<(), String> {
        let (errt, control) = (&self.errt, &self.control);
        let check = |key: &str, value: f64, range: std::ops::RangeInclusive<f64>| {
            if value.is_finite() && range.contains(&value) {
                Ok(())
            } else {
                Err(format!(
                    "planner.{key} = {value} is outside {}..={}",
                    range.start(),
                    range.end()
                ))
            }
        };
        let positive = |key: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(format!("planner.{key} = {value} must be a positive number"))
            }
        };
        check("errt.goal_probability", errt.goal_probability, 0.0..=1.0)?;
        check("errt.cache_probability", errt.cache_probability, 0.0..=1.0)?;
        if errt.goal_probability + errt.cache_probability > 1.0 {
            return Err(format!(
                "planner.errt.goal_probability + planner.errt.cache_probability = {} is more \
                 than 1: they are shares of one draw",
                errt.goal_probability + errt.cache_probability
            ));
        }
        positive("errt.step_m", errt.step_m)?;
        positive("errt.goal_tolerance_m", errt.goal_tolerance_m)?;
        for (key, iterations) in [
            ("errt.max_iterations", errt.max_iterations),
            ("retry_iterations", self.retry_iterations),
        ] {
            if iterations == 0 {
                return Err(format!("planner.{key} = 0: a search needs one extension"));
            }
        }
        for (key, pid) in [
            ("control.translation", &control.translation),
            ("control.rotation", &control.rotation),
        ] {
            for (gain, value) in [("kp", pid.kp), ("ki", pid.ki), ("kd", pid.kd)] {
                check(&format!("{key}.{gain}"), value, 0.0..=1_000.0)?;
            }
        }
        positive("control.max_acceleration", control.max_acceleration)?;
        positive("control.braking", control.braking)?;
        check(
            "control.crash_closing_speed",
            control.crash_closing_speed,
            0.0..=10.0,
        )?;
        positive(
            "control.max_angular_acceleration",
            control.max_angular_acceleration,
        )?;
        check("robot_margin_m", self.robot_margin_m, 0.0..=1.0)?;
        check("speed_inflation_s", self.speed_inflation_s, 0.0..=2.0)?;
        check("approach_radius_m", self.approach_radius_m, 0.0..=1.0)?;
        check(
            "approach_opening_deg",
            self.approach_opening_deg,
            0.0..=180.0,
        )?;
        let prediction = &self.prediction;
        check("prediction.horizon_s", prediction.horizon_s, 0.0..=5.0)?;
        check(
            "prediction.growth_m_per_s",
            prediction.growth_m_per_s,
            0.0..=2.0,
        )?;
        check(
            "prediction.path_deviation_m",
            prediction.path_deviation_m,
            0.0..=2.0,
        )?;
        check(
            "prediction.still_speed_m_s",
            prediction.still_speed_m_s,
            0.0..=10.0,
        )?;
        for &factor in &prediction.slowdown_factors {
            if !(factor.is_finite() && factor > 0.0 && factor <= 1.0) {
                return Err(format!(
                    "planner.prediction.slowdown_factors holds {factor}: each is a share of \
                     the top speed, above 0 and at most 1"
                ));
            }
        }
        Ok(())
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            errt: ErrtConfig::default(),
            control: ControllerGains::default(),
            robot_margin_m: 0.02,
            speed_inflation_s: 0.1,
            approach_radius_m: 0.045,
            approach_opening_deg: 20.0,
            debug_tree_robot: None,
            reuse_path: true,
            retry_iterations: 500,
            robot_obstacles: RobotObstacles::default(),
            prediction: PredictionConfig::default(),
        }
    }
}

/// What planning one robot took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotPlanStats {
    /// Our robot id.
    pub id: u32,
    /// The plan.
    pub plan: Plan,
    /// The top speed it was commanded along the plan, m/s: the task's, or less when
    /// it slows down to let a robot pass.
    pub max_speed_m_s: f64,
    /// Time spent planning and controlling it, ns.
    pub time_ns: u64,
}

/// One robot's planner state, kept between frames.
struct RobotPlanner {
    errt: Errt,
    controller: MotionController,
    /// The last path that reached its goal.
    last: Option<Vec<Point2<f64>>>,
    /// The target the last plan did not reach.
    missed: Option<[f32; 2]>,
    /// The path commanded in the last frame and the speed it was driven at: where
    /// teammates predict this robot.
    driven: Option<Driven>,
}

/// A path a robot was commanded along.
struct Driven {
    path: Vec<Point2<f64>>,
    /// Its task's top speed, m/s.
    max_speed: f64,
}

impl RobotPlanner {
    /// The last path again, from `start` to `goal`, if it still leads there freely:
    /// from the robot straight to the farthest of its waypoints in sight, then on.
    fn reuse(&self, start: Point2<f64>, goal: Point2<f64>, obstacles: &Obstacles) -> Option<Plan> {
        let last = self.last.as_ref()?;
        if (*last.last()? - goal).norm() > 0.01 {
            return None;
        }
        // Length of the last path from each waypoint on.
        let mut rest = vec![0.0; last.len()];
        for k in (0..last.len() - 1).rev() {
            rest[k] = rest[k + 1] + (last[k + 1] - last[k]).norm();
        }
        let now = obstacles.motion.now();
        let (from, mut arrival) = (1..last.len()).rev().find_map(|k| {
            let remaining_m = (last[k] - start).norm() + rest[k];
            Some((k, obstacles.pass(start, last[k], now, remaining_m)?))
        })?;
        for (k, w) in last[from..].windows(2).enumerate() {
            arrival = obstacles.pass(w[0], w[1], arrival, rest[from + k])?;
        }
        let mut path = vec![start];
        path.extend_from_slice(&last[from..]);
        Some(Plan {
            path,
            reached: true,
            tree_nodes: 0,
            iterations: 0,
        })
    }
}

/// Plans for every robot of our team.
pub struct TeamPlanner {
    config: PlannerConfig,
    /// `config.errt` with `retry_iterations`.
    retry: ErrtConfig,
    field: Field,
    model: RobotModel,
    robots: Vec<RobotPlanner>,
}

fn point(xy: [f32; 2]) -> Point2<f64> {
    Point2::new(f64::from(xy[0]), f64::from(xy[1]))
}

fn pose(state: &RobotState) -> RobotPose {
    RobotPose {
        position: point(state.position),
        heading: f64::from(state.heading),
        velocity: point(state.velocity).coords,
        angular_velocity: f64::from(state.angular_velocity),
    }
}

impl TeamPlanner {
    /// A planner for our robots (`model`) on `field`.
    pub fn new(config: PlannerConfig, field: Field, model: RobotModel) -> Self {
        let robots = (0..MAX_ROBOTS)
            .map(|_| RobotPlanner {
                errt: Errt::new(),
                controller: MotionController::new(config.control.clone(), model.clone()),
                last: None,
                missed: None,
                driven: None,
            })
            .collect();
        let retry = ErrtConfig {
            max_iterations: config.retry_iterations.min(config.errt.max_iterations),
            ..config.errt.clone()
        };
        Self {
            retry,
            config,
            field,
            model,
            robots,
        }
    }

    /// The obstacles robot `id` must avoid for `task` in `world` (our frame).
    pub fn obstacles(&self, world: &WorldFrame, id: usize, task: &RobotTask) -> Obstacles {
        let predicted = self.predict(world);
        self.obstacles_among(world, id, task, &predicted)
    }

    /// Where every other robot will be, with `robot_obstacles = "predicted"`: ours by
    /// id, then theirs; `None` for a robot that stands still (a plain circle) and for
    /// all with `"inflated"`.
    fn predict(&self, world: &WorldFrame) -> Vec<Option<MovingObstacle>> {
        if self.config.robot_obstacles != RobotObstacles::Predicted {
            return Vec::new();
        }
        let prediction = &self.config.prediction;
        let radius = 2.0 * self.model.hull_radius + self.config.robot_margin_m;
        let ours = world.ours.iter().zip(&self.robots).map(|(state, robot)| {
            let driven = robot.driven.as_ref().filter(|_| prediction.teammate_paths);
            (state, driven)
        });
        let theirs = world.theirs.iter().map(|state| (state, None));
        ours.chain(theirs)
            .map(|(state, driven)| {
                if state.valid == 0 {
                    return None;
                }
                let position = point(state.position);
                let velocity = point(state.velocity).coords;
                let along_path = driven.and_then(|driven| {
                    let (done, off) = project_onto_path(&driven.path, position)?;
                    if off > prediction.path_deviation_m {
                        return None;
                    }
                    let mut rest = path_from(&driven.path, done);
                    rest[0] = position;
                    let profile = self.profile(driven.max_speed);
                    Some(sample_path(&rest, velocity, &profile, prediction.horizon_s))
                });
                let (trajectory, stays) = match along_path {
                    Some((samples, stops)) if samples.iter().any(|&p| p != position) => {
                        (Trajectory::Sampled(Arc::from(samples)), stops)
                    }
                    Some(_) => return None,
                    None if velocity.norm() < prediction.still_speed_m_s => return None,
                    None => (
                        Trajectory::Linear {
                            start: position,
                            velocity,
                            horizon_s: prediction.horizon_s,
                        },
                        false,
                    ),
                };
                let growth = match trajectory {
                    Trajectory::Linear { .. } => prediction.growth_m_per_s,
                    Trajectory::Sampled(_) => 0.0,
                };
                Some(MovingObstacle::new(trajectory, radius, growth, stays))
            })
            .collect()
    }

    /// How a robot of ours drives at most `max_speed` (m/s): the robot's top speed and
    /// the controller's acceleration and braking.
    fn profile(&self, max_speed: f64) -> SpeedProfile {
        SpeedProfile {
            max_speed: max_speed.min(self.model.limits.max_speed).max(0.0),
            acceleration: self.config.control.max_acceleration,
            deceleration: self.config.control.braking,
        }
    }

    /// [`TeamPlanner::obstacles`] with the other robots' motion `predicted`.
    fn obstacles_among(
        &self,
        world: &WorldFrame,
        id: usize,
        task: &RobotTask,
        predicted: &[Option<MovingObstacle>],
    ) -> Obstacles {
        let hull = self.model.hull_radius;
        let mut shapes = Vec::new();
        let mut moving = Vec::new();
        let others = world
            .ours
            .iter()
            .enumerate()
            .chain(
                world
                    .theirs
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (MAX_ROBOTS + k, s)),
            )
            .filter(|&(other, _)| other != id);
        for (other, state) in others.filter(|(_, state)| state.valid != 0) {
            if let Some(Some(prediction)) = predicted.get(other) {
                moving.push(prediction.clone());
                continue;
            }
            let speed = point(state.velocity).coords.norm();
            shapes.push(Shape::Circle {
                center: point(state.position),
                radius: 2.0 * hull
                    + self.config.robot_margin_m
                    + speed * self.config.speed_inflation_s,
            });
        }
        let avoid = f64::from(task.ball_avoid_distance);
        if avoid > 0.0 && world.ball.valid != 0 {
            let ball = world.ball.position;
            shapes.push(Shape::Circle {
                center: Point2::new(f64::from(ball[0]), f64::from(ball[1])),
                radius: avoid + hull,
            });
        }
        // Our defense area lies at negative x in our frame, theirs at positive x.
        let depth = f64::from(self.field.size.defense_area_depth);
        let half_width = f64::from(self.field.size.defense_area_width) / 2.0;
        let half_length = self.field.half_length();
        let beyond = f64::from(self.field.size.goal_depth) + 0.5;
        for (allowed, sign) in [
            (
                task.flags & task_flags::MAY_ENTER_OWN_DEFENSE_AREA != 0,
                -1.0,
            ),
            (
                task.flags & task_flags::MAY_ENTER_THEIR_DEFENSE_AREA != 0,
                1.0,
            ),
        ] {
            if !allowed {
                let theirs = sign > 0.0;
                let keep_off = theirs && task.flags & task_flags::KEEP_OFF_THEIR_DEFENSE_AREA != 0;
                let grow = if keep_off {
                    hull + Field::OUT_OF_PLAY_AREA_DISTANCE_M + OUT_OF_PLAY_AREA_MARGIN_M
                } else {
                    hull
                };
                let inner = sign * (half_length - depth - grow);
                let outer = sign * (half_length + beyond);
                shapes.push(Shape::Rect {
                    min: Point2::new(inner.min(outer), -half_width - grow),
                    max: Point2::new(inner.max(outer), half_width + grow),
                });
            }
        }
        let (wall_x, wall_y) = self.field.wall_extent();
        let gate = (task.flags & task_flags::APPROACH_ANGLE != 0).then(|| ApproachGate {
            goal: point(task.target_position),
            radius: self.config.approach_radius_m,
            direction: f64::from(task.approach_angle),
            half_opening: self.config.approach_opening_deg.to_radians() / 2.0,
        });
        let state = &world.ours[id];
        Obstacles {
            shapes,
            bounds: Some((
                Point2::new(-wall_x + hull, -wall_y + hull),
                Point2::new(wall_x - hull, wall_y - hull),
            )),
            gate,
            moving,
            motion: OurMotion {
                velocity: point(state.velocity).coords,
                profile: self.profile(f64::from(task.max_speed)),
            },
        }
    }

    /// Plans and commands every robot with a task: fills `commands` and `debug` (all but
    /// their headers) and returns what each plan took. `dt_s` is the control period.
    pub fn plan(
        &mut self,
        world: &WorldFrame,
        tasks: &TaskFrame,
        frame_id: u64,
        dt_s: f64,
        commands: &mut CommandFrame,
        debug: &mut DebugFrame,
    ) -> Vec<RobotPlanStats> {
        let (wall_x, wall_y) = self.field.wall_extent();
        let sampler = Sampler::new(
            Point2::new(-wall_x, -wall_y),
            Point2::new(wall_x, wall_y),
            Some(&tasks.heuristic_map),
        );
        let mut stats = Vec::new();
        // Teammates where last frame's paths take them: each robot plans on its own.
        let predicted = self.predict(world);
        let opponents: Vec<RobotPose> = world
            .theirs
            .iter()
            .filter(|state| state.valid != 0)
            .map(pose)
            .collect();
        for id in 0..MAX_ROBOTS {
            let task = &tasks.robots[id];
            let state = &world.ours[id];
            if task.active == 0 || state.valid == 0 {
                commands.robots[id] = RobotCommand::default();
                self.robots[id].controller.reset();
                self.robots[id].last = None;
                self.robots[id].missed = None;
                self.robots[id].driven = None;
                continue;
            }
            let started = Instant::now();
            let mut obstacles = self.obstacles_among(world, id, task, &predicted);
            let robot = pose(state);
            let start = obstacles.nearest_free(robot.position).unwrap_or_else(|| {
                obstacles.release(robot.position);
                robot.position
            });
            let goal = obstacles
                .nearest_free_to_stop(point(task.target_position))
                .unwrap_or(start);
            let planner = &mut self.robots[id];
            let reused = self
                .config
                .reuse_path
                .then(|| planner.reuse(start, goal, &obstacles))
                .flatten();
            let mut max_speed = f64::from(task.max_speed);
            let mut plan = match reused {
                Some(plan) => plan,
                None => {
                    let mut rng = plan_rng(frame_id, id as u32);
                    let config = if planner.missed == Some(task.target_position) {
                        &self.retry
                    } else {
                        &self.config.errt
                    };
                    planner
                        .errt
                        .plan(config, start, goal, &obstacles, &sampler, &mut rng)
                }
            };
            planner.missed = (!plan.reached).then_some(task.target_position);
            // No way through in time at full speed: slower, to let the others pass (not
            // when no edge left the robot: something meets it whichever way it goes, and
            // slower it gets away less).
            if !plan.reached && obstacles.timed() && plan.tree_nodes > 1 {
                let full = obstacles.motion.profile.max_speed;
                for &factor in &self.config.prediction.slowdown_factors {
                    obstacles.motion.profile.max_speed = full * factor;
                    let mut rng = plan_rng(frame_id, id as u32);
                    let slower =
                        planner
                            .errt
                            .plan(&self.retry, start, goal, &obstacles, &sampler, &mut rng);
                    if slower.reached {
                        plan = slower;
                        max_speed *= factor;
                        break;
                    }
                }
            }
            planner.last = plan.reached.then(|| plan.path.clone());
            if start != robot.position {
                // Escaping an obstacle the robot ended up in: go to the free point first.
                plan.path.insert(0, robot.position);
            }
            planner.driven = Some(Driven {
                path: plan.path.clone(),
                max_speed,
            });
            let velocity = planner.controller.command(
                &robot,
                &plan.path,
                f64::from(task.target_heading),
                max_speed,
                dt_s,
                &opponents,
            );
            commands.robots[id] = drive_command(&self.model, task, velocity);
            write_path(debug, id as u32, &plan.path);
            if self.config.debug_tree_robot == Some(id as u32) {
                write_tree(debug, id as u32, &planner.errt);
            }
            stats.push(RobotPlanStats {
                id: id as u32,
                plan,
                max_speed_m_s: max_speed,
                time_ns: started.elapsed().as_nanos() as u64,
            });
        }
        stats
    }
}

/// The radio command: the body velocity, its wheel speeds, and the task's kick and dribbler.
fn drive_command(
    model: &RobotModel,
    task: &RobotTask,
    velocity: robot_model::BodyVelocity,
) -> RobotCommand {
    let wheels = model.wheel_speeds(velocity);
    let kick = f64::from(task.kick_speed);
    let kick_mode = KickMode::from_repr(task.kick_mode).unwrap_or_default();
    RobotCommand {
        active: 1,
        drive_mode: DriveMode::BodyVelocity as u32,
        velocity: [velocity.forward as f32, velocity.left as f32],
        angular_velocity: velocity.angular as f32,
        wheel_speeds: wheels.map(|w| w as f32),
        kick_speed: if kick_mode == KickMode::Flat {
            kick as f32
        } else {
            0.0
        },
        chip_speed: if kick_mode == KickMode::Chip {
            kick as f32
        } else {
            0.0
        },
        kick_trigger: task.kick_trigger,
        dribbler: task.dribbler,
    }
}

fn write_path(debug: &mut DebugFrame, id: u32, path: &[Point2<f64>]) {
    let Some(slot) = debug.paths.get_mut(debug.path_count as usize) else {
        return;
    };
    slot.robot_id = id;
    slot.point_count = path.len().min(MAX_PATH_POINTS) as u32;
    for (out, p) in slot.points.iter_mut().zip(path) {
        *out = [p.x as f32, p.y as f32];
    }
    debug.path_count += 1;
}

fn write_tree(debug: &mut DebugFrame, id: u32, errt: &Errt) {
    debug.tree_robot_id = id;
    let mut count = 0;
    for ((a, b), out) in errt.tree_edges().zip(debug.tree_edges.iter_mut()) {
        *out = [a.x as f32, a.y as f32, b.x as f32, b.y as f32];
        count += 1;
    }
    debug.tree_edge_count = count.min(MAX_TREE_EDGES) as u32;
}
