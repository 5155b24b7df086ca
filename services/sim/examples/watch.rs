//! Prints the referee command, score and ball once a simulated second.
use field::FieldConfig;
use ipc_types::{RadioFrame, TeamColor};
use robot_model::RobotModel;
use sim::{Setup, SimConfig, Simulation};
fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let setup = Setup {
        field: FieldConfig::default().field(),
        robot: RobotModel::default(),
        our_color: TeamColor::Yellow,
        tick_s: 1.0 / 60.0,
        config: SimConfig::default(),
    };
    let mut s = Simulation::new(setup, 0);
    for tick in 0..(seconds * 60.0) as usize {
        s.step(None::<&RadioFrame>);
        if tick % 60 == 0 {
            let b = s.physics().ball.position;
            let att = s
                .physics()
                .robots
                .iter()
                .find(|r| r.team == TeamColor::Blue && r.id == 3)
                .map(|r| (r.position.x, r.position.y));
            println!(
                "{:5.1}s {:?} in_play={} score y{} b{} ball ({:.2},{:.2}) attacker {:?}",
                s.time_s(),
                s.referee().command(),
                s.referee().in_play(),
                s.referee().score(TeamColor::Yellow),
                s.referee().score(TeamColor::Blue),
                b.x,
                b.y,
                att
            );
        }
    }
}
