//! Matches in lockstep: the same seed plays the same match; against the basic team over
//! 40 seeded full-length matches our team scores more than it concedes and wins most;
//! we place the ball when the referee asks.

use lockstep::{MatchOptions, cores, play_match, play_matches};

#[test]
fn a_seed_plays_the_same_match_twice() {
    let options = MatchOptions {
        half_duration_s: 20.0,
        ..MatchOptions::default()
    };
    let a = play_match(7, &options);
    let b = play_match(7, &options);
    assert_eq!(
        (a.goals_for, a.goals_against, a.frames, a.possession),
        (b.goals_for, b.goals_against, b.frames, b.possession)
    );
    assert!(a.frames > 2 * 20 * 60, "{} frames", a.frames);
    let c = play_match(8, &options);
    assert_ne!(
        (a.frames, a.possession),
        (c.frames, c.possession),
        "another seed plays another match"
    );
}

/// Forty full-length matches (2 x 300 s at 60 Hz) against the basic team, one thread
/// per core (about three minutes on two cores): twenty would do for the claim, but one
/// block of twenty seeds can fall well below the team's rate.
#[test]
fn forty_full_matches_against_the_basic_team() {
    let seeds: Vec<u64> = (1..=40).collect();
    let results = play_matches(&seeds, &MatchOptions::default(), cores());
    let goals_for: u32 = results.iter().map(|r| r.goals_for).sum();
    let goals_against: u32 = results.iter().map(|r| r.goals_against).sum();
    let wins = results.iter().filter(|r| r.won()).count();
    for r in &results {
        println!("seed {:>2}: {} - {}", r.seed, r.goals_for, r.goals_against);
    }
    println!(
        "goals {goals_for} - {goals_against}, won {wins} of {}",
        results.len()
    );
    assert!(
        goals_for > goals_against,
        "goals {goals_for} - {goals_against}"
    );
    assert!(wins * 2 > results.len(), "won {wins} of {}", results.len());
}

#[test]
fn table2_trials_run() {
    let options = lockstep::DefenseOptions::default();
    let counts = lockstep::defense_run(1, lockstep::Defense::Basic, 10, &options);
    println!("{counts:?}");
    assert_eq!(counts.total(), 10);
    assert!(counts.no_shot < 5, "{counts:?}");
}

/// Our ball placement in play (four matches of two 60 s halves): whenever the referee
/// asks us to place the ball, we carry it to the designated point before the
/// simulator's timeout would do it for us.
#[test]
fn we_place_the_ball_when_the_referee_asks() {
    use ipc_types::{RefereeCommand, RefereeFrame};
    let options = MatchOptions {
        half_duration_s: 60.0,
        we_place_ball: true,
        ..MatchOptions::default()
    };
    let timeout_s = sim::referee::RefereeConfig::default().placement_timeout_s;
    let mut started: Option<(f64, [f32; 2], ipc_types::RefereeStage)> = None;
    let (mut asked, mut placed, mut late) = (0, 0, Vec::new());
    let mut frame = bytemuck::Zeroable::zeroed();
    for seed in 1..=4 {
        lockstep::play_match_observed(seed, &options, |step| {
            let simulation = step.simulation;
            let placing = simulation.referee().command() == RefereeCommand::BallPlacementYellow;
            match (placing, started) {
                (true, _) => {
                    // The designated point as the referee has it now.
                    simulation.write_referee(&mut frame);
                    let frame: &RefereeFrame = &frame;
                    let (since, stage) = started.map_or_else(
                        || {
                            asked += 1;
                            (simulation.time_s(), simulation.referee().stage())
                        },
                        |(since, _, stage)| (since, stage),
                    );
                    started = Some((since, frame.designated_position, stage));
                }
                (false, Some((since, target, stage))) => {
                    let ball = simulation.physics().ball.position;
                    let off = (ball.x - f64::from(target[0])).hypot(ball.y - f64::from(target[1]));
                    let took = simulation.time_s() - since;
                    if simulation.referee().stage() != stage {
                        // The half ended first: nothing to judge.
                        asked -= 1;
                    } else if took < timeout_s - 0.1 && off < 0.15 {
                        placed += 1;
                    } else {
                        late.push((took, off));
                    }
                    started = None;
                }
                _ => {}
            }
        });
    }
    println!("asked {asked}, placed {placed}, not placed {late:?}");
    assert!(asked > 0, "no placement in the match");
    assert!(late.is_empty(), "placed {placed} of {asked}, not: {late:?}");
}
