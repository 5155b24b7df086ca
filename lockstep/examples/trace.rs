//! Prints a match as it goes: every half second the referee's command, the ball and
//! each of our robots' role, skill and target; every goal. `cargo run --release -p
//! lockstep --example trace -- <seed> <half seconds>`.

use bytemuck::Zeroable;
use ipc_types::{
    CommandFrame, DebugFrame, RadioFrame, RefereeFrame, Role, Skill, TaskFrame, TeamColor,
    WorldFrame,
};
use lockstep::{MatchOptions, TICK_S, match_setup};
use planner::TeamPlanner;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use sim::Simulation;
use strategy::Strategy;

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let half_s: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(60.0);
    let every: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(30);
    let options = MatchOptions {
        half_duration_s: half_s,
        ..MatchOptions::default()
    };
    let setup = match_setup(seed, &options);
    let field = setup.field.clone();
    let model = setup.robot.clone();
    let mut simulation = Simulation::new(setup, 0);
    let mut strategy = Strategy::new(options.strategy.clone(), field.clone(), model.clone());
    let mut planner = TeamPlanner::new(options.planner.clone(), field, model);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut referee = RefereeFrame::zeroed();
    let mut tasks = TaskFrame::zeroed();
    let mut commands = CommandFrame::zeroed();
    let mut debug = DebugFrame::zeroed();
    let mut score = (0, 0);
    let mut last_speed = 0.0f64;
    let mut last_command = None;
    let mut kicks: std::collections::BTreeMap<String, u32> = Default::default();
    for frame in 0u64.. {
        if simulation.referee().stage() == ipc_types::RefereeStage::PostGame {
            break;
        }
        let mut world = WorldFrame::zeroed();
        simulation.write_world(&options.noise, &mut rng, &mut world);
        simulation.write_referee(&mut referee);
        strategy.tick(&world, Some(&referee), &mut tasks);
        debug.path_count = 0;
        planner.plan(&world, &tasks, frame, TICK_S, &mut commands, &mut debug);
        let mut radio = RadioFrame::zeroed();
        radio.robots = commands.robots;
        simulation.step(Some(&radio));
        let now = (
            simulation.referee().score(TeamColor::Yellow),
            simulation.referee().score(TeamColor::Blue),
        );
        if now != score {
            println!("t={:.1} GOAL {:?} -> {:?}", simulation.time_s(), score, now);
            score = now;
        }
        let ball = &simulation.physics().ball;
        let speed = ball.velocity.xy().norm();
        if speed > last_speed + 1.5 {
            let (team, id) = ball.last_touch.unwrap_or((TeamColor::Blue, 99));
            let skill = if team == TeamColor::Yellow {
                format!(
                    "{:?}",
                    Skill::from_repr(tasks.robots[id as usize].skill).unwrap_or_default()
                )
            } else {
                "basic".into()
            };
            *kicks.entry(format!("{team:?} {skill}")).or_default() += 1;
            if every < 1000 {
                println!(
                    "t={:.1} kick {team:?} {id} {skill} at ({:.2},{:.2}) v ({:.1},{:.1})",
                    simulation.time_s(),
                    ball.position.x,
                    ball.position.y,
                    ball.velocity.x,
                    ball.velocity.y
                );
            }
        }
        last_speed = speed;
        let command = simulation.referee().command();
        if Some(command) != last_command {
            println!(
                "t={:.1} {command:?} ball ({:.2},{:.2}) touch {:?}",
                simulation.time_s(),
                ball.position.x,
                ball.position.y,
                ball.last_touch
            );
            last_command = Some(command);
        }
        if frame % every == 0 {
            let b = world.ball.position;
            let mut line = format!(
                "t={:6.1} {:?} {:?} ball ({:5.2},{:5.2}) v({:4.1},{:4.1})",
                simulation.time_s(),
                simulation.referee().command(),
                strategy.referee_view().map(|v| v.game),
                b[0],
                b[1],
                world.ball.velocity[0],
                world.ball.velocity[1]
            );
            for (id, t) in tasks.robots.iter().enumerate() {
                if t.active == 0 {
                    continue;
                }
                let p = world.ours[id].position;
                line += &format!(
                    "\n   {id} {:?} {:?} at ({:5.2},{:5.2}) -> ({:5.2},{:5.2}) k{} d{}",
                    Role::from_repr(t.role).unwrap_or_default(),
                    Skill::from_repr(t.skill).unwrap_or_default(),
                    p[0],
                    p[1],
                    t.target_position[0],
                    t.target_position[1],
                    t.kick_trigger,
                    t.dribbler
                );
            }
            println!("{line}");
        }
    }
    println!("kicks {kicks:?}");
    println!("final {score:?}");
}
