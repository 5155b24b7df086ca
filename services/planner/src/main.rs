//! The planner stage: wakes on every task frame, plans every robot against the newest
//! world, publishes the robot commands and the paths.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{CommandFrame, DebugFrame, StageId, TaskFrame, WorldFrame};
use planner::{PlannerConfig, TeamPlanner};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "Tasks to paths and robot commands")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct PlannerStage {
    planner: TeamPlanner,
    period_s: f64,
    tasks: Input<TaskFrame>,
    world: Input<WorldFrame>,
    commands: Output<CommandFrame>,
    debug: Output<DebugFrame>,
    /// Where the paths are written while planning, then copied to the debug topic.
    paths: Box<DebugFrame>,
}

impl Handler for PlannerStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(tasks) = self.tasks.take(ctx)? else {
            return Ok(());
        };
        let frame_id = tasks.header.camera_frame_id;
        let Some(world) = self.world.latest()? else {
            // No world yet: no robot is commanded (their firmware keeps them still).
            return self.commands.publish(ctx, |_| {});
        };
        let (planner, period_s, paths) = (&mut self.planner, self.period_s, &mut self.paths);
        bytemuck::write_zeroes(paths.as_mut());
        self.commands.publish(ctx, |commands| {
            planner.plan(world, tasks, frame_id, period_s, commands, paths);
        })?;
        self.debug.publish(ctx, |out| *out = **paths)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Planner,
        &args.stage,
        |stage, settings: PlannerConfig| {
            stage.hold_trigger(&topics::TASKS, &topics::COMMANDS)?;
            let config = stage.config();
            let planner = TeamPlanner::new(settings, config.field.field(), config.robot.clone());
            let period_s = config.camera.deadline_ns() as f64 / 1e9;
            Ok((planner, period_s))
        },
        |stage, (planner, period_s)| {
            stage.wake_on(&topics::TASKS)?;
            Ok(PlannerStage {
                planner,
                period_s,
                tasks: stage.subscribe(&topics::TASKS)?,
                world: stage.subscribe(&topics::WORLD)?,
                commands: stage.publish(&topics::COMMANDS)?,
                debug: stage.publish(&topics::DEBUG)?,
                paths: bytemuck::zeroed_box(),
            })
        },
    )
}
