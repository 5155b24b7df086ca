//! The strategy stage: wakes on every world frame, reads the newest referee and geometry
//! frames, publishes the tasks. All the work is the library's [`strategy::Strategy`].

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{GeometryFrame, RefereeFrame, StageId, TaskFrame, WorldFrame};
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
    tasks: Output<TaskFrame>,
}

impl Handler for StrategyStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(world) = self.world.take(ctx)? else {
            return Ok(());
        };
        if let Some(geometry) = self.geometry.latest()? {
            self.strategy.set_geometry(geometry);
        }
        let referee = self.referee.latest()?;
        let strategy = &mut self.strategy;
        self.tasks
            .publish(ctx, |tasks| strategy.tick(world, referee, tasks))
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Strategy,
        &args.stage,
        |stage, settings: StrategyConfig| {
            let config = stage.config();
            let strategy = Strategy::new(
                settings,
                config.field.field(),
                config.robot.clone(),
                &config.field.ball,
            );
            stage.wake_on(&topics::WORLD)?;
            Ok(StrategyStage {
                strategy,
                world: stage.subscribe(&topics::WORLD)?,
                referee: stage.subscribe(&topics::REFEREE)?,
                geometry: stage.subscribe(&topics::GEOMETRY)?,
                tasks: stage.publish(&topics::TASKS)?,
            })
        },
    )
}
