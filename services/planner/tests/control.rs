//! The planner and its motion controller drive a simulated robot (firmware, physics)
//! to a target pose without overshooting it.

use bytemuck::Zeroable;
use field::FieldConfig;
use ipc_types::{
    CommandFrame, DebugFrame, RadioFrame, RefereeCommand, TaskFrame, TeamColor, WorldFrame,
};
use nalgebra::Point2;
use planner::{PlannerConfig, TeamPlanner};
use rand::SeedableRng;
use robot_model::RobotModel;
use sim::{Setup, SimConfig, Simulation, WorldNoise};

fn drive_to(target: Point2<f64>, heading: f64, obstacle_free: bool) -> (f64, f64, f64) {
    let setup = Setup {
        field: FieldConfig::default().field(),
        robot: RobotModel::default(),
        our_color: TeamColor::Yellow,
        tick_s: 1.0 / 60.0,
        config: SimConfig {
            no_opponent: obstacle_free,
            ..SimConfig::default()
        },
    };
    let field = setup.field.clone();
    let mut simulation = Simulation::new(setup, 0);
    // Past the opening HALT, during which robots do not move.
    while simulation.referee().command() == RefereeCommand::Halt {
        simulation.step(None);
    }
    let mut planner = TeamPlanner::new(PlannerConfig::default(), field, RobotModel::default());
    let mut tasks = TaskFrame::zeroed();
    let task = &mut tasks.robots[1];
    task.active = 1;
    task.target_position = [target.x as f32, target.y as f32];
    task.target_heading = heading as f32;
    task.max_speed = 2.5;
    let exact = WorldNoise {
        position_m: 0.0,
        heading_rad: 0.0,
        velocity_m_s: 0.0,
    };
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let (mut world, mut commands) = (WorldFrame::zeroed(), CommandFrame::zeroed());
    let start = {
        simulation.write_world(&exact, &mut rng, &mut world);
        Point2::new(
            f64::from(world.ours[1].position[0]),
            f64::from(world.ours[1].position[1]),
        )
    };
    let along = (target - start).normalize();
    let mut overshoot: f64 = 0.0;
    for frame in 0..360u64 {
        world = WorldFrame::zeroed();
        simulation.write_world(&exact, &mut rng, &mut world);
        let mut debug = DebugFrame::zeroed();
        planner.plan(&world, &tasks, frame, 1.0 / 60.0, &mut commands, &mut debug);
        let mut radio = RadioFrame::zeroed();
        radio.robots = commands.robots;
        simulation.step(Some(&radio));
        let at = Point2::new(
            f64::from(world.ours[1].position[0]),
            f64::from(world.ours[1].position[1]),
        );
        overshoot = overshoot.max((at - target).dot(&along));
    }
    let last = world.ours[1];
    let error =
        (Point2::new(f64::from(last.position[0]), f64::from(last.position[1])) - target).norm();
    let heading_error = field::wrap_angle(f64::from(last.heading) - heading).abs();
    (error, heading_error, overshoot)
}

#[test]
fn reaches_the_target_pose_without_overshooting() {
    for (target, heading) in [
        (Point2::new(0.0, 1.5), 1.0),
        (Point2::new(-2.5, -1.0), -2.5),
        (Point2::new(1.0, -2.0), 3.0),
    ] {
        let (error, heading_error, overshoot) = drive_to(target, heading, true);
        assert!(error < 0.02, "{target}: ends {error:.3} m away");
        assert!(
            heading_error < 3f64.to_radians(),
            "{target}: heading off by {heading_error:.3}"
        );
        assert!(overshoot < 0.05, "{target}: overshoots by {overshoot:.3} m");
    }
}

#[test]
fn finds_its_way_among_the_other_team() {
    // The basic team stands in its kickoff formation in the other half.
    let (error, _, _) = drive_to(Point2::new(-2.0, 0.5), 0.0, false);
    assert!(error < 0.05, "ends {error:.3} m away");
}
