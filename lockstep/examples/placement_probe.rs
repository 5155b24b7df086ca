use ipc_types::{RefereeCommand, TeamColor};
use lockstep::{MatchOptions, play_match_observed};
fn main() {
    let options = MatchOptions { half_duration_s: 60.0, we_place_ball: true, ..MatchOptions::default() };
    let mut n = 0u64;
    let seed: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    play_match_observed(seed, &options, |step| {
        let sim = &*step.simulation;
        if sim.referee().command() != RefereeCommand::BallPlacementYellow && std::env::args().count() < 4 { return; }
        n += 1;
        let window: Vec<f64> = std::env::args().skip(2).filter_map(|a| a.parse().ok()).collect();
        let t = sim.time_s();
        if window.len() == 2 { if t < window[0] || t > window[1] { return; } } else if n % 30 != 0 { return; }
        let ball = sim.physics().ball.position.xy();
        let target = sim.referee().designated().unwrap();
        let near = sim.physics().robots.iter().filter(|r| r.team == TeamColor::Yellow)
            .min_by(|a, b| (a.position - ball).norm().total_cmp(&(b.position - ball).norm())).unwrap();
        let task = step.tasks.robots[near.id as usize];
        let blue = sim.physics().robots.iter().filter(|r| r.team == TeamColor::Blue)
            .map(|r| ((r.position - ball).norm(), r.id)).min_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
        print!("blue {} at {:.2} touch {:?} cmd {:?} ", blue.1, blue.0, sim.physics().ball.last_touch, sim.referee().command());
        println!("t {:.1} ball ({:.2},{:.2}) v {:.2} target ({:.2},{:.2}) robot {} at ({:.2},{:.2}) d {:.2} skill {} tgt ({:.2},{:.2}) motion {:?}",
            sim.time_s(), ball.x, ball.y, sim.physics().ball.velocity.xy().norm(), target.x, target.y, near.id, near.position.x, near.position.y,
            (near.position - ball).norm(), task.skill, task.target_position[0], task.target_position[1], sim.physics().ball.motion);
    });
}
