//! The planner stage: wakes on every task frame, publishes commands and debug paths.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{CommandFrame, DebugFrame, StageId, TaskFrame, WorldFrame};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "Tasks to paths and robot commands")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct PlannerStage {
    tasks: Input<TaskFrame>,
    world: Input<WorldFrame>,
    commands: Output<CommandFrame>,
    debug: Output<DebugFrame>,
}

impl Handler for PlannerStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        if self.tasks.take(ctx)?.is_none() {
            return Ok(());
        }
        self.world.latest()?;
        self.commands.publish(ctx, |_commands| {})?;
        self.debug.publish(ctx, |_debug| {})
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Planner, &args.stage, |stage| {
        stage.wake_on(&topics::TASKS)?;
        Ok(PlannerStage {
            tasks: stage.subscribe(&topics::TASKS)?,
            world: stage.subscribe(&topics::WORLD)?,
            commands: stage.publish(&topics::COMMANDS)?,
            debug: stage.publish(&topics::DEBUG)?,
        })
    })
}
