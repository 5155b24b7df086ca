//! `lockstep matches --seeds 20`: full matches against the basic team, one line per
//! match and a summary. `lockstep table2 --runs 30 --trials 100`: the paper's Table 2.
//! `--config FILE` plays with a match configuration's `[strategy]` and `[planner]`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use field::Division;
use lockstep::{
    Defense, DefenseOptions, MatchOptions, cores, defense_run, play_matches, run_parallel,
};

#[derive(Parser)]
#[command(about = "Headless experiments: sim, strategy and planner in lockstep")]
struct Args {
    #[command(subcommand)]
    command: Command,
    /// A match configuration: its `[strategy]` and, if given, `[planner]` are played.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Full matches against the basic team.
    Matches {
        /// Matches to play (seeds 1..=N).
        #[arg(long, default_value_t = 20)]
        seeds: u64,
        /// First seed.
        #[arg(long, default_value_t = 1)]
        first_seed: u64,
        /// Length of a half, s.
        #[arg(long, default_value_t = 300.0)]
        half_s: f64,
        /// Division A (11 v 11) instead of B.
        #[arg(long)]
        division_a: bool,
        /// We place the ball ourselves when the referee asks (else the simulator does).
        #[arg(long)]
        we_place_ball: bool,
        /// Our strategy plays without our robots' feedback (ball contact).
        #[arg(long)]
        no_feedback: bool,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// The paper's Table 2: ShootToGoal against DeltaDefense and the basic defense.
    Table2 {
        /// Independent runs per defense.
        #[arg(long, default_value_t = 30)]
        runs: u64,
        /// Trials per run.
        #[arg(long, default_value_t = 100)]
        trials: u32,
        /// Play on the Division B field (1 m goals) instead of the paper's (0.7 m).
        #[arg(long)]
        division_b: bool,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let configured = match lockstep::options(args.config.as_deref()) {
        Ok(options) => options,
        Err(error) => {
            eprintln!("lockstep: {error:#}");
            return ExitCode::FAILURE;
        }
    };
    match args.command {
        Command::Matches {
            seeds,
            first_seed,
            half_s,
            division_a,
            we_place_ball,
            no_feedback,
            threads,
        } => {
            let options = MatchOptions {
                half_duration_s: half_s,
                division: if division_a { Division::A } else { Division::B },
                we_place_ball,
                robot_feedback: !no_feedback,
                ..configured
            };
            let list: Vec<u64> = (first_seed..first_seed + seeds).collect();
            let started = Instant::now();
            let results = play_matches(&list, &options, threads.unwrap_or_else(cores));
            let (mut goals_for, mut goals_against, mut wins, mut draws) = (0, 0, 0, 0);
            for r in &results {
                let mean_us = r.strategy_ns.iter().sum::<u64>() as f64
                    / r.strategy_ns.len().max(1) as f64
                    / 1e3;
                println!(
                    "seed {:>3}: {} - {}  possession {:>4.1} %  strategy {mean_us:.0} us/frame  ({:.1} s, {} frames)",
                    r.seed,
                    r.goals_for,
                    r.goals_against,
                    r.possession * 100.0,
                    r.wall_s,
                    r.frames
                );
                goals_for += r.goals_for;
                goals_against += r.goals_against;
                wins += u32::from(r.won());
                draws += u32::from(r.goals_for == r.goals_against);
            }
            let losses = results.len() as u32 - wins - draws;
            println!(
                "{} matches: won {wins}, drawn {draws}, lost {losses}; goals {goals_for} - {goals_against}; {:.1} s",
                results.len(),
                started.elapsed().as_secs_f64()
            );
            ExitCode::SUCCESS
        }
        Command::Table2 {
            runs,
            trials,
            division_b,
            threads,
        } => {
            let options = DefenseOptions {
                strategy: configured.strategy,
                planner: configured.planner,
                division: if division_b {
                    Division::B
                } else {
                    Division::Paper
                },
                ..DefenseOptions::default()
            };
            for defense in [Defense::Delta, Defense::Basic] {
                let seeds: Vec<u64> = (1..=runs).collect();
                let counts = run_parallel(&seeds, threads.unwrap_or_else(cores), |&seed| {
                    defense_run(seed, defense, trials, &options)
                });
                let pct = |f: fn(&lockstep::TrialCounts) -> u32| {
                    let v: Vec<f64> = counts
                        .iter()
                        .map(|c| 100.0 * f64::from(f(c)) / f64::from(c.total().max(1)))
                        .collect();
                    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
                    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                        / (v.len().max(2) - 1) as f64;
                    (mean, var.sqrt())
                };
                let (d, o, g) = (pct(|c| c.defenses), pct(|c| c.out), pct(|c| c.goals));
                println!(
                    "{defense:?}: defenses {:.1} ± {:.1} %, balls out {:.1} ± {:.1} %, goals {:.1} ± {:.1} %",
                    d.0, d.1, o.0, o.1, g.0, g.1
                );
            }
            ExitCode::SUCCESS
        }
    }
}
