//! The planner and its motion controller drive a simulated robot (firmware, physics)
//! to a target pose without overshooting it, and meet an opponent the plan missed below
//! the rules' crash speed.

use bytemuck::Zeroable;
use field::FieldConfig;
use ipc_types::{
    CommandFrame, DebugFrame, RadioFrame, RefereeCommand, TaskFrame, TeamColor, WorldFrame,
};
use nalgebra::Point2;
use planner::control::{ControllerGains, MotionController, RobotPose};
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

/// The speed at which our robot, driving along +x to (4, 0) through an opponent coming
/// the other way (as if the plan had missed it), meets it: from rest, or at full speed
/// after a run-up, `gap_m` between their hulls when the controller first sees it.
fn closing_speed_at_contact(gap_m: f64, run_up: bool) -> f64 {
    let model = RobotModel::default();
    let hull = model.hull_radius;
    let dt = 1.0 / 60.0;
    let mut controller = MotionController::new(ControllerGains::default(), model);
    let mut ours = RobotPose {
        position: Point2::new(-4.0, 0.0),
        heading: 0.0,
        velocity: nalgebra::Vector2::zeros(),
        angular_velocity: 0.0,
    };
    let goal = Point2::new(4.0, 0.0);
    let mut drive = |ours: &mut RobotPose, opponents: &[RobotPose]| {
        let body = controller.command(ours, &[ours.position, goal], 0.0, 2.5, dt, opponents);
        ours.velocity = nalgebra::Vector2::new(body.forward, body.left);
        ours.position += ours.velocity * dt;
    };
    if run_up {
        for _ in 0..90 {
            drive(&mut ours, &[]);
        }
        assert!(ours.velocity.x > 2.4, "at full speed: {}", ours.velocity);
    }
    let mut theirs = RobotPose {
        position: ours.position + nalgebra::Vector2::new(2.0 * hull + gap_m, 0.02),
        velocity: nalgebra::Vector2::new(-0.8, 0.0),
        ..ours
    };
    for _ in 0..600 {
        drive(&mut ours, &[theirs]);
        theirs.position += theirs.velocity * dt;
        let between = theirs.position - ours.position;
        if between.norm() <= 2.0 * hull {
            return (ours.velocity - theirs.velocity).dot(&between.normalize());
        }
    }
    panic!("they never meet");
}

#[test]
fn an_opponent_the_plan_missed_is_met_below_the_crash_speed() {
    // From rest nearby, and at full speed from as far as braking needs (2.5 m/s against
    // 0.8 m/s closes at 3.3 m/s: 1.1 m to brake to 1.5 m/s at the robot's 4 m/s²).
    for (gap_m, run_up) in [
        (0.3, false),
        (0.6, false),
        (1.2, false),
        (2.5, true),
        (4.0, true),
    ] {
        let closing = closing_speed_at_contact(gap_m, run_up);
        assert!(
            closing <= 1.5,
            "seen {gap_m} m apart (run-up: {run_up}), they meet at {closing:.2} m/s"
        );
    }
}

#[test]
fn a_robot_holding_its_place_does_not_back_away_from_an_opponent_coming_at_it() {
    // A defender on its spot, an attacker driving at it: the one at fault for a crash
    // is the faster, and a defender that gave way would open the goal.
    let model = RobotModel::default();
    let mut controller = MotionController::new(ControllerGains::default(), model.clone());
    let ours = RobotPose {
        position: Point2::new(0.0, 0.0),
        heading: 0.0,
        velocity: nalgebra::Vector2::zeros(),
        angular_velocity: 0.0,
    };
    let theirs = RobotPose {
        position: Point2::new(2.0 * model.hull_radius + 0.05, 0.0),
        velocity: nalgebra::Vector2::new(-2.5, 0.0),
        ..ours
    };
    for _ in 0..10 {
        let body = controller.command(&ours, &[ours.position], 0.0, 2.5, 1.0 / 60.0, &[theirs]);
        assert!(
            body.forward > -1e-6,
            "backs away at {:.2} m/s",
            -body.forward
        );
    }
}

#[test]
fn a_robot_passing_an_opponent_with_room_to_spare_keeps_its_speed() {
    // Six robots that never move: the attacker weaving past them must not brake for
    // each one it only passes.
    let model = RobotModel::default();
    let mut controller = MotionController::new(ControllerGains::default(), model.clone());
    let mut ours = RobotPose {
        position: Point2::new(-2.0, 0.0),
        heading: 0.0,
        velocity: nalgebra::Vector2::zeros(),
        angular_velocity: 0.0,
    };
    let beside = RobotPose {
        position: Point2::new(0.0, 2.0 * model.hull_radius + 0.1),
        ..ours
    };
    let goal = Point2::new(3.0, 0.0);
    let mut slowest_near: f64 = f64::INFINITY;
    for _ in 0..120 {
        let body = controller.command(
            &ours,
            &[ours.position, goal],
            0.0,
            2.5,
            1.0 / 60.0,
            &[beside],
        );
        ours.velocity = nalgebra::Vector2::new(body.forward, body.left);
        ours.position += ours.velocity * (1.0 / 60.0);
        if (ours.position.x).abs() < 0.5 {
            slowest_near = slowest_near.min(ours.velocity.norm());
        }
    }
    assert!(
        slowest_near > 2.4,
        "slowed to {slowest_near:.2} m/s passing it"
    );
}
