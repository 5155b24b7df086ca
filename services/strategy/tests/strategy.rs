//! The strategy on hand-built worlds: AimToGoal, role assignment, the referee's rules,
//! bad input.

use bytemuck::Zeroable;
use field::{Division, Field, FieldConfig, Side};
use ipc_types::{
    MAX_ROBOTS, RefereeCommand, RefereeFrame, Role, Skill, TaskFrame, TeamColor, WorldFrame,
    task_flags,
};
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use robot_model::RobotModel;
use strategy::aim::aim_to_goal;
use strategy::{Strategy, StrategyConfig};

fn field() -> Field {
    FieldConfig::default().field()
}

/// A referee frame: `command`, yellow's goalkeeper `keeper`, 6 robots allowed.
fn referee(command: RefereeCommand, keeper: u32) -> RefereeFrame {
    let mut r = RefereeFrame::zeroed();
    r.command = command as u32;
    r.command_counter = 1;
    r.yellow.goalkeeper = keeper;
    r.yellow.max_allowed_bots = 6;
    r.blue.max_allowed_bots = 6;
    r
}

/// A world in our frame (we are yellow): our robots and theirs at the given places.
fn world(ours: &[(usize, f64, f64)], theirs: &[(usize, f64, f64)], ball: (f64, f64)) -> WorldFrame {
    let mut w = WorldFrame::zeroed();
    w.our_color = TeamColor::Yellow as u32;
    for &(id, x, y) in ours {
        w.ours[id].valid = 1;
        w.ours[id].position = [x as f32, y as f32];
    }
    for &(id, x, y) in theirs {
        w.theirs[id].valid = 1;
        w.theirs[id].position = [x as f32, y as f32];
        w.theirs[id].heading = std::f32::consts::PI;
    }
    w.ball.valid = 1;
    w.ball.position = [ball.0 as f32, ball.1 as f32, 0.0215];
    w
}

fn six_of_ours() -> Vec<(usize, f64, f64)> {
    vec![
        (0, -4.2, 0.0),
        (1, -3.0, 1.0),
        (2, -3.0, -1.0),
        (3, -1.0, 0.0),
        (4, 0.5, 1.5),
        (5, 0.5, -1.5),
    ]
}

fn six_of_theirs() -> Vec<(usize, f64, f64)> {
    vec![
        (0, 4.2, 0.0),
        (1, 3.0, 0.4),
        (2, 3.0, -0.4),
        (3, 1.5, 0.0),
        (4, 2.0, 1.5),
        (5, 2.0, -1.5),
    ]
}

/// Our six robots everywhere, some in the opponent's half.
fn scattered() -> [(usize, f64, f64); 6] {
    [
        (0, -4.0, 0.0),
        (1, 2.0, 1.0),
        (2, 3.0, -1.0),
        (3, 0.1, 0.0),
        (4, 1.0, 2.5),
        (5, -0.2, -0.3),
    ]
}

fn strategy() -> Strategy {
    Strategy::new(
        StrategyConfig::default(),
        field(),
        RobotModel::default(),
        &ipc_types::BallModel::default(),
    )
}

fn roles(tasks: &TaskFrame) -> Vec<Role> {
    tasks
        .robots
        .iter()
        .map(|t| Role::from_repr(t.role).unwrap_or_default())
        .collect()
}

const POSTS: [Point2<f64>; 2] = [Point2::new(4.5, -0.5), Point2::new(4.5, 0.5)];
const R: f64 = 0.09 + 0.0215;

#[test]
fn aim_to_goal_picks_the_widest_gap() {
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    // A robot just above the centre line: the wide gap is below it.
    let ball = Point2::new(2.5, 0.0);
    let blocker = Point2::new(3.5, 0.12);
    let aim = aim_to_goal(ball, POSTS, [blocker], R, 0.0, &mut rng);
    assert!(aim.open, "{aim:?}");
    assert!(
        aim.target.y < -0.1,
        "aims into the wider lower gap: {aim:?}"
    );
    // The aim line passes clear of the blocker.
    let direction = (aim.target - ball).normalize();
    let off = (blocker - ball).perp(&direction).abs();
    assert!(off > R, "aim passes {off} m from the blocker");
    // Two blockers leave three gaps; the widest (top) wins.
    let blockers = [Point2::new(3.5, -0.35), Point2::new(3.5, 0.0)];
    let aim = aim_to_goal(ball, POSTS, blockers, R, 0.0, &mut rng);
    assert!(aim.open && aim.target.y > 0.1, "{aim:?}");
}

#[test]
fn aim_to_goal_falls_back_to_a_post_when_the_goal_is_covered() {
    let ball = Point2::new(3.0, 0.0);
    // A wall of robots right in front of the ball.
    let wall = [
        Point2::new(3.3, -0.2),
        Point2::new(3.3, 0.0),
        Point2::new(3.3, 0.2),
    ];
    let mut seen = std::collections::HashSet::new();
    for seed in 0..20 {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let aim = aim_to_goal(ball, POSTS, wall, R, 0.0, &mut rng);
        assert!(!aim.open && aim.open_rad == 0.0, "{aim:?}");
        assert!(
            POSTS.iter().any(|p| (p - aim.target).norm() < 1e-9),
            "not a post: {aim:?}"
        );
        seen.insert((aim.target.y * 10.0) as i32);
    }
    assert_eq!(seen.len(), 2, "both posts are chosen at random");
}

#[test]
fn roles_are_stable_over_a_noisy_unchanged_world() {
    let mut s = strategy();
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let referee = referee(RefereeCommand::ForceStart, 0);
    let mut tasks = TaskFrame::zeroed();
    let mut first: Option<Vec<Role>> = None;
    for frame in 0..600u64 {
        let mut w = world(&six_of_ours(), &six_of_theirs(), (-0.2, 0.3));
        for robot in w.ours.iter_mut().chain(w.theirs.iter_mut()) {
            for c in &mut robot.position {
                *c += rng.random_range(-0.03..0.03);
            }
        }
        w.predicted_time_ns = frame * 16_666_667;
        s.tick(&w, Some(&referee), None, &mut tasks);
        let now = roles(&tasks);
        match &first {
            None => first = Some(now),
            Some(first) => assert_eq!(&now, first, "roles changed at frame {frame}"),
        }
    }
    let first = first.expect("frames");
    assert_eq!(first[0], Role::GoalKeeper);
    assert_eq!(first.iter().filter(|r| **r == Role::Attacker).count(), 1);
    assert_eq!(first.iter().filter(|r| **r == Role::Defender).count(), 2);
    assert_eq!(first.iter().filter(|r| **r == Role::MidFielder).count(), 2);
}

#[test]
fn the_attacker_changes_when_the_ball_changes_side() {
    let mut s = strategy();
    let referee = referee(RefereeCommand::ForceStart, 0);
    let mut tasks = TaskFrame::zeroed();
    let ours = six_of_ours();
    let attacker = |tasks: &TaskFrame| {
        roles(tasks)
            .iter()
            .position(|r| *r == Role::Attacker)
            .expect("an attacker")
    };
    for frame in 0..30u64 {
        let mut w = world(&ours, &six_of_theirs(), (0.8, 1.6));
        w.predicted_time_ns = frame * 16_666_667;
        s.tick(&w, Some(&referee), None, &mut tasks);
    }
    assert_eq!(attacker(&tasks), 4, "robot 4 is next to the ball");
    for frame in 30..60u64 {
        let mut w = world(&ours, &six_of_theirs(), (0.8, -1.6));
        w.predicted_time_ns = frame * 16_666_667;
        s.tick(&w, Some(&referee), None, &mut tasks);
    }
    assert_eq!(
        attacker(&tasks),
        5,
        "the ball went to the other side, to robot 5"
    );
}

#[test]
fn the_goalkeeper_follows_the_referees_id_and_a_lost_robots_role_is_taken_over() {
    let mut s = strategy();
    let mut tasks = TaskFrame::zeroed();
    for keeper in [0u32, 3, 5, 2] {
        let r = referee(RefereeCommand::ForceStart, keeper);
        let w = world(&six_of_ours(), &six_of_theirs(), (1.0, 0.0));
        for _ in 0..3 {
            s.tick(&w, Some(&r), None, &mut tasks);
        }
        let roles = roles(&tasks);
        assert_eq!(roles[keeper as usize], Role::GoalKeeper, "{roles:?}");
        assert_eq!(roles.iter().filter(|r| **r == Role::GoalKeeper).count(), 1);
        let keeper_task = &tasks.robots[keeper as usize];
        assert_ne!(
            keeper_task.flags & task_flags::MAY_ENTER_OWN_DEFENSE_AREA,
            0
        );
        for (id, task) in tasks.robots.iter().enumerate() {
            if id != keeper as usize {
                assert_eq!(task.flags & task_flags::MAY_ENTER_OWN_DEFENSE_AREA, 0);
            }
        }
    }
    // The attacker disappears: someone else attacks, and the defense stays whole.
    let r = referee(RefereeCommand::ForceStart, 0);
    let w = world(&six_of_ours(), &six_of_theirs(), (-0.8, 0.1));
    s.tick(&w, Some(&r), None, &mut tasks);
    let before = roles(&tasks);
    let lost = before
        .iter()
        .position(|r| *r == Role::Attacker)
        .expect("attacker");
    let mut w = w;
    w.ours[lost].valid = 0;
    for _ in 0..3 {
        s.tick(&w, Some(&r), None, &mut tasks);
    }
    let after = roles(&tasks);
    assert_eq!(tasks.robots[lost].active, 0);
    assert_eq!(
        after.iter().filter(|r| **r == Role::Attacker).count(),
        1,
        "{after:?}"
    );
    assert_eq!(
        after.iter().filter(|r| **r == Role::Defender).count(),
        2,
        "{after:?}"
    );
    assert_eq!(after[0], Role::GoalKeeper);
}

#[test]
fn never_more_robots_than_allowed() {
    let mut s = strategy();
    let mut tasks = TaskFrame::zeroed();
    for allowed in 1..=6u32 {
        let mut r = referee(RefereeCommand::ForceStart, 2);
        r.yellow.max_allowed_bots = allowed;
        let w = world(&six_of_ours(), &six_of_theirs(), (0.0, 0.0));
        s.tick(&w, Some(&r), None, &mut tasks);
        let fielded = roles(&tasks).iter().filter(|r| **r != Role::None).count();
        assert_eq!(fielded, allowed as usize);
        assert_eq!(roles(&tasks)[2], Role::GoalKeeper);
        // The others leave the field.
        for task in tasks.robots.iter().filter(|t| t.active != 0 && t.role == 0) {
            assert!(f64::from(task.target_position[1]).abs() > 3.0, "{task:?}");
        }
    }
}

#[test]
fn one_to_eleven_robots_all_get_roles() {
    let field = FieldConfig {
        division: Division::A,
        ..FieldConfig::default()
    }
    .field();
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    for count in 1..=11usize {
        let mut s = Strategy::new(
            StrategyConfig::default(),
            field.clone(),
            RobotModel::default(),
            &ipc_types::BallModel::default(),
        );
        let ours: Vec<_> = (0..count)
            .map(|id| (id, rng.random_range(-5.0..5.0), rng.random_range(-4.0..4.0)))
            .collect();
        let theirs: Vec<_> = (0..11)
            .map(|id| (id, rng.random_range(-5.0..5.0), rng.random_range(-4.0..4.0)))
            .collect();
        let mut r = referee(RefereeCommand::ForceStart, 0);
        r.yellow.max_allowed_bots = 11;
        let mut tasks = TaskFrame::zeroed();
        s.tick(
            &world(&ours, &theirs, (1.0, 1.0)),
            Some(&r),
            None,
            &mut tasks,
        );
        let roles = roles(&tasks);
        assert_eq!(roles.iter().filter(|r| **r != Role::None).count(), count);
        assert_eq!(roles[0], Role::GoalKeeper);
        if count >= 2 {
            assert_eq!(roles.iter().filter(|r| **r == Role::Attacker).count(), 1);
        }
    }
}

#[test]
fn under_stop_no_task_targets_a_point_near_the_ball() {
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let f = field();
    for trial in 0..200 {
        let mut s = strategy();
        let ball = (rng.random_range(-4.3..4.3), rng.random_range(-2.9..2.9));
        let ours: Vec<_> = (0..6)
            .map(|id| (id, rng.random_range(-4.4..4.4), rng.random_range(-2.9..2.9)))
            .collect();
        let mut w = world(&ours, &six_of_theirs(), ball);
        // Some of ours right at the ball.
        w.ours[3].position = [ball.0 as f32 + 0.1, ball.1 as f32];
        let mut tasks = TaskFrame::zeroed();
        for command in [RefereeCommand::Stop, RefereeCommand::DirectFreeBlue] {
            s.tick(&w, Some(&referee(command, 0)), None, &mut tasks);
            let b = Point2::new(ball.0, ball.1);
            for (id, task) in tasks
                .robots
                .iter()
                .enumerate()
                .filter(|(_, t)| t.active != 0)
            {
                let target = Point2::new(
                    f64::from(task.target_position[0]),
                    f64::from(task.target_position[1]),
                );
                assert!(
                    (target - b).norm() >= 0.5,
                    "trial {trial} {command:?}: robot {id} targets {target} by the ball at {b}"
                );
                assert!(task.kick_trigger == 0 && task.dribbler == 0.0);
                assert!(task.ball_avoid_distance + 0.09 >= 0.5);
                if command == RefereeCommand::Stop {
                    assert!(task.max_speed <= 1.5, "{task:?}");
                }
                if id != 0 {
                    assert!(!f.in_defense_area(Side::Negative, target, 0.05), "{target}");
                }
                assert!(!f.in_defense_area(Side::Positive, target, 0.05), "{target}");
            }
        }
    }
}

#[test]
fn under_stop_no_robot_heads_through_the_spot_the_ball_will_be_put_on() {
    // The ball was placed for a free kick and pushed away during the STOP: the referee
    // puts it back on its spot before the kick, so nobody may be near the spot then.
    let mut rng = Pcg64Mcg::seed_from_u64(12);
    let reach = 0.5 + 0.09 - 0.02;
    for trial in 0..300 {
        let mut s = strategy();
        let spot = Point2::new(rng.random_range(-3.0..3.0), rng.random_range(-2.8..2.8));
        let off = rng.random_range(0.3..1.0) * if rng.random() { 1.0 } else { -1.0 };
        let ball = Point2::new(spot.x + off, spot.y * 1.1);
        // Around the spot, where robots may stand while the ball is out of play.
        let f = field();
        let ours: Vec<_> = (0..6)
            .map(|id| {
                loop {
                    let angle = rng.random_range(0.0..std::f64::consts::TAU);
                    let d = rng.random_range(0.7..1.5);
                    let at = spot + nalgebra::Vector2::new(angle.cos(), angle.sin()) * d;
                    let legal = f.contains(at)
                        && !f.in_defense_area(Side::Positive, at, 0.09 + 0.2)
                        && !f.in_defense_area(Side::Negative, at, 0.09);
                    if legal {
                        break (id, at.x, at.y);
                    }
                }
            })
            .collect();
        let w = world(&ours, &six_of_theirs(), (ball.x, ball.y));
        let mut stop = referee(RefereeCommand::Stop, 0);
        stop.blue_team_on_positive_half = 1;
        stop.next_command = RefereeCommand::DirectFreeBlue as u32;
        stop.has_designated_position = 1;
        stop.designated_position = [spot.x as f32, spot.y as f32];
        let mut tasks = TaskFrame::zeroed();
        s.tick(&w, Some(&stop), None, &mut tasks);
        for &(id, x, y) in &ours {
            let task = &tasks.robots[id];
            if task.active == 0 || Role::from_repr(task.role) == Some(Role::GoalKeeper) {
                continue;
            }
            let from = Point2::new(x, y);
            let to = Point2::new(
                f64::from(task.target_position[0]),
                f64::from(task.target_position[1]),
            );
            let (d, _) = strategy::scene::segment_distance(spot, from, to);
            assert!(
                d >= reach,
                "trial {trial}: robot {id} from {from} to {to} passes {d:.2} m from the spot {spot}"
            );
        }
    }
}

#[test]
fn under_stop_the_team_takes_the_positions_of_the_announced_restart() {
    let f = field();
    let target = |task: &ipc_types::RobotTask| {
        Point2::new(
            f64::from(task.target_position[0]),
            f64::from(task.target_position[1]),
        )
    };
    let ours = scattered();
    // A kickoff comes (theirs): everyone goes to our half, outside the circle, already.
    let mut s = strategy();
    let mut tasks = TaskFrame::zeroed();
    let mut stop = referee(RefereeCommand::Stop, 0);
    stop.next_command = RefereeCommand::PrepareKickoffBlue as u32;
    s.tick(
        &world(&ours, &six_of_theirs(), (0.0, 0.0)),
        Some(&stop),
        None,
        &mut tasks,
    );
    for task in tasks.robots.iter().filter(|t| t.active != 0) {
        let at = target(task);
        assert!(at.x <= -0.09 + 1e-6, "{at} not in our half");
        assert!(at.coords.norm() >= 0.5 + 0.09, "{at} in the centre circle");
        assert!(f.contains(at));
    }
    // Before a free kick the attacker guards our goal from the ball, announced or not.
    let ball = Point2::new(2.0, 1.0);
    let to_our_goal = (f.goal_center(Side::Negative) - ball).normalize();
    for next in [
        RefereeCommand::DirectFreeYellow as u32,
        ipc_types::NO_COMMAND,
    ] {
        let mut s = strategy();
        let mut tasks = TaskFrame::zeroed();
        let mut stop = referee(RefereeCommand::Stop, 0);
        stop.next_command = next;
        s.tick(
            &world(&ours, &six_of_theirs(), (ball.x, ball.y)),
            Some(&stop),
            None,
            &mut tasks,
        );
        let guarding = tasks
            .robots
            .iter()
            .find(|t| t.role == Role::Attacker as u32)
            .map(target)
            .expect("an attacker");
        assert!((guarding - ball).norm() >= 0.5, "{guarding}");
        assert!(
            (guarding - ball).normalize().dot(&to_our_goal) > 0.95,
            "{guarding}"
        );
    }
}

#[test]
fn halt_stops_every_robot() {
    let mut s = strategy();
    let mut tasks = TaskFrame::zeroed();
    s.tick(
        &world(&six_of_ours(), &six_of_theirs(), (0.0, 0.0)),
        Some(&referee(RefereeCommand::Halt, 0)),
        None,
        &mut tasks,
    );
    for task in tasks.robots.iter().take(6) {
        assert_eq!(task.active, 1);
        assert_eq!(task.skill, Skill::Stop as u32);
        assert_eq!(task.max_speed, 0.0);
        assert_eq!(task.kick_trigger, 0);
    }
    // No referee at all: the same.
    s.tick(
        &world(&six_of_ours(), &six_of_theirs(), (0.0, 0.0)),
        None,
        None,
        &mut tasks,
    );
    assert!(tasks.robots.iter().take(6).all(|t| t.max_speed == 0.0));
}

#[test]
fn kickoff_positions_are_in_our_half() {
    let f = field();
    for command in [
        RefereeCommand::PrepareKickoffYellow,
        RefereeCommand::PrepareKickoffBlue,
    ] {
        let mut s = strategy();
        let mut tasks = TaskFrame::zeroed();
        let ours = scattered();
        let w = world(&ours, &six_of_theirs(), (0.0, 0.0));
        s.tick(&w, Some(&referee(command, 0)), None, &mut tasks);
        let ours_kickoff = command == RefereeCommand::PrepareKickoffYellow;
        let mut inside_circle = 0;
        for task in tasks.robots.iter().filter(|t| t.active != 0) {
            let target = Point2::new(
                f64::from(task.target_position[0]),
                f64::from(task.target_position[1]),
            );
            assert!(
                target.x <= -0.09 + 1e-6,
                "{command:?}: {target} not in our half"
            );
            assert!(f.contains(target));
            if target.coords.norm() < 0.5 + 0.09 {
                inside_circle += 1;
            }
            assert_eq!(task.kick_trigger, 0);
        }
        assert_eq!(inside_circle, usize::from(ours_kickoff), "{command:?}");
    }
}

#[test]
fn penalty_positions_keep_a_metre_behind_the_ball() {
    let f = field();
    for (command, ours) in [
        (RefereeCommand::PreparePenaltyYellow, true),
        (RefereeCommand::PreparePenaltyBlue, false),
    ] {
        let mut s = strategy();
        let mut tasks = TaskFrame::zeroed();
        let mark = f.penalty_mark(if ours { Side::Positive } else { Side::Negative });
        let w = world(&six_of_ours(), &six_of_theirs(), (mark.x, mark.y));
        s.tick(&w, Some(&referee(command, 0)), None, &mut tasks);
        let roles = roles(&tasks);
        for (id, task) in tasks
            .robots
            .iter()
            .enumerate()
            .filter(|(_, t)| t.active != 0)
        {
            let x = f64::from(task.target_position[0]);
            if roles[id] == Role::GoalKeeper || (ours && roles[id] == Role::Attacker) {
                continue;
            }
            if ours {
                assert!(x <= mark.x - 1.0, "robot {id} at {x}");
            } else {
                assert!(x >= mark.x + 1.0, "robot {id} at {x}");
            }
        }
    }
}

#[test]
fn bad_input_never_panics() {
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let mut s = strategy();
    let mut tasks = TaskFrame::zeroed();
    let specials = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, 0.0];
    for frame in 0..2_000u64 {
        let mut w = WorldFrame::zeroed();
        w.our_color = rng.random_range(0..4);
        w.predicted_time_ns = rng.random();
        let value = |rng: &mut Pcg64Mcg| {
            if rng.random_bool(0.2) {
                specials[rng.random_range(0..specials.len())]
            } else {
                rng.random_range(-6.0..6.0)
            }
        };
        for robot in w.ours.iter_mut().chain(w.theirs.iter_mut()) {
            robot.valid = rng.random_range(0..3);
            robot.position = [value(&mut rng), value(&mut rng)];
            robot.velocity = [value(&mut rng), value(&mut rng)];
            robot.heading = value(&mut rng);
        }
        w.ball.valid = rng.random_range(0..2);
        w.ball.position = [value(&mut rng), value(&mut rng), value(&mut rng)];
        w.ball.velocity = [value(&mut rng), value(&mut rng), value(&mut rng)];
        let mut r = referee(RefereeCommand::ForceStart, 0);
        r.command = rng.random_range(0..25);
        r.command_counter = (frame / 7) as u32;
        r.yellow.goalkeeper = rng.random_range(0..40);
        r.blue.goalkeeper = rng.random();
        r.yellow.max_allowed_bots = rng.random_range(0..30);
        r.has_designated_position = rng.random_range(0..2);
        r.designated_position = [value(&mut rng), value(&mut rng)];
        s.tick(&w, rng.random_bool(0.9).then_some(&r), None, &mut tasks);
        for task in &tasks.robots {
            for v in [
                task.target_position[0],
                task.target_position[1],
                task.target_heading,
                task.max_speed,
                task.kick_speed,
                task.ball_avoid_distance,
            ] {
                assert!(v.is_finite(), "frame {frame}: {task:?}");
            }
        }
        assert!(tasks.robots.len() == MAX_ROBOTS);
    }
}

#[test]
fn a_receiver_waits_on_the_balls_path_where_it_is() {
    let field = field();
    let model = RobotModel::default();
    let config = StrategyConfig::default();
    for (x, y) in [(1.0, 0.0), (1.0, 0.3), (0.4, -0.5)] {
        let mut w = world(&[(1, x, y)], &[], (-1.0, 0.0));
        w.ours[1].heading = std::f32::consts::PI;
        w.ball.velocity = [2.0, 0.0, 0.0];
        let scene = strategy::scene::Scene::from_world(&field, &w);
        let ball = strategy::BallMotion::default();
        let s = strategy::Situation::new(&field, &model, &config, &ball, &scene);
        let robot = scene.our(1).expect("our robot");
        let task = strategy::skills::receive_pass(&s, robot, Point2::new(x, y)).task;
        let [tx, ty] = task.target_position;
        // Straight across onto the path, not further along it: a target ahead of the
        // robot recedes every frame and the ball never arrives.
        assert!(
            (f64::from(tx) - x).abs() < 1e-3 && ty.abs() < 1e-3,
            "from ({x}, {y}) to ({tx}, {ty})"
        );
        assert!((f64::from(task.target_heading).abs() - std::f64::consts::PI).abs() < 1e-3);
        assert_ne!(task.dribbler, 0.0, "the dribbler catches it");
    }
}

#[test]
fn the_ball_is_predicted_by_the_venues_model_else_the_assumed_one() {
    use ipc_types::{BallModel, GeometryFrame};
    use strategy::BallMotion;
    let assumed = BallModel {
        acc_roll: -0.5,
        ..BallModel::default()
    };
    let mut s = Strategy::new(
        StrategyConfig::default(),
        field(),
        RobotModel::default(),
        &assumed,
    );
    assert_eq!(*s.ball(), BallMotion::new(&assumed));
    let mut geometry = GeometryFrame::zeroed();
    geometry.field = field().size;
    let venue = BallModel {
        acc_roll: -0.2,
        ..BallModel::default()
    };
    geometry.set_ball_model(&venue);
    s.set_geometry(&geometry);
    assert_eq!(*s.ball(), BallMotion::new(&venue));
    // A venue that publishes no model, or nonsense, leaves the assumed one.
    geometry.has_ball_model = 0;
    s.set_geometry(&geometry);
    assert_eq!(*s.ball(), BallMotion::new(&assumed));
    geometry.set_ball_model(&BallModel {
        acc_slide: 3.0,
        ..venue
    });
    s.set_geometry(&geometry);
    assert_eq!(*s.ball(), BallMotion::new(&assumed));
}

/// A robot that reports the ball at its beam holds it, whatever the camera saw (a ball
/// in the dribbler is often hidden); a robot that did not answer says nothing, and the
/// other team's robots never borrow our robots' word.
#[test]
fn ball_contact_from_feedback_means_the_robot_holds_the_ball() {
    use ipc_types::RobotFeedbackFrame;
    use strategy::scene::Scene;
    let f = field();
    let model = RobotModel::default();
    let config = StrategyConfig::default();
    let ball = strategy::BallMotion::new(&ipc_types::BallModel::default());
    // Robot 4 faces +x from the origin; the camera sees the ball a metre away.
    let w = world(&[(4, 0.0, 0.0)], &[(4, 0.0, 0.0)], (1.0, 0.0));
    let mut feedback = RobotFeedbackFrame::zeroed();
    feedback.robots[4].ball_contact = 1;
    for (answered, holds) in [(0, false), (1, true)] {
        feedback.robots[4].answered = answered;
        let scene = Scene::from_world(&f, &w).with_feedback(Some(&feedback));
        let s = strategy::Situation::new(&f, &model, &config, &ball, &scene);
        let ours = scene.our(4).expect("robot 4");
        assert_eq!(s.has_ball(ours), holds, "answered {answered}");
        assert!(!s.has_ball(&scene.theirs[0]), "their robot 4 holds nothing");
    }
}

/// With our free kick's time nearly up (`current_action_time_remaining`), the attacker
/// goes for a kick at the first touch, roughly toward their goal; with time left it
/// plays the free kick as in play.
#[test]
fn at_our_free_kick_only_the_taker_comes_to_the_ball() {
    // A defender on its way to its place bumped the ball before our taker kicked, and
    // then played it again: a double touch (rules 8.2).
    let mut rng = Pcg64Mcg::seed_from_u64(13);
    for trial in 0..100 {
        let mut s = strategy();
        let ball = (rng.random_range(-3.3..0.0), rng.random_range(-2.5..2.5));
        let mut tasks = TaskFrame::zeroed();
        s.tick(
            &world(&six_of_ours(), &six_of_theirs(), ball),
            Some(&referee(RefereeCommand::DirectFreeYellow, 0)),
            None,
            &mut tasks,
        );
        let others = tasks
            .robots
            .iter()
            .enumerate()
            .filter(|(_, t)| t.active != 0 && t.role != Role::Attacker as u32);
        for (id, task) in others {
            assert!(
                task.ball_avoid_distance >= 0.15 && task.kick_trigger == 0 && task.dribbler == 0.0,
                "trial {trial}, ball at {ball:?}: robot {id} may touch the ball: {task:?}"
            );
        }
    }
}

#[test]
fn a_free_kick_about_to_time_out_is_kicked_at_once() {
    let attacker_skill = |left_us: i64| {
        let mut s = strategy();
        let mut tasks = TaskFrame::zeroed();
        let mut free_kick = referee(RefereeCommand::DirectFreeYellow, 0);
        free_kick.action_time_remaining_us = left_us;
        s.tick(
            &world(&six_of_ours(), &six_of_theirs(), (-1.0, 1.0)),
            Some(&free_kick),
            None,
            &mut tasks,
        );
        tasks
            .robots
            .iter()
            .find(|t| t.role == Role::Attacker as u32)
            .map(|t| t.skill)
            .expect("an attacker")
    };
    assert_eq!(attacker_skill(1_500_000), Skill::TackleBall as u32);
    assert_ne!(attacker_skill(8_000_000), Skill::TackleBall as u32);
}

#[test]
fn the_goalkeeper_covers_the_whole_goal_against_a_ball_by_the_goal_line() {
    let field = field();
    let model = RobotModel::default();
    let config = StrategyConfig::default();
    let cover = model.hull_radius + f64::from(field.size.ball_radius);
    // A free kick spot by the side of our defense area, 0.25 m from the goal line.
    for (bx, by) in [(-4.25, 1.08), (-4.25, -1.08), (-4.1, 1.3)] {
        let w = world(&[(0, -4.3, 0.0)], &[], (bx, by));
        let scene = strategy::scene::Scene::from_world(&field, &w);
        let ball = strategy::BallMotion::default();
        let s = strategy::Situation::new(&field, &model, &config, &ball, &scene);
        let ball = Point2::new(bx, by);
        for clearance in [0.0, 0.65] {
            let keeper = strategy::skills::goalkeeper_position(&s, clearance);
            assert!((keeper - ball).norm() >= clearance, "{keeper} from {ball}");
            // Every shot into the mouth passes the keeper: each post and the centre.
            for y in [-0.48, 0.0, 0.48] {
                let (distance, _) =
                    strategy::scene::segment_distance(keeper, ball, Point2::new(-4.5, y));
                assert!(
                    distance < cover,
                    "from {ball}, clearance {clearance}: a shot at y = {y} passes {distance:.3} m from the keeper at {keeper}"
                );
            }
        }
    }
}
