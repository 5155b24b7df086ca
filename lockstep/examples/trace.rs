//! Prints match `seed` as `lockstep matches` plays it: every kick (who, with which
//! skill, from where), every referee command, every goal with the kicks before it, and
//! every `every` frames each of our robots' role, skill and target (0: none); at the
//! end the kicks by skill. Positions are the field's. `cargo run --release -p lockstep
//! --example trace -- <seed> [half seconds] [every] [match configuration]`.

use std::collections::{BTreeMap, VecDeque};

use ipc_types::{Role, Skill, TeamColor};
use lockstep::{MatchOptions, MatchStep, play_match_observed};

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let half_s: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(300.0);
    let every: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(0);
    let config = args.next().map(std::path::PathBuf::from);
    let (strategy, planner) = match lockstep::settings(config.as_deref()) {
        Ok(settings) => settings,
        Err(error) => {
            eprintln!("trace: {error:#}");
            std::process::exit(1);
        }
    };
    let options = MatchOptions {
        half_duration_s: half_s,
        strategy,
        planner,
        ..MatchOptions::default()
    };
    let mut score = (0, 0);
    let mut last_speed = 0.0f64;
    let mut last_command = None;
    let mut kicks: BTreeMap<String, u32> = BTreeMap::new();
    let mut recent: VecDeque<String> = VecDeque::new();
    let mut frame = 0u64;
    let result = play_match_observed(seed, &options, |step: &MatchStep| {
        frame += 1;
        let simulation = step.simulation;
        let t = simulation.time_s();
        let ball = &simulation.physics().ball;
        let speed = ball.velocity.xy().norm();
        if speed > last_speed + 1.5 {
            let (team, id) = ball.last_touch.unwrap_or((TeamColor::Blue, 99));
            let skill = if team == TeamColor::Yellow {
                let task = step.tasks.robots.get(id as usize);
                format!(
                    "{:?}",
                    Skill::from_repr(task.map_or(0, |t| t.skill)).unwrap_or_default()
                )
            } else {
                "basic".into()
            };
            *kicks.entry(format!("{team:?} {skill}")).or_default() += 1;
            let line = format!(
                "t={t:.1} kick {team:?} {id} {skill} at ({:.2},{:.2}) v ({:.1},{:.1})",
                ball.position.x, ball.position.y, ball.velocity.x, ball.velocity.y
            );
            println!("{line}");
            recent.push_back(line);
        }
        last_speed = speed;
        let command = simulation.referee().command();
        if Some(command) != last_command {
            let line = format!(
                "t={t:.1} {command:?} ball ({:.2},{:.2}) touch {:?}",
                ball.position.x, ball.position.y, ball.last_touch
            );
            println!("{line}");
            recent.push_back(line);
            last_command = Some(command);
        }
        while recent.len() > 6 {
            recent.pop_front();
        }
        let now = (
            simulation.referee().score(TeamColor::Yellow),
            simulation.referee().score(TeamColor::Blue),
        );
        if now != score {
            let ours = now.0 > score.0;
            println!(
                "t={t:.1} GOAL {} {now:?}, before it:\n    {}",
                if ours { "for us" } else { "against us" },
                recent.iter().cloned().collect::<Vec<_>>().join("\n    ")
            );
            score = now;
        }
        if every > 0 && frame.is_multiple_of(every) {
            let b = step.world.ball.position;
            let mut line = format!(
                "t={t:6.1} {:?} ball ({:5.2},{:5.2}) (our frame)",
                step.strategy.referee_view().map(|v| v.game),
                b[0],
                b[1],
            );
            for (id, task) in step.tasks.robots.iter().enumerate() {
                if task.active == 0 {
                    continue;
                }
                let p = step.world.ours[id].position;
                line += &format!(
                    "\n   {id} {:?} {:?} at ({:5.2},{:5.2}) -> ({:5.2},{:5.2}) k{} d{}",
                    Role::from_repr(task.role).unwrap_or_default(),
                    Skill::from_repr(task.skill).unwrap_or_default(),
                    p[0],
                    p[1],
                    task.target_position[0],
                    task.target_position[1],
                    task.kick_trigger,
                    task.dribbler
                );
            }
            println!("{line}");
        }
    });
    println!("kicks {kicks:?}");
    println!(
        "final {} - {}, possession {:.1} %",
        result.goals_for,
        result.goals_against,
        result.possession * 100.0
    );
}
