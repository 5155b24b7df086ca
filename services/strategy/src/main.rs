//! The strategy stage: wakes on every world frame, publishes the tasks.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{RefereeFrame, StageId, TaskFrame, WorldFrame};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "World and referee to tasks")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct StrategyStage {
    world: Input<WorldFrame>,
    referee: Input<RefereeFrame>,
    tasks: Output<TaskFrame>,
}

impl Handler for StrategyStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        if self.world.take(ctx)?.is_none() {
            return Ok(());
        }
        self.referee.latest()?;
        self.tasks.publish(ctx, |_tasks| {})
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Strategy, &args.stage, |stage| {
        stage.wake_on(&topics::WORLD)?;
        Ok(StrategyStage {
            world: stage.subscribe(&topics::WORLD)?,
            referee: stage.subscribe(&topics::REFEREE)?,
            tasks: stage.publish(&topics::TASKS)?,
        })
    })
}
