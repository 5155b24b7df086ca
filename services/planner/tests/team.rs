//! The team planner on hand-built worlds: a target boxed in by robots costs the full
//! search once and the smaller retry budget after, a robot caught between an opponent
//! and a defense area drives out instead of standing still, and out of play a path keeps
//! the rules' distance from their defense area.

mod common;

use common::{planner, robot};

use bytemuck::Zeroable;
use field::FieldConfig;
use ipc_types::{CommandFrame, DebugFrame, TaskFrame, WorldFrame, task_flags};
use nalgebra::Point2;
use planner::{PlannerConfig, RobotPlanStats, TeamPlanner};
use robot_model::RobotModel;

fn plan_robot_1(
    planner: &mut TeamPlanner,
    world: &WorldFrame,
    target: [f32; 2],
    frame: u64,
) -> (RobotPlanStats, CommandFrame) {
    let mut tasks = TaskFrame::zeroed();
    tasks.robots[1].active = 1;
    tasks.robots[1].target_position = target;
    tasks.robots[1].max_speed = 2.0;
    let (mut commands, mut debug) = (CommandFrame::zeroed(), DebugFrame::zeroed());
    let stats = planner.plan(world, &tasks, frame, 1.0 / 60.0, &mut commands, &mut debug);
    let robot = stats
        .into_iter()
        .find(|s| s.id == 1)
        .expect("robot 1 planned");
    (robot, commands)
}

#[test]
fn a_boxed_in_target_is_retried_with_the_smaller_budget() {
    let config = PlannerConfig::default();
    let (full, retry) = (config.errt.max_iterations, config.retry_iterations);
    let mut planner = planner(config);
    let mut world = WorldFrame::zeroed();
    world.ours[1] = robot(-2.0, 0.0, [0.0, 0.0]);
    // Six opponents 0.25 m around (1, 1): their grown circles close the ring.
    for (k, slot) in world.theirs.iter_mut().take(6).enumerate() {
        let angle = k as f32 * std::f32::consts::TAU / 6.0;
        *slot = robot(
            1.0 + 0.25 * angle.cos(),
            1.0 + 0.25 * angle.sin(),
            [0.0, 0.0],
        );
    }
    let boxed = [1.0, 1.0];
    let (first, _) = plan_robot_1(&mut planner, &world, boxed, 0);
    assert!(!first.plan.reached);
    assert_eq!(first.plan.iterations, full);
    assert!(first.plan.path.len() >= 2, "a partial path toward the ring");
    let (again, _) = plan_robot_1(&mut planner, &world, boxed, 1);
    assert!(!again.plan.reached);
    assert_eq!(again.plan.iterations, retry);
    // A new target gets the full search again, and an open one is reached.
    let (open, _) = plan_robot_1(&mut planner, &world, [1.0, -1.5], 2);
    assert!(open.plan.reached);
    let (boxed_again, _) = plan_robot_1(&mut planner, &world, boxed, 3);
    assert_eq!(boxed_again.plan.iterations, full);
}

#[test]
fn a_robot_caught_between_an_opponent_and_a_defense_area_drives_out() {
    let field = FieldConfig::default().field();
    let hull = RobotModel::default().hull_radius;
    // Where the robot's centre may not go: their defense area, grown by the hull.
    let edge = (field.half_length() - f64::from(field.size.defense_area_depth) - hull) as f32;
    let mut planner = planner(PlannerConfig::default());
    let mut world = WorldFrame::zeroed();
    world.ours[1] = robot(edge - 0.001, 0.1, [0.0, 0.0]);
    world.theirs[0] = robot(edge - 0.15, 0.05, [0.0, 0.0]);
    let mut tasks = TaskFrame::zeroed();
    tasks.robots[1].active = 1;
    let obstacles = planner.obstacles(&world, 1, &tasks.robots[1]);
    let at = nalgebra::Point2::new(f64::from(edge) - 0.001, 0.1);
    assert_eq!(
        obstacles.nearest_free(at),
        None,
        "pushed out of the robot it lands in the area and back: no free point near"
    );
    let (caught, commands) = plan_robot_1(&mut planner, &world, [0.0, 0.0], 0);
    assert!(caught.plan.reached, "{:?}", caught.plan.path);
    let velocity = commands.robots[1].velocity;
    assert!(
        velocity[0].hypot(velocity[1]) > 0.01,
        "the robot stands still"
    );
}

#[test]
fn out_of_play_a_path_keeps_the_rules_distance_from_their_defense_area() {
    let field = FieldConfig::default().field();
    let hull = RobotModel::default().hull_radius;
    let front = field.half_length() - f64::from(field.size.defense_area_depth);
    let mut planner = planner(PlannerConfig::default());
    let mut world = WorldFrame::zeroed();
    // Beside their defense area, bound for the other side of it.
    world.ours[1] = robot(3.6, -1.6, [0.0, 0.0]);
    let mut tasks = TaskFrame::zeroed();
    let task = &mut tasks.robots[1];
    task.active = 1;
    task.target_position = [3.6, 1.6];
    task.max_speed = 2.0;
    task.flags = task_flags::KEEP_OFF_THEIR_DEFENSE_AREA;
    // 0.1 m from the area: legal in play, too close out of play.
    let close = Point2::new(front - hull - 0.1, 0.0);
    let out_of_play = planner.obstacles(&world, 1, task);
    assert!(!out_of_play.point_free(close));
    let in_play = planner.obstacles(&world, 1, &ipc_types::RobotTask { flags: 0, ..*task });
    assert!(in_play.point_free(close));
    let (mut commands, mut debug) = (CommandFrame::zeroed(), DebugFrame::zeroed());
    let stats = planner.plan(&world, &tasks, 0, 1.0 / 60.0, &mut commands, &mut debug);
    let plan = &stats.iter().find(|s| s.id == 1).expect("robot 1").plan;
    assert!(plan.reached, "{:?}", plan.path);
    for leg in plan.path.windows(2) {
        assert!(
            out_of_play.segment_free(leg[0], leg[1]),
            "{:?} comes within 0.2 m of their defense area",
            plan.path
        );
    }
}

#[test]
fn planner_settings_that_make_no_sense_are_refused_with_their_key_named() {
    assert_eq!(PlannerConfig::default().validate(), Ok(()));
    let refused = |change: fn(&mut PlannerConfig), key: &str| {
        let mut config = PlannerConfig::default();
        change(&mut config);
        let error = config.validate().expect_err(key);
        assert!(error.contains(key), "{key}: {error}");
    };
    refused(
        |c| c.control.max_acceleration = -1.0,
        "planner.control.max_acceleration = -1",
    );
    refused(|c| c.errt.step_m = f64::NAN, "planner.errt.step_m = NaN");
    refused(
        |c| c.errt.goal_probability = 3.0,
        "planner.errt.goal_probability = 3",
    );
    refused(
        |c| c.errt.cache_probability = 0.9,
        "planner.errt.goal_probability + planner.errt.cache_probability",
    );
    refused(
        |c| c.errt.max_iterations = 0,
        "planner.errt.max_iterations = 0",
    );
    refused(
        |c| c.control.rotation.kd = f64::INFINITY,
        "planner.control.rotation.kd = inf",
    );
    refused(|c| c.robot_margin_m = -0.1, "planner.robot_margin_m = -0.1");
}
