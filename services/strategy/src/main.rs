//! The strategy stage: wakes on every world frame, reads the newest referee and geometry
//! frames, publishes the tasks. All the work is the library's [`strategy::Strategy`].

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{GeometryFrame, RefereeFrame, RobotFeedbackFrame, StageId, TaskFrame, WorldFrame};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use strategy::{Strategy, StrategyConfig};

#[derive(Parser)]
#[command(about = "World and referee to tasks")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct StrategyStage {
    strategy: Strategy,
    world: Input<WorldFrame>,
    referee: Input<RefereeFrame>,
    geometry: Input<GeometryFrame>,
    feedback: Input<RobotFeedbackFrame>,
    tasks: Output<TaskFrame>,
}

/// Feedback older than this before the world frame says nothing of the ball now, ns
/// (three camera periods).
const FEEDBACK_FRESH_NS: u64 = 50_000_000;

impl Handler for StrategyStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(world) = self.world.take(ctx)? else {
            return Ok(());
        };
        if let Some(geometry) = self.geometry.latest()? {
            self.strategy.set_geometry(geometry);
        }
        let referee = self.referee.latest()?;
        let published = world.header.publish_time_ns;
        let feedback = self
            .feedback
            .latest()?
            .filter(|f| published.saturating_sub(f.header.publish_time_ns) <= FEEDBACK_FRESH_NS);
        let strategy = &mut self.strategy;
        self.tasks
            .publish(ctx, |tasks| strategy.tick(world, referee, feedback, tasks))
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Strategy,
        &args.stage,
        |stage, settings: StrategyConfig| {
            stage.hold_trigger(&topics::WORLD, &topics::TASKS)?;
            let config = stage.config();
            Ok(Strategy::new(
                settings,
                config.field.field(),
                config.robot.clone(),
                &config.field.ball,
            ))
        },
        |stage, strategy| {
            stage.wake_on(&topics::WORLD)?;
            Ok(StrategyStage {
                strategy,
                world: stage.subscribe(&topics::WORLD)?,
                referee: stage.subscribe(&topics::REFEREE)?,
                geometry: stage.subscribe(&topics::GEOMETRY)?,
                feedback: stage.subscribe(&topics::FEEDBACK)?,
                tasks: stage.publish(&topics::TASKS)?,
            })
        },
    )
}
